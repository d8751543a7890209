#!/usr/bin/env python3
"""A random-policy rollout of mavswarm.gym.SwarmEnv (4 quads, velocity
targets at 10 Hz), then of its vector form (independent worlds). Prints
each episode's return and length, then the vector env's returns.

    python examples/python/random_rollout.py [--episodes 2] [--steps 100] [--envs 3]
"""
import argparse

import gymnasium as gym
import numpy as np

import mavswarm.gym  # registers "mavswarm/Swarm-v0"

p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--episodes", type=int, default=2)
p.add_argument("--steps", type=int, default=100, help="decisions per episode (max_episode_steps)")
p.add_argument("--envs", type=int, default=3, help="worlds in the vector env")
p.add_argument("--seed", type=int, default=1)
a = p.parse_args()

env = gym.make("mavswarm/Swarm-v0", fleet=["quad:4"], max_episode_steps=a.steps)
env.action_space.seed(a.seed)
for ep in range(a.episodes):
    obs, info = env.reset(seed=a.seed + ep)
    ret, n, done = 0.0, 0, False
    while not done:
        obs, r, terminated, truncated, info = env.step(env.action_space.sample())
        ret, n, done = ret + r, n + 1, terminated or truncated
    print(f"episode {ep}: return {ret:.2f} over {n} steps ({info['time_s']:.1f} s simulated), "
          f"{'terminated' if terminated else 'truncated'}, mean distance to goal {info['distance_m'].mean():.2f} m")
env.close()

venv = mavswarm.gym.make_vector_env(a.envs, seed=a.seed, max_episode_steps=a.steps)
venv.action_space.seed(a.seed)
obs, info = venv.reset(seed=a.seed)
returns, finished = np.zeros(a.envs), np.zeros(a.envs, dtype=bool)
for _ in range(a.steps):
    obs, r, terminated, truncated, info = venv.step(venv.action_space.sample())
    returns += np.where(finished, 0.0, r)
    finished |= terminated | truncated
print(f"vector env: {a.envs} worlds, observations {obs.shape}, returns {np.round(returns, 2).tolist()}, "
      f"finished {int(finished.sum())}/{a.envs}")
venv.close()
