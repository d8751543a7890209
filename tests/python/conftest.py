"""Fixtures that start the real mavswarm binary and stop it on teardown.

Every fleet a test starts either uses the default PX4 ports (only one test
does) or its own port base. scripts/test.sh runs four pytest-xdist workers with
`--dist loadfile`: the tests of one file run one after another on one
worker, so port ranges must not overlap across files (within a file they
may). The binary prints one machine-readable line per vehicle, then
`ready`; `start_fleet` parses those lines.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
os.environ.setdefault("MAVLINK20", "1")

LINE = re.compile(
    r"^vehicle (?P<index>\d+) sysid (?P<sysid>\d+) type (?P<type>\S+) airframe (?P<airframe>\S+) "
    r"flavor (?P<flavor>\S+) gcs (?P<gcs_local>\S+) -> (?P<gcs_remote>\S+) "
    r"api (?P<api_local>\S+) -> (?P<api_remote>\S+)$"
)


def binary() -> str:
    path = os.environ.get("MAVSWARM_BIN", str(ROOT / "target" / "release" / "mavswarm"))
    if not Path(path).exists():
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    return path


def port_of(addr: str) -> int:
    return int(addr.rsplit(":", 1)[1])


@dataclass
class Vehicle:
    index: int
    sysid: int
    type: str
    airframe: str
    flavor: str
    gcs_local: int
    gcs_remote: int
    api_local: int
    api_remote: int


def parse_vehicle(line: str) -> Vehicle | None:
    """The Vehicle of a `vehicle N sysid S type ...` line (printed at start
    and for every vehicle spawned while running), or None."""
    m = LINE.match(line)
    if not m:
        return None
    d = m.groupdict()
    return Vehicle(
        index=int(d["index"]),
        sysid=int(d["sysid"]),
        type=d["type"],
        airframe=d["airframe"],
        flavor=d["flavor"],
        gcs_local=port_of(d["gcs_local"]),
        gcs_remote=port_of(d["gcs_remote"]),
        api_local=port_of(d["api_local"]),
        api_remote=port_of(d["api_remote"]),
    )


@dataclass
class Fleet:
    proc: subprocess.Popen
    vehicles: list[Vehicle]
    header: str
    # Every line printed so far: up to `ready` at start, then appended by a
    # reader thread (which also keeps the pipe from filling up).
    output: list[str] = field(default_factory=list)
    _more: threading.Condition = field(default_factory=threading.Condition, repr=False)

    def _read_rest(self) -> None:
        for line in self.proc.stdout:
            with self._more:
                self.output.append(line.rstrip("\n"))
                self._more.notify_all()

    def wait_line(self, pattern: str, since: int = 0, timeout: float = 10.0) -> re.Match:
        """The first output line from index `since` on that matches the
        regex `pattern` (waiting up to `timeout` s for it to be printed)."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._more:
            while True:
                for line in self.output[since:]:
                    m = rx.search(line)
                    if m:
                        return m
                since = len(self.output)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"no line matching {pattern!r} within {timeout} s:\n" + "\n".join(self.output))
                self._more.wait(left)

    def stop(self) -> int:
        """SIGTERM, wait, return the exit code (0 on a clean stop)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode


def link_table(port_base: int) -> str:
    """A [link] table giving a fleet its own ports from `port_base` on:
    GCS local base, API local base +100, GCS remote +200, API remote +300."""
    return (
        "[link]\n"
        f"gcs_local_port = {port_base}\n"
        f"api_local_port = {port_base + 100}\n"
        f'gcs_remote = "127.0.0.1:{port_base + 200}"\n'
        f"api_remote_port = {port_base + 300}\n"
    )


@contextlib.contextmanager
def start_fleet(args: list[str] | None = None, scenario: str | None = None, port_base: int | None = None, timeout: float = 20.0):
    """Starts `mavswarm run [scenario] ARGS...` and yields a Fleet once it
    printed `ready`. `scenario` is TOML text (written to a temp file);
    `port_base` adds a [link] table to it (an empty fleet list is fine when
    `--fleet` args give the vehicles)."""
    args = list(args or [])
    tmp = None
    if scenario is not None or port_base is not None:
        text = scenario if scenario is not None else "fleet = []\n"
        if port_base is not None:
            text = text + "\n" + link_table(port_base)
        # In the repository root, so relative params paths resolve from it.
        tmp = tempfile.NamedTemporaryFile("w", suffix=".toml", prefix=".test-scenario-", delete=False, dir=ROOT)
        tmp.write(text)
        tmp.close()
        args = [tmp.name] + args
    proc = subprocess.Popen(
        [binary(), "run", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        bufsize=1,
    )
    vehicles, header, lines = [], "", []
    deadline = time.monotonic() + timeout
    try:
        while True:
            if time.monotonic() > deadline:
                raise RuntimeError("mavswarm did not print 'ready':\n" + "\n".join(lines))
            line = proc.stdout.readline()
            if not line:
                raise RuntimeError(f"mavswarm exited with {proc.wait()}:\n" + "\n".join(lines))
            line = line.rstrip("\n")
            lines.append(line)
            if line == "ready":
                break
            if line.startswith("mavswarm "):
                header = line
            v = parse_vehicle(line)
            if v is not None:
                vehicles.append(v)
        fleet = Fleet(proc=proc, vehicles=vehicles, header=header, output=lines)
        threading.Thread(target=fleet._read_rest, daemon=True).start()
        yield fleet
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if tmp is not None:
            os.unlink(tmp.name)


@pytest.fixture
def fleet_factory():
    """`with fleet_factory(args, scenario=..., port_base=...) as fleet:`"""
    return start_fleet
