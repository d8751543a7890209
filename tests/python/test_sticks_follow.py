"""ArduPilot-flavoured quads under pymavlink (issue 13): MANUAL_CONTROL
sticks in LOITER, and FOLLOW of another fleet vehicle through FOLL_SYSID.
Ports: the OS picks them.

No socket here is drained: a vehicle streams telemetry to its API port all
the time, so a connection that stays open while the test does something
else fills up (and a full receive buffer drops what comes next, an ACK
among it). Each connection is read for as long as it is open: one per
stretch of talk with one vehicle, and one opened for each position read
(`pos`), which so sees only what the vehicle sent after it was opened."""

from __future__ import annotations

import math
import time

from conftest import start_fleet
from helpers import Gcs, mavlink, take_off

COPTER_GUIDED, COPTER_LOITER, COPTER_POSHOLD, COPTER_FOLLOW = 4, 5, 16, 23

APM_QUAD = """
[[fleet]]
params = "quad"
flavor = "ardupilot"
"""

# One local frame for both (the follow test compares their
# LOCAL_POSITION_NED): `[spawn] local_origin = "fleet"`.
APM_TWO = '[spawn]\nlocal_origin = "fleet"\n' + APM_QUAD + """
[[fleet]]
params = "quad"
flavor = "ardupilot"
"""


def set_param(gcs: Gcs, sysid: int, name: str, value: float, ptype=mavlink.MAV_PARAM_TYPE_REAL32):
    with gcs.lock:
        gcs.m.mav.param_set_send(sysid, 1, name.encode(), value, ptype)
    echo = gcs.wait("PARAM_VALUE", cond=lambda p: p.param_id == name, sysid=sysid, timeout=3)
    assert echo is not None, f"no PARAM_VALUE echo for {name}"
    return echo.param_value


def sticks_for(gcs: Gcs, sysid: int, seconds: float, x: int, y: int = 0, z: int = 500, r: int = 0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        with gcs.lock:
            gcs.m.mav.manual_control_send(sysid, x, y, z, r, 0)
        gcs.wait("HEARTBEAT", timeout=0.1)


def pos(v):
    """Vehicle `v`'s LOCAL_POSITION_NED now: the first one on a connection
    opened for this read on its API port (bound over any other connection
    there, which gets nothing until this one closes), so nothing that
    queued earlier comes first."""
    with Gcs(f"udpin:127.0.0.1:{v.api_remote}") as fresh:
        m = fresh.wait("LOCAL_POSITION_NED", sysid=v.sysid, timeout=3)
    assert m is not None, f"no LOCAL_POSITION_NED from system {v.sysid}"
    return m


def test_ardupilot_loiter_full_forward_stick_moves_north_and_centred_holds():
    with start_fleet(scenario=APM_QUAD) as fleet:
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.api_remote}") as gcs:
            assert gcs.heartbeat(v.sysid, timeout=20) is not None
            assert gcs.command_result(v.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_GUIDED)) == 0
            take_off(gcs, v.sysid, 5.0)
            sticks_for(gcs, v.sysid, 1.0, 0)
            assert gcs.command_result(v.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_LOITER)) == 0
            assert gcs.heartbeat(v.sysid, cond=lambda h: h.custom_mode == COPTER_LOITER) is not None
            rc = gcs.wait("RC_CHANNELS", sysid=v.sysid, timeout=3)
            assert rc is not None and rc.chancount == 4 and rc.chan3_raw == 1500, rc
            p0 = pos(v)
            sticks_for(gcs, v.sysid, 5.0, 1000)
            # Centred: it brakes (under the ArduPilot flavour's tuning,
            # WPNAV_ACCEL 3.5 m/s² and PSC_VELXY_I 1.0, the brake from 6 m/s
            # overshoots and creeps back for some 6 s of simulated time),
            # then holds where it stopped.
            t0 = gcs.sim_time_s(v.sysid)
            while gcs.sim_time_s(v.sysid) - t0 < 8.0:
                sticks_for(gcs, v.sysid, 0.5, 0)
            p1 = pos(v)
            assert p1.x - p0.x >= 10.0, f"moved only {p1.x - p0.x:.2f} m north"
            sticks_for(gcs, v.sysid, 3.0, 0)
            p2 = pos(v)
            drift = math.hypot(p2.x - p1.x, p2.y - p1.y)
            assert drift < 1.0, f"centred sticks drifted {drift:.2f} m"
            assert abs(p2.z + 5.0) < 0.5, f"altitude not held: z {p2.z:.2f}"


