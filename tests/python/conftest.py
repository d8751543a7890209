"""The project's own fixtures: `start_fleet`, a thin wrapper over the
mavswarm package's fleet launcher (python/mavswarm/fleet.py), which holds
all the process handling, and the package's pytest plugin (its fixtures
`mavswarm_fleet`, `mavswarm_fleet_factory`, ...), loaded from python/ so
the tests need no build of the package.

Every fleet a test starts binds ports the OS picks and streams to ports
held for it (mavswarm.fleet's module docs), so fleets of tests running in
parallel (scripts/test.sh runs six pytest-xdist workers) never collide;
only the tests of the defaults use PX4's fixed ports, each alone on them.
The binary prints one machine-readable line per vehicle, with the ports
bound, then `ready`; `start_fleet` returns once it did (it does not wait
for heartbeats).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from importlib.metadata import entry_points
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
os.environ.setdefault("MAVLINK20", "1")

# The package from the source tree, unless it is installed (then pytest
# loaded its plugin through the entry point already).
if not any(ep.value == "mavswarm.pytest_plugin" for ep in entry_points(group="pytest11")):
    sys.path.insert(0, str(ROOT / "python"))
    pytest_plugins = ["mavswarm.pytest_plugin"]

# Re-exported: the test files import these from conftest.
from mavswarm.fleet import VEHICLE_LINE as LINE  # noqa: E402,F401
from mavswarm.fleet import Fleet, Vehicle, launch_fleet, link_table, mavsdk_url, parse_vehicle, port_of  # noqa: E402,F401

__all__ = ["LINE", "ROOT", "Fleet", "Vehicle", "binary", "link_table", "mavsdk_url", "parse_vehicle", "port_of", "start_fleet"]


def binary() -> str:
    """MAVSWARM_BIN, else the worktree's release binary (built if missing)."""
    path = os.environ.get("MAVSWARM_BIN", str(ROOT / "target" / "release" / "mavswarm"))
    if not Path(path).exists():
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    return path


@contextlib.contextmanager
def start_fleet(args: list[str] | None = None, scenario: str | None = None, port_base: int | str | None = "auto",
                timeout: float = 20.0, **kw) -> Iterator[Fleet]:
    """Starts `mavswarm run [scenario] ARGS...` and yields a Fleet once it
    printed `ready`: `launch_fleet` with the suite's binary, from the
    repository root, without waiting for heartbeats. `scenario` is TOML
    text (written to a temp file in the repository root, so relative params
    paths resolve from it); by default the fleet gets ports the OS picks
    (`port_base="auto"`; an empty fleet list is fine when `--fleet` args
    give the vehicles); `port_base=None` keeps the scenario's (or PX4's)
    ports. Other keywords (`gcs_remote`, `api_remote`, ...) go to
    `launch_fleet`. The fleet is stopped when the block ends, however it
    ends."""
    fleet = launch_fleet(
        args=list(args or []), scenario_text=scenario, port_base=port_base, binary=binary(), cwd=ROOT,
        timeout=timeout, control=False, wait_ready=False, **kw,
    )
    try:
        yield fleet
    finally:
        fleet.stop()


@pytest.fixture
def fleet_factory():
    """`with fleet_factory(args, scenario=...) as fleet:`"""
    return start_fleet
