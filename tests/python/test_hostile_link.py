"""Hostile and untrusted peers on a vehicle's links: MAVLink 2 signing
(required and optional, SETUP_SIGNING), the capped peer table, and the
per-link inbound budget under a PARAM_REQUEST_READ flood.

Ports: the OS picks them (conftest.start_fleet), the control endpoint's
too (`--control-port 0`, read back as `fleet.control_port`).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import socket
import struct
import threading
import time
import urllib.request

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

from conftest import start_fleet  # noqa: E402
from helpers import Gcs, recv_any, udp_socket  # noqa: E402

MAV = mavutil.mavlink
KEY = bytes(range(1, 33))
WRONG_KEY = bytes(range(101, 133))


def http_get(port: int, path: str):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=30) as r:
        return json.loads(r.read())


def link_counters(control_port: int, sysid: int, link: str = "gcs_link") -> dict:
    for v in http_get(control_port, "/vehicles"):
        if v["sysid"] == sysid:
            return v[link]
    raise AssertionError(f"no vehicle {sysid}")


def wait_counter(control_port: int, sysid: int, key: str, at_least: int, timeout: float = 10.0,
                 link: str = "gcs_link") -> dict:
    deadline = time.monotonic() + timeout
    while True:
        c = link_counters(control_port, sysid, link)
        if c[key] >= at_least:
            return c
        if time.monotonic() > deadline:
            raise AssertionError(f"{link}.{key} stayed below {at_least}: {c}")
        time.sleep(0.05)


class Raw:
    """A raw UDP client with its own pymavlink encoder (optionally signing
    with `key`), sending to one vehicle port."""

    def __init__(self, to_port: int, key: bytes | None = None, sysid: int = 250, compid: int = 191):
        self.sock = udp_socket()
        self.to = ("127.0.0.1", to_port)
        self.mav = MAV.MAVLink(self, srcSystem=sysid, srcComponent=compid)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 7
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)

    def write(self, buf: bytes) -> None:  # pymavlink calls this from send()
        self.sock.sendto(buf, self.to)

    def close(self) -> None:
        self.sock.close()

    def requests(self, target: int) -> None:
        """A heartbeat, a PARAM_REQUEST_READ and an ARM: three frames."""
        self.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        self.mav.param_request_read_send(target, 1, b"", 0)
        self.mav.command_long_send(target, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)


def signing_scenario(require: bool, key: bytes | None = KEY) -> str:
    text = '[[fleet]]\nparams = "quad"\n\n' + "[link]\n"
    if key is not None:
        text += f'\n[link.signing]\nkey = "{key.hex()}"\nrequire = {"true" if require else "false"}\n'
    return text


def test_required_signing_answers_only_the_signed_gcs():
    with start_fleet(["--control-port", "0"], scenario=signing_scenario(True)) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            gcs.m.setup_signing(KEY, sign_outgoing=True)
            # pymavlink with a key and no allow_unsigned_callback rejects
            # unsigned frames: every message it returns was signed.
            hb = gcs.heartbeat(v.sysid, timeout=10)
            assert hb is not None, "no signed HEARTBEAT from the vehicle"
            assert hb.get_signed(), "the vehicle's HEARTBEAT is not signed"
            assert gcs.m.mav.signing.goodsig_count > 0
            gcs.m.mav.param_request_read_send(v.sysid, 1, b"", 0)
            pv = gcs.wait("PARAM_VALUE", sysid=v.sysid, timeout=5)
            assert pv is not None and pv.get_signed(), "no signed PARAM_VALUE for a signed PARAM_REQUEST_READ"
            assert gcs.arm(v.sysid) == MAV.MAV_RESULT_ACCEPTED

            unsigned, wrong = Raw(v.gcs_local), Raw(v.gcs_local, key=WRONG_KEY)
            try:
                for _ in range(5):
                    unsigned.requests(v.sysid)
                    wrong.requests(v.sysid)
                wait_counter(ctl, v.sysid, "rx_unsigned", 15)
                c = wait_counter(ctl, v.sysid, "rx_bad_signature", 15)
                assert c["signing"] == "required"
                # Dropped in the receive task: neither became a peer, and no
                # answer (or telemetry) was ever queued for them.
                assert c["peers"] == 0, c
                assert recv_any(unsigned.sock, 1.0) is None, "the unsigned client got a datagram"
                assert recv_any(wrong.sock, 0.2) is None, "the wrong-key client got a datagram"
                # The signed GCS still gets answers.
                gcs.m.mav.param_request_read_send(v.sysid, 1, b"", 1)
                assert gcs.wait("PARAM_VALUE", sysid=v.sysid, timeout=5, cond=lambda m: m.param_index == 1)
            finally:
                unsigned.close()
                wrong.close()
        assert fleet.stop() == 0
        m = fleet.wait_line(r"^dropped inbound: (\d+) unsigned frames, (\d+) bad signatures")
        assert int(m.group(1)) >= 15 and int(m.group(2)) >= 15, m.group(0)


def test_optional_signing_accepts_unsigned_and_signs_outgoing():
    with start_fleet(["--control-port", "0"], scenario=signing_scenario(False)) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        plain = Raw(v.gcs_local)
        try:
            plain.requests(v.sysid)
            # The unsigned client is answered, with signed frames.
            checker = MAV.MAVLink(None)
            checker.signing.secret_key = KEY
            signed = None
            deadline = time.monotonic() + 10
            while signed is None and time.monotonic() < deadline:
                data = recv_any(plain.sock, 1.0)
                if data is None:
                    plain.requests(v.sysid)
                    continue
                for m in checker.parse_buffer(data) or []:
                    if m.get_type() == "PARAM_VALUE":
                        signed = m
            assert signed is not None, "no PARAM_VALUE for the unsigned client"
            assert signed.get_signed()
            c = link_counters(ctl, v.sysid)
            assert c["signing"] == "optional" and c["rx_unsigned"] == 0, c
        finally:
            plain.close()


def test_setup_signing_from_a_local_peer_then_only_signed_changes():
    with start_fleet(["--control-port", "0"], scenario=signing_scenario(False, key=None)) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        assert link_counters(ctl, v.sysid)["signing"] == "off"
        c = Raw(v.gcs_local)
        try:
            # No key yet: a loopback peer provisions one, unsigned.
            c.mav.setup_signing_send(v.sysid, 1, KEY, int((time.time() - 1420070400) * 100_000))
            got = wait_counter(ctl, v.sysid, "rx_signing_setups", 1)
            assert got["signing"] == "optional", got
            # Both links of the vehicle use it.
            assert link_counters(ctl, v.sysid, "api_link")["signing"] == "optional"
            # Now an unsigned SETUP_SIGNING (turning signing off) is refused.
            c.mav.setup_signing_send(v.sysid, 1, bytes(32), 0)
            wait_counter(ctl, v.sysid, "rx_signing_refused", 1)
            assert link_counters(ctl, v.sysid)["signing"] == "optional"
        finally:
            c.close()
        # The vehicle signs its telemetry with the new key.
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            gcs.m.setup_signing(KEY, sign_outgoing=True)
            hb = gcs.heartbeat(v.sysid, timeout=10)
            assert hb is not None and hb.get_signed()


def test_peer_table_is_capped_and_keeps_the_newest():
    with start_fleet(["--fleet", "quad:1", "--control-port", "0"]) as fleet:
        ctl = fleet.control_port
        v = fleet.vehicles[0]
        n = 200
        socks = [udp_socket() for _ in range(n)]
        mav = MAV.MAVLink(None, srcSystem=250, srcComponent=191)
        hb = MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3).pack(mav)
        try:
            for s in socks:
                s.sendto(hb, ("127.0.0.1", v.gcs_local))
            wait_counter(ctl, v.sysid, "rx_messages", n)
            newest = socks[-1]
            assert recv_any(newest, 5.0) is not None, "the newest peer gets no telemetry"
            c = link_counters(ctl, v.sysid)
            assert c["peers"] == 8, c
            # Whatever the early peer got before it was evicted is queued by
            # now (loopback delivery is synchronous); after that, nothing.
            early = socks[0]
            early.setblocking(False)
            try:
                while early.recvfrom(65536):
                    pass
            except BlockingIOError:
                pass
            got = 0
            while got < 20:
                assert recv_any(newest, 5.0) is not None, "telemetry to the newest peer stopped"
                got += 1
            assert recv_any(early, 0.05) is None, "an evicted peer still receives datagrams"
            assert all(recv_any(s, 2.0) is not None for s in socks[-8:]), "one of the 8 newest peers gets nothing"
            # A fresh client still gets telemetry (it becomes the newest).
            with Gcs(f"udpout:127.0.0.1:{v.gcs_local}") as fresh:
                fresh.send_heartbeat()
                assert fresh.heartbeat(v.sysid, timeout=5) is not None
            assert link_counters(ctl, v.sysid)["peers"] == 8
        finally:
            for s in socks:
                s.close()


def _flood(port: int, target: int, stop, frames_per_datagram: int = 40) -> None:
    mav = MAV.MAVLink(None, srcSystem=251, srcComponent=191)
    one = MAV.MAVLink_param_request_read_message(target, 1, b"", 0).pack(mav)
    datagram = one * frames_per_datagram
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    to = ("127.0.0.1", port)
    while not stop.is_set():
        for _ in range(200):
            try:
                s.sendto(datagram, to)
            except OSError:
                pass


def _frames(data: bytes):
    """(msgid, sysid, payload) of every MAVLink 2 frame in a datagram."""
    i = 0
    while i + 12 <= len(data):
        if data[i] != 0xFD:
            i += 1
            continue
        ln, iflags = data[i + 1], data[i + 2]
        sysid = data[i + 5]
        msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        end = i + 12 + ln + (13 if iflags & 1 else 0)
        yield msgid, sysid, data[i + 10 : i + 10 + ln]
        i = end


def test_a_flooded_vehicle_does_not_starve_the_others():
    with start_fleet(["--fleet", "quad:2", "--control-port", "0"]) as fleet:
        ctl = fleet.control_port
        victim, other = fleet.vehicles[0], fleet.vehicles[1]
        obs = udp_socket(other.gcs_remote)  # the shared GCS port: both vehicles stream here
        obs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        heartbeats, times = [], []
        done = threading.Event()

        def observe():
            obs.settimeout(0.2)
            t_ms = None
            while not done.is_set():
                try:
                    data, _ = obs.recvfrom(65536)
                except socket.timeout:
                    continue
                for msgid, sysid, payload in _frames(data):
                    if sysid != other.sysid:
                        continue
                    # ATTITUDE, LOCAL_POSITION_NED, GLOBAL_POSITION_INT: time_boot_ms first.
                    if msgid in (30, 32, 33):
                        t_ms = struct.unpack("<I", (payload + bytes(4))[:4])[0]
                        times.append(t_ms)
                    elif msgid == 0 and t_ms is not None:
                        heartbeats.append(t_ms)

        ctx = multiprocessing.get_context("fork")
        stop = ctx.Event()
        watcher = threading.Thread(target=observe, daemon=True)
        watcher.start()
        floods = [ctx.Process(target=_flood, args=(victim.gcs_local, victim.sysid, stop), daemon=True) for _ in range(2)]
        try:
            for p in floods:
                p.start()
            c = wait_counter(ctl, victim.sysid, "rx_over_budget", 1, timeout=20)
            # Count the other vehicle's heartbeats over at least 8 s of
            # simulated time under the flood.
            start_ms = times[-1] if times else None
            deadline = time.monotonic() + 60
            while (start_ms is None or not times or times[-1] - start_ms < 8000) and time.monotonic() < deadline:
                if start_ms is None and times:
                    start_ms = times[-1]
                time.sleep(0.1)
            end_ms = times[-1]
            c = link_counters(ctl, victim.sysid)
        finally:
            stop.set()
            for p in floods:
                p.join(timeout=5)
                if p.is_alive():
                    p.kill()
            done.set()
            watcher.join(timeout=5)
            obs.close()
        assert start_ms is not None and end_ms - start_ms >= 8000, "the other vehicle's telemetry stalled"
        sim_s = (end_ms - start_ms) / 1000.0
        n = sum(1 for t in heartbeats if start_ms < t <= end_ms)
        assert n >= 0.8 * sim_s - 1, f"{n} heartbeats in {sim_s:.1f} simulated s from the other vehicle"
        assert c["rx_over_budget"] > 0, c
        quiet = link_counters(ctl, other.sysid)
        assert quiet["rx_over_budget"] == 0 and quiet["rx_dropped"] == 0, quiet
        assert fleet.stop() == 0
        m = fleet.wait_line(r"^dropped inbound: .* (\d+) datagrams over budget")
        assert int(m.group(1)) > 0


def test_per_vehicle_key_overrides_the_fleet_key():
    own = bytes(range(201, 233))
    text = (
        '[[fleet]]\nparams = "quad"\ncount = 2\n\n' + "[link]\n"
        + f'\n[link.signing]\nkey = "{KEY.hex()}"\n\n[[link.signing.vehicle]]\nindex = 1\nkey = "{own.hex()}"\n'
    )
    with start_fleet(["--control-port", "0"], scenario=text) as fleet:
        ctl = fleet.control_port
        v0, v1 = fleet.vehicles
        assert link_counters(ctl, v1.sysid)["signing"] == "required"
        # Both vehicles stream to the shared GCS port; each verifies only
        # under its own key.
        for key, mine, other in ((KEY, v0, v1), (own, v1, v0)):
            with Gcs(f"udpin:127.0.0.1:{v0.gcs_remote}") as gcs:
                gcs.m.setup_signing(key, sign_outgoing=True)
                hb = gcs.heartbeat(mine.sysid, timeout=10)
                assert hb is not None and hb.get_signed(), f"no HEARTBEAT signed with vehicle {mine.index}'s key"
                assert gcs.heartbeat(other.sysid, timeout=1.5) is None, "a frame under the other key was accepted"
            # A client signing with the vehicle's key, at its port, is answered.
            client = Raw(mine.gcs_local, key=key)
            try:
                pv = None
                deadline = time.monotonic() + 10
                while pv is None and time.monotonic() < deadline:
                    client.mav.param_request_read_send(mine.sysid, 1, b"", 0)
                    data = recv_any(client.sock, 1.0)
                    for m in (client.mav.parse_buffer(data) or []) if data else []:
                        if m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == mine.sysid:
                            pv = m
                assert pv is not None and pv.get_signed(), f"no signed PARAM_VALUE from vehicle {mine.index}"
            finally:
                client.close()
