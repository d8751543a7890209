"""MAVSDK-Python 4.1.0 against the real binary (PX4 flavour, multirotor):
discovery, health, actions, offboard, params and telemetry.

Each test body runs with `asyncio.run` (no pytest-asyncio). Ports: the OS
picks them; MAVSDK connects with udpout to each vehicle's API port."""

from __future__ import annotations

import asyncio
import math

from mavsdk.asyncio import Autopilot
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import PositionNedYaw, VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode, LandedState
from mavsdk.vehicle import Vehicle

from conftest import mavsdk_url, start_fleet
from mavsdk_util import drone_on, first, mavsdk_gcs, run

HOME_LAT, HOME_LON, HOME_AMSL = 47.397742, 8.545594, 488.0
M_PER_DEG_LAT = 111_320.0


def horiz_m(lat1, lon1, lat2, lon2) -> float:
    dn = (lat2 - lat1) * M_PER_DEG_LAT
    de = (lon2 - lon1) * M_PER_DEG_LAT * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


async def wait_ned(tel, north, east, down, tol=0.5, timeout=25.0, max_speed=None):
    def ok(pv):
        p, v = pv.position, pv.velocity
        d = math.dist((p.north_m, p.east_m, p.down_m), (north, east, down))
        s = math.sqrt(v.north_m_s ** 2 + v.east_m_s ** 2 + v.down_m_s ** 2)
        return d <= tol and (max_speed is None or s < max_speed)

    return await first(tel.subscribe_position_velocity_ned, ok, timeout)


async def takeoff_and_wait(act, tel):
    """Arm and take off with MAVSDK's defaults (CL 22 all NaN: the vehicle
    uses MIS_TAKEOFF_ALT); returns the altitude it settled at."""
    await act.arm()
    await act.takeoff()
    assert await first(tel.subscribe_in_air, lambda a: a, 10) is True, "in_air never became true after takeoff"
    pv = await first(tel.subscribe_position_velocity_ned,
                     lambda pv: pv.position.down_m < -1.0 and abs(pv.velocity.down_m_s) < 0.1, 25)
    assert pv is not None, f"takeoff did not settle above 1 m within 25 s: {await tel.position_velocity_ned()}"
    return -pv.position.down_m


def test_every_vehicle_discovered_on_its_port():
    async def body():
        with start_fleet(["--fleet", "quad:3"]) as fleet:
            ports = [v.api_remote for v in fleet.vehicles]
            # One MAVSDK instance per port: the autopilot found there is that vehicle.
            for v in fleet.vehicles:
                async with drone_on(v.api_remote) as (_, system):
                    assert await system.get_system_id() == v.sysid
                    assert await system.has_autopilot()
                    assert await system.autopilot_type() == Autopilot.PX4
                    assert await system.vehicle_type() == Vehicle.MULTICOPTER
            # One instance with all three ports: three connected systems.
            async with mavsdk_gcs(*[mavsdk_url(p) for p in ports]) as m:
                ids = set()
                for _ in range(100):
                    systems = await m.get_systems()
                    ids = {await s.get_system_id() for s in systems if await s.is_connected() and await s.has_autopilot()}
                    if ids == {1, 2, 3}:
                        break
                    await asyncio.sleep(0.1)
                assert ids == {1, 2, 3}, f"connected autopilots {sorted(ids)}"
    run(body())


def test_health_all_ok_and_armable():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                tel = TelemetryAsync(system)
                h = await first(tel.subscribe_health, lambda h: h.is_armable and h.is_home_position_ok, 10)
                assert h is not None, f"never armable with home: last {await tel.health()}"
                for name in ("is_gyrometer_calibration_ok", "is_accelerometer_calibration_ok",
                             "is_magnetometer_calibration_ok", "is_local_position_ok",
                             "is_global_position_ok", "is_home_position_ok", "is_armable"):
                    assert getattr(h, name), f"health.{name} is False: {h}"
                assert await first(tel.subscribe_health_all_ok, lambda ok: ok, 5) is True
    run(body())


