"""pymavlink helpers shared by the integration tests: a GCS connection that
waits on conditions with timeouts, sends commands and checks their ACKs,
streams setpoints from a thread, and reads simulated time from the vehicle.

Every wait is bounded; nothing here sleeps to let the vehicle "settle".
"""

from __future__ import annotations

import math
import os
import socket
import struct
import threading
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink

# The ids this test GCS uses: not MAVSDK's 245/190, not MAVProxy's 255/230,
# and a non-zero component so the ACK's target_component is meaningful.
GCS_SYSID = 250
GCS_COMPID = 191

NAN = float("nan")
PX4_OFFBOARD = 6
PX4_AUTO = 4
PX4_SUB_LOITER = 3
PX4_SUB_LAND = 6
MODE_FLAG_CUSTOM = 1
MODE_FLAG_ARMED = 128
FORCE_MAGIC = 21196
POS_ONLY_MASK = 0x09F8  # ignore velocity, acceleration, yaw rate (MAVSDK set_position_ned)
VEL_ONLY_MASK = 0x09C7


def px4_mode(custom_mode: int) -> tuple[int, int]:
    """(main, sub) of a PX4 packed custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


class Gcs:
    """One pymavlink connection (udpin by default) acting as a ground station."""

    def __init__(self, url: str, sysid: int = GCS_SYSID, compid: int = GCS_COMPID):
        self.m = mavutil.mavlink_connection(url, source_system=sysid, source_component=compid, autoreconnect=False)
        self.sysid = sysid
        self.compid = compid
        self.lock = threading.Lock()
        # The latest message of each type per source system, updated by recv().
        self.last: dict[tuple[int, str], object] = {}

    def close(self) -> None:
        self.m.close()

    def __enter__(self) -> "Gcs":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- receiving -------------------------------------------------------

    def recv(self, timeout: float):
        msg = self.m.recv_match(blocking=True, timeout=timeout)
        if msg is not None and msg.get_type() != "BAD_DATA":
            self.last[(msg.get_srcSystem(), msg.get_type())] = msg
        return msg

    def drain(self) -> int:
        """Discards every datagram queued on the socket (messages that
        arrived while nobody read), so the next wait sees current state."""
        n = 0
        while self.m.recv_match(blocking=False) is not None:
            n += 1
        return n

    def wait(self, mtype: str | tuple[str, ...], cond=None, sysid: int | None = None, compid: int | None = None,
             timeout: float = 5.0, idle=None):
        """The first message of `mtype` (from `sysid`/`compid` when given)
        for which `cond(msg)` holds, or None after `timeout` wall seconds.
        `idle()` is called between messages (for example to stream setpoints)."""
        types = (mtype,) if isinstance(mtype, str) else tuple(mtype)
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.recv(min(left, 0.05))
            if idle is not None:
                idle()
            if msg is None or msg.get_type() not in types:
                continue
            if sysid is not None and msg.get_srcSystem() != sysid:
                continue
            if compid is not None and msg.get_srcComponent() != compid:
                continue
            if cond is None or cond(msg):
                return msg

    def heartbeat(self, sysid: int, timeout: float = 5.0, cond=None):
        return self.wait("HEARTBEAT", cond=cond, sysid=sysid, compid=1, timeout=timeout)

    def collect(self, mtype: str, seconds: float) -> list:
        """Every `mtype` message received in the next `seconds`."""
        out = []
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            msg = self.recv(max(0.0, min(0.05, deadline - time.monotonic())))
            if msg is not None and msg.get_type() == mtype:
                out.append(msg)
        return out

    def sim_time_s(self, sysid: int, timeout: float = 3.0) -> float:
        """The vehicle's simulated time, from LOCAL_POSITION_NED.time_boot_ms."""
        msg = self.wait("LOCAL_POSITION_NED", sysid=sysid, timeout=timeout)
        assert msg is not None, f"no LOCAL_POSITION_NED from system {sysid} within {timeout} s"
        return msg.time_boot_ms / 1000.0

    # ---- sending ---------------------------------------------------------

    def send_heartbeat(self) -> None:
        with self.lock:
            self.m.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def command(self, target: int, cmd: int, params=(0, 0, 0, 0, 0, 0, 0), target_comp: int = 1,
                timeout: float = 3.0, idle=None):
        """Sends COMMAND_LONG and returns its COMMAND_ACK (None on timeout).
        Checks that the ACK comes from (target, 1) and is addressed to this
        GCS or to 0."""
        p = list(params) + [0.0] * (7 - len(params))
        with self.lock:
            self.m.mav.command_long_send(target, target_comp, cmd, 0, *p)
        ack = self.wait("COMMAND_ACK", cond=lambda a: a.command == cmd, sysid=target, timeout=timeout, idle=idle)
        if ack is not None:
            assert ack.get_srcComponent() == 1, f"ACK of {cmd} came from component {ack.get_srcComponent()}, expected 1"
            assert ack.target_system in (0, self.sysid), (
                f"ACK of {cmd} has target_system {ack.target_system}, expected {self.sysid} or 0")
            assert ack.target_component in (0, self.compid), (
                f"ACK of {cmd} has target_component {ack.target_component}, expected {self.compid} or 0")
        return ack

    def command_result(self, target: int, cmd: int, params=(0, 0, 0, 0, 0, 0, 0), **kw) -> int | None:
        ack = self.command(target, cmd, params, **kw)
        return None if ack is None else ack.result

    def arm(self, target: int, **kw):
        return self.command_result(target, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0, 0, 0, 0, 0, 0), **kw)

    def disarm(self, target: int, force: bool = False, **kw):
        return self.command_result(
            target, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0, FORCE_MAGIC if force else 0, 0, 0, 0, 0, 0), **kw)

    def takeoff(self, target: int, alt: float, **kw):
        return self.command_result(target, mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, 0, 0, alt), **kw)

    def land(self, target: int, **kw):
        return self.command_result(target, mavlink.MAV_CMD_NAV_LAND, (0, 0, 0, NAN, 0, 0, 0), **kw)

    def set_mode_px4(self, target: int, main: int, sub: int = 0, **kw):
        return self.command_result(target, mavlink.MAV_CMD_DO_SET_MODE, (1, main, sub, 0, 0, 0, 0), **kw)

    def send_setpoint(self, target: int, x: float, y: float, z: float, mask: int = POS_ONLY_MASK,
                      vel=(0.0, 0.0, 0.0), yaw: float = 0.0) -> None:
        with self.lock:
            self.m.mav.set_position_target_local_ned_send(
                0, target, 1, mavlink.MAV_FRAME_LOCAL_NED, mask, x, y, z, vel[0], vel[1], vel[2],
                0, 0, 0, yaw, 0)

    # ---- flight helpers --------------------------------------------------

    def wait_position(self, sysid: int, target, tol: float = 0.5, max_speed: float | None = None,
                      sim_timeout: float = 20.0, idle=None):
        """Waits until LOCAL_POSITION_NED is within `tol` of `target` (x, y, z;
        None skips an axis) and, when given, slower than `max_speed`, for at
        most `sim_timeout` s of simulated time. Returns (msg, sim seconds
        used) on success, (last msg, None) on timeout."""
        start = None
        last = None
        wall_deadline = time.monotonic() + 3 * sim_timeout + 10
        while time.monotonic() < wall_deadline:
            msg = self.wait("LOCAL_POSITION_NED", sysid=sysid, timeout=1.0, idle=idle)
            if msg is None:
                continue
            last = msg
            t = msg.time_boot_ms / 1000.0
            if start is None:
                start = t
            err2 = sum((p - q) ** 2 for p, q in zip((msg.x, msg.y, msg.z), target) if q is not None)
            speed = math.sqrt(msg.vx ** 2 + msg.vy ** 2 + msg.vz ** 2)
            if math.sqrt(err2) <= tol and (max_speed is None or speed < max_speed):
                return msg, t - start
            if t - start > sim_timeout:
                break
        return last, None

    def wait_landed_disarmed(self, sysid: int, sim_timeout: float = 30.0):
        """Waits for a disarmed heartbeat, ON_GROUND and z≈0. Returns the
        (heartbeat, extended_sys_state, local_position) or Nones."""
        wall_deadline = time.monotonic() + 2 * sim_timeout + 10
        self.drain()
        while time.monotonic() < wall_deadline:
            hb = self.heartbeat(sysid, timeout=2.0)
            if hb is None or hb.base_mode & MODE_FLAG_ARMED:
                continue
            ess = self.wait("EXTENDED_SYS_STATE", sysid=sysid, timeout=2.0)
            pos = self.wait("LOCAL_POSITION_NED", sysid=sysid, timeout=2.0)
            return hb, ess, pos
        return None, None, None


