"""The official MAVSDK-Python examples' flows (example_flows.py) under
MAVSDK-Python 4.x, the native binding, against the real binary (PX4
flavour, one quad per test). Ports: the OS picks them; MAVSDK
connects with udpout to the vehicle's API port (mavsdk_url). The same flows run under 3.x in
mavsdk3/test_examples_mavsdk3.py. Skipped in a venv without MAVSDK 4."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

import pytest

try:
    _MAVSDK = version("mavsdk")
except PackageNotFoundError:
    _MAVSDK = "none"
if not _MAVSDK.startswith("4."):
    pytest.skip(f"needs MAVSDK-Python 4.x (installed: {_MAVSDK})", allow_module_level=True)

from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.follow_me import FollowMeAsync  # noqa: E402
from mavsdk.asyncio.plugins.geofence import GeofenceAsync  # noqa: E402
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission import MissionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.action import OrbitYawBehavior  # noqa: E402
from mavsdk.plugins import geofence as geofence_types  # noqa: E402
from mavsdk.plugins.follow_me import Config, TargetLocation  # noqa: E402
from mavsdk.plugins.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.offboard import VelocityNedYaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState  # noqa: E402

import example_flows  # noqa: E402
from conftest import start_fleet  # noqa: E402
from mavsdk_util import drone_on, run  # noqa: E402


# Flows MAVSDK 4.x itself cannot run: name -> reason.
INCOMPATIBLE = {
    # upload_geofence answers INVALID_ARGUMENT before anything is sent (no
    # MISSION_COUNT reaches the vehicle): the 4.x core refuses the
    # example's zero-radius placeholder circle; 3.x sends it and PX4 (and
    # the emulator) store it.
    "geofence": "MAVSDK 4.x refuses the example's zero-radius placeholder circle client-side",
}


class Client4:
    """example_flows' client over a MAVSDK 4.x System."""

    FlightMode = FlightMode
    LandedState = LandedState
    OrbitYawBehavior = OrbitYawBehavior
    MissionPlan = MissionPlan
    VelocityNedYaw = VelocityNedYaw
    FollowConfig = Config
    TargetLocation = TargetLocation
    Geofence = geofence_types

    def __init__(self, system):
        self.action = ActionAsync(system)
        self.telemetry = TelemetryAsync(system)
        self.mission = MissionAsync(system)
        self.offboard = OffboardAsync(system)
        self.follow_me = FollowMeAsync(system)
        self.manual_control = ManualControlAsync(system)
        self.geofence = GeofenceAsync(system)

    def stream(self, plugin: str, name: str):
        return getattr(getattr(self, plugin), "subscribe_" + name)

    @staticmethod
    def mission_item(lat, lon, rel_alt, speed, fly_through):
        return MissionItem(lat, lon, rel_alt, speed, fly_through)


@pytest.mark.parametrize("flow,index", example_flows.params(pytest, INCOMPATIBLE))
def test_example_flow(flow, index):
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote, timeout=15) as (_, system):
                await flow(Client4(system))
    run(body(), timeout=180)
