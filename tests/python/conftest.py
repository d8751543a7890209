"""The project's own fixtures: `start_fleet`, a thin wrapper over the
mavswarm package's fleet launcher (python/mavswarm/fleet.py), which holds
all the process handling, and the package's pytest plugin (its fixtures
`mavswarm_fleet`, `mavswarm_fleet_factory`, ...), loaded from python/ so
the tests need no build of the package.

Every fleet a test starts either uses the default PX4 ports (only one test
does), its own port base, or free ports the plugin picks in 37000-37990
(pytest.ini's `mavswarm_port_range`, a range no fixed base uses).
scripts/test.sh runs four pytest-xdist workers with `--dist loadfile`: the
tests of one file run one after another on one worker, so fixed port ranges
must not overlap across files (within a file they may). The binary prints
one machine-readable line per vehicle, then `ready`; `start_fleet` returns
once it did (it does not wait for heartbeats: some tests bind the GCS port
themselves).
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
from mavswarm.fleet import Fleet, Vehicle, launch_fleet, link_table, parse_vehicle, port_of  # noqa: E402,F401

__all__ = ["LINE", "ROOT", "Fleet", "Vehicle", "binary", "link_table", "parse_vehicle", "port_of", "start_fleet"]


def binary() -> str:
    """MAVSWARM_BIN, else the worktree's release binary (built if missing)."""
    path = os.environ.get("MAVSWARM_BIN", str(ROOT / "target" / "release" / "mavswarm"))
    if not Path(path).exists():
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    return path


@contextlib.contextmanager
def start_fleet(args: list[str] | None = None, scenario: str | None = None, port_base: int | None = None,
                timeout: float = 20.0) -> Iterator[Fleet]:
    """Starts `mavswarm run [scenario] ARGS...` and yields a Fleet once it
    printed `ready`. `scenario` is TOML text (written to a temp file in the
    repository root, so relative params paths resolve from it); `port_base`
    adds a [link] table to it (`link_table`: roles 100 apart; an empty
    fleet list is fine when `--fleet` args give the vehicles). The fleet is
    stopped when the block ends, however it ends."""
    def launch(base):
        return launch_fleet(
            args=list(args or []), scenario_text=scenario, port_base=base, binary=binary(), cwd=ROOT,
            timeout=timeout, control=False, wait_ready=False,
        )

    try:
        fleet = launch(port_base)
    except RuntimeError as e:
        # A fixed base lies in the OS's ephemeral range (32768-60999), so
        # another test's client socket can hold one of its ports: take free
        # ports instead (the test reads its ports from the fleet).
        if port_base is None or "already in use" not in str(e):
            raise
        fleet = launch("auto")
    try:
        yield fleet
    finally:
        fleet.stop()


@pytest.fixture
def fleet_factory():
    """`with fleet_factory(args, scenario=..., port_base=...) as fleet:`"""
    return start_fleet
