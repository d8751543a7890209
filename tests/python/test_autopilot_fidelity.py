"""Where real scripts can tell mavswarm from PX4 or ArduPilot: one test per
behaviour, each citing the autopilot source that decides it, judged by
ground truth (the control endpoint) where the vehicle moves.

Ports: picked free by the plugin (pytest.ini's mavswarm_port_range)."""

from __future__ import annotations

import math
import time

import pytest

from helpers import NAN, Gcs, mavlink

APM_QUAD = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'
# ArduCopter mode numbers.
STABILIZE, AUTO, GUIDED, LOITER, RTL, LAND = 0, 3, 4, 5, 6, 9
HOME_AMSL = 488.0
M_PER_DEG_LAT = 111_320.0
ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
FAILED = mavlink.MAV_RESULT_FAILED


def wait_until(pred, timeout: float, what: str, step: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(step)
    raise AssertionError(f"{what}: not within {timeout} s")


class DrainingGcs(Gcs):
    """A Gcs that empties its socket before every command: while a test
    waits on ground truth nobody reads it, its receive buffer fills with
    telemetry and the kernel would drop the ACK."""

    def command(self, *a, **kw):
        self.drain()
        return super().command(*a, **kw)


def gcs_of(fleet, i: int = 0) -> Gcs:
    g = DrainingGcs(fleet.vehicles[i].pymavlink_out)
    g.send_heartbeat()
    assert g.heartbeat(fleet.vehicles[i].sysid) is not None
    return g


def apm_mode(g: Gcs, sysid: int, mode: int) -> int:
    return g.command_result(sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, mode, 0, 0, 0, 0, 0))


def pos(fleet, sysid: int):
    return fleet.truth(sysid)["position_ned_m"]


def latlon(home, north: float, east: float) -> tuple[int, int]:
    lat = home.latitude * 1e-7 + north / M_PER_DEG_LAT
    lon = home.longitude * 1e-7 + east / (M_PER_DEG_LAT * math.cos(math.radians(home.latitude * 1e-7)))
    return round(lat * 1e7), round(lon * 1e7)


def home_of(g: Gcs, sysid: int):
    assert g.command_result(sysid, mavlink.MAV_CMD_REQUEST_MESSAGE,
                            (mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)) == ACCEPTED
    h = g.wait("HOME_POSITION", sysid=sysid, timeout=3)
    assert h is not None
    return h


def guided_goto(g: Gcs, sysid: int, home, north: float, east: float, alt: float) -> None:
    """MAVProxy's `guided`: MISSION_ITEM_INT with current = 2."""
    x, y = latlon(home, north, east)
    g.drain()
    with g.lock:
        g.m.mav.mission_item_int_send(sysid, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                      mavlink.MAV_CMD_NAV_WAYPOINT, 2, 1, 0, 0, 0, NAN, x, y, alt, 0)
    ack = g.wait("MISSION_ACK", sysid=sysid, timeout=3)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED, f"guided go-to: {ack}"


def apm_takeoff(fleet, g: Gcs, sysid: int, alt: float) -> None:
    assert apm_mode(g, sysid, GUIDED) == ACCEPTED
    assert g.arm(sysid) == ACCEPTED
    assert g.takeoff(sysid, alt) == ACCEPTED
    wait_until(lambda: pos(fleet, sysid)[2] < -(alt - 0.3), 30, f"takeoff to {alt} m")


