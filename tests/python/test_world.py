"""mavswarm.World: the world in this process (the extension module the
wheel brings), against the binary's batch and the core's refusals.

- A World built from a scenario and a run's seed records, byte for byte,
  the truth and events that `mavswarm batch --record` records for that run,
  and ends with the same state hash.
- The commands refused over MAVLink are refused here, with the same result
  names: takeoff while disarmed, targets outside the world bound or not
  finite; a bad sysid, mode or fleet is an exception that names it.
- Flights: takeoff holds 10 m within 0.5 m; position targets in guided are
  reached within 0.5 m; an uploaded mission flies and lands.
"""
from __future__ import annotations

import csv
import subprocess

import pytest

from conftest import ROOT, binary

np = pytest.importorskip("numpy", reason="mavswarm.World needs numpy (tests/python/requirements.txt)")
try:
    import mavswarm.world as mw
except ImportError as e:  # the source tree without the built module
    pytest.skip(f"mavswarm._world is not built or installed: {e}", allow_module_level=True)

World, CommandRefused = mw.World, mw.CommandRefused
SCENARIO = ROOT / "missions" / "batch_gusts.toml"


def airborne(w: World, alt_m: float, until_s: float) -> np.ndarray:
    w.arm(w.sysids)
    w.takeoff(w.sysids, alt_m=alt_m)
    w.run_until(until_s)
    return w.state()


def test_world_records_what_batch_records(tmp_path):
    """30 s of missions/batch_gusts.toml (three quads in gusts, scripted),
    by `batch --record` and by a World with the run's seed."""
    out = tmp_path / "batch"
    subprocess.run([binary(), "batch", str(SCENARIO), "--runs", "1", "--seed", "7", "--duration", "30",
                    "--jobs", "1", "--record", str(out)], check=True, capture_output=True, timeout=120)
    row = next(csv.DictReader(open(out / "summary.csv")))
    mine = tmp_path / "world"
    w = World(scenario=SCENARIO, seed=int(row["seed"]), record=mine)
    w.run_until(30.0)
    w.close()
    run = out / "run-0000"
    names = sorted(p.name for p in run.iterdir())
    assert sorted(p.name for p in mine.iterdir()) == names
    assert {"truth-1.csv", "truth-2.csv", "truth-3.csv", "events.jsonl"} <= set(names)
    for name in names:
        theirs, ours = (run / name).read_bytes(), (mine / name).read_bytes()
        assert len(ours) > 100, name
        assert ours == theirs, f"{name} differs from batch's"
    assert f"{w.state_hash():016x}" == row["state_hash"]


def test_same_seed_same_world_and_reset():
    a = World(scenario=SCENARIO, seed=3)
    a.run_until(12.0)
    b = World(scenario=SCENARIO, seed=3)
    b.run_until(12.0)
    assert a.state().tobytes() == b.state().tobytes()
    first = a.state().tobytes()
    a.reset()
    assert a.time_s == 0.0
    a.run_until(12.0)
    assert a.state().tobytes() == first
    a.reset(seed=4)
    a.run_until(12.0)
    assert a.state().tobytes() != first, "the gusts follow the seed"


def test_state_rows():
    w = World(fleet=["quad:2", "plane:1", "rover:1", "boat:1"], seed=1)
    s = w.state()
    assert list(s["sysid"]) == [1, 2, 3, 4, 5]
    assert list(s["kind"]) == ["multirotor", "multirotor", "fixed_wing", "rover", "boat"]
    assert np.allclose(np.linalg.norm(s["attitude_q"], axis=1), 1.0, atol=1e-12)
    assert not s["armed"].any() and (s["landed"] == "on_ground").all()
    assert np.allclose(s["battery_soc"], 1.0)
    assert w.dt_s == pytest.approx(1 / 250)
    with pytest.raises(ValueError, match="sensors"):
        w.state(estimate=True)


def test_takeoff_holds_altitude_and_follows_targets():
    w = World(fleet=["quad:4"], seed=1)
    s = airborne(w, 10.0, 15.0)
    assert np.abs(s["position_ned_m"][:, 2] + 10.0).max() < 0.5, s["position_ned_m"]
    assert (s["landed"] == "in_air").all()
    # Targets 5 m north of each, in guided (PX4 offboard: a fresh target
    # before the switch, then a stream).
    goal = s["position_ned_m"] + np.array([5.0, 0.0, 0.0])
    w.set_position_targets(w.sysids, goal)
    w.set_mode(w.sysids, "offboard")
    for _ in range(20):  # 10 s at 2 Hz
        w.set_position_targets(w.sysids, goal)
        w.step(125)
    s = w.state()
    assert (s["mode"] == "guided").all()
    assert np.linalg.norm(s["position_ned_m"] - goal, axis=1).max() < 0.5
    # Velocity targets: 2 m/s east.
    v = np.tile([0.0, 2.0, 0.0], (4, 1))
    for _ in range(20):
        w.set_velocity_targets(w.sysids, v)
        w.step(125)
    s = w.state()
    assert np.abs(s["velocity_ned_mps"][:, 1] - 2.0).max() < 0.2, s["velocity_ned_mps"]
    # The stream stops: PX4's offboard-loss failsafe holds.
    w.step(500)
    assert (w.state()["mode"] == "hold").all()


