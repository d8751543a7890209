"""MAVProxy 1.8.75 against the real binary, scripted through stdin
(requirements §11): connect, parameters, mode, arm, takeoff and a WPL
mission that flies. The vehicle is ArduPilot-flavoured because MAVProxy's
`mode` command is broken for PX4 (§3.3).

Commands are paced from the test thread: each is sent once the output shows
the previous one took effect (bounded waits), with a short pause between.
Ports: the OS picks them (conftest.start_fleet)."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

from conftest import start_fleet
from helpers import MODE_FLAG_ARMED, Gcs, decode_bytewise_int, mavlink

MAVPROXY = str(Path(sys.executable).with_name("mavproxy.py"))
APM_QUAD = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'
HOME_LAT, HOME_LON, HOME_AMSL = 47.397742, 8.545594, 488.0
M_PER_DEG_LAT = 111_320.0


class MavProxy:
    """mavproxy.py on a udpin port, fed through stdin, its output collected
    line by line with the wall time each line arrived."""

    def __init__(self, port: int, cwd: Path):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(
            [sys.executable, MAVPROXY, f"--master=udpin:127.0.0.1:{port}", "--no-state"],
            cwd=cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, bufsize=1, env=env)
        self.lines: list[tuple[float, str]] = []
        self.cv = threading.Condition()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stdout:
            with self.cv:
                self.lines.append((time.monotonic(), line.rstrip("\n")))
                self.cv.notify_all()

    def send(self, cmd: str, pause: float = 0.3) -> None:
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()
        time.sleep(pause)

    def wait_for(self, pattern: str, timeout: float, start: int = 0, cond=None):
        """(index, time, match) of the first line from index `start` on that
        matches `pattern` (and `cond(match)`), or None after `timeout` s."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        i = start
        with self.cv:
            while True:
                while i < len(self.lines):
                    t, line = self.lines[i]
                    m = rx.search(line)
                    if m and (cond is None or cond(m)):
                        return i, t, m
                    i += 1
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.cv.wait(left)

    def output(self) -> str:
        with self.cv:
            return "\n".join(line for _, line in self.lines)

    def close(self) -> None:
        try:
            self.proc.stdin.close()  # EOF: MAVProxy exits cleanly
        except OSError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def connected(mp: MavProxy, sysid: int = 1, timeout: float = 15.0):
    hit = mp.wait_for(rf"online system {sysid}|Detected vehicle {sysid}:1", timeout)
    assert hit is not None, f"MAVProxy never saw system {sysid}:\n{mp.output()}"
    return hit


def test_connects_and_receives_all_params_within_3_s(tmp_path):
    with start_fleet(scenario=APM_QUAD) as fleet, MavProxy(fleet.vehicles[0].gcs_remote, tmp_path) as mp:
        assert fleet.vehicles[0].flavor.lower().startswith("ardu")
        _, t_online, _ = connected(mp)
        assert mp.wait_for(r"Detected vehicle 1:1", 5) is not None, mp.output()
        hit = mp.wait_for(r"Received (\d+) parameters", 15)
        assert hit is not None, f"no 'Received N parameters' within 15 s:\n{mp.output()}"
        _, t_params, m = hit
        assert int(m.group(1)) > 0
        assert t_params - t_online <= 3.0, (
            f"parameters took {t_params - t_online:.1f} s after connecting (> 3 s: is MAVFTP NAKed?)")


