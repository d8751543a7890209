"""One test per surprise of requirements §13 that applies to a multirotor:
each fails on the naive implementation the surprise describes.

Ports: the OS picks them (conftest.start_fleet)."""

from __future__ import annotations

import asyncio
import math
import struct
import time

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.plugins.param import ParamError, ParamResult
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import PositionNedYaw
from mavsdk.plugins.telemetry import FlightMode

from conftest import start_fleet
from helpers import (
    MODE_FLAG_ARMED,
    MODE_FLAG_CUSTOM,
    NAN,
    PX4_AUTO,
    PX4_OFFBOARD,
    PX4_SUB_LOITER,
    Gcs,
    SetpointStream,
    decode_bytewise_int,
    encode_bytewise_int,
    mavlink,
    px4_mode,
    recv_any,
    take_off,
    udp_socket,
)
from mavsdk_util import drone_on, first, mavsdk_gcs, run

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
TEMP_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
APM_QUAD = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'
HOME_AMSL = 488.0


def api(fleet, i=0) -> Gcs:
    """A udpin GCS on vehicle i's API remote port, once the vehicle's first
    heartbeat arrived (a udpin socket can only answer a sender it has seen)."""
    gcs = Gcs(f"udpin:127.0.0.1:{fleet.vehicles[i].api_remote}")
    assert gcs.heartbeat(fleet.vehicles[i].sysid) is not None, f"no heartbeat from vehicle {i}"
    return gcs


def read_param(gcs: Gcs, sysid: int, name: str = "", index: int = -1, timeout: float = 2.0):
    """PARAM_REQUEST_READ by name (index −1) or by index; the PARAM_VALUE or PARAM_ERROR answer."""
    with gcs.lock:
        gcs.m.mav.param_request_read_send(sysid, 1, name.encode(), index)

    def match(m):
        if m.get_type() == "PARAM_ERROR":
            return True
        return m.param_id == name if index < 0 else m.param_index == index

    return gcs.wait(("PARAM_VALUE", "PARAM_ERROR"), cond=match, sysid=sysid, timeout=timeout)


def set_param(gcs: Gcs, sysid: int, name: str, value: float, ptype: int, timeout: float = 2.0):
    with gcs.lock:
        gcs.m.mav.param_set_send(sysid, 1, name.encode(), value, ptype)
    return gcs.wait(("PARAM_VALUE", "PARAM_ERROR"),
                    cond=lambda m: m.get_type() == "PARAM_ERROR" or m.param_id == name, sysid=sysid, timeout=timeout)


# 1. NaN params ------------------------------------------------------------

def test_01_nan_params_in_commands_as_mavsdk_sends_them():
    """MAVSDK (PX4) fills unused params with NaN: arm p2..p7, takeoff all
    seven, DO_SET_MODE p4..p7, land all seven. All must work."""
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        arm = gcs.command_result(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1, NAN, NAN, NAN, NAN, NAN, NAN))
        assert arm == ACCEPTED, f"arm with NaN p2..p7: {arm}"
        assert gcs.heartbeat(1, cond=lambda h: h.base_mode & MODE_FLAG_ARMED) is not None
        r = gcs.command_result(1, mavlink.MAV_CMD_NAV_TAKEOFF, (NAN,) * 7)
        assert r == ACCEPTED, f"takeoff with all NaN: {r}"
        hb = gcs.heartbeat(1, cond=lambda h: px4_mode(h.custom_mode) == (PX4_AUTO, 2), timeout=3)
        assert hb is not None, "not in AUTO.TAKEOFF after a NaN takeoff"
        pos = gcs.wait("LOCAL_POSITION_NED", sysid=1, cond=lambda p: p.z < -1.0, timeout=15)
        assert pos is not None, "NaN takeoff did not climb"
        r = gcs.command_result(1, mavlink.MAV_CMD_DO_SET_MODE, (1, PX4_AUTO, PX4_SUB_LOITER, NAN, NAN, NAN, NAN))
        assert r == ACCEPTED, f"DO_SET_MODE 4/3 with NaN p4..p7: {r}"
        r = gcs.command_result(1, mavlink.MAV_CMD_NAV_LAND, (NAN,) * 7)
        assert r == ACCEPTED, f"land with all NaN: {r}"


# 2. The ACK comes from compid 1 -------------------------------------------

def test_02_mavsdk_commands_are_acked_from_compid_1():
    """MAVSDK times out unless the ACK is from compid 1 and addressed to
    245/190 or 0: arm and disarm must succeed at once."""
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel = ActionAsync(system), TelemetryAsync(system)
                t0 = time.monotonic()
                await act.arm()
                assert time.monotonic() - t0 < 1.9, "arm needed MAVSDK retries (ACK ignored?)"
                assert await first(tel.subscribe_armed, lambda a: a, 3) is True
                await act.disarm()
                assert await first(tel.subscribe_armed, lambda a: not a, 3) is False
    run(body())


