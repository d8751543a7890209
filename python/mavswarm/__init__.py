"""mavswarm: the MAVLink SITL emulator for heterogeneous fleets, from
Python. `launch_fleet` starts `mavswarm run` on free ports and waits until
every vehicle is ready to arm; `Fleet.control` drives the HTTP control
endpoint (pause, step, teleport, spawn, ground truth...); the pytest plugin
(`mavswarm.pytest_plugin`, loaded through its entry point) wraps both in
fixtures. The answers are typed (`mavswarm.types`; the package ships
`py.typed`). `mavswarm.World` is the world in this process, stepped from
Python with numpy arrays (`mavswarm.world`; needs numpy), and
`mavswarm.gym.SwarmEnv` a Gymnasium environment over it (needs
gymnasium)."""

from .binary import find_binary, installed_binary
from .control import Control, ControlError
from .types import Battery, Clock, Event, Events, Fault, LinkCounters, Spawned, VehicleState
from .fleet import Fleet, Vehicle, launch_fleet, link_table, mavsdk_url, os_link_table, parse_vehicle, reserve_ports, running_fleet

__all__ = [
    "Battery",
    "Clock",
    "Event",
    "Events",
    "Fault",
    "LinkCounters",
    "Spawned",
    "VehicleState",
    "Control",
    "ControlError",
    "Fleet",
    "Vehicle",
    "find_binary",
    "installed_binary",
    "launch_fleet",
    "link_table",
    "mavsdk_url",
    "os_link_table",
    "reserve_ports",
    "parse_vehicle",
    "running_fleet",
]
__version__ = "0.1.0"


def __getattr__(name: str):
    # World and CommandRefused load numpy and the extension module only when
    # asked for: the launcher and the pytest plugin need neither.
    if name in ("World", "CommandRefused", "STATE_DTYPE"):
        from . import world

        return getattr(world, name)
    raise AttributeError(f"module 'mavswarm' has no attribute {name!r}")
