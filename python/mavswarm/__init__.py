"""mavswarm: the MAVLink SITL emulator for heterogeneous fleets, from
Python. `launch_fleet` starts `mavswarm run` on free ports and waits until
every vehicle is ready to arm; `Fleet.control` drives the HTTP control
endpoint (pause, step, teleport, spawn, ground truth...); the pytest plugin
(`mavswarm.pytest_plugin`, loaded through its entry point) wraps both in
fixtures. The answers are typed (`mavswarm.types`; the package ships
`py.typed`)."""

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
