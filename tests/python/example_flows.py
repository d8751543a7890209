"""The flows of the official MAVSDK-Python examples (takeoff_and_land.py,
goto.py, mission.py, offboard_velocity_ned.py, do_orbit.py,
follow_me_example.py, manual_control.py, geofence.py), written once, by this project,
against a small client interface. Two thin adapters implement it:

* test_examples_mavsdk4.py: MAVSDK-Python 4.x, the native binding
  (`mavsdk.asyncio`), run by the main pytest invocation;
* mavsdk3/test_examples_mavsdk3.py: MAVSDK-Python 3.x, the gRPC API with
  the wheel's bundled mavsdk_server, run with its own venv by
  scripts/test.sh.

This module imports no MAVSDK: everything line-specific comes from the
client. A client has

* `action`, `mission`, `offboard`, `follow_me`, `manual_control`,
  `geofence`: plugin
  objects whose coroutine methods have the same names and argument order
  in both lines (`arm()`, `goto_location(lat, lon, alt, yaw)`, ...);
* `stream(plugin, name)`: a factory of the async generator of that
  subscription (3.x `drone.telemetry.position()`, 4.x
  `TelemetryAsync(system).subscribe_position()`);
* the types `FlightMode`, `LandedState`, `OrbitYawBehavior`, `MissionItem`,
  `MissionPlan`, `VelocityNedYaw`, `FollowConfig`, `TargetLocation`, and
  `Geofence` (a namespace of the geofence plugin's `Point`, `Polygon`,
  `Circle`, `FenceType`, `GeofenceData`), all built here with positional
  arguments, which both lines take in the same order.

Every wait is bounded by a timeout; the assertions are about where the
vehicle is and what it reports, never about how long something took.
"""

from __future__ import annotations

import asyncio
import contextlib
import math

M_PER_DEG_LAT = 111_320.0
TAKEOFF_ALT_M = 5.0

NOT_YET = "{} is not implemented yet in the emulator (issue 13)"


# ---------------------------------------------------------------- helpers

async def first(make_stream, pred=lambda x: True, timeout: float = 10.0):
    """The first item of the async generator `make_stream()` satisfying
    `pred`, or None after `timeout` s."""
    agen = make_stream()

    async def go():
        async for x in agen:
            if pred(x):
                return x
        return None

    try:
        return await asyncio.wait_for(go(), timeout)
    except asyncio.TimeoutError:
        return None
    finally:
        with contextlib.suppress(Exception):
            await agen.aclose()


async def now(c, name: str, plugin: str = "telemetry"):
    """The current value of a telemetry stream (its next item)."""
    x = await first(c.stream(plugin, name), timeout=5)
    assert x is not None, f"no {plugin}.{name} within 5 s"
    return x


def offset(lat: float, lon: float, north_m: float, east_m: float) -> tuple[float, float]:
    return (lat + north_m / M_PER_DEG_LAT,
            lon + east_m / (M_PER_DEG_LAT * math.cos(math.radians(lat))))