@pytest.mark.mavswarm(scenario_text=APM_QUAD)
def test_ardupilot_rearmed_in_guided_stays_on_the_ground(mavswarm_fleet):
    """ArduCopter GUIDED on the ground holds the motors at ground idle
    until a takeoff: ArduCopter/mode_guided.cpp (pos_control_run and its
    kin return through is_disarmed_or_landed() → make_safe_ground_handling
    while land_complete is set; only a takeoff clears it). So after a
    guided flight and a landing, re-arming in GUIDED does not fly off to
    the old target, and the takeoff that follows is accepted."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        home = home_of(g, sysid)
        apm_takeoff(f, g, sysid, 5.0)
        guided_goto(g, sysid, home, 10.0, 0.0, 5.0)
        wait_until(lambda: abs(pos(f, sysid)[0] - 10.0) < 0.5, 30, "guided go-to 10 m north")
        assert apm_mode(g, sysid, LAND) == ACCEPTED
        wait_until(lambda: not f.truth(sysid)["armed"], 60, "landed and disarmed")
        assert apm_mode(g, sysid, GUIDED) == ACCEPTED
        assert g.arm(sysid) == ACCEPTED
        t_end = time.monotonic() + 4.0
        while time.monotonic() < t_end:
            d = pos(f, sysid)[2]
            assert d > -0.2, f"re-armed in GUIDED, it left the ground: {-d:.2f} m up"
            time.sleep(0.1)
        assert g.takeoff(sysid, 3.0) == ACCEPTED, "NAV_TAKEOFF after re-arming in GUIDED"
        wait_until(lambda: pos(f, sysid)[2] < -2.7, 30, "the takeoff after re-arming")
        n, e, _ = pos(f, sysid)
        assert math.hypot(n - 10.0, e) < 1.0, f"took off at {n:.1f} N {e:.1f} E, not where it landed"


@pytest.mark.mavswarm(scenario_text=APM_QUAD)
def test_ardupilot_takeoff_and_arming_follow_the_mode_rules(mavswarm_fleet):
    """ArduCopter: NAV_TAKEOFF only in a mode with a user takeoff (GUIDED,
    LOITER, POSHOLD: Mode::do_user_takeoff; ArduCopter/GCS_Mavlink.cpp
    answers FAILED otherwise), and no arming in LAND or RTL (their
    allows_arming() is false: AP_Arming_Copter, "Mode not armable")."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        assert g.arm(sysid) == ACCEPTED, "arming in STABILIZE"
        assert g.takeoff(sysid, 3.0) == FAILED, "takeoff in STABILIZE"
        time.sleep(1.0)
        assert pos(f, sysid)[2] > -0.2, "took off in STABILIZE"
        assert g.disarm(sysid) == ACCEPTED
        for mode in (LAND, RTL):
            assert apm_mode(g, sysid, mode) == ACCEPTED, f"mode {mode} on the ground"
            assert g.arm(sysid) == FAILED, f"armed in mode {mode}"
            assert not f.truth(sysid)["armed"]
        assert apm_mode(g, sysid, LOITER) == ACCEPTED
        assert g.arm(sysid) == ACCEPTED
        assert g.takeoff(sysid, 3.0) == ACCEPTED, "takeoff in LOITER"
        wait_until(lambda: pos(f, sysid)[2] < -2.7, 30, "LOITER takeoff")


@pytest.mark.mavswarm(scenario_text=APM_QUAD)
def test_ardupilot_guided_goto_flies_at_do_change_speed_facing_its_target(mavswarm_fleet):
    """ArduCopter: DO_CHANGE_SPEED sets the guided go-to's speed
    (ArduCopter/GCS_Mavlink.cpp, MAV_CMD_DO_CHANGE_SPEED →
    flightmode->set_speed_xy; mode_guided.cpp flies with wp_nav), and a
    go-to without a heading turns the vehicle towards its target
    (WP_YAW_BEHAVIOR 2, the default: AutoYaw LOOK_AT_NEXT_WP). Asked for
    3 m/s, a 40 m go-to east cruises at 3 +- 0.5 m/s, heading 90 deg."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        home = home_of(g, sysid)
        apm_takeoff(f, g, sysid, 5.0)
        assert g.command_result(sysid, mavlink.MAV_CMD_DO_CHANGE_SPEED, (1, 3.0, -1, 0, 0, 0, 0)) == ACCEPTED
        guided_goto(g, sysid, home, 0.0, 40.0, 5.0)
        speeds, headings = [], []

        def arrived():
            t = f.truth(sysid)
            e = t["position_ned_m"][1]
            if 10.0 < e < 30.0:
                speeds.append(math.hypot(*t["velocity_ned_mps"][:2]))
                headings.append(t["attitude_deg"][2])
            return abs(e - 40.0) < 1.0

        wait_until(arrived, 60, "go-to 40 m east")
        assert len(speeds) >= 10
        mid = sorted(speeds)[len(speeds) // 2]
        assert abs(mid - 3.0) <= 0.5, f"cruised at {mid:.2f} m/s, asked 3 m/s"
        assert max(speeds) < 3.6, f"up to {max(speeds):.2f} m/s"
        off = max(abs(math.remainder(h - 90.0, 360.0)) for h in headings)
        assert off < 10.0, f"heading up to {off:.0f} deg off the target's bearing"


@pytest.mark.mavswarm(scenario_text=APM_QUAD + "[[fleet]]\nparams = \"quad\"\n")
def test_flight_software_versions_are_each_flavors_own(mavswarm_fleet):
    """AUTOPILOT_VERSION.flight_sw_version: an ArduPilot version (4.x, as
    ArduPilot packs FW_MAJOR, FW_MINOR, FW_PATCH, FW_TYPE) for the
    ArduPilot flavour, PX4's 1.15 for PX4."""
    f = mavswarm_fleet
    want = {0: (4, 5), 1: (1, 15)}
    for i, v in enumerate(f.vehicles):
        with gcs_of(f, i) as g:
            assert g.command_result(v.sysid, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, (1, 0, 0, 0, 0, 0, 0)) \
                == ACCEPTED
            av = g.wait("AUTOPILOT_VERSION", sysid=v.sysid, timeout=3)
            assert av is not None
            major, minor = av.flight_sw_version >> 24, (av.flight_sw_version >> 16) & 0xFF
            assert (major, minor) == want[i], f"vehicle {i} ({v.flavor}) reports {major}.{minor}"
            assert av.flight_sw_version & 0xFF == 255, "an official release"


