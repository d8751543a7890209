"""Injected faults against the real binary.

- MAVSDK 4.x's failure plugin turns motor 1 of a PX4-flavored hexarotor
  off in flight: it holds its altitude within 2 m on five rotors, then
  lands and disarms; the same on a quadrotor ends on the ground (landed or
  crashed) within a land's descent time. With SYS_FAILURE_EN = 0 the
  plugin answers DISABLED, as against PX4.
- pymavlink: MAV_CMD_INJECT_FAILURE answers DENIED while SYS_FAILURE_EN is
  0, UNSUPPORTED for a unit the vehicle lacks, DENIED for a motor it does
  not have, ACCEPTED otherwise; the ArduPilot flavor answers UNSUPPORTED.
- The control endpoint injects and lists faults; a MAVLink signal failure
  cuts the link until it is cleared, and the data-link failsafe lands the
  vehicle meanwhile.
- A scheduled `[[fault]]` in the scenario turns a motor off at its time.

Ports: the OS picks them (conftest.start_fleet).
"""

from __future__ import annotations

import asyncio
import time

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.failure import FailureError, FailureResult, FailureType, FailureUnit
from mavsdk.plugins.telemetry import LandedState
from pymavlink import mavutil

from conftest import start_fleet
from helpers import decode_bytewise_int, encode_bytewise_int
from mavsdk_util import drone_on, first, run
from test_runtime import command, connect, http, wait

MAV = mavutil.mavlink


async def fail_a_motor_in_flight(port: int, hexa: bool) -> None:
    async with drone_on(port) as (_, system):
        act, tel, par = ActionAsync(system), TelemetryAsync(system), ParamAsync(system)
        fail = FailureAsync(system)
        assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
        # Off by default: the plugin reads SYS_FAILURE_EN and refuses.
        try:
            await fail.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 1)
            raise AssertionError("inject succeeded with SYS_FAILURE_EN = 0")
        except FailureError as e:
            assert e.result == FailureResult.DISABLED, e
        await par.set_param_int("SYS_FAILURE_EN", 1)
        # MAVSDK's plugin read the parameter when it was made: a new one
        # sees the new value (as a script that sets SYS_FAILURE_EN first).
        fail = FailureAsync(system)
        await act.set_takeoff_altitude(6.0)
        await act.arm()
        await act.takeoff()
        p = await first(tel.subscribe_position, lambda p: abs(p.relative_altitude_m - 6.0) < 0.3, 30)
        assert p is not None, "no hover at 6 m"
        await asyncio.sleep(1.0)
        await fail.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 1)
        if hexa:
            alts: list[float] = []
            await first(tel.subscribe_position, lambda p: alts.append(p.relative_altitude_m) and False, 6.0)
            lo, hi = min(alts), max(alts)
            assert len(alts) > 20 and 4.0 < lo and hi < 8.0, f"hexa on five rotors left 6 ± 2 m: {lo:.2f} .. {hi:.2f}"
            await act.land()
            assert await first(tel.subscribe_landed_state, lambda s: s == LandedState.ON_GROUND, 30) \
                == LandedState.ON_GROUND, "the hexa did not land"
            assert await first(tel.subscribe_armed, lambda a: not a, 10) is False, "not disarmed"
        else:
            # From 6 m: down in any case well within a land's descent time
            # (6 m at 0.7 m/s, about 9 s).
            low = await first(tel.subscribe_position, lambda p: p.relative_altitude_m < 0.5, 12)
            assert low is not None, f"the quad is still up: {await tel.position()}"


def test_mavsdk_failure_plugin_motor_off_hexa_lands_and_quad_comes_down():
    async def body():
        with start_fleet(["--fleet", "hexa:1", "--fleet", "quad:1"]) as fleet:
            hexa, quad = fleet.vehicles
            assert (hexa.type, quad.type) == ("hexarotor", "quadrotor"), fleet.vehicles
            await asyncio.gather(
                fail_a_motor_in_flight(hexa.api_remote, hexa=True),
                fail_a_motor_in_flight(quad.api_remote, hexa=False),
            )
    run(body(), timeout=150)


