"""`mavswarm.World`: the emulator's world in this process, stepped from
Python, with the state as numpy arrays (one row per vehicle) and commands
for many vehicles at once. The same core as the binary: a World built from
a scenario and seed gives, byte for byte, the truth that
`mavswarm batch --record` records for that scenario and seed.

    import mavswarm
    w = mavswarm.World(fleet=["quad:100"], seed=1)
    w.arm(w.sysids)
    w.takeoff(w.sysids, alt_m=10)
    w.run_until(15.0)
    s = w.state()                 # numpy structured array, one row per vehicle
    s["position_ned_m"][:, 2]     # down, m

Commands take a list (or array) of sysids and return one result name per
vehicle (`accepted`, `temporarily_rejected`, `denied`, `unsupported`,
`failed`: the COMMAND_ACK results the same command gets over MAVLink).
With `check=True` (the default) a refusal raises `CommandRefused`, which
names each vehicle that refused and why; `check=False` returns the names.
"""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, Mapping, Sequence

try:
    import numpy as np
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("mavswarm.World needs numpy: pip install 'mavswarm[world]' (or numpy)") from e

try:
    from . import _world
except ImportError as e:  # pragma: no cover - a source tree without the built module
    raise ImportError(
        "mavswarm.World needs the extension module mavswarm._world, which the wheel brings: "
        "pip install ./python (builds it with cargo)"
    ) from e

#: The row of `World.state()`: the truth (or the estimate) of one vehicle.
#: Angles of `euler_deg` are roll, pitch, yaw in degrees; `attitude_q` is
#: (w, x, y, z), body FRD to NED; `battery_soc` is 0..1.
STATE_DTYPE = np.dtype(
    [
        ("sysid", "u1"),
        ("kind", "U10"),
        ("position_ned_m", "<f8", (3,)),
        ("velocity_ned_mps", "<f8", (3,)),
        ("attitude_q", "<f8", (4,)),
        ("euler_deg", "<f8", (3,)),
        ("rates_frd_radps", "<f8", (3,)),
        ("armed", "?"),
        ("mode", "U16"),
        ("landed", "U9"),
        ("battery_soc", "<f8"),
    ]
)
if STATE_DTYPE.itemsize != _world.ROW_BYTES:  # pragma: no cover - a mismatched build
    raise ImportError(f"mavswarm._world rows are {_world.ROW_BYTES} bytes, this package expects {STATE_DTYPE.itemsize}")

#: MAV_CMD numbers of the mission item names `upload_mission` accepts.
MISSION_COMMANDS = {
    "waypoint": 16,
    "loiter_unlimited": 17,
    "loiter_turns": 18,
    "loiter_time": 19,
    "return_to_launch": 20,
    "rtl": 20,
    "land": 21,
    "takeoff": 22,
    "change_speed": 178,
}

#: MAV_FRAME numbers of the frame names `upload_mission` accepts.
MISSION_FRAMES = {"global": 0, "relative": 3, "terrain": 10}


class CommandRefused(RuntimeError):
    """A command that some vehicles refused. `results` maps each sysid to
    its result name; `refused` holds only the refusals."""

    def __init__(self, command: str, results: Mapping[int, str]):
        self.command = command
        self.results = dict(results)
        self.refused = {s: r for s, r in self.results.items() if r != "accepted"}
        parts = ", ".join(f"sysid {s}: {r}" for s, r in self.refused.items())
        super().__init__(f"{command} refused ({parts})")


def _sysids(sysids: int | Iterable[int]) -> list[int]:
    if isinstance(sysids, (int, np.integer)):
        return [int(sysids)]
    out = [int(s) for s in sysids]
    for s in out:
        if not 0 <= s <= 255:
            raise ValueError(f"sysid: expected 1 to 255, got {s}")
    return out


