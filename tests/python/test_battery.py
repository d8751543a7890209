"""The battery against the real binary at --speed 5, pymavlink on the GCS
link and the control endpoint:

A PX4 quad starts at 30 % (`battery_soc = 0.3`). BATTERY_STATUS shows
remaining ≈ 30 % and four cells at the resting voltage. With BAT_LOW_THR
0.40, BAT_CRIT_THR 0.35 and COM_LOW_BAT_ACT 3 set by PARAM_SET (PX4 only
warns at the low level and returns at the critical one), it takes off and
switches to Return (HEARTBEAT custom mode AUTO.RTL); in flight the voltage is below the resting one.
PUT /vehicles/1/battery sets the state of charge, refuses 1.5 naming
`soc`, and GET /vehicles shows the battery.

No timing assertions: every wait is for a condition with a wall timeout.
Ports: the OS picks them (conftest.start_fleet).
"""

from __future__ import annotations

import json
import urllib.error
import urllib.request

from pymavlink import mavutil

from conftest import start_fleet
from helpers import Gcs, encode_bytewise_int, px4_mode

MAV = mavutil.mavlink
PX4_RTL = (4, 5)  # AUTO.RTL

SCENARIO = """
[[fleet]]
params = "quad"
flavor = "px4"
battery_soc = 0.3
"""


def http(port: int, method: str, path: str, body: dict | None = None) -> tuple[int, object]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(
        f"http://127.0.0.1:{port}{path}", data=data, method=method,
        headers={"content-type": "application/json"},
    )
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def param_set(gcs: Gcs, sysid: int, name: str, value: float, ptype: int) -> float:
    wire = encode_bytewise_int(int(value)) if ptype == MAV.MAV_PARAM_TYPE_INT32 else value
    gcs.m.mav.param_set_send(sysid, 1, name.encode(), wire, ptype)
    echo = gcs.wait("PARAM_VALUE", cond=lambda p: p.param_id == name, sysid=sysid, timeout=5)
    assert echo is not None, f"no PARAM_VALUE echo for {name}"
    return echo.param_value


def test_low_battery_returns_and_the_voltage_sags_in_flight():
    args = ["--speed", "5", "--control-port", "0"]
    with start_fleet(args, scenario=SCENARIO) as fleet:
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            assert gcs.heartbeat(v.sysid, timeout=20) is not None
            rest = gcs.wait("BATTERY_STATUS", sysid=v.sysid, timeout=10)
            assert rest is not None, "no BATTERY_STATUS"
            assert abs(rest.battery_remaining - 30) <= 1, rest
            cells = [c for c in rest.voltages if c != 65535]
            assert len(cells) == 4, rest.voltages
            # 30 %: about 3.77 V a cell at rest.
            assert 3700 < cells[0] < 3850, cells
            sys_status = gcs.wait("SYS_STATUS", sysid=v.sysid, timeout=10)
            assert abs(sys_status.battery_remaining - 30) <= 1
            assert abs(sys_status.voltage_battery - 4 * cells[0]) <= 8

            assert abs(param_set(gcs, v.sysid, "BAT_LOW_THR", 0.40, MAV.MAV_PARAM_TYPE_REAL32) - 0.40) < 1e-6
            assert abs(param_set(gcs, v.sysid, "BAT_CRIT_THR", 0.35, MAV.MAV_PARAM_TYPE_REAL32) - 0.35) < 1e-6
            param_set(gcs, v.sysid, "COM_LOW_BAT_ACT", 3, MAV.MAV_PARAM_TYPE_INT32)

            assert gcs.arm(v.sysid) == MAV.MAV_RESULT_ACCEPTED
            assert gcs.takeoff(v.sysid, 10.0) == MAV.MAV_RESULT_ACCEPTED
            hb = gcs.heartbeat(v.sysid, timeout=30, cond=lambda h: px4_mode(h.custom_mode) == PX4_RTL)
            assert hb is not None, "no switch to Return"
            load = gcs.wait("BATTERY_STATUS", sysid=v.sysid, timeout=10, cond=lambda b: b.current_battery > 1000)
            assert load is not None, "no BATTERY_STATUS under load"
            load_cell = load.voltages[0]
            # I·R sag: over 10 A through 30 mΩ, on four cells.
            assert load_cell < cells[0] - 50, (load_cell, cells[0])
            assert load.charge_state == MAV.MAV_BATTERY_CHARGE_STATE_CRITICAL
            assert load.current_consumed >= 0 and load.time_remaining > 0

        code, state = http(fleet.control_port, "PUT", f"/vehicles/{v.sysid}/battery", {"soc": 0.9})
        assert code == 200, state
        assert abs(state["battery"]["soc"] - 0.9) < 1e-9 and state["battery"]["level"] == "ok"
        code, err = http(fleet.control_port, "PUT", f"/vehicles/{v.sysid}/battery", {"soc": 1.5})
        assert code == 400 and "soc" in err["error"], err
        code, vehicles = http(fleet.control_port, "GET", "/vehicles")
        assert code == 200 and 0.85 < vehicles[0]["battery"]["soc"] <= 0.9, vehicles
