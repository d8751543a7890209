"""Ground and surface vehicles against the real binary with pymavlink: a
rover and a boat each drive to a point 100 m away; a quadrotor returns to a
moving rover, lands on its deck and is carried along."""

from __future__ import annotations

import math
import time

from pymavlink import mavutil

from conftest import start_fleet

PX4_OFFBOARD = 6
POS_ONLY = 0b0000_1111_1111_1000  # use x, y, z only
VEL_ONLY = 0b0000_1111_1100_0111  # use vx, vy, vz only


def connect(vehicle):
    # The API link (PX4's offboard port, 14540 by default): offboard
    # control reads LOCAL_POSITION_NED at PX4's onboard 30 Hz there (the
    # GCS link streams it at PX4's normal 1 Hz).
    m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{vehicle.api_local}", source_system=255)
    m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    assert hb is not None, "no HEARTBEAT"
    m.target_system = vehicle.sysid
    m.target_component = 1
    return m, hb


def command(m, cmd, *params, timeout=5.0):
    p = list(params) + [0.0] * (7 - len(params))
    # Drop the telemetry backlog first, so the ACK is not behind it.
    while m.recv_match(blocking=False) is not None:
        pass
    m.mav.command_long_send(m.target_system, 1, cmd, 0, *p)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if ack is not None and ack.command == cmd:
            return ack.result
    raise AssertionError(f"no COMMAND_ACK for {cmd}")


def setpoint(m, x=0.0, y=0.0, vx=0.0, vy=0.0, velocity=False):
    m.mav.set_position_target_local_ned_send(
        0, m.target_system, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED,
        VEL_ONLY if velocity else POS_ONLY, x, y, 0.0, vx, vy, 0.0, 0, 0, 0, 0, 0)


def latest(m, kind, timeout=2.0):
    """A current message of `kind`. Sends the GCS
    heartbeat at 1 Hz on the way, as a GCS does (peers that fall silent are
    dropped by the vehicle)."""
    now = time.monotonic()
    if now - getattr(m, "last_gcs_heartbeat", 0.0) > 1.0:
        m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        m.last_gcs_heartbeat = now
    # A full socket buffer holds old datagrams: drain it, then take the next
    # message of this kind, which was sent after the drain.
    while m.recv_match(blocking=False) is not None:
        pass
    last = m.recv_match(type=kind, blocking=True, timeout=timeout)
    assert last is not None, f"no {kind}"
    return last


def position(m):
    return latest(m, "LOCAL_POSITION_NED")


