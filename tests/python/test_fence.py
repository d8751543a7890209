"""Geofences against the real binary:

(a) PX4 flavor, pymavlink: a scenario `[[fence]]` inclusion circle of
    20 m; a quad spawned 10 m up is repositioned 40 m north. It says
    "Geofence violated" once, switches to Hold (AUTO.LOITER) near the
    fence, and SYS_STATUS shows the geofence present, enabled and not
    healthy while it is outside.
(b) ArduPilot flavor, pymavlink: a polygon whose vertex count disagrees
    with its vertices is refused (MAV_MISSION_INVALID_PARAM1); the same
    circle uploaded as a FENCE mission (MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION);
    the quad flown out says "Fence Breach" and switches to RTL
    (FENCE_ACTION 1).
(c) MAVSDK-Python 4.x geofence plugin (PX4 flavor): an inclusion polygon
    uploaded with `upload_geofence`, downloaded back, then enforced: a
    goto beyond it ends in HOLD near its edge.

Ports: the OS picks them (conftest.start_fleet).
"""

from __future__ import annotations

import math
import time

from pymavlink import mavutil

from conftest import start_fleet
from helpers import Gcs, px4_mode

MAV = mavutil.mavlink
HOME_LAT, HOME_LON, HOME_AMSL = 47.397742, 8.545594, 488.0
M_PER_DEG_LAT = 111_195.0
M_PER_DEG_LON = 111_195.0 * math.cos(math.radians(HOME_LAT))
PX4_HOLD = (4, 3)  # AUTO.LOITER
COPTER_RTL = 6
GEOFENCE = MAV.MAV_SYS_STATUS_GEOFENCE


def latlon(north: float, east: float) -> tuple[float, float]:
    return HOME_LAT + north / M_PER_DEG_LAT, HOME_LON + east / M_PER_DEG_LON


def scenario(flavor: str, fence: str = "") -> str:
    return (
        "[spawn]\nstart_alt_m = 10.0\n"
        + fence
        + f'\n[[fleet]]\nparams = "quad"\nflavor = "{flavor}"\n'
    )


CIRCLE_20 = '[[fence]]\ntype = "inclusion"\ncircle = { center_ned_m = [0.0, 0.0], radius_m = 20.0 }\n'


def reposition(gcs: Gcs, sysid: int, north: float, east: float, alt_rel: float) -> None:
    lat, lon = latlon(north, east)
    res = gcs.command_result(
        sysid, MAV.MAV_CMD_DO_REPOSITION, (-1, 1, 0, float("nan"), lat, lon, HOME_AMSL + alt_rel)
    )
    assert res == MAV.MAV_RESULT_ACCEPTED, f"DO_REPOSITION: {res}"


def north_of(gpi) -> float:
    return (gpi.lat * 1e-7 - HOME_LAT) * M_PER_DEG_LAT


def test_px4_scenario_fence_holds_once_and_clears_the_health_bit():
    with start_fleet(["--speed", "5"], scenario=scenario("px4", CIRCLE_20)) as fleet:
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            st = gcs.wait("SYS_STATUS", sysid=v.sysid, timeout=10)
            assert st is not None, "no SYS_STATUS"
            assert st.onboard_control_sensors_present & GEOFENCE, "fence present"
            assert st.onboard_control_sensors_enabled & GEOFENCE, "fence enabled"
            assert st.onboard_control_sensors_health & GEOFENCE, "healthy inside"
            reposition(gcs, v.sysid, 40.0, 0.0, 10.0)
            texts = []
            t = gcs.wait(
                "STATUSTEXT",
                cond=lambda m: texts.append(m.text) or "geofence violated" in m.text.lower(),
                sysid=v.sysid,
                timeout=30,
            )
            assert t is not None, f"no 'Geofence violated' among {texts}"
            hb = gcs.wait(
                "HEARTBEAT", cond=lambda h: px4_mode(h.custom_mode) == PX4_HOLD, sysid=v.sysid, timeout=10
            )
            assert hb is not None, "not in Hold after the breach"
            st = gcs.wait(
                "SYS_STATUS", cond=lambda s: not s.onboard_control_sensors_health & GEOFENCE, sysid=v.sysid,
                timeout=10,
            )
            assert st is not None, "geofence health bit not cleared while breached"
            assert st.onboard_control_sensors_present & GEOFENCE
            # Settled, it holds near the fence and says nothing more.
            more = []
            deadline = time.monotonic() + 4.0
            while time.monotonic() < deadline:
                m = gcs.wait("STATUSTEXT", sysid=v.sysid, timeout=deadline - time.monotonic())
                if m is not None and "geofence" in m.text.lower():
                    more.append(m.text)
            assert not more, f"breach announced again: {more}"
            gpi = gcs.wait("GLOBAL_POSITION_INT", sysid=v.sysid, timeout=5)
            n = north_of(gpi)
            assert 19.0 < n < 28.0, f"held {n:.1f} m north, expected near the 20 m fence"