# 3. PX4 DO_SET_MODE takes main and sub separately ---------------------------

def test_03_px4_do_set_mode_separate_main_and_sub():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        take_off(gcs, 1, 3.0)
        # MAVSDK: p1 = 1|128 when armed, p2 main, p3 sub.
        assert gcs.command_result(1, mavlink.MAV_CMD_DO_SET_MODE, (129, PX4_AUTO, PX4_SUB_LOITER, NAN, NAN, NAN, NAN)) == ACCEPTED
        hb = gcs.heartbeat(1, cond=lambda h: px4_mode(h.custom_mode) == (PX4_AUTO, PX4_SUB_LOITER))
        assert hb is not None and hb.custom_mode == 50593792, f"custom_mode {hb and hb.custom_mode}, expected 0x03040000"
        # The packed word in p2 is not a main mode: DENIED, mode unchanged.
        r = gcs.command_result(1, mavlink.MAV_CMD_DO_SET_MODE, (1, 100925440, 0, 0, 0, 0, 0))
        assert r == DENIED, f"packed custom_mode in p2: {r}, expected DENIED"
        assert gcs.heartbeat(1).custom_mode == 50593792
        # pymavlink's px4_map flags (p1 = 29) with main 4, sub 6: AUTO.LAND.
        r = gcs.command_result(1, mavlink.MAV_CMD_DO_SET_MODE, (29, PX4_AUTO, 6, 0, 0, 0, 0), target_comp=0)
        assert r == ACCEPTED, f"pymavlink-style LAND: {r}"
        assert gcs.heartbeat(1, cond=lambda h: h.custom_mode == 100925440) is not None


# 4. CUSTOM_MODE_ENABLED ---------------------------------------------------

def test_04_custom_mode_enabled_always_and_mavsdk_decodes_the_mode():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
            beats = [h for h in gcs.collect("HEARTBEAT", 2.2) if h.get_srcSystem() == 1]
            assert beats and all(h.base_mode & MODE_FLAG_CUSTOM for h in beats), [h.base_mode for h in beats]
            assert gcs.arm(1) == ACCEPTED
            h = gcs.heartbeat(1, cond=lambda h: h.base_mode & MODE_FLAG_ARMED)
            assert h is not None and h.base_mode & MODE_FLAG_CUSTOM, f"armed base_mode {h and h.base_mode}"
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                tel = TelemetryAsync(system)
                fm = await first(tel.subscribe_flight_mode, lambda m: m != FlightMode.UNKNOWN, 5)
                assert fm == FlightMode.HOLD, f"MAVSDK flight mode {fm}, expected HOLD (AUTO.LOITER)"
    run(body())


# 5. AUTOPILOT_VERSION with MISSION_INT ----------------------------------------

