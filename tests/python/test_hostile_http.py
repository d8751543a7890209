"""Hostile input: the control endpoint against a web page and a careless or
malicious local client, the CLI and scenario files against values that would
run for ever or exhaust memory, and a closed standard output.

Every test here failed before the fix it checks (Host/Origin checks, the
body type and size limits, JSON errors, pose bounds, params confinement,
the connection cap and header timeout, bounded CLI values and files, a
broken pipe as a clean exit).

Ports: the OS picks them (conftest.start_fleet), the control endpoint's
too (`--control-port 0`, read back as `fleet.control_port`).
"""

from __future__ import annotations

import json
import os
import resource
import socket
import subprocess
import tempfile
import time

import pytest

from conftest import ROOT, binary, start_fleet
from mavswarm.fleet import os_link_table, reserve_ports

# The control port of the module's fleet (the OS picks it: the `fleet`
# fixture sets it; only the tests that take that fixture use it).
CONTROL = 0


def raw_http(port: int, method: str, path: str, headers: dict | None = None, body: bytes = b"") -> tuple[int, dict]:
    """One request over a raw socket (so that Host and Origin are exactly
    what the test says); returns the status and the JSON body."""
    h = {"Host": f"127.0.0.1:{port}", "Connection": "close"}
    h.update(headers or {})
    if body:
        h["Content-Length"] = str(len(body))
    head = f"{method} {path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items()) + "\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        try:
            s.sendall(head.encode() + body)
        except (BrokenPipeError, ConnectionResetError):
            pass
        data = b""
        while True:
            try:
                chunk = s.recv(65536)
            except ConnectionResetError:
                break
            if not chunk:
                break
            data += chunk
    head_part, _, payload = data.partition(b"\r\n\r\n")
    status = int(head_part.split(b" ", 2)[1])
    return status, json.loads(payload) if payload else {}


def api(method: str, path: str, body: dict | None = None, **headers) -> tuple[int, dict]:
    data = b"" if body is None else json.dumps(body).encode()
    h = {"Content-Type": "application/json"} if body is not None else {}
    h.update({k.replace("_", "-"): v for k, v in headers.items()})
    return raw_http(CONTROL, method, path, h, data)


@pytest.fixture(scope="module")
def fleet():
    global CONTROL
    with start_fleet(["--control-port", "0"], scenario='[[fleet]]\nparams = "quad"\n') as f:
        CONTROL = f.control_port
        yield f


def paused_at_2s() -> float:
    code, clock = api("POST", "/pause")
    assert code == 200, clock
    code, clock = api("POST", "/step", {"seconds": 2.0})
    assert code == 200, clock
    return clock["sim_time_s"]


def test_a_host_of_another_name_is_refused(fleet):
    code, err = api("GET", "/clock", Host=f"evil.example:{CONTROL}")
    assert code == 403 and "Host" in err["error"], err
    code, err = api("GET", "/clock", Host="127.0.0.1:1")
    assert code == 403, err
    for ok in (f"127.0.0.1:{CONTROL}", f"localhost:{CONTROL}"):
        code, clock = api("GET", "/clock", Host=ok)
        assert code == 200 and "sim_time_s" in clock, (ok, clock)
    # The Host must name the address actually bound (127.0.0.1 here), not
    # any loopback name.
    code, err = api("GET", "/clock", Host=f"[::1]:{CONTROL}")
    assert code == 403 and "127.0.0.1" in err["error"], err


