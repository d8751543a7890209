"""A fixed-wing plane over pymavlink: runway takeoff, a global position
500 m away flown to and orbited at the commanded altitude, and an attitude
target's bank followed. Runs in real time (about 80 s)."""

from __future__ import annotations

import math
import time

from pymavlink import mavutil

from conftest import start_fleet

PX4_AUTO_LOITER = (4 << 16) | (3 << 24)
PX4_OFFBOARD_MAIN = 6
EARTH_R = 6_371_000.0
LOITER_RADIUS_M = 100.0  # params/plane.toml control.loiter_radius_m


class Gcs:
    """A pymavlink connection that keeps sending a GCS HEARTBEAT at 1 Hz, as
    a ground station does (the vehicle forgets silent peers)."""

    def __init__(self, conn):
        self.conn = conn
        self.mav = conn.mav
        self.last_hb = 0.0

    def heartbeat(self):
        now = time.monotonic()
        if now - self.last_hb >= 1.0:
            self.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self.last_hb = now

    def recv_match(self, **kw):
        self.heartbeat()
        return self.conn.recv_match(**kw)

    def close(self):
        self.conn.close()


def connect(port: int):
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None and hb.get_srcComponent() == 1:
            return Gcs(conn), hb
    raise AssertionError("no HEARTBEAT from the plane")


def command(conn, sysid: int, cmd: int, *params: float) -> int:
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(sysid, 1, cmd, 0, *p)
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline:
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if ack is not None and ack.command == cmd:
            return ack.result
    raise AssertionError(f"no ACK for command {cmd}")


def offset(lat: float, lon: float, north_m: float, east_m: float) -> tuple[float, float]:
    dlat = math.degrees(north_m / EARTH_R)
    dlon = math.degrees(east_m / (EARTH_R * math.cos(math.radians(lat))))
    return lat + dlat, lon + dlon


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    n = math.radians(lat2 - lat1) * EARTH_R
    e = math.radians(lon2 - lon1) * EARTH_R * math.cos(math.radians(lat1))
    return math.hypot(n, e)


def test_plane_takeoff_orbit_and_attitude_target():
    with start_fleet(["--fleet", "plane:1"]) as fleet:
        v = fleet.vehicles[0]
        assert v.type == "fixed_wing"
        conn, hb = connect(v.gcs_local)
        assert hb.type == mavutil.mavlink.MAV_TYPE_FIXED_WING
        sysid = v.sysid

        assert command(conn, sysid, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        assert command(conn, sysid, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 40.0) == 0

        # Takeoff roll, climb-out, then AUTO.LOITER at 40 m.
        deadline = time.monotonic() + 45
        pos = None
        loiter = False
        while time.monotonic() < deadline:
            m = conn.recv_match(type=["GLOBAL_POSITION_INT", "HEARTBEAT"], blocking=True, timeout=1)
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                loiter = m.custom_mode == PX4_AUTO_LOITER
            elif m.get_type() == "GLOBAL_POSITION_INT":
                pos = m
            if loiter and pos is not None and abs(pos.relative_alt / 1000 - 40) < 3:
                break
        assert loiter, "takeoff did not end in AUTO.LOITER"
        assert pos is not None and abs(pos.relative_alt / 1000 - 40) < 3

        # A global position 500 m east of here, 60 m above home.
        lat0, lon0 = pos.lat / 1e7, pos.lon / 1e7
        tlat, tlon = offset(lat0, lon0, 0.0, 500.0)
        alt_rel = 60.0
        mask = 0b0000_1111_1111_1000  # position only

        def send_target():
            conn.mav.set_position_target_global_int_send(
                0, sysid, 1, mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask,
                int(round(tlat * 1e7)), int(round(tlon * 1e7)), alt_rel, 0, 0, 0, 0, 0, 0, 0, 0,
            )

        for _ in range(6):
            send_target()
            time.sleep(0.2)
        assert command(conn, sysid, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 1, PX4_OFFBOARD_MAIN, 0) == 0

        # Fly there and orbit: once on the circle (within 3 m), stay within
        # 5 m of the radius and of the altitude for 12 s.
        deadline = time.monotonic() + 60
        last_send = 0.0
        on_orbit_since = None
        worst = 0.0
        done = False
        while time.monotonic() < deadline and not done:
            now = time.monotonic()
            if now - last_send > 0.2:
                send_target()
                last_send = now
            m = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.3)
            if m is None:
                continue
            r_err = distance_m(tlat, tlon, m.lat / 1e7, m.lon / 1e7) - LOITER_RADIUS_M
            a_err = m.relative_alt / 1000 - alt_rel
            err = max(abs(r_err), abs(a_err))
            if on_orbit_since is None:
                # On the orbit once well inside the tolerance; the capture
                # converges from outside without overshoot.
                if err < 3.0:
                    on_orbit_since = now
                    worst = err
            else:
                worst = max(worst, err)
                if now - on_orbit_since > 12.0:
                    done = True
        assert on_orbit_since is not None, "never reached the orbit"
        assert done, "orbit not held long enough"
        print(f"orbit: worst radius/altitude error {worst:.2f} m over 12 s")
        assert worst < 5.0, f"orbit error {worst:.2f} m"

        # SET_ATTITUDE_TARGET: 30° right bank, 3° nose up, 70 % thrust.
        roll, pitch = math.radians(30), math.radians(3)
        cr, sr, cp, sp = math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2)
        q = [cr * cp, sr * cp, cr * sp, -sr * sp]
        deadline = time.monotonic() + 10
        rolls = []
        last_send = 0.0
        while time.monotonic() < deadline:
            now = time.monotonic()
            if now - last_send > 0.1:
                conn.mav.set_attitude_target_send(0, sysid, 1, 0b0000_0111, q, 0, 0, 0, 0.7)
                last_send = now
            m = conn.recv_match(type="ATTITUDE", blocking=True, timeout=0.2)
            if m is not None and deadline - now < 3.0:
                rolls.append(math.degrees(m.roll))
        assert rolls, "no ATTITUDE"
        worst_bank = max(abs(r - 30.0) for r in rolls)
        print(f"attitude target: bank {sum(rolls) / len(rolls):.2f}° (worst error {worst_bank:.2f}°)")
        assert worst_bank < 3.0, f"bank error {worst_bank:.2f}°"

        hud = conn.recv_match(type="VFR_HUD", blocking=True, timeout=2)
        assert hud is not None and hud.airspeed > 10.0
        conn.close()
