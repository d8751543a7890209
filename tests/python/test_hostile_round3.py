"""Hostile input, round three (issue 28), against the real binary:
signed frames replayed on the other link or after a SETUP_SIGNING with the
same key, a future-dated signed frame, the vehicle's own signing
timestamps, special and full files in the recording folder, non-finite
numbers in params files, a spawn storm over HTTP, and a scenario whose
obstacle queries cost more per tick than the documented bound.

Every test here failed before the fix it checks.

Ports: the OS picks them (conftest.start_fleet), the control endpoint's
too (`--control-port 0`, read back as `fleet.control_port`).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import socket
import subprocess
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

from conftest import ROOT, binary, launch_fleet, start_fleet  # noqa: E402
from mavswarm.fleet import os_link_table, reserve_ports  # noqa: E402
from helpers import Gcs, recv_any, udp_socket  # noqa: E402

MAV = mavutil.mavlink
KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(40, 72))
EPOCH_2015 = 1420070400


def now_ts() -> int:
    """The wall clock as a MAVLink signing timestamp (10 µs since 2015)."""
    return int((time.time() - EPOCH_2015) * 100_000)


def http(port: int, method: str, path: str, body: dict | None = None, timeout: float = 30) -> tuple[int, dict]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, method=method,
                                 headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def vehicle(ctl: int, sysid: int) -> dict:
    code, vs = http(ctl, "GET", "/vehicles")
    assert code == 200, vs
    for v in vs:
        if v["sysid"] == sysid:
            return v
    raise AssertionError(f"no vehicle {sysid}")


def wait_for(pred, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while True:
        got = pred()
        if got:
            return got
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


class Signer:
    """A raw UDP peer that signs with pymavlink and keeps every datagram it
    sent, so that a test can replay one."""

    def __init__(self, to_port: int, key: bytes, sysid: int = 250, compid: int = 191, link_id: int = 7,
                 timestamp: int | None = None):
        self.sock = udp_socket()
        self.to = ("127.0.0.1", to_port)
        self.sent: list[bytes] = []
        self.mav = MAV.MAVLink(self, srcSystem=sysid, srcComponent=compid)
        self.mav.signing.secret_key = key
        self.mav.signing.sign_outgoing = True
        self.mav.signing.link_id = link_id
        self.mav.signing.timestamp = now_ts() if timestamp is None else timestamp

    def write(self, buf: bytes) -> None:  # pymavlink calls this from send()
        self.sent.append(bytes(buf))
        self.sock.sendto(buf, self.to)

    def replay(self, frame: bytes, to_port: int) -> None:
        self.sock.sendto(frame, ("127.0.0.1", to_port))

    def arm(self, target: int, arm: bool = True) -> bytes:
        self.mav.command_long_send(target, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1 if arm else 0,
                                   0, 0, 0, 0, 0, 0)
        return self.sent[-1]

    def close(self) -> None:
        self.sock.close()


def signing_scenario(key: bytes = KEY) -> str:
    return ('[[fleet]]\nparams = "quad"\n\n' + "[link]\n"
            + f'\n[link.signing]\nkey = "{key.hex()}"\nrequire = true\n')


def signature_timestamp(msg) -> int:
    buf = msg.get_msgbuf()
    return int.from_bytes(buf[-12:-6], "little")


def test_a_signed_arm_replayed_on_the_other_link_is_dropped():
    with start_fleet(["--control-port", "0"], scenario=signing_scenario()) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        gcs = Signer(v.gcs_local, KEY)
        try:
            arm = gcs.arm(v.sysid)
            wait_for(lambda: vehicle(ctl, v.sysid)["armed"], 10, "the signed ARM")
            gcs.arm(v.sysid, arm=False)
            wait_for(lambda: not vehicle(ctl, v.sysid)["armed"], 10, "the signed DISARM")
            before = vehicle(ctl, v.sysid)["api_link"]["rx_bad_signature"]
            # The captured ARM, on the same vehicle's API link.
            gcs.replay(arm, v.api_local)
            wait_for(lambda: vehicle(ctl, v.sysid)["api_link"]["rx_bad_signature"] > before, 10,
                     "the replay counted as a bad signature")
            time.sleep(0.5)
            assert not vehicle(ctl, v.sysid)["armed"], "the replayed ARM re-armed the vehicle"
        finally:
            gcs.close()
        assert fleet.stop() == 0


def test_setup_signing_with_the_same_key_keeps_the_replay_state():
    with start_fleet(["--control-port", "0"], scenario=signing_scenario()) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        gcs = Signer(v.gcs_local, KEY)
        try:
            arm = gcs.arm(v.sysid)
            wait_for(lambda: vehicle(ctl, v.sysid)["armed"], 10, "the signed ARM")
            gcs.arm(v.sysid, arm=False)
            wait_for(lambda: not vehicle(ctl, v.sysid)["armed"], 10, "the signed DISARM")
            setups = vehicle(ctl, v.sysid)["gcs_link"]["rx_signing_setups"]
            gcs.mav.setup_signing_send(v.sysid, 1, KEY, now_ts())
            wait_for(lambda: vehicle(ctl, v.sysid)["gcs_link"]["rx_signing_setups"] > setups, 10,
                     "the SETUP_SIGNING applied")
            before = vehicle(ctl, v.sysid)["gcs_link"]["rx_bad_signature"]
            gcs.replay(arm, v.gcs_local)
            wait_for(lambda: vehicle(ctl, v.sysid)["gcs_link"]["rx_bad_signature"] > before, 10,
                     "the replay counted as a bad signature")
            time.sleep(0.5)
            assert not vehicle(ctl, v.sysid)["armed"], "an old ARM worked again after SETUP_SIGNING"
        finally:
            gcs.close()
        assert fleet.stop() == 0


def test_a_future_timestamp_does_not_lock_out_a_correct_gcs():
    with start_fleet(["--control-port", "0"], scenario=signing_scenario()) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        # Ten minutes ahead, with the key.
        liar = Signer(v.gcs_local, KEY, sysid=251, link_id=3, timestamp=now_ts() + 600 * 100_000)
        try:
            before = vehicle(ctl, v.sysid)["gcs_link"]["rx_bad_signature"]
            liar.mav.param_request_read_send(v.sysid, 1, b"", 0)
            wait_for(lambda: vehicle(ctl, v.sysid)["gcs_link"]["rx_bad_signature"] > before, 10,
                     "the future-dated frame dropped")
            assert recv_any(liar.sock, 0.5) is None, "the future-dated peer was answered"
        finally:
            liar.close()
        # A new GCS with a correct clock is answered, and the vehicle's own
        # timestamps did not jump ahead (pymavlink would drop them).
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            gcs.m.setup_signing(KEY, sign_outgoing=True, link_id=9)
            hb = gcs.heartbeat(v.sysid, timeout=10)
            assert hb is not None and hb.get_signed(), "no signed HEARTBEAT for a correct GCS"
            assert abs(signature_timestamp(hb) - now_ts()) < 30 * 100_000, signature_timestamp(hb) - now_ts()
            gcs.m.mav.param_request_read_send(v.sysid, 1, b"", 0)
            pv = gcs.wait("PARAM_VALUE", sysid=v.sysid, timeout=10)
            assert pv is not None, "a correct GCS was locked out after a future-dated frame"
        assert fleet.stop() == 0


def test_outgoing_timestamps_rise_across_a_restart_of_the_stream_and_never_wrap():
    """A frame dated just below 2^48 (refused now; before, the vehicle took
    its clock from it and its next timestamps wrapped to 0...), then a new
    key by SETUP_SIGNING: the vehicle's timestamps keep rising, near the
    wall clock."""
    with start_fleet(["--control-port", "0"], scenario=signing_scenario()) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        end = Signer(v.gcs_local, KEY, sysid=252, link_id=4, timestamp=(1 << 48) - 50)
        try:
            for _ in range(3):
                end.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        finally:
            end.close()
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            gcs.m.setup_signing(KEY, sign_outgoing=True, link_id=10)
            stamps = []
            while len(stamps) < 3:
                hb = gcs.heartbeat(v.sysid, timeout=10)
                assert hb is not None, f"no signed HEARTBEAT after {stamps}"
                stamps.append(signature_timestamp(hb))
            # A new key, set by a signed SETUP_SIGNING: the stream restarts.
            gcs.m.mav.setup_signing_send(v.sysid, 1, OTHER_KEY, now_ts())
            gcs.m.setup_signing(OTHER_KEY, sign_outgoing=True, link_id=10)
            after = []
            deadline = time.monotonic() + 15
            while len(after) < 3 and time.monotonic() < deadline:
                hb = gcs.heartbeat(v.sysid, timeout=2)
                if hb is not None:
                    after.append(signature_timestamp(hb))
            assert len(after) == 3, f"no HEARTBEAT signed with the new key: {after}"
        seq = stamps + after
        assert seq == sorted(seq) and len(set(seq)) == len(seq), seq
        assert all(abs(t - now_ts()) < 60 * 100_000 for t in seq), [t - now_ts() for t in seq]
        assert fleet.stop() == 0


# ---- recording ----------------------------------------------------------


def run_recording(record: Path, *extra: str, timeout: float = 60) -> subprocess.CompletedProcess:
    # Ports the OS picks; it streams to sockets held here.
    sinks = reserve_ports(1) + reserve_ports(1)
    text = '[[fleet]]\nparams = "quad"\n\n' + os_link_table(*(s.getsockname()[1] for s in sinks))
    with tempfile.NamedTemporaryFile("w", suffix=".toml", prefix=".test-scenario-", delete=False, dir=ROOT) as f:
        f.write(text)
    try:
        return subprocess.run([binary(), "run", f.name, "--record", str(record), "--quiet", *extra],
                              cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    finally:
        os.unlink(f.name)
        for s in sinks:
            s.close()


@pytest.mark.parametrize("name", ["vehicle-1.tlog", "events.jsonl", "truth-1.csv"])
def test_a_fifo_in_the_record_folder_is_refused_before_start(tmp_path, name):
    """A FIFO named `vehicle-1.tlog` hung the run past --duration and
    SIGTERM; one named `events.jsonl` blocked it before it started."""
    os.mkfifo(tmp_path / name)
    r = run_recording(tmp_path, "--duration", "2", "--speed", "10", timeout=30)
    assert r.returncode != 0, r.stdout
    assert name in r.stderr and "FIFO" in r.stderr, r.stderr
    assert "ready" not in r.stdout, r.stdout


def test_a_symlink_out_of_the_record_folder_is_refused(tmp_path):
    outside = tmp_path / "outside.tlog"
    outside.write_bytes(b"keep me")
    rec = tmp_path / "rec"
    rec.mkdir()
    os.symlink(outside, rec / "vehicle-1.tlog")
    r = run_recording(rec, "--duration", "1", "--speed", "10", timeout=30)
    assert r.returncode != 0 and "symbolic link" in r.stderr, (r.returncode, r.stderr)
    assert outside.read_bytes() == b"keep me"


def test_a_full_disk_says_write_failed_and_the_run_goes_on(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        r = run_recording(mnt, "--duration", "60", "--speed", "20", timeout=120)
        assert r.returncode == 0, r.stderr
        assert "cannot write recording file" in r.stderr and "recording stops, the run goes on" in r.stderr, r.stderr
        # The run simulated to its end.
        assert "stopped" in r.stdout and "60." in r.stdout, r.stdout
        summary = json.loads((mnt / "summary.json").read_text())
        assert summary["write_failed"] is True, summary
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


# ---- non-finite numbers in files ----------------------------------------


@pytest.mark.parametrize(
    "table, key, value",
    [("battery", "capacity_mah", "nan"), ("battery", "internal_resistance_ohm", "inf"),
     ("sensors", "gps_latency_s", "-inf"), ("battery", "avionics_w", "1e400")],
)
def test_a_non_finite_number_in_a_params_file_exits_2_naming_the_key(tmp_path, table, key, value):
    quad = (ROOT / "params" / "quad.toml").read_text()
    if f"[{table}]" in quad:
        out, section = [], None
        for line in quad.splitlines():
            if line.startswith("["):
                section = line.strip("[] ")
            if section == table and line.split("=")[0].strip() == key:
                line = f"{key} = {value}"
            out.append(line)
        text = "\n".join(out) + "\n"
        assert text != quad, (table, key)
    else:
        text = quad + f"\n[{table}]\n{key} = {value}\n"
    params = tmp_path / "bad.toml"
    params.write_text(text)
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(f'[[fleet]]\nparams = "{params}"\n')
    inline = tmp_path / "inline.toml"
    inline.write_text(f'[[fleet]]\n[fleet.inline]\nkind = "multirotor"\n[fleet.inline.{table}]\n{key} = {value}\n')
    for args, names in (
        (["validate", str(scenario)], ["bad.toml", f"{table}.{key}"]),
        (["params", str(params)], ["bad.toml", f"{table}.{key}"]),
        (["run", str(scenario), "--duration", "1"], ["bad.toml", f"{table}.{key}"]),
        (["validate", str(inline)], ["inline.toml", f"fleet[0].inline.{table}.{key}"]),
    ):
        r = subprocess.run([binary(), *args], cwd=ROOT, capture_output=True, text=True, timeout=30)
        assert r.returncode == 2, (args, r.returncode, r.stdout, r.stderr)
        assert all(n in r.stderr for n in names), (args, r.stderr)
        assert "finite" in r.stderr or "overflow" in r.stderr, r.stderr


# ---- control requests that cannot stop the clock ------------------------


SPAWNS_PER_CLIENT = 40


def storm_client(ctl: int, seconds: float, results) -> None:
    """One client of the storm, in its own process: spawns as fast as they
    are answered (each takes the next vehicle ID, and its ports follow the
    ID: 8 × 40 of them stay in this file's range)."""
    spawned, errors = 0, []

    def raw(method: str, path: str, body: bytes = b"") -> tuple[int, bytes]:
        head = (f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{ctl}\r\nConnection: close\r\n"
                + (f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n" if body else "") + "\r\n")
        with socket.create_connection(("127.0.0.1", ctl), timeout=60) as s:
            s.sendall(head.encode() + body)
            data = b""
            while chunk := s.recv(1 << 20):
                data += chunk
        return int(data.split(b" ", 2)[1]), data.partition(b"\r\n\r\n")[2]

    deadline = time.monotonic() + seconds
    for _ in range(SPAWNS_PER_CLIENT):
        if time.monotonic() > deadline:
            break
        code, body = raw("POST", "/vehicles", b'{"params": "quad"}')
        if code == 409 and b"already in use" in body:
            continue  # a port the system gave another socket meanwhile
        if code != 201:
            errors.append((code, body[:200]))
            continue
        spawned += 1
    results.put((spawned, errors))


def test_eight_spawn_clients_keep_every_heartbeat_at_1_hz():
    """Eight clients spawning as fast as they are answered. The runner used
    to answer control requests for as long as one was waiting, and in the
    report (10 000 spawns) stopped ticking for 16 s. Now spawns are queued
    and applied two per tick, at most eight requests are answered between
    ticks, and this checks that the clock keeps running and vehicle 1's
    heartbeats come once per simulated second (timed by the ATTITUDE
    stamps around them). At this size (320 spawns, kept within this file's
    ports) the old runner did not stall either: this guards the behaviour,
    the /clock test below is the one that failed before."""
    with start_fleet(["--control-port", "0"], scenario='[[fleet]]\nparams = "quad"\n\n' + "[link]\n") as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        # Every vehicle streams to the one GCS port: a raw socket with a
        # large buffer and a frame walk keep up where pymavlink would not.
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 16 << 20)
        gcs.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # over the fleet's reservation
        gcs.bind(("127.0.0.1", v.gcs_remote))
        gcs.settimeout(0.2)
        stop = threading.Event()
        beats: list[tuple[float, int]] = []  # (wall, sim ms of the last ATTITUDE before it)

        def listen():
            last_ms = None
            while not stop.is_set():
                try:
                    data = gcs.recv(65536)
                except (TimeoutError, socket.timeout):
                    continue
                i = 0
                while i + 12 <= len(data) and data[i] == 0xFD:
                    n, flags, sysid, compid = data[i + 1], data[i + 2], data[i + 5], data[i + 6]
                    msgid = int.from_bytes(data[i + 7:i + 10], "little")
                    if sysid == v.sysid and compid == 1:
                        if msgid == 30:  # ATTITUDE: time_boot_ms first
                            last_ms = int.from_bytes(data[i + 10:i + 10 + min(n, 4)].ljust(4, b"\0"), "little")
                        elif msgid == 0 and last_ms is not None:
                            beats.append((time.monotonic(), last_ms))
                    i += 12 + n + (13 if flags & 1 else 0)

        listener = threading.Thread(target=listen, daemon=True)
        listener.start()
        time.sleep(2.5)
        counts = {"spawned": 0, "errors": []}
        lock = threading.Lock()


        ctx = multiprocessing.get_context("fork")
        results = ctx.Queue()
        t0_wall = time.monotonic()
        t0_sim = http(ctl, "GET", "/clock")[1]["sim_time_s"]
        # Eight client processes (threads here would starve the listener of
        # the interpreter and lose heartbeats in the socket's buffer).
        clients = [ctx.Process(target=storm_client, args=(ctl, 6.0, results)) for _ in range(8)]
        for c in clients:
            c.start()
        for c in clients:
            c.join(timeout=120)
        for _ in clients:
            spawned, errors = results.get(timeout=10)
            counts["spawned"] += spawned
            counts["errors"].extend(errors)
        t1_wall = time.monotonic()
        t1_sim = http(ctl, "GET", "/clock")[1]["sim_time_s"]
        time.sleep(1.5)
        stop.set()
        listener.join(timeout=5)
        gcs.close()
        assert not counts["errors"], counts["errors"][:5]
        assert counts["spawned"] >= 200, counts
        storm_beats = [ms for (w, ms) in beats if t0_wall <= w <= t1_wall]
        span = t1_sim - t0_sim
        wall = t1_wall - t0_wall
        # The clock kept running (before: it stood still for the storm).
        assert span >= 0.25 * wall, f"{span:.1f} s simulated in {wall:.1f} s of wall time"
        # One heartbeat per simulated second, none missing.
        assert span - 2 <= len(storm_beats) <= span + 2, (len(storm_beats), span)
        sim_s = [ms / 1000 for (_, ms) in beats]
        gaps = [b - a for a, b in zip(sim_s, sim_s[1:])]
        assert gaps and max(gaps) <= 1.5, f"heartbeat gaps in simulated time: {max(gaps):.2f} s"
        assert fleet.stop() == 0


def big_params_client(ctl: int, spawns: int, results) -> None:
    """One client of the big-file storm, in its own process: `spawns`
    spawns from `big.toml` (beside the scenario), one after another."""
    spawned, errors = 0, []
    body = b'{"params": "big.toml"}'
    for _ in range(spawns):
        head = (f"POST /vehicles HTTP/1.1\r\nHost: 127.0.0.1:{ctl}\r\nConnection: close\r\n"
                f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n")
        with socket.create_connection(("127.0.0.1", ctl), timeout=120) as s:
            s.sendall(head.encode() + body)
            data = b""
            while chunk := s.recv(1 << 20):
                data += chunk
        code = int(data.split(b" ", 2)[1])
        if code == 201:
            spawned += 1
        elif not (code == 409 and b"already in use" in data):
            errors.append((code, data.partition(b"\r\n\r\n")[2][:200]))
    results.put((spawned, errors))


def test_eight_spawn_clients_with_big_params_files_never_stop_the_clock(tmp_path):
    """The storm of issue 28 with a bounded number of spawns (and so of
    sockets): eight client processes spawn 80 quads from a 12 MB params
    file (a quad with a long comment). Before the fix, the runner read and
    parsed each file itself and answered every waiting request before it
    ticked again: with eight clients there always was one waiting, so no
    tick ran for the whole storm (the 16 s stall the report measured took
    ~10 000 spawns of a built-in airframe; a big file makes each spawn
    cost as much). Now the endpoint reads the file off the runner and the
    runner applies at most two spawns a tick: `/clock`, sampled all through
    the storm, advances between every two samples, and every vehicle of the
    fleet sends one heartbeat per simulated second, none missing."""
    quad = (ROOT / "params" / "quad.toml").read_text()
    pad = "".join(f"# padding {i:07d} " + "x" * 100 + "\n" for i in range(110_000))
    (tmp_path / "big.toml").write_text(quad.replace("[control]\n", "[control]\n" + pad))
    assert (tmp_path / "big.toml").stat().st_size > 12_000_000
    scenario = tmp_path / "storm.toml"
    scenario.write_text('[[fleet]]\nparams = "quad"\ncount = 3\n\n' + "[link]\n")
    fleet = launch_fleet(scenario=scenario, args=["--control-port", "0"], binary=binary(),
                         cwd=ROOT, control=False, wait_ready=False)
    ctl = fleet.control_port
    try:
        sysids = [v.sysid for v in fleet.vehicles]
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 16 << 20)
        gcs.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # over the fleet's reservation
        gcs.bind(("127.0.0.1", fleet.vehicles[0].gcs_remote))
        gcs.settimeout(0.2)
        stop = threading.Event()
        beats: dict[int, list[tuple[float, int]]] = {s: [] for s in sysids}  # (wall, sim ms)

        def listen():
            last_ms: dict[int, int] = {}
            while not stop.is_set():
                try:
                    data = gcs.recv(65536)
                except (TimeoutError, socket.timeout):
                    continue
                i = 0
                while i + 12 <= len(data) and data[i] == 0xFD:
                    n, flags, sysid, compid = data[i + 1], data[i + 2], data[i + 5], data[i + 6]
                    msgid = int.from_bytes(data[i + 7:i + 10], "little")
                    if sysid in beats and compid == 1:
                        if msgid == 30:  # ATTITUDE: time_boot_ms first
                            last_ms[sysid] = int.from_bytes(data[i + 10:i + 10 + min(n, 4)].ljust(4, b"\0"),
                                                            "little")
                        elif msgid == 0 and sysid in last_ms:
                            beats[sysid].append((time.monotonic(), last_ms[sysid]))
                    i += 12 + n + (13 if flags & 1 else 0)

        listener = threading.Thread(target=listen, daemon=True)
        listener.start()
        wait_for(lambda: all(len(b) >= 2 for b in beats.values()), 20, "heartbeats of the fleet")

        clock: list[float] = []
        clock_stop = threading.Event()

        def sample_clock():
            # Through the storm, and on until four samples are in: a fast
            # machine gets through the eighty spawns in under 1.5 s.
            while not (clock_stop.is_set() and len(clock) >= 4):
                clock.append(http(ctl, "GET", "/clock", timeout=120)[1]["sim_time_s"])
                clock_stop.wait(0.5)

        ctx = multiprocessing.get_context("fork")
        results = ctx.Queue()
        t0_wall = time.monotonic()
        t0_sim = http(ctl, "GET", "/clock")[1]["sim_time_s"]
        sampler = threading.Thread(target=sample_clock, daemon=True)
        sampler.start()
        clients = [ctx.Process(target=big_params_client, args=(ctl, 10, results)) for _ in range(8)]
        for c in clients:
            c.start()
        spawned, errors = 0, []
        for _ in clients:
            n, e = results.get(timeout=300)
            spawned += n
            errors.extend(e)
        for c in clients:
            c.join(timeout=10)
        clock_stop.set()
        sampler.join(timeout=130)
        t1_wall = time.monotonic()
        t1_sim = http(ctl, "GET", "/clock")[1]["sim_time_s"]
        time.sleep(1.5)
        stop.set()
        listener.join(timeout=5)
        gcs.close()

        assert not errors, errors[:5]
        assert spawned >= 70, spawned
        assert len(clock) >= 4, clock
        # The clock advanced between every two samples (before: it stood
        # still from the first spawn to the last).
        standing = [(a, b) for a, b in zip(clock, clock[1:]) if b <= a]
        assert not standing, f"/clock stood still during the storm: {standing[:5]} of {clock}"
        span = t1_sim - t0_sim
        assert span > 1.0, f"{span:.2f} s simulated during the storm"
        for sysid, bs in beats.items():
            # One heartbeat per simulated second during the storm, none
            # missing, and no gap in simulated time.
            storm = [ms for (w, ms) in bs if t0_wall <= w <= t1_wall]
            assert span - 2 <= len(storm) <= span + 2, (sysid, len(storm), span)
            sim_s = [ms / 1000 for (_, ms) in bs]
            gaps = [b - a for a, b in zip(sim_s, sim_s[1:])]
            assert gaps and max(gaps) <= 1.5, f"vehicle {sysid}: heartbeat gap of {max(gaps):.2f} s simulated"
        assert fleet.stop() == 0
    finally:
        fleet.stop()


def test_clock_reports_the_true_factor_when_no_tick_runs():
    """At a speed of 1e-6 no tick runs for hours; before, /clock kept the
    factor measured at full speed (1.0) for ever."""
    with start_fleet(["--control-port", "0"], scenario='[[fleet]]\nparams = "quad"\n\n' + "[link]\n") as fleet:
        ctl = fleet.control_port
        time.sleep(2.5)
        code, clock = http(ctl, "GET", "/clock")
        assert code == 200 and clock["real_time_factor"] > 0.3, clock
        code, clock = http(ctl, "POST", "/speed", {"speed": 1e-6})
        assert code == 200, clock
        time.sleep(1.2)
        http(ctl, "GET", "/clock")
        time.sleep(1.2)
        code, clock = http(ctl, "GET", "/clock")
        assert code == 200 and clock["real_time_factor"] < 0.01, clock
        assert fleet.stop() == 0


# ---- a per-tick cost with a bound ---------------------------------------


def test_big_geojson_buildings_with_a_72_sector_ring_hold_real_time(tmp_path):
    """Seven buildings of 60 000 vertices each and six quads with a
    72-sector proximity ring at 50 Hz over 500 m: before, every ray was
    tested against every footprint edge and the run fell to a real-time
    factor of 0.056 with no heartbeats (the report). Through the
    footprints' edge index and the per-tick ray budget
    (`obstacles::RAY_BUDGET_PER_TICK`: the rays beyond it keep their
    previous readings) it warns at start with the cost, keeps every
    heartbeat at one per simulated second, sends OBSTACLE_DISTANCE, and
    says at the end how many rays it skipped."""
    import math
    import re
    lat0, lon0 = 47.0, 8.0
    m_lat, m_lon = 111_132.0, 111_320.0 * math.cos(math.radians(lat0))
    features = []
    for b in range(7):
        a0 = b / 7 * 2 * math.pi
        cn, ce = 120 * math.cos(a0), 120 * math.sin(a0)
        n = 60000
        ring = []
        for k in range(n):
            a = k / n * 2 * math.pi
            r = 50 if k % 2 == 0 else 45
            # 7 decimals: a centimetre, and the file within its 16 MiB.
            ring.append([round(lon0 + (ce + r * math.sin(a)) / m_lon, 7),
                         round(lat0 + (cn + r * math.cos(a)) / m_lat, 7)])
        ring.append(ring[0])
        features.append({"type": "Feature", "properties": {"height": 40},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}})
    (tmp_path / "buildings.geojson").write_text(
        json.dumps({"type": "FeatureCollection", "features": features}, separators=(",", ":")))
    # Every vehicle streams to the one GCS port: this socket's, bound first
    # (the vehicles bind ports the OS picks; their API links stream nowhere).
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 16 << 20)
    gcs.bind(("127.0.0.1", 0))
    scenario = tmp_path / "city.toml"
    scenario.write_text(
        "[home]\nlat_deg = 47.0\nlon_deg = 8.0\nalt_msl_m = 400\n\n"
        '[[fleet]]\nparams = "quad"\ncount = 6\nproximity_ring_sectors = 72\n'
        "proximity_rate_hz = 50\nproximity_range_m = 500\n\n"
        '[[obstacle]]\ntype = "geojson"\nfile = "buildings.geojson"\n\n'
        + os_link_table(gcs.getsockname()[1], 0))
    gcs.settimeout(0.2)
    beats: dict[int, list[int]] = {}  # sysid: sim ms of the ATTITUDE before each heartbeat
    obstacle_distance: set[int] = set()
    stop = threading.Event()

    def listen():
        last_ms: dict[int, int] = {}
        while not stop.is_set():
            try:
                data = gcs.recv(65536)
            except (TimeoutError, socket.timeout):
                continue
            i = 0
            while i + 12 <= len(data) and data[i] == 0xFD:
                n, flags, sysid, compid = data[i + 1], data[i + 2], data[i + 5], data[i + 6]
                msgid = int.from_bytes(data[i + 7:i + 10], "little")
                if compid == 1:
                    if msgid == 30:  # ATTITUDE: time_boot_ms first
                        last_ms[sysid] = int.from_bytes(data[i + 10:i + 10 + min(n, 4)].ljust(4, b"\0"), "little")
                    elif msgid == 0 and sysid in last_ms:
                        beats.setdefault(sysid, []).append(last_ms[sysid])
                    elif msgid == 330:
                        obstacle_distance.add(sysid)
                i += 12 + n + (13 if flags & 1 else 0)

    listener = threading.Thread(target=listen, daemon=True)
    listener.start()
    try:
        r = subprocess.run([binary(), "run", str(scenario), "--duration", "12", "--quiet"], cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
    finally:
        time.sleep(0.5)
        stop.set()
        listener.join(timeout=5)
        gcs.close()
    assert r.returncode == 0, r.stderr
    # Over the bound: said at start, with its cost.
    assert "shape tests in one tick" in r.stderr, r.stderr
    # The budget was spent, said once, and counted at the end.
    assert r.stderr.count("rays spent the budget") == 1, r.stderr
    m = re.search(r"range sensors: (\d+) rays skipped over the per-tick budget", r.stdout)
    assert m and int(m.group(1)) > 0, r.stdout
    m = re.search(r"stopped: ([0-9.]+) s simulated", r.stdout)
    assert m and abs(float(m.group(1)) - 12.0) < 0.1, r.stdout
    # Every vehicle: one heartbeat per simulated second, none missing, and
    # its proximity ring on the wire.
    assert sorted(beats) == [1, 2, 3, 4, 5, 6], sorted(beats)
    assert obstacle_distance == {1, 2, 3, 4, 5, 6}, obstacle_distance
    for sysid, ms in beats.items():
        sim_s = [t / 1000 for t in ms]
        assert len(sim_s) >= 10, (sysid, sim_s)
        gaps = [b - a for a, b in zip(sim_s, sim_s[1:])]
        assert max(gaps) <= 1.5, f"vehicle {sysid}: heartbeat gap of {max(gaps):.2f} s simulated"
