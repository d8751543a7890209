"""The live runtime: the simulated clock at --speed 10, pause and step, and
spawn and remove through the HTTP control interface (issue 6).

Ports: the OS picks them all (conftest.start_fleet), the control
endpoint's too (`--control-port 0`, read back as `fleet.control_port`).
"""

from __future__ import annotations

import json
import math
import time
import urllib.error
import urllib.request

import pytest

from pymavlink import mavutil

from conftest import LINE, ROOT, parse_vehicle, port_of, start_fleet

MAV = mavutil.mavlink


def http(port: int, method: str, path: str, body: dict | None = None) -> tuple[int, dict]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(
        f"http://127.0.0.1:{port}{path}",
        data=data,
        method=method,
        headers={"content-type": "application/json"},
    )
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def connect(port: int) -> mavutil.mavfile:
    """Listens where the vehicle streams; pymavlink answers its last sender."""
    return mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)


def wait(conn, pred, timeout: float, what: str, types=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type=types, blocking=True, timeout=0.5)
        if m is not None and pred(m):
            return m
    raise AssertionError(f"timed out waiting for {what}")


def drain(conn) -> None:
    while conn.recv_match(blocking=False) is not None:
        pass


def command(conn, sysid: int, cmd: int, *params: float) -> int:
    """COMMAND_LONG, resent every 0.5 s until its ACK arrives (as MAVSDK and
    MAVProxy do: at --speed 10 the telemetry flood can overflow the client's
    socket buffer and drop an ACK)."""
    p = list(params) + [0.0] * (7 - len(params))
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        drain(conn)
        conn.mav.command_long_send(sysid, 1, cmd, 0, *p)
        resend = time.monotonic() + 0.5
        while time.monotonic() < resend:
            m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
            if m is not None and m.command == cmd and m.get_srcSystem() == sysid:
                return m.result
    raise AssertionError(f"no ACK of command {cmd}")