def _rows3(sysids: list[int], targets: Any, what: str) -> bytes:
    a = np.ascontiguousarray(targets, dtype="<f8")
    if a.shape == (3,) and len(sysids) == 1:
        a = a.reshape(1, 3)
    if a.shape != (len(sysids), 3):
        raise ValueError(f"{what}: expected an array of shape ({len(sysids)}, 3), got {a.shape}")
    return a.tobytes()


class World:
    """A world of vehicles in this process (see the module's text).

    `World(fleet=["quad:100", "plane:4"], seed=1, physics_rate_hz=250)`
    builds a fleet as `mavswarm run --fleet` does (the names of
    `params/`); `World(scenario="path.toml", seed=1)` builds a scenario
    file's world, with its script, faults, wind, terrain and fences.
    `seed` replaces the scenario's seed. `record="dir"` records the run
    (truth.csv at the scenario's truth rate, events.jsonl) as
    `batch --record` does; `close()` completes the files.
    `links=[1, 2]` opens both MAVLink links (GCS and API) of those
    vehicles, in lockstep: what a client sends is handled before the next
    tick, and the telemetry due goes out after each, so a MAVSDK or
    pymavlink script can fly them while this process steps the world
    (nothing answers between `step()` calls, and the vehicles see only
    simulated time). `ports="plan"` (the default) puts them on the port
    plan, PX4's ports for a fleet as `mavswarm run` does (vehicle i's GCS
    link streams to 14550, its API link to 14540 + i); `ports="os"` binds
    ports the OS picks, with no fixed remote: each link answers the peers
    that send to it. `link_ports()` lists what was bound.
    """

    def __init__(
        self,
        fleet: Sequence[str] | None = None,
        scenario: str | os.PathLike[str] | None = None,
        seed: int | None = None,
        physics_rate_hz: float | None = None,
        record: str | os.PathLike[str] | None = None,
        links: Sequence[int] | None = None,
        ports: str | None = None,
    ):
        if isinstance(fleet, str):
            fleet = [fleet]
        self._w = _world.World(
            scenario=None if scenario is None else os.fspath(scenario),
            fleet=None if fleet is None else list(fleet),
            seed=seed,
            physics_rate_hz=physics_rate_hz,
            record=None if record is None else os.fspath(record),
            links=None if links is None else [int(i) for i in links],
            ports=ports,
        )
        self.sysids = np.frombuffer(self._w.sysids(), dtype="u1").copy()
        #: True for each vehicle (in `sysids` order) of a kind that flies.
        self.aircraft = np.array(self._w.aircraft(), dtype=bool)
        # The two calls of a loop that steps and reads every tick, bound
        # once (each lookup costs as much as a tenth of a small step).
        self._step = self._w.step
        self._state_bytes = self._w.state_bytes

    # -- time ---------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Simulated time, s."""
        return self._w.time_s

    @property
    def dt_s(self) -> float:
        """The physics step, s."""
        return self._w.dt_s

    @property
    def seed(self) -> int:
        """The seed in force."""
        return self._w.seed

    def __len__(self) -> int:
        return len(self._w)

    def link_ports(self) -> list[dict[str, Any]]:
        """The bound ports of each linked vehicle (`links=`): one dict per
        vehicle with `sysid` and `gcs_local`, `gcs_remote`, `api_local`,
        `api_remote` as `(host, port)` (a remote port 0: no fixed remote,
        the link answers the peers that send to it)."""

        def addr(a: str) -> tuple[str, int]:
            host, port = a.rsplit(":", 1)
            return host, int(port)

        return [
            {"sysid": s, "gcs_local": addr(gl), "gcs_remote": addr(gr), "api_local": addr(al), "api_remote": addr(ar)}
            for s, gl, gr, al, ar in self._w.link_ports()
        ]

    def step(self, ticks: int = 1) -> None:
        """Steps `ticks` physics ticks (without the GIL, on the world's
        threads)."""
        if ticks.__class__ is not int:
            ticks = int(ticks)
        if ticks < 0:
            raise ValueError(f"ticks: expected 0 or more, got {ticks}")
        self._step(ticks)

    def run_until(self, sim_s: float) -> None:
        """Steps until the simulated time reaches `sim_s`."""
        self._w.run_until(float(sim_s))

    def reset(self, seed: int | None = None) -> None:
        """The world as built again at time 0 (with `seed` if given)."""
        self._w.reset(seed)
        self.sysids = np.frombuffer(self._w.sysids(), dtype="u1").copy()
        self.aircraft = np.array(self._w.aircraft(), dtype=bool)

    # -- state --------------------------------------------------------------

    def state(self, estimate: bool = False) -> np.ndarray:
        """One row per vehicle (`STATE_DTYPE`), copied in one pass: the
        truth, or with `estimate=True` the position each vehicle believes
        (sensors on; the other fields stay the truth)."""
        # dtype positional: numpy parses a keyword at a quarter of a
        # microsecond.
        return np.frombuffer(self._state_bytes(estimate), STATE_DTYPE)

    def events(self) -> list[dict[str, Any]]:
        """The events since the last call (armed, mode changes, takeoff,
        landing, collisions, failsafes, mission progress…), as the records of
        a recording's events.jsonl: dicts with `t_s`, `sysid`, `event` and
        the event's fields."""
        data, dropped = self._w.events_jsonl()
        out = [json.loads(line) for line in data.splitlines() if line]
        if dropped:
            out.insert(0, {"t_s": self.time_s, "sysid": 0, "event": "events_dropped", "count": dropped})
        return out

    def state_hash(self) -> int:
        """The world's state hash, as `batch` prints it."""
        return self._w.state_hash()

    def close(self) -> None:
        """Completes the recording's files (the world can go on stepping)."""
        self._w.close()

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- commands -----------------------------------------------------------

    def _done(self, name: str, sysids: list[int], results: list[str], check: bool) -> list[str]:
        if check and any(r != "accepted" for r in results):
            raise CommandRefused(name, dict(zip(sysids, results)))
        return results

    def arm(self, sysids: int | Iterable[int], check: bool = True) -> list[str]:
        """Arms each vehicle."""
        s = _sysids(sysids)
        return self._done("arm", s, self._w.arm(s), check)

    def disarm(self, sysids: int | Iterable[int], force: bool = False, check: bool = True) -> list[str]:
        """Disarms each vehicle (in the air only with `force`)."""
        s = _sysids(sysids)
        return self._done("disarm", s, self._w.disarm(s, force), check)

    def takeoff(self, sysids: int | Iterable[int], alt_m: float | None = None, check: bool = True) -> list[str]:
        """Takes off to `alt_m` above home (None: the vehicle's default).
        Denied while disarmed, as over MAVLink."""
        s = _sysids(sysids)
        return self._done("takeoff", s, self._w.takeoff(s, alt_m), check)

    def land(self, sysids: int | Iterable[int], check: bool = True) -> list[str]:
        """Lands where each vehicle is."""
        s = _sysids(sysids)
        return self._done("land", s, self._w.land(s), check)

    def return_to_launch(self, sysids: int | Iterable[int], check: bool = True) -> list[str]:
        """Returns each vehicle to its launch point."""
        s = _sysids(sysids)
        return self._done("return_to_launch", s, self._w.return_to_launch(s), check)

    def set_mode(self, sysids: int | Iterable[int], mode: str, check: bool = True) -> list[str]:
        """Changes the flight mode: `guided` (PX4 `offboard`), `mission`
        (`auto`), `hold` (`loiter`), `land`, `return_to_launch` (`rtl`),
        `pos_hold`, `alt_hold`, `manual`, `stabilized`, `takeoff`, `orbit`,
        `follow`. PX4-flavoured vehicles enter guided only while position
        or velocity targets keep coming (at least once a second), as in
        offboard."""
        s = _sysids(sysids)
        return self._done(f"set_mode {mode}", s, self._w.set_mode(s, mode), check)

    def set_position_targets(self, sysids: int | Iterable[int], positions_ned_m: Any, check: bool = True) -> list[str]:
        """Position targets, NED m from home, one row of 3 per sysid (an
        `n × 3` array), followed in guided mode. Targets outside the world
        bound, or not finite, are denied."""
        s = _sysids(sysids)
        return self._done("set_position_targets", s,
                          self._w.set_position_targets(s, _rows3(s, positions_ned_m, "positions_ned_m")), check)

    def set_velocity_targets(self, sysids: int | Iterable[int], velocities_ned_mps: Any, check: bool = True) -> list[str]:
        """Velocity targets, NED m/s, one row of 3 per sysid, followed in
        guided mode."""
        s = _sysids(sysids)
        return self._done("set_velocity_targets", s,
                          self._w.set_velocity_targets(s, _rows3(s, velocities_ned_mps, "velocities_ned_mps")), check)

    def set_attitude_targets(self, sysids: int | Iterable[int], quats_wxyz: Any, thrust: Any,
                             check: bool = True) -> list[str]:
        """Attitude targets (SET_ATTITUDE_TARGET): one quaternion (w, x, y,
        z; body FRD to NED) per sysid, an `n × 4` array, and a collective
        thrust per sysid (0..1 of the maximum, a scalar for all or `n`
        values), followed in guided mode while they keep coming. A
        quaternion of norm under 0.5 or not finite, or a thrust that is not
        finite, is denied."""
        s = _sysids(sysids)
        q = np.ascontiguousarray(quats_wxyz, dtype="<f8")
        if q.shape == (4,) and len(s) == 1:
            q = q.reshape(1, 4)
        if q.shape != (len(s), 4):
            raise ValueError(f"quats_wxyz: expected an array of shape ({len(s)}, 4), got {q.shape}")
        t = np.ascontiguousarray(np.broadcast_to(np.asarray(thrust, dtype="<f8"), (len(s),)))
        return self._done("set_attitude_targets", s, self._w.set_attitude_targets(s, q.tobytes(), t.tobytes()), check)

    def upload_mission(self, sysid: int, items: Sequence[Mapping[str, Any]]) -> None:
        """Replaces the mission of `sysid`. Each item is a dict: `command`
        (a name of `MISSION_COMMANDS` or a MAV_CMD number), `lat_deg` and
        `lon_deg` (or `north_m` and `east_m` from home), `alt_m` (above home
        unless `frame` says `global` or `terrain`), and optionally
        `param1`…`param4` and `autocontinue`. The items are checked as a
        MAVLink upload's are; ValueError names the first bad one."""
        if not isinstance(sysid, (int, np.integer)):
            raise TypeError("upload_mission takes one sysid")
        wire = []
        for i, it in enumerate(items):
            cmd = it.get("command", "waypoint")
            if isinstance(cmd, str):
                if cmd not in MISSION_COMMANDS:
                    raise ValueError(f"item {i}: command: unknown {cmd!r} (expected one of {sorted(MISSION_COMMANDS)} or a MAV_CMD number)")
                cmd = MISSION_COMMANDS[cmd]
            frame = it.get("frame", "relative")
            if isinstance(frame, str):
                if frame not in MISSION_FRAMES:
                    raise ValueError(f"item {i}: frame: unknown {frame!r} (expected one of {sorted(MISSION_FRAMES)})")
                frame = MISSION_FRAMES[frame]
            if "north_m" in it or "east_m" in it:
                lat, lon = self._w.geo_of_ned(float(it.get("north_m", 0.0)), float(it.get("east_m", 0.0)))
            else:
                lat, lon = float(it.get("lat_deg", 0.0)), float(it.get("lon_deg", 0.0))
            params = [float(it.get(f"param{k}", 0.0)) for k in range(1, 5)]
            wire.append((int(cmd), int(frame), params, lat, lon, float(it.get("alt_m", 0.0)),
                         bool(it.get("autocontinue", True))))
        self._w.upload_mission(int(sysid), wire)
