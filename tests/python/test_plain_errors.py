"""Issue 26: errors in plain words. Each bad input runs the real binary and
checks the message (what it names, what it must not say) and the exit
code; the ones that load a fleet exit before any vehicle line or `ready`
(no socket opened). Then the flags that answer them: `--port-base` moves
a fleet's ports, and a busy port says which flag moves it."""

from __future__ import annotations

import json
import random
import socket
import subprocess
from pathlib import Path

import pytest

from conftest import ROOT, binary
from mavswarm.fleet import os_link_table, reserve_ports

QUAD = (ROOT / "params" / "quad.toml").read_text()


def mavswarm(args, cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([binary(), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


def quad_with(key: str, value: str) -> str:
    """The quad's params with `key = value` in place of its own line."""
    lines = [f"{key} = {value}" if ln.split("=")[0].strip() == key else ln for ln in QUAD.splitlines()]
    assert any(ln == f"{key} = {value}" for ln in lines), key
    return "\n".join(lines) + "\n"


def line_of(text: str, start: str) -> int:
    return next(i + 1 for i, ln in enumerate(text.splitlines()) if ln.startswith(start))


BAD_MASS = quad_with("mass_kg", '"heavy"')
NEG_MASS = quad_with("mass_kg", "-3.0")
RUST_WORDS = ("u8", "u16", "u32", "u64", "usize", "i64", "f32", "f64", "struct ", "-- -")

CASES = [
    # (id, args, files, must say, exit code)
    ("missing params file named with scenario and key",
     ["validate", "s.toml"], {"s.toml": '[sim]\nseed = 1\n\n[[fleet]]\nparams = "params/my_quad.toml"\n'},
     ["s.toml: fleet[0].params: params/my_quad.toml", "no such params file", "(line 5)"], 2),
    ("missing params file named in run too",
     ["run", "s.toml"], {"s.toml": '[[fleet]]\nparams = "params/my_quad.toml"\n'},
     ["s.toml: fleet[0].params: params/my_quad.toml", "(line 2)"], 2),
    ("params type error has its line",
     ["validate", "s.toml"], {"s.toml": '[[fleet]]\nparams = "q.toml"\n', "q.toml": BAD_MASS},
     ["q.toml: airframe.mass_kg:", "expected a number", f"(line {line_of(BAD_MASS, 'mass_kg')})"], 2),
    ("params range error has its line",
     ["params", "q.toml"], {"q.toml": NEG_MASS},
     ["q.toml: airframe.mass_kg: expected a positive number, got -3", f"(line {line_of(NEG_MASS, 'mass_kg')})"], 2),
    ("params unknown key has its line",
     ["validate", "s.toml"], {"s.toml": '[[fleet]]\nparams = "q.toml"\n', "q.toml": QUAD + "bogus_key = 1\n"},
     ["q.toml: battery.bogus_key: unknown field", f"(line {len(QUAD.splitlines()) + 1})"], 2),
    ("negative count in plain words",
     ["validate", "s.toml"], {"s.toml": '[[fleet]]\nparams = "quad"\ncount = -1\n'},
     ["fleet[0].count", "expected a whole number ≥ 0", "(line 3)"], 2),
    ("fractional count in plain words",
     ["run", "s.toml"], {"s.toml": '[[fleet]]\nparams = "quad"\ncount = 1.5\n'},
     ["fleet[0].count", "expected a whole number ≥ 0"], 2),
    ("string for a number in plain words",
     ["validate", "s.toml"], {"s.toml": '[sim]\nphysics_rate_hz = "fast"\n[[fleet]]\nparams = "quad"\n'},
     ["sim.physics_rate_hz", "expected a number (line 2)"], 2),
    ("scenario range error has its line",
     ["validate", "s.toml"], {"s.toml": '[[fleet]]\nparams = "quad"\n\n[sim]\nphysics_rate_hz = 5.0\n'},
     ["sim.physics_rate_hz: expected a number in [50, 10000], got 5 (line 5)"], 2),
    ("comma-separated --fleet hints at repeating the flag",
     ["run", "--fleet", "quad:20,plane:10"], {},
     ["--fleet quad:20 --fleet plane:10", "repeat the flag"], 2),
    ("--duration -5 answered with its range",
     ["run", "--fleet", "quad:1", "--duration", "-5"], {},
     ["--duration: expected a number of seconds in (0, 1000000], got -5"], 2),
    ("--speed -1 answered with its range",
     ["run", "--fleet", "quad:1", "--speed", "-1"], {},
     ["--speed: expected a number in (0, 1000], got -1"], 2),
    ("batch --duration -5 answered with its range",
     ["batch", "s.toml", "--duration", "-5"], {"s.toml": '[[fleet]]\nparams = "quad"\n'},
     ["--duration: expected a number of seconds in (0, 1000000]", "got -5"], 2),
    ("batch --runs -1 in plain words",
     ["batch", "s.toml", "--runs", "-1"], {"s.toml": '[[fleet]]\nparams = "quad"\n'},
     ["--runs", "expected a whole number ≥ 0"], 2),
    ("batch --runs 0 says the flag once",
     ["batch", "s.toml", "--runs", "0", "--duration", "1"], {"s.toml": '[[fleet]]\nparams = "quad"\n'},
     ["mavswarm: --runs: expected 1 to 100000 runs, got 0"], 2),
    ("batch --jobs x in plain words",
     ["batch", "s.toml", "--jobs", "x"], {"s.toml": '[[fleet]]\nparams = "quad"\n'},
     ["--jobs", "expected a whole number ≥ 0"], 2),
    ("--port-base outside its range",
     ["run", "--fleet", "quad:1", "--port-base", "80"], {},
     ["--port-base", "from 1024 to 61000"], 2),
    ("--port-base with the scenario's own ports",
     ["run", "s.toml", "--port-base", "20000"], {"s.toml": '[link]\napi_local_port = 30000\n\n[[fleet]]\nparams = "quad"\n'},
     ["s.toml: link.api_local_port:", "--port-base", "(line 2)"], 2),
    ("--control-port outside its range",
     ["run", "--fleet", "quad:1", "--control-port", "70000"], {},
     ["--control-port", "from 0 to 65535"], 2),
    ("a bad .plan says its line once",
     ["validate", "s.toml"], {"s.toml": '[[fleet]]\nparams = "quad"\nmission = "bad.plan"\n',
                              "bad.plan": '{"fileType": "Plan", "mission": {"items": [}'},
     ["fleet[0].mission: bad.plan", "line 1 column 44"], 2),
    ("bench fleet size out of its range",
     ["bench", "--fleets-only", "--sizes", "500,0"], {}, ["--sizes: expected fleet sizes of 1 to 20000, got 0"], 1),
    ("bench step vehicles out of its range",
     ["bench", "--step-vehicles", "1000000"], {}, ["--step-vehicles: expected 1 to 100000, got 1000000"], 1),
    ("summary of a folder without a summary says the OS error once",
     ["summary", "rec"], {"rec/.keep": ""},
     ["rec/summary.json", "No such file or directory (os error 2)"], 1),
]


@pytest.mark.parametrize("args,files,says,code", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_answered_in_plain_words(tmp_path, args, files, says, code):
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    r = mavswarm(args, tmp_path)
    assert r.returncode == code, (r.returncode, r.stdout, r.stderr)
    err = r.stderr
    for s in says:
        assert s in err, f"{s!r} not in {err!r}"
    # Plain words: no Rust type names, no clap tip to write `-- -5`.
    for w in RUST_WORDS:
        assert f"expected {w}" not in err and "use '-- -" not in err, err
    # Nothing said twice (the OS error, the position, the key).
    for piece in ("(os error 2)", "column 44", "--runs", "fleet[0].params"):
        assert err.count(piece) <= 1, err
    # Exits before any vehicle is set up: no vehicle line, no `ready`.
    assert "sysid" not in r.stdout and "ready" not in r.stdout, r.stdout


def test_counts_agree_with_their_noun(tmp_path):
    (tmp_path / "one.toml").write_text('[[fleet]]\nparams = "quad"\n')
    (tmp_path / "two.toml").write_text('[[fleet]]\nparams = "quad"\ncount = 2\n')
    assert mavswarm(["validate", "one.toml"], tmp_path).stdout.strip() == "one.toml: ok, 1 vehicle"
    assert mavswarm(["validate", "two.toml"], tmp_path).stdout.strip() == "two.toml: ok, 2 vehicles"
    r = mavswarm(["batch", "one.toml", "--duration", "1", "--record", "rec"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "1 run, summary in" in r.stderr, r.stderr
    head = mavswarm(["summary", "rec/run-0000"], tmp_path).stdout.splitlines()[0]
    assert head.startswith("1 vehicle, 1.0 s simulated, 0 records dropped"), head


def test_event_times_are_rounded_to_the_tick(tmp_path):
    (tmp_path / "s.toml").write_text(
        '[sim]\nphysics_rate_hz = 250.0\n\n[[fleet]]\nparams = "quad"\n\n'
        '[[script]]\nt_s = 1.0\naction = "arm"\n\n[[script]]\nt_s = 2.0\naction = "takeoff"\nalt_m = 5.0\n')
    r = mavswarm(["batch", "s.toml", "--duration", "4", "--record", "rec"], tmp_path)
    assert r.returncode == 0, r.stderr
    lines = (tmp_path / "rec" / "run-0000" / "events.jsonl").read_text().splitlines()
    times = [json.loads(ln)["t_s"] for ln in lines]
    assert any(t > 1.0 for t in times), lines
    for ln, t in zip(lines, times):
        # A multiple of the 4 ms tick, written as one (at most 3 decimals).
        assert abs(t * 250 - round(t * 250)) < 1e-9, ln
        assert len(ln.split('"t_s":')[1].split(",")[0].partition(".")[2]) <= 3, ln


def free_base() -> int:
    """A --port-base whose vehicle-0 ports (base, +10, +40, +4030) are free,
    all of them below Linux's ephemeral range: a port the OS picks for a
    socket bound to port 0 (every other fleet of the suite) never lands
    there, so between this check and the binary's bind only a fixed-port
    binder could take one (the suite's are PX4's 14540-18570, outside the
    span searched). The flag takes nothing but a fixed base."""
    try:
        ephemeral_lo = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        ephemeral_lo = 32768
    lo, hi = 20000, min(ephemeral_lo, 61001) - 4031
    if hi <= lo:
        pytest.skip(f"no --port-base span below the ephemeral range (from {ephemeral_lo})")
    rng = random.Random()
    for _ in range(50):
        base = rng.randrange(lo, hi)
        ok = True
        for p in (base, base + 10, base + 40, base + 4030):
            t = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                t.bind(("127.0.0.1", p))
            except OSError:
                ok = False
            finally:
                t.close()
        if ok:
            return base
    pytest.skip("no free --port-base found")


def test_port_base_moves_the_fleet_ports(tmp_path):
    base = free_base()
    r = mavswarm(["run", "--fleet", "quad:1", "--port-base", str(base), "--duration", "0.2", "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("vehicle 0 "))
    assert (f"gcs 127.0.0.1:{base + 4030} -> 127.0.0.1:{base + 10} "
            f"api 127.0.0.1:{base + 40} -> 127.0.0.1:{base}") in line, line
    assert r.stdout.splitlines()[0].startswith("mavswarm 0.1.0: 1 vehicle, "), r.stdout


def test_busy_vehicle_port_names_port_base(tmp_path):
    base = free_base()
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", base + 4030))  # vehicle 0's GCS local port
    try:
        r = mavswarm(["run", "--fleet", "quad:1", "--port-base", str(base), "--duration", "0.2"], tmp_path)
    finally:
        busy.close()
    assert r.returncode != 0, r.stdout
    assert f"127.0.0.1:{base + 4030}" in r.stderr and "--port-base" in r.stderr, r.stderr
    assert r.stderr.count("(os error 98)") == 1, r.stderr
    assert "ready" not in r.stdout


def test_busy_control_port_names_control_port_0(tmp_path):
    busy = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    port = busy.getsockname()[1]
    # The vehicle binds ports the OS picks and streams to sockets held here.
    gcs_in, api_in = reserve_ports(1), reserve_ports(1)
    (tmp_path / "s.toml").write_text(os_link_table(gcs_in[0].getsockname()[1], api_in[0].getsockname()[1])
                                     + '\n[[fleet]]\nparams = "quad"\n')
    try:
        r = mavswarm(["run", "s.toml", "--control-port", str(port), "--duration", "0.2"], tmp_path)
    finally:
        busy.close()
        for s in gcs_in + api_in:
            s.close()
    assert r.returncode != 0, r.stdout
    assert f"127.0.0.1:{port}" in r.stderr and "--control-port 0" in r.stderr, r.stderr
    assert "ready" not in r.stdout