def test_inject_failure_result_codes_per_flavor():
    scenario = (
        '[[fleet]]\nparams = "params/quad.toml"\nflavor = "px4"\n'
        '[[fleet]]\nparams = "params/quad.toml"\nflavor = "ardupilot"\n'
    )
    with start_fleet(scenario=scenario) as fleet:
        px4, apm = fleet.vehicles
        conn = connect(px4.api_remote)
        wait(conn, lambda m: m.get_srcSystem() == px4.sysid, 20, "a heartbeat", ["HEARTBEAT"])
        inject = MAV.MAV_CMD_INJECT_FAILURE
        motor, off = MAV.FAILURE_UNIT_SYSTEM_MOTOR, MAV.FAILURE_TYPE_OFF
        assert command(conn, px4.sysid, inject, motor, off, 1) == MAV.MAV_RESULT_DENIED
        # PX4 carries INT32 parameters bytewise in the float.
        conn.mav.param_set_send(px4.sysid, 1, b"SYS_FAILURE_EN", encode_bytewise_int(1), MAV.MAV_PARAM_TYPE_INT32)
        pv = wait(conn, lambda m: m.param_id == "SYS_FAILURE_EN", 10, "PARAM_VALUE", ["PARAM_VALUE"])
        assert decode_bytewise_int(pv.param_value) == 1
        assert command(conn, px4.sysid, inject, MAV.FAILURE_UNIT_SENSOR_OPTICAL_FLOW, off, 0) \
            == MAV.MAV_RESULT_UNSUPPORTED
        assert command(conn, px4.sysid, inject, motor, MAV.FAILURE_TYPE_GARBAGE, 1) == MAV.MAV_RESULT_UNSUPPORTED
        assert command(conn, px4.sysid, inject, motor, off, 9) == MAV.MAV_RESULT_DENIED
        assert command(conn, px4.sysid, inject, motor, off, 2) == MAV.MAV_RESULT_ACCEPTED
        t = wait(conn, lambda m: "failure" in m.text.lower(), 5, "the STATUSTEXT", ["STATUSTEXT"])
        assert "motor 2" in t.text, t.text
        conn.close()
        conn = connect(apm.api_remote)
        wait(conn, lambda m: m.get_srcSystem() == apm.sysid, 20, "a heartbeat", ["HEARTBEAT"])
        assert command(conn, apm.sysid, inject, motor, off, 1) == MAV.MAV_RESULT_UNSUPPORTED
        conn.close()