@pytest.mark.parametrize("flavor", ["px4", "ardupilot"])
def test_05_autopilot_version_advertises_mission_int(flavor):
    scenario = APM_QUAD if flavor == "ardupilot" else '[[fleet]]\nparams = "quad"\n'
    with start_fleet(scenario=scenario) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        for cmd, p1 in ((mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
                        (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)):
            assert gcs.command_result(1, cmd, (p1, NAN, NAN, NAN, NAN, NAN, NAN)) == ACCEPTED
            av = gcs.wait("AUTOPILOT_VERSION", sysid=1, timeout=2)
            assert av is not None, f"no AUTOPILOT_VERSION after command {cmd}"
            caps = av.capabilities
            assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT, f"capabilities {caps} lack MISSION_INT"
            if flavor == "px4":
                assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                assert not caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
            else:
                assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
                assert not caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
            assert av.get_srcComponent() == 1


# 6. ATTITUDE_QUATERNION is sent ---------------------------------------------

def test_06_attitude_quaternion_sent_and_consistent():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        q = gcs.wait("ATTITUDE_QUATERNION", sysid=1, timeout=3)
        a = gcs.wait("ATTITUDE", sysid=1, timeout=3)
        assert q is not None, "no ATTITUDE_QUATERNION"
        assert a is not None, "no ATTITUDE"
        assert abs(math.sqrt(q.q1 ** 2 + q.q2 ** 2 + q.q3 ** 2 + q.q4 ** 2) - 1) < 1e-3
        yaw = math.atan2(2 * (q.q1 * q.q4 + q.q2 * q.q3), 1 - 2 * (q.q3 ** 2 + q.q4 ** 2))
        assert abs(math.remainder(yaw - a.yaw, 2 * math.pi)) < 0.02


# 7. SYS_STATUS GPS bits (is_local_position_ok does not flap) ----------------------

def test_07_sys_status_gps_bits_and_local_position_ok_steady():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
            s = gcs.wait("SYS_STATUS", sysid=1, timeout=3)
            assert s is not None
            gps = mavlink.MAV_SYS_STATUS_SENSOR_GPS
            assert s.onboard_control_sensors_present & gps and s.onboard_control_sensors_enabled & gps \
                and s.onboard_control_sensors_health & gps, f"SYS_STATUS GPS bits: {s}"
            for bit in (1, 2, 4):  # gyro, accel, mag
                assert s.onboard_control_sensors_present & bit and s.onboard_control_sensors_health & bit
            prearm = mavlink.MAV_SYS_STATUS_PREARM_CHECK
            assert s.onboard_control_sensors_present & prearm and s.onboard_control_sensors_health & prearm
            gcs.close()
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                tel = TelemetryAsync(system)
                assert await first(tel.subscribe_health, lambda h: h.is_local_position_ok, 5) is not None
                bad = await first(tel.subscribe_health, lambda h: not h.is_local_position_ok, 3.5)
                assert bad is None, "is_local_position_ok flapped to False (SYS_STATUS overwrote it)"
    run(body())


# 8. The offboard watchdog ----------------------------------------------------

def test_08_offboard_shows_in_the_heartbeat_right_after_the_ack():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        take_off(gcs, 1, 3.0)
        # Without a setpoint stream PX4 refuses OFFBOARD.
        r = gcs.set_mode_px4(1, PX4_OFFBOARD, 0)
        assert r == TEMP_REJECTED, f"OFFBOARD without setpoints: {r}, expected TEMPORARILY_REJECTED"
        with SetpointStream(gcs, 1, 0.0, 0.0, -3.0, hz=20):
            gcs.collect("HEARTBEAT", 1.0)
            # A loaded machine can delay the stream's first datagrams: the
            # vehicle may answer TEMPORARILY_REJECTED until one has arrived.
            results = []
            for _ in range(3):
                results.append(gcs.set_mode_px4(1, PX4_OFFBOARD, 0))
                if results[-1] != TEMP_REJECTED:
                    break
                gcs.collect("HEARTBEAT", 1.0)
            assert results[-1] == ACCEPTED, f"OFFBOARD with a 20 Hz stream: {results}"
            hb = gcs.heartbeat(1, timeout=1.5)
            assert hb is not None and px4_mode(hb.custom_mode) == (PX4_OFFBOARD, 0), (
                f"first heartbeat after the ACK shows {hb and hex(hb.custom_mode)}, expected OFFBOARD 0x00060000")
        # Stream stopped: PX4 falls back to Hold after COM_OF_LOSS_T (1 s).
        hb = gcs.heartbeat(1, cond=lambda h: px4_mode(h.custom_mode) != (PX4_OFFBOARD, 0), timeout=4)
        assert hb is not None and px4_mode(hb.custom_mode) == (PX4_AUTO, PX4_SUB_LOITER), (
            f"after the stream stopped: {hb and hex(hb.custom_mode)}, expected AUTO.LOITER")


def test_08b_mavsdk_offboard_stays_active():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel, off = ActionAsync(system), TelemetryAsync(system), OffboardAsync(system)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
                await act.arm()
                await act.takeoff()
                assert await first(tel.subscribe_position, lambda p: p.relative_altitude_m > 1.5, 20) is not None
                await off.set_position_ned(PositionNedYaw(0, 0, -3, 0))
                await off.start()
                await asyncio.sleep(5)  # longer than MAVSDK's 3 s watchdog
                assert await off.is_active(), "MAVSDK stopped offboard: the heartbeat never showed OFFBOARD"
                assert await tel.flight_mode() == FlightMode.OFFBOARD
                await off.stop()
    run(body())


# 12. arm_force() is kill ------------------------------------------------------

def test_12_arm_force_is_kill_and_does_not_arm():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel = ActionAsync(system), TelemetryAsync(system)
                assert await first(tel.subscribe_armed, lambda a: not a, 3) is False
                await act.arm_force()  # CL 400 p1=0 p2=21196 on the wire
                assert await first(tel.subscribe_armed, lambda a: a, 2.5) is None, "arm_force() armed the vehicle"
                # In the air it is a kill: disarms at once.
                await act.arm()
                await act.takeoff()
                assert await first(tel.subscribe_position, lambda p: p.relative_altitude_m > 1.5, 20) is not None
                await act.arm_force()
                assert await first(tel.subscribe_armed, lambda a: not a, 3) is False, "arm_force() in the air did not kill"
    run(body())


# 14. Takeoff p7 semantics --------------------------------------------------------

@pytest.mark.parametrize("case", ["nan-uses-MIS_TAKEOFF_ALT", "relative", "px4-amsl"])
def test_14_takeoff_p7_semantics(case):
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        if case.startswith("nan"):
            pv = set_param(gcs, 1, "MIS_TAKEOFF_ALT", 3.5, mavlink.MAV_PARAM_TYPE_REAL32)
            assert pv is not None and pv.get_type() == "PARAM_VALUE" and pv.param_value == 3.5, f"PARAM_SET echo {pv}"
            p7, want = NAN, 3.5
        elif case == "relative":
            p7, want = 4.0, 4.0       # MAVProxy `takeoff 4`
        else:
            p7, want = HOME_AMSL + 6.0, 6.0
        assert gcs.arm(1) == ACCEPTED
        assert gcs.command_result(1, mavlink.MAV_CMD_NAV_TAKEOFF, (NAN, NAN, NAN, NAN, NAN, NAN, p7)) == ACCEPTED
        msg, used = gcs.wait_position(1, (None, None, -want), tol=0.3, max_speed=0.3, sim_timeout=20)
        assert used is not None, f"takeoff p7={p7}: expected to settle at {want} m, last z={msg and msg.z}"


# 16. Param int encoding by flavour ----------------------------------------------------

def test_16_param_int_bytewise_under_px4():
    with start_fleet(["--fleet", "quad:2"]) as fleet, api(fleet, 1) as gcs:
        pv = read_param(gcs, 2, "MAV_SYS_ID")
        assert pv is not None and pv.get_type() == "PARAM_VALUE", f"MAV_SYS_ID: {pv}"
        assert pv.param_type == mavlink.MAV_PARAM_TYPE_INT32, f"type {pv.param_type}, expected INT32 (6)"
        assert decode_bytewise_int(pv.param_value) == 2, (
            f"MAV_SYS_ID value {pv.param_value!r}: bytewise int {decode_bytewise_int(pv.param_value)}, expected 2")
        echo = set_param(gcs, 2, "SYS_FAILURE_EN", encode_bytewise_int(1), mavlink.MAV_PARAM_TYPE_INT32)
        assert echo is not None and echo.get_type() == "PARAM_VALUE", f"SYS_FAILURE_EN set: {echo}"
        assert echo.param_type == mavlink.MAV_PARAM_TYPE_INT32
        assert struct.pack("<f", echo.param_value) == struct.pack("<i", 1), f"echo value {echo.param_value!r}"


def test_16_param_int_c_cast_under_ardupilot():
    with start_fleet(scenario=APM_QUAD) as fleet, api(fleet) as gcs:
        pv = read_param(gcs, 1, "SYSID_THISMAV")
        assert pv is not None and pv.get_type() == "PARAM_VALUE", f"SYSID_THISMAV: {pv}"
        assert pv.param_type in (mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_INT32)
        assert pv.param_value == 1.0, f"SYSID_THISMAV value {pv.param_value!r}, expected 1.0 (C-cast)"
        ac = read_param(gcs, 1, "ARMING_CHECK")
        assert ac is not None and ac.get_type() == "PARAM_VALUE", f"ARMING_CHECK: {ac}"
        assert ac.param_value == float(int(ac.param_value)) and ac.param_value != 0, f"ARMING_CHECK {ac.param_value!r}"
        echo = set_param(gcs, 1, "ARMING_CHECK", ac.param_value, ac.param_type)
        assert echo is not None and echo.get_type() == "PARAM_VALUE"
        assert (echo.param_type, echo.param_value) == (ac.param_type, ac.param_value), f"echo {echo}"


def test_16_mavsdk_set_param_int_under_ardupilot():
    async def body():
        with start_fleet(scenario=APM_QUAD) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                par = ParamAsync(system)
                assert await par.get_param_int("SYSID_THISMAV") == 1
                old = await par.get_param_int("ARMING_CHECK")
                await par.set_param_int("ARMING_CHECK", old)
                assert await par.get_param_int("ARMING_CHECK") == old
    run(body())


# 17. PARAM_REQUEST_READ by index, PARAM_ERROR for unknown names --------------------

def test_17_param_request_read_by_index():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        first_pv = read_param(gcs, 1, index=0)
        assert first_pv is not None and first_pv.get_type() == "PARAM_VALUE", f"index 0: {first_pv}"
        count = first_pv.param_count
        assert count >= 4, f"param_count {count}"
        names = {}
        for i in sorted({0, 1, count // 2, count - 1}):
            pv = read_param(gcs, 1, index=i)
            assert pv is not None and pv.get_type() == "PARAM_VALUE", f"index {i}: {pv}"
            assert pv.param_index == i and pv.param_count == count
            names[i] = pv.param_id
        assert len(set(names.values())) == len(names), f"indices share names: {names}"
        for i, n in names.items():
            pv = read_param(gcs, 1, n)
            assert pv is not None and pv.param_index == i, f"{n} by name has index {pv and pv.param_index}, by index {i}"
        # The whole list: indices 0..count-1, unique.
        with gcs.lock:
            gcs.m.mav.param_request_list_send(1, 1)
        seen = {}
        deadline = time.monotonic() + 5
        while len(seen) < count and time.monotonic() < deadline:
            pv = gcs.wait("PARAM_VALUE", sysid=1, timeout=deadline - time.monotonic())
            if pv is not None:
                seen[pv.param_index] = pv.param_id
        assert sorted(seen) == list(range(count)), f"PARAM_REQUEST_LIST gave indices {sorted(seen)}"


def test_17_param_error_for_unknown_names():
    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
            err = read_param(gcs, 1, "NO_SUCH_PARAM")
            assert err is not None and err.get_type() == "PARAM_ERROR", f"read of an unknown name: {err}"
            assert err.error == mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST and err.param_id == "NO_SUCH_PARAM"
            err = set_param(gcs, 1, "NO_SUCH_PARAM", 1.0, mavlink.MAV_PARAM_TYPE_REAL32)
            assert err is not None and err.get_type() == "PARAM_ERROR", f"set of an unknown name: {err}"
            gcs.close()
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                par = ParamAsync(system)
                t0 = time.monotonic()
                with pytest.raises(ParamError) as e:
                    await par.get_param_float("NO_SUCH_PARAM")
                assert e.value.result == ParamResult.DOES_NOT_EXIST, f"MAVSDK said {e.value}"
                assert time.monotonic() - t0 < 2.5, "MAVSDK waited for its timeout: no PARAM_ERROR"
    run(body())


# 18. Target filtering with several vehicles on one port --------------------------

def test_18_mavsdk_on_a_shared_port_arms_only_its_target():
    async def body():
        with start_fleet(["--fleet", "quad:3"]) as fleet:
            async with mavsdk_gcs(f"udpin://127.0.0.1:{fleet.vehicles[0].gcs_remote}") as m:
                systems = {}
                for _ in range(100):
                    for s in await m.get_systems():
                        if await s.has_autopilot():
                            systems[await s.get_system_id()] = s
                    if len(systems) == 3:
                        break
                    await asyncio.sleep(0.1)
                assert sorted(systems) == [1, 2, 3], f"systems on the shared port: {sorted(systems)}"
                await ActionAsync(systems[2]).arm()
                assert await first(TelemetryAsync(systems[2]).subscribe_armed, lambda a: a, 3) is True
                # The next heartbeat of each vehicle, sent after the arm.
                armed = {i: await first(TelemetryAsync(s).subscribe_armed, timeout=3) for i, s in systems.items()}
                assert armed == {1: False, 2: True, 3: False}, f"armed states after arming 2: {armed}"
    run(body())


# 19. pymavlink udpout and MAVLink 2 from the first byte ---------------------------

def test_19_pymavlink_udpout_client_that_sends_first_is_answered():
    with start_fleet(["--fleet", "quad:2"]) as fleet:
        v = fleet.vehicles[1]
        for port in (v.gcs_local, v.api_local):
            with Gcs(f"udpout:127.0.0.1:{port}") as gcs:
                gcs.send_heartbeat()
                hb = gcs.wait("HEARTBEAT", compid=1, timeout=3)
                assert hb is not None, f"udpout to {port}: no heartbeat after the client's first heartbeat"
                assert hb.get_srcSystem() == 2
                assert gcs.arm(2) == ACCEPTED, f"udpout to {port}: arm not ACCEPTED"
                assert gcs.disarm(2) == ACCEPTED


def test_19_mavlink2_from_the_first_byte_and_v1_accepted():
    # The client binds first; the fleet is told its port.
    with udp_socket() as api_in:
        with start_fleet(["--fleet", "quad:1"], api_remote=api_in.getsockname()[1]) as fleet:
            frames = []
            while len(frames) < 30:
                d = recv_any(api_in, 3)
                assert d is not None, "the vehicle stopped streaming to its API remote"
                frames.append(d)
            assert all(f[0] == 0xFD for f in frames), (
                f"not MAVLink 2 from the first datagram: first bytes {[hex(f[0]) for f in frames[:10]]}")
            # A MAVLink 1 client (pymavlink udpout's first packets) is understood and answered in v2.
            mav = mavlink.MAVLink(None, srcSystem=250, srcComponent=191)
            with udp_socket() as v1:
                v1.sendto(mav.heartbeat_encode(6, 8, 0, 0, 0).pack(mav, force_mavlink1=True),
                          ("127.0.0.1", fleet.vehicles[0].gcs_local))
                first_back = recv_any(v1, 3)
                assert first_back is not None, "no answer to a MAVLink 1 heartbeat"
                assert first_back[0] == 0xFD, f"answered a v1 client with 0x{first_back[0]:02x}"
                v1.sendto(mav.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
                          .pack(mav, force_mavlink1=True), ("127.0.0.1", fleet.vehicles[0].gcs_local))
                parser = mavlink.MAVLink(None)
                parser.robust_parsing = True
                deadline = time.monotonic() + 3
                ack = None
                while ack is None and time.monotonic() < deadline:
                    d = recv_any(v1, 0.5)
                    for m in (parser.parse_buffer(d) or []) if d else []:
                        if m.get_type() == "COMMAND_ACK" and m.command == 400:
                            ack = m
                assert ack is not None and ack.result == ACCEPTED, f"v1 COMMAND_LONG arm: {ack}"


# 9–11. Missions: REQUEST_INT, frames, MISSION_SET_CURRENT ----------------------------

M_PER_DEG_LAT = 111_320.0
HOME_LAT, HOME_LON = 47.397742, 8.545594


def upload(gcs: Gcs, sysid: int, items, timeout: float = 5.0):
    """Uploads `items` (frame, command, p1..p4, lat_deg, lon_deg, z) as
    MISSION_ITEM_INT, answering the vehicle's requests. Returns (request
    message types seen, MISSION_ACK or None)."""
    with gcs.lock:
        gcs.m.mav.mission_count_send(sysid, 1, len(items), mavlink.MAV_MISSION_TYPE_MISSION)
    kinds = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = gcs.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), sysid=sysid,
                     timeout=deadline - time.monotonic())
        if m is None:
            break
        if m.get_type() == "MISSION_ACK":
            return kinds, m
        kinds.append(m.get_type())
        frame, cmd, p1, p2, p3, p4, lat, lon, z = items[m.seq]
        with gcs.lock:
            gcs.m.mav.mission_item_int_send(sysid, 1, m.seq, frame, cmd, int(m.seq == 0), 1, p1, p2, p3, p4,
                                            int(round(lat * 1e7)), int(round(lon * 1e7)), z,
                                            mavlink.MAV_MISSION_TYPE_MISSION)
    return kinds, None


def download(gcs: Gcs, sysid: int, timeout: float = 5.0):
    with gcs.lock:
        gcs.m.mav.mission_request_list_send(sysid, 1, mavlink.MAV_MISSION_TYPE_MISSION)
    cnt = gcs.wait("MISSION_COUNT", sysid=sysid, timeout=timeout)
    assert cnt is not None, "no MISSION_COUNT for MISSION_REQUEST_LIST"
    out = []
    for seq in range(cnt.count):
        with gcs.lock:
            gcs.m.mav.mission_request_int_send(sysid, 1, seq, mavlink.MAV_MISSION_TYPE_MISSION)
        it = gcs.wait("MISSION_ITEM_INT", cond=lambda m: m.seq == seq, sysid=sysid, timeout=timeout)
        assert it is not None, f"no MISSION_ITEM_INT {seq}"
        out.append(it)
    with gcs.lock:
        gcs.m.mav.mission_ack_send(sysid, 1, mavlink.MAV_MISSION_ACCEPTED, mavlink.MAV_MISSION_TYPE_MISSION)
    return out


def test_09_10_mission_upload_requests_int_and_keeps_frames():
    """The vehicle requests items with MISSION_REQUEST_INT (never the legacy
    40, which kills MAVSDK uploads on PX4) and keeps frames 0/3/5/6, with x/y
    in degE7 in all of them."""
    n = 5.0 / M_PER_DEG_LAT
    WP = mavlink.MAV_CMD_NAV_WAYPOINT
    items = [
        (mavlink.MAV_FRAME_GLOBAL, WP, 0, 1, 0, NAN, HOME_LAT + n, HOME_LON, HOME_AMSL + 5),
        (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, WP, 0, 1, 0, NAN, HOME_LAT + 2 * n, HOME_LON, 5),
        (mavlink.MAV_FRAME_GLOBAL_INT, WP, 0, 1, 0, NAN, HOME_LAT + 3 * n, HOME_LON, HOME_AMSL + 5),
        (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, WP, 0, 1, 0, NAN, HOME_LAT + 4 * n, HOME_LON, 5),
    ]
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        kinds, ack = upload(gcs, 1, items)
        assert kinds and set(kinds) == {"MISSION_REQUEST_INT"}, f"the vehicle requested items with {kinds}"
        assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED, f"MISSION_ACK {ack}"
        got = download(gcs, 1)
        assert [(i.frame, i.command) for i in got] == [(f, c) for f, c, *_ in items]
        for it, (_, _, _, _, _, _, lat, lon, z) in zip(got, items):
            assert abs(it.x - lat * 1e7) <= 1 and abs(it.y - lon * 1e7) <= 1 and abs(it.z - z) < 1e-3, f"item {it}"
        cur = gcs.wait("MISSION_CURRENT", cond=lambda c: c.total == len(items), sysid=1, timeout=3)
        assert cur is not None, f"no MISSION_CURRENT with total = {len(items)}: last {gcs.last.get((1, 'MISSION_CURRENT'))}"


def test_11_mission_set_current_out_of_range_gets_invalid_sequence():
    WP, REL = mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    items = [(REL, WP, 0, 1, 0, NAN, HOME_LAT + k * 1e-4, HOME_LON, 5) for k in (1, 2)]
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        _, ack = upload(gcs, 1, items)
        assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED, f"upload: {ack}"
        with gcs.lock:
            gcs.m.mav.mission_set_current_send(1, 1, 1)
        cur = gcs.wait("MISSION_CURRENT", cond=lambda c: c.seq == 1, sysid=1, timeout=2)
        assert cur is not None, "MISSION_SET_CURRENT 1 not confirmed by MISSION_CURRENT seq 1"
        with gcs.lock:
            gcs.m.mav.mission_set_current_send(1, 1, 7)
        nak = gcs.wait("MISSION_ACK", sysid=1, timeout=2)
        assert nak is not None and nak.type == mavlink.MAV_MISSION_INVALID_SEQUENCE, f"seq 7 of 2: {nak}"
        wrong = gcs.wait("MISSION_CURRENT", cond=lambda c: c.seq not in (1,), sysid=1, timeout=1.5)
        assert wrong is None, f"an out-of-range MISSION_SET_CURRENT changed MISSION_CURRENT: {wrong}"


def test_09_mavsdk_mission_upload_download_and_fly():
    from mavsdk.asyncio.plugins.mission import MissionAsync
    from mavsdk.plugins.mission import MissionItem, MissionPlan

    async def body():
        with start_fleet(["--fleet", "quad:1"]) as fleet:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                mis, act, tel = MissionAsync(system), ActionAsync(system), TelemetryAsync(system)
                n = 6.0 / M_PER_DEG_LAT
                plan = MissionPlan([MissionItem(latitude_deg=HOME_LAT + n, longitude_deg=HOME_LON, relative_altitude_m=4.0,
                                                is_fly_through=True),
                                    MissionItem(latitude_deg=HOME_LAT + 2 * n, longitude_deg=HOME_LON, relative_altitude_m=4.0,
                                                is_fly_through=False)])
                await mis.upload_mission(plan)
                back = await mis.download_mission()
                assert len(back.mission_items) == 2
                assert abs(back.mission_items[1].latitude_deg - (HOME_LAT + 2 * n)) < 1e-7
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
                await act.arm()
                await act.takeoff()
                assert await first(tel.subscribe_position, lambda p: p.relative_altitude_m > 1.5, 20) is not None
                await mis.start_mission()
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.MISSION, 3) == FlightMode.MISSION
                p = await first(mis.subscribe_mission_progress, lambda p: p.current == p.total == 2, 45)
                assert p is not None, f"mission progress never reached 2/2: {await mis.mission_progress()}"
                fin = False
                for _ in range(100):
                    fin = await mis.is_mission_finished()
                    if fin:
                        break
                    await asyncio.sleep(0.2)
                assert fin, "is_mission_finished() stays False (MISSION_CURRENT mission_state COMPLETE?)"
                pos = await tel.position()
                d = math.hypot((pos.latitude_deg - HOME_LAT - 2 * n) * M_PER_DEG_LAT,
                               (pos.longitude_deg - HOME_LON) * M_PER_DEG_LAT * math.cos(math.radians(HOME_LAT)))
                assert d < 1.0 and abs(pos.relative_altitude_m - 4.0) < 0.5, f"ended {d:.2f} m from the last item, {pos}"
    run(body(), timeout=120)