def test_speed_10_time_and_offboard_flight_without_failsafe():
    with start_fleet(["--fleet", "quad:1", "--speed", "10"]) as fleet:
        v = fleet.vehicles[0]
        conn = connect(v.gcs_remote)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 10, "heartbeat", "HEARTBEAT")
        # time_boot_ms advances 10 s per wall second (within 10 %).
        first = wait(conn, lambda m: True, 5, "ATTITUDE", "ATTITUDE")
        w0, t0 = time.monotonic(), first.time_boot_ms
        last = first
        while time.monotonic() - w0 < 2.0:
            m = conn.recv_match(type="ATTITUDE", blocking=True, timeout=1)
            if m is not None:
                last, w1 = m, time.monotonic()
        ratio = (last.time_boot_ms - t0) / 1000.0 / (w1 - w0)
        assert abs(ratio - 10.0) <= 1.0, f"sim/wall ratio {ratio:.2f}, expected 10 within 10 %"

        texts = []

        def note(m):
            if m.get_type() == "STATUSTEXT":
                texts.append(m.text)
            return True

        assert command(conn, v.sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED
        assert command(conn, v.sysid, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 488.0 + 5.0) == MAV.MAV_RESULT_ACCEPTED
        wait(conn, lambda m: note(m) and m.get_type() == "LOCAL_POSITION_NED" and m.z < -4.5, 30, "takeoff to 5 m")

        # Offboard: stream a position target at 10 Hz of wall time (1 Hz of
        # simulated time at --speed 10), switch to OFFBOARD, fly 10 m north.
        def setpoint():
            conn.mav.set_position_target_local_ned_send(
                0, v.sysid, 1, MAV.MAV_FRAME_LOCAL_NED, 0b0000_1111_1111_1000, 10.0, 0.0, -5.0, 0, 0, 0, 0, 0, 0, 0, 0
            )

        for _ in range(5):
            setpoint()
            time.sleep(0.1)
        assert command(conn, v.sysid, MAV.MAV_CMD_DO_SET_MODE, 1, 6) == MAV.MAV_RESULT_ACCEPTED
        reached = False
        deadline = time.monotonic() + 30
        next_sp = 0.0
        while time.monotonic() < deadline and not reached:
            if time.monotonic() >= next_sp:
                setpoint()
                next_sp = time.monotonic() + 0.1
            m = conn.recv_match(blocking=True, timeout=0.05)
            if m is None:
                continue
            note(m)
            if m.get_type() == "LOCAL_POSITION_NED" and abs(m.x - 10.0) < 0.5 and abs(m.z + 5.0) < 0.5:
                reached = True
        assert reached, f"did not reach the offboard target; texts {texts}"
        hb = wait(conn, lambda m: note(m) and m.get_type() == "HEARTBEAT" and m.get_srcSystem() == v.sysid, 5, "heartbeat")
        assert (hb.custom_mode >> 16) & 0xFF == 6, f"left OFFBOARD: custom_mode {hb.custom_mode:#x}, texts {texts}"
        assert not any("ailsafe" in t for t in texts), texts

        assert command(conn, v.sysid, MAV.MAV_CMD_NAV_LAND) == MAV.MAV_RESULT_ACCEPTED
        wait(
            conn,
            lambda m: note(m)
            and m.get_type() == "EXTENDED_SYS_STATE"
            and m.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND,
            60,
            "landing",
        )
        assert not any("ailsafe" in t for t in texts), texts
        conn.close()
        assert fleet.stop() == 0


def test_speed_10_mission_completes_without_failsafe():
    """The shipped quad mission (missions/quad_mission.toml) at --speed 10:
    every item reached, mission_state COMPLETE, no failsafe."""
    scenario = (ROOT / "missions" / "quad_mission.toml").read_text().replace(
        'mission = "quad_square.plan"', 'mission = "missions/quad_square.plan"'
    )
    with start_fleet(["--speed", "10"], scenario=scenario) as fleet:
        v = fleet.vehicles[0]
        conn = connect(v.gcs_remote)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 10, "heartbeat", "HEARTBEAT")
        texts, reached = [], set()

        def note(m):
            if m.get_type() == "STATUSTEXT":
                texts.append(m.text)
            if m.get_type() == "MISSION_ITEM_REACHED":
                reached.add(m.seq)
            return True

        total = wait(conn, lambda m: m.total > 0, 10, "MISSION_CURRENT", "MISSION_CURRENT").total
        assert command(conn, v.sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED
        # PX4 mission start: DO_SET_MODE main 4 (AUTO), sub 4 (MISSION).
        assert command(conn, v.sysid, MAV.MAV_CMD_DO_SET_MODE, 1, 4, 4) == MAV.MAV_RESULT_ACCEPTED
        done = wait(
            conn,
            lambda m: note(m) and m.get_type() == "MISSION_CURRENT" and m.mission_state == MAV.MISSION_STATE_COMPLETE,
            120,
            "mission COMPLETE",
        )
        assert done.total == total
        assert not any("ailsafe" in t for t in texts), texts
        assert reached == set(range(total)), f"items reached: {sorted(reached)} of {total}"
        conn.close()
        assert fleet.stop() == 0


def request_time_boot_ms(conn, sysid: int) -> int:
    drain(conn)
    conn.mav.command_long_send(sysid, 1, MAV.MAV_CMD_REQUEST_MESSAGE, 0, MAV.MAVLINK_MSG_ID_SYSTEM_TIME, 0, 0, 0, 0, 0, 0)
    return wait(conn, lambda m: m.get_srcSystem() == sysid, 5, "SYSTEM_TIME", "SYSTEM_TIME").time_boot_ms


def test_pause_stops_time_and_step_advances_exactly():
    with start_fleet(["--fleet", "quad:1", "--control-port", "0"]) as fleet:
        v = fleet.vehicles[0]
        # Port 0: the OS picked the port, and the line printed names it.
        ctl = fleet.control_port
        assert ctl != 0 and f"control http://127.0.0.1:{ctl}" in fleet.output
        conn = connect(v.gcs_remote)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 10, "heartbeat", "HEARTBEAT")
        code, clock = http(ctl, "POST", "/pause")
        assert code == 200 and clock["paused"] is True
        time.sleep(0.2)
        a = request_time_boot_ms(conn, v.sysid)
        time.sleep(1.0)
        b = request_time_boot_ms(conn, v.sysid)
        assert a == b, f"time_boot_ms moved while paused: {a} -> {b}"
        # While paused, no stream carries time: nothing but HEARTBEATs and
        # answers arrive.
        drain(conn)
        time.sleep(0.5)
        while (m := conn.recv_match(blocking=False)) is not None:
            assert m.get_type() in ("HEARTBEAT", "COMMAND_ACK", "SYSTEM_TIME"), m.get_type()
        code, clock = http(ctl, "POST", "/step", {"seconds": 2.0})
        assert code == 200, clock
        c = request_time_boot_ms(conn, v.sysid)
        assert c - b == 2000, f"step of 2 s moved time_boot_ms by {c - b} ms"
        code, err = http(ctl, "POST", "/step", {"seconds": -1})
        assert code == 400 and "error" in err
        code, clock = http(ctl, "POST", "/resume")
        assert code == 200 and clock["paused"] is False
        code, err = http(ctl, "POST", "/step", {"seconds": 1.0})
        assert code == 409 and "pause" in err["error"]
        wait(conn, lambda m: m.time_boot_ms > c + 200, 5, "time moving again", "ATTITUDE")
        code, clock = http(ctl, "POST", "/speed", {"speed": 3.0})
        assert code == 200 and clock["speed"] == 3.0
        conn.close()
        assert fleet.stop() == 0


