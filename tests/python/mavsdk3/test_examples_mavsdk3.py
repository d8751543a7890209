"""The official MAVSDK-Python examples' flows (../example_flows.py) under
MAVSDK-Python 3.x: the gRPC API (`from mavsdk import System`), each test
with its own mavsdk_server (the one bundled in the wheel) on its own gRPC
port, 52000 + index, and its own fleet on ports the OS picks.

scripts/test.sh runs this folder with the 3.x venv
(tests/python/requirements-mavsdk3.txt) after the main run, which ignores
it; in a venv without MAVSDK 3 the module skips."""

from __future__ import annotations

import contextlib
from importlib.metadata import PackageNotFoundError, version

import pytest

try:
    _MAVSDK = version("mavsdk")
except PackageNotFoundError:
    _MAVSDK = "none"
if not _MAVSDK.startswith("3."):
    pytest.skip(f"needs MAVSDK-Python 3.x (installed: {_MAVSDK})", allow_module_level=True)

import asyncio  # noqa: E402

from mavsdk import System  # noqa: E402
from mavsdk.action import OrbitYawBehavior  # noqa: E402
from mavsdk import geofence as geofence_types  # noqa: E402
from mavsdk.follow_me import Config, TargetLocation  # noqa: E402
from mavsdk.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk.offboard import VelocityNedYaw  # noqa: E402
from mavsdk.telemetry import FlightMode, LandedState  # noqa: E402

import example_flows  # noqa: E402
from conftest import start_fleet  # noqa: E402

GRPC_BASE = 52000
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
    """System whose __del__ does nothing once its server is stopped (the
    stock one imports subprocess in __del__, which fails if it runs at
    interpreter shutdown)."""

    def __del__(self):
        if self._server_process is not None:
            self._stop_mavsdk_server()


@contextlib.asynccontextmanager
async def drone3(url: str, grpc_port: int, timeout: float = 20.0):
    """A 3.x System with its own mavsdk_server on the connection `url`
    (a vehicle's `mavsdk`: udpout to its API port), connected to the
    autopilot found there."""
    drone = _System(port=grpc_port)
    await drone.connect(system_address=url)
    try:
        state = await example_flows.first(drone.core.connection_state, lambda s: s.is_connected, timeout)
        assert state is not None, f"mavsdk_server found no system on {url} in {timeout} s"
        yield drone
    finally:
        drone._stop_mavsdk_server()


@pytest.mark.parametrize("flow,index", example_flows.params(pytest, INCOMPATIBLE))
def test_example_flow_mavsdk3(flow, index):
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone3(fleet.vehicles[0].mavsdk, GRPC_BASE + index) as drone:
                await flow(Client3(drone))
    asyncio.run(asyncio.wait_for(body(), 180))
