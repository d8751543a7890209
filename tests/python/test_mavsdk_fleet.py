"""MAVSDK-Python 4.1.0 (and pymavlink 2.4.50 for modes) against the real
binary with a heterogeneous fleet: quads, the Aerosonde plane, a rover and a
boat, each its own system on its own API port.

1. discovery, identity, health and telemetry of every kind in one MAVSDK
   instance (one udpin connection per vehicle);
2. a plane mission (takeoff item + three waypoints 300+ m apart) flown to
   completion under the PX4 flavor;
3. a rover `goto_location` (DO_REPOSITION) 50 m away, then `hold()`;
4. pymavlink `mode_mapping()` / `set_mode()` for every kind under both
   flavors, checked against the next HEARTBEAT.

Requirements: shared/mavlink-client-requirements.md §2, §3, §5-§7, App. A.
Ports: the OS picks them (conftest.start_fleet).
Every wait is bounded; no timing assertions."""

from __future__ import annotations

import asyncio
import math
import time

from mavsdk.asyncio import Autopilot
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.mission import MissionItem, MissionPlan
from mavsdk.plugins.telemetry import FlightMode
from mavsdk.vehicle import Vehicle

import pytest

from conftest import start_fleet
from helpers import GCS_COMPID, GCS_SYSID, mavlink, mavutil
from mavsdk_util import first, mavsdk_gcs, run

HOME_LAT, HOME_LON, HOME_AMSL = 47.397742, 8.545594, 488.0
M_PER_DEG_LAT = 111_320.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(HOME_LAT))

# MAV_TYPE names printed by the binary → MAVSDK vehicle_type. MAVSDK 4.1.0's
# Vehicle enum has no boat: SURFACE_BOAT (11) shows as GENERIC (observed);
# test 4 checks the HEARTBEAT type itself.
EXPECTED_VEHICLE = {
    "quadrotor": Vehicle.MULTICOPTER,
    "fixed_wing": Vehicle.FIXED_WING,
    "ground_rover": Vehicle.ROVER,
    "surface_boat": Vehicle.GENERIC,
}


def horiz_m(lat1, lon1, lat2, lon2) -> float:
    dn = (lat2 - lat1) * M_PER_DEG_LAT
    de = (lon2 - lon1) * M_PER_DEG_LAT * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


def offset(lat, lon, north_m, east_m):
    return lat + north_m / M_PER_DEG_LAT, lon + east_m / (M_PER_DEG_LAT * math.cos(math.radians(lat)))


async def connected_systems(m, want: set[int], timeout: float = 15.0) -> dict:
    """{sysid: System} for every connected autopilot, once `want` are all there."""
    deadline = time.monotonic() + timeout
    found = {}
    while time.monotonic() < deadline:
        found = {}
        for s in await m.get_systems():
            if await s.is_connected() and await s.has_autopilot():
                found[await s.get_system_id()] = s
        if want <= set(found):
            return found
        await asyncio.sleep(0.2)
    return found


# ---- 1. heterogeneous fleet ---------------------------------------------

FLEET_ARGS = ["--fleet", "quad:2", "--fleet", "plane:1", "--fleet", "rover:1", "--fleet", "boat:1"]


def test_heterogeneous_fleet_discovery_health_and_telemetry():
    async def body():
        with start_fleet(FLEET_ARGS) as fleet:
            vs = fleet.vehicles
            assert [v.type for v in vs] == ["quadrotor", "quadrotor", "fixed_wing", "ground_rover", "surface_boat"], \
                fleet.output
            assert len({v.sysid for v in vs}) == 5 and len({v.api_remote for v in vs}) == 5
            for i, v in enumerate(vs):
                want = vs[0].api_remote + i  # api_remote_port + i
                assert v.api_remote == want, f"vehicle {i}: api remote {v.api_remote}, expected {want}"
            # Each API port carries its own vehicle only.
            wrong = own_port_only(vs)
            assert not wrong, "\n".join(wrong)
            async with mavsdk_gcs(*[v.mavsdk for v in vs]) as m:
                systems = await connected_systems(m, {v.sysid for v in vs})
                assert set(systems) == {v.sysid for v in vs}, f"connected autopilots {sorted(systems)}"
                problems = []
                for v in vs:
                    problems += await check_vehicle(v, systems[v.sysid])
                assert not problems, "\n".join(problems)
    run(body(), timeout=150)