def test_spawn_heartbeats_on_its_ports_and_remove_stops_it():
    with start_fleet(["--fleet", "quad:1", "--control-port", "0"]) as fleet:
        ctl = fleet.control_port
        gcs = connect(fleet.vehicles[0].gcs_remote)
        wait(gcs, lambda m: m.get_srcSystem() == 1, 10, "heartbeat of vehicle 1", "HEARTBEAT")
        mark = len(fleet.output)
        code, info = http(ctl, "POST", "/vehicles", {"params": "hexa", "position_ned_m": [0, 5, 0], "flavor": "px4"})
        assert code == 201, info
        assert info["sysid"] == 2 and info["type"] == "hexarotor"
        assert info["gcs_remote"] == f"127.0.0.1:{fleet.vehicles[0].gcs_remote}"
        # It printed its line, as the start-up fleet did, with its ports.
        line = fleet.wait_line(LINE.pattern, since=mark, timeout=10).group(0)
        printed = parse_vehicle(line)
        assert (printed.index, printed.sysid, printed.type, printed.flavor) == (info["id"], 2, "hexarotor", "px4"), line
        assert printed.airframe == info["airframe"], line
        for key in ("gcs_local", "gcs_remote", "api_local", "api_remote"):
            assert getattr(printed, key) == port_of(info[key]), f"{key}: {line} vs {info}"
        # ... and heartbeats on exactly those: to the GCS remote port,
        hb = wait(gcs, lambda m: m.get_srcSystem() == 2, 10, "heartbeat of the spawned vehicle", "HEARTBEAT")
        assert hb.type == MAV.MAV_TYPE_HEXAROTOR
        assert printed.gcs_remote == fleet.vehicles[0].gcs_remote
        # to the API remote port,
        api_remote = mavutil.mavlink_connection(f"udpin:127.0.0.1:{printed.api_remote}", source_system=255)
        wait(api_remote, lambda m: m.get_srcSystem() == 2, 10, "heartbeat on the printed API remote port", "HEARTBEAT")
        api_remote.close()
        # and its local ports answer whoever sends to them.
        gcs_local = mavutil.mavlink_connection(f"udpout:127.0.0.1:{printed.gcs_local}", source_system=255)
        gcs_local.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        wait(gcs_local, lambda m: m.get_srcSystem() == 2, 10, "heartbeat on the printed GCS local port", "HEARTBEAT")
        gcs_local.close()
        api = mavutil.mavlink_connection(f"udpout:127.0.0.1:{printed.api_local}", source_system=255)
        api.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        wait(api, lambda m: m.get_srcSystem() == 2, 10, "heartbeat on the spawned API port", "HEARTBEAT")
        code, vehicles = http(ctl, "GET", "/vehicles")
        assert code == 200 and [v["sysid"] for v in vehicles] == [1, 2]
        assert vehicles[1]["position_ned_m"][1] == 5.0

        code, moved = http(ctl, "POST", "/vehicles/2/teleport", {"position_ned_m": [20, 0, 0], "yaw_deg": 90})
        assert code == 200 and moved["position_ned_m"] == [20.0, 0.0, 0.0]

        mark = len(fleet.output)
        code, gone = http(ctl, "DELETE", "/vehicles/2")
        assert code == 200 and gone["sysid"] == 2
        fleet.wait_line(rf"^removed vehicle {info['id']} sysid 2$", since=mark, timeout=10)
        code, err = http(ctl, "DELETE", "/vehicles/2")
        assert code == 404 and "error" in err
        time.sleep(0.5)
        drain(gcs)
        seen = set()
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline:
            m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None:
                seen.add(m.get_srcSystem())
        assert seen == {1}, f"heartbeats after removal from {seen}"

        code, clock = http(ctl, "POST", "/reset")
        assert code == 200 and clock["sim_time_s"] < 0.5 and clock["vehicles"] == 1
        gcs.close()
        api.close()
        assert fleet.stop() == 0


