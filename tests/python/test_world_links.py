"""MAVLink links on an in-process World (`links=[…]`): lockstep, the linked
vehicles answer pymavlink between the steps Python takes.

- The chosen vehicle binds its two links on ports the OS picks
  (`ports="os"`); the others bind nothing.
- pymavlink hears its HEARTBEAT (the right system ID and MAV_TYPE), arms
  it with COMMAND_LONG (ACK ACCEPTED, and the World's state says armed),
  gets UNSUPPORTED for a command no vehicle knows, and reads back a
  parameter it set.
- After a takeoff commanded from Python, the LOCAL_POSITION_NED the link
  streams agrees with the World's truth within 0.1 m, 10 m up within
  0.5 m.
- MAVSDK (4.x), in a thread, arms and takes off a linked vehicle while
  the test steps the World at about real time; the World agrees.
- Bad `links`/`ports` values are refused with an error that names them.
"""
from __future__ import annotations

import time

import pytest

np = pytest.importorskip("numpy", reason="mavswarm.World needs numpy (tests/python/requirements.txt)")
try:
    import mavswarm.world as mw
except ImportError as e:  # the source tree without the built module
    pytest.skip(f"mavswarm._world is not built or installed: {e}", allow_module_level=True)
from pymavlink import mavutil

World = mw.World
M = mavutil.mavlink
# Bounds on the waits (wall time, generous): a reply comes within a tick or
# two of the datagram reaching the vehicle's socket.
WAIT_S = 20.0