def own_port_only(vs, seconds: float = 2.5) -> list[str]:
    """Listens on every API remote port at once; each must receive
    heartbeats from its vehicle (compid 1) and from no other system."""
    conns = [mavutil.mavlink_connection(f"udpin:127.0.0.1:{v.api_remote}", source_system=GCS_SYSID,
                                        source_component=GCS_COMPID, autoreconnect=False) for v in vs]
    seen = [dict() for _ in vs]
    try:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            for c, s in zip(conns, seen):
                while (msg := c.recv_match(blocking=False)) is not None:
                    if msg.get_type() == "HEARTBEAT":
                        key = (msg.get_srcSystem(), msg.get_srcComponent())
                        s[key] = s.get(key, 0) + 1
            time.sleep(0.02)
    finally:
        for c in conns:
            c.close()
    out = []
    for v, s in zip(vs, seen):
        if (v.sysid, 1) not in s:
            out.append(f"port {v.api_remote}: no HEARTBEAT from ({v.sysid}, 1) in {seconds} s: {s}")
        others = {k for k in s if k[0] != v.sysid}
        if others:
            out.append(f"port {v.api_remote} (sysid {v.sysid}): heartbeats from other systems {sorted(others)}")
    return out


async def check_vehicle(v, system) -> list[str]:
    """Identity, health and telemetry of one vehicle; returns the failures."""
    out = []
    tag = f"sysid {v.sysid} ({v.type})"

    def check(cond, what):
        if not cond:
            out.append(f"{tag}: {what}")

    check(await system.has_autopilot(), "has_autopilot() is False")
    check(await system.autopilot_type() == Autopilot.PX4, f"autopilot_type {await system.autopilot_type()!r}, expected PX4")
    vt = await system.vehicle_type()
    check(vt == EXPECTED_VEHICLE.get(v.type), f"vehicle_type {vt!r}, expected {EXPECTED_VEHICLE.get(v.type)!r}")

    tel = TelemetryAsync(system)
    h = await first(tel.subscribe_health, lambda h: h.is_armable, 10)
    check(h is not None, f"never armable: last health {await tel.health()}")
    if v.type == "quadrotor":
        h = await first(tel.subscribe_health, lambda h: h.is_home_position_ok and h.is_armable, 10)
        if h is None:
            out.append(f"{tag}: no health with home ok and armable")
        else:
            for name in ("is_gyrometer_calibration_ok", "is_accelerometer_calibration_ok",
                         "is_magnetometer_calibration_ok", "is_local_position_ok",
                         "is_global_position_ok", "is_home_position_ok", "is_armable"):
                check(getattr(h, name), f"health.{name} is False: {h}")
        check(await first(tel.subscribe_health_all_ok, lambda ok: ok, 5) is True, "health_all_ok never True")

    p = await first(tel.subscribe_position, lambda p: not math.isnan(p.latitude_deg), 5)
    if p is None:
        out.append(f"{tag}: no position")
    else:
        # Spawned in a line towards east, 5 m apart.
        d = horiz_m(p.latitude_deg, p.longitude_deg, HOME_LAT, HOME_LON)
        check(d < 5 * 5 + 15, f"position {d:.1f} m from the fleet home: {p}")
        check(abs(p.absolute_altitude_m - HOME_AMSL) < 1.0, f"absolute altitude {p.absolute_altitude_m}")
        check(abs(p.relative_altitude_m) < 0.5, f"relative altitude {p.relative_altitude_m} on the ground")
    e = await first(tel.subscribe_attitude_euler, timeout=5)
    check(e is not None, "no attitude_euler (ATTITUDE)")
    q = await first(tel.subscribe_attitude_quaternion, timeout=5)
    if q is None:
        out.append(f"{tag}: no attitude_quaternion (ATTITUDE_QUATERNION)")
    else:
        check(abs(math.sqrt(q.w ** 2 + q.x ** 2 + q.y ** 2 + q.z ** 2) - 1) < 1e-3, f"quaternion not unit {q}")
        if e is not None:
            yaw_q = math.degrees(math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y ** 2 + q.z ** 2)))
            check(abs((yaw_q - e.yaw_deg + 180) % 360 - 180) < 3, f"yaw {yaw_q:.1f} (quaternion) vs {e.yaw_deg:.1f} (euler)")
    in_air = await first(tel.subscribe_in_air, timeout=5)
    check(in_air is False, f"in_air {in_air} (missing or True on the ground)")
    b = await first(tel.subscribe_battery, timeout=5)
    if b is None:
        out.append(f"{tag}: no battery")
    else:
        check(b.voltage_v > 0 and 0 < b.remaining_percent <= 100, f"battery {b.voltage_v} V {b.remaining_percent} %")
    fm = await first(tel.subscribe_flight_mode, lambda m: m != FlightMode.UNKNOWN, 5)
    check(fm is not None, "flight_mode stays UNKNOWN")
    home = await first(tel.subscribe_home, lambda h: not math.isnan(h.latitude_deg), 6)
    if home is None:
        out.append(f"{tag}: no home")
    elif p is not None:
        check(horiz_m(home.latitude_deg, home.longitude_deg, p.latitude_deg, p.longitude_deg) < 1.0,
              f"home {home} is not where the vehicle sits {p}")

    # Armable means it arms: arm, see it in the heartbeat, disarm.
    act = ActionAsync(system)
    try:
        await act.arm()
        check(await first(tel.subscribe_armed, lambda a: a, 5) is True, "arm() returned but armed never True")
        await act.disarm()
        check(await first(tel.subscribe_armed, lambda a: not a, 5) is False, "disarm() returned but still armed")
    except Exception as exc:  # ActionError: report with the others
        out.append(f"{tag}: arm/disarm failed: {exc!r}")
    return out