def test_control_endpoint_faults_and_a_cut_link_trips_the_data_link_failsafe():
    scenario = (
        '[[fleet]]\nparams = "params/quad.toml"\nflavor = "px4"\n'
        'datalink_loss_action = "land"\ndatalink_loss_timeout_s = 3\n'
        '[spawn]\nstart_alt_m = 10\n'
        # A scheduled fault: motor 3 off from t = 1 s to t = 1.5 s.
        '[[fault]]\nt_s = 1.0\nvehicle = 0\nunit = "motor"\ninstance = 3\nduration_s = 0.5\n'
    )
    with start_fleet(["--control-port", "0"], scenario=scenario) as fleet:
        v = fleet.vehicles[0]
        port = fleet.control_port
        conn = connect(v.gcs_remote)
        hb = lambda: conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb()
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 20, "a heartbeat", ["HEARTBEAT"])
        # The scheduled fault came and went.
        texts = []
        deadline = time.monotonic() + 10
        while not any("cleared" in t for t in texts) and time.monotonic() < deadline:
            m = conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
            hb()
            if m is not None:
                texts.append(m.text)
        assert any("motor 3 off" in t for t in texts) and any("cleared: motor 3" in t for t in texts), texts

        status, body = http(port, "POST", f"/vehicles/{v.sysid}/faults", {"unit": "gps", "type": "wrong", "value": 5})
        assert status == 200 and body == [{"unit": "gps", "type": "wrong", "instance": 0, "value": 5.0}], body
        status, body = http(port, "POST", f"/vehicles/{v.sysid}/faults", {"unit": "servo", "type": "stuck"})
        assert status == 400 and "not supported" in body["error"], body
        status, body = http(port, "POST", f"/vehicles/{v.sysid}/faults", {"unit": "motor", "instance": 5})
        assert status == 400 and "instance 5" in body["error"], body
        status, body = http(port, "POST", f"/vehicles/{v.sysid}/faults", {"unit": "wheel"})
        assert status == 400 and "unit" in body["error"], body
        status, body = http(port, "POST", f"/vehicles/{v.sysid}/faults", {"unit": "gps", "type": "ok"})
        assert status == 200 and body == [], body

        # Cut the link: nothing arrives, GCS heartbeats are lost, and the
        # data-link failsafe lands the vehicle (seen once the cut clears).
        status, body = http(port, "POST", f"/vehicles/{v.sysid}/faults", {"unit": "mavlink_signal"})
        assert status == 200 and body[0]["unit"] == "mavlink_signal", body
        time.sleep(0.3)
        while conn.recv_match(blocking=False) is not None:
            pass
        quiet_until = time.monotonic() + 4.0
        while time.monotonic() < quiet_until:
            hb()
            m = conn.recv_match(blocking=True, timeout=0.5)
            assert m is None or m.get_srcSystem() != v.sysid, f"heard {m} through a cut link"
        status, body = http(port, "GET", "/vehicles")
        assert body[0]["gcs_link"]["rx_cut"] > 0 and body[0]["faults"][0]["unit"] == "mavlink_signal", body
        status, body = http(port, "POST", f"/vehicles/{v.sysid}/faults", {"unit": "mavlink_signal", "type": "ok"})
        assert status == 200 and body == [], body
        hb()
        land = (4 << 16) | (6 << 24)  # PX4 AUTO.LAND
        wait(conn, lambda m: m.get_srcSystem() == v.sysid and m.custom_mode == land, 10, "AUTO.LAND", ["HEARTBEAT"])
        conn.close()


def test_gps_off_in_a_px4_hover_shows_no_fix_and_lands():
    scenario = '[spawn]\nstart_alt_m = 5\n[[fleet]]\nparams = "params/quad.toml"\nflavor = "px4"\n'
    with start_fleet(["--speed", "2"], scenario=scenario) as fleet:
        v = fleet.vehicles[0]
        conn = connect(v.api_remote)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid, 20, "a heartbeat", ["HEARTBEAT"])
        fix = wait(conn, lambda m: True, 5, "GPS_RAW_INT", ["GPS_RAW_INT"])
        assert fix.fix_type == MAV.GPS_FIX_TYPE_3D_FIX and fix.satellites_visible > 0
        conn.mav.param_set_send(v.sysid, 1, b"SYS_FAILURE_EN", encode_bytewise_int(1), MAV.MAV_PARAM_TYPE_INT32)
        wait(conn, lambda m: m.param_id == "SYS_FAILURE_EN", 10, "PARAM_VALUE", ["PARAM_VALUE"])
        inject = MAV.MAV_CMD_INJECT_FAILURE
        assert command(conn, v.sysid, inject, MAV.FAILURE_UNIT_SENSOR_GPS, MAV.FAILURE_TYPE_OFF, 0) \
            == MAV.MAV_RESULT_ACCEPTED
        nofix = wait(conn, lambda m: m.fix_type <= MAV.GPS_FIX_TYPE_NO_FIX, 10, "GPS_RAW_INT without a fix",
                     ["GPS_RAW_INT"])
        assert nofix.satellites_visible == 0
        land = (4 << 16) | (6 << 24)  # PX4 AUTO.LAND (its Descend shows so)
        wait(conn, lambda m: m.get_srcSystem() == v.sysid and m.custom_mode == land, 15, "AUTO.LAND", ["HEARTBEAT"])
        wait(conn, lambda m: m.landed_state == MAV.MAV_LANDED_STATE_ON_GROUND, 30, "on the ground",
             ["EXTENDED_SYS_STATE"])
        conn.close()
