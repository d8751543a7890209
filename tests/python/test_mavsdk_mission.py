"""MAVSDK-Python 4.1.0 mission plugin against the real binary: upload,
download and fly a three-waypoint mission, following its progress to
completion (PX4 flavor)."""

from __future__ import annotations

import asyncio
import math

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.logging import log_subscribe
from mavsdk.plugins.mission import MissionItem, MissionPlan

from conftest import mavsdk_url, start_fleet

HOME_LAT, HOME_LON = 47.397742, 8.545594
M_PER_DEG_LAT = 111_195.0
M_PER_DEG_LON = 111_195.0 * math.cos(math.radians(HOME_LAT))
POINTS = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]
ALT_M = 5.0


def item(north: float, east: float) -> MissionItem:
    return MissionItem(
        latitude_deg=HOME_LAT + north / M_PER_DEG_LAT,
        longitude_deg=HOME_LON + east / M_PER_DEG_LON,
        relative_altitude_m=ALT_M,
        speed_m_s=5.0,
        is_fly_through=False,
    )


async def scenario(api_remote: int):
    log_subscribe(lambda level, msg, file, line: True)
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(mavsdk_url(api_remote))
        drone = await mavsdk.first_autopilot(timeout_s=15)
        assert drone is not None, "no autopilot discovered"
        mission, action, tel = MissionAsync(drone), ActionAsync(drone), TelemetryAsync(drone)

        plan = MissionPlan([item(n, e) for n, e in POINTS])
        await mission.upload_mission(plan)
        down = await mission.download_mission()
        assert len(down.mission_items) == len(POINTS)
        for sent, got in zip(plan.mission_items, down.mission_items):
            assert abs(sent.latitude_deg - got.latitude_deg) < 1e-6
            assert abs(sent.longitude_deg - got.longitude_deg) < 1e-6
            assert abs(sent.relative_altitude_m - got.relative_altitude_m) < 1e-3

        # set_current_mission_item waits for a MISSION_CURRENT with the
        # matching seq (surprise 11); it returns only if that came.
        await mission.set_current_mission_item(2)
        p = await mission.mission_progress()
        assert p.current == 2, p
        await mission.set_current_mission_item(0)

        await action.arm()
        await mission.start_mission()
        # Pause after the first waypoint, then resume.
        async for p in mission.subscribe_mission_progress():
            if p.current >= 1:
                break
        await mission.pause_mission()
        await asyncio.sleep(1.0)
        assert not await mission.is_mission_finished()
        await mission.start_mission()
        seen = []
        async for p in mission.subscribe_mission_progress():
            seen.append((p.current, p.total))
            if p.total == len(POINTS) and await mission.is_mission_finished():
                break
        assert all(t == len(POINTS) for _, t in seen), seen
        assert await mission.is_mission_finished()
        await asyncio.sleep(3.0)
        pos = await tel.position()
        n, e = POINTS[-1]
        dn = (pos.latitude_deg - (HOME_LAT + n / M_PER_DEG_LAT)) * M_PER_DEG_LAT
        de = (pos.longitude_deg - (HOME_LON + e / M_PER_DEG_LON)) * M_PER_DEG_LON
        du = pos.relative_altitude_m - ALT_M
        err = math.sqrt(dn * dn + de * de + du * du)
        assert err < 1.0, f"{err:.2f} m from the last waypoint"
        return seen


def test_mavsdk_upload_download_and_fly_three_waypoints():
    with start_fleet(["--fleet", "quad:1"]) as fleet:
        v = fleet.vehicles[0]
        seen = asyncio.run(asyncio.wait_for(scenario(v.api_remote), timeout=120))
        assert seen, "mission progress was reported"


async def import_and_upload(api_remote: int):
    from pathlib import Path

    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    from conftest import ROOT

    log_subscribe(lambda level, msg, file, line: True)
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(mavsdk_url(api_remote))
        drone = await mavsdk.first_autopilot(timeout_s=15)
        assert drone is not None
        raw = MissionRawAsync(drone)
        results = {}
        for f in sorted((ROOT / "missions").iterdir()):
            if f.suffix == ".plan":
                data = await raw.import_qgroundcontrol_mission(str(f))
            elif f.suffix == ".waypoints":
                data = await raw.import_mission_planner_mission(str(f))
            else:
                continue
            items = data.mission_items
            assert items, f"{f.name}: no mission items imported"
            await raw.upload_mission(items)
            if data.geofence_items:
                await raw.upload_geofence(data.geofence_items)
            if data.rally_items:
                await raw.upload_rally_points(data.rally_items)
            back = await raw.download_mission()
            assert [(i.seq, i.command, i.frame, i.x, i.y) for i in back] == [
                (i.seq, i.command, i.frame, i.x, i.y) for i in items
            ], f.name
            if data.geofence_items:
                fence = await raw.download_geofence()
                assert [i.command for i in fence] == [i.command for i in data.geofence_items], f.name
            if data.rally_items:
                rally = await raw.download_rallypoints()
                assert [i.command for i in rally] == [i.command for i in data.rally_items], f.name
            results[Path(f).name] = (len(items), len(data.geofence_items), len(data.rally_items))
        return results


def test_mavsdk_imports_and_uploads_the_shipped_mission_files():
    """surprises 21 and 22: MAVSDK's importers accept the files as written
    (tabs and LF in WPL; geoFence and rallyPoints in .plan)."""
    with start_fleet(["--fleet", "quad:1"]) as fleet:
        v = fleet.vehicles[0]
        results = asyncio.run(asyncio.wait_for(import_and_upload(v.api_remote), timeout=120))
        assert results["quad_square.plan"] == (6, 5, 1)
        # PX4 flavor: MAVSDK keeps a WPL's home row as a waypoint.
        assert results["quad_square_ardupilot.waypoints"][0] == 7
        assert results["quad_square.waypoints"][0] == 6
        assert len(results) >= 8


async def ardupilot_flow(api_remote: int):
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    log_subscribe(lambda level, msg, file, line: True)
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(mavsdk_url(api_remote))
        drone = await mavsdk.first_autopilot(timeout_s=15)
        assert drone is not None
        mission, action = MissionAsync(drone), ActionAsync(drone)
        await mission.upload_mission(MissionPlan([item(n, e) for n, e in POINTS]))
        raw = await MissionRawAsync(drone).download_mission()
        # MAVSDK inserts no home item for ArduPilot: its first waypoint is
        # seq 0, which ArduPilot (and this vehicle) take as home.
        assert raw[0].command == 16 and raw[0].seq == 0
        await action.arm()
        # Mode AUTO, then MISSION_START: start_mission fails unless both are ACKed.
        await mission.start_mission()
        async for p in mission.subscribe_mission_progress():
            if await mission.is_mission_finished():
                break
        assert await mission.is_mission_finished()


def test_mavsdk_ardupilot_start_mission_sends_auto_and_mission_start():
    scenario = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'
    with start_fleet([], scenario=scenario) as fleet:
        v = fleet.vehicles[0]
        asyncio.run(asyncio.wait_for(ardupilot_flow(v.api_remote), timeout=120))