# 10. DO_REPOSITION frames: 0 = AMSL, 3 = relative --------------------------------------

def test_10_do_reposition_frame_0_amsl_and_3_relative():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        take_off(gcs, 1, 3.0)
        for frame, z, want in ((mavlink.MAV_FRAME_GLOBAL, HOME_AMSL + 6.0, 6.0),
                               (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, 4.0, 4.0)):
            with gcs.lock:
                gcs.m.mav.command_int_send(1, 1, frame, mavlink.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, NAN,
                                           int(HOME_LAT * 1e7), int(HOME_LON * 1e7), z)
            ack = gcs.wait("COMMAND_ACK", cond=lambda a: a.command == mavlink.MAV_CMD_DO_REPOSITION, sysid=1, timeout=3)
            assert ack is not None and ack.result == ACCEPTED, f"DO_REPOSITION frame {frame}: {ack}"
            msg, used = gcs.wait_position(1, (0.0, 0.0, -want), tol=0.5, max_speed=0.3, sim_timeout=20)
            assert used is not None, f"DO_REPOSITION frame {frame} z={z}: expected {want} m above home, got {msg}"


# 13 and 15. ArduPilot copter: hold = BRAKE, GUIDED shows as OFFBOARD ---------------------

def test_13_15_ardupilot_copter_hold_is_brake_guided_is_offboard():
    async def body():
        # MAVSDK owns the API port; pymavlink watches the GCS link.
        with start_fleet(scenario=APM_QUAD) as fleet, \
                Gcs(f"udpin:127.0.0.1:{fleet.vehicles[0].gcs_remote}") as gcs:
            async with drone_on(fleet.vehicles[0].api_remote) as (_, system):
                act, tel = ActionAsync(system), TelemetryAsync(system)
                assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
                await act.set_takeoff_altitude(3.0)
                await act.arm()
                await act.takeoff()  # DO_SET_MODE 4 (GUIDED), then CL 22 p7 = 3 (relative)
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.OFFBOARD, 5) == FlightMode.OFFBOARD, \
                    "copter GUIDED (4) did not show as OFFBOARD"
                p = await first(tel.subscribe_position, lambda p: abs(p.relative_altitude_m - 3.0) < 0.3, 20)
                assert p is not None, f"APM takeoff p7=3 (relative): {await tel.position()}"
                await act.hold()  # DO_SET_MODE 17 (BRAKE)
                assert await first(tel.subscribe_flight_mode, lambda m: m == FlightMode.HOLD, 5) == FlightMode.HOLD
                gcs.drain()
                hb = gcs.heartbeat(1, cond=lambda h: h.custom_mode == 17, timeout=3)
                assert hb is not None, "heartbeat custom_mode is not 17 (BRAKE) after hold()"
    run(body())


