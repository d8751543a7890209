"""Testing your own code against mavswarm with its pytest plugin
(`pip install ./python` registers it; `pytest examples/test_with_mavswarm.py`).

Each test gets a fleet on free ports, already ready to arm, and stopped
afterwards; on a failure the emulator's output is in the report. The
waits are in simulated time (`step_until`), so `--mavswarm-speed` or a
loaded machine changes nothing but the wall time.
"""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil

MAV = mavutil.mavlink
M_PER_DEG_LAT = 111_320.0


def send(v, command: int, *params: float) -> None:
    """COMMAND_LONG to vehicle `v` over its own GCS link (a stand-in for the
    code under test, which would use v.pymavlink_out or v.mavsdk)."""
    link = mavutil.mavlink_connection(v.pymavlink_out, source_system=250, source_component=191)
    try:
        p = list(params) + [0.0] * (7 - len(params))
        link.mav.command_long_send(v.sysid, 1, command, 0, *p)
    finally:
        link.close()


@pytest.mark.mavswarm(fleet=["quad:1"])
def test_quad_takes_off_and_holds(mavswarm_fleet):
    quad = mavswarm_fleet.vehicles[0]
    send(quad, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    send(quad, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 6.0)

    def down_m() -> float:
        return mavswarm_fleet.truth(quad.sysid)["position_ned_m"][2]

    assert mavswarm_fleet.step_until(lambda: abs(down_m() + 6.0) < 0.3, sim_s=30)
    here = mavswarm_fleet.truth(quad.sysid)["position_ned_m"]
    # Ten more simulated seconds: it holds within 0.5 m.
    mavswarm_fleet.step_until(lambda: False, sim_s=10)
    there = mavswarm_fleet.truth(quad.sysid)["position_ned_m"]
    assert math.dist(here, there) < 0.5


@pytest.mark.mavswarm(fleet=["rover:1", "boat:1"])
def test_ground_vehicles_go_where_they_are_sent(mavswarm_fleet):
    for v in mavswarm_fleet.vehicles:
        lat, lon, _ = mavswarm_fleet.truth(v.sysid)["lat_lon_alt"]
        send(v, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        send(v, MAV.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, lat + 30.0 / M_PER_DEG_LAT, lon, 0)
    start = {v.sysid: mavswarm_fleet.truth(v.sysid)["position_ned_m"][0] for v in mavswarm_fleet.vehicles}

    def arrived() -> bool:
        return all(mavswarm_fleet.truth(s)["position_ned_m"][0] - n0 > 28.0 for s, n0 in start.items())

    assert mavswarm_fleet.step_until(arrived, sim_s=60, slice_s=0.5)


def test_spawn_and_teleport(mavswarm_fleet_factory):
    fleet = mavswarm_fleet_factory(fleet=["quad:1"])
    boat = fleet.spawn("boat", position_ned_m=(20.0, 0.0, 0.0))
    fleet.control.teleport(boat.sysid, (0.0, 50.0, 0.0))
    assert fleet.truth(boat.sysid)["position_ned_m"][1] == pytest.approx(50.0, abs=0.5)
    assert [v.kind for v in fleet.vehicles] == ["multirotor", "boat"]
