"""The official MAVSDK-Python examples' flows (../example_flows.py) under
MAVSDK-Python 3.x: the gRPC API (`from mavsdk import System`), each test
with its own mavsdk_server (the one bundled in the wheel) on a gRPC port
the OS picks (`mavsdk_server -p 0`, which prints the port it bound), and
its own fleet on ports the OS picks.

scripts/test.sh runs this folder with the 3.x venv
(tests/python/requirements-mavsdk3.txt) after the main run, which ignores
it; in a venv without MAVSDK 3 the module skips."""

from __future__ import annotations

import contextlib
import re
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pytest

try:
    _MAVSDK = version("mavsdk")
except PackageNotFoundError:
    _MAVSDK = "none"
if not _MAVSDK.startswith("3."):
    pytest.skip(f"needs MAVSDK-Python 3.x (installed: {_MAVSDK})", allow_module_level=True)

import asyncio  # noqa: E402

from mavsdk import System  # noqa: E402
from mavsdk import bin as mavsdk_bin  # noqa: E402
from mavsdk.action import OrbitYawBehavior  # noqa: E402
from mavsdk import geofence as geofence_types  # noqa: E402
from mavsdk.follow_me import Config, TargetLocation  # noqa: E402
from mavsdk.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk.offboard import VelocityNedYaw  # noqa: E402
from mavsdk.telemetry import FlightMode, LandedState  # noqa: E402

import example_flows  # noqa: E402
from conftest import start_fleet  # noqa: E402

# mavsdk_server's line once its gRPC server listens (on the port it chose).
GRPC_LISTENING = re.compile(r"Server set to listen on \S+:(\d+)")
NAN = float("nan")

# mavsdk 3.15.3's System.start uses importlib.resources.path (deprecated).
pytestmark = pytest.mark.filterwarnings("ignore:path is deprecated:DeprecationWarning")

# Flows that work under 4.x but not under 3.x: name -> reason (none known).
INCOMPATIBLE: dict[str, str] = {}


class Client3:
    """example_flows' client over a MAVSDK 3.x System (gRPC)."""

    FlightMode = FlightMode
    LandedState = LandedState
    OrbitYawBehavior = OrbitYawBehavior
    MissionPlan = MissionPlan
    VelocityNedYaw = VelocityNedYaw
    FollowConfig = Config
    TargetLocation = TargetLocation
    Geofence = geofence_types

    def __init__(self, drone: System):
        self.action = drone.action
        self.telemetry = drone.telemetry
        self.mission = drone.mission
        self.offboard = drone.offboard
        self.follow_me = drone.follow_me
        self.manual_control = drone.manual_control
        self.geofence = drone.geofence
        self.core = drone.core

    def stream(self, plugin: str, name: str):
        return getattr(getattr(self, plugin), name)

    @staticmethod
    def mission_item(lat, lon, rel_alt, speed, fly_through):
        # As examples/mission.py builds them: every field given.
        return MissionItem(lat, lon, rel_alt, speed, fly_through, NAN, NAN,
                           MissionItem.CameraAction.NONE, NAN, NAN, NAN, NAN, NAN,
                           MissionItem.VehicleAction.NONE)


class _System(System):
    """System that only connects to a running mavsdk_server, whose __del__
    does nothing (the stock one imports subprocess in __del__, which fails
    if it runs at interpreter shutdown)."""

    def __del__(self):
        pass


@contextlib.asynccontextmanager
async def mavsdk_server(url: str, timeout: float):
    """The wheel's mavsdk_server on the connection `url` with `-p 0`: once
    it found the system there it starts its gRPC server on a port the OS
    picks and prints it; yields that port, and kills the server at the end.

    MAVSDK-Python 3.x's `System(port=...)` starts the server on the port
    it is given and then connects to that same number, so it takes no 0:
    picking a free port here and handing it over would race (issue 25).
    The server binds the port itself and says which; `System` then only
    connects (`mavsdk_server_address` given)."""
    exe = str(Path(mavsdk_bin.__file__).with_name("mavsdk_server"))
    proc = await asyncio.create_subprocess_exec(
        exe, "-p", "0", "--sysid", "245", "--compid", "190", url,
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT)
    seen: list[str] = []
    drain = None
    try:
        async def listening() -> int:
            while True:
                line = await proc.stdout.readline()
                if not line:
                    raise AssertionError(f"mavsdk_server exited with {await proc.wait()}:\n" + "\n".join(seen))
                seen.append(line.decode(errors="replace").rstrip())
                m = GRPC_LISTENING.search(seen[-1])
                if m:
                    return int(m.group(1))

        try:
            port = await asyncio.wait_for(listening(), timeout)
        except asyncio.TimeoutError:
            raise AssertionError(f"mavsdk_server found no system on {url} in {timeout} s:\n"
                                 + "\n".join(seen)) from None
        assert port != 0, seen

        async def rest() -> None:  # keeps the pipe from filling up
            while await proc.stdout.readline():
                pass

        drain = asyncio.ensure_future(rest())
        yield port
    finally:
        if proc.returncode is None:
            proc.kill()
        await proc.wait()
        if drain is not None:
            drain.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await drain


@contextlib.asynccontextmanager
async def drone3(url: str, timeout: float = 20.0):
    """A 3.x System with its own mavsdk_server on the connection `url`
    (a vehicle's `mavsdk`: udpout to its API port) on a gRPC port the OS
    picked, connected to the autopilot found there."""
    async with mavsdk_server(url, timeout) as grpc_port:
        drone = _System(mavsdk_server_address="127.0.0.1", port=grpc_port)
        await drone.connect()
        state = await example_flows.first(drone.core.connection_state, lambda s: s.is_connected, timeout)
        assert state is not None, f"mavsdk_server found no system on {url} in {timeout} s"
        yield drone


@pytest.mark.parametrize("flow,index", example_flows.params(pytest, INCOMPATIBLE))
def test_example_flow_mavsdk3(flow, index):
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone3(fleet.vehicles[0].mavsdk) as drone:
                await flow(Client3(drone))
    asyncio.run(asyncio.wait_for(body(), 180))
