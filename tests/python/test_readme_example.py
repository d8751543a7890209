# The README's pytest example ("Testing with pytest"), verbatim: if this file
# changes, the README changes with it (test_examples_scripts.py checks).
import pytest
from pymavlink import mavutil

@pytest.mark.mavswarm(fleet=["quad:2"])
def test_two_quads_take_off(mavswarm_fleet):
    for v in mavswarm_fleet.vehicles:
        link = mavutil.mavlink_connection(v.pymavlink_out)
        link.mav.command_long_send(v.sysid, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        link.mav.command_long_send(v.sysid, 1, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 5.0)
    up = lambda: all(mavswarm_fleet.truth(v.sysid)["position_ned_m"][2] < -4.5 for v in mavswarm_fleet.vehicles)
    assert mavswarm_fleet.step_until(up, sim_s=30)