def test_arm_takeoff_goto_hold_land():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel = ActionAsync(system), TelemetryAsync(system)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
                await takeoff_and_wait(act, tel)
                home = await first(tel.subscribe_home, lambda h: not math.isnan(h.latitude_deg), 5)
                assert home is not None, "no home"
                lat, lon, alt = await goto_10m_north(act, tel, home)

                await act.hold()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.HOLD, 5) == FlightMode.HOLD
                held = await tel.position()
                await asyncio.sleep(2)
                now = await tel.position()
                drift = horiz_m(held.latitude_deg, held.longitude_deg, now.latitude_deg, now.longitude_deg)
                assert drift < 0.5, f"drifted {drift:.2f} m in Hold"

                await act.land()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.LAND, 5) == FlightMode.LAND
                await landed_and_disarmed(tel)
                p = await tel.position()
                assert horiz_m(p.latitude_deg, p.longitude_deg, lat, lon) < 1.0, "did not land where it held"
    run(body(), timeout=150)


async def goto_10m_north(act, tel, home):
    lat = home.latitude_deg + 10.0 / M_PER_DEG_LAT
    lon = home.longitude_deg
    alt = home.absolute_altitude_m + 5.0
    await act.goto_location(lat, lon, alt, 0.0)
    p = await first(
        tel.subscribe_position,
        lambda p: horiz_m(p.latitude_deg, p.longitude_deg, lat, lon) < 0.5
        and abs(p.absolute_altitude_m - alt) < 0.5, 25)
    assert p is not None, f"goto: not within 0.5 m of the target in 25 s: {await tel.position()}"
    return lat, lon, alt


async def landed_and_disarmed(tel, timeout=30):
    assert await first(tel.subscribe_landed_state, lambda s: s == LandedState.ON_GROUND, timeout) \
        == LandedState.ON_GROUND, "never ON_GROUND after landing"
    assert await first(tel.subscribe_in_air, lambda a: not a, 5) is False
    assert await first(tel.subscribe_armed, lambda a: not a, 10) is False, "not disarmed after landing"
    p = await tel.position()
    assert abs(p.relative_altitude_m) < 0.2, f"landed at relative altitude {p.relative_altitude_m}"


def test_return_to_launch():
    """RTL at RTL_RETURN_ALT = 6 m from 10 m away: back over home, lands, disarms."""
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel = ActionAsync(system), TelemetryAsync(system)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
                await act.set_return_to_launch_altitude(6.0)
                assert abs(await act.get_return_to_launch_altitude() - 6.0) < 1e-3
                alt = await takeoff_and_wait(act, tel)
                home = await first(tel.subscribe_home, lambda h: not math.isnan(h.latitude_deg), 5)
                assert home is not None, "no home"
                # 10 m away with offboard (goto has its own test), then Hold.
                off = OffboardAsync(system)
                await off.set_position_ned(PositionNedYaw(10.0, 0.0, -alt, 0.0))
                await off.start()
                assert await wait_ned(tel, 10.0, 0.0, -alt, tol=0.5, timeout=20) is not None, "offboard leg failed"
                await off.stop()
                await act.return_to_launch()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.RETURN_TO_LAUNCH, 5) \
                    == FlightMode.RETURN_TO_LAUNCH
                p = await first(tel.subscribe_position, lambda p: p.relative_altitude_m > 5.5, 10)
                assert p is not None, "RTL did not climb to RTL_RETURN_ALT (6 m)"
                p = await first(
                    tel.subscribe_position,
                    lambda p: horiz_m(p.latitude_deg, p.longitude_deg, home.latitude_deg, home.longitude_deg) < 1.0, 30)
                assert p is not None, f"RTL: not back over home within 30 s: {await tel.position()}"
                await landed_and_disarmed(tel, timeout=40)
                p = await tel.position()
                assert horiz_m(p.latitude_deg, p.longitude_deg, home.latitude_deg, home.longitude_deg) < 1.0
    run(body(), timeout=180)