def test_the_host_check_follows_the_bound_address():
    """Bound to ::ffff:127.0.0.1 (the IPv4-mapped spelling of 127.0.0.1) the
    endpoint listens on 127.0.0.1 and takes Host 127.0.0.1:PORT; bound to
    ::1 it takes [::1]:PORT and refuses 127.0.0.1:PORT (before, every
    endpoint took all three loopback names, whatever it was bound to)."""
    with start_fleet(["--control-port", "0", "--bind", "::ffff:127.0.0.1"],
                     scenario='[[fleet]]\nparams = "quad"\n') as fleet:
        port = fleet.control_port
        code, clock = raw_http(port, "GET", "/clock")
        assert code == 200, clock
        assert fleet.stop() == 0
    if not socket.has_ipv6:
        pytest.skip("no IPv6 here")
    try:
        socket.create_server(("::1", 0), family=socket.AF_INET6).close()
    except OSError:
        pytest.skip("no ::1 here")
    with start_fleet(["--control-port", "0", "--bind", "::1"],
                     scenario='[[fleet]]\nparams = "quad"\n') as fleet:
        port = fleet.control_port
        assert fleet.control_url == f"http://[::1]:{port}", fleet.control_url
        def get(host: str) -> int:
            with socket.create_connection(("::1", port), timeout=30) as s:
                s.sendall(f"GET /clock HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n".encode())
                data = b""
                while chunk := s.recv(65536):
                    data += chunk
            return int(data.split(b" ", 2)[1])
        assert get(f"[::1]:{port}") == 200
        assert get(f"localhost:{port}") == 200
        assert get(f"127.0.0.1:{port}") == 403
        assert fleet.stop() == 0


def test_a_cross_origin_reset_is_refused_and_the_clock_kept(fleet):
    before = paused_at_2s()
    assert before >= 2.0
    code, err = api("POST", "/reset", Origin="http://evil.example")
    assert code == 403 and "Origin" in err["error"], err
    code, clock = api("GET", "/clock")
    assert code == 200 and clock["sim_time_s"] >= before, clock
    # Its own origin is fine.
    code, clock = api("POST", "/resume", Origin=f"http://127.0.0.1:{CONTROL}")
    assert code == 200, clock


def test_a_body_that_is_not_json_is_415(fleet):
    code, err = raw_http(CONTROL, "POST", "/pause", {"Content-Type": "text/plain"}, b"pause")
    assert code == 415 and "application/json" in err["error"], err
    code, err = raw_http(CONTROL, "POST", "/step", {"Content-Type": "application/x-www-form-urlencoded"}, b"seconds=1")
    assert code == 415, err
    code, clock = api("GET", "/clock")
    assert code == 200 and clock["paused"] is False, clock


def test_routes_without_a_body_take_none_or_an_empty_object(fleet):
    code, clock = api("POST", "/pause")
    assert code == 200 and clock["paused"] is True
    code, clock = api("POST", "/resume", {})
    assert code == 200 and clock["paused"] is False
    code, err = api("POST", "/pause", {"now": True})
    assert code == 400 and "no body" in err["error"], err


def test_a_wrong_method_is_405_json_and_an_unknown_route_404_json(fleet):
    code, err = api("PUT", "/clock")
    assert code == 405 and "error" in err and "GET" in err["error"], err
    code, err = api("GET", "/pause")
    assert code == 405 and "POST" in err["error"], err
    code, err = api("GET", "/no/such/route")
    assert code == 404 and "error" in err, err


def test_a_1_mib_body_is_413(fleet):
    body = json.dumps({"seconds": 1.0, "pad": "x" * (1 << 20)}).encode()
    code, err = raw_http(CONTROL, "POST", "/step", {"Content-Type": "application/json"}, body)
    assert code == 413 and "64 KiB" in err["error"], err


def test_a_bad_field_is_400_naming_it(fleet):
    code, err = api("POST", "/vehicles", {"params": "quad", "flavor": "betaflight"})
    assert code == 400 and err["error"].startswith("flavor"), err
    code, err = api("POST", "/vehicles", {"params": "quad", "yaw_deg": 1e9})
    assert code == 400 and err["error"].startswith("yaw_deg"), err
    code, err = api("POST", "/step", {"seconds": 1e300})
    assert code == 400 and err["error"].startswith("seconds"), err
    code, err = api("DELETE", "/vehicles/1?network=1000000")
    assert code == 400 and err["error"].startswith("network"), err
    code, err = api("POST", "/vehicles/1/teleport", {"position_ned_m": [0, 0, 0], "yaw_deg": float("inf")})
    # JSON has no infinity: Python writes `Infinity`, which is not JSON.
    assert code == 400, err