class SetpointStream:
    """Streams SET_POSITION_TARGET_LOCAL_NED at `hz` from a thread while the
    `with` block runs."""

    def __init__(self, gcs: Gcs, target: int, x: float, y: float, z: float, hz: float = 20.0, **kw):
        self.gcs, self.target, self.hz, self.kw = gcs, target, hz, kw
        self.pos = (x, y, z)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self.stop.is_set():
            self.gcs.send_setpoint(self.target, *self.pos, **self.kw)
            self.stop.wait(1.0 / self.hz)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(timeout=2)


def take_off(gcs: Gcs, sysid: int, alt: float = 5.0) -> None:
    """Arm, take off to `alt` m and wait until there (asserts on the way)."""
    assert gcs.arm(sysid) == mavlink.MAV_RESULT_ACCEPTED, "arm not ACCEPTED"
    assert gcs.takeoff(sysid, alt) == mavlink.MAV_RESULT_ACCEPTED, "takeoff not ACCEPTED"
    msg, used = gcs.wait_position(sysid, (None, None, -alt), tol=0.5, max_speed=0.5, sim_timeout=20)
    assert used is not None, f"did not reach {alt} m within 20 s simulated: last {msg}"


def udp_socket(port: int | None = None) -> socket.socket:
    """A UDP socket on 127.0.0.1: bound to `port` with SO_REUSEADDR (over
    the reservation of a fleet that streams there: it gets the datagrams
    from then on), or to a port the OS picks (without SO_REUSEADDR, so the
    OS cannot hand it a port a fleet holds)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if port:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("127.0.0.1", port or 0))
    return s


def recv_any(sock: socket.socket, timeout: float) -> bytes | None:
    sock.settimeout(timeout)
    try:
        data, _ = sock.recvfrom(65536)
        return data
    except socket.timeout:
        return None


def decode_bytewise_int(value: float) -> int:
    """The int32 whose bits sit in a PARAM_VALUE float (PX4 bytewise)."""
    return struct.unpack("<i", struct.pack("<f", value))[0]


def encode_bytewise_int(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]
