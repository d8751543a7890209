"""Every example in examples/ runs, fast, so none can rot: the MAVSDK swarm
(formations with a minimum separation), the pymavlink heterogeneous fleet,
the Monte Carlo sweep and its plot, the Rust World-only example, the
pytest file using the plugin; and the README's pytest example is
test_readme_example.py, word for word.

Ports: the examples' fleets bind ports the OS picks."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, entry_points, version
from pathlib import Path

import pytest

from conftest import ROOT, binary

EXAMPLES = ROOT / "examples"



def run_example(args: list[str], timeout: float = 240) -> str:
    env = {**os.environ, "MAVSWARM_BIN": binary(), "PYTHONPATH": str(ROOT / "python")}
    out = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=timeout)
    text = out.stdout + out.stderr
    assert out.returncode == 0, f"{args[0]} exited with {out.returncode}:\n{text}"
    return out.stdout


def mavsdk4() -> bool:
    try:
        return version("mavsdk").startswith("4.")
    except PackageNotFoundError:
        return False


@pytest.mark.skipif(not mavsdk4(), reason="needs MAVSDK-Python 4.x")
def test_mavsdk_swarm_flies_line_and_circle_keeping_separation():
    out = run_example([str(EXAMPLES / "mavsdk_swarm.py"), "--count", "3", "--speed", "3",
                       "--min-separation-m", "2.5"])
    for line in ("3 vehicles at 10.0 m", "line formation reached", "circle formation reached", "done"):
        assert line in out, out
    closest = float(re.search(r"minimum separation (\S+) m", out).group(1))
    # The transit layers are 3 m apart and the formations 6 m: the closest
    # pair never comes much nearer than 3 m.
    assert 2.5 <= closest, out


def test_pymavlink_heterogeneous_fleet():
    out = run_example([str(EXAMPLES / "pymavlink_fleet.py"), "--speed", "4"])
    assert re.search(r"fleet: 1 quad, 2 plane, 3 rover, 4 boat", out), out
    for sysid, kind in ((1, "quad"), (2, "plane"), (3, "rover"), (4, "boat")):
        assert f"{sysid} {kind} reached" in out, out
    assert out.rstrip().endswith("done"), out


def test_monte_carlo_sweep_and_plot(tmp_path):
    out = run_example([str(EXAMPLES / "monte_carlo.py"), "--runs", "2", "--gusts", "0..2:2", "--jobs", "2",
                       "--out", str(tmp_path)])
    with open(tmp_path / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and all(r["completed"] == "true" for r in rows), rows
    table = [line.split() for line in out.splitlines() if re.match(r"^\d+\.\d\d \d+ \d+ ", line)]
    assert [t[0] for t in table] == ["0.00", "2.00"], out
    # Stronger gusts, larger tracking errors (mean over the seeds).
    assert float(table[1][3]) > float(table[0][3]), out
    png = tmp_path / "monte_carlo.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_world_only_rust_example():
    exe = ROOT / "target" / "release" / "examples" / "world_only"
    # cargo test builds the examples as tests only: the binary is built
    # here on first use. --workspace resolves the features the test
    # command's builds use, so only the example compiles (2 s); without it
    # the root package's own feature set rebuilt nalgebra, rand, the core
    # and the library (about 130 s of the suite).
    if not exe.exists():
        subprocess.run(["cargo", "build", "--release", "--workspace", "--example", "world_only"], cwd=ROOT, check=True)
    out = subprocess.run([str(exe), "40"], capture_output=True, text=True, timeout=60, check=True).stdout
    rows = list(csv.DictReader(out.splitlines()))
    at = {(float(r["t_s"]), int(r["vehicle"])): r for r in rows}
    # Both multirotors hover at 10 m before the square; the rover got to
    # its point 30 m north; nothing is NaN.
    for i in (0, 1):
        assert float(at[(15.0, i)]["down_m"]) == pytest.approx(-10.0, abs=0.3), at[(15.0, i)]
    assert float(at[(40.0, 2)]["north_m"]) == pytest.approx(30.0, abs=1.5), at[(40.0, 2)]
    assert max(float(r["east_m"]) for r in rows if r["vehicle"] == "0") > 15.0, "the square was not flown"
    assert all(v.lower() != "nan" for r in rows for v in r.values())


def test_pytest_example_file_passes():
    # The plugin through its entry point when the package is installed,
    # else from python/ (PYTHONPATH).
    installed = any(ep.value == "mavswarm.pytest_plugin" for ep in entry_points(group="pytest11"))
    plugin = [] if installed else ["-p", "mavswarm.pytest_plugin"]
    out = run_example(["-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist", *plugin,
                       "--mavswarm-speed", "4",
                       str(EXAMPLES / "test_with_mavswarm.py")])
    assert re.search(r"\b3 passed\b", out), out


def test_readme_example_is_test_readme_example_py():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- test_readme_example.py -->\n```python\n(.*?)```", readme, re.S)
    assert block, "README has no ```python block after <!-- test_readme_example.py -->"
    test_file = (Path(__file__).parent / "test_readme_example.py").read_text()
    code = "".join(line for line in test_file.splitlines(True) if not line.startswith("#"))
    assert block.group(1) == code, "README's pytest example and test_readme_example.py differ"
    assert len(block.group(1).strip().splitlines()) <= 12