def test_a_teleport_to_1e39_m_is_400_and_the_vehicle_stays(fleet):
    api("POST", "/pause")
    code, vehicles = api("GET", "/vehicles")
    assert code == 200
    before = vehicles[0]["position_ned_m"]
    code, err = api("POST", "/vehicles/1/teleport", {"position_ned_m": [1e39, 0, 0]})
    assert code == 400 and err["error"].startswith("position_ned_m"), err
    code, err = api("POST", "/vehicles/1/teleport", {"position_ned_m": [0, 0, -3.4e38]})
    assert code == 400 and err["error"].startswith("position_ned_m"), err
    code, vehicles = api("GET", "/vehicles")
    assert vehicles[0]["position_ned_m"] == before, vehicles[0]
    api("POST", "/resume")


def test_a_spawn_at_1e308_m_is_400_and_nothing_spawns(fleet):
    code, err = api("POST", "/vehicles", {"params": "quad", "position_ned_m": [0, 1e308, 0]})
    assert code == 400 and err["error"].startswith("position_ned_m"), err
    code, clock = api("GET", "/clock")
    assert clock["vehicles"] == 1, clock


def test_a_spawn_from_outside_the_scenario_folder_is_refused(fleet):
    outside = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False)
    outside.write((ROOT / "params" / "quad.toml").read_text())
    outside.close()
    try:
        for params in ("../../etc/passwd", "/etc/passwd", outside.name, "params/../../../etc/passwd"):
            code, err = api("POST", "/vehicles", {"params": params})
            assert code == 403 and "--allow-params-anywhere" in err["error"], (params, err)
        code, clock = api("GET", "/clock")
        assert clock["vehicles"] == 1, clock
    finally:
        os.unlink(outside.name)
    # A file under the folder loads.
    code, info = api("POST", "/vehicles", {"params": "params/hexa.toml", "position_ned_m": [0, 5, 0]})
    assert code == 201 and info["type"] == "hexarotor", info
    code, gone = api("DELETE", f"/vehicles/{info['sysid']}")
    assert code == 200, gone


def test_allow_params_anywhere_lifts_the_folder_limit():
    outside = tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False)
    outside.write((ROOT / "params" / "hexa.toml").read_text())
    outside.close()
    try:
        args = ["--control-port", "0", "--allow-params-anywhere"]
        with start_fleet(args, scenario='[[fleet]]\nparams = "quad"\n') as fleet:
            port = fleet.control_port
            body = json.dumps({"params": outside.name, "position_ned_m": [0, 5, 0]}).encode()
            code, info = raw_http(port, "POST", "/vehicles", {"Content-Type": "application/json"}, body)
            assert code == 201 and info["type"] == "hexarotor", info
            assert fleet.stop() == 0
    finally:
        os.unlink(outside.name)


def test_a_spawn_error_keeps_the_reason(fleet):
    big = ROOT / ".test-hostile-big.toml"
    with open(big, "wb") as f:
        f.truncate(17 * 1024 * 1024)
    try:
        code, err = api("POST", "/vehicles", {"params": big.name})
        assert code == 400 and "16 MiB" in err["error"] and big.name in err["error"], err
    finally:
        big.unlink()
    code, err = api("POST", "/vehicles", {"params": "no-such-airframe"})
    assert code == 400 and "no such params file" in err["error"], err


def test_a_spawn_whose_port_is_taken_says_address_in_use():
    # A fixed GCS local port (the only way a spawn can meet a taken port):
    # two consecutive ports the OS gave; vehicle 0 binds the first (freed
    # just before), and the second stays held here, "someone else's".
    first, taken = reserve_ports(2)
    gcs_local = first.getsockname()[1]
    first.close()
    sinks = reserve_ports(1) + reserve_ports(2)  # where the two vehicles stream
    table = os_link_table(sinks[0].getsockname()[1], sinks[1].getsockname()[1])
    scenario = '[[fleet]]\nparams = "quad"\n\n' + table.replace("gcs_local_port = 0", f"gcs_local_port = {gcs_local}")
    with start_fleet(["--control-port", "0"], scenario=scenario) as fleet:
        port = fleet.control_port
        # Vehicle 1 prefers vehicle 0's GCS port + 1: someone else has it.
        assert fleet.vehicles[0].gcs_local + 1 == taken.getsockname()[1]
        try:
            code, err = raw_http(port, "POST", "/vehicles", {"Content-Type": "application/json"}, b'{"params": "quad"}')
            assert code == 409 and "Address already in use" in err["error"], err
        finally:
            for s in [taken, *sinks]:
                s.close()
        assert fleet.stop() == 0


