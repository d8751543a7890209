"""Autopilot personalities (issue 13) against the real binary, with
pymavlink: an ArduPilot quad's GUIDED takeoff stays GUIDED and flies
position targets and a guided go-to (MISSION_ITEM_INT current = 2, as
MAVProxy's `guided LAT LON ALT` sends it); takeoff refused in RTL; start
modes; a PX4 quad held on the ground by an offboard setpoint disarms after
COM_DISARM_LAND; SYS_STATUS has no geofence without a fence.

Ports: the OS picks them (conftest.start_fleet).
"""

from __future__ import annotations

import math
import time

from pymavlink import mavutil

from conftest import start_fleet
from helpers import MODE_FLAG_ARMED, POS_ONLY_MASK, Gcs, SetpointStream

MAV = mavutil.mavlink
COPTER_STABILIZE = 0
COPTER_GUIDED = 4
COPTER_RTL = 6
APM_QUAD = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'


def connect(v) -> Gcs:
    gcs = Gcs(f"udpin:127.0.0.1:{v.gcs_remote}")
    assert gcs.heartbeat(v.sysid, timeout=10) is not None, "no HEARTBEAT"
    return gcs


def test_ardupilot_guided_takeoff_stays_guided_and_flies_targets_and_goto():
    with start_fleet(["--speed", "4"], scenario=APM_QUAD) as fleet:
        v = fleet.vehicles[0]
        with connect(v) as gcs:
            hb = gcs.heartbeat(v.sysid)
            assert hb.custom_mode == COPTER_STABILIZE, f"starts in STABILIZE: {hb}"
            s = gcs.wait("SYS_STATUS", sysid=v.sysid, timeout=5)
            assert s is not None and not s.onboard_control_sensors_present & MAV.MAV_SYS_STATUS_GEOFENCE, s
            assert gcs.command_result(v.sysid, MAV.MAV_CMD_DO_SET_MODE, (1, COPTER_GUIDED)) == MAV.MAV_RESULT_ACCEPTED
            assert gcs.arm(v.sysid) == MAV.MAV_RESULT_ACCEPTED
            assert gcs.command_result(v.sysid, MAV.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, 10)) == MAV.MAV_RESULT_ACCEPTED
            t0 = gcs.sim_time_s(v.sysid)
            while gcs.sim_time_s(v.sysid) - t0 < 15.0:
                pass
            hb = gcs.heartbeat(v.sysid)
            assert hb.custom_mode == COPTER_GUIDED and hb.base_mode & MODE_FLAG_ARMED, f"after 15 s: {hb}"
            pos = gcs.wait("LOCAL_POSITION_NED", sysid=v.sysid)
            assert abs(pos.z + 10.0) < 0.5, pos

            # One SET_POSITION_TARGET_LOCAL_NED, 10 m north (no stream needed).
            gcs.send_setpoint(v.sysid, 10.0, 0.0, -10.0, mask=POS_ONLY_MASK, yaw=0.0)
            msg, used = gcs.wait_position(v.sysid, (10.0, 0.0, -10.0), tol=0.5, max_speed=0.3, sim_timeout=30)
            assert used is not None, f"10 m north not reached: {msg}"
            assert gcs.heartbeat(v.sysid).custom_mode == COPTER_GUIDED

            # MAVProxy's `guided LAT LON ALT`: a MISSION_ITEM_INT with current = 2.
            home = gcs.wait("HOME_POSITION", sysid=v.sysid, timeout=5)
            assert home is not None
            lat = home.latitude + int(round(-8.0 / 111_195.0 * 1e7))
            lon = home.longitude + int(round(15.0 / (111_195.0 * math.cos(math.radians(home.latitude * 1e-7))) * 1e7))
            with gcs.lock:
                gcs.m.mav.mission_item_int_send(
                    v.sysid, 1, 0, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_WAYPOINT,
                    2, 0, 0, 0, 0, 0, lat, lon, 12.0)
            ack = gcs.wait("MISSION_ACK", sysid=v.sysid, timeout=3)
            assert ack is not None and ack.type == MAV.MAV_MISSION_ACCEPTED, ack
            msg, used = gcs.wait_position(v.sysid, (-8.0, 15.0, -12.0), tol=1.0, max_speed=0.3, sim_timeout=40)
            assert used is not None, f"guided go-to not reached: {msg}"
            assert gcs.heartbeat(v.sysid).custom_mode == COPTER_GUIDED

            # RTL, then a takeoff: refused as ArduCopter refuses it.
            assert gcs.command_result(v.sysid, MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH) == MAV.MAV_RESULT_ACCEPTED
            assert gcs.heartbeat(v.sysid, cond=lambda h: h.custom_mode == COPTER_RTL) is not None
            r = gcs.command_result(v.sysid, MAV.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, 20))
            assert r in (MAV.MAV_RESULT_FAILED, MAV.MAV_RESULT_DENIED), r
            # It lands, disarms and keeps RTL.
            hb = gcs.heartbeat(v.sysid, timeout=60, cond=lambda h: not h.base_mode & MODE_FLAG_ARMED)
            assert hb is not None and hb.custom_mode == COPTER_RTL, hb
        assert fleet.stop() == 0


def test_ardupilot_rover_and_plane_start_in_manual():
    scenario = ('[[fleet]]\nparams = "rover"\nflavor = "ardupilot"\n'
                '[[fleet]]\nparams = "plane"\nflavor = "ardupilot"\npositions_ned_m = [[0.0, 30.0]]\n')
    with start_fleet([], scenario=scenario) as fleet:
        for v in fleet.vehicles:
            with connect(v) as gcs:
                hb = gcs.heartbeat(v.sysid)
                assert hb.custom_mode == 0, f"{v.type}: starts in MANUAL: {hb}"
        assert fleet.stop() == 0


def test_px4_quad_held_on_the_ground_by_offboard_disarms_after_com_disarm_land():
    with start_fleet(["--fleet", "quad:1", "--speed", "4"]) as fleet:
        v = fleet.vehicles[0]
        with connect(v) as gcs:
            s = gcs.wait("SYS_STATUS", sysid=v.sysid, timeout=5)
            assert s is not None and not s.onboard_control_sensors_present & MAV.MAV_SYS_STATUS_GEOFENCE, s
            assert gcs.arm(v.sysid) == MAV.MAV_RESULT_ACCEPTED
            assert gcs.takeoff(v.sysid, 5.0) == MAV.MAV_RESULT_ACCEPTED
            msg, used = gcs.wait_position(v.sysid, (None, None, -5.0), tol=0.3, sim_timeout=20)
            assert used is not None, msg
            with SetpointStream(gcs, v.sysid, 0.0, 0.0, 0.0):
                time.sleep(0.5)
                assert gcs.command_result(v.sysid, MAV.MAV_CMD_DO_SET_MODE, (1, 6, 0)) == MAV.MAV_RESULT_ACCEPTED
                ess = gcs.wait("EXTENDED_SYS_STATE", sysid=v.sysid, timeout=30,
                               cond=lambda m: m.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND)
                assert ess is not None, "never ON_GROUND under a ground-level setpoint"
                landed = gcs.sim_time_s(v.sysid)
                hb = gcs.heartbeat(v.sysid, timeout=20, cond=lambda h: not h.base_mode & MODE_FLAG_ARMED)
                assert hb is not None, "not disarmed"
                took = gcs.sim_time_s(v.sysid) - landed
                # COM_DISARM_LAND is 2 s (heartbeats at 1 Hz, states at 2 Hz).
                assert took < 2.0 + 2.0, took
        assert fleet.stop() == 0
