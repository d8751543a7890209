"""The pip package, as a user gets it, in fresh venvs with no cargo on PATH.

- The wheel the test command builds (`pip wheel ./python`, into
  target/wheels/ by scripts/test.sh; or MAVSWARM_WHEEL) installs with its
  `[pytest]` extra into a fresh venv, brings the binary, `py.typed` and
  typed answers, and the README's pytest example passes there, run by
  that venv's pytest against the binary from the wheel.
- Installing from source (`pip install ./python`) with no cargo on PATH
  fails at once with a message that says Rust is needed; it does not
  bootstrap a toolchain (maturin's backend would download about 1 GB).

Both need the package index (or pip's cache) for maturin, pytest and
pymavlink, pinned to the suite's versions; without it they skip and say
why.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import venv
from pathlib import Path

import pytest

from conftest import ROOT

REQUIREMENTS = ROOT / "tests" / "python" / "requirements.txt"
OFFLINE = ("No matching distribution found", "Could not find a version that satisfies",
           "Failed to establish a new connection", "Network is unreachable")


def no_cargo_env(venv_dir: Path) -> dict[str, str]:
    """The environment with the venv first on PATH and no folder that holds
    cargo; no MAVSWARM_BIN, so the package must find its own binary."""
    path = [str(venv_dir / "bin")] + [d for d in os.environ.get("PATH", "").split(os.pathsep)
                                      if d and not (Path(d) / "cargo").exists()]
    env = {k: v for k, v in os.environ.items()
           if k not in ("MAVSWARM_BIN", "PYTHONPATH", "VIRTUAL_ENV", "CARGO_TARGET_DIR")}
    env["PATH"] = os.pathsep.join(path)
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def fresh_venv(where: Path) -> tuple[Path, dict[str, str]]:
    venv.EnvBuilder(with_pip=True, clear=True).create(where)
    env = no_cargo_env(where)
    assert shutil.which("cargo", path=env["PATH"]) is None
    return where / "bin" / "python", env


def pip(py: Path, env: dict[str, str], *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(py), "-m", "pip", *args], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=py.parent.parent)


def skip_if_offline(r: subprocess.CompletedProcess[str]) -> None:
    out = r.stdout + r.stderr
    if r.returncode != 0 and any(s in out for s in OFFLINE) and "needs Rust" not in out:
        pytest.skip("the package index is not reachable (and pip's cache lacks the packages): " + out[-500:])


def the_wheel() -> Path | None:
    explicit = os.environ.get("MAVSWARM_WHEEL")
    if explicit:
        return Path(explicit)
    wheels = sorted((ROOT / "target" / "wheels").glob("mavswarm-*.whl"), key=lambda p: p.stat().st_mtime)
    return wheels[-1] if wheels else None


def test_the_wheel_installs_without_cargo_and_the_readmes_pytest_example_passes(tmp_path):
    wheel = the_wheel()
    if wheel is None or not wheel.is_file():
        pytest.skip("no wheel to install: scripts/test.sh builds it "
                    "(pip wheel ./python -w target/wheels), or set MAVSWARM_WHEEL")
    py, env = fresh_venv(tmp_path / "venv")
    r = pip(py, env, "install", "--quiet", "-c", str(REQUIREMENTS), f"{wheel}[pytest,world]")
    skip_if_offline(r)
    assert r.returncode == 0, r.stdout + r.stderr

    # The binary came with the wheel, and the package finds it.
    exe = tmp_path / "venv" / "bin" / "mavswarm"
    assert exe.is_file()
    found = subprocess.run([str(py), "-c", "import mavswarm; print(mavswarm.find_binary())"], env=env,
                           capture_output=True, text=True, timeout=60)
    assert found.returncode == 0, found.stderr
    assert Path(found.stdout.strip()).resolve() == exe.resolve(), found.stdout

    # The extension module came with it too: a World steps, in this venv.
    world = subprocess.run([str(py), "-c", """
import mavswarm
w = mavswarm.World(fleet=["quad:2"], seed=1)
w.arm(w.sysids); w.takeoff(w.sysids, alt_m=5.0); w.run_until(10.0)
print("up", round(float(-w.state()["position_ned_m"][:, 2].min()), 1))
"""], env=env, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert world.returncode == 0 and "up 5.0" in world.stdout, world.stdout + world.stderr

    # Typed: py.typed ships, and no Control answer is an untyped dict.
    check = subprocess.run([str(py), "-c", """
import pathlib, typing, mavswarm, mavswarm.control as c
assert (pathlib.Path(mavswarm.__file__).parent / "py.typed").is_file(), "no py.typed"
names = ["clock", "pause", "resume", "step", "speed", "reset", "vehicles", "truth", "spawn", "remove",
         "teleport", "faults", "inject_fault", "events"]
ns = vars(c)
for n in names:
    hint = typing.get_type_hints(getattr(c.Control, n), ns)["return"]
    assert hint is not dict and typing.get_origin(hint) is not dict, (n, hint)
    inner = typing.get_args(hint)[0] if typing.get_origin(hint) is list else hint
    assert typing.is_typeddict(inner), (n, hint)
print("typed", len(names))
"""], env=env, capture_output=True, text=True, timeout=60)
    assert check.returncode == 0 and "typed 14" in check.stdout, check.stdout + check.stderr

    # The README's pytest example, by the venv's own pytest, out of the tree.
    work = tmp_path / "user-project"
    work.mkdir()
    shutil.copy(ROOT / "tests" / "python" / "test_readme_example.py", work)
    t = subprocess.run([str(py), "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_readme_example.py"],
                       env=env, cwd=work, capture_output=True, text=True, timeout=300)
    assert t.returncode == 0 and "1 passed" in t.stdout, t.stdout + t.stderr


def test_a_source_install_without_cargo_stops_at_once_and_says_rust_is_needed(tmp_path):
    py, env = fresh_venv(tmp_path / "venv")
    # Pip's isolated build fetches the pinned maturin, then asks the backend.
    src = tmp_path / "src"
    shutil.copytree(ROOT / "python", src / "python", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    shutil.copy(ROOT / "Cargo.toml", src / "Cargo.toml")
    r = pip(py, env, "install", "--no-deps", str(src / "python"), timeout=300)
    skip_if_offline(r)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    assert "mavswarm: installing from source needs Rust: no `cargo` on PATH." in out, out
    assert "https://rustup.rs" in out and "pip wheel ./python" in out, out
    # No toolchain bootstrap was attempted.
    assert "puccinialin" not in out and "Rust not found, installing" not in out, out
    listed = pip(py, env, "list", "--format=freeze")
    assert "mavswarm" not in listed.stdout and "puccinialin" not in listed.stdout, listed.stdout


def test_the_package_metadata_declares_the_extras():
    tomllib = pytest.importorskip("tomllib", reason="tomllib needs Python 3.11")

    meta = tomllib.loads((ROOT / "python" / "pyproject.toml").read_text())
    extras = meta["project"]["optional-dependencies"]
    names = {k: sorted(d.split(">")[0].split("=")[0].strip() for d in v) for k, v in extras.items()}
    assert names == {"pytest": ["pymavlink", "pytest"], "mavsdk": ["mavsdk"], "world": ["numpy"],
                     "gym": ["gymnasium", "numpy"]}, names
    assert meta["build-system"]["build-backend"] == "mavswarm_build"
    assert (ROOT / "python" / "mavswarm" / "py.typed").is_file()