def start_offboard(m, **sp):
    for _ in range(5):
        setpoint(m, **sp)
        time.sleep(0.05)
    assert command(m, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert command(m, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 1, PX4_OFFBOARD, 0) == 0


SCENARIO_RB = """
[[fleet]]
params = "rover"
positions_ned_m = [[0.0, 0.0]]

[[fleet]]
params = "boat"
positions_ned_m = [[0.0, 20.0]]
"""


def test_rover_and_boat_reach_a_point_100_m_away():
    with start_fleet([], scenario=SCENARIO_RB) as fleet:
        rover, boat = fleet.vehicles
        assert rover.type == "ground_rover" and boat.type == "surface_boat"
        links = []
        for v, expect_type in ((rover, mavutil.mavlink.MAV_TYPE_GROUND_ROVER), (boat, mavutil.mavlink.MAV_TYPE_SURFACE_BOAT)):
            m, hb = connect(v)
            assert hb.type == expect_type
            start = position(m)
            links.append((v, m, (start.x + 100.0, start.y)))
        # Start both while keeping both setpoint streams alive (PX4's
        # offboard-loss failsafe holds after 1 s without setpoints).
        for _, m, goal in links:
            for _ in range(5):
                for _, m2, g2 in links:
                    setpoint(m2, x=g2[0], y=g2[1])
                time.sleep(0.05)
            assert command(m, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
            assert command(m, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 1, PX4_OFFBOARD, 0) == 0
        done = {}
        deadline = time.monotonic() + 75.0
        while len(done) < 2 and time.monotonic() < deadline:
            for v, m, goal in links:
                if v.sysid in done:
                    setpoint(m, x=goal[0], y=goal[1])
                    continue
                setpoint(m, x=goal[0], y=goal[1])
                p = position(m)
                err = math.hypot(p.x - goal[0], p.y - goal[1])
                if err < 2.0 and math.hypot(p.vx, p.vy) < 0.3:
                    done[v.sysid] = (err, p.time_boot_ms / 1000.0)
            time.sleep(0.1)
        assert len(done) == 2, f"reached: {done}"
        for sysid, (err, t) in done.items():
            print(f"vehicle {sysid}: within {err:.2f} m of the goal at t {t:.1f} s")


# One local frame for both (the test compares their LOCAL_POSITION_NED).
SCENARIO_BASE = """
[spawn]
local_origin = "fleet"

[[fleet]]
params = "rover"
positions_ned_m = [[0.0, 0.0]]

[[fleet]]
params = "quad"
positions_ned_m = [[0.0, 5.0]]
start_alt_m = 8.0
"""


def test_quad_returns_to_moving_rover_lands_and_is_carried():
    with start_fleet([], scenario=SCENARIO_BASE) as fleet:
        rover, quad = fleet.vehicles
        r, _ = connect(rover)
        q, _ = connect(quad)
        # The base is set over MAVLink: DO_FOLLOW, param1 = the base's sysid
        # (a scenario can also set it: `base = 0` on the quad's entry).
        assert command(q, mavutil.mavlink.MAV_CMD_DO_FOLLOW, rover.sysid) == 0
        assert command(r, mavutil.mavlink.MAV_CMD_DO_FOLLOW, quad.sysid) == mavutil.mavlink.MAV_RESULT_UNSUPPORTED
        start_offboard(r, vx=2.0, velocity=True)
        t_end = time.monotonic() + 3.0
        while time.monotonic() < t_end:
            setpoint(r, vx=2.0, velocity=True)
            time.sleep(0.1)
        assert command(q, mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH) == 0
        landed = None
        deadline = time.monotonic() + 45.0
        while landed is None and time.monotonic() < deadline:
            setpoint(r, vx=2.0, velocity=True)
            s = latest(q, "EXTENDED_SYS_STATE")
            if s.landed_state == mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND:
                landed = position(q)
            time.sleep(0.05)
        assert landed is not None, "the quad did not land"
        rp = position(r)
        off = (landed.x - rp.x, landed.y - rp.y)
        print(f"landed at z {landed.z:.2f} m, {math.hypot(*off):.2f} m from the rover")
        assert math.hypot(*off) < 1.0
        assert abs(landed.z - (rp.z - 0.3)) < 0.1, "on the deck"
        # Carried along: 5 s later both moved ~10 m and the offset held.
        t_end = time.monotonic() + 5.0
        while time.monotonic() < t_end:
            setpoint(r, vx=2.0, velocity=True)
            time.sleep(0.1)
        q2, r2 = position(q), position(r)
        assert q2.x - landed.x > 7.0, f"quad moved {q2.x - landed.x:.1f} m"
        assert math.hypot(q2.x - r2.x, q2.y - r2.y) < 1.5


SCENARIO_AP = """
[[fleet]]
params = "rover"
flavor = "ardupilot"
positions_ned_m = [[0.0, 0.0]]

[[fleet]]
params = "boat"
flavor = "ardupilot"
positions_ned_m = [[0.0, 20.0]]
"""


def test_ardupilot_rover_modes_and_ground_rules():
    with start_fleet([], scenario=SCENARIO_AP) as fleet:
        for v in fleet.vehicles:
            m, hb = connect(v)
            assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
            assert hb.custom_mode == 0, "starts in MANUAL (INITIAL_MODE)"
            assert command(m, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
            assert command(m, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5) == mavutil.mavlink.MAV_RESULT_DENIED
            assert command(m, mavutil.mavlink.MAV_CMD_NAV_LAND) == mavutil.mavlink.MAV_RESULT_DENIED
            for number in (15, 11, 4):  # GUIDED, RTL, HOLD
                assert command(m, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 1, number) == 0
                deadline = time.monotonic() + 3.0
                seen = None
                while time.monotonic() < deadline:
                    hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
                    if hb is not None and hb.custom_mode == number:
                        seen = hb
                        break
                assert seen is not None, f"{v.type}: mode {number} not reported"
                assert seen.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            s = latest(m, "EXTENDED_SYS_STATE")
            assert s.landed_state == mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND
