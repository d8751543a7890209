"""DroneKit as a client: the flows of the upstream DroneKit-Python examples
(vehicle_state.py, simple_goto.py, mission_basic.py,
guided_set_speed_yaw.py, channel_overrides.py), written by this project in
its own words, under dronekit2 (the maintained fork, pinned in
requirements.txt) against one ArduPilot copter per test, judged by ground
truth from the control endpoint.

What DroneKit needs of an ArduPilot vehicle, and where ArduPilot does it:

- EKF_STATUS_REPORT, for `is_armable` and `ekf_ok`
  (`libraries/AP_NavEKF3/AP_NavEKF3_Outputs.cpp`,
  `NavEKF3_core::send_status_report`: the filter status flags);
- the legacy MISSION_REQUEST for uploads (DroneKit answers no
  MISSION_REQUEST_INT; `libraries/GCS_MAVLink/MissionItemProtocol.cpp`,
  `queued_request_send`);
- home as mission item 0, also in an empty mission
  (`libraries/AP_Mission/AP_Mission.cpp`, `read_cmd_from_storage`: index
  0 is `AP::ahrs().get_home()`);
- RC_CHANNELS_RAW and RC overrides reported back as the RC input
  (`GCS_Common.cpp`, `send_rc_channels_raw`, `handle_rc_channels_override`);
- guided go-tos (MISSION_ITEM with current = 2) flown at the DO_CHANGE_SPEED
  speed, facing the target (`ArduCopter/mode_guided.cpp`,
  WP_YAW_BEHAVIOR 2), and MAV_CMD_CONDITION_YAW (`ArduCopter/GCS_Mavlink.cpp`).

Ports: picked free by the plugin (pytest.ini's mavswarm_port_range).
Skipped in a venv without dronekit2."""

from __future__ import annotations

import math
import time

import pytest

dronekit = pytest.importorskip("dronekit")

from dronekit import (  # noqa: E402
    Command,
    LocationGlobal,
    LocationGlobalRelative,
    VehicleMode,
    connect,
)
from pymavlink import mavutil  # noqa: E402

APM_QUAD = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'
M_PER_DEG_LAT = 111_320.0

pytestmark = pytest.mark.timeout(300)


def wait_until(pred, timeout: float, what: str, step: float = 0.2):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(step)
    raise AssertionError(f"{what}: not within {timeout} s")


def offset(loc, north_m: float, east_m: float, alt: float) -> LocationGlobalRelative:
    return LocationGlobalRelative(
        loc.lat + north_m / M_PER_DEG_LAT,
        loc.lon + east_m / (M_PER_DEG_LAT * math.cos(math.radians(loc.lat))),
        alt,
    )


def ne_m(a, b) -> tuple[float, float]:
    """North, east of b from a (anything with lat, lon), m."""
    return ((b.lat - a.lat) * M_PER_DEG_LAT,
            (b.lon - a.lon) * M_PER_DEG_LAT * math.cos(math.radians(a.lat)))


def open_vehicle(fleet):
    v = fleet.vehicles[0]
    return connect(f"udpin:127.0.0.1:{v.api_remote}", wait_ready=True, timeout=60, heartbeat_timeout=30)


def arm_and_takeoff(vehicle, alt: float) -> None:
    """The examples' arm_and_takeoff: wait until armable, GUIDED, arm,
    simple_takeoff, wait until 95 % of the altitude."""
    wait_until(lambda: vehicle.is_armable, 30, "is_armable (EKF_STATUS_REPORT, GPS fix)")
    vehicle.mode = VehicleMode("GUIDED")
    wait_until(lambda: vehicle.mode.name == "GUIDED", 10, "GUIDED")
    vehicle.armed = True
    wait_until(lambda: vehicle.armed, 10, "armed")
    vehicle.simple_takeoff(alt)
    wait_until(lambda: vehicle.location.global_relative_frame.alt >= 0.95 * alt, 40,
               f"climb to {alt} m (at {vehicle.location.global_relative_frame.alt})")


def rtl_and_land(vehicle, fleet) -> None:
    vehicle.mode = VehicleMode("RTL")
    sysid = fleet.vehicles[0].sysid
    wait_until(lambda: not fleet.truth(sysid)["armed"], 120, "landed and disarmed after RTL")
    n, e, d = fleet.truth(sysid)["position_ned_m"]
    assert math.hypot(n, e) < 1.5 and d > -0.3, f"RTL ended at {n:.1f} N {e:.1f} E {-d:.1f} m up"


