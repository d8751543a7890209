"""The ArduPilot flavour's default tuning (issue 23), read back over
MAVLink with pymavlink: an ArduPilot-flavoured quad from a scenario, and
one spawned over HTTP, report ArduCopter's position-controller parameters
(WPNAV_SPEED, WPNAV_ACCEL, PSC_POSXY_P, PSC_VELXY_P/I/D) and LAND_SPEED at
the flavour's tuned values, the airframe parameters under their own names
agree, a params file's own value wins, PARAM_SET under the ArduPilot name
changes the gain the vehicle flies with, and a PX4 quad keeps the
airframe's values.

Fleets on OS-picked ports (the plugin's free range).
"""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from helpers import Gcs

MAV = mavutil.mavlink
REAL32 = MAV.MAV_PARAM_TYPE_REAL32

# ArduCopter name → (value in its units, the airframe parameter, m or m/s).
TUNED = {
    "WPNAV_SPEED": (600.0, "MC_SPD_XY_MAX", 6.0),
    "WPNAV_ACCEL": (350.0, "MC_ACC_XY_MAX", 3.5),
    "PSC_POSXY_P": (0.8, "MC_POS_P", 0.8),
    "PSC_VELXY_P": (3.0, "MC_VXY_P", 3.0),
    "PSC_VELXY_I": (1.0, "MC_VXY_I", 1.0),
    "PSC_VELXY_D": (0.5, "MC_VXY_D", 0.5),
}


def read(g: Gcs, sysid: int, name: str):
    """PARAM_REQUEST_READ by name; the PARAM_VALUE that answers it."""
    for _ in range(3):
        with g.lock:
            g.m.mav.param_request_read_send(sysid, 1, name.encode(), -1)
        msg = g.wait("PARAM_VALUE", sysid=sysid, timeout=3, cond=lambda m: m.param_id == name)
        if msg is not None:
            return msg
    raise AssertionError(f"no PARAM_VALUE for {name}")


def set_param(g: Gcs, sysid: int, name: str, value: float):
    with g.lock:
        g.m.mav.param_set_send(sysid, 1, name.encode(), value, REAL32)
    msg = g.wait("PARAM_VALUE", sysid=sysid, timeout=3, cond=lambda m: m.param_id == name)
    assert msg is not None, f"no echo of {name}"
    return msg


def gcs_of(v) -> Gcs:
    g = Gcs(v.pymavlink_in)
    assert g.heartbeat(v.sysid, timeout=10) is not None, "no HEARTBEAT"
    return g


def assert_tuned(g: Gcs, sysid: int) -> None:
    for name, (want, own, own_want) in TUNED.items():
        msg = read(g, sysid, name)
        assert msg.param_type == REAL32, msg
        assert abs(msg.param_value - want) <= 1e-4 * want, f"{name}: {msg.param_value}, want {want}"
        mine = read(g, sysid, own)
        assert abs(mine.param_value - own_want) <= 1e-4 * own_want, f"{own}: {mine.param_value}"
    # LAND_SPEED is the flavour's already (50 cm/s).
    land = read(g, sysid, "LAND_SPEED")
    assert abs(land.param_value - 50.0) < 1e-3, land


def test_an_ardupilot_quad_reads_back_the_tuned_position_controller(mavswarm_fleet_factory, tmp_path):
    # A params file that sets pos_p itself (everything else left to the
    # flavour): its value wins.
    from conftest import ROOT

    quad = (ROOT / "params" / "quad.toml").read_text()
    lines = [l for l in quad.splitlines() if not l.startswith(("pos_p ", "vel_xy_p ", "vel_xy_i ", "vel_xy_d ",
                                                                 "speed_xy_max_mps ", "accel_xy_max_mps2 "))]
    mine = "\n".join(lines).replace("[control]\n", "[control]\npos_p = 0.9\n") + "\n"
    (tmp_path / "mine.toml").write_text(mine)
    scenario = tmp_path / "tuning.toml"
    scenario.write_text(
        '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n\n'
        '[[fleet]]\nparams = "mine.toml"\nflavor = "ardupilot"\n\n'
        '[[fleet]]\nparams = "quad"\n')
    f = mavswarm_fleet_factory(scenario, control=True)
    ap, own, px4 = f.vehicles[0], f.vehicles[1], f.vehicles[2]
    with gcs_of(ap) as g:
        assert_tuned(g, ap.sysid)
        # PARAM_SET under the ArduPilot name changes the airframe's gain.
        echo = set_param(g, ap.sysid, "WPNAV_SPEED", 450.0)
        assert abs(echo.param_value - 450.0) < 1e-3, echo
        assert abs(read(g, ap.sysid, "MC_SPD_XY_MAX").param_value - 4.5) < 1e-4
        # Out of the airframe's range (MC_SPD_XY_MAX > 0): refused, the
        # value in force echoed.
        echo = set_param(g, ap.sysid, "PSC_POSXY_P", -1.0)
        assert abs(echo.param_value - 0.8) < 1e-4, echo
    with gcs_of(own) as g:
        assert abs(read(g, own.sysid, "PSC_POSXY_P").param_value - 0.9) < 1e-4, "the file's pos_p wins"
        assert abs(read(g, own.sysid, "PSC_VELXY_P").param_value - 3.0) < 1e-4, "the rest is the flavour's"
    with gcs_of(px4) as g:
        # PX4 keeps the airframe's values (params/quad.toml) and has no
        # ArduPilot names.
        assert abs(read(g, px4.sysid, "MC_POS_P").param_value - 0.95) < 1e-4
        assert abs(read(g, px4.sysid, "MC_SPD_XY_MAX").param_value - 5.0) < 1e-4
        with g.lock:
            g.m.mav.param_request_read_send(px4.sysid, 1, b"WPNAV_SPEED", -1)
        assert g.wait("PARAM_VALUE", sysid=px4.sysid, timeout=2,
                      cond=lambda m: m.param_id == "WPNAV_SPEED") is None

    # A quad spawned over HTTP with the ArduPilot flavour gets the tuning too.
    sp = f.spawn("quad", (0.0, 10.0, 0.0), flavor="ardupilot")
    with gcs_of(sp) as g:
        assert_tuned(g, sp.sysid)
