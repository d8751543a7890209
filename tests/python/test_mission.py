"""Mission protocol and execution against the real binary, with pymavlink.

Upload with MAVWPLoader answering MISSION_REQUEST_INT, download with both
MISSION_REQUEST_INT and legacy MISSION_REQUEST, set current (in range and
out of range), start (PX4: DO_SET_MODE 4/4; ArduPilot: mode AUTO and
MISSION_START) and fly to completion.
"""

from __future__ import annotations

import math
import time

from pymavlink import mavutil, mavwp

from conftest import start_fleet

HOME_LAT, HOME_LON, HOME_ALT = 47.397742, 8.545594, 488.0
M_PER_DEG_LAT = 111_195.0
M_PER_DEG_LON = 111_195.0 * math.cos(math.radians(HOME_LAT))
ML = mavutil.mavlink

PX4_HOLD = (4 << 16) | (3 << 24)
PX4_MISSION = (4 << 16) | (4 << 24)
APM_AUTO = 3


def latlon_e7(north_m: float, east_m: float) -> tuple[int, int]:
    return (
        round((HOME_LAT + north_m / M_PER_DEG_LAT) * 1e7),
        round((HOME_LON + east_m / M_PER_DEG_LON) * 1e7),
    )


def connect(port: int):
    m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=245, source_component=190)
    m.mav.heartbeat_send(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = m.wait_heartbeat(timeout=10)
    assert hb is not None, "no HEARTBEAT"
    return m


_last_beat = [0.0]


def beat(m):
    """A GCS heartbeat at most once a second: the vehicle forgets peers that
    stay silent for 10 s, like PX4 and MAVSDK do."""
    now = time.monotonic()
    if now - _last_beat[0] >= 1.0:
        _last_beat[0] = now
        m.mav.heartbeat_send(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def recv(m, types, timeout=5.0, condition=None):
    beat(m)
    msg = m.recv_match(type=types, blocking=True, timeout=timeout, condition=condition)
    assert msg is not None, f"no {types} within {timeout} s"
    return msg


def waypoint(sysid: int, seq: int, north: float, east: float, alt: float, frame=ML.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
    x, y = latlon_e7(north, east)
    return ML.MAVLink_mission_item_int_message(
        sysid, 1, seq, frame, ML.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 1.0, 0.0, float("nan"), x, y, alt, 0
    )


def upload(m, sysid: int, loader: mavwp.MAVWPLoader, mission_type: int = 0) -> int:
    m.mav.mission_count_send(sysid, 1, loader.count(), mission_type)
    requested = []
    while True:
        msg = recv(m, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
        t = msg.get_type()
        assert t != "MISSION_REQUEST", "the vehicle must request with MISSION_REQUEST_INT"
        if t == "MISSION_ACK":
            assert msg.target_system == 245 and msg.target_component == 190
            return msg.type
        assert msg.mission_type == mission_type
        requested.append(msg.seq)
        m.mav.send(loader.wp(msg.seq))


def download_int(m, sysid: int, mission_type: int = 0):
    m.mav.mission_request_list_send(sysid, 1, mission_type)
    n = recv(m, "MISSION_COUNT").count
    items = []
    for i in range(n):
        m.mav.mission_request_int_send(sysid, 1, i, mission_type)
        items.append(recv(m, "MISSION_ITEM_INT", condition=f"MISSION_ITEM_INT.seq=={i}"))
    m.mav.mission_ack_send(sysid, 1, 0, mission_type)
    return items


def download_legacy(m, sysid: int):
    m.target_system, m.target_component = sysid, 1
    m.waypoint_request_list_send()
    n = recv(m, "MISSION_COUNT").count
    items = []
    for i in range(n):
        m.waypoint_request_send(i)
        items.append(recv(m, "MISSION_ITEM", condition=f"MISSION_ITEM.seq=={i}"))
    m.mav.mission_ack_send(sysid, 1, 0, 0)
    return items


def command(m, sysid: int, cmd: int, *params: float) -> int:
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(sysid, 1, cmd, 0, *p)
    ack = recv(m, "COMMAND_ACK", condition=f"COMMAND_ACK.command=={cmd}")
    return ack.result


def fly_to_completion(m, timeout_s: float = 90.0):
    reached, states = [], []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        beat(m)
        msg = m.recv_match(type=["MISSION_ITEM_REACHED", "MISSION_CURRENT"], blocking=True, timeout=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ITEM_REACHED":
            reached.append(msg.seq)
        else:
            states.append(msg.mission_state)
            if msg.mission_state == ML.MISSION_STATE_COMPLETE:
                return reached, states
    raise AssertionError(f"mission not complete: reached {reached}, states {states[-5:]}")


def position_error_m(m, north: float, east: float, alt_rel: float) -> float:
    for _ in range(3):  # let the vehicle settle at the hold point
        beat(m)
        time.sleep(1.0)
    while m.recv_match(blocking=False) is not None:
        pass  # drop what queued up while sleeping
    p = recv(m, "GLOBAL_POSITION_INT")
    lat_t, lon_t = latlon_e7(north, east)
    dn = (p.lat - lat_t) * 1e-7 * M_PER_DEG_LAT
    de = (p.lon - lon_t) * 1e-7 * M_PER_DEG_LON
    du = p.relative_alt * 1e-3 - alt_rel
    return math.sqrt(dn * dn + de * de + du * du)


SQUARE = [(0.0, 0.0, 5.0), (10.0, 0.0, 5.0), (10.0, 10.0, 5.0)]


def test_px4_upload_download_set_current_and_fly():
    with start_fleet(["--fleet", "quad:1"]) as fleet:
        v = fleet.vehicles[0]
        m = connect(v.gcs_local)
        # Mission mode without a mission: TEMPORARILY_REJECTED, as real PX4.
        assert command(m, v.sysid, ML.MAV_CMD_DO_SET_MODE, 29, 4, 4) == ML.MAV_RESULT_TEMPORARILY_REJECTED

        loader = mavwp.MAVWPLoader(target_system=v.sysid, target_component=1)
        for i, (n, e, a) in enumerate(SQUARE):
            loader.add(waypoint(v.sysid, i, n, e, a))
        assert upload(m, v.sysid, loader) == ML.MAV_MISSION_ACCEPTED

        # Download with MISSION_REQUEST_INT and compare.
        got = download_int(m, v.sysid)
        assert len(got) == len(SQUARE)
        for i, it in enumerate(got):
            sent = loader.wp(i)
            assert (it.seq, it.frame, it.command, it.x, it.y) == (i, sent.frame, sent.command, sent.x, sent.y)
            assert it.z == sent.z and it.param2 == sent.param2 and math.isnan(it.param4)
            assert it.current == (1 if i == 0 else 0)
        # And with legacy MISSION_REQUEST → MISSION_ITEM (float degrees).
        legacy = download_legacy(m, v.sysid)
        for i, it in enumerate(legacy):
            sent = loader.wp(i)
            assert abs(it.x - sent.x * 1e-7) < 1e-5 and abs(it.y - sent.y * 1e-7) < 1e-5
            assert it.z == sent.z and it.command == sent.command

        # Set current in range: MISSION_CURRENT with that seq.
        m.mav.mission_set_current_send(v.sysid, 1, 2)
        recv(m, "MISSION_CURRENT", condition="MISSION_CURRENT.seq==2")
        # Out of range: INVALID_SEQUENCE, and no MISSION_CURRENT with another seq.
        m.mav.mission_set_current_send(v.sysid, 1, 50)
        ack = recv(m, "MISSION_ACK")
        assert ack.type == ML.MAV_MISSION_INVALID_SEQUENCE
        end = time.monotonic() + 2.5
        while time.monotonic() < end:
            beat(m)
            c = m.recv_match(type="MISSION_CURRENT", blocking=True, timeout=0.5)
            if c is not None:
                assert c.seq == 2, f"MISSION_CURRENT with seq {c.seq} after an invalid set-current"
                assert c.total == len(SQUARE)
        # Back to the start, arm, mission mode.
        m.mav.mission_set_current_send(v.sysid, 1, 0)
        recv(m, "MISSION_CURRENT", condition="MISSION_CURRENT.seq==0")
        assert command(m, v.sysid, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
        assert command(m, v.sysid, ML.MAV_CMD_DO_SET_MODE, 29, 4, 4) == ML.MAV_RESULT_ACCEPTED
        reached, states = fly_to_completion(m)
        assert reached == [0, 1, 2]
        assert ML.MISSION_STATE_ACTIVE in states
        # PX4 ends the mission in Hold (AUTO.LOITER).
        hb = recv(m, "HEARTBEAT", condition=f"HEARTBEAT.custom_mode=={PX4_HOLD}")
        assert hb.custom_mode == PX4_HOLD
        err = position_error_m(m, *SQUARE[-1])
        assert err < 1.0, f"{err:.2f} m from the last waypoint"


def test_ardupilot_auto_and_mission_start_skip_home():
    scenario = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'
    with start_fleet([], scenario=scenario) as fleet:
        v = fleet.vehicles[0]
        m = connect(v.gcs_local)
        loader = mavwp.MAVWPLoader(target_system=v.sysid, target_component=1)
        home = ML.MAVLink_mission_item_int_message(
            v.sysid, 1, 0, ML.MAV_FRAME_GLOBAL, ML.MAV_CMD_NAV_WAYPOINT, 1, 1, 0, 0, 0, 0,
            round(HOME_LAT * 1e7), round(HOME_LON * 1e7), HOME_ALT, 0,
        )
        loader.add(home)
        for i, (n, e, a) in enumerate(SQUARE):
            loader.add(waypoint(v.sysid, i + 1, n, e, a, frame=ML.MAV_FRAME_GLOBAL_RELATIVE_ALT))
        assert upload(m, v.sysid, loader) == ML.MAV_MISSION_ACCEPTED
        c = recv(m, "MISSION_CURRENT", condition=f"MISSION_CURRENT.mission_state=={ML.MISSION_STATE_NOT_STARTED}")
        assert c.total == len(SQUARE), "home is not counted"
        assert c.seq == 1, "the first item after home is current"
        assert command(m, v.sysid, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
        # What MAVSDK sends under ArduPilot: mode AUTO, then MISSION_START.
        assert command(m, v.sysid, ML.MAV_CMD_DO_SET_MODE, 1, APM_AUTO) == ML.MAV_RESULT_ACCEPTED
        assert command(m, v.sysid, ML.MAV_CMD_MISSION_START) == ML.MAV_RESULT_ACCEPTED
        reached, _ = fly_to_completion(m)
        assert reached == [1, 2, 3], "home (seq 0) is not flown"
        hb = recv(m, "HEARTBEAT")
        assert hb.custom_mode == APM_AUTO, "ArduPilot copter stays in AUTO at the end"
        err = position_error_m(m, *SQUARE[-1])
        assert err < 1.0, f"{err:.2f} m from the last waypoint"


def test_scenario_mission_fence_and_rally_are_served():
    scenario = '[[fleet]]\nparams = "quad"\nmission = "missions/quad_square.plan"\n'
    with start_fleet([], scenario=scenario) as fleet:
        v = fleet.vehicles[0]
        m = connect(v.gcs_local)
        mission = download_int(m, v.sysid, 0)
        fence = download_int(m, v.sysid, 1)
        rally = download_int(m, v.sysid, 2)
        assert [i.command for i in mission] == [22, 178, 16, 16, 16, 20]
        assert [i.command for i in fence] == [5001] * 4 + [5003]
        assert all(i.mission_type == 1 for i in fence)
        assert [i.command for i in rally] == [5100] and rally[0].mission_type == 2
        # Clear only the fence.
        m.mav.mission_clear_all_send(v.sysid, 1, 1)
        assert recv(m, "MISSION_ACK").type == ML.MAV_MISSION_ACCEPTED
        m.mav.mission_request_list_send(v.sysid, 1, 1)
        assert recv(m, "MISSION_COUNT").count == 0
        m.mav.mission_request_list_send(v.sysid, 1, 0)
        assert recv(m, "MISSION_COUNT").count == 6
