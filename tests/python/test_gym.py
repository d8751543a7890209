"""mavswarm.gym.SwarmEnv over the real in-process World (no binary, no
mocks): Gymnasium's own check_env passes; the same seed gives the same
first observations (and a different seed with wind a different episode);
an episode starts in the air in guided and runs to truncation; holding the
goal in position control brings every quad within a metre of it; the
vector env of independent worlds steps and autoresets.

Skips when gymnasium, numpy or the extension module mavswarm._world is
missing (a source tree without the built module: `pip install ./python`)."""

from __future__ import annotations

import warnings

import pytest

np = pytest.importorskip("numpy", reason="mavswarm.gym needs numpy")
gym = pytest.importorskip("gymnasium", reason="mavswarm.gym needs gymnasium (pip install 'mavswarm[gym]')")
try:  # world.py raises ImportError (not ModuleNotFoundError) without the built module
    import mavswarm.gym as mg
except ImportError as e:
    pytest.skip(f"mavswarm.gym cannot load: {e}", allow_module_level=True)

from gymnasium.utils.env_checker import check_env  # noqa: E402

WINDY = """
[env]
wind_ned_mps = [2.0, 1.0, 0.0]
gust_std_mps = 1.5

[[fleet]]
params = "quad"
count = 3
"""


def test_check_env_passes_for_both_controls_without_warnings():
    for control in ("velocity", "position"):
        env = gym.make(mg.ENV_ID, fleet=["quad:3"], control=control)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        msgs = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
        assert not msgs, f"check_env warned ({control}): {msgs}"
        env.close()


def test_registered_once_and_registering_again_is_harmless():
    assert mg.ENV_ID in gym.registry
    mg._register()
    assert gym.spec(mg.ENV_ID).entry_point == "mavswarm.gym:SwarmEnv"


def test_same_seed_same_first_observations():
    a, b = mg.SwarmEnv(fleet=["quad:4"]), mg.SwarmEnv(fleet=["quad:4"])
    oa, _ = a.reset(seed=7)
    ob, _ = b.reset(seed=7)
    assert oa.dtype == np.float32 and oa.shape == (4, 6 + 3 * 2)
    assert oa.tobytes() == ob.tobytes()
    act = np.tile(np.array([[1.0, -0.5, 0.2]], dtype=np.float32), (4, 1))
    for _ in range(5):
        ra, rb = a.step(act), b.step(act)
    assert ra[0].tobytes() == rb[0].tobytes() and ra[1] == rb[1]
    # The same env reset with the same seed again starts the same.
    oa2, _ = a.reset(seed=7)
    assert oa2.tobytes() == oa.tobytes()


def test_seed_matters_with_gusts(tmp_path):
    path = tmp_path / "windy.toml"
    path.write_text(WINDY)
    env = mg.SwarmEnv(scenario=path)
    first = {}
    for seed in (1, 1, 2):
        obs, _ = env.reset(seed=seed)
        for _ in range(10):
            obs, *_ = env.step(np.zeros((3, 3), dtype=np.float32))
        first.setdefault(seed, []).append(obs.tobytes())
    assert first[1][0] == first[1][1], "the same seed gave different gusts"
    assert first[1][0] != first[2][0], "seeds 1 and 2 gave the same gusts"


def test_episode_starts_in_the_air_in_guided_and_runs_to_truncation():
    env = mg.SwarmEnv(fleet=["quad:4"], max_episode_steps=30, seed=3)
    obs, info = env.reset()
    s = env.state
    assert np.all(s["armed"]) and np.all(s["mode"] == "guided"), s[["sysid", "mode", "armed"]]
    assert np.all(s["landed"] == "in_air")
    # Taken off to the goals' altitude (10 m), within 0.5 m.
    np.testing.assert_allclose(-s["position_ned_m"][:, 2], 10.0, atol=0.5)
    assert obs in env.observation_space
    env.action_space.seed(3)
    steps, ret = 0, 0.0
    while True:
        obs, r, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space and isinstance(r, float)
        steps, ret = steps + 1, ret + r
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 30
    # 30 decisions of 25 ticks at 250 Hz: 3 s of flight.
    assert info["time_s"] == pytest.approx(env.world.time_s) and env.world.time_s > 3.0
    assert np.all(env.state["mode"] == "guided"), "guided timed out between decisions"
    assert ret < 0


def test_position_control_zero_action_reaches_the_goals():
    env = mg.SwarmEnv(fleet=["quad:4"], control="position", max_episode_steps=250, seed=1)
    env.reset()
    for _ in range(250):
        obs, r, terminated, truncated, info = env.step(np.zeros((4, 3), dtype=np.float32))
    assert not terminated
    assert np.all(info["distance_m"] < 1.0), info["distance_m"]
    # The observation's first three columns are the position relative to the goal.
    np.testing.assert_allclose(np.linalg.norm(obs[:, :3], axis=1), info["distance_m"], atol=1e-4)
    assert r == pytest.approx(-float(np.mean(info["distance_m"])), abs=1e-9)


def test_neighbours_are_the_nearest_relative_positions():
    env = mg.SwarmEnv(fleet=["quad:4"], k_neighbours=2)
    obs, _ = env.reset(seed=1)
    p = env.state["position_ned_m"]
    for i in range(4):
        others = sorted((j for j in range(4) if j != i), key=lambda j: np.linalg.norm(p[j] - p[i]))
        want = np.concatenate([p[j] - p[i] for j in others[:2]])
        np.testing.assert_allclose(obs[i, 6:], want, atol=1e-4)
    assert mg.SwarmEnv(fleet=["quad:2"], k_neighbours=5).observation_space.shape == (2, 9)


def test_pluggable_reward_and_termination():
    calls = []

    def reward(env, state, prev):
        calls.append((state["position_ned_m"].copy(), prev["position_ned_m"].copy()))
        return 1.0

    env = mg.SwarmEnv(fleet=["quad:2"], reward_fn=reward, terminated_fn=lambda env, s, p: env.steps >= 3)
    env.reset(seed=1)
    rs = []
    while True:
        _, r, terminated, truncated, _ = env.step(np.zeros((2, 3), dtype=np.float32))
        rs.append(r)
        if terminated or truncated:
            break
    assert rs == [1.0, 1.0, 1.0] and terminated and not truncated
    # prev_state is the state the previous decision ended in.
    np.testing.assert_array_equal(calls[1][1], calls[0][0])


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="control"):
        mg.SwarmEnv(control="attitude")
    with pytest.raises(ValueError, match="goals"):
        mg.SwarmEnv(fleet=["quad:2"], goals=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="decision_ticks"):
        mg.SwarmEnv(decision_ticks=0)


def test_vector_env_steps_independent_worlds_and_autoresets():
    venv = mg.make_vector_env(3, seed=10, fleet=["quad:2"], max_episode_steps=5)
    assert isinstance(venv, gym.vector.SyncVectorEnv)
    obs, info = venv.reset(seed=10)
    assert obs.shape == (3, 2, 6 + 3 * 1) and obs.dtype == np.float32
    worlds = [e.unwrapped.world for e in venv.envs]
    assert len({id(w) for w in worlds}) == 3 and [w.seed for w in worlds] != [worlds[0].seed] * 3
    venv.action_space.seed(0)
    truncations = 0
    for _ in range(12):
        obs, r, terminated, truncated, info = venv.step(venv.action_space.sample())
        assert r.shape == (3,) and np.all(np.isfinite(r)) and obs in venv.observation_space
        truncations += int(truncated.sum())
    # Episodes of 5 decisions, autoreset on the next step: 2 ends per world in 12 steps.
    assert truncations == 6
    venv.close()
