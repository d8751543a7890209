"""`mavswarm.gym.SwarmEnv`: a Gymnasium environment over the N vehicles of
one in-process `mavswarm.World` (needs `gymnasium`, the `gym` extra).

    import gymnasium as gym
    import mavswarm.gym                      # registers "mavswarm/Swarm-v0"
    env = gym.make("mavswarm/Swarm-v0", fleet=["quad:4"])
    obs, info = env.reset(seed=1)            # the swarm is in the air, in guided
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Each decision the action goes to every vehicle as a target (velocity
targets, NED m/s, or position targets, NED m relative to the vehicle's
goal), then the world steps `decision_ticks` physics ticks. The observation
is one row per vehicle: its position relative to its goal (3, m), its
velocity (3, m/s, NED) and the positions of its `k` nearest neighbours
relative to it (3 each, m, nearest first), as float32, clipped to the
observation space's bounds. Rewards and terminations are pluggable
(`reward_fn(env, state, prev_state) -> float`, `terminated_fn(env, state,
prev_state) -> bool`); the defaults are below (`default_reward`,
`default_terminated`). `make_vector_env(n)` gives n independent worlds as a
`gymnasium.vector.SyncVectorEnv`.

Determinism: `reset(seed=s)` resets the world with a world seed drawn from
the environment's generator seeded with `s`, so the same seed gives the
same episode (observations, rewards, events) for the same actions; a reset
without a seed draws the next world seed from that generator (the first
reset without any seed uses the constructor's `seed`).
"""

from __future__ import annotations

import os
from typing import Any, Callable, Sequence

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("mavswarm.gym needs gymnasium: pip install 'mavswarm[gym]' (or gymnasium)") from e

from .world import World

__all__ = ["ENV_ID", "SwarmEnv", "default_reward", "default_terminated", "make_vector_env", "ring_goals"]

#: The id `mavswarm.gym` registers with gymnasium on import.
ENV_ID = "mavswarm/Swarm-v0"

#: Landed states that count as "in the air" for the default termination.
AIRBORNE = ("in_air", "takeoff", "landing")

RewardFn = Callable[["SwarmEnv", np.ndarray, np.ndarray], float]
TerminatedFn = Callable[["SwarmEnv", np.ndarray, np.ndarray], bool]


def ring_goals(positions_ned_m: np.ndarray, radius_m: float = 10.0, alt_m: float = 10.0) -> np.ndarray:
    """Goals on a horizontal ring of `radius_m`, `alt_m` above home, around
    the horizontal centroid of `positions_ned_m` (N×3), vehicle i at the
    angle 2πi/N from north. Returns N×3 NED m."""
    p = np.asarray(positions_ned_m, dtype=np.float64)
    n = len(p)
    centre = p[:, :2].mean(axis=0) if n else np.zeros(2)
    a = 2.0 * np.pi * np.arange(n) / max(n, 1)
    g = np.empty((n, 3))
    g[:, 0] = centre[0] + radius_m * np.cos(a)
    g[:, 1] = centre[1] + radius_m * np.sin(a)
    g[:, 2] = -alt_m
    return g


def default_reward(env: "SwarmEnv", state: np.ndarray, prev_state: np.ndarray) -> float:
    """Minus the mean distance of the vehicles to their goals (m), minus
    `env.collision_penalty` for each `collision` and each `crash` event of
    this decision."""
    d = np.linalg.norm(state["position_ned_m"] - env.goals, axis=1)
    bad = sum(1 for e in env.last_events if e.get("event") in ("collision", "crash"))
    return float(-d.mean() - env.collision_penalty * bad)


def default_terminated(env: "SwarmEnv", state: np.ndarray, prev_state: np.ndarray) -> bool:
    """True once any vehicle crashed (a `crash` event this episode), or any
    vehicle that was in the air at the start of the episode is disarmed
    (fell, landed and disarmed, or was killed)."""
    if env.crashed:
        return True
    return bool(np.any(env.airborne_at_reset & ~state["armed"]))


