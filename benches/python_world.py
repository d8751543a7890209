#!/usr/bin/env python3
"""Issue 29's benchmark: mavswarm.World stepped from Python against
PyFlyt's quadx Aviary, side by side in one run. Not run by the tests.

    python benches/python_world.py [--quads 100] [--rounds 15] [--round-s 4] [--pyflyt-quads 100] [--pyflyt-sim-s 2] [--no-pyflyt]

mavswarm (in this process, the package on PYTHONPATH or installed):
  `--rounds` rounds; in each, 100 quads in the air (armed, taken off to
  10 m, hovering) step `--round-s` simulated seconds three ways, one after
  the other:
  - `step(1)` + `state()` every tick: the figure of the issue's target
    (at least 10 000 vehicle-seconds per wall second per core, i.e. at
    most 40 us a tick for 100 quads at 250 Hz);
  - `step(1)` every tick without reading the state;
  - one big `step(n)` (no Python in the loop).
  The best and the median round of each are printed (this machine's speed
  moves by tens of percent within minutes: the median is the figure to
  quote, the best what the code does on a quiet machine), with how many
  rounds reach the target. The overhead per `step()` call is the
  difference per tick against the big chunk, in µs, with and without the
  state read.
PyFlyt (its own venv under target/bench-pyflyt, `pip install PyFlyt` from
the package index on the first run): an Aviary of quadx drones in mode 7
(position setpoints: hover where they start), stepped with `step()`.
If PyFlyt cannot be installed, only mavswarm's figures are printed.

"Per core": each side runs on one thread (the World steps its vehicles on
the calling thread; PyBullet is single-threaded); the figures are
vehicle-seconds per wall second and per CPU second of the process (the
latter stays fair on a loaded machine).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

# numpy's OpenBLAS starts a thread pool that spins beside the stepping (7 %
# of the samples in a perf profile of this benchmark): one thread, as the
# figures are per core. Set before numpy is imported.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / "target" / "bench-pyflyt"

PYFLYT_CHILD = r"""
import json, sys, time
import numpy as np
from PyFlyt.core import Aviary
n, sim_s = int(sys.argv[1]), float(sys.argv[2])
start_pos = np.array([[2.0 * (i % 10), 2.0 * (i // 10), 1.0] for i in range(n)])
env = Aviary(start_pos=start_pos, start_orn=np.zeros_like(start_pos), render=False, drone_type="quadx")
env.set_mode(7)
env.set_all_setpoints(np.array([[p[0], p[1], 0.0, p[2]] for p in start_pos]))
for _ in range(10):
    env.step()
t_sim0 = float(env.elapsed_time)
steps = 0
w0, c0 = time.perf_counter(), time.process_time()
while float(env.elapsed_time) - t_sim0 < sim_s:
    env.step()
    steps += 1
wall, cpu = time.perf_counter() - w0, time.process_time() - c0
sim = float(env.elapsed_time) - t_sim0
from importlib.metadata import version
print(json.dumps({"n": n, "sim_s": sim, "steps": steps, "wall_s": wall, "cpu_s": cpu,
                  "physics_hz": getattr(env, "physics_hz", None),
                  "version": version("PyFlyt")}))
env.disconnect()
"""


def mavswarm_figures(n: int, round_s: float, rounds: int) -> dict:
    try:
        import mavswarm
    except ImportError:
        sys.path.insert(0, str(ROOT / "python"))
        import mavswarm

    def airborne() -> "mavswarm.World":
        w = mavswarm.World(fleet=[f"quad:{n}"], seed=1)
        w.arm(w.sysids)
        w.takeoff(w.sysids, alt_m=10.0)
        w.run_until(10.0)
        return w

    w = airborne()
    dt_s = w.dt_s
    ticks = int(round(round_s / dt_s))
    out: dict = {"n": n, "ticks": ticks, "dt_s": dt_s, "sim_s": ticks * dt_s, "rounds": rounds}

    def loop_state(w):
        for _ in range(ticks):
            w.step(1)
            s = w.state()
        assert s["position_ned_m"].shape == (n, 3)

    def loop_plain(w):
        for _ in range(ticks):
            w.step(1)

    def chunk(w):
        w.step(ticks)

    # The two calls alone, best of 5 x 2000 (timeit): the overhead without
    # the noise of the ticks around them.
    import timeit

    out["state_call_us"] = min(timeit.repeat(w.state, number=2000, repeat=5)) / 2000 * 1e6
    out["step0_call_us"] = min(timeit.repeat(lambda: w.step(0), number=2000, repeat=5)) / 2000 * 1e6

    # Rounds: in each, a fresh world in the air steps `ticks` ticks three
    # ways one after the other, so that the three see the same moments of
    # a shared machine; per way, µs per tick by wall and by CPU time.
    per: dict[str, list[tuple[float, float]]] = {"state": [], "plain": [], "chunk": []}
    for _ in range(rounds):
        w = airborne()
        assert set(w.state()["landed"]) == {"in_air"}, "the quads are not in the air"
        for label, body in (("state", loop_state), ("plain", loop_plain), ("chunk", chunk)):
            w0, c0 = time.perf_counter(), time.process_time()
            body(w)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            per[label].append((wall / ticks * 1e6, cpu / ticks * 1e6))
        assert set(w.state()["landed"]) == {"in_air"}, "the quads came down"
    out["per_round_us"] = per
    return out


def pyflyt_python() -> str | None:
    py = VENV / "bin" / "python"
    if py.exists():
        ok = subprocess.run([str(py), "-c", "import PyFlyt.core"], capture_output=True)
        if ok.returncode == 0:
            return str(py)
    print(f"== installing PyFlyt into {VENV} (pip install PyFlyt; once)", flush=True)
    try:
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        r = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "PyFlyt"], capture_output=True, text=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"PyFlyt: could not make the venv ({e}); only mavswarm's figures follow")
        return None
    if r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-8:])
        print(f"PyFlyt: pip install PyFlyt failed; only mavswarm's figures follow:\n{tail}")
        return None
    return str(py)


def pyflyt_figures(n: int, sim_s: float) -> dict | None:
    py = pyflyt_python()
    if py is None:
        return None
    r = subprocess.run([py, "-c", PYFLYT_CHILD, str(n), str(sim_s)], capture_output=True, text=True)
    if r.returncode != 0:
        print(f"PyFlyt: the Aviary run failed; only mavswarm's figures follow:\n{r.stderr[-2000:]}")
        return None
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quads", type=int, default=100)
    p.add_argument("--round-s", type=float, default=4.0, help="simulated seconds per mavswarm round and way")
    p.add_argument("--rounds", type=int, default=15, help="mavswarm rounds (best and median are printed)")
    p.add_argument("--pyflyt-quads", type=int, default=100)
    p.add_argument("--pyflyt-sim-s", type=float, default=2.0, help="simulated seconds of the PyFlyt run")
    p.add_argument("--no-pyflyt", action="store_true")
    a = p.parse_args()

    m = mavswarm_figures(a.quads, a.round_s, a.rounds)
    n, ticks = m["n"], m["ticks"]
    per = m["per_round_us"]

    def stat(label: str, clock: int, how) -> float:
        return how([r[clock] for r in per[label]])

    best, med = min, statistics.median
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    print(f"mavswarm.World, {n} quads hovering, {m['rounds']} rounds of {m['sim_s']:.0f} s simulated "
          f"({ticks} ticks of {m['dt_s'] * 1e3:.0f} ms) each way:")
    print(f"  {'':34} {'us/tick':>16} {'veh-s/wall-s':>16} {'veh-s/cpu-s':>16}")
    print(f"  {'':34} {'best':>7} {'median':>8} {'best':>7} {'median':>8} {'best':>7} {'median':>8}")
    for label, what in (("state", "step(1) + state() every tick"), ("plain", "step(1) every tick"),
                        ("chunk", f"step({ticks}) once")):
        wb, wm = stat(label, 0, best), stat(label, 0, med)
        cb, cm = stat(label, 1, best), stat(label, 1, med)
        vs = lambda us: n * m["dt_s"] / (us * 1e-6)  # noqa: E731
        print(f"  {what:34} {wb:7.1f} {wm:8.1f} {vs(wb):7.0f} {vs(wm):8.0f} {vs(cb):7.0f} {vs(cm):8.0f}")
    for name, how in (("best", best), ("median", med)):
        over_state = stat("state", 0, how) - stat("chunk", 0, how)
        over_plain = stat("plain", 0, how) - stat("chunk", 0, how)
        print(f"  Python overhead per step() call ({name} rounds, wall): {over_state:.1f} us with the state read "
              f"({over_plain:.1f} us for step(1) alone, {over_state - over_plain:.1f} us for state() of {n} rows)")
    target_us = n * m["dt_s"] / 10_000 * 1e6
    ok = sum(r[0] <= target_us for r in per["state"])
    print(f"  rounds of step(1) + state() at 10 000 veh-s per wall s or more ({target_us:.0f} us/tick or less): "
          f"{ok} of {len(per['state'])}")
    print(f"  alone (timeit, best of 5 x 2000): state() of {n} rows {m['state_call_us']:.1f} us, "
          f"step(0) {m['step0_call_us']:.2f} us")
    if a.no_pyflyt:
        return 0
    f = pyflyt_figures(a.pyflyt_quads, a.pyflyt_sim_s)
    if f is None:
        return 0
    fvs = f["n"] * f["sim_s"]
    print(f"PyFlyt {f['version']} quadx Aviary, {f['n']} drones, mode 7, {f['sim_s']:.2f} s simulated "
          f"({f['steps']} step() calls, physics {f['physics_hz']} Hz):")
    print(f"  wall {f['wall_s']:.2f} s, {fvs / f['wall_s']:.1f} veh-s/wall-s, {fvs / f['cpu_s']:.1f} veh-s/cpu-s")
    ours_wall = n * m["dt_s"] / (stat("state", 0, med) * 1e-6)
    ours_cpu = n * m["dt_s"] / (stat("state", 1, med) * 1e-6)
    ratio_wall = ours_wall / (fvs / f["wall_s"])
    ratio_cpu = ours_cpu / (fvs / f["cpu_s"])
    print(f"mavswarm (step(1) + state() every tick, median round) / PyFlyt: x{ratio_wall:.0f} per wall second, "
          f"x{ratio_cpu:.0f} per CPU second")
    return 0


if __name__ == "__main__":
    sys.exit(main())