def test_offboard_position_square():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel, off = ActionAsync(system), TelemetryAsync(system), OffboardAsync(system)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
                alt = await takeoff_and_wait(act, tel)
                pv = await tel.position_velocity_ned()
                n0, e0, d = pv.position.north_m, pv.position.east_m, -alt
                await off.set_position_ned(PositionNedYaw(n0, e0, d, 0.0))
                await off.start()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.OFFBOARD, 3) \
                    == FlightMode.OFFBOARD
                for dn, de in ((5, 0), (5, 5), (0, 5), (0, 0)):
                    await off.set_position_ned(PositionNedYaw(n0 + dn, e0 + de, d, 0.0))
                    got = await wait_ned(tel, n0 + dn, e0 + de, d, tol=0.5, timeout=15)
                    assert got is not None, f"corner ({dn}, {de}) not reached within 0.5 m: {await tel.position_velocity_ned()}"
                    assert await off.is_active(), "offboard stopped by itself (MAVSDK watchdog: mode not OFFBOARD?)"
                await off.stop()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.HOLD, 3) == FlightMode.HOLD
                await act.land()
                assert await first(tel.subscribe_landed_state, lambda s: s == LandedState.ON_GROUND, 20) is not None
    run(body(), timeout=150)


def test_offboard_velocity_square():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel, off = ActionAsync(system), TelemetryAsync(system), OffboardAsync(system)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
                await takeoff_and_wait(act, tel)
                start = (await tel.position_velocity_ned()).position
                await off.set_velocity_ned(VelocityNedYaw(0, 0, 0, 0))
                await off.start()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.OFFBOARD, 3) \
                    == FlightMode.OFFBOARD
                speed = 1.5
                for vn, ve in ((speed, 0), (0, speed), (-speed, 0), (0, -speed)):
                    await off.set_velocity_ned(VelocityNedYaw(vn, ve, 0, 0))
                    v = await first(
                        tel.subscribe_velocity_ned,
                        lambda v: math.hypot(v.north_m_s - vn, v.east_m_s - ve) < 0.3 and abs(v.down_m_s) < 0.3, 6)
                    assert v is not None, f"velocity ({vn}, {ve}) not reached within 0.3 m/s: {await tel.velocity_ned()}"
                    await asyncio.sleep(2.0)
                    v = await tel.velocity_ned()
                    assert math.hypot(v.north_m_s - vn, v.east_m_s - ve) < 0.3, f"leg ({vn}, {ve}): velocity {v}"
                await off.set_velocity_ned(VelocityNedYaw(0, 0, 0, 0))
                v = await first(tel.subscribe_velocity_ned,
                                lambda v: math.sqrt(v.north_m_s ** 2 + v.east_m_s ** 2 + v.down_m_s ** 2) < 0.2, 6)
                assert v is not None, "did not stop on a zero velocity setpoint"
                assert await off.is_active()
                end = (await tel.position_velocity_ned()).position
                gap = math.hypot(end.north_m - start.north_m, end.east_m - start.east_m)
                assert gap < 2.0, f"the velocity square did not close: {gap:.2f} m from the start"
                await off.stop()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.HOLD, 3) == FlightMode.HOLD
    run(body(), timeout=150)


