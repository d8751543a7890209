"""The data-link (GCS heartbeat) loss failsafe against the real binary at
--speed 10, with pymavlink as the ground station on the GCS link:

(a) PX4 flavor, NAV_DLL_ACT = 2 (Return), COM_DL_LOSS_T = 5: heartbeating
    at 1 Hz of wall time (one heartbeat per 10 s of simulated time), a quad
    holds for 60 s of simulated time without leaving Hold; once the client
    stops heartbeating it switches to Return and says "Data link lost";
    heartbeats back, it says "Data link regained" and stays in Return.
(b) ArduPilot flavor, FS_GCS_ENABLE = 1 (RTL), FS_GCS_TIMEOUT = 5: the same,
    with RTL = copter mode 6.

No timing assertions: every wait is for a condition with a generous wall
timeout. Ports: the OS picks them.
"""

from __future__ import annotations

import math
import time

from pymavlink import mavutil

from conftest import start_fleet
from helpers import GCS_COMPID, GCS_SYSID, MODE_FLAG_ARMED, decode_bytewise_int, encode_bytewise_int, px4_mode

MAV = mavutil.mavlink
HOME_AMSL = 488.0
PX4_HOLD = (4, 3)  # AUTO.LOITER
PX4_RTL = (4, 5)  # AUTO.RTL
COPTER_BRAKE = 17
COPTER_GUIDED = 4
COPTER_RTL = 6


class GcsLink:
    """A pymavlink GCS on the vehicle's GCS remote port that heartbeats at
    1 Hz of wall time (while `heartbeating`) whenever it pumps messages,
    and keeps every STATUSTEXT."""

    def __init__(self, port: int, sysid: int):
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=GCS_SYSID, source_component=GCS_COMPID
        )
        self.sysid = sysid
        self.heartbeating = True
        self.next_heartbeat = 0.0
        self.texts: list[str] = []

    def close(self) -> None:
        self.conn.close()

    def pump(self, timeout: float = 0.05):
        """Sends a GCS heartbeat when one is due, then returns the next
        message from the vehicle (or None)."""
        now = time.monotonic()
        # (udpin: sent to every address the vehicle streamed from so far.)
        if self.heartbeating and now >= self.next_heartbeat and self.conn.clients:
            self.conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self.next_heartbeat = now + 1.0
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is None or m.get_srcSystem() != self.sysid:
            return None
        if m.get_type() == "STATUSTEXT":
            self.texts.append(m.text)
        return m

    def wait(self, pred, timeout: float, what: str, types: tuple[str, ...] | None = None):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.pump()
            if m is not None and (types is None or m.get_type() in types) and pred(m):
                return m
        raise AssertionError(f"timed out waiting for {what}; texts {self.texts}")

    def heartbeat(self, pred=lambda h: True, timeout: float = 30.0, what: str = "a heartbeat"):
        return self.wait(lambda m: m.get_srcComponent() == 1 and pred(m), timeout, what, ("HEARTBEAT",))

    def command(self, cmd: int, *params: float) -> int:
        """COMMAND_LONG, resent every 0.5 s until its ACK arrives (at
        --speed 10 the telemetry flood can drop one)."""
        p = list(params) + [0.0] * (7 - len(params))
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            self.conn.mav.command_long_send(self.sysid, 1, cmd, 0, *p)
            resend = time.monotonic() + 0.5
            while time.monotonic() < resend:
                m = self.pump()
                if m is not None and m.get_type() == "COMMAND_ACK" and m.command == cmd:
                    return m.result
        raise AssertionError(f"no ACK of command {cmd}")

    def param(self, name: str, value: float | None = None, ptype: int = MAV.MAV_PARAM_TYPE_REAL32):
        """PARAM_SET (or PARAM_REQUEST_READ when `value` is None), resent
        until the PARAM_VALUE of `name` arrives; returns it."""
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if value is None:
                self.conn.mav.param_request_read_send(self.sysid, 1, name.encode(), -1)
            else:
                self.conn.mav.param_set_send(self.sysid, 1, name.encode(), value, ptype)
            resend = time.monotonic() + 0.5
            while time.monotonic() < resend:
                m = self.pump()
                if m is not None and m.get_type() == "PARAM_VALUE" and m.param_id == name:
                    return m
        raise AssertionError(f"no PARAM_VALUE of {name}")


def has_text(texts: list[str], words: str) -> bool:
    return any(words in t.lower() for t in texts)