# ---- 2. plane mission -----------------------------------------------------

PLANE_ALT_M = 60.0
# (north, east) m from the plane's spawn. The first item is the takeoff:
# on the ground a plane needs a takeoff to fly a mission (PX4 and this
# vehicle). The plane rolls north (spawn heading) and climbs on the runway
# line; the waypoints are 400-700 m apart, flown at 25 m/s.
PLANE_POINTS = [(300.0, 0.0), (700.0, 0.0), (700.0, 500.0), (150.0, 500.0)]


def test_plane_mission_flies_to_completion():
    async def body():
        # At --speed 3: the mission is judged in simulated time (progress,
        # position), and every wait below is an upper bound.
        with start_fleet(["--fleet", "plane:1", "--speed", "3"]) as fleet:
            v = fleet.vehicles[0]
            assert v.type == "fixed_wing"
            async with mavsdk_gcs(v.mavsdk) as m:
                drone = await m.first_autopilot(timeout_s=10)
                assert drone is not None, "no autopilot discovered"
                assert await drone.vehicle_type() == Vehicle.FIXED_WING
                mission, act, tel = MissionAsync(drone), ActionAsync(drone), TelemetryAsync(drone)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None, "never armable"
                start = await first(tel.subscribe_position, lambda p: not math.isnan(p.latitude_deg), 5)
                assert start is not None, "no position"
                lat0, lon0 = start.latitude_deg, start.longitude_deg
                items = []
                for k, (n, e) in enumerate(PLANE_POINTS):
                    lat, lon = offset(lat0, lon0, n, e)
                    items.append(MissionItem(
                        latitude_deg=lat, longitude_deg=lon, relative_altitude_m=PLANE_ALT_M,
                        is_fly_through=True,
                        vehicle_action=MissionItem.VehicleAction.TAKEOFF if k == 0 else MissionItem.VehicleAction.NONE,
                    ))
                await mission.upload_mission(MissionPlan(items))
                down = await mission.download_mission()
                assert len(down.mission_items) == len(items), down
                await act.arm()
                await mission.start_mission()
                assert await first(tel.subscribe_flight_mode, lambda f: f == FlightMode.MISSION, 5) \
                    == FlightMode.MISSION, "mode MISSION not shown after start_mission"
                in_air = await first(tel.subscribe_in_air, lambda a: a, 30)
                assert in_air is True, (
                    f"plane never airborne within 30 s of start_mission: position {await tel.position()}, "
                    f"velocity {await tel.velocity_ned()}, mode {await tel.flight_mode()}, "
                    f"progress {await mission.mission_progress()}")

                seen = []
                finished = False

                async def follow():
                    nonlocal finished
                    async for p in mission.subscribe_mission_progress():
                        if not seen or seen[-1] != (p.current, p.total):
                            seen.append((p.current, p.total))
                        if await mission.is_mission_finished():
                            finished = True
                            return

                try:
                    await asyncio.wait_for(follow(), 110)
                except asyncio.TimeoutError:
                    pass
                pos = await tel.position()
                assert finished, (f"mission not finished within 110 s: progress {seen}, position "
                                  f"{pos}, mode {await tel.flight_mode()}")
                print("plane mission progress:", seen)
                assert all(t == len(items) for _, t in seen), seen
                currents = [c for c, _ in seen]
                assert currents == sorted(currents), f"progress went backwards: {seen}"
                assert seen[-1][0] >= len(items) - 1, f"progress never reached the last item: {seen}"
                # Where the last waypoint is: the plane orbits it (100 m loiter
                # radius) in Hold once done.
                lat, lon = offset(lat0, lon0, *PLANE_POINTS[-1])
                d = horiz_m(pos.latitude_deg, pos.longitude_deg, lat, lon)
                assert d < 150, f"finished {d:.0f} m from the last waypoint"
                assert abs(pos.relative_altitude_m - PLANE_ALT_M) < 15, f"relative altitude {pos.relative_altitude_m}"
                assert await first(tel.subscribe_flight_mode, lambda f: f == FlightMode.HOLD, 5) == FlightMode.HOLD, \
                    "PX4 flavor: not in Hold after the mission"
    run(body(), timeout=200)


