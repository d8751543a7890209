"""The foundation issue's acceptance tests, driven with pymavlink 2.4.50
against the real binary: discovery on the PX4 SITL ports, a short offboard
flight, the command protocol's edge cases, bad scenarios and SIGTERM.

Ports: the OS picks them (conftest.start_fleet); only the test of the
defaults uses PX4's."""

from __future__ import annotations

import math
import random
import re
import signal
import subprocess
import time

import pytest

from conftest import ROOT, binary, start_fleet
from mavswarm.fleet import os_link_table
from helpers import (
    MODE_FLAG_ARMED,
    NAN,
    PX4_OFFBOARD,
    Gcs,
    SetpointStream,
    mavlink,
    px4_mode,
    recv_any,
    take_off,
    udp_socket,
)

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED


def api_gcs(fleet, i: int = 0) -> Gcs:
    """A udpin GCS on vehicle i's API remote port (only that vehicle streams there)."""
    return Gcs(f"udpin:127.0.0.1:{fleet.vehicles[i].api_remote}")


# --------------------------------------------------------------------------
# Discovery on the default ports


# The only fleet on the default ports: pytest-xdist keeps the group on one worker.
@pytest.mark.xdist_group("default_ports")
def test_three_quads_heartbeat_on_default_ports():
    """--fleet quad:3: sysids 1, 2, 3, MAV_TYPE_QUADROTOR, on 14550 and on 14540+i."""
    with start_fleet(["--fleet", "quad:3"], port_base=None) as fleet:
        assert [v.sysid for v in fleet.vehicles] == [1, 2, 3]
        assert [v.gcs_remote for v in fleet.vehicles] == [14550] * 3
        assert [v.api_remote for v in fleet.vehicles] == [14540, 14541, 14542]
        with Gcs("udpin:127.0.0.1:14550") as gcs:
            seen = {}
            deadline = time.monotonic() + 5
            while len(seen) < 3 and time.monotonic() < deadline:
                hb = gcs.wait("HEARTBEAT", compid=1, timeout=deadline - time.monotonic())
                if hb is not None:
                    seen[hb.get_srcSystem()] = hb
            assert sorted(seen) == [1, 2, 3], f"heartbeats on 14550 from systems {sorted(seen)}"
            for sysid, hb in seen.items():
                assert hb.type == mavlink.MAV_TYPE_QUADROTOR, f"system {sysid} type {hb.type}"
                assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4, f"system {sysid} autopilot {hb.autopilot}"
        for i in range(3):
            with Gcs(f"udpin:127.0.0.1:{14540 + i}") as api:
                hb = api.wait("HEARTBEAT", compid=1, timeout=3)
                assert hb is not None, f"no heartbeat on {14540 + i}"
                assert hb.get_srcSystem() == i + 1, f"port {14540 + i} got system {hb.get_srcSystem()}"
                assert hb.type == mavlink.MAV_TYPE_QUADROTOR
                others = [m for m in api.collect("HEARTBEAT", 1.5) if m.get_srcSystem() != i + 1]
                assert not others, f"port {14540 + i} also got heartbeats from {[m.get_srcSystem() for m in others]}"


# The README's first command, `cargo run --release`: the binary with no
# arguments. In this file because it is the one that uses the PX4 ports.
@pytest.mark.xdist_group("default_ports")
def test_the_default_fleet_prints_the_readmes_lines_and_heartbeats_on_the_px4_ports():
    readme = (ROOT / "README.md").read_text()
    sample = readme.split("`cargo run --release` starts the default", 1)[1].split("```\n", 2)[1]
    want = [line for line in sample.splitlines() if line.startswith("vehicle ")]
    assert len(want) >= 2, sample
    proc = subprocess.Popen([binary()], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line.rstrip("\n"))
            if line.strip() == "ready" or len(lines) > 50:
                break
        assert lines[-1] == "ready", lines
        assert lines[0] == sample.splitlines()[0], lines
        got = [line for line in lines if line.startswith("vehicle ")]
        assert len(got) == 6, lines
        for w in want:
            assert w in got, f"README line {w!r} not printed: {got}"
        with Gcs("udpin:127.0.0.1:14550") as gcs:
            seen = {}
            deadline = time.monotonic() + 5
            while len(seen) < 6 and time.monotonic() < deadline:
                hb = gcs.wait("HEARTBEAT", compid=1, timeout=deadline - time.monotonic())
                if hb is not None:
                    seen[hb.get_srcSystem()] = hb.type
        assert seen == {1: mavlink.MAV_TYPE_QUADROTOR, 2: mavlink.MAV_TYPE_QUADROTOR, 3: mavlink.MAV_TYPE_QUADROTOR,
                        4: mavlink.MAV_TYPE_FIXED_WING, 5: mavlink.MAV_TYPE_GROUND_ROVER,
                        6: mavlink.MAV_TYPE_SURFACE_BOAT}, seen
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, out
    assert "stopped:" in out, out