def step_until(w: World, gcs, pred, ticks: int = 5):
    """Steps the world `ticks` at a time, draining what the link sent,
    until `pred(msg)` holds for a message; returns it."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        w.step(ticks)
        while (m := gcs.recv_match(blocking=False)) is not None:
            if m.get_type() != "BAD_DATA" and pred(m):
                return m
    raise AssertionError("no matching message while stepping")


@pytest.fixture
def linked():
    w = World(fleet=["quad:2"], seed=1, links=[1], ports="os")
    (p,) = w.link_ports()
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{p['api_local'][1]}", source_system=245,
                                     source_component=190)
    yield w, gcs, p
    gcs.close()


def drain(gcs) -> None:
    """Reads and drops what the link has sent so far."""
    time.sleep(0.2)
    while gcs.recv_match(blocking=False) is not None:
        pass


def hello(w: World, gcs) -> None:
    """The vehicle streams to a peer once it has heard from it."""
    gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    step_until(w, gcs, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1)


def command(w: World, gcs, cmd: int, *params: float):
    p = list(params) + [0.0] * (7 - len(params))
    gcs.mav.command_long_send(1, 1, cmd, 0, *p)
    return step_until(w, gcs, lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd)


def test_only_chosen_vehicles_are_linked(linked):
    w, _, p = linked
    assert p["sysid"] == 1
    assert p["api_local"][1] > 0 and p["gcs_local"][1] > 0
    assert p["api_local"][1] != p["gcs_local"][1]
    assert p["api_remote"][1] == 0 and p["gcs_remote"][1] == 0  # no fixed remote
    assert World(fleet=["quad:2"]).link_ports() == []


def test_pymavlink_flies_a_linked_vehicle_while_python_steps(linked):
    w, gcs, _ = linked
    gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = step_until(w, gcs, lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1)
    assert hb.type == M.MAV_TYPE_QUADROTOR
    assert hb.autopilot == M.MAV_AUTOPILOT_PX4
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED

    ack = command(w, gcs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    st = w.state()
    assert st["armed"][st["sysid"] == 1].tolist() == [True]
    assert st["armed"][st["sysid"] == 2].tolist() == [False]
    # A command no vehicle knows: UNSUPPORTED, as the binary answers it.
    assert command(w, gcs, 31999).result == M.MAV_RESULT_UNSUPPORTED

    w.takeoff([1], alt_m=10.0)
    w.run_until(w.time_s + 15.0)
    drain(gcs)  # what the link sent on the way up
    lp = step_until(w, gcs, lambda m: m.get_type() == "LOCAL_POSITION_NED", ticks=1)
    st = w.state()
    pos = st["position_ned_m"][st["sysid"] == 1][0]
    # The message left after the last tick: the same state, to the
    # message's float32.
    assert abs(lp.z - pos[2]) < 0.1 and abs(lp.x - pos[0]) < 0.1 and abs(lp.y - pos[1]) < 0.1
    assert abs(-lp.z - 10.0) < 0.5


def test_parameters_over_the_link(linked):
    w, gcs, _ = linked
    hello(w, gcs)
    gcs.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 7.5, M.MAV_PARAM_TYPE_REAL32)
    v = step_until(w, gcs, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "MIS_TAKEOFF_ALT")
    assert v.param_value == pytest.approx(7.5)
    gcs.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    v = step_until(w, gcs, lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "MIS_TAKEOFF_ALT")
    assert v.param_value == pytest.approx(7.5)


def test_reset_keeps_the_links(linked):
    w, gcs, p = linked
    hello(w, gcs)
    assert command(w, gcs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == M.MAV_RESULT_ACCEPTED
    w.reset(seed=2)
    assert w.link_ports() == [p]
    st = w.state()
    assert not st["armed"].any()
    # The new vehicle answers on the same sockets.
    assert command(w, gcs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == M.MAV_RESULT_ACCEPTED


def test_bad_links_and_ports_are_refused():
    with pytest.raises(KeyError, match="links: no vehicle with sysid 9"):
        World(fleet=["quad:2"], links=[9], ports="os")
    with pytest.raises(ValueError, match="ports: expected"):
        World(fleet=["quad:2"], links=[1], ports="any")


def test_mavsdk_takes_off_a_linked_vehicle_while_python_steps():
    """MAVSDK (4.x) in a thread arms and takes off vehicle 1 of a World,
    while this thread steps it at about real time (the pacing is the
    test's, not something it asserts): in air, settled above 1 m, and the
    World's truth shows the same height within 0.2 m."""
    import asyncio
    import threading

    pytest.importorskip("mavsdk.asyncio", reason="MAVSDK 4.x (tests/python/requirements.txt)")
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk_util import first, mavsdk_gcs

    w = World(fleet=["quad:2"], seed=1, links=[1], ports="os")
    (p,) = w.link_ports()
    result: dict = {}

    async def body():
        async with mavsdk_gcs(f"udpout://127.0.0.1:{p['api_local'][1]}") as m:
            system = await m.first_autopilot(timeout_s=20.0)
            assert system is not None, "MAVSDK found no autopilot"
            act, tel = ActionAsync(system), TelemetryAsync(system)
            assert await first(tel.subscribe_health, lambda h: h.is_armable, 10) is not None
            await act.arm()
            await act.takeoff()
            assert await first(tel.subscribe_in_air, lambda a: a, 10) is True
            pv = await first(tel.subscribe_position_velocity_ned,
                             lambda pv: pv.position.down_m < -1.0 and abs(pv.velocity.down_m_s) < 0.1, 25)
            assert pv is not None, "takeoff did not settle above 1 m"
            result["down_m"] = pv.position.down_m

    def client():
        try:
            asyncio.run(asyncio.wait_for(body(), 90))
        except BaseException as e:  # noqa: BLE001 (handed to the main thread)
            result["error"] = e

    t = threading.Thread(target=client, daemon=True)
    t.start()
    start = time.monotonic()
    while t.is_alive() and time.monotonic() - start < 100:
        w.step(5)  # 20 ms simulated, then about 20 ms of wall time
        time.sleep(max(0.0, start + w.time_s - time.monotonic()))
    t.join(5)
    if "error" in result:
        raise result["error"]
    st = w.state()
    mine = st[st["sysid"] == 1][0]
    assert mine["armed"] and mine["landed"] == "in_air"
    assert abs(mine["position_ned_m"][2] - result["down_m"]) < 0.2
    assert not st[st["sysid"] == 2][0]["armed"]
