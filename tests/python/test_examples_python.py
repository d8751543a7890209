"""The in-process Python examples (examples/python/) run as their users run
them, as subprocesses with the package this test imports:

- formation.py: 6 quads hold a ring of 8 m around a rover driving a square
  at 2 m/s. After 15 s of settling the worst distance of any quad from its
  slot must be at most 1.5 m. Measured: 0.587 m (the rover's corners). The
  tolerance has teeth: a quad that merely trails its slot by the position
  loop's lag (targets without the velocity lead, `--lead-s 0`) is 2.2 m off,
  one that does not follow at all tens of metres; 1.5 m leaves 2.5 times the
  measured error for changes of the quad's tuning.
- random_rollout.py: the random-policy rollout of SwarmEnv and of the vector
  env prints finite returns for every episode and every world.

Skips when the extension module mavswarm._world (or, for the rollout,
gymnasium) is missing."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "python"

pytest.importorskip("numpy", reason="mavswarm.World needs numpy")
try:  # world.py raises ImportError (not ModuleNotFoundError) without the built module
    import mavswarm.world
except ImportError as e:
    pytest.skip(f"mavswarm.World cannot load: {e}", allow_module_level=True)

RING_TOLERANCE_M = 1.5


def run(script: str, *args: str) -> str:
    # The subprocess imports the same mavswarm package as this process.
    pkg_parent = str(Path(mavswarm.world.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([pkg_parent, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, f"{script} exited with {out.returncode}:\n{out.stdout}{out.stderr}"
    return out.stdout


def test_formation_holds_the_ring_around_the_moving_rover():
    out = run("formation.py")
    m = re.search(r"worst ring error after (\d+) s: ([0-9.]+) m", out)
    assert m, out
    moved = re.search(r"rover from .* \(([0-9.]+) m\)", out)
    assert moved and float(moved.group(1)) > 30.0, f"the rover hardly moved:\n{out}"
    assert float(m.group(2)) <= RING_TOLERANCE_M, out


def test_random_rollout_prints_returns():
    pytest.importorskip("gymnasium", reason="random_rollout.py needs gymnasium (pip install 'mavswarm[gym]')")
    out = run("random_rollout.py", "--episodes", "2", "--steps", "40", "--envs", "2")
    eps = re.findall(r"episode (\d+): return (-?[0-9.]+) over (\d+) steps", out)
    assert [e[0] for e in eps] == ["0", "1"], out
    assert all(math.isfinite(float(r)) and int(n) == 40 for _, r, n in eps), out
    vec = re.search(r"vector env: 2 worlds, observations \(2, 4, 12\), returns \[([^\]]+)\], finished 2/2", out)
    assert vec, out
    assert all(math.isfinite(float(x)) for x in vec.group(1).split(",")), out
