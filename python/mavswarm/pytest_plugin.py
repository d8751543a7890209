"""The mavswarm pytest plugin (registered through the `pytest11` entry
point): fixtures that start a fleet on free ports, wait until it is ready
to arm, and stop it afterwards; the emulator's output on a failing test's
report.

Fixtures:

Every fleet binds ports the OS picks and streams to ports held for it
(see `mavswarm.fleet`), so fleets of parallel tests never collide.

- `mavswarm_fleet`: one fleet per test, configured by the marker
  `@pytest.mark.mavswarm(scenario=..., fleet=[...], ...)` (the keywords of
  `mavswarm.launch_fleet`); without it, one PX4 quad;
- `mavswarm_fleet_session`: one fleet for the session, configured by the
  ini option `mavswarm_session_fleet` (specs, default `quad:1`);
- `mavswarm_fleet_factory`: `mavswarm_fleet_factory(scenario=None,
  fleet=..., ...)` starts fleets on demand, all stopped after the test.

Options: `--mavswarm-bin PATH` (else MAVSWARM_BIN, the binary installed
with the package, PATH), `--mavswarm-speed X` (the fixtures' default
`--speed`).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from . import fleet as _fleet
from .fleet import Fleet, launch_fleet

# Output lines attached to a failing test's report per fleet.
REPORT_LINES = 200


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("mavswarm", "mavswarm fleets")
    group.addoption("--mavswarm-bin", default=None, metavar="PATH",
                    help="the mavswarm binary (default: MAVSWARM_BIN, the one installed with the package, PATH)")
    group.addoption("--mavswarm-speed", default=None, type=float, metavar="X",
                    help="default --speed of the fleets the fixtures start (simulated s per wall s)")
    parser.addini("mavswarm_session_fleet", "--fleet specs of mavswarm_fleet_session", type="args",
                  default=["quad:1"])


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "mavswarm(scenario=None, fleet=[...], **launch_fleet_keywords): the fleet of mavswarm_fleet")


def _defaults(config: pytest.Config) -> dict[str, Any]:
    kw: dict[str, Any] = {}
    binary = config.getoption("--mavswarm-bin")
    if binary:
        kw["binary"] = binary
    speed = config.getoption("--mavswarm-speed")
    if speed is not None:
        kw["speed"] = speed
    return kw


class FleetFactory:
    """Starts fleets with `launch_fleet` and the session's defaults
    (binary, speed); `close()` stops them all."""

    def __init__(self, defaults: dict[str, Any]):
        self.defaults = defaults
        self.fleets: list[Fleet] = []

    def __call__(self, scenario: Any = None, **kw: Any) -> Fleet:
        """`launch_fleet(scenario, **kw)` with the session's defaults; the
        running Fleet (stopped when the test ends)."""
        args = {**self.defaults, **kw}
        if ("fleet" not in kw and scenario is None and kw.get("scenario_text") is None
                and "--fleet" not in kw.get("args", ())):
            args["fleet"] = ["quad:1"]
        f = launch_fleet(scenario, **args)
        self.fleets.append(f)
        return f

    def close(self) -> None:
        """Stops every fleet started."""
        while self.fleets:
            self.fleets.pop().stop()


@pytest.fixture
def mavswarm_fleet_factory(request: pytest.FixtureRequest) -> Iterator[FleetFactory]:
    """`mavswarm_fleet_factory(scenario=None, fleet=["quad:2"], ...)` starts
    a fleet (keywords of `mavswarm.launch_fleet`); every fleet started is
    stopped when the test ends, pass or fail."""
    factory = FleetFactory(_defaults(request.config))
    try:
        yield factory
    finally:
        factory.close()


@pytest.fixture
def mavswarm_fleet(request: pytest.FixtureRequest, mavswarm_fleet_factory: FleetFactory) -> Fleet:
    """A fleet for this test, ready to arm: the marker
    `@pytest.mark.mavswarm(scenario=..., fleet=[...], speed=..., record=...)`
    configures it (default: one PX4 quad). A relative scenario path is
    looked up beside the test file first. `record=True` records into the
    test's tmp_path/record."""
    marker = request.node.get_closest_marker("mavswarm")
    kw: dict[str, Any] = dict(marker.kwargs) if marker else {}
    scenario = marker.args[0] if marker and marker.args else kw.pop("scenario", None)
    if scenario is not None and not Path(scenario).is_absolute():
        # Relative to the test file when it is there, else to the cwd.
        beside = Path(str(request.path)).parent / scenario
        if beside.exists():
            scenario = beside
    if kw.get("record") is True:
        kw["record"] = request.getfixturevalue("tmp_path") / "record"
    return mavswarm_fleet_factory(scenario, **kw)


@pytest.fixture(scope="session")
def mavswarm_fleet_session(request: pytest.FixtureRequest) -> Iterator[Fleet]:
    """One fleet for the whole session (per xdist worker), ready to arm:
    the ini option `mavswarm_session_fleet` gives its specs (default
    `quad:1`). Tests that share it should leave it as they found it (or
    `fleet.control.reset()`)."""
    factory = FleetFactory(_defaults(request.config))
    try:
        yield factory(fleet=list(request.config.getini("mavswarm_session_fleet")))
    finally:
        factory.close()


def _fleets_of(value: Any) -> list[Fleet]:
    if isinstance(value, Fleet):
        return [value]
    if isinstance(value, FleetFactory):
        return list(value.fleets)
    return []


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    _fleet.started_fleets.clear()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    """On a failing phase, adds each fleet's output (the last REPORT_LINES
    lines) as a report section: every fleet started during the test and
    every fleet fixture it uses."""
    outcome = yield
    report = outcome.get_result()
    if report.failed:
        fleets: list[Fleet] = []
        for value in getattr(item, "funcargs", {}).values():
            fleets += _fleets_of(value)
        fleets += _fleet.started_fleets
        seen: set[int] = set()
        for f in fleets:
            if id(f) in seen:
                continue
            seen.add(id(f))
            code = f.proc.poll()
            state = "running" if code is None else f"exit code {code}"
            report.sections.append((f"mavswarm output (pid {f.proc.pid}, {state})",
                                    " ".join(f.argv) + "\n" + f.output_text(REPORT_LINES)))