# --------------------------------------------------------------------------
# The acceptance flight


def test_arm_takeoff_offboard_goto_land():
    """arm → takeoff 5 m → offboard (10, 0, −5) → within 0.5 m and < 0.3 m/s
    in 20 s of simulated time → land → disarmed on the ground."""
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        sysid = fleet.vehicles[0].sysid
        assert gcs.heartbeat(sysid) is not None
        take_off(gcs, sysid, 5.0)

        with SetpointStream(gcs, sysid, 10.0, 0.0, -5.0, hz=20):
            gcs.collect("HEARTBEAT", 1.2)  # ~1 s of setpoints before asking for OFFBOARD
            r = gcs.set_mode_px4(sysid, PX4_OFFBOARD, 0)
            assert r == ACCEPTED, f"DO_SET_MODE OFFBOARD gave {r}"
            t0 = gcs.sim_time_s(sysid)
            msg, used = gcs.wait_position(sysid, (10.0, 0.0, -5.0), tol=0.5, max_speed=0.3, sim_timeout=20)
            assert used is not None, f"not within 0.5 m and 0.3 m/s of (10, 0, -5) 20 s (sim) after t={t0:.1f}: {msg}"
            hb = gcs.heartbeat(sysid)
            assert px4_mode(hb.custom_mode) == (PX4_OFFBOARD, 0), f"custom_mode {hb.custom_mode:#x} is not OFFBOARD"

        assert gcs.land(sysid) == ACCEPTED
        hb, ess, pos = gcs.wait_landed_disarmed(sysid, sim_timeout=30)
        assert hb is not None, "still armed 30 s after LAND"
        assert hb.base_mode & MODE_FLAG_ARMED == 0
        assert ess is not None and ess.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND, f"EXTENDED_SYS_STATE {ess}"
        assert pos is not None and abs(pos.z) < 0.2, f"z = {pos and pos.z} m after landing, expected 0 ± 0.2"
        assert math.hypot(pos.x - 10.0, pos.y) < 1.0, f"landed at ({pos.x:.2f}, {pos.y:.2f}), expected near (10, 0)"


# --------------------------------------------------------------------------
# Command protocol


def test_arm_twice_is_accepted_both_times():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        assert gcs.arm(1) == ACCEPTED
        assert gcs.arm(1) == ACCEPTED
        hb = gcs.heartbeat(1, cond=lambda h: h.base_mode & MODE_FLAG_ARMED)
        assert hb is not None, "no armed heartbeat after two ACCEPTED arms"
        # The same again after more than the 1 s retransmission window.
        gcs.collect("HEARTBEAT", 1.2)
        assert gcs.arm(1) == ACCEPTED


@pytest.mark.parametrize("cmd", [39999, mavlink.MAV_CMD_USER_1], ids=["not-in-dialect", "user-1"])
def test_unknown_command_is_unsupported(cmd):
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        ack = gcs.command(1, cmd, (1, 2, 3, 4, 5, 6, 7))
        assert ack is not None, f"no COMMAND_ACK for command {cmd}"
        assert ack.result == UNSUPPORTED, f"command {cmd}: result {ack.result}, expected UNSUPPORTED (3)"