class SwarmEnv(gymnasium.Env):
    """A Gymnasium environment over the vehicles of one `World` (see the
    module's text).

    - `fleet` (default `["quad:4"]`) or `scenario` (a scenario file) build
      the world, as for `World`; `seed` is the world seed of the first reset
      when `reset()` gets none.
    - `goals`: N×3 NED m, one goal per vehicle (default: `ring_goals` of the
      spawn positions, radius 10 m, 10 m up; ground vehicles' goals at 0 m).
    - `control`: `"velocity"` (actions N×3 velocity targets, NED m/s, in
      ±`max_speed_mps`) or `"position"` (actions N×3 position targets, NED
      m relative to each vehicle's goal, in ±`max_offset_m`; zero is "fly to
      the goal").
    - `decision_ticks`: physics ticks per decision (25 = 10 Hz at 250 Hz).
      Intervals over 0.5 s are stepped in pieces with the targets sent
      again, so guided mode never times out.
    - `max_episode_steps`: decisions per episode, then `truncated`.
    - `k_neighbours`: neighbours in each observation row (at most N − 1).
    - `reward_fn`, `terminated_fn`: `f(env, state, prev_state)` with the
      `World.state()` arrays after and before the decision; `env.last_events`
      holds the decision's events, `env.crashed` the sysids crashed this
      episode.
    - `position_bound_m`, `velocity_bound_mps`: the observation's bounds
      (values beyond are clipped).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        fleet: Sequence[str] | None = None,
        scenario: str | os.PathLike[str] | None = None,
        seed: int | None = None,
        goals: Any = None,
        control: str = "velocity",
        decision_ticks: int = 25,
        max_episode_steps: int = 200,
        k_neighbours: int = 2,
        max_speed_mps: float = 5.0,
        max_offset_m: float = 20.0,
        reward_fn: RewardFn | None = None,
        terminated_fn: TerminatedFn | None = None,
        collision_penalty: float = 10.0,
        position_bound_m: float = 1000.0,
        velocity_bound_mps: float = 100.0,
        takeoff_timeout_s: float = 60.0,
        render_mode: str | None = None,
    ):
        super().__init__()
        if control not in ("velocity", "position"):
            raise ValueError(f"control: expected 'velocity' or 'position', got {control!r}")
        if int(decision_ticks) < 1:
            raise ValueError(f"decision_ticks: expected 1 or more, got {decision_ticks}")
        if int(max_episode_steps) < 1:
            raise ValueError(f"max_episode_steps: expected 1 or more, got {max_episode_steps}")
        if int(k_neighbours) < 0:
            raise ValueError(f"k_neighbours: expected 0 or more, got {k_neighbours}")
        if not max_speed_mps > 0 or not max_offset_m > 0:
            raise ValueError("max_speed_mps and max_offset_m: expected more than 0")
        if render_mode is not None:
            raise ValueError(f"render_mode: SwarmEnv does not render (got {render_mode!r})")
        if fleet is None and scenario is None:
            fleet = ["quad:4"]
        self.render_mode = None
        self.world = World(fleet=fleet, scenario=scenario, seed=seed)
        self._first_seed = self.world.seed if seed is None else int(seed)
        self.n = len(self.world)
        if self.n == 0:
            raise ValueError("SwarmEnv: the world has no vehicles")
        self.sysids = self.world.sysids.copy()
        s0 = self.world.state()
        self.kinds = s0["kind"].copy()
        # Aircraft take off in `reset`; the others are armed and stay on the ground.
        self._flies = self.world.aircraft.copy()
        if goals is None:
            g = ring_goals(s0["position_ned_m"])
            g[~self._flies, 2] = 0.0
        else:
            g = np.array(goals, dtype=np.float64)
            if g.shape != (self.n, 3) or not np.all(np.isfinite(g)):
                raise ValueError(f"goals: expected a finite array of shape ({self.n}, 3), got shape {g.shape}")
        self.goals = g
        self.control = control
        self.decision_ticks = int(decision_ticks)
        self.max_episode_steps = int(max_episode_steps)
        self.k = min(int(k_neighbours), self.n - 1)
        self.max_speed_mps = float(max_speed_mps)
        self.max_offset_m = float(max_offset_m)
        self.reward_fn: RewardFn = reward_fn or default_reward
        self.terminated_fn: TerminatedFn = terminated_fn or default_terminated
        self.collision_penalty = float(collision_penalty)
        self.position_bound_m = float(position_bound_m)
        self.velocity_bound_mps = float(velocity_bound_mps)
        self.takeoff_timeout_s = float(takeoff_timeout_s)

        self.obs_dim = 6 + 3 * self.k
        high = np.full(self.obs_dim, self.position_bound_m, dtype=np.float32)
        high[3:6] = self.velocity_bound_mps
        self._obs_high = np.tile(high, (self.n, 1))
        self.observation_space = spaces.Box(-self._obs_high, self._obs_high, dtype=np.float32)
        bound = self.max_speed_mps if control == "velocity" else self.max_offset_m
        self.action_space = spaces.Box(-bound, bound, shape=(self.n, 3), dtype=np.float32)

        self.steps = 0
        self.last_events: list[dict[str, Any]] = []
        self.crashed: set[int] = set()
        self.airborne_at_reset = np.zeros(self.n, dtype=bool)
        self._state = s0
        self._reset_once = False

    # -- observation ----------------------------------------------------------

    def observe(self, state: np.ndarray) -> np.ndarray:
        """The observation of a `World.state()` array (N × obs_dim, float32)."""
        p = state["position_ned_m"]
        obs = np.empty((self.n, self.obs_dim), dtype=np.float64)
        obs[:, 0:3] = p - self.goals
        obs[:, 3:6] = state["velocity_ned_mps"]
        if self.k:
            rel = p[None, :, :] - p[:, None, :]  # rel[i, j] = p_j - p_i
            d2 = np.einsum("ijk,ijk->ij", rel, rel)
            np.fill_diagonal(d2, np.inf)
            nearest = np.argsort(d2, axis=1, kind="stable")[:, : self.k]
            obs[:, 6:] = np.take_along_axis(rel, nearest[:, :, None], axis=1).reshape(self.n, 3 * self.k)
        obs = np.nan_to_num(obs, nan=0.0)
        return np.clip(obs, -self._obs_high, self._obs_high).astype(np.float32)

    # -- gymnasium API ----------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Resets the world, arms every vehicle, takes the aircraft off to
        their goals' altitude and steps until each finished its takeoff
        (at most `takeoff_timeout_s`), then sends a first target (zero
        velocity, or the goal) and enters guided. Returns (obs, info)."""
        if seed is None and not self._reset_once:
            seed = self._first_seed
        super().reset(seed=seed)
        self._reset_once = True
        w = self.world
        w.reset(seed=int(self.np_random.integers(0, 2**31 - 1)))
        w.arm(self.sysids)
        fly = self.sysids[self._flies]
        for sysid, g in zip(fly, self.goals[self._flies]):
            w.takeoff([int(sysid)], alt_m=max(float(-g[2]), 1.0))
        deadline = w.time_s + self.takeoff_timeout_s
        while fly.size and w.time_s < deadline:
            s = w.state()
            if np.all((s["mode"][self._flies] != "takeoff") | ~s["armed"][self._flies]):
                break
            w.step(self.decision_ticks)
        zero = np.zeros((self.n, 3), dtype=np.float32)
        self._send(zero)
        w.set_mode(self.sysids, "guided", check=False)
        w.step(1)
        self._state = w.state().copy()
        self.airborne_at_reset = np.isin(self._state["landed"], AIRBORNE) & self._state["armed"]
        self.steps = 0
        self.crashed = set()
        self.last_events = []
        w.events()  # the takeoff's events are not the episode's
        return self.observe(self._state), self._info(self._state, [])

    def step(self, action: Any):
        """Sends `action` (N×3, clipped to the action space) as the targets,
        steps `decision_ticks` ticks, and returns (obs, reward, terminated,
        truncated, info)."""
        a = np.asarray(action, dtype=np.float32).reshape(self.n, 3)
        a = np.clip(np.nan_to_num(a, nan=0.0), self.action_space.low, self.action_space.high)
        prev = self._state
        refused: dict[int, str] = {}
        left = self.decision_ticks
        piece = max(1, int(0.5 / self.world.dt_s))
        while left > 0:
            refused.update(self._send(a))
            t = min(left, piece)
            self.world.step(t)
            left -= t
        state = self.world.state().copy()
        self.last_events = self.world.events()
        self.crashed.update(int(e["sysid"]) for e in self.last_events if e.get("event") == "crash")
        self._state = state
        self.steps += 1
        reward = float(self.reward_fn(self, state, prev))
        terminated = bool(self.terminated_fn(self, state, prev))
        truncated = self.steps >= self.max_episode_steps and not terminated
        info = self._info(state, self.last_events)
        if refused:
            info["refused"] = refused
        return self.observe(state), reward, terminated, truncated, info

    def close(self) -> None:
        self.world.close()

    # -- helpers --------------------------------------------------------------

    def _send(self, a: np.ndarray) -> dict[int, str]:
        if self.control == "velocity":
            res = self.world.set_velocity_targets(self.sysids, a.astype(np.float64), check=False)
        else:
            res = self.world.set_position_targets(self.sysids, self.goals + a, check=False)
        return {int(s): r for s, r in zip(self.sysids, res) if r != "accepted"}

    def _info(self, state: np.ndarray, events: list[dict[str, Any]]) -> dict[str, Any]:
        return {
            "time_s": self.world.time_s,
            "distance_m": np.linalg.norm(state["position_ned_m"] - self.goals, axis=1),
            "collisions": sum(1 for e in events if e.get("event") == "collision"),
            "crashed": sorted(self.crashed),
            "events": events,
        }

    @property
    def state(self) -> np.ndarray:
        """The last `World.state()` the environment read."""
        return self._state


def make_vector_env(n_envs: int, seed: int | None = None, **kwargs: Any) -> "gymnasium.vector.SyncVectorEnv":
    """`n_envs` independent `SwarmEnv`s (each its own World, world seeds
    `seed`, `seed + 1`, …; default 0, …) as a `gymnasium.vector.SyncVectorEnv`.
    `kwargs` go to every `SwarmEnv`. `reset(seed=s)` of the vector env seeds
    env i with s + i, as gymnasium does."""
    if int(n_envs) < 1:
        raise ValueError(f"n_envs: expected 1 or more, got {n_envs}")
    base = 0 if seed is None else int(seed)

    def maker(i: int) -> Callable[[], SwarmEnv]:
        return lambda: SwarmEnv(seed=base + i, **kwargs)

    return gymnasium.vector.SyncVectorEnv([maker(i) for i in range(int(n_envs))])


def _register() -> None:
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="mavswarm.gym:SwarmEnv")


_register()
