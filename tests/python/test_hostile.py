"""Hostile input against the real binary (issue 11): clock values that
used to panic or hang it, a fleet too big for the machine that must report
its true real-time factor, a heartbeat a peer tries to silence, and homes,
takeoffs and targets outside the world.

Ports: the OS picks them, the control endpoint's too (`--control-port 0`,
read back as `fleet.control_port`).
"""

from __future__ import annotations

import math
import signal
import time

from pymavlink import mavutil

from conftest import start_fleet
from test_runtime import command, http, wait

MAV = mavutil.mavlink


def connect(port: int) -> mavutil.mavfile:
    return mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)


def test_tiny_and_huge_speeds_neither_panic_nor_hang():
    with start_fleet(["--fleet", "quad:1", "--control-port", "0"]) as fleet:
        ctl = fleet.control_port
        code, body = http(ctl, "POST", "/speed", {"speed": 1e-30})
        assert code == 200, body
        assert math.isclose(body["speed"], 1e-30, rel_tol=1e-9)
        code, body = http(ctl, "GET", "/clock")
        assert code == 200 and math.isclose(body["speed"], 1e-30, rel_tol=1e-9)
        for bad in (0, -1, 1e9, 1001):
            code, body = http(ctl, "POST", "/speed", {"speed": bad})
            assert code == 400, (bad, body)
            assert "speed" in body["error"]
        # Back to full speed: the clock runs again.
        code, body = http(ctl, "POST", "/speed", {"speed": 1000})
        assert code == 200
        t0 = http(ctl, "GET", "/clock")[1]["sim_time_s"]
        deadline = time.monotonic() + 20
        while http(ctl, "GET", "/clock")[1]["sim_time_s"] < t0 + 10 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert http(ctl, "GET", "/clock")[1]["sim_time_s"] >= t0 + 10
        assert fleet.proc.poll() is None, "still running"
        assert fleet.stop() == 0


def test_a_fleet_too_big_for_the_machine_reports_its_true_factor_and_stops_on_sigterm():
    # 1000 quads at 200× is about 80 million vehicle steps per second: far
    # beyond two cores, so the run falls behind and must say so.
    # 2000 sockets on ports the OS picks; the API links stream nowhere
    # (api_remote 0), the four networks' GCS links to ports held for them.
    text = "[[fleet]]\nparams = \"quad\"\ncount = 1000\n"
    with start_fleet(["--speed", "200", "--control-port", "0"], scenario=text, timeout=60,
                     api_remote=0) as fleet:
        ctl = fleet.control_port
        # Let two measuring windows close.
        deadline = time.monotonic() + 30
        rtf = 0.0
        while time.monotonic() < deadline:
            code, clock = http(ctl, "GET", "/clock")
            assert code == 200, clock
            rtf = clock["real_time_factor"]
            if rtf > 0 and clock["sim_time_s"] > 1.0:
                break
            time.sleep(0.2)
        assert 0 < rtf < 0.9 * 200, f"real-time factor {rtf} while asked for 200"
        # SIGTERM ends it (bounded wait; the stop line is printed).
        fleet.proc.send_signal(signal.SIGTERM)
        assert fleet.proc.wait(timeout=15) == 0
        fleet.wait_line(r"^stopped: ", timeout=5)


def test_the_heartbeat_cannot_be_silenced():
    with start_fleet(["--fleet", "quad:1"]) as fleet:
        v = fleet.vehicles[0]
        conn = connect(v.gcs_remote)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 10, "heartbeat", "HEARTBEAT")
        result = command(conn, v.sysid, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_HEARTBEAT, -1)
        assert result == MAV.MAV_RESULT_DENIED
        # Heartbeats keep coming at 1 Hz of simulated time.
        beats = []
        deadline = time.monotonic() + 10
        while len(beats) < 4 and time.monotonic() < deadline:
            m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None and m.get_srcSystem() == v.sysid:
                beats.append(m)
        assert len(beats) == 4
        conn.close()
        assert fleet.stop() == 0


def test_homes_takeoffs_and_targets_outside_the_world_are_refused():
    with start_fleet(["--fleet", "quad:1"]) as fleet:
        v = fleet.vehicles[0]
        conn = connect(v.gcs_remote)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 10, "heartbeat", "HEARTBEAT")
        nan = float("nan")
        for lat, lon, alt in ((91.0, 8.5, 488.0), (47.4, 1000.0, 488.0), (47.4, 8.5, 3.4e38)):
            r = command(conn, v.sysid, MAV.MAV_CMD_DO_SET_HOME, 0, nan, nan, nan, lat, lon, alt)
            assert r == MAV.MAV_RESULT_DENIED, (lat, lon, alt)
        assert command(conn, v.sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED
        r = command(conn, v.sysid, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, 3.4e38)
        assert r == MAV.MAV_RESULT_DENIED
        # A target at latitude 214.7° is ignored: the vehicle stays finite
        # and near home.
        conn.mav.set_position_target_global_int_send(
            0, v.sysid, 1, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0x0DF8, 2_147_000_000, 85_455_940, 10.0,
            0, 0, 0, 0, 0, 0, 0, 0)
        pos = wait(conn, lambda m: m.get_srcSystem() == v.sysid, 10, "position", "LOCAL_POSITION_NED")
        assert abs(pos.x) < 1 and abs(pos.y) < 1, pos
        conn.close()
        assert fleet.stop() == 0


def test_a_tiny_cli_speed_does_not_panic():
    # A speed of 1e-25 would take 1e25 s for one simulated second: it
    # starts, answers, and stops on SIGTERM.
    with start_fleet(["--fleet", "quad:1", "--speed", "1e-25"]) as fleet:
        v = fleet.vehicles[0]
        conn = connect(v.gcs_remote)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 10, "heartbeat", "HEARTBEAT")
        conn.close()
        assert fleet.proc.poll() is None
        assert fleet.stop() == 0
        assert not any("panicked" in line for line in fleet.output)