def test_garbage_datagram_gets_no_answer_and_streaming_continues():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        v = fleet.vehicles[0]
        assert gcs.heartbeat(1) is not None
        rng = random.Random(7)
        with udp_socket() as s:
            for port in (v.api_local, v.gcs_local):
                for n in (1, 7, 64, 280, 1400):
                    s.sendto(bytes(rng.randrange(256) for _ in range(n)), ("127.0.0.1", port))
                # Truncated and corrupted frames that look like MAVLink.
                s.sendto(b"\xfd\x09\x00\x00\x00\xff\xbe\x00\x00\x00", ("127.0.0.1", port))
                s.sendto(b"\xfe\x09\x00\xff\xbe\x00" + bytes(9) + b"\x00\x00", ("127.0.0.1", port))
            got = recv_any(s, 2.0)
            assert got is None, f"the garbage sender got an answer: {got[:16].hex()}"
        assert fleet.proc.poll() is None, "mavswarm exited after garbage"
        beats = [h for h in gcs.collect("HEARTBEAT", 2.5) if h.get_srcSystem() == 1]
        assert len(beats) >= 2, f"{len(beats)} heartbeats in 2.5 s after the garbage"
        assert gcs.arm(1) == ACCEPTED, "commands no longer work after garbage"


def test_disarm_in_flight_needs_force():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        take_off(gcs, 1, 3.0)
        assert gcs.disarm(1) == DENIED, "disarm in flight without 21196 was not DENIED"
        hb = gcs.heartbeat(1)
        assert hb.base_mode & MODE_FLAG_ARMED, "disarmed in flight by a non-forced disarm"
        assert gcs.disarm(1, force=True) == ACCEPTED, "forced disarm (21196) was not ACCEPTED"
        hb = gcs.heartbeat(1, cond=lambda h: not h.base_mode & MODE_FLAG_ARMED, timeout=3)
        assert hb is not None, "still armed after a forced disarm"


def test_takeoff_while_disarmed_is_denied():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        assert gcs.takeoff(1, 5.0) == DENIED
        pos = gcs.wait("LOCAL_POSITION_NED", sysid=1, timeout=3)
        assert abs(pos.z) < 0.1, f"z = {pos.z} after a denied takeoff"


def test_setpoint_with_nan_is_ignored():
    """In OFFBOARD at A, setpoints with NaN in a used field (x) must not
    move the vehicle: it keeps A (a naive vehicle flies to y = 8)."""
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        take_off(gcs, 1, 4.0)
        a = (0.0, 0.0, -4.0)
        with SetpointStream(gcs, 1, *a, hz=20):
            gcs.collect("HEARTBEAT", 1.2)
            assert gcs.set_mode_px4(1, PX4_OFFBOARD, 0) == ACCEPTED
            msg, used = gcs.wait_position(1, a, tol=0.5, max_speed=0.3, sim_timeout=10)
            assert used is not None, f"not settled at A: {msg}"
        with SetpointStream(gcs, 1, NAN, 8.0, -4.0, hz=20):
            t0 = gcs.sim_time_s(1)
            worst = 0.0
            while True:
                pos = gcs.wait("LOCAL_POSITION_NED", sysid=1, timeout=2)
                assert pos is not None
                worst = max(worst, math.dist((pos.x, pos.y, pos.z), a))
                if pos.time_boot_ms / 1000.0 - t0 > 4.0:
                    break
        assert worst < 0.5, f"moved {worst:.2f} m from A while receiving NaN setpoints"


