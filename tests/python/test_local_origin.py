"""Each vehicle's local frame starts where it first had a position, as PX4
and ArduPilot set their EKF origin, so one script reused across a swarm
flies every vehicle around its own spawn point; `[spawn] local_origin =
"fleet"` gives the whole fleet one frame instead.

- PX4 publishes LOCAL_POSITION_NED from the EKF's reference
  (`src/modules/mavlink/streams/LOCAL_POSITION_NED.hpp`), announces the
  reference in GPS_GLOBAL_ORIGIN (`streams/GPS_GLOBAL_ORIGIN.hpp`: once,
  then on change, and on request) and reads SET_POSITION_TARGET_LOCAL_NED
  in MAV_FRAME_LOCAL_NED in that frame (`mavlink_receiver.cpp`,
  `handle_message_set_position_target_local_ned`); HOME_POSITION's x/y/z
  is home in that frame.
- ArduPilot does the same from its EKF origin (`GCS_Common.cpp`:
  `send_local_position`, `send_gps_global_origin`, and
  `send_home_position`, which measures home from the origin).

Ground truth comes from the control endpoint (`position_ned_m`, the world
frame from home). Ports: picked free by the plugin (pytest.ini's
mavswarm_port_range)."""

from __future__ import annotations

import math
import time

import pytest

from helpers import PX4_OFFBOARD, Gcs, SetpointStream, mavlink

M_PER_DEG_LAT = 111_320.0
SPACING_M = 5.0  # the default line layout: vehicle i spawns 5 i m east of home