RALLY_SCENARIO = APM_QUAD


@pytest.mark.mavswarm(scenario_text=RALLY_SCENARIO, speed=3)
def test_ardupilot_rtl_goes_to_a_rally_point(mavswarm_fleet):
    """ArduCopter RTL returns to the nearest of home and the rally points
    (ArduCopter/mode_rtl.cpp: build_path → compute_return_target →
    AP_Rally::calc_best_rally_or_home_location, RALLY_INCL_HOME 1) and
    lands there. With a rally point 25 m north and the vehicle 20 m north
    of home, RTL lands on the rally point."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        home = home_of(g, sysid)
        x, y = latlon(home, 25.0, 0.0)
        g.drain()
        with g.lock:
            g.m.mav.mission_count_send(sysid, 1, 1, mavlink.MAV_MISSION_TYPE_RALLY)
        req = g.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST"), sysid=sysid, timeout=3)
        assert req is not None and req.seq == 0
        with g.lock:
            g.m.mav.mission_item_int_send(sysid, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                          mavlink.MAV_CMD_NAV_RALLY_POINT, 0, 1, 0, 0, 0, 0, x, y, 10.0,
                                          mavlink.MAV_MISSION_TYPE_RALLY)
        ack = g.wait("MISSION_ACK", sysid=sysid, timeout=3)
        assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED
        apm_takeoff(f, g, sysid, 5.0)
        guided_goto(g, sysid, home, 20.0, 0.0, 5.0)
        wait_until(lambda: abs(pos(f, sysid)[0] - 20.0) < 0.5, 30, "20 m north")
        assert apm_mode(g, sysid, RTL) == ACCEPTED
        wait_until(lambda: not f.truth(sysid)["armed"], 90, "landed and disarmed after RTL")
        n, e, _ = pos(f, sysid)
        assert math.hypot(n - 25.0, e) < 1.5, f"RTL landed at {n:.1f} N {e:.1f} E, not on the rally point"


GUSTY_FENCE = (
    "[spawn]\nstart_alt_m = 10.0\n"
    "[env]\ngust_std_mps = 2.0\ngust_tau_s = 1.0\n"
    '[[fence]]\ntype = "inclusion"\ncircle = { center_ned_m = [0.0, 0.0], radius_m = 20.0 }\n'
    '[[fleet]]\nparams = "quad"\n'
)


@pytest.mark.mavswarm(scenario_text=GUSTY_FENCE)
def test_a_breach_is_announced_once_while_holding_at_the_fence(mavswarm_fleet):
    """PX4 (GF_ACTION 2, Hold) sent to the edge of a 20 m inclusion circle
    in gusts: it breaches and holds there, wobbling across the edge. The
    breach is announced once, not at every crossing: PX4 holds clear of
    the fence (src/modules/navigator/geofence_breach_avoidance, GF_PREDICT)
    and announces a violation on its rising edge, ArduPilot clears a breach
    only inside FENCE_MARGIN (libraries/AC_Fence/AC_Fence.cpp)."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        home = home_of(g, sysid)
        lat, lon = latlon(home, 20.5, 0.0)
        res = g.command_result(sysid, mavlink.MAV_CMD_DO_REPOSITION,
                               (-1, 1, 0, NAN, lat * 1e-7, lon * 1e-7, HOME_AMSL + 10.0))
        assert res == ACCEPTED
        texts = []
        g.drain()
        t_end = time.monotonic() + 25.0
        while time.monotonic() < t_end:
            m = g.wait("STATUSTEXT", sysid=sysid, timeout=max(0.05, t_end - time.monotonic()))
            if m is not None and "geofence" in m.text.lower():
                texts.append(m.text)
        assert len(texts) == 1, f"breach announced {len(texts)} times: {texts}"
        n, e, _ = pos(f, sysid)
        assert 15.0 < math.hypot(n, e) < 25.0, f"not holding near the fence: {n:.1f} N {e:.1f} E"