def test_ardupilot_poshold_is_shown_as_poshold_and_flies_the_sticks():
    with start_fleet(scenario=APM_QUAD) as fleet:
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.api_remote}") as gcs:
            assert gcs.heartbeat(v.sysid, timeout=20) is not None
            assert gcs.command_result(v.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_GUIDED)) == 0
            take_off(gcs, v.sysid, 5.0)
            sticks_for(gcs, v.sysid, 1.0, 0)
            assert gcs.command_result(v.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_POSHOLD)) == 0
            assert gcs.heartbeat(v.sysid, cond=lambda h: h.custom_mode == COPTER_POSHOLD) is not None
            p0 = pos(v)
            sticks_for(gcs, v.sysid, 5.0, 1000)
            sticks_for(gcs, v.sysid, 3.0, 0)
            p1 = pos(v)
            assert p1.x - p0.x >= 10.0, f"moved only {p1.x - p0.x:.2f} m north"
            # Still shown as POSHOLD, not as the LOITER it is flown as.
            assert gcs.heartbeat(v.sysid, cond=lambda h: h.custom_mode == COPTER_POSHOLD) is not None


def test_ardupilot_follow_a_fleet_vehicle_by_foll_sysid():
    with start_fleet(scenario=APM_TWO) as fleet:
        lead, foll = fleet.vehicles
        # One connection per vehicle and stretch, closed before the test
        # turns to the other vehicle (see the module docs).
        for v in (lead, foll):
            with Gcs(f"udpin:127.0.0.1:{v.api_remote}") as g:
                assert g.heartbeat(v.sysid, timeout=20) is not None
                assert g.command_result(v.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_GUIDED), timeout=10) == 0
                take_off(g, v.sysid, 5.0)
        with Gcs(f"udpin:127.0.0.1:{foll.api_remote}") as gf:
            assert gf.heartbeat(foll.sysid, timeout=10) is not None
            # FOLLOW is refused while FOLL_ENABLE is 0.
            assert gf.command_result(foll.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_FOLLOW)) != 0
            assert set_param(gf, foll.sysid, "FOLL_ENABLE", 1, mavlink.MAV_PARAM_TYPE_INT8) == 1
            assert set_param(gf, foll.sysid, "FOLL_SYSID", lead.sysid, mavlink.MAV_PARAM_TYPE_INT16) == lead.sysid
            assert set_param(gf, foll.sysid, "FOLL_OFS_X", -4.0) == -4.0
            assert set_param(gf, foll.sysid, "FOLL_OFS_Z", -2.0) == -2.0
            # Out of range: refused, the old value echoed.
            assert set_param(gf, foll.sysid, "FOLL_OFS_Y", 1000.0) == 0.0
            # (A repeat within 1 s would be answered as a retransmission;
            # the connection is read meanwhile.)
            gf.collect("HEARTBEAT", 1.1)
            assert gf.command_result(foll.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_FOLLOW)) == 0
            assert gf.heartbeat(foll.sysid, cond=lambda h: h.custom_mode == COPTER_FOLLOW) is not None
        # The lead flies 20 m north.
        with Gcs(f"udpin:127.0.0.1:{lead.api_remote}") as gl:
            assert gl.heartbeat(lead.sysid, timeout=10) is not None
            assert gl.command_result(lead.sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, COPTER_GUIDED)) == 0
            l0 = gl.wait("LOCAL_POSITION_NED", sysid=lead.sysid, timeout=3)
            assert l0 is not None
            gl.send_setpoint(lead.sysid, l0.x + 20.0, l0.y, -5.0)
            msg, used = gl.wait_position(lead.sysid, (l0.x + 20.0, l0.y, -5.0), tol=0.5, max_speed=0.3,
                                         sim_timeout=40)
            assert used is not None, f"lead never arrived: {msg}"
        # Positions are NED from the shared home: the follower sits 4 m
        # south of and 2 m above the lead.
        deadline = time.monotonic() + 15
        err = None
        while time.monotonic() < deadline:
            lp, fp = pos(lead), pos(foll)
            err = math.dist((fp.x, fp.y, fp.z), (lp.x - 4.0, lp.y, lp.z - 2.0))
            if err < 1.0:
                break
        assert err is not None and err < 1.0, f"follower {err:.2f} m from its station"