def test_param_get_set_int_and_float():
    async def body():
        with start_fleet(["--fleet", "quad:2"]) as fleet:
            v = fleet.vehicles[1]
            async with drone_on(v.api_remote) as (_, system):
                par = ParamAsync(system)
                assert await par.get_param_int("MAV_SYS_ID") == v.sysid
                await par.set_param_int("SYS_FAILURE_EN", 1)
                assert await par.get_param_int("SYS_FAILURE_EN") == 1
                await par.set_param_int("SYS_FAILURE_EN", 0)
                assert await par.get_param_int("SYS_FAILURE_EN") == 0

                alt = await par.get_param_float("MIS_TAKEOFF_ALT")
                assert 0.5 < alt < 50, f"MIS_TAKEOFF_ALT = {alt}"
                await par.set_param_float("MIS_TAKEOFF_ALT", 3.25)
                assert await par.get_param_float("MIS_TAKEOFF_ALT") == 3.25
                rtl = await par.get_param_float("RTL_RETURN_ALT")
                assert rtl > 0, f"RTL_RETURN_ALT = {rtl}"

                allp = await par.get_all_params()
                names = {p.name for p in allp.int_params} | {p.name for p in allp.float_params}
                for n in ("MAV_SYS_ID", "SYS_FAILURE_EN", "MIS_TAKEOFF_ALT", "RTL_RETURN_ALT"):
                    assert n in names, f"{n} missing from get_all_params ({len(names)} params)"
                assert {p.name: p.value for p in allp.float_params}["MIS_TAKEOFF_ALT"] == 3.25

                # The takeoff altitude param drives MAVSDK's takeoff (NaN p7).
                act, tel = ActionAsync(system), TelemetryAsync(system)
                assert await act.get_takeoff_altitude() == 3.25
    run(body())


def test_telemetry_arrives():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                tel = TelemetryAsync(system)
                p = await first(tel.subscribe_position, lambda p: not math.isnan(p.latitude_deg), 5)
                assert p is not None, "no position"
                assert horiz_m(p.latitude_deg, p.longitude_deg, HOME_LAT, HOME_LON) < 1.0, f"position {p}"
                assert abs(p.absolute_altitude_m - HOME_AMSL) < 0.5 and abs(p.relative_altitude_m) < 0.2, f"position {p}"

                e = await first(tel.subscribe_attitude_euler, timeout=5)
                assert e is not None, "no attitude_euler (ATTITUDE)"
                assert abs(e.roll_deg) < 2 and abs(e.pitch_deg) < 2, f"attitude on the ground {e}"
                q = await first(tel.subscribe_attitude_quaternion, timeout=5)
                assert q is not None, "no attitude_quaternion (ATTITUDE_QUATERNION)"
                assert abs(math.sqrt(q.w ** 2 + q.x ** 2 + q.y ** 2 + q.z ** 2) - 1) < 1e-3, f"quaternion {q}"
                # The same attitude both ways: yaw from the quaternion.
                yaw_q = math.degrees(math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y ** 2 + q.z ** 2)))
                assert abs((yaw_q - e.yaw_deg + 180) % 360 - 180) < 2, f"yaw {yaw_q} (quaternion) vs {e.yaw_deg} (euler)"

                assert await first(tel.subscribe_in_air, timeout=5) is False, "in_air missing or True on the ground"
                b = await first(tel.subscribe_battery, timeout=5)
                assert b is not None, "no battery"
                assert 10 < b.voltage_v < 60 and 0 < b.remaining_percent <= 100, f"battery {b.voltage_v} V {b.remaining_percent} %"
                fm = await first(tel.subscribe_flight_mode, lambda m: m != FlightMode.UNKNOWN, 5)
                assert fm is not None, "flight mode stays UNKNOWN (CUSTOM_MODE_ENABLED?)"
                h = await first(tel.subscribe_home, lambda h: not math.isnan(h.latitude_deg), 5)
                assert h is not None, "no home"
                assert horiz_m(h.latitude_deg, h.longitude_deg, HOME_LAT, HOME_LON) < 0.1, f"home {h}"
                assert abs(h.absolute_altitude_m - HOME_AMSL) < 0.1, f"home {h}"
                g = await first(tel.subscribe_gps_info, timeout=5)
                assert g is not None and g.num_satellites > 5, f"gps_info {g}"
                assert await first(tel.subscribe_armed, timeout=5) is False
    run(body())
