#!/usr/bin/env python3
"""Formation control from Python: N quads hold a ring (radius 8 m, 10 m up)
around a rover that drives a square mission, each quad sent its slot as a
position target every physics tick in guided mode (mavswarm.World, in this
process). Prints the worst ring error after the quads settled.

    python examples/python/formation.py [--quads 6] [--seconds 60]
"""
import argparse
import numpy as np
import mavswarm

p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--quads", type=int, default=6)
p.add_argument("--seconds", type=float, default=60.0, help="simulated seconds of formation flight")
p.add_argument("--lead-s", type=float, default=1.0, help="targets lead the rover by its velocity times this (1/pos_p of quad.toml)")
a = p.parse_args()
R, ALT, SETTLE_S = 8.0, 10.0, 15.0

w = mavswarm.World(fleet=[f"quad:{a.quads}", "rover:1"], seed=1)
quads, rover = w.sysids[:-1], int(w.sysids[-1])
w.upload_mission(rover, [{"command": "change_speed", "param2": 2.0}]
                 + [{"north_m": n, "east_m": e} for n, e in [(20, 0), (20, 40), (-20, 40), (-20, 0)]] * 2)
w.arm(w.sysids)
w.takeoff(quads, alt_m=ALT)
w.run_until(9.0)                                   # the quads climb to 10 m
angle = 2 * np.pi * np.arange(len(quads)) / len(quads)
ring = np.c_[R * np.cos(angle), R * np.sin(angle), np.full(len(quads), -ALT)]


def slots():
    s = w.state()
    rv = s[-1]
    return rv["position_ned_m"] * [1, 1, 0] + rv["velocity_ned_mps"] * [1, 1, 0] * a.lead_s + ring, s


w.set_position_targets(quads, slots()[0])
w.set_mode(quads, "guided")                        # after a first target, as PX4 offboard wants
w.set_mode(rover, "mission")
worst, t_end, start = 0.0, w.time_s + a.seconds, w.state()[-1]["position_ned_m"].copy()
while w.time_s < t_end:
    target, s = slots()
    w.set_position_targets(quads, target)
    w.step(1)
    if w.time_s > t_end - a.seconds + SETTLE_S:    # the ring error against the rover where it is now
        err = np.linalg.norm(s["position_ned_m"][:-1] - (s[-1]["position_ned_m"] * [1, 1, 0] + ring), axis=1)
        worst = max(worst, float(err.max()))
end = w.state()[-1]["position_ned_m"]
print(f"rover from {np.round(start, 1).tolist()} to {np.round(end, 1).tolist()} ({np.linalg.norm(end - start):.1f} m)")
print(f"worst ring error after {SETTLE_S:.0f} s: {worst:.3f} m")