def test_messages_for_another_system_are_ignored():
    """Two vehicles stream to one GCS port; pymavlink writes every message
    to both. ARM to sysid 2 arms 2 only; ARM to sysid 9 arms nobody."""
    with start_fleet(["--fleet", "quad:2"]) as fleet:
        gcs_port = fleet.vehicles[0].gcs_remote
        with Gcs(f"udpin:127.0.0.1:{gcs_port}") as gcs:
            # Learn both vehicles as peers of the udpin socket.
            assert gcs.heartbeat(1) is not None and gcs.heartbeat(2) is not None
            ack = gcs.command(2, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0, 0, 0, 0, 0, 0))
            assert ack is not None and ack.result == ACCEPTED, f"ARM to 2: {ack}"
            stray = gcs.wait("COMMAND_ACK", sysid=1, timeout=1.0)
            assert stray is None, f"system 1 answered a command for system 2: {stray}"
            assert gcs.heartbeat(2, cond=lambda h: h.base_mode & MODE_FLAG_ARMED) is not None
            hb1 = gcs.heartbeat(1)
            assert not hb1.base_mode & MODE_FLAG_ARMED, "ARM addressed to system 2 armed system 1"
            with gcs.lock:
                gcs.m.mav.command_long_send(9, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            stray = gcs.wait("COMMAND_ACK", cond=lambda a: a.command == 400, timeout=1.0)
            assert stray is None, f"system {stray and stray.get_srcSystem()} answered a command for system 9"
            assert not gcs.heartbeat(1).base_mode & MODE_FLAG_ARMED


def test_ack_comes_from_component_1_addressed_to_sender():
    with start_fleet(["--fleet", "quad:1"]) as fleet, api_gcs(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        for target_comp in (1, 0):
            ack = gcs.command(1, mavlink.MAV_CMD_REQUEST_MESSAGE, (mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0),
                              target_comp=target_comp)
            assert ack is not None, f"no ACK for REQUEST_MESSAGE to component {target_comp}"
            assert ack.result == ACCEPTED
            assert ack.get_srcComponent() == 1
            assert (ack.target_system, ack.target_component) in ((gcs.sysid, gcs.compid), (0, 0), (gcs.sysid, 0)), (
                f"ACK addressed to {ack.target_system}/{ack.target_component}")
        # A command to another component of this system is not for the autopilot.
        with gcs.lock:
            gcs.m.mav.command_long_send(1, 154, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        stray = gcs.wait("COMMAND_ACK", cond=lambda a: a.command == 400, timeout=1.0)
        assert stray is None, "the autopilot answered a command addressed to component 154"


# --------------------------------------------------------------------------
# Bad scenarios and signals


def quad_inline(mass: float) -> str:
    """The built-in quad params as an inline table of fleet[0], with `mass`."""
    out = ["[[fleet]]", "count = 1", "[fleet.inline]"]
    for line in (ROOT / "params" / "quad.toml").read_text().splitlines():
        s = line.strip()
        if s.startswith("[") and not s.startswith("[["):
            out.append("[fleet.inline." + s[1:])
        elif s.startswith("mass_kg"):
            out.append(f"mass_kg = {mass}")
        else:
            out.append(line)
    return "\n".join(out) + "\n"


BAD = {
    "unknown-key": ("[sim]\nphysics_rate_hz = 250.0\nbogus_knob = 3\n\n[[fleet]]\nparams = \"quad\"\n", ["sim.bogus_knob"]),
    "wrong-type": ("[sim]\nphysics_rate_hz = \"fast\"\n\n[[fleet]]\nparams = \"quad\"\n", ["sim.physics_rate_hz"]),
    "negative-mass": (quad_inline(-2.0), ["fleet[0].inline.airframe.mass_kg"]),
}


@pytest.mark.parametrize("case", sorted(BAD), ids=sorted(BAD))
def test_bad_scenario_exits_2_naming_file_and_key(case, tmp_path):
    text, keys = BAD[case]
    # If it bound and streamed anything, it would arrive here: the sockets
    # are bound first and the (bad) scenario streams to them.
    with udp_socket() as gcs_in, udp_socket() as api_in:
        text += "\n" + os_link_table(gcs_in.getsockname()[1], api_in.getsockname()[1])
        path = tmp_path / f"bad-{case}.toml"
        path.write_text(text)
        r = subprocess.run([binary(), "run", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=20)
        out = r.stdout + r.stderr
        assert r.returncode == 2, f"exit code {r.returncode}, expected 2:\n{out}"
        assert str(path) in out or path.name in out, f"the error does not name the file:\n{out}"
        for k in keys:
            assert k in out, f"the error does not name {k!r}:\n{out}"
        assert not re.search(r"^ready$", r.stdout, re.M), f"printed ready:\n{out}"
        assert recv_any(gcs_in, 0.5) is None and recv_any(api_in, 0.5) is None, "it sent datagrams"


def test_missing_scenario_exits_2_naming_file(tmp_path):
    path = tmp_path / "no-such-scenario.toml"
    r = subprocess.run([binary(), "run", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=20)
    out = r.stdout + r.stderr
    assert r.returncode == 2, f"exit code {r.returncode}, expected 2:\n{out}"
    assert str(path) in out, f"the error does not name the file:\n{out}"
    assert not re.search(r"^ready$", r.stdout, re.M), f"printed ready:\n{out}"


def test_sigterm_exits_0():
    with start_fleet(["--fleet", "quad:2"]) as fleet, api_gcs(fleet) as gcs:
        assert gcs.heartbeat(1) is not None
        fleet.proc.send_signal(signal.SIGTERM)
        rc = fleet.proc.wait(timeout=10)
        assert rc == 0, f"exit code {rc} after SIGTERM"
        # The fixture's reader thread collects the rest of stdout.
        fleet.wait_line(r"^stopped:", timeout=10)