def hold_60_s_then_lose_the_link(link: GcsLink, holding, returning) -> None:
    """With the vehicle holding and the link heartbeating: 60 s of simulated
    time in the holding mode, then silence until it returns, then
    heartbeats until the link is regained (still returning)."""
    first = link.heartbeat(holding, timeout=60, what="the holding mode")
    assert first.base_mode & MODE_FLAG_ARMED
    start = link.wait(lambda m: True, 10, "LOCAL_POSITION_NED", ("LOCAL_POSITION_NED",)).time_boot_ms
    modes = set()
    last = start
    deadline = time.monotonic() + 120
    while last - start < 60_000:
        assert time.monotonic() < deadline, f"simulated time reached only {(last - start) / 1000} s"
        m = link.pump()
        if m is None:
            continue
        if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            modes.add((m.custom_mode, bool(m.base_mode & MODE_FLAG_ARMED)))
        elif hasattr(m, "time_boot_ms"):
            last = max(last, m.time_boot_ms)
    assert modes == {(first.custom_mode, True)}, f"left its mode while heartbeating: {modes}, texts {link.texts}"
    assert not has_text(link.texts, "data link") and not has_text(link.texts, "failsafe"), link.texts
    assert (last - start) >= 60_000

    # The client stops heartbeating: the vehicle returns and says why.
    link.heartbeating = False
    hb = link.heartbeat(returning, timeout=90, what="the failsafe's return mode")
    assert hb.base_mode & MODE_FLAG_ARMED
    if not has_text(link.texts, "data link lost"):
        link.wait(lambda m: "data link lost" in m.text.lower(), 10, "'data link lost'", ("STATUSTEXT",))
    lost = [t for t in link.texts if "data link lost" in t.lower()]
    assert len(lost) == 1, link.texts

    # Heartbeats again: regained, and the vehicle stays in its failsafe mode.
    link.heartbeating = True
    link.wait(lambda m: "data link regained" in m.text.lower(), 30, "'data link regained'", ("STATUSTEXT",))
    after = link.heartbeat(timeout=10)
    if after.base_mode & MODE_FLAG_ARMED:
        assert returning(after), f"left the return mode on regain: custom_mode {after.custom_mode:#x}"


def test_px4_data_link_loss_returns_at_speed_10():
    with start_fleet(["--fleet", "quad:1", "--speed", "10"]) as fleet:
        v = fleet.vehicles[0]
        link = GcsLink(v.gcs_remote, v.sysid)
        try:
            link.heartbeat(timeout=20)
            # Defaults: disabled, 10 s.
            assert decode_bytewise_int(link.param("NAV_DLL_ACT").param_value) == 0
            assert decode_bytewise_int(link.param("COM_DL_LOSS_T").param_value) == 10
            # Terminate (5) is refused: the echo keeps the stored value.
            echo = link.param("NAV_DLL_ACT", encode_bytewise_int(5), MAV.MAV_PARAM_TYPE_INT32)
            assert decode_bytewise_int(echo.param_value) == 0
            echo = link.param("NAV_DLL_ACT", encode_bytewise_int(2), MAV.MAV_PARAM_TYPE_INT32)
            assert echo.param_type == MAV.MAV_PARAM_TYPE_INT32 and decode_bytewise_int(echo.param_value) == 2
            echo = link.param("COM_DL_LOSS_T", encode_bytewise_int(5), MAV.MAV_PARAM_TYPE_INT32)
            assert echo.param_type == MAV.MAV_PARAM_TYPE_INT32 and decode_bytewise_int(echo.param_value) == 5

            assert link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED
            nan = math.nan
            r = link.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, HOME_AMSL + 5.0)
            assert r == MAV.MAV_RESULT_ACCEPTED
            hold_60_s_then_lose_the_link(
                link,
                holding=lambda h: px4_mode(h.custom_mode) == PX4_HOLD,
                returning=lambda h: px4_mode(h.custom_mode) == PX4_RTL,
            )
        finally:
            link.close()
        assert fleet.stop() == 0


APM_QUAD = """
[[fleet]]
params = "quad"
flavor = "ardupilot"
"""


def test_ardupilot_gcs_failsafe_rtl_at_speed_10():
    with start_fleet(["--speed", "10"], scenario=APM_QUAD) as fleet:
        v = fleet.vehicles[0]
        assert v.flavor == "ardupilot"
        link = GcsLink(v.gcs_remote, v.sysid)
        try:
            link.heartbeat(timeout=20)
            int8 = MAV.MAV_PARAM_TYPE_INT8
            assert link.param("FS_GCS_ENABLE").param_value == 0.0
            assert link.param("FS_GCS_TIMEOUT").param_value == 5.0
            # SmartRTL (3) is not something the emulator does: refused.
            assert link.param("FS_GCS_ENABLE", 3.0, int8).param_value == 0.0
            echo = link.param("FS_GCS_ENABLE", 1.0, int8)
            assert echo.param_type == int8 and echo.param_value == 1.0

            assert link.command(MAV.MAV_CMD_DO_SET_MODE, 1, COPTER_GUIDED) == MAV.MAV_RESULT_ACCEPTED
            assert link.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED
            assert link.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0) == MAV.MAV_RESULT_ACCEPTED
            hold_60_s_then_lose_the_link(
                link,
                # ArduCopter stays in GUIDED after a GUIDED takeoff.
                holding=lambda h: h.custom_mode == COPTER_GUIDED,
                returning=lambda h: h.custom_mode == COPTER_RTL,
            )
        finally:
            link.close()
        assert fleet.stop() == 0