@pytest.mark.scale
def test_1000_vehicles_heartbeat_and_arm_soon_after_launch():
    """1000 vehicles: the first and the last heartbeat and accept ARM soon
    after launch (the elapsed time is printed, not asserted: run with -s)."""
    text = (
        "[[fleet]]\nparams = \"quad\"\ncount = 500\n"
        "[[fleet]]\nparams = \"hexa\"\ncount = 500\n"
    )
    launched = time.monotonic()
    # 2000 sockets on ports the OS picks; the four networks' GCS links
    # stream to ports held for them (10 apart), the API links nowhere
    # (api_remote 0: they answer whoever sends, as below).
    with start_fleet(scenario=text, api_remote=0) as fleet:
        ready = time.monotonic() - launched
        assert len(fleet.vehicles) == 1000
        last = fleet.vehicles[-1]
        assert (last.sysid, last.gcs_remote) == (238, fleet.vehicles[0].gcs_remote + 30), \
            "vehicle 999 is sysid 238 of network 3"
        times = {}
        for v in (fleet.vehicles[0], last):
            conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{v.api_local}", source_system=255)
            result = None
            deadline = time.monotonic() + 10
            while result is None and time.monotonic() < deadline:
                conn.mav.command_long_send(v.sysid, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
                ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
                if ack is not None and ack.get_srcSystem() == v.sysid:
                    result = ack.result
            assert result == MAV.MAV_RESULT_ACCEPTED
            wait(conn, lambda m: m.get_srcSystem() == v.sysid, 5, "heartbeat", "HEARTBEAT")
            times[v.index] = time.monotonic() - launched
            conn.close()
        print(f"\n1000 vehicles: 'ready' after {ready:.3f} s; vehicle 0 armed at {times[0]:.3f} s, vehicle 999 at {times[999]:.3f} s ({[l for l in fleet.output if l.startswith('ready in')]})")
        assert fleet.stop() == 0


def test_spawned_vehicles_get_their_flavor_conventions_and_the_water_current():
    """A vehicle spawned at run time is made as the scenario's fleet is: an
    ArduPilot quad takes mission item 0 as home, and a boat drifts with the
    scenario's water current."""
    scenario = "fleet = []\n[water]\ncurrent_ned_mps = [0.5, 0.0]\n"
    with start_fleet(["--fleet", "quad:1", "--control-port", "0", "--speed", "5"],
                     scenario=scenario) as fleet:
        ctl = fleet.control_port
        code, quad = http(ctl, "POST", "/vehicles", {"params": "quad", "position_ned_m": [0, 5, 0], "flavor": "ardupilot"})
        assert code == 201, quad
        code, boat = http(ctl, "POST", "/vehicles", {"params": "boat", "position_ned_m": [0, 10, 0]})
        assert code == 201, boat
        m = mavutil.mavlink_connection(f"udpout:{quad['gcs_local']}", source_system=245, source_component=190)
        m.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        wait(m, lambda x: x.get_srcSystem() == quad["sysid"], 10, "heartbeat of the spawned quad", "HEARTBEAT")
        # Home, then one waypoint: ArduPilot counts only the waypoint.
        items = [
            MAV.MAVLink_mission_item_int_message(quad["sysid"], 1, 0, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_NAV_WAYPOINT,
                                                 1, 1, 0, 0, 0, 0, 473977420, 85455940, 488.0, 0),
            MAV.MAVLink_mission_item_int_message(quad["sysid"], 1, 1, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                                 MAV.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 1, 0, 0, 473978420, 85455940, 5.0, 0),
        ]
        m.mav.mission_count_send(quad["sysid"], 1, len(items), 0)
        while True:
            msg = wait(m, lambda x: x.get_srcSystem() == quad["sysid"], 10, "mission protocol",
                       ["MISSION_REQUEST_INT", "MISSION_ACK"])
            if msg.get_type() == "MISSION_ACK":
                assert msg.type == MAV.MAV_MISSION_ACCEPTED
                break
            m.mav.send(items[msg.seq])
        current = wait(m, lambda x: x.get_srcSystem() == quad["sysid"], 10, "MISSION_CURRENT", "MISSION_CURRENT")
        assert current.total == 1 and current.seq == 1, "ArduPilot: item 0 is home, not counted"
        m.close()
        # The boat, disarmed, drifts north with the current.
        deadline = time.monotonic() + 20
        north = 0.0
        while time.monotonic() < deadline:
            code, vehicles = http(ctl, "GET", "/vehicles")
            b = next(v for v in vehicles if v["sysid"] == boat["sysid"])
            north = b["position_ned_m"][0]
            if north > 1.0:
                break
            time.sleep(0.2)
        assert north > 1.0, f"the spawned boat stayed at north {north:.2f} m in a 0.5 m/s current"
        assert fleet.stop() == 0


@pytest.mark.scale
def test_10000_vehicles_each_heartbeat_on_its_networks_gcs_port():
    """10 000 vehicles (quad, hexa, plane, rover, boat in equal shares, the
    default telemetry on both links): every one of them heartbeats on its
    network's GCS port. Kept out of CI (`-m scale`); it needs about 20 000
    file descriptors and a few hundred MB. Ports: the OS picks the 20 000
    the vehicles bind (of some 28 000 in Linux's ephemeral range); the
    networks' GCS ports are held for them (10 apart), the API links stream
    nowhere (api_remote 0). MAVSWARM_SCALE_VEHICLES sets another fleet size
    (a multiple of 5), for machines whose file-descriptor limit is lower."""
    import os
    import resource
    import socket

    n = int(os.environ.get("MAVSWARM_SCALE_VEHICLES", "10000"))
    assert n % 5 == 0 and 5 <= n <= 10000
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    need = 2 * n + 100
    if hard < need:
        pytest.skip(f"{n} vehicles need {need} file descriptors (two sockets each); the hard limit is {hard} "
                    "(MAVSWARM_SCALE_VEHICLES sets a smaller fleet)")
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
    text = "".join(
        f"[[fleet]]\nparams = \"{p}\"\ncount = {n // 5}\n" for p in ("quad", "hexa", "plane", "rover", "boat")
    )
    with start_fleet(scenario=text, timeout=300, api_remote=0) as fleet:
        assert len(fleet.vehicles) == n
        networks = sorted({v.gcs_remote for v in fleet.vehicles})
        socks = {}
        for port in networks:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # over the fleet's reservation
            s.bind(("127.0.0.1", port))
            s.settimeout(0.2)
            socks[port] = s
        want = {(v.gcs_remote, v.sysid) for v in fleet.vehicles}
        parsers = {port: mavutil.mavlink.MAVLink(None) for port in networks}
        seen = set()
        deadline = time.monotonic() + 120
        while seen != want and time.monotonic() < deadline:
            for port, s in socks.items():
                for _ in range(2000):
                    try:
                        data = s.recv(65536)
                    except (BlockingIOError, TimeoutError, socket.timeout):
                        break
                    try:
                        msgs = parsers[port].parse_buffer(data) or []
                    except mavutil.mavlink.MAVError:
                        continue
                    for m in msgs:
                        if m.get_type() == "HEARTBEAT":
                            seen.add((port, m.get_srcSystem()))
                    s.settimeout(0.0)
                s.settimeout(0.2)
        for s in socks.values():
            s.close()
        missing = sorted(want - seen)
        print(f"\n{n} vehicles on {len(networks)} networks: {len(seen)} heartbeating; {fleet.output[-3:]}")
        assert not missing, f"{len(missing)} vehicles never heartbeat, e.g. {missing[:5]}"
        assert fleet.stop() == 0