def fence_item(sysid: int, seq: int, cmd: int, p1: float, north: float, east: float):
    lat, lon = latlon(north, east)
    return MAV.MAVLink_mission_item_int_message(
        sysid, 1, seq, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
        p1, 0.0, 0.0, 0.0, int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0,
        MAV.MAV_MISSION_TYPE_FENCE,
    )


def upload_fence(gcs: Gcs, sysid: int, items) -> int:
    """Uploads `items` as the FENCE list; the MISSION_ACK result."""
    gcs.m.mav.mission_count_send(sysid, 1, len(items), MAV.MAV_MISSION_TYPE_FENCE)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        msg = gcs.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), sysid=sysid, timeout=5)
        assert msg is not None, "no MISSION_REQUEST_INT or MISSION_ACK"
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        assert msg.mission_type == MAV.MAV_MISSION_TYPE_FENCE
        gcs.m.mav.send(items[msg.seq])
    raise AssertionError("fence upload did not finish")


def upload_fence_circle(gcs: Gcs, sysid: int, radius_m: float) -> int:
    return upload_fence(gcs, sysid, [fence_item(sysid, 0, MAV.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, radius_m, 0, 0)])


def test_ardupilot_uploaded_fence_breach_is_rtl():
    with start_fleet(["--speed", "5"], scenario=scenario("ardupilot")) as fleet:
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            assert gcs.wait("HEARTBEAT", sysid=v.sysid, timeout=10) is not None
            st = gcs.wait("SYS_STATUS", sysid=v.sysid, timeout=10)
            assert not st.onboard_control_sensors_present & GEOFENCE, "no fence yet"
            # A polygon whose vertex count (3) disagrees with its 2 vertices
            # is refused, naming param 1.
            v5001 = MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            bad = [fence_item(v.sysid, 0, v5001, 3, 0, 0), fence_item(v.sysid, 1, v5001, 3, 10, 0)]
            assert upload_fence(gcs, v.sysid, bad) == MAV.MAV_MISSION_INVALID_PARAM1
            assert upload_fence_circle(gcs, v.sysid, 20.0) == MAV.MAV_MISSION_ACCEPTED
            st = gcs.wait(
                "SYS_STATUS", cond=lambda s: s.onboard_control_sensors_present & GEOFENCE, sysid=v.sysid, timeout=10
            )
            assert st is not None, "fence not reported after the upload"
            reposition(gcs, v.sysid, 40.0, 0.0, 10.0)
            t = gcs.wait("STATUSTEXT", cond=lambda m: "fence breach" in m.text.lower(), sysid=v.sysid, timeout=30)
            assert t is not None, "no 'Fence Breach'"
            hb = gcs.wait("HEARTBEAT", cond=lambda h: h.custom_mode == COPTER_RTL, sysid=v.sysid, timeout=10)
            assert hb is not None, "not in RTL after the breach"


def test_mavsdk_geofence_plugin_upload_is_enforced():
    import asyncio

    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.geofence import GeofenceAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.geofence import FenceType, GeofenceData, Point, Polygon
    from mavsdk.plugins.telemetry import FlightMode

    from mavsdk_util import drone_on, first, run

    corners = [(-20.0, -20.0), (20.0, -20.0), (20.0, 20.0), (-20.0, 20.0)]

    async def body(port: int):
        async with drone_on(port, timeout=15) as (_, system):
            fence, act, tel = GeofenceAsync(system), ActionAsync(system), TelemetryAsync(system)
            poly = Polygon([Point(*latlon(n, e)) for n, e in corners], FenceType.INCLUSION)
            await fence.upload_geofence(GeofenceData([poly], []))
            back = await fence.download_geofence()
            assert len(back.polygons) == 1 and len(back.polygons[0].points) == 4, back
            lat, lon = latlon(40.0, 0.0)
            await act.goto_location(lat, lon, HOME_AMSL + 10.0, 0.0)
            # The goto itself is Hold in PX4: wait until the vehicle is
            # past the fence, then for it to stop there.
            p = await first(
                tel.subscribe_position, lambda p: (p.latitude_deg - HOME_LAT) * M_PER_DEG_LAT > 20.0, 30
            )
            assert p is not None, "never reached the fence"
            assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.HOLD, 5) == FlightMode.HOLD
            await asyncio.sleep(6.0)
            p = await tel.position()
            n = (p.latitude_deg - HOME_LAT) * M_PER_DEG_LAT
            assert 19.0 < n < 28.0, f"held {n:.1f} m north: the fence did not stop the goto to 40 m"
            v = await tel.velocity_ned()
            assert math.hypot(v.north_m_s, v.east_m_s) < 0.5, v

    with start_fleet(["--speed", "2"], scenario=scenario("px4")) as fleet:
        run(body(fleet.vehicles[0].api_remote), timeout=120)
