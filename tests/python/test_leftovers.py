"""Behaviours built earlier without a test of their own, each against the
real binary and judged by ground truth (the control endpoint): PX4's
stick modes (POSCTL's centred-stick hold, ALTCTL), the stick-loss
failsafe, the plane's DO_ORBIT, MANUAL_CONTROL buttons (ignored, as both
autopilots ignore them from MAVLink), and the position-loss parameters
COM_POS_FS_DELAY and FS_EKF_ACTION.

Ports: picked free by the plugin (pytest.ini's mavswarm_port_range)."""

from __future__ import annotations

import math
import threading
import time

import pytest

from helpers import NAN, Gcs, encode_bytewise_int, mavlink

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
PX4_ALTCTL, PX4_POSCTL, PX4_AUTO = 2, 3, 4
PX4_SUB_RTL, PX4_SUB_LAND = 5, 6
HOME_LAT, HOME_LON, HOME_AMSL = 47.397742, 8.545594, 488.0
M_PER_DEG_LAT = 111_320.0


def wait_until(pred, timeout: float, what: str, step: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(step)
    raise AssertionError(f"{what}: not within {timeout} s")


class DrainingGcs(Gcs):
    def command(self, *a, **kw):
        self.drain()
        return super().command(*a, **kw)


def sample_sim(f, seconds: float, every_s: float, read):
    """`read()` every `every_s` simulated seconds for `seconds` simulated
    seconds: the samples of a flight judged in simulated time, however
    fast the fleet runs (the plane tests run at --speed 4)."""
    out = []
    end = f.sim_time_s() + seconds
    while f.sim_time_s() < end:
        out.append(read())
        f.wait_sim(every_s)
    return out


def gcs_of(fleet, i: int = 0) -> DrainingGcs:
    g = DrainingGcs(fleet.vehicles[i].pymavlink_out)
    g.send_heartbeat()
    assert g.heartbeat(fleet.vehicles[i].sysid) is not None
    return g


class Sticks:
    """Streams MANUAL_CONTROL at 20 Hz from a thread (x pitch, y roll, z
    throttle 0…1000, r yaw; `buttons`), changeable while it runs."""

    def __init__(self, g: Gcs, sysid: int, x=0, y=0, z=500, r=0, buttons=0):
        self.g, self.sysid = g, sysid
        self.axes = [x, y, z, r]
        self.buttons = buttons
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self.stop.is_set():
            x, y, z, r = self.axes
            with self.g.lock:
                self.g.m.mav.manual_control_send(self.sysid, x, y, z, r, self.buttons)
            self.stop.wait(0.05)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(timeout=2)


def pos(f, sysid):
    return f.truth(sysid)["position_ned_m"]


def px4_mode(g: Gcs, sysid: int, main: int, sub: int = 0) -> int:
    return g.command_result(sysid, mavlink.MAV_CMD_DO_SET_MODE, (1, main, sub, 0, 0, 0, 0))


def set_param(g: Gcs, sysid: int, name: str, value: float, ptype: int, px4: bool = True):
    wire = encode_bytewise_int(int(value)) if px4 and ptype != mavlink.MAV_PARAM_TYPE_REAL32 else value
    g.drain()
    with g.lock:
        g.m.mav.param_set_send(sysid, 1, name.encode(), wire, ptype)
    pv = g.wait("PARAM_VALUE", cond=lambda m: m.param_id == name, sysid=sysid, timeout=3)
    assert pv is not None, f"no PARAM_VALUE for {name}"
    return pv


def take_off(f, g: Gcs, sysid: int, alt: float = 5.0) -> None:
    assert g.arm(sysid) == ACCEPTED
    assert g.takeoff(sysid, alt) == ACCEPTED
    wait_until(lambda: pos(f, sysid)[2] < -(alt - 0.3), 30, f"takeoff to {alt} m")
    time.sleep(1.0)


def mode_now(f, sysid) -> str:
    return f.truth(sysid)["mode"]


@pytest.mark.mavswarm(fleet=["quad:1"])
def test_px4_posctl_holds_with_centred_sticks_and_altctl_holds_altitude(mavswarm_fleet):
    """PX4 POSCTL (FlightTaskManualPosition): centred sticks lock the
    position; a full forward stick flies forward and, centred again, the
    vehicle brakes and holds where it stopped. ALTCTL
    (FlightTaskManualAltitude): throttle above centre climbs, centred holds
    the altitude."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        take_off(f, g, sysid, 5.0)
        with Sticks(g, sysid) as s:
            time.sleep(0.5)
            assert px4_mode(g, sysid, PX4_POSCTL) == ACCEPTED
            p0 = pos(f, sysid)
            time.sleep(5.0)
            p1 = pos(f, sysid)
            drift = math.dist(p0, p1)
            assert drift < 0.5, f"centred sticks in POSCTL drifted {drift:.2f} m"
            s.axes = [1000, 0, 500, 0]
            time.sleep(3.0)
            s.axes = [0, 0, 500, 0]
            wait_until(lambda: math.hypot(*f.truth(sysid)["velocity_ned_mps"][:2]) < 0.2, 10, "braked")
            stop = pos(f, sysid)
            assert stop[0] - p1[0] > 5.0, f"forward stick moved {stop[0] - p1[0]:.1f} m north"
            time.sleep(3.0)
            held = pos(f, sysid)
            assert math.dist(stop, held) < 0.5, f"did not hold where it stopped: {math.dist(stop, held):.2f} m"
            assert px4_mode(g, sysid, PX4_ALTCTL) == ACCEPTED
            d0 = pos(f, sysid)[2]
            s.axes = [0, 0, 800, 0]
            time.sleep(3.0)
            s.axes = [0, 0, 500, 0]
            wait_until(lambda: abs(f.truth(sysid)["velocity_ned_mps"][2]) < 0.15, 10, "climb stopped")
            time.sleep(1.5)  # the altitude lock engages as the climb winds down
            d1 = pos(f, sysid)[2]
            assert d0 - d1 > 1.5, f"throttle up climbed only {d0 - d1:.2f} m in ALTCTL"
            time.sleep(3.0)
            d2 = pos(f, sysid)[2]
            assert abs(d2 - d1) < 0.3, f"centred throttle did not hold the altitude: {d2 - d1:+.2f} m"


@pytest.mark.mavswarm(fleet=["quad:1"])
def test_px4_stick_loss_failsafe_returns(mavswarm_fleet):
    """PX4 NAV_RCL_ACT 2 (Return): in POSCTL, sticks that stop for
    COM_RC_LOSS_T switch to RTL (commander's manual-control-lost
    failsafe)."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        set_param(g, sysid, "NAV_RCL_ACT", 2, mavlink.MAV_PARAM_TYPE_INT32)
        take_off(f, g, sysid, 5.0)
        with Sticks(g, sysid):
            time.sleep(0.5)
            assert px4_mode(g, sysid, PX4_POSCTL) == ACCEPTED
            time.sleep(1.0)
            assert mode_now(f, sysid) == "poshold"
        wait_until(lambda: mode_now(f, sysid) == "returntolaunch", 5, "RTL after the sticks stopped")


@pytest.mark.mavswarm(fleet=["quad:1"], scenario_text='[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n')
def test_manual_control_buttons_arm_nothing_and_switch_nothing(mavswarm_fleet):
    """MANUAL_CONTROL buttons from MAVLink change nothing: PX4 takes
    switches (arm, return, kill…) only from an RC source
    (src/modules/manual_control/ManualControl.cpp, processSwitches), and
    ArduCopter maps joystick buttons only in ArduSub. Every button held
    for 3 s on both flavours: still disarmed, same mode, on the ground."""
    f = mavswarm_fleet
    for i, v in enumerate(f.vehicles):
        with gcs_of(f, i) as g:
            before = mode_now(f, v.sysid)
            with Sticks(g, v.sysid, buttons=0xFFFF):
                time.sleep(3.0)
            t = f.truth(v.sysid)
            assert not t["armed"] and t["mode"] == before and t["position_ned_m"][2] > -0.2, f"{v.flavor}: {t}"


PLANE_AIRBORNE = '[spawn]\nstart_alt_m = 60.0\n[[fleet]]\nparams = "plane"\n'


@pytest.mark.mavswarm(scenario_text=PLANE_AIRBORNE, speed=4)
def test_plane_do_orbit_circles_the_centre(mavswarm_fleet):
    """PX4 fixed wing DO_ORBIT (navigator: the loiter of an orbit command,
    FixedWingModeManager): radius 80 m around a point 150 m north, at
    60 m: after settling it stays within 10 m of the circle and goes
    round."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        clat = HOME_LAT + 150.0 / M_PER_DEG_LAT
        res = g.command_result(sysid, mavlink.MAV_CMD_DO_ORBIT, (80.0, NAN, 0, NAN, clat, HOME_LON, HOME_AMSL + 60.0))
        assert res == ACCEPTED, f"DO_ORBIT: {res}"
        f.wait_sim(40.0)
        pts = sample_sim(f, 15.0, 0.2, lambda: pos(f, sysid))
        radii = [math.hypot(n - 150.0, e) for n, e, _ in pts]
        angles = [math.atan2(e, n - 150.0) for n, e, _ in pts]
        assert all(abs(r - 80.0) < 10.0 for r in radii), f"radius {min(radii):.0f} .. {max(radii):.0f} m"
        swept = sum(abs(math.remainder(b - a, math.tau)) for a, b in zip(angles, angles[1:]))
        assert math.degrees(swept) > 45.0, f"swept {math.degrees(swept):.0f} deg in 15 s"


@pytest.mark.mavswarm(scenario_text='[spawn]\nstart_alt_m = 5\n[[fleet]]\nparams = "quad"\n')
def test_com_pos_fs_delay_sets_when_the_position_loss_failsafe_acts(mavswarm_fleet):
    """PX4 COM_POS_FS_DELAY (commander: the delay before the
    position-loss failsafe): set to 4 s, a GPS failure leaves the hover
    alone for 4 s, then it descends (AUTO.LAND)."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        pv = set_param(g, sysid, "COM_POS_FS_DELAY", 4, mavlink.MAV_PARAM_TYPE_INT32)
        assert pv.param_type == mavlink.MAV_PARAM_TYPE_INT32
        f.control.inject_fault(sysid, "gps", "off")
        t0 = time.monotonic()
        time.sleep(2.5)
        assert mode_now(f, sysid) == "hold", f"acted before COM_POS_FS_DELAY: {mode_now(f, sysid)}"
        wait_until(lambda: mode_now(f, sysid) == "land", 5, "descend after COM_POS_FS_DELAY")
        assert time.monotonic() - t0 > 3.5


@pytest.mark.mavswarm(scenario_text='[spawn]\nstart_alt_m = 5\n[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n')
def test_fs_ekf_action_2_holds_altitude_instead_of_landing(mavswarm_fleet):
    """ArduCopter FS_EKF_ACTION (ArduCopter/ekf_check.cpp,
    failsafe_ekf_event): 1 lands, 2 switches to ALT_HOLD, flown here as
    Hold without a position (level, altitude kept). Set to 2, a GPS
    failure keeps the altitude."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    with gcs_of(f) as g:
        pv = set_param(g, sysid, "FS_EKF_ACTION", 2, mavlink.MAV_PARAM_TYPE_INT8, px4=False)
        assert pv.param_value == 2
        f.control.inject_fault(sysid, "gps", "off")
        wait_until(lambda: mode_now(f, sysid) == "hold", 5, "the EKF failsafe's AltHold")
        time.sleep(3.0)
        assert mode_now(f, sysid) == "hold" and pos(f, sysid)[2] < -4.0, f"{f.truth(sysid)}"


def circle_fit(points):
    """The centre and radius of the least-squares circle through `points`
    (north, east): Kåsa's algebraic fit."""
    n = len(points)
    sx = sum(p[0] for p in points) / n
    sy = sum(p[1] for p in points) / n
    u = [(p[0] - sx, p[1] - sy) for p in points]
    suu = sum(a * a for a, _ in u)
    svv = sum(b * b for _, b in u)
    suv = sum(a * b for a, b in u)
    suuu = sum(a ** 3 for a, _ in u)
    svvv = sum(b ** 3 for _, b in u)
    suvv = sum(a * b * b for a, b in u)
    svuu = sum(b * a * a for a, b in u)
    det = suu * svv - suv * suv
    uc = (0.5 * (suuu + suvv) * svv - 0.5 * (svvv + svuu) * suv) / det
    vc = (0.5 * (svvv + svuu) * suu - 0.5 * (suuu + suvv) * suv) / det
    r = math.sqrt(uc * uc + vc * vc + (suu + svv) / n)
    return (sx + uc, sy + vc), r


@pytest.mark.mavswarm(fleet=["rover:1", "boat:1"])
def test_rover_and_boat_steer_on_their_estimate(mavswarm_fleet):
    """A rover's and a boat's autopilot steer on the position they believe,
    as every autopilot does (PX4's rover and boat position controllers read
    vehicle_local_position, the estimate). With a GPS that reads 20 m north
    (the `wrong` fault), a reposition 30 m north of the spawn point ends,
    in truth, 10 m north of it."""
    f = mavswarm_fleet
    for i, v in enumerate(f.vehicles):
        with gcs_of(f, i) as g:
            n0, e0, _ = pos(f, v.sysid)
            f.control.inject_fault(v.sysid, "gps", "wrong")
            time.sleep(1.0)
            assert g.arm(v.sysid) == ACCEPTED
            lat = HOME_LAT + (n0 + 30.0) / M_PER_DEG_LAT
            lon = HOME_LON + e0 / (M_PER_DEG_LAT * math.cos(math.radians(HOME_LAT)))
            res = g.command_result(v.sysid, mavlink.MAV_CMD_DO_REPOSITION, (-1, 1, 0, NAN, lat, lon, HOME_AMSL))
            assert res == ACCEPTED, f"{v.type}: DO_REPOSITION {res}"
    for v in f.vehicles:
        wait_until(lambda: math.hypot(*f.truth(v.sysid)["velocity_ned_mps"][:2]) < 0.1
                   and pos(f, v.sysid)[0] > 5.0, 90, f"{v.type} stopped")
    for v in f.vehicles:
        n, _, _ = pos(f, v.sysid)
        assert abs(n - 10.0) < 2.5, f"{v.type} stopped {n:.1f} m north in truth, expected 10 (30 believed)"


PLANE_LOITER = '[spawn]\nstart_alt_m = 80.0\n[[fleet]]\nparams = "plane"\n'


@pytest.mark.mavswarm(scenario_text=PLANE_LOITER, speed=4)
def test_a_plane_loiters_on_its_estimate(mavswarm_fleet):
    """A plane's loiter circles the point it believes it holds: with a GPS
    reading 20 m north, the circle flown in truth is centred 20 m south
    of the hold point (PX4's FixedWingModeManager flies on
    vehicle_local_position)."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    f.wait_sim(20.0)
    f.control.inject_fault(sysid, "gps", "wrong")
    f.wait_sim(25.0)
    pts = [(n, e) for n, e, _ in sample_sim(f, 45.0, 0.25, lambda: pos(f, sysid))]
    (cn, ce), r = circle_fit(pts)
    assert abs(cn + 20.0) < 4.0 and abs(ce) < 4.0, f"circle centred {cn:.1f} N {ce:.1f} E (radius {r:.0f} m)"


@pytest.mark.mavswarm(scenario_text=PLANE_LOITER, speed=4)
def test_a_plane_without_gps_circles_at_px4s_fixed_bank(mavswarm_fleet):
    """PX4's fixed-wing GPS failure (navigator/gpsfailure.cpp): without a
    position the plane circles at the fixed bank FW_GPSF_R (15 deg),
    holding its altitude, rather than loitering round a point it cannot
    find."""
    f = mavswarm_fleet
    sysid = f.vehicles[0].sysid
    f.wait_sim(5.0)
    f.control.inject_fault(sysid, "gps", "off")
    f.wait_sim(15.0)
    truths = sample_sim(f, 20.0, 0.25, lambda: f.truth(sysid))
    rolls = [t["attitude_deg"][0] for t in truths]
    yaws = [math.radians(t["attitude_deg"][2]) for t in truths]
    alts = [-t["position_ned_m"][2] for t in truths]
    assert all(abs(r - 15.0) < 3.0 for r in rolls), f"bank {min(rolls):.1f} .. {max(rolls):.1f} deg"
    assert max(alts) - min(alts) < 10.0 and min(alts) > 60.0, f"altitude {min(alts):.0f} .. {max(alts):.0f} m"
    turned = sum(math.remainder(b - a, math.tau) for a, b in zip(yaws, yaws[1:]))
    assert math.degrees(turned) > 90.0, f"turned {math.degrees(turned):.0f} deg right in 20 s"