def test_mode_arm_takeoff(tmp_path):
    with start_fleet(scenario=APM_QUAD) as fleet, \
            MavProxy(fleet.vehicles[0].gcs_remote, tmp_path) as mp, \
            Gcs(f"udpin:127.0.0.1:{fleet.vehicles[0].api_remote}") as watch:
        connected(mp)
        n = len(mp.lines)
        mp.send("mode GUIDED")
        assert mp.wait_for(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", 5, n) is not None, mp.output()
        assert mp.wait_for(r"Mode GUIDED", 5, n) is not None, mp.output()
        watch.drain()
        hb = watch.heartbeat(1, cond=lambda h: h.custom_mode == 4)
        assert hb is not None, "heartbeat custom_mode never became 4 (GUIDED)"

        n = len(mp.lines)
        mp.send("arm throttle")
        assert mp.wait_for(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", 5, n) is not None, mp.output()
        assert mp.wait_for(r"^ARMED", 5, n) is not None, mp.output()

        n = len(mp.lines)
        mp.send("takeoff 5")
        assert mp.wait_for(r"Got COMMAND_ACK: NAV_TAKEOFF: ACCEPTED", 5, n) is not None, mp.output()
        msg, used = watch.wait_position(1, (None, None, -5.0), tol=0.5, max_speed=0.5, sim_timeout=20)
        assert used is not None, f"`takeoff 5` (relative) did not reach 5 m: {msg}"

        n = len(mp.lines)
        mp.send("mode LAND")
        assert mp.wait_for(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", 5, n) is not None, mp.output()
        assert mp.wait_for(r"Mode LAND", 5, n) is not None, mp.output()
        assert mp.wait_for(r"DISARMED", 30, n) is not None, f"not disarmed after LAND:\n{mp.output()}"
        watch.drain()
        pos = watch.wait("LOCAL_POSITION_NED", sysid=1, timeout=2)
        assert abs(pos.z) < 0.2, f"z = {pos.z} after MAVProxy printed DISARMED:\n{mp.output()}"


def test_guided_lat_lon_alt_flies_there(tmp_path):
    """MAVProxy's `guided LAT LON ALT` after a GUIDED takeoff: MAVProxy
    1.8.75 sends it as DO_REPOSITION, which ArduCopter flies in GUIDED and
    stays GUIDED (older MAVProxy sends a mission item with current = 2,
    tested in test_personality.py)."""
    with start_fleet(scenario=APM_QUAD) as fleet, \
            MavProxy(fleet.vehicles[0].gcs_remote, tmp_path) as mp, \
            Gcs(f"udpin:127.0.0.1:{fleet.vehicles[0].api_remote}") as watch:
        connected(mp)
        for cmd, ack in (("mode GUIDED", r"DO_SET_MODE: ACCEPTED"),
                         ("arm throttle", r"COMPONENT_ARM_DISARM: ACCEPTED"),
                         ("takeoff 5", r"NAV_TAKEOFF: ACCEPTED")):
            n = len(mp.lines)
            mp.send(cmd)
            assert mp.wait_for(rf"Got COMMAND_ACK: {ack}", 5, n) is not None, mp.output()
        msg, used = watch.wait_position(1, (None, None, -5.0), tol=0.5, max_speed=0.5, sim_timeout=20)
        assert used is not None, f"takeoff did not reach 5 m: {msg}"
        lat = HOME_LAT + 15.0 / M_PER_DEG_LAT
        n = len(mp.lines)
        mp.send(f"guided {lat:.7f} {HOME_LON:.7f} 5")
        msg, used = watch.wait_position(1, (15.0, 0.0, -5.0), tol=1.0, max_speed=0.5, sim_timeout=30)
        assert used is not None, f"`guided LAT LON 5` did not fly 15 m north: {msg}\n{mp.output()[-2000:]}"
        watch.drain()
        hb = watch.heartbeat(1)
        assert hb is not None and hb.custom_mode == 4, f"not GUIDED after the go-to: {hb}\n{mp.output()[-3000:]}"


def wpl(rows) -> str:
    lines = ["QGC WPL 110"]
    for seq, (cur, frame, cmd, p, lat, lon, alt) in enumerate(rows):
        lines.append("\t".join(str(x) for x in (seq, cur, frame, cmd, *p, f"{lat:.8f}", f"{lon:.8f}", f"{alt:.6f}", 1)))
    return "\n".join(lines) + "\n"


def test_wp_load_mission_then_flies(tmp_path):
    north = 10.0 / M_PER_DEG_LAT
    east = 10.0 / (M_PER_DEG_LAT * math.cos(math.radians(HOME_LAT)))
    WP, REL = mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    mission = tmp_path / "square.waypoints"
    mission.write_text(wpl([
        (1, 0, WP, (0, 0, 0, 0), HOME_LAT, HOME_LON, HOME_AMSL),               # home row
        (0, REL, WP, (0, 1, 0, 0), HOME_LAT + north, HOME_LON, 5.0),
        (0, REL, WP, (0, 1, 0, 0), HOME_LAT + north, HOME_LON + east, 5.0),
    ]))
    with start_fleet(scenario=APM_QUAD) as fleet, \
            MavProxy(fleet.vehicles[0].gcs_remote, tmp_path) as mp, \
            Gcs(f"udpin:127.0.0.1:{fleet.vehicles[0].api_remote}") as watch:
        connected(mp)
        mp.wait_for(r"Received \d+ parameters", 15)
        n = len(mp.lines)
        mp.send("mode GUIDED")
        assert mp.wait_for(r"Mode GUIDED", 5, n) is not None, mp.output()
        mp.send("arm throttle")
        assert mp.wait_for(r"^ARMED", 5, n) is not None, mp.output()
        mp.send("takeoff 5")
        assert mp.wait_for(r"Got COMMAND_ACK: NAV_TAKEOFF: ACCEPTED", 5, n) is not None, mp.output()
        msg, used = watch.wait_position(1, (None, None, -5.0), tol=0.5, sim_timeout=20)
        assert used is not None, f"takeoff: {msg}"

        n = len(mp.lines)
        mp.send(f"wp load {mission}")
        assert mp.wait_for(r"Loaded 3 waypoints", 10, n) is not None, mp.output()
        assert mp.wait_for(r"Got MISSION_ACK: TYPE_MISSION: ACCEPTED", 10, n) is not None, mp.output()
        n = len(mp.lines)
        mp.send("wp list")
        # With --no-state `wp list` only prints the items: "cmd frame lat lon alt p1=… cur=… auto=…".
        item = r"\b16 3 (-?[\d.]+) (-?[\d.]+) (-?[\d.]+) p1="
        back = mp.wait_for(item, 10, n, cond=lambda m: abs(float(m.group(1)) - (HOME_LAT + north)) < 1e-6
                           and abs(float(m.group(2)) - (HOME_LON + east)) < 1e-6 and abs(float(m.group(3)) - 5.0) < 1e-3)
        assert back is not None, f"`wp list` did not show item 2 back:\n{mp.output()}"

        n = len(mp.lines)
        mp.send("mode AUTO")
        assert mp.wait_for(r"Mode AUTO", 5, n) is not None, mp.output()
        # First waypoint (10 m north) and then the second (10 m north, 10 m east).
        msg, used = watch.wait_position(1, (10.0, 0.0, -5.0), tol=1.0, sim_timeout=25)
        assert used is not None, f"mission item 1 (10 m north) not reached: {msg}"
        msg, used = watch.wait_position(1, (10.0, 10.0, -5.0), tol=0.5, max_speed=0.5, sim_timeout=25)
        assert used is not None, f"mission item 2 (10 m north, 10 m east) not reached: {msg}"
        assert mp.wait_for(r"waypoint 2", 5, n) is not None, f"MISSION_CURRENT never showed seq 2:\n{mp.output()}"


def test_px4_long_set_mode_param_set_and_disarm(tmp_path):
    """Against PX4: `long DO_SET_MODE 1 4 3` is the working mode change
    (§3.3), `param set` encodes ints bytewise, and `disarm` goes to comp 0."""
    with start_fleet(["--fleet", "quad:1"]) as fleet, \
            MavProxy(fleet.vehicles[0].gcs_remote, tmp_path) as mp, \
            Gcs(f"udpin:127.0.0.1:{fleet.vehicles[0].api_remote}") as watch:
        connected(mp)
        assert mp.wait_for(r"Received \d+ parameters", 15) is not None, mp.output()
        n = len(mp.lines)
        mp.send("long DO_SET_MODE 1 4 3")
        assert mp.wait_for(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", 5, n) is not None, mp.output()
        mp.send("param set MIS_TAKEOFF_ALT 3.5")
        mp.send("param set SYS_FAILURE_EN 1")
        # The watch has not read while MAVProxy downloaded the parameters:
        # its socket holds seconds of API-link telemetry. Drop that backlog,
        # so the reply below is not queued behind it on a loaded machine.
        watch.drain()
        assert watch.heartbeat(1) is not None
        with watch.lock:
            watch.m.mav.param_request_read_send(1, 1, b"SYS_FAILURE_EN", -1)
        pv = watch.wait("PARAM_VALUE", cond=lambda m: m.param_id == "SYS_FAILURE_EN", sysid=1, timeout=3)
        assert pv is not None and pv.param_type == mavlink.MAV_PARAM_TYPE_INT32, f"SYS_FAILURE_EN {pv}"
        assert decode_bytewise_int(pv.param_value) == 1, f"MAVProxy `param set SYS_FAILURE_EN 1` stored {pv.param_value!r}"
        with watch.lock:
            watch.m.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
        pv = watch.wait("PARAM_VALUE", cond=lambda m: m.param_id == "MIS_TAKEOFF_ALT", sysid=1, timeout=3)
        assert pv is not None and pv.param_value == 3.5, f"MIS_TAKEOFF_ALT {pv}"
        n = len(mp.lines)
        mp.send("arm throttle")
        assert mp.wait_for(r"^ARMED", 5, n) is not None, mp.output()
        mp.send("disarm")
        assert mp.wait_for(r"DISARMED", 5, n) is not None, f"`disarm` (to component 0) did not disarm:\n{mp.output()}"


def test_vehicle_command_targets_one_of_three(tmp_path):
    """Three vehicles on one MAVProxy link: `vehicle 2` + `arm throttle`
    arms system 2 only (every vehicle receives the datagrams)."""
    with start_fleet(["--fleet", "quad:3"]) as fleet, \
            MavProxy(fleet.vehicles[0].gcs_remote, tmp_path) as mp:
        for sysid in (1, 2, 3):
            assert mp.wait_for(rf"Detected vehicle {sysid}:1", 10) is not None, mp.output()
        n = len(mp.lines)
        mp.send("vehicle 2", pause=1.0)
        mp.send("arm throttle")
        assert mp.wait_for(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", 5, n) is not None, mp.output()
        for v in fleet.vehicles:
            with Gcs(f"udpin:127.0.0.1:{v.api_remote}") as watch:
                hb = watch.heartbeat(v.sysid, timeout=3)
                assert hb is not None
                armed = bool(hb.base_mode & MODE_FLAG_ARMED)
                assert armed == (v.sysid == 2), f"system {v.sysid} armed={armed} after `vehicle 2` + `arm throttle`"