def test_refusals_match_mavlink():
    w = World(fleet=["quad:2", "rover:1"], seed=1)
    with pytest.raises(CommandRefused) as e:
        w.takeoff([1, 2], alt_m=10.0)
    assert e.value.refused == {1: "denied", 2: "denied"}
    assert w.takeoff([1], alt_m=10.0, check=False) == ["denied"]
    w.arm([1, 2, 3])
    # A rover cannot take off; an altitude beyond the world bound is denied.
    assert w.takeoff([3], alt_m=10.0, check=False) == ["denied"]
    assert w.takeoff([1], alt_m=1e7, check=False) == ["denied"]
    far = np.array([[1e9, 0.0, -10.0]])
    assert w.set_position_targets([1], far, check=False) == ["denied"]
    assert w.set_velocity_targets([1], [[np.nan, 0.0, 0.0]], check=False) == ["denied"]
    assert w.set_velocity_targets([1], [[0.0, 0.0, 0.0]]) == ["accepted"]
    with pytest.raises(KeyError, match="sysid 9"):
        w.arm([9])
    with pytest.raises(ValueError, match="unknown mode"):
        w.set_mode([1], "warp")
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        w.set_position_targets([1, 2], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="ticks"):
        w.step(-1)
    # Nothing refused above changed the vehicles.
    s = w.state()
    assert (s["landed"] == "on_ground").all() and s["armed"].all()


def test_bad_worlds_name_what_is_wrong(tmp_path):
    with pytest.raises(ValueError, match="physics_rate_hz"):
        World(fleet=["quad:1"], physics_rate_hz=5.0)
    with pytest.raises(ValueError, match="warpdrive"):
        World(fleet=["warpdrive:1"])
    bad = tmp_path / "bad.toml"
    bad.write_text("[sim]\nphysics_rate_hz = -1\n\n[[fleet]]\nparams = \"quad\"\n")
    with pytest.raises(ValueError, match="physics_rate_hz"):
        World(scenario=bad)
    with pytest.raises(ValueError, match="either"):
        World(fleet=["quad:1"], scenario=bad)
    with pytest.raises(ValueError, match="ports: a scenario's ports come from its"):
        World(scenario=SCENARIO, links=[1], ports="os")


def test_mission_upload_flies_and_lands():
    w = World(fleet=["quad:1"], seed=1)
    w.upload_mission(1, [
        {"command": "takeoff", "alt_m": 8.0},
        {"command": "waypoint", "north_m": 15.0, "east_m": 5.0, "alt_m": 8.0},
        {"command": "land", "north_m": 15.0, "east_m": 5.0},
    ])
    w.arm([1])
    w.set_mode([1], "mission")
    reached = False
    for _ in range(60):
        w.step(250)
        s = w.state()[0]
        if np.linalg.norm(s["position_ned_m"][:2] - [15.0, 5.0]) < 1.0:
            reached = True
        if reached and s["landed"] == "on_ground" and not s["armed"]:
            break
    assert reached, s
    assert s["landed"] == "on_ground"
    names = [e["event"] for e in w.events()]
    assert "arm" in names and "mission_item_reached" in names, names
    with pytest.raises(ValueError, match="item 0: lat_deg"):
        w.upload_mission(1, [{"command": "waypoint", "lat_deg": 200.0, "lon_deg": 0.0, "alt_m": 5.0}])
    with pytest.raises(ValueError, match="item 0: command"):
        w.upload_mission(1, [{"command": "teleport"}])


def test_readme_world_example():
    """The README's World example, as printed there."""
    text = (ROOT / "README.md").read_text()
    marker = "<!-- test_world.py::test_readme_world_example -->\n```python\n"
    code = text[text.index(marker) + len(marker):]
    code = code[: code.index("```")]
    exec(compile(code, "README.md", "exec"), {})


def test_attitude_targets_tilt_the_quads():
    """SET_ATTITUDE_TARGET's semantics: a 10° roll with hover thrust held
    for 2 s tilts each quad to 10° within 1° and pushes it east; a zero or
    NaN quaternion, or a NaN thrust, is denied."""
    w = World(fleet=["quad:2"], seed=1)
    airborne(w, 10.0, 12.0)
    hover = 0.5
    roll = np.radians(10.0)
    q = np.tile([np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0], (2, 1))
    w.set_attitude_targets(w.sysids, q, hover)
    w.set_mode(w.sysids, "offboard")
    east0 = w.state()["position_ned_m"][:, 1].copy()
    for _ in range(20):
        w.set_attitude_targets(w.sysids, q, hover)
        w.step(25)
    s = w.state()
    assert np.abs(s["euler_deg"][:, 0] - 10.0).max() < 1.0, s["euler_deg"]
    assert (s["position_ned_m"][:, 1] - east0 > 0.5).all(), s["position_ned_m"]
    assert w.set_attitude_targets([1], [0.0, 0.0, 0.0, 0.0], hover, check=False) == ["denied"]
    assert w.set_attitude_targets([1], [np.nan, 0.0, 0.0, 1.0], hover, check=False) == ["denied"]
    assert w.set_attitude_targets([1], [1.0, 0.0, 0.0, 0.0], np.nan, check=False) == ["denied"]


def test_reset_records_again_and_leaves_other_files(tmp_path):
    """reset() with a recording: the recording's own files are written
    again from time 0; anything else in the directory stays."""
    keep = tmp_path / "notes.txt"
    keep.write_text("mine")
    w = World(fleet=["quad:1"], seed=1, record=tmp_path)
    w.run_until(2.0)
    w.reset()
    w.run_until(1.0)
    w.close()
    assert keep.read_text() == "mine"
    rows = (tmp_path / "truth-1.csv").read_text().splitlines()
    last_t = float(rows[-1].split(",")[0])
    assert last_t <= 1.0 + 1e-9, rows[-1]