def ne_from(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    return ((lat - lat0) * M_PER_DEG_LAT, (lon - lon0) * M_PER_DEG_LAT * math.cos(math.radians(lat0)))


def wait_truth(fleet, pred, timeout: float, what: str) -> None:
    """Waits (wall time, the fleet running in real time: the setpoint
    streams are wall-clock too) until `pred()` holds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.2)
    raise AssertionError(f"{what} not within {timeout} s")


def request(gcs: Gcs, sysid: int, msg_id: int, mtype: str):
    """REQUEST_MESSAGE `msg_id`; the message that answers it."""
    assert gcs.command_result(sysid, mavlink.MAV_CMD_REQUEST_MESSAGE, (msg_id, 0, 0, 0, 0, 0, 0)) \
        == mavlink.MAV_RESULT_ACCEPTED, f"REQUEST_MESSAGE {mtype} not accepted"
    m = gcs.wait(mtype, sysid=sysid, timeout=3)
    assert m is not None, f"no {mtype} after REQUEST_MESSAGE"
    return m


@pytest.mark.mavswarm(fleet=["quad:2"])
def test_two_px4_quads_each_start_at_their_own_origin_and_lift_over_their_spawn_point(mavswarm_fleet):
    """Both quads report local (0, 0, 0) on the ground, home at local
    (0, 0, 0) and a GPS_GLOBAL_ORIGIN at their own spawn point; an offboard
    position setpoint (0, 0, −5), sent to each, lifts each 5 m straight
    above its own spawn point (ground truth), not onto vehicle 1."""
    f = mavswarm_fleet
    home = None
    for i, v in enumerate(f.vehicles):
        with Gcs(v.pymavlink_out) as gcs:
            gcs.send_heartbeat()
            lp = gcs.wait("LOCAL_POSITION_NED", sysid=v.sysid, timeout=5)
            assert lp is not None
            assert math.hypot(lp.x, lp.y) < 0.05 and abs(lp.z) < 0.2, \
                f"vehicle {i} is not at local (0, 0, 0) on its spawn point: {lp}"
            hp = request(gcs, v.sysid, mavlink.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION")
            assert math.hypot(hp.x, hp.y) < 0.05 and abs(hp.z) < 0.2, f"home in vehicle {i}'s frame: {hp}"
            o = request(gcs, v.sysid, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")
            if home is None:
                home = (o.latitude * 1e-7, o.longitude * 1e-7, o.altitude * 1e-3)
            n, e = ne_from(home[0], home[1], o.latitude * 1e-7, o.longitude * 1e-7)
            assert abs(n) < 0.05 and abs(e - SPACING_M * i) < 0.05, \
                f"vehicle {i}'s origin {n:.2f} N {e:.2f} E of vehicle 0's, expected its spawn point"
            assert abs(o.altitude * 1e-3 - home[2]) < 0.01
            # Home's lat/lon is its own spawn point too.
            hn, he = ne_from(home[0], home[1], hp.latitude * 1e-7, hp.longitude * 1e-7)
            assert abs(hn) < 0.05 and abs(he - SPACING_M * i) < 0.05
    gcss = [Gcs(v.pymavlink_out) for v in f.vehicles]
    streams = [SetpointStream(g, v.sysid, 0.0, 0.0, -5.0) for g, v in zip(gcss, f.vehicles)]
    try:
        for s in streams:
            s.__enter__()
        for g, v in zip(gcss, f.vehicles):
            g.send_heartbeat()
            assert g.set_mode_px4(v.sysid, PX4_OFFBOARD) == mavlink.MAV_RESULT_ACCEPTED
            assert g.arm(v.sysid) == mavlink.MAV_RESULT_ACCEPTED

        def lifted():
            return all(f.truth(v.sysid)["position_ned_m"][2] < -4.6 for v in f.vehicles)

        wait_truth(f, lifted, 30, "both 5 m up")
        time.sleep(2.0)
        for i, v in enumerate(f.vehicles):
            n, e, d = f.truth(v.sysid)["position_ned_m"]
            assert math.hypot(n, e - SPACING_M * i) < 0.5, \
                f"vehicle {i} at {n:.2f} N {e:.2f} E, not over its spawn point (0, {SPACING_M * i}) m"
            assert abs(d + 5.0) < 0.5, f"vehicle {i} at {-d:.2f} m, not 5 m up"
            gcss[i].drain()
            lp = gcss[i].wait("LOCAL_POSITION_NED", sysid=v.sysid, timeout=3)
            assert math.hypot(lp.x, lp.y) < 0.5 and abs(lp.z + 5.0) < 0.5, f"vehicle {i} local: {lp}"
    finally:
        for s in streams:
            s.__exit__(None, None, None)
        for g in gcss:
            g.close()


@pytest.mark.mavswarm(scenario_text='[spawn]\nlocal_origin = "fleet"\n[[fleet]]\nparams = "quad"\ncount = 2\n')
def test_a_fleet_origin_gives_every_vehicle_home_as_origin(mavswarm_fleet):
    """`[spawn] local_origin = "fleet"`: vehicle 2 reports y = 5 m at its
    spawn point, its GPS_GLOBAL_ORIGIN is vehicle 1's (home), and a local
    setpoint is flown in that frame: (0, 5, −3) lifts it where it stands."""
    f = mavswarm_fleet
    v0, v1 = f.vehicles
    with Gcs(v0.pymavlink_out) as g0:
        g0.send_heartbeat()
        o0 = request(g0, v0.sysid, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")
    with Gcs(v1.pymavlink_out) as g1:
        g1.send_heartbeat()
        lp = g1.wait("LOCAL_POSITION_NED", sysid=v1.sysid, timeout=5)
        assert abs(lp.x) < 0.05 and abs(lp.y - SPACING_M) < 0.05, f"fleet frame: {lp}"
        o1 = request(g1, v1.sysid, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")
        assert (o1.latitude, o1.longitude, o1.altitude) == (o0.latitude, o0.longitude, o0.altitude)
        hp = request(g1, v1.sysid, mavlink.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION")
        assert abs(hp.y - SPACING_M) < 0.05, f"home in the fleet frame: {hp}"
        with SetpointStream(g1, v1.sysid, 0.0, SPACING_M, -3.0):
            assert g1.set_mode_px4(v1.sysid, PX4_OFFBOARD) == mavlink.MAV_RESULT_ACCEPTED
            assert g1.arm(v1.sysid) == mavlink.MAV_RESULT_ACCEPTED
            wait_truth(f, lambda: f.truth(v1.sysid)["position_ned_m"][2] < -2.7, 20, "3 m up")
            time.sleep(1.5)
            n, e, _ = f.truth(v1.sysid)["position_ned_m"]
            assert math.hypot(n, e - SPACING_M) < 0.5, f"flew to {n:.2f} N {e:.2f} E"


@pytest.mark.mavswarm(scenario_text='[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\ncount = 2\n')
def test_ardupilot_copters_each_have_their_own_origin_too(mavswarm_fleet):
    """ArduPilot's second copter: LOCAL_POSITION_NED and HOME_POSITION
    x/y/z are 0 at its spawn point, and its GPS_GLOBAL_ORIGIN is there (at
    its home, 5 m east of the first copter's)."""
    f = mavswarm_fleet
    origins = []
    for v in f.vehicles:
        with Gcs(v.pymavlink_out) as g:
            g.send_heartbeat()
            lp = g.wait("LOCAL_POSITION_NED", sysid=v.sysid, timeout=5)
            assert math.hypot(lp.x, lp.y) < 0.05, f"{lp}"
            hp = request(g, v.sysid, mavlink.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION")
            assert math.hypot(hp.x, hp.y) < 0.05, f"{hp}"
            o = request(g, v.sysid, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")
            n, e = ne_from(hp.latitude * 1e-7, hp.longitude * 1e-7, o.latitude * 1e-7, o.longitude * 1e-7)
            assert math.hypot(n, e) < 0.05, f"origin {n:.2f} N {e:.2f} E of its home"
            origins.append((o.latitude * 1e-7, o.longitude * 1e-7))
    n, e = ne_from(*origins[0], *origins[1])
    assert abs(n) < 0.05 and abs(e - SPACING_M) < 0.05, f"second origin {n:.2f} N {e:.2f} E of the first"