def test_many_idle_connections_do_not_lock_the_endpoint_out():
    """300 idle sockets against a process allowed 256 file descriptors:
    without a cap and a header timeout, accept fails with EMFILE for as long
    as the idle sockets stay open, and GET /clock is never answered."""
    with start_fleet(["--control-port", "0"], scenario='[[fleet]]\nparams = "quad"\n') as fleet:
        port = fleet.control_port
        resource.prlimit(fleet.proc.pid, resource.RLIMIT_NOFILE, (256, 256))
        idle = []
        try:
            for _ in range(300):
                idle.append(socket.create_connection(("127.0.0.1", port), timeout=10))
            deadline = time.monotonic() + 60
            answered = None
            while time.monotonic() < deadline:
                try:
                    code, clock = raw_http(port, "GET", "/clock")
                except (OSError, ValueError, IndexError):
                    time.sleep(0.2)
                    continue
                if code == 200:
                    answered = clock
                    break
                assert code == 503 and "too many connections" in clock["error"], clock
                time.sleep(0.2)
            assert answered is not None and "sim_time_s" in answered, "GET /clock never answered"
        finally:
            for s in idle:
                s.close()
        # The fleet is still healthy and stops cleanly.
        code, clock = raw_http(port, "GET", "/clock")
        assert code == 200, clock
        assert fleet.stop() == 0


def test_slow_clients_cannot_lock_the_operator_out():
    """64 connections that never finish their request head, 4 from each of
    16 loopback addresses: before, they held all 64 places and a
    legitimate request got 503 for the 5 s of the header timeout. Now a
    new connection closes the oldest slow one (unfinished after 1 s) when
    every place is taken, and a peer keeps at most 4 slow ones: every
    legitimate request is answered."""
    with start_fleet(["--control-port", "0"], scenario='[[fleet]]\nparams = "quad"\n') as fleet:
        port = fleet.control_port
        slow = []
        try:
            head = f"GET /clock HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n".encode()
            for i in range(64):
                s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                s.bind((f"127.0.0.{2 + i // 4}", 0))
                s.settimeout(10)
                s.connect(("127.0.0.1", port))
                s.sendall(head)
                slow.append(s)
            # Slow: still unfinished a second later.
            time.sleep(1.3)
            codes = [raw_http(port, "GET", "/clock")[0] for _ in range(20)]
            assert codes == [200] * 20, codes

            def closed(socks) -> int:
                # Quick looks: the 5 s header timeout closes them all later.
                n = 0
                for s in socks:
                    s.settimeout(0.02)
                    try:
                        if s.recv(1) == b"":
                            n += 1
                    except (TimeoutError, socket.timeout):
                        pass
                    except ConnectionResetError:
                        n += 1
                return n

            # The first legitimate request closed a slow connection to get
            # in (each gives its place back when answered).
            assert closed(slow) >= 1, "no slow connection was closed"
            # Ten slow ones from one more address, then one more from it:
            # that address keeps at most 4 unfinished ones.
            mine = []
            for _ in range(10):
                s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                s.bind(("127.0.0.200", 0))
                s.settimeout(10)
                s.connect(("127.0.0.1", port))
                s.sendall(head)
                mine.append(s)
            slow.extend(mine)
            time.sleep(1.3)
            extra = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            extra.bind(("127.0.0.200", 0))
            extra.connect(("127.0.0.1", port))
            slow.append(extra)
            time.sleep(0.3)
            assert closed(mine) >= 7, "one address kept more than 4 slow connections"
        finally:
            for s in slow:
                s.close()
        assert fleet.stop() == 0


