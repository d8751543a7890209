"""Starting a fleet: `mavswarm run` as a child process, on ports of its own,
waiting until every vehicle heartbeats and is ready to arm, and stopping
it again.

Ports: by default the vehicles bind ports the OS picks (`[link]
gcs_local_port = 0`, `api_local_port = 0`); the fleet's lines at start say
which. The ports the vehicles stream to (the GCS port, the API ports) are
bound first, here, and held while the fleet runs (`reserve_ports`): a
client that binds with SO_REUSEADDR (pymavlink and MAVProxy `udpin:`,
DroneKit, `helpers.udp_socket`) binds the same port over the reservation
and from then on receives its datagrams. No port is picked free and bound
again later, so parallel fleets never race for one.

`launch_fleet(...)` returns a running Fleet (stop it with `fleet.stop()`
or use it as a context manager); the pytest plugin's fixtures are built
on it.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .binary import find_binary
from .types import VehicleState
from .control import Control

#: The machine-readable line the binary prints for every vehicle.
VEHICLE_LINE = re.compile(
    r"^vehicle (?P<index>\d+) sysid (?P<sysid>\d+) type (?P<type>\S+) airframe (?P<airframe>\S+) "
    r"flavor (?P<flavor>\S+) gcs (?P<gcs_local>\S+) -> (?P<gcs_remote>\S+) "
    r"api (?P<api_local>\S+) -> (?P<api_remote>\S+) kind (?P<kind>\S+)$"
)
CONTROL_LINE = re.compile(r"^control (?P<url>http://\S+)$")

# SYS_STATUS: the pre-arm check bit (MAV_SYS_STATUS_PREARM_CHECK).
_PREARM_CHECK = 0x10000000
# Output lines kept per fleet (older ones are dropped).
_MAX_LINES = 20000
# Fleets remembered in started_fleets (outside pytest nothing clears it).
_MAX_REMEMBERED = 32

# Every fleet started since the pytest plugin last cleared it (the plugin
# attaches their output to a failing test's report).
started_fleets: list[Fleet] = []


# Fleets started and not stopped yet (for `mavsdk_url`).
_running: list[Fleet] = []


def mavsdk_url(api_remote: int) -> str:
    """A MAVSDK URL for the vehicle whose API link streams to `api_remote`:
    its `Vehicle.mavsdk` when a running fleet has it, else `udpin://` on
    the port (a fleet on PX4's ports, or one this process did not start)."""
    for f in _running:
        for v in f.vehicles:
            if v.api_remote == api_remote:
                return v.mavsdk
    return f"udpin://127.0.0.1:{api_remote}"


def port_of(addr: str) -> int:
    """The port of `host:port`."""
    return int(addr.rsplit(":", 1)[1])


@dataclass
class Vehicle:
    """One vehicle as the binary announced it: identity and UDP ports (the
    vehicle binds `gcs_local` and `api_local`, and streams to `gcs_remote`,
    shared by a MAVLink network, and to `api_remote`, its own)."""

    index: int
    sysid: int
    type: str
    airframe: str
    flavor: str
    gcs_local: int
    gcs_remote: int
    api_local: int
    api_remote: int
    #: `multirotor`, `fixed_wing`, `rover` or `boat`, as the binary prints it.
    kind: str

    @property
    def pymavlink_in(self) -> str:
        """A pymavlink URL listening where this vehicle's GCS link streams
        (shared with the other vehicles of its network: filter by sysid)."""
        return f"udpin:127.0.0.1:{self.gcs_remote}"

    @property
    def pymavlink_out(self) -> str:
        """A pymavlink URL sending to this vehicle's GCS link (it answers
        whoever sends to it)."""
        return f"udpout:127.0.0.1:{self.gcs_local}"

    @property
    def mavsdk(self) -> str:
        """A MAVSDK connection URL for this vehicle's API link alone:
        `udpout://` to the API port it bound (it answers whoever sends to
        it; MAVSDK cannot bind the API port a fleet holds for it)."""
        return f"udpout://127.0.0.1:{self.api_local}"


def parse_vehicle(line: str) -> Vehicle | None:
    """The Vehicle of a `vehicle N sysid S type ...` line (printed at start
    and for every vehicle spawned while running), or None."""
    m = VEHICLE_LINE.match(line)
    if not m:
        return None
    d = m.groupdict()
    return Vehicle(
        index=int(d["index"]), sysid=int(d["sysid"]), type=d["type"], airframe=d["airframe"],
        flavor=d["flavor"], gcs_local=port_of(d["gcs_local"]), gcs_remote=port_of(d["gcs_remote"]),
        api_local=port_of(d["api_local"]), api_remote=port_of(d["api_remote"]), kind=d["kind"],
    )


@dataclass
class Fleet:
    """A running `mavswarm run`: its process, vehicles, output, control
    endpoint and recording directory."""

    proc: subprocess.Popen
    vehicles: list[Vehicle]
    header: str
    #: Every line printed so far: up to `ready` at start, then appended by a
    #: reader thread (which also keeps the pipe from filling up).
    output: list[str] = field(default_factory=list)
    #: The control endpoint's URL, when started with one.
    control_url: str | None = None
    #: `--record DIR`, when asked for.
    record_dir: Path | None = None
    #: The fixed port base given (None: ports the OS picked, or the scenario's).
    port_base: int | None = None
    #: The command line run.
    argv: list[str] = field(default_factory=list)
    _more: threading.Condition = field(default_factory=threading.Condition, repr=False)
    _cleanup: list[Callable[[], None]] = field(default_factory=list, repr=False)

    # ---- output ----------------------------------------------------------

    def _read_rest(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._more:
                self.output.append(line.rstrip("\n"))
                if len(self.output) > _MAX_LINES:
                    del self.output[: len(self.output) - _MAX_LINES]
                self._more.notify_all()
        with self._more:
            self._more.notify_all()

    def output_text(self, last: int | None = None) -> str:
        """The output so far (the `last` lines only, when given)."""
        with self._more:
            lines = self.output if last is None else self.output[-last:]
            return "\n".join(lines)

    def wait_line(self, pattern: str, since: int = 0, timeout: float = 10.0) -> re.Match[str]:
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
                self._more.wait(min(left, 0.5))

    # ---- vehicles --------------------------------------------------------

    def vehicle(self, sysid: int) -> Vehicle:
        """The vehicle with system ID `sysid`."""
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(f"no vehicle with sysid {sysid}: {[v.sysid for v in self.vehicles]}")

    @property
    def sysids(self) -> list[int]:
        """The vehicles' system IDs."""
        return [v.sysid for v in self.vehicles]

    def wait_ready(self, timeout: float = 30.0, sysids: Sequence[int] | None = None) -> None:
        """Waits until every vehicle (or those of `sysids`) has sent a
        HEARTBEAT and a SYS_STATUS whose pre-arm check is present, enabled
        and healthy, listening on the GCS port(s) of the fleet (which must
        be free: call this before a GCS binds them)."""
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink import mavutil

        want = set(self.sysids if sysids is None else sysids)
        ports = sorted({v.gcs_remote for v in self.vehicles if v.sysid in want})
        conns = [mavutil.mavlink_connection(f"udpin:127.0.0.1:{p}", source_system=254, source_component=190)
                 for p in ports]
        beat: set[int] = set()
        armable: set[int] = set()
        deadline = time.monotonic() + timeout
        try:
            while not want <= (beat & armable):
                if time.monotonic() > deadline:
                    raise TimeoutError(
                        f"vehicles not ready to arm within {timeout} s: heartbeat from {sorted(beat)}, "
                        f"pre-arm healthy {sorted(armable)}, wanted {sorted(want)}\n" + self.output_text(50))
                if self.proc.poll() is not None:
                    raise RuntimeError(f"mavswarm exited with {self.proc.returncode}:\n" + self.output_text(50))
                for c in conns:
                    msg = c.recv_match(type=["HEARTBEAT", "SYS_STATUS"], blocking=True, timeout=0.05)
                    if msg is None or msg.get_srcComponent() != 1:
                        continue
                    src = msg.get_srcSystem()
                    if msg.get_type() == "HEARTBEAT":
                        beat.add(src)
                    elif (msg.onboard_control_sensors_present & msg.onboard_control_sensors_enabled
                          & msg.onboard_control_sensors_health & _PREARM_CHECK):
                        armable.add(src)
        finally:
            for c in conns:
                c.close()

    # ---- the control endpoint -------------------------------------------

    @property
    def control_port(self) -> int:
        """The port the control endpoint bound (`--control-port 0`, which
        `launch_fleet` passes, lets the OS pick it; the binary prints it in
        its `control http://HOST:PORT` line)."""
        if self.control_url is None:
            raise RuntimeError("this fleet has no control endpoint (start it with --control-port 0)")
        return port_of(self.control_url)

    @property
    def control(self) -> Control:
        """The control endpoint's client (the fleet must have one)."""
        if self.control_url is None:
            raise RuntimeError("this fleet has no control endpoint (started with control=False)")
        return Control(self.control_url)

    def truth(self, sysid: int) -> VehicleState:
        """The ground truth of vehicle `sysid` (position_ned_m, armed, ...)."""
        return self.control.truth(sysid)

    def spawn(self, params: str, position_ned_m: Sequence[float] = (0.0, 0.0, 0.0), yaw_deg: float = 0.0,
              flavor: str = "px4") -> Vehicle:
        """Adds a vehicle (POST /vehicles; `params` a built-in airframe or a
        params file) and returns it (also appended to `vehicles`)."""
        info = self.control.spawn(params, position_ned_m, yaw_deg, flavor)
        v = Vehicle(
            index=int(info["id"]), sysid=int(info["sysid"]), type=info["type"], airframe=info["airframe"],
            flavor=info["flavor"], gcs_local=port_of(info["gcs_local"]), gcs_remote=port_of(info["gcs_remote"]),
            api_local=port_of(info["api_local"]), api_remote=port_of(info["api_remote"]), kind=info["kind"],
        )
        self.vehicles.append(v)
        return v

    def remove(self, sysid: int) -> None:
        """Removes the vehicle `sysid` (DELETE /vehicles/{sysid}) from the
        fleet and from `vehicles`."""
        self.control.remove(sysid)
        self.vehicles = [v for v in self.vehicles if v.sysid != sysid]

    def sim_time_s(self) -> float:
        """The simulated time, s."""
        return self.control.sim_time_s()

    def wait_sim(self, seconds: float, timeout: float | None = None) -> float:
        """Waits until `seconds` of simulated time have passed (watching
        GET /clock), however fast the run goes; the simulated time then.
        `timeout` (wall s) defaults to the time at 1/4 of the requested
        speed plus 10 s; a paused clock raises at once."""
        c = self.control
        clock = c.clock()
        if clock["paused"]:
            raise RuntimeError("wait_sim on a paused clock: use step_until or resume first")
        start = float(clock["sim_time_s"])
        speed = max(float(clock["speed"]), 1e-3)
        deadline = time.monotonic() + (timeout if timeout is not None else 4 * seconds / speed + 10)
        while True:
            now = c.sim_time_s()
            if now - start >= seconds:
                return now
            if time.monotonic() > deadline:
                raise TimeoutError(f"{seconds} s simulated did not pass: {now - start:.2f} s did")
            time.sleep(min(0.05, max(0.005, (seconds - (now - start)) / speed / 2)))

    def step_until(self, cond: Callable[[], bool], sim_s: float, slice_s: float = 0.1,
                   resume: bool = True) -> bool:
        """Pauses the clock, then steps it `slice_s` at a time (POST /step)
        until `cond()` holds or `sim_s` simulated seconds have passed; True
        if `cond()` held. The clock resumes afterwards unless `resume` is
        False or it was paused already. MAVLink clients keep being served
        during the steps."""
        c = self.control
        was_paused = bool(c.clock()["paused"])
        if not was_paused:
            c.pause()
        try:
            done = 0.0
            while True:
                if cond():
                    return True
                if done >= sim_s - 1e-9:
                    return False
                dt = min(slice_s, sim_s - done)
                c.step(dt)
                done += dt
        finally:
            if resume and not was_paused:
                with contextlib.suppress(Exception):
                    c.resume()

    # ---- stopping --------------------------------------------------------

    def stop(self) -> int:
        """SIGTERM, wait (SIGKILL after 10 s), return the exit code (0 on a
        clean stop). Idempotent."""
        _running[:] = [f for f in _running if f is not self]
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        while self._cleanup:
            with contextlib.suppress(Exception):
                self._cleanup.pop()()
        return self.proc.returncode

    def __enter__(self) -> Fleet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def link_table(port_base: int, stride: int = 100) -> str:
    """A [link] table giving a fleet its own ports from `port_base` on: GCS
    local `base`, API local `base + stride`, GCS remote `base + 2·stride`,
    API remote `base + 3·stride` (each `+ i` per vehicle)."""
    return (
        "[link]\n"
        f"gcs_local_port = {port_base}\n"
        f"api_local_port = {port_base + stride}\n"
        f'gcs_remote = "127.0.0.1:{port_base + 2 * stride}"\n'
        f"api_remote_port = {port_base + 3 * stride}\n"
    )


def reserve_ports(count: int, stride: int = 1, tries: int = 2000) -> list[socket.socket]:
    """`count` UDP ports `stride` apart on 127.0.0.1, bound now and held:
    the first one picked by the OS, and when a later one is taken, the run
    starts again just past it (each port is bound the moment it is chosen,
    never picked and bound later). Each socket gets SO_REUSEADDR after its
    bind: the OS never hands the port to another socket binding port 0,
    while a client that binds it with SO_REUSEADDR on purpose takes over
    its datagrams (Linux delivers to the newest such socket). Close them to
    free the ports."""
    start = 0  # 0: the OS picks the first port
    last: OSError | None = None
    for _ in range(tries):
        held: list[socket.socket] = []
        port = start
        try:
            for k in range(count):
                port = held[0].getsockname()[1] + stride * k if held else start
                if port > 65535:
                    raise OSError(f"port {port} past 65535")
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                held.append(s)
                s.bind(("127.0.0.1", port))
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                s.setblocking(False)
            return held
        except OSError as e:
            last = e
            later = len(held) > 1  # the first port was bound, a later one not
            for s in held:
                s.close()
            # Past the port that was taken, or from a new OS pick.
            start = port + 1 if later and port + stride * count <= 65535 else 0
    raise RuntimeError(f"no {count} free UDP ports {stride} apart after {tries} tries: {last}")


def os_link_table(gcs_remote: int, api_remote: int) -> str:
    """A [link] table whose vehicles bind ports the OS picks, streaming to
    the GCS port `gcs_remote` and to the API ports `api_remote + i`."""
    return (
        "[link]\n"
        "gcs_local_port = 0\n"
        "api_local_port = 0\n"
        f'gcs_remote = "127.0.0.1:{gcs_remote}"\n'
        f"api_remote_port = {api_remote}\n"
    )


def _fleet_count(specs: Sequence[str]) -> int:
    n = 0
    for s in specs:
        try:
            n += int(s.rsplit(":", 1)[1])
        except (IndexError, ValueError):
            n += 1
    return n


def _specs_in(argv: Sequence[str]) -> list[str]:
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--fleet"]


def _scenario_count(text: str) -> int | None:
    try:
        import tomllib  # Python 3.11+
    except ImportError:
        return None
    try:
        doc = tomllib.loads(text)
    except ValueError:
        return None
    fleet = doc.get("fleet", [])
    if not isinstance(fleet, list):
        return None
    return sum(int(e.get("count", 1)) if isinstance(e, dict) else 1 for e in fleet)


_HAS_LINK = re.compile(r"^\s*(\[link\]|link\s*\.|link\s*=)", re.MULTILINE)
_LINK_HEADER = re.compile(r"^\[link\][ \t]*(#.*)?$", re.MULTILINE)
_LINK_PORT_KEY = re.compile(r"^\s*(gcs_local_port|api_local_port|gcs_remote|api_remote_port)\s*=", re.MULTILINE)


def _with_ports(text: str, table: str) -> str | None:
    """`text` with the port keys of `table` added to its own `[link]` table
    (one without port keys, e.g. a signing test's), or None when it has
    none or sets ports itself."""
    m = _LINK_HEADER.search(text)
    if m is None or _LINK_PORT_KEY.search(text):
        return None
    keys = table.split("\n", 1)[1]
    return text[: m.end()] + "\n" + keys.rstrip("\n") + text[m.end():]


def _start(argv: list[str], cwd: Path, timeout: float, env: dict[str, str] | None) -> Fleet:
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            bufsize=1, env=env)
    vehicles: list[Vehicle] = []
    header, control_url, lines = "", None, []
    # A watchdog ends a process that prints nothing (readline would block).
    timer = threading.Timer(timeout, proc.kill)
    timer.start()
    try:
        while True:
            assert proc.stdout is not None
            line = proc.stdout.readline()
            if not line:
                code = proc.wait()
                why = f"did not print 'ready' within {timeout} s" if not timer.is_alive() else f"exited with {code}"
                raise RuntimeError(f"mavswarm {why}: {' '.join(argv)}\n" + "\n".join(lines))
            line = line.rstrip("\n")
            lines.append(line)
            if line == "ready":
                break
            if line.startswith("mavswarm "):
                header = line
            m = CONTROL_LINE.match(line)
            if m:
                control_url = m.group("url")
            v = parse_vehicle(line)
            if v is not None:
                vehicles.append(v)
    except BaseException:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        raise
    finally:
        timer.cancel()
    fleet = Fleet(proc=proc, vehicles=vehicles, header=header, output=lines, control_url=control_url, argv=argv)
    threading.Thread(target=fleet._read_rest, daemon=True).start()
    return fleet


def launch_fleet(
    scenario: str | os.PathLike[str] | None = None,
    *,
    fleet: Sequence[str] = (),
    args: Sequence[str] = (),
    scenario_text: str | None = None,
    port_base: int | str | None = "auto",
    spare_vehicles: int = 4,
    gcs_remote: int | None = None,
    api_remote: int | None = None,
    speed: float | None = None,
    control: bool = True,
    record: str | os.PathLike[str] | None = None,
    binary: str | os.PathLike[str] | None = None,
    cwd: str | os.PathLike[str] | None = None,
    timeout: float = 20.0,
    wait_ready: bool = True,
    ready_timeout: float = 60.0,
    env: dict[str, str] | None = None,
) -> Fleet:
    """Starts `mavswarm run [SCENARIO] --fleet SPEC... ARGS...` and returns
    the running Fleet once the binary printed `ready` and, with
    `wait_ready`, every vehicle heartbeats and passes its pre-arm checks.

    - `scenario`: a scenario file; `scenario_text`: scenario TOML instead
      (written to a temporary file in `cwd`, so relative paths resolve
      from there); neither: only the `fleet` specs (`"quad:2"`, ...).
    - `port_base`: `"auto"` (the default) adds a [link] table whose
      vehicles bind ports the OS picks and stream to ports held for the
      fleet (see the module docs; `gcs_remote` / `api_remote` give a port
      a client bound already instead); an int gives the fleet fixed ports
      from that base (`link_table`); None keeps the scenario's ports (or
      PX4's defaults). A scenario that has its own [link] table keeps its
      ports.
    - `spare_vehicles`: API ports held for vehicles spawned later.
    - `speed`: `--speed`; `control`: serve the control endpoint on a free
      port (`fleet.control`); `record`: `--record DIR`.
    - `binary`: the binary (default: find_binary()).
    """
    argv_tail = list(args)
    for spec in fleet:
        argv_tail += ["--fleet", spec]
    fleet = ()  # counted from argv_tail from here on
    if speed is not None and "--speed" not in argv_tail:
        argv_tail += ["--speed", repr(float(speed))]
    if control and "--control-port" not in argv_tail:
        argv_tail += ["--control-port", "0"]
    record_dir = None
    if record is not None:
        record_dir = Path(record)
        argv_tail += ["--record", str(record_dir)]
    run_dir = Path(cwd) if cwd is not None else Path.cwd()

    text = scenario_text
    scenario_dir = run_dir
    if scenario is not None:
        text = Path(scenario).read_text()
        scenario_dir = Path(scenario).resolve().parent
    own_link = port_base == "auto" and text is not None and _HAS_LINK.search(text)
    if own_link and (_LINK_PORT_KEY.search(text) or not _LINK_HEADER.search(text)):
        port_base = None  # the scenario's own [link] ports
    if port_base == "auto" and text is None and not fleet and "--fleet" not in argv_tail:
        port_base = None  # the built-in default fleet: PX4's ports

    in_scenario = 0 if text is None else (_scenario_count(text) or 10)
    count = _fleet_count([*fleet, *_specs_in(argv_tail)]) + in_scenario
    exe = find_binary(binary)

    held: list[socket.socket] = []
    table = ""
    if port_base == "auto":
        if gcs_remote is None:
            # One GCS port per MAVLink network of 254 (10 apart, as the
            # binary places them).
            gcs = reserve_ports(max(1, -(-count // 254)), stride=10)
            held += gcs
            gcs_remote = gcs[0].getsockname()[1]
        if api_remote is None:  # (0: no fixed remote, the API links answer who sends)
            api = reserve_ports(max(1, count + spare_vehicles))
            held += api
            api_remote = api[0].getsockname()[1]
        table = os_link_table(gcs_remote, api_remote)
        merged = None if text is None else _with_ports(text, table)
        if merged is not None:  # into the scenario's own [link] table
            text, table = merged, ""
            scenario = None
    elif port_base is not None:
        table = link_table(int(port_base))
    cleanup: list[Callable[[], None]] = [s.close for s in held]
    head: list[str] = []
    if text is not None or table:
        body = (text if text is not None else "fleet = []\n")
        if table:
            body += "\n" + table
        if scenario is not None and not table:
            head = [str(scenario)]
        else:
            try:
                tmp = tempfile.NamedTemporaryFile("w", suffix=".toml", prefix=".mavswarm-", delete=False,
                                                  dir=scenario_dir)
            except OSError:  # a read-only folder: relative paths in it will not resolve
                tmp = tempfile.NamedTemporaryFile("w", suffix=".toml", prefix=".mavswarm-", delete=False)
            tmp.write(body)
            tmp.close()
            cleanup.append(lambda name=tmp.name: os.unlink(name))
            head = [tmp.name]
    argv = [exe, "run", *head, *argv_tail]
    try:
        f = _start(argv, run_dir, timeout, env)
    except BaseException:
        for c in cleanup:
            c()
        raise
    f.record_dir = record_dir
    f.port_base = None if port_base in (None, "auto") else int(port_base)
    f._cleanup = cleanup
    started_fleets.append(f)
    del started_fleets[:-_MAX_REMEMBERED]
    _running.append(f)
    if wait_ready and f.vehicles:
        try:
            f.wait_ready(timeout=ready_timeout)
        except BaseException:
            f.stop()
            raise
    return f


@contextlib.contextmanager
def running_fleet(*a: Any, **kw: Any) -> Iterator[Fleet]:
    """`launch_fleet(...)` as a context manager that stops the fleet on
    exit, however the block ends."""
    f = launch_fleet(*a, **kw)
    try:
        yield f
    finally:
        f.stop()