@pytest.mark.mavswarm(scenario_text=APM_QUAD)
def test_vehicle_state(mavswarm_fleet):
    """vehicle_state.py: the attributes read after connect (version,
    capabilities, locations, GPS, battery, EKF, armable, mode), home from
    a mission download, home set and read back, GUIDED and arming, a
    parameter read and written, an attribute observer, disarming."""
    vehicle = open_vehicle(mavswarm_fleet)
    try:
        vehicle.wait_ready("autopilot_version")
        assert vehicle.version.major == 4, f"not an ArduPilot 4.x version: {vehicle.version}"
        assert vehicle.capabilities.mission_int and vehicle.capabilities.set_attitude_target
        g = vehicle.location.global_frame
        assert g.lat is not None and abs(vehicle.location.global_relative_frame.alt) < 0.3
        local = vehicle.location.local_frame
        assert local.north is not None and math.hypot(local.north, local.east) < 0.1, \
            f"local frame from the vehicle's own origin: {local}"
        assert vehicle.attitude.yaw is not None and vehicle.velocity is not None
        assert vehicle.gps_0.fix_type >= 3 and vehicle.gps_0.satellites_visible >= 6
        assert vehicle.battery.voltage > 10
        wait_until(lambda: vehicle.ekf_ok, 10, "ekf_ok")
        wait_until(lambda: vehicle.is_armable, 10, "is_armable")
        assert vehicle.system_status.state == "STANDBY"
        assert vehicle.mode.name == "STABILIZE" and not vehicle.armed
        assert vehicle.last_heartbeat < 3

        cmds = vehicle.commands
        cmds.download()
        cmds.wait_ready(timeout=20)
        home = vehicle.home_location
        assert home is not None, "no home from item 0 of the download"
        n, e = ne_m(home, g)
        assert math.hypot(n, e) < 0.5 and abs(home.alt - g.alt) < 0.5, f"home {home} vs here {g}"

        new_home = LocationGlobal(home.lat + 20.0 / M_PER_DEG_LAT, home.lon, home.alt)
        vehicle.home_location = new_home
        vehicle._home_location = None
        cmds.download()
        cmds.wait_ready(timeout=20)
        got = vehicle.home_location
        assert got is not None and abs(ne_m(new_home, got)[0]) < 0.5, f"home set to {new_home}, read {got}"

        vehicle.mode = VehicleMode("GUIDED")
        wait_until(lambda: vehicle.mode.name == "GUIDED", 10, "GUIDED")
        vehicle.armed = True
        wait_until(lambda: vehicle.armed, 10, "armed")

        rtl = vehicle.parameters["RTL_ALT"]
        assert rtl is not None
        vehicle.parameters["RTL_ALT"] = 2500
        wait_until(lambda: vehicle.parameters["RTL_ALT"] == 2500, 10, "RTL_ALT written")

        seen = []

        def on_attitude(_vehicle, _name, value):
            seen.append(value)

        vehicle.add_attribute_listener("attitude", on_attitude)
        wait_until(lambda: len(seen) >= 3, 5, "attitude observer called")
        vehicle.remove_attribute_listener("attitude", on_attitude)

        vehicle.armed = False
        wait_until(lambda: not vehicle.armed, 10, "disarmed")
        vehicle.mode = VehicleMode("STABILIZE")
        wait_until(lambda: vehicle.mode.name == "STABILIZE", 10, "STABILIZE")
    finally:
        vehicle.close()