def test_a_closed_stdout_is_a_clean_exit():
    """`mavswarm run ... | head -1`: exit 0, no panic."""
    # Ports the OS picks; it streams to sockets held here.
    sinks = reserve_ports(1) + reserve_ports(1)
    scenario = tempfile.NamedTemporaryFile("w", suffix=".toml", prefix=".test-scenario-", delete=False, dir=ROOT)
    scenario.write('[[fleet]]\nparams = "quad"\n\n'
                   + os_link_table(sinks[0].getsockname()[1], sinks[1].getsockname()[1]))
    scenario.close()
    try:
        proc = subprocess.Popen(
            [binary(), "run", scenario.name, "--duration", "2", "--speed", "10"],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        first = proc.stdout.readline()
        assert first.startswith(b"mavswarm "), first
        proc.stdout.close()
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, (proc.returncode, err.decode())
        assert b"panicked" not in err, err.decode()
    finally:
        os.unlink(scenario.name)
        for s in sinks:
            s.close()


def mavswarm(*args: str, scenario: str | None = None) -> subprocess.CompletedProcess:
    path = None
    if scenario is not None:
        f = tempfile.NamedTemporaryFile("w", suffix=".toml", prefix=".test-scenario-", delete=False, dir=ROOT)
        f.write(scenario)
        f.close()
        path = f.name
        args = tuple(a.replace("{scenario}", path) for a in args)
    try:
        return subprocess.run([binary(), *args], cwd=ROOT, capture_output=True, text=True, timeout=120)
    finally:
        if path:
            os.unlink(path)


BATCH = "[sim]\nduration_s = 1\n[[fleet]]\nparams = \"quad\"\n"


@pytest.mark.parametrize(
    "args, scenario, names",
    [
        (("run", "--duration", "1e300"), None, "--duration"),
        (("run", "--duration=-1"), None, "--duration"),
        (("run", "--speed", "5000"), None, "--speed"),
        (("run", "--fleet", "quad:20000"), None, "--fleet"),
        (("run", "--fleet", "quad:4000000000"), None, "--fleet"),
        # Every spelling of "any address", and addresses that are not one
        # address of this machine.
        (("run", "--bind", "::ffff:0.0.0.0", "--control-port", "0"), None, "every interface"),
        (("run", "--bind", "::0.0.0.0", "--control-port", "0"), None, "every interface"),
        (("run", "--bind", "0:0:0:0:0:0:0:0", "--control-port", "0"), None, "every interface"),
        (("run", "--bind", "[::ffff:0.0.0.0]", "--control-port", "0"), None, "--bind"),
        (("run", "--bind", "[::]", "--control-port", "0"), None, "--bind"),
        (("run", "--bind", "000.000.000.000", "--control-port", "0"), None, "--bind"),
        (("run", "--bind", "255.255.255.255", "--control-port", "0"), None, "broadcast"),
        (("run", "--bind", "224.0.0.1", "--control-port", "0"), None, "multicast"),
        (("run", "--bind", "192.0.2.1", "--control-port", "0"), None, "not an address of this machine"),
        (("view", ".", "--bind", "::ffff:0.0.0.0"), None, "every interface"),
        (("batch", "{scenario}", "--jobs", "100000"), BATCH, "--jobs"),
        (("batch", "{scenario}", "--runs", "1000000000000"), BATCH, "--runs"),
        (("batch", "{scenario}", "--sweep", "env.gust_std_mps=0..1:1000000000000"), BATCH, "--sweep"),
        (
            ("batch", "{scenario}", "--sweep", "env.gust_std_mps=0..1:100000", "--sweep", "sim.seed=0..9:100000"),
            BATCH,
            "--sweep",
        ),
        (
            ("batch", "{scenario}", "--sweep", "env.gust_std_mps=0..1:1000", "--sweep", "sim.collision_radius_m=0..1:1000"),
            BATCH,
            "100000 runs",
        ),
        (("batch", "{scenario}", "--duration", "1e300"), BATCH, "--duration"),
        (("validate", "{scenario}"), "[spawn]\nspacing_m = 1e308\n[[fleet]]\nparams = \"quad\"\ncount = 2\n", "spawn.spacing_m"),
        (("validate", "{scenario}"), "[[fleet]]\nparams = \"quad\"\ncount = 1000000000\n", "fleet[0].count"),
        (("validate", "{scenario}"), "[[fleet]]\nparams = \"quad\"\nmission = \"/dev/zero\"\n", "/dev/zero"),
        (("validate", "{scenario}"), "[sim]\nduration_s = 1e300\n[[fleet]]\nparams = \"quad\"\n", "sim.duration_s"),
    ],
)
def test_cli_and_scenario_bounds_exit_2_naming_the_flag_or_key(args, scenario, names):
    r = mavswarm(*args, scenario=scenario)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "panicked" not in r.stderr, r.stderr
    if names is not None:
        assert names in r.stderr, r.stderr