@pytest.mark.mavswarm(scenario_text=APM_QUAD + "[[fleet]]\nparams = \"quad\"\n")
def test_ekf_status_as_each_autopilot_sends_it(mavswarm_fleet):
    """ArduPilot streams EKF_STATUS_REPORT from its EKF3 filter status
    (AP_NavEKF3_Outputs.cpp, send_status_report): attitude, velocities,
    relative and absolute horizontal position, vertical position and
    their predictions (831), what DroneKit's is_armable and ekf_ok read.
    PX4 sends no EKF_STATUS_REPORT (an ardupilotmega message) but
    ESTIMATOR_STATUS with the same solution flags
    (src/modules/mavlink/streams/ESTIMATOR_STATUS.hpp)."""
    f = mavswarm_fleet
    apm, px4 = f.vehicles
    with gcs_of(f, 0) as g:
        r = g.wait("EKF_STATUS_REPORT", sysid=apm.sysid, timeout=5)
        assert r is not None, "ArduPilot sends no EKF_STATUS_REPORT"
        assert r.flags == 831, f"EKF_STATUS_REPORT flags {r.flags}"
        assert r.velocity_variance < 0.5 and r.pos_horiz_variance < 0.5
    with gcs_of(f, 1) as g:
        e = g.wait("ESTIMATOR_STATUS", sysid=px4.sysid, timeout=5)
        assert e is not None and e.flags == 831, f"ESTIMATOR_STATUS {e}"
        assert g.wait("EKF_STATUS_REPORT", sysid=px4.sysid, timeout=3) is None, "PX4 sent EKF_STATUS_REPORT"


@pytest.mark.mavswarm(scenario_text=APM_QUAD)
def test_ardupilot_mission_has_home_at_item_0_and_asks_legacy_clients_with_mission_request(mavswarm_fleet):
    """ArduPilot's mission always holds home as item 0
    (AP_Mission::read_cmd_from_storage: index 0 is the current home), so an
    empty mission counts 1 and item 0 downloads as home; and a client that
    answers only the legacy MISSION_REQUEST (DroneKit) gets its upload
    requested that way (MissionItemProtocol::queued_request_send sends
    MISSION_REQUEST)."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        home = home_of(g, sysid)
        with g.lock:
            g.m.mav.mission_request_list_send(sysid, 1, 0)
        c = g.wait("MISSION_COUNT", sysid=sysid, timeout=3)
        assert c is not None and c.count == 1, f"empty mission count: {c}"
        with g.lock:
            g.m.mav.mission_request_send(sysid, 1, 0, 0)
        it = g.wait("MISSION_ITEM", sysid=sysid, timeout=3)
        assert it is not None and it.seq == 0 and it.command == mavlink.MAV_CMD_NAV_WAYPOINT
        # MISSION_ITEM carries degrees in float32 (about 4e-6 degrees here).
        assert abs(it.x - home.latitude * 1e-7) < 1e-5 and abs(it.y - home.longitude * 1e-7) < 1e-5
        assert abs(it.z - home.altitude * 1e-3) < 0.1 and it.frame == mavlink.MAV_FRAME_GLOBAL
        # A legacy upload: answer only MISSION_REQUEST, with MISSION_ITEM.
        items = [it]
        x, y = latlon(home, 10.0, 0.0)
        items.append(mavlink.MAVLink_mission_item_message(
            sysid, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1,
            0, 0, 0, 0, x * 1e-7, y * 1e-7, 5.0))
        with g.lock:
            g.m.mav.mission_count_send(sysid, 1, len(items), 0)
        answered = []
        t_end = time.monotonic() + 10
        result = None
        while time.monotonic() < t_end and result is None:
            m = g.wait(("MISSION_REQUEST", "MISSION_ACK"), sysid=sysid, timeout=1)
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                result = m.type
                break
            answered.append(m.seq)
            item = items[m.seq]
            item.target_system, item.target_component, item.seq = sysid, 1, m.seq
            with g.lock:
                g.m.mav.send(item)
        assert result == mavlink.MAV_MISSION_ACCEPTED, f"legacy upload: ACK {result}, requests answered {answered}"
        with g.lock:
            g.m.mav.mission_request_list_send(sysid, 1, 0)
        c = g.wait("MISSION_COUNT", sysid=sysid, timeout=3)
        assert c is not None and c.count == 2