def ne_of(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """North, east in metres of (lat, lon) from (lat0, lon0)."""
    return ((lat - lat0) * M_PER_DEG_LAT,
            (lon - lon0) * M_PER_DEG_LAT * math.cos(math.radians(lat0)))


def horiz_m(lat1, lon1, lat2, lon2) -> float:
    return math.hypot(*ne_of(lat1, lon1, lat2, lon2))


async def ready(c):
    """As every example begins: wait for a global position and home, then
    return home."""
    h = await first(c.stream("telemetry", "health"),
                    lambda h: h.is_global_position_ok and h.is_home_position_ok, 20)
    assert h is not None, "never reported global position and home ok"
    home = await first(c.stream("telemetry", "home"), lambda h: not math.isnan(h.latitude_deg), 5)
    assert home is not None, "no home position"
    return home


async def take_off(c, alt: float = TAKEOFF_ALT_M):
    """Arm, take off to `alt` m and wait until it hovers there."""
    await c.action.set_takeoff_altitude(alt)
    await c.action.arm()
    assert await first(c.stream("telemetry", "armed"), lambda a: a, 5) is True, "not armed after arm()"
    await c.action.takeoff()
    assert await first(c.stream("telemetry", "in_air"), lambda a: a, 10) is True, "in_air never became true"
    p = await first(c.stream("telemetry", "position"), lambda p: abs(p.relative_altitude_m - alt) < 0.3, 30)
    assert p is not None, f"did not reach {alt} m within 30 s: {await now(c, 'position')}"
    # Settled: climbing has stopped.
    pv = await first(c.stream("telemetry", "position_velocity_ned"),
                     lambda pv: abs(pv.velocity.down_m_s) < 0.2, 10)
    assert pv is not None, "still climbing or sinking after reaching the takeoff altitude"


async def landed_and_disarmed(c, timeout: float = 40.0):
    LS = c.LandedState
    assert await first(c.stream("telemetry", "landed_state"), lambda s: s == LS.ON_GROUND, timeout) \
        == LS.ON_GROUND, "never ON_GROUND"
    assert await first(c.stream("telemetry", "in_air"), lambda a: not a, 5) is False, "still in air"
    assert await first(c.stream("telemetry", "armed"), lambda a: not a, 15) is False, "not disarmed after landing"
    p = await now(c, "position")
    assert abs(p.relative_altitude_m) < 0.3, f"landed at relative altitude {p.relative_altitude_m:.2f} m"


# ---------------------------------------------------------------- flows

async def takeoff_and_land(c):
    """takeoff_and_land.py: arm, take off, in air, land, landed, disarmed."""
    await ready(c)
    await take_off(c)
    await c.action.land()
    FM = c.FlightMode
    assert await first(c.stream("telemetry", "flight_mode"), lambda m: m == FM.LAND, 5) == FM.LAND
    await landed_and_disarmed(c)


async def goto(c):
    """goto.py: goto_location to a point 20 m away (12 N, 16 E), at 5 m
    above home: reached within 1 m horizontally and 0.5 m vertically."""
    home = await ready(c)
    await take_off(c)
    lat, lon = offset(home.latitude_deg, home.longitude_deg, 12.0, 16.0)
    alt = home.absolute_altitude_m + TAKEOFF_ALT_M
    await c.action.goto_location(lat, lon, alt, 0.0)
    p = await first(c.stream("telemetry", "position"),
                    lambda p: horiz_m(p.latitude_deg, p.longitude_deg, lat, lon) < 1.0
                    and abs(p.absolute_altitude_m - alt) < 0.5, 40)
    assert p is not None, f"goto: not within 1 m of the target in 40 s: {await now(c, 'position')}"
    # It stays there (does not fly through).
    await asyncio.sleep(2.0)
    p = await now(c, "position")
    d = horiz_m(p.latitude_deg, p.longitude_deg, lat, lon)
    assert d < 1.0, f"goto: drifted to {d:.2f} m from the target"


MISSION_NE = [(10.0, 0.0), (10.0, 10.0), (0.0, 10.0), (4.0, 4.0)]


async def mission(c):
    """mission.py: upload a 4-waypoint mission (a 10 m square's corners
    and a point inside) with RTL after it, arm,
    start; progress reaches 4/4 (+ the RTL item), the vehicle passes every
    waypoint, returns and lands at home."""
    home = await ready(c)
    items = []
    for n, e in MISSION_NE:
        lat, lon = offset(home.latitude_deg, home.longitude_deg, n, e)
        items.append(c.mission_item(lat, lon, TAKEOFF_ALT_M, 5.0, True))
    # Return at 6 m (not PX4's default RTL_RETURN_ALT of 60 m), as the
    # example's RTL ends it.
    await c.action.set_return_to_launch_altitude(6.0)
    await c.mission.set_return_to_launch_after_mission(True)
    await c.mission.upload_mission(c.MissionPlan(items))
    await c.action.arm()
    await c.mission.start_mission()

    closest = [math.inf] * len(MISSION_NE)

    async def watch():
        async for p in c.stream("telemetry", "position")():
            n, e = ne_of(home.latitude_deg, home.longitude_deg, p.latitude_deg, p.longitude_deg)
            for i, (wn, we) in enumerate(MISSION_NE):
                closest[i] = min(closest[i], math.hypot(n - wn, e - we))

    watcher = asyncio.ensure_future(watch())
    try:
        seen = []
        last = await first(c.stream("mission", "mission_progress"),
                           lambda p: seen.append((p.current, p.total)) or (p.total > 0 and p.current == p.total), 90)
        assert last is not None, f"mission progress never reached the end: {seen}"
        assert last.total == len(MISSION_NE), f"progress total {last.total} (seen {seen})"
        currents = [cur for cur, _ in seen]
        assert currents == sorted(currents), f"progress went backwards: {seen}"
        assert await c.mission.is_mission_finished()
        await landed_and_disarmed(c, timeout=60)
    finally:
        watcher.cancel()
        with contextlib.suppress(BaseException):
            await watcher
    for i, d in enumerate(closest):
        assert d < 2.0, f"waypoint {i} {MISSION_NE[i]} passed no closer than {d:.2f} m"
    p = await now(c, "position")
    d = horiz_m(p.latitude_deg, p.longitude_deg, home.latitude_deg, home.longitude_deg)
    assert d < 1.5, f"returned to {d:.2f} m from home"


async def offboard_velocity(c):
    """offboard_velocity_ned.py: initial zero setpoint, start offboard, 2 m/s
    north for 5 s, zero, stop offboard: moved >= 5 m north (and < 1.5 m
    east or vertically), left OFFBOARD."""
    await ready(c)
    await take_off(c)
    FM = c.FlightMode
    V = c.VelocityNedYaw
    await c.offboard.set_velocity_ned(V(0.0, 0.0, 0.0, 0.0))
    await c.offboard.start()
    assert await first(c.stream("telemetry", "flight_mode"), lambda m: m == FM.OFFBOARD, 5) == FM.OFFBOARD
    p0 = (await now(c, "position_velocity_ned")).position
    await c.offboard.set_velocity_ned(V(2.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(5.0)
    await c.offboard.set_velocity_ned(V(0.0, 0.0, 0.0, 0.0))
    pv = await first(c.stream("telemetry", "position_velocity_ned"),
                     lambda pv: math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s) < 0.2, 10)
    assert pv is not None, "did not stop after the zero velocity setpoint"
    p1 = pv.position
    dn, de, dd = p1.north_m - p0.north_m, p1.east_m - p0.east_m, p1.down_m - p0.down_m
    assert dn >= 5.0, f"moved only {dn:.2f} m north"
    assert abs(de) < 1.5 and abs(dd) < 1.5, f"strayed east {de:.2f} m, down {dd:.2f} m"
    await c.offboard.stop()
    m = await first(c.stream("telemetry", "flight_mode"), lambda m: m != FM.OFFBOARD, 5)
    assert m is not None, "still OFFBOARD after offboard.stop()"
    assert not await c.offboard.is_active()


async def orbit(c):
    """do_orbit.py: read the position on the ground, orbit at its AMSL
    altitude + 10 m (the example's "10m height from the ground"), take
    off, then orbit a point 10 m north of the vehicle at radius 10 m,
    2 m/s. MAVSDK sends the altitude in COMMAND_INT's z with the
    relative-altitude frame, and PX4 reads z as AMSL whatever the frame
    (src/modules/mavlink/mavlink_receiver.cpp, handle_message_command_int,
    copies z into param7): after settling, every sample over 5 s is within
    1 m of 10 m from the centre and 10 +- 2 m above home, and it goes
    round (>= 30 degrees swept)."""
    await ready(c)
    ground = await now(c, "position")
    orbit_height = ground.absolute_altitude_m + 10.0
    await take_off(c)
    p = await now(c, "position")
    clat, clon = offset(p.latitude_deg, p.longitude_deg, 10.0, 0.0)
    await c.action.do_orbit(10.0, 2.0, c.OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER,
                            clat, clon, orbit_height)
    await asyncio.sleep(15.0)
    samples = []

    async def collect():
        async for p in c.stream("telemetry", "position")():
            samples.append((*ne_of(clat, clon, p.latitude_deg, p.longitude_deg), p.relative_altitude_m))

    with contextlib.suppress(asyncio.TimeoutError):
        await asyncio.wait_for(collect(), 5.0)
    assert len(samples) >= 5, f"only {len(samples)} position samples in 5 s"
    radii = [math.hypot(n, e) for n, e, _ in samples]
    assert all(abs(r - 10.0) < 1.0 for r in radii), f"radius out of 10 +- 1 m: {min(radii):.2f} .. {max(radii):.2f}"
    alts = [a for _, _, a in samples]
    assert all(abs(a - 10.0) < 2.0 for a in alts), \
        f"orbit altitude out of 10 +- 2 m above home: {min(alts):.1f} .. {max(alts):.1f} m"
    angles = [math.atan2(e, n) for n, e, _ in samples]
    swept = sum(abs(math.remainder(b - a, math.tau)) for a, b in zip(angles, angles[1:]))
    assert math.degrees(swept) >= 30.0, f"swept only {math.degrees(swept):.1f} degrees in 5 s"


async def geofence(c):
    """geofence.py: read home, build an inclusion square 0.0001 degrees
    each way around it and the example's placeholder circle at (0, 0) with
    radius 0 ("sending the circle object is necessary ... send it like
    this"), upload both: accepted, as PX4 stores fence items as given
    (src/modules/mavlink/mavlink_mission.cpp, parse_mavlink_mission_item:
    a fence circle keeps its radius and position). Then a takeoff inside
    the square is not a breach: the vehicle reaches its altitude and stays
    in the mode it took off into."""
    home = await ready(c)
    lat, lon = home.latitude_deg, home.longitude_deg
    G = c.Geofence
    points = [G.Point(lat - 0.0001, lon - 0.0001), G.Point(lat + 0.0001, lon - 0.0001),
              G.Point(lat + 0.0001, lon + 0.0001), G.Point(lat - 0.0001, lon + 0.0001)]
    polygon = G.Polygon(points, G.FenceType.INCLUSION)
    circle = G.Circle(G.Point(0, 0), 0, G.FenceType.INCLUSION)
    await c.geofence.upload_geofence(G.GeofenceData([polygon], [circle]))
    await take_off(c)
    m = await now(c, "flight_mode")
    assert m == c.FlightMode.HOLD, f"after a takeoff inside the fence: {m}"


async def follow_me(c):
    """follow_me_example.py: follow a target that moves north at 1.5 m/s
    for 20 s (follow distance 2 m): at the end the target has moved >= 25 m
    and the vehicle is within 5 m of it."""
    home = await ready(c)
    await take_off(c)
    FC = c.FollowConfig
    await c.follow_me.set_config(FC(8.0, 2.0, 0.1, FC.FollowAltitudeMode.CONSTANT, 8.0, 180.0))
    alt = home.absolute_altitude_m
    lat, lon = home.latitude_deg, home.longitude_deg
    # As follow_me_example.py: start first (MAVSDK refuses a target
    # location with NOT_ACTIVE before), then stream the target. MAVSDK's
    # plugin takes its "active" from the HEARTBEATs it has handled, which
    # may trail the start's COMMAND_ACK under load: wait for the mode in
    # telemetry before the first target.
    await c.follow_me.start()
    assert await first(c.stream("telemetry", "flight_mode"), lambda m: m == c.FlightMode.FOLLOW_ME, 5) \
        == c.FlightMode.FOLLOW_ME
    await c.follow_me.set_target_location(c.TargetLocation(lat, lon, alt, 0.0, 0.0, 0.0))
    north = 0.0
    for _ in range(100):  # 20 s at 5 Hz
        north += 1.5 * 0.2
        lat, _ = offset(home.latitude_deg, home.longitude_deg, north, 0.0)
        await c.follow_me.set_target_location(c.TargetLocation(lat, lon, alt, 1.5, 0.0, 0.0))
        await asyncio.sleep(0.2)
    p = await now(c, "position")
    d = horiz_m(p.latitude_deg, p.longitude_deg, lat, lon)
    assert north >= 25.0
    assert d < 5.0, f"{d:.2f} m from the target after it moved {north:.0f} m"
    await c.follow_me.stop()


async def manual_control(c):
    """manual_control.py: neutral sticks, position control, then full
    forward stick for 5 s: moved >= 10 m north."""
    await ready(c)
    await take_off(c)
    for _ in range(10):
        await c.manual_control.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        await asyncio.sleep(0.1)
    await c.manual_control.start_position_control()
    assert await first(c.stream("telemetry", "flight_mode"), lambda m: m == c.FlightMode.POSCTL, 5) \
        == c.FlightMode.POSCTL
    p0 = (await now(c, "position_velocity_ned")).position
    for _ in range(50):  # 5 s at 10 Hz
        await c.manual_control.set_manual_control_input(1.0, 0.0, 0.5, 0.0)
        await asyncio.sleep(0.1)
    for _ in range(10):
        await c.manual_control.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        await asyncio.sleep(0.1)
    p1 = (await now(c, "position_velocity_ned")).position
    dn = p1.north_m - p0.north_m
    assert dn >= 10.0, f"moved only {dn:.2f} m north with full forward stick for 5 s"


# (name, flow, xfail reason or None); each test file gives flow i the port
# base BASE + 10 i.
FLOWS = [
    ("takeoff_and_land", takeoff_and_land, None),
    ("goto", goto, None),
    ("mission", mission, None),
    ("offboard_velocity", offboard_velocity, None),
    # The command is answered UNSUPPORTED.
    ("orbit", orbit, None),
    # set_config fails: no FLW_TGT_* parameters, no FOLLOW_TARGET handling.
    ("follow_me", follow_me, None),
    # POSCTL is entered, but MANUAL_CONTROL sticks are ignored (0 m moved).
    ("manual_control", manual_control, None),
    ("geofence", geofence, None),
]


def params(pytest, extra_xfail: dict[str, str] | None = None):
    """pytest.param(name, flow, index) for every flow, with its xfail mark."""
    out = []
    for i, (name, flow, reason) in enumerate(FLOWS):
        reason = (extra_xfail or {}).get(name, reason)
        marks = [pytest.mark.xfail(reason=reason, strict=False)] if reason else []
        out.append(pytest.param(flow, i, id=name, marks=marks))
    return out