@pytest.mark.mavswarm(scenario_text=APM_QUAD, speed=2)
def test_simple_goto(mavswarm_fleet):
    """simple_goto.py: take off to 10 m, airspeed 3 m/s, go to a point
    40 m away at 20 m, then to another at groundspeed 8 m/s, then RTL.
    The first leg is flown at 3 +- 0.5 m/s (DO_CHANGE_SPEED honoured by the
    guided go-to, as ArduCopter's WPNAV speed), the second faster, both
    facing the target (WP_YAW_BEHAVIOR 2), and each point is reached."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    vehicle = open_vehicle(f)
    try:
        arm_and_takeoff(vehicle, 10)
        home = vehicle.location.global_frame
        vehicle.airspeed = 3
        p1 = offset(home, 40.0, 0.0, 20)
        vehicle.simple_goto(p1)
        speeds, headings = [], []

        def leg_done(target, speeds, headings):
            t = f.truth(sysid)
            n, e, d = t["position_ned_m"]
            here = LocationGlobal(t["lat_lon_alt"][0], t["lat_lon_alt"][1], 0)
            dn, de = ne_m(here, target)
            dist = math.hypot(dn, de)
            if dist > 8.0:
                speeds.append(math.hypot(*t["velocity_ned_mps"][:2]))
                headings.append(abs(math.remainder(math.radians(t["attitude_deg"][2]) - math.atan2(de, dn), math.tau)))
            return dist < 1.0 and abs(-d - 20.0) < 1.0

        wait_until(lambda: leg_done(p1, speeds, headings), 60, "point 1 reached")
        cruise = sorted(speeds)[len(speeds) // 2]
        assert abs(cruise - 3.0) <= 0.5, f"first leg at {cruise:.2f} m/s, asked 3 m/s"
        late = headings[len(headings) // 2:]
        assert max(late) < math.radians(15), f"not facing the target: up to {math.degrees(max(late)):.0f} deg off"
        p2 = offset(home, 40.0, 40.0, 20)
        speeds2, headings2 = [], []
        vehicle.simple_goto(p2, groundspeed=8)
        wait_until(lambda: leg_done(p2, speeds2, headings2), 60, "point 2 reached")
        assert max(speeds2) > 5.0, f"second leg no faster than {max(speeds2):.2f} m/s at groundspeed 8"
        rtl_and_land(vehicle, f)
    finally:
        vehicle.close()


@pytest.mark.mavswarm(scenario_text=APM_QUAD, speed=2)
def test_mission_basic(mavswarm_fleet):
    """mission_basic.py: download (home at item 0), clear, add a takeoff
    and a 20 m square of waypoints at 10 m and a last dummy point, upload
    (DroneKit answers only MISSION_REQUEST), read it back, take off, fly it
    in AUTO from the first item, skip from item 3 to item 5, leave the
    mission when item 5 is next, RTL."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    vehicle = open_vehicle(f)
    try:
        cmds = vehicle.commands
        cmds.download()
        cmds.wait_ready(timeout=20)
        assert len(cmds) == 0 and vehicle.home_location is not None, "an empty mission holds only home"
        here = vehicle.location.global_frame
        cmds.clear()
        frame = mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
        cmds.add(Command(0, 0, 0, frame, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0, 10))
        corners = [(20, -20), (20, 20), (-20, 20), (-20, -20), (-20, -20)]
        for n, e in corners:
            p = offset(here, n, e, 11)
            cmds.add(Command(0, 0, 0, frame, mavutil.mavlink.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, 0, 0,
                             p.lat, p.lon, 11))
        cmds.upload(timeout=20)
        cmds.download()
        cmds.wait_ready(timeout=20)
        assert len(cmds) == 6, f"read back {len(cmds)} commands, uploaded 6"
        assert cmds[0].command == mavutil.mavlink.MAV_CMD_NAV_TAKEOFF

        arm_and_takeoff(vehicle, 10)
        cmds.next = 0
        vehicle.mode = VehicleMode("AUTO")
        wait_until(lambda: vehicle.mode.name == "AUTO", 10, "AUTO")
        visited = set()
        skipped = False
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            nxt = vehicle.commands.next
            visited.add(nxt)
            if nxt == 3 and not skipped:
                vehicle.commands.next = 5
                skipped = True
            if nxt == 5:
                break
            time.sleep(0.3)
        else:
            raise AssertionError(f"item 5 never next (seen {sorted(visited)})")
        assert skipped and 4 not in visited, f"items seen as next: {sorted(visited)}"
        # Item 5 (the fourth corner, -20 N -20 E) is being flown to.
        wait_until(lambda: math.hypot(f.truth(sysid)["position_ned_m"][0] + 20,
                                      f.truth(sysid)["position_ned_m"][1] + 20) < 2.0, 40, "fourth corner reached")
        rtl_and_land(vehicle, f)
    finally:
        vehicle.close()


def condition_yaw(vehicle, heading_deg: float, relative: bool = False) -> None:
    msg = vehicle.message_factory.command_long_encode(
        0, 0, mavutil.mavlink.MAV_CMD_CONDITION_YAW, 0, heading_deg, 0, 1, 1 if relative else 0, 0, 0, 0)
    vehicle.send_mavlink(msg)


def goto_position_target_global_int(vehicle, loc) -> None:
    msg = vehicle.message_factory.set_position_target_global_int_encode(
        0, 0, 0, mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b0000111111111000,
        int(loc.lat * 1e7), int(loc.lon * 1e7), loc.alt, 0, 0, 0, 0, 0, 0, 0, 0)
    vehicle.send_mavlink(msg)