# ---- 3. rover goto --------------------------------------------------------

def test_rover_goto_location_and_hold():
    async def body():
        with start_fleet(["--fleet", "rover:1"]) as fleet:
            v = fleet.vehicles[0]
            async with mavsdk_gcs(v.mavsdk) as m:
                drone = await m.first_autopilot(timeout_s=10)
                assert drone is not None, "no autopilot discovered"
                assert await drone.vehicle_type() == Vehicle.ROVER
                act, tel = ActionAsync(drone), TelemetryAsync(drone)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None, "never armable"
                p0 = await first(tel.subscribe_position, lambda p: not math.isnan(p.latitude_deg), 5)
                assert p0 is not None, "no position"
                await act.arm()
                assert await first(tel.subscribe_armed, lambda a: a, 5) is True, "not armed"
                lat, lon = offset(p0.latitude_deg, p0.longitude_deg, 40.0, 30.0)  # 50 m away
                await act.goto_location(lat, lon, p0.absolute_altitude_m, float("nan"))
                # Arrived: within 2 m and (nearly) stopped.
                arrived = None
                deadline = time.monotonic() + 60
                while time.monotonic() < deadline:
                    p = await first(tel.subscribe_position, timeout=2)
                    vel = await tel.velocity_ned()
                    if p is not None and horiz_m(p.latitude_deg, p.longitude_deg, lat, lon) < 2.0 \
                            and math.hypot(vel.north_m_s, vel.east_m_s) < 0.3:
                        arrived = p
                        break
                pos = await tel.position()
                assert arrived is not None, (
                    f"goto: not stopped within 2 m of the target in 60 s: "
                    f"{horiz_m(pos.latitude_deg, pos.longitude_deg, lat, lon):.2f} m away, "
                    f"mode {await tel.flight_mode()}, velocity {await tel.velocity_ned()}")
                assert abs(arrived.relative_altitude_m) < 0.5, f"rover altitude {arrived.relative_altitude_m}"

                await act.hold()
                assert await first(tel.subscribe_flight_mode, lambda f: f == FlightMode.HOLD, 5) == FlightMode.HOLD, \
                    f"hold(): mode {await tel.flight_mode()}"
                held = await tel.position()
                await asyncio.sleep(2.0)
                now = await tel.position()
                drift = horiz_m(held.latitude_deg, held.longitude_deg, now.latitude_deg, now.longitude_deg)
                assert drift < 0.5, f"moved {drift:.2f} m in Hold"
                assert horiz_m(now.latitude_deg, now.longitude_deg, lat, lon) < 2.0
                assert await first(tel.subscribe_armed, timeout=3) is True, "disarmed in Hold"
    run(body(), timeout=120)