# 20. MAVFTP NAK so MAVProxy falls back to PARAM_REQUEST_LIST at once ---------------------

def test_20_mavftp_open_is_nakked_file_not_found():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        path = b"@PARAM/param.pck?withdefaults=1"
        # seq u16, session u8, opcode u8 (4 = OpenFileRO), size u8, req_opcode u8, burst u8, pad u8, offset u32, data
        payload = struct.pack("<HBBBBBBI", 7, 0, 4, len(path), 0, 0, 0, 0) + path
        payload += bytes(251 - len(payload))
        with gcs.lock:
            gcs.m.mav.file_transfer_protocol_send(0, 1, 1, list(payload))
        ans = gcs.wait("FILE_TRANSFER_PROTOCOL", sysid=1, timeout=2)
        assert ans is not None, "no FILE_TRANSFER_PROTOCOL answer to OpenFileRO"
        b = bytes(ans.payload)
        seq, session, opcode, size, req_opcode = struct.unpack("<HBBBB", b[:6])
        assert opcode == 129 and req_opcode == 4, f"opcode {opcode} req_opcode {req_opcode}, expected NAK 129 for 4"
        assert size >= 1 and b[12] == 10, f"NAK error {b[12]}, expected FileNotFound (10)"


# §0 checklist 6: the streams MAVSDK needs, and SET_MESSAGE_INTERVAL honoured ----------