def goto_position_target_local_ned(vehicle, north: float, east: float, down: float) -> None:
    msg = vehicle.message_factory.set_position_target_local_ned_encode(
        0, 0, 0, mavutil.mavlink.MAV_FRAME_LOCAL_NED, 0b0000111111111000,
        north, east, down, 0, 0, 0, 0, 0, 0, 0, 0)
    vehicle.send_mavlink(msg)


def send_ned_velocity(vehicle, vn: float, ve: float, vd: float, seconds: int) -> None:
    msg = vehicle.message_factory.set_position_target_local_ned_encode(
        0, 0, 0, mavutil.mavlink.MAV_FRAME_LOCAL_NED, 0b0000111111000111,
        0, 0, 0, vn, ve, vd, 0, 0, 0, 0, 0)
    for _ in range(seconds):
        vehicle.send_mavlink(msg)
        time.sleep(1)


@pytest.mark.mavswarm(scenario_text=APM_QUAD, speed=2)
def test_guided_set_speed_yaw(mavswarm_fleet):
    """guided_set_speed_yaw.py: take off to 5 m, groundspeed 5; go to
    points by simple_goto, by SET_POSITION_TARGET_GLOBAL_INT and by
    SET_POSITION_TARGET_LOCAL_NED (in the vehicle's own frame, from where
    it started); turn to headings with CONDITION_YAW; fly a velocity
    setpoint north at 2 m/s for 5 s; RTL."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    vehicle = open_vehicle(f)

    def at(n, e, tol=1.0):
        tn, te, _ = f.truth(sysid)["position_ned_m"]
        return math.hypot(tn - n, te - e) < tol

    try:
        arm_and_takeoff(vehicle, 5)
        home = vehicle.location.global_frame
        vehicle.groundspeed = 5
        vehicle.simple_goto(offset(home, 20, -10, 5))
        wait_until(lambda: at(20, -10), 40, "simple_goto point")
        goto_position_target_global_int(vehicle, offset(home, 0, 15, 5))
        wait_until(lambda: at(0, 15), 40, "SET_POSITION_TARGET_GLOBAL_INT point")
        goto_position_target_local_ned(vehicle, 10, 0, -5)
        wait_until(lambda: at(10, 0), 40, "SET_POSITION_TARGET_LOCAL_NED point")
        for heading in (90, 180):
            condition_yaw(vehicle, heading)
            wait_until(lambda: abs(math.remainder(f.truth(sysid)["attitude_deg"][2] - heading, 360)) < 5, 20,
                       f"heading {heading}")
        n0 = f.truth(sysid)["position_ned_m"][0]
        send_ned_velocity(vehicle, 2, 0, 0, 5)
        moved = f.truth(sysid)["position_ned_m"][0] - n0
        assert moved > 6.0, f"moved {moved:.1f} m north at 2 m/s for 5 s"
        rtl_and_land(vehicle, f)
    finally:
        vehicle.close()


@pytest.mark.mavswarm(scenario_text=APM_QUAD)
def test_channel_overrides(mavswarm_fleet):
    """channel_overrides.py: the eight RC channels read (not None), the
    overrides set by dictionary and by index and cleared; the vehicle
    reports each override back as its RC input (RC_CHANNELS_RAW), as
    ArduPilot does, and the released channel returns."""
    vehicle = open_vehicle(mavswarm_fleet)
    try:
        wait_until(lambda: all(vehicle.channels[str(i)] is not None for i in range(1, 9)), 10,
                   "RC channels 1-8 read")
        assert len(vehicle.channels) >= 8
        before = vehicle.channels["3"]
        assert vehicle.channels.overrides == {}
        vehicle.channels.overrides = {"1": 1500, "3": 1200}
        assert vehicle.channels.overrides == {"1": 1500, "3": 1200}
        wait_until(lambda: vehicle.channels["3"] == 1200, 5, "override of channel 3 reported")
        vehicle.channels.overrides["2"] = 1600
        wait_until(lambda: vehicle.channels["2"] == 1600 and vehicle.channels["3"] == 1200, 5,
                   "override of channel 2 reported")
        del vehicle.channels.overrides["3"]
        wait_until(lambda: vehicle.channels["3"] == before, 5, "channel 3 released")
        vehicle.channels.overrides = {}
        wait_until(lambda: vehicle.channels["2"] == before and vehicle.channels["1"] == before, 5,
                   "all released")
    finally:
        vehicle.close()