# ---- 4. pymavlink modes ---------------------------------------------------

KINDS = ("quad", "plane", "rover", "boat")
# Modes each kind must accept on the ground, disarmed, and then show in its
# HEARTBEAT; and modes it may refuse (DENIED / TEMPORARILY_REJECTED) but, if
# it accepts them, must show. This vehicle refuses RTL for a landed aircraft
# (agent.rs `enter`) and MANUAL / STABILIZE-like modes (no RC).
PX4_MODES = {
    "quad": (["POSCTL", "LOITER", "OFFBOARD"], ["RTL"]),
    "plane": (["POSCTL", "LOITER", "OFFBOARD"], ["RTL"]),
    "rover": (["POSCTL", "LOITER", "RTL", "OFFBOARD"], []),
    "boat": (["POSCTL", "LOITER", "RTL", "OFFBOARD"], []),
}
# The optional ArduPilot modes also include ones the vehicle folds into
# another (POSHOLD, CIRCLE, SMART_RTL): refusing them is fine, accepting one
# and reporting a different mode in the HEARTBEAT is not.
APM_MODES = {
    "quad": (["GUIDED", "LOITER", "BRAKE", "ALT_HOLD"], ["RTL", "POSHOLD"]),
    "plane": (["LOITER", "GUIDED", "CRUISE"], ["RTL", "FBWA", "CIRCLE"]),
    "rover": (["HOLD", "GUIDED", "RTL", "LOITER"], ["MANUAL", "SMART_RTL"]),
    "boat": (["HOLD", "GUIDED", "RTL", "LOITER"], ["MANUAL", "SMART_RTL"]),
}
MAV_TYPE_OF = {
    "quad": mavlink.MAV_TYPE_QUADROTOR,
    "plane": mavlink.MAV_TYPE_FIXED_WING,
    "rover": mavlink.MAV_TYPE_GROUND_ROVER,
    "boat": mavlink.MAV_TYPE_SURFACE_BOAT,
}


def mode_scenario(flavor: str) -> str:
    return "".join(f'[[fleet]]\nparams = "{k}"\nflavor = "{flavor}"\n\n' for k in KINDS)


def wait_hb(conn, sysid, cond, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=min(0.5, deadline - time.monotonic()))
        if msg is None or msg.get_srcSystem() != sysid or msg.get_srcComponent() != 1:
            continue
        if cond(msg):
            return msg
    return None


def wait_ack(conn, sysid, cmd, timeout=3.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=min(0.5, deadline - time.monotonic()))
        if msg is not None and msg.get_srcSystem() == sysid and msg.command == cmd:
            return msg
    return None