def test_00_default_streams_and_set_message_interval():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api(fleet) as gcs:
        need = ["HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE",
                "ATTITUDE_QUATERNION", "GPS_RAW_INT", "EXTENDED_SYS_STATE", "BATTERY_STATUS", "HOME_POSITION"]
        seen = set()
        deadline = time.monotonic() + 4
        while time.monotonic() < deadline and not set(need) <= seen:
            m = gcs.recv(0.1)
            if m is not None and m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
                seen.add(m.get_type())
        assert set(need) <= seen, f"missing streams: {sorted(set(need) - seen)}"
        # GLOBAL_POSITION_INT at 5 Hz (200 000 µs), measured in simulated time.
        r = gcs.command_result(1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                               (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 200000, NAN, NAN, NAN, NAN, NAN))
        assert r == ACCEPTED, f"SET_MESSAGE_INTERVAL: {r}"
        gcs.collect("GLOBAL_POSITION_INT", 0.5)
        msgs = [m for m in gcs.collect("GLOBAL_POSITION_INT", 3.0) if m.get_srcSystem() == 1]
        assert len(msgs) >= 5, f"{len(msgs)} GLOBAL_POSITION_INT in 3 s"
        span = (msgs[-1].time_boot_ms - msgs[0].time_boot_ms) / 1000.0
        rate = (len(msgs) - 1) / span
        assert 4.0 <= rate <= 6.0, f"GLOBAL_POSITION_INT at {rate:.1f} Hz (simulated), expected 5 ± 1"
        # Interval −1 stops it.
        assert gcs.command_result(1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                  (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, -1, NAN, NAN, NAN, NAN, NAN)) == ACCEPTED
        gcs.collect("GLOBAL_POSITION_INT", 0.5)
        assert not [m for m in gcs.collect("GLOBAL_POSITION_INT", 1.5) if m.get_srcSystem() == 1], "interval -1 did not stop it"