def stream_setpoint(conn, sysid):
    """One SET_POSITION_TARGET_LOCAL_NED at the vehicle's position (so
    PX4 OFFBOARD has a setpoint, §6.3)."""
    lp = conn.messages.get("LOCAL_POSITION_NED")
    x, y, z = (lp.x, lp.y, lp.z) if lp is not None else (0.0, 0.0, 0.0)
    conn.mav.set_position_target_local_ned_send(
        0, sysid, 1, mavlink.MAV_FRAME_LOCAL_NED, 0x09F8, x, y, z, 0, 0, 0, 0, 0, 0, 0, 0)


def check_modes(v, kind: str, flavor: str, modes: list[str], optional: list[str]) -> tuple[list[str], list[str]]:
    """(failures, refused optional modes)."""
    out, refused = [], []
    tag = f"{flavor} {kind} (sysid {v.sysid})"
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{v.api_remote}", source_system=GCS_SYSID,
                                      source_component=GCS_COMPID, autoreconnect=False)
    try:
        hb = conn.wait_heartbeat(timeout=5)
        if hb is None:
            return [f"{tag}: no heartbeat"], refused
        hb = wait_hb(conn, v.sysid, lambda m: True)
        want_ap = mavlink.MAV_AUTOPILOT_PX4 if flavor == "px4" else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        if hb.autopilot != want_ap or hb.type != MAV_TYPE_OF[kind]:
            out.append(f"{tag}: HEARTBEAT autopilot {hb.autopilot} type {hb.type}, expected {want_ap} {MAV_TYPE_OF[kind]}")
        assert conn.target_system == v.sysid
        mapping = conn.mode_mapping()
        if not mapping:
            return out + [f"{tag}: mode_mapping() is {mapping!r}"], refused
        for mode in modes + optional:
            if mode not in mapping:
                out.append(f"{tag}: {mode} not in mode_mapping() {sorted(mapping)}")
                continue
            conn.recv_match(blocking=False)
            if mode == "OFFBOARD":
                for _ in range(10):
                    stream_setpoint(conn, v.sysid)
                    conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.05)
            conn.set_mode(mode)
            ack = wait_ack(conn, v.sysid, mavlink.MAV_CMD_DO_SET_MODE)
            if ack is None:
                out.append(f"{tag}: set_mode({mode}): no COMMAND_ACK for DO_SET_MODE")
                continue
            if ack.result != mavlink.MAV_RESULT_ACCEPTED and mode in optional:
                refused.append(f"{tag}: {mode} refused with result {ack.result}")
                continue
            if ack.result != mavlink.MAV_RESULT_ACCEPTED:
                out.append(f"{tag}: set_mode({mode}): COMMAND_ACK result {ack.result}, expected ACCEPTED (0)")
                continue
            got = wait_hb(conn, v.sysid, lambda m: conn.flightmode == mode
                          and m.custom_mode == _custom_of(mapping, mode, flavor), timeout=4)
            if got is None:
                last = wait_hb(conn, v.sysid, lambda m: True, timeout=2)
                out.append(f"{tag}: set_mode({mode}) ACCEPTED but HEARTBEAT shows {conn.flightmode} "
                           f"(custom_mode {getattr(last, 'custom_mode', None)}, expected "
                           f"{_custom_of(mapping, mode, flavor)})")
    finally:
        conn.close()
    return out, refused


def _custom_of(mapping, mode, flavor):
    if flavor == "px4":
        _, main, sub = mapping[mode]
        return (main << 16) | (sub << 24)
    return mapping[mode]


@pytest.mark.parametrize("flavor", ["px4", "ardupilot"])
def test_pymavlink_set_mode_every_kind(flavor):
    with start_fleet([], scenario=mode_scenario(flavor)) as fleet:
        assert [v.flavor for v in fleet.vehicles] == [flavor] * 4, fleet.output
        problems, refused = [], []
        for v, kind in zip(fleet.vehicles, KINDS):
            modes, optional = (PX4_MODES if flavor == "px4" else APM_MODES)[kind]
            p, r = check_modes(v, kind, flavor, modes, optional)
            problems += p
            refused += r
        print("refused optional modes:", refused)
        assert not problems, "\n".join(problems)
