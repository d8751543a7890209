"""The mavswarm package's pytest plugin (python/mavswarm/pytest_plugin.py)
and fleet launcher against the real binary: the fixtures' fleets are ready
to arm on free ports, with the connection strings and the control handle
they promise; the sim-time waits; the factory; recording; the binary
lookup order; and, in a pytest run of its own, the session fixture, the
options and the emulator's output on a failing test's report.

Ports: picked by the OS (the vehicles' sockets) and held by the launcher
(the ports they stream to)."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
from importlib.metadata import entry_points

import pytest

from conftest import ROOT, binary
from helpers import Gcs, mavlink, take_off
from mavswarm import binary as binary_mod
from mavswarm import ControlError, find_binary
from mavswarm.fleet import reserve_ports

# PX4 SITL's ports for the first ten vehicles: a fleet on OS-picked ports
# is on none of them.
PX4_PORTS = {14550, *range(14540, 14550), *range(14580, 14590), *range(18570, 18580)}


def in_range(port: int) -> bool:
    """A port the OS picked: a real one, and not PX4's."""
    return 1024 <= port <= 65535 and port not in PX4_PORTS


@pytest.mark.mavswarm(fleet=["quad:1", "rover:1"])
def test_fixture_fleet_is_ready_to_arm_with_its_connection_strings(mavswarm_fleet):
    f = mavswarm_fleet
    assert [v.kind for v in f.vehicles] == ["multirotor", "rover"]
    assert f.sysids == [1, 2]
    for v in f.vehicles:
        for port in (v.gcs_local, v.gcs_remote, v.api_local, v.api_remote):
            assert in_range(port), f"port {port} is not one the OS picked"
        assert v.pymavlink_in == f"udpin:127.0.0.1:{v.gcs_remote}"
        assert v.pymavlink_out == f"udpout:127.0.0.1:{v.gcs_local}"
        assert v.mavsdk == f"udpout://127.0.0.1:{v.api_local}"
    # Ready to arm: the first ARM is accepted, for both, over pymavlink_in
    # (both stream there) answered through each one's own udpout link.
    with Gcs(f.vehicles[0].pymavlink_in) as watch:
        assert watch.heartbeat(1) is not None and watch.heartbeat(2) is not None
    for v in f.vehicles:
        with Gcs(v.pymavlink_out) as gcs:
            gcs.send_heartbeat()
            assert gcs.arm(v.sysid) == mavlink.MAV_RESULT_ACCEPTED
    truth = {t["sysid"]: t for t in f.control.vehicles()}
    assert truth[1]["type"] == "quadrotor" and truth[2]["type"] == "ground_rover"
    assert truth[1]["armed"] and truth[2]["armed"]


@pytest.mark.mavswarm(fleet=["quad:1"])
def test_step_until_waits_in_simulated_time_and_resumes(mavswarm_fleet):
    f = mavswarm_fleet
    v = f.vehicles[0]
    with Gcs(v.pymavlink_out) as gcs:
        gcs.send_heartbeat()
        assert gcs.arm(v.sysid) == mavlink.MAV_RESULT_ACCEPTED
        assert gcs.takeoff(v.sysid, 8.0) == mavlink.MAV_RESULT_ACCEPTED
    t0 = f.sim_time_s()
    assert f.step_until(lambda: f.truth(v.sysid)["position_ned_m"][2] < -7.5, sim_s=40, slice_s=0.2)
    t1 = f.sim_time_s()
    # A climb to 8 m takes seconds of simulated time, never more than asked.
    assert 2.0 < t1 - t0 <= 40.5
    assert not f.control.clock()["paused"], "step_until left the clock paused"
    # A condition that never holds: False once sim_s has been stepped.
    t2 = f.sim_time_s()
    assert not f.step_until(lambda: False, sim_s=1.0, slice_s=0.25)
    assert f.sim_time_s() - t2 >= 1.0 - 1e-6


@pytest.mark.mavswarm(fleet=["rover:1"], speed=5)
def test_wait_sim_at_speed(mavswarm_fleet):
    f = mavswarm_fleet
    assert f.control.clock()["speed"] == pytest.approx(5.0)
    t0 = f.sim_time_s()
    t = f.wait_sim(4.0)
    assert t - t0 >= 4.0


def test_control_spawn_teleport_remove_reset(mavswarm_fleet_factory):
    f = mavswarm_fleet_factory(fleet=["quad:1"], speed=2)
    c = f.control
    new = f.spawn("boat", position_ned_m=(10.0, 0.0, 0.0))
    assert new.kind == "boat" and new.sysid == 2 and new in f.vehicles
    assert in_range(new.gcs_local) and in_range(new.api_remote)
    state = c.teleport(new.sysid, (0.0, 25.0, 0.0), yaw_deg=90.0)
    assert state["position_ned_m"][:2] == pytest.approx([0.0, 25.0], abs=0.01)
    assert f.truth(new.sysid)["position_ned_m"][1] == pytest.approx(25.0, abs=0.5)
    f.remove(new.sysid)
    assert f.sysids == [1] and [t["sysid"] for t in c.vehicles()] == [1]
    with pytest.raises(ControlError, match="404"):
        c.remove(new.sysid)
    clock = c.reset()
    assert clock["sim_time_s"] < 1.0


def test_factory_fleets_run_side_by_side_on_disjoint_ports(mavswarm_fleet_factory):
    a = mavswarm_fleet_factory(fleet=["quad:2"])
    b = mavswarm_fleet_factory(fleet=["plane:1"])
    ports = lambda f: {p for v in f.vehicles for p in (v.gcs_local, v.gcs_remote, v.api_local, v.api_remote)}
    assert not ports(a) & ports(b)
    assert a.control_url != b.control_url
    assert [v.kind for v in b.vehicles] == ["fixed_wing"]
    with Gcs(b.vehicles[0].pymavlink_in) as gcs:
        hb = gcs.heartbeat(1)
        assert hb is not None and hb.type == mavlink.MAV_TYPE_FIXED_WING
    assert a.stop() == 0 and b.proc.poll() is None


@pytest.mark.mavswarm(fleet=["quad:1"], record=True, speed=4)
def test_record_directory(mavswarm_fleet, tmp_path):
    f = mavswarm_fleet
    assert f.record_dir == tmp_path / "record"
    v = f.vehicles[0]
    with Gcs(v.pymavlink_out) as gcs:
        gcs.send_heartbeat()
        take_off(gcs, v.sysid, 3.0)
    assert f.stop() == 0
    names = {p.name for p in f.record_dir.iterdir()}
    assert {"summary.json", "vehicles.csv", "events.jsonl"} <= names, names
    assert any(n.endswith(".tlog") for n in names) and any(n.startswith("truth-") for n in names), names


def test_scenario_file_gets_free_ports_and_the_temporary_copy_goes(mavswarm_fleet_factory, tmp_path):
    scenario = tmp_path / "two.toml"
    scenario.write_text('[sim]\nphysics_rate_hz = 200.0\n\n[[fleet]]\nparams = "quad"\ncount = 2\n\n'
                        '[[fleet]]\nparams = "rover"\n')
    f = mavswarm_fleet_factory(scenario)
    assert [v.kind for v in f.vehicles] == ["multirotor", "multirotor", "rover"]
    assert all(in_range(v.api_remote) and in_range(v.gcs_local) for v in f.vehicles)
    assert "physics 200 Hz" in f.header
    copies = list(tmp_path.glob(".mavswarm-*.toml"))
    assert len(copies) == 1 and "[link]" in copies[0].read_text()
    assert f.stop() == 0
    assert not list(tmp_path.glob(".mavswarm-*.toml")), "the scenario copy with the [link] table stayed"


@pytest.mark.mavswarm("../../missions/base_station.toml", speed=2)
def test_marker_scenario_path_relative_to_the_test_file(mavswarm_fleet):
    f = mavswarm_fleet
    assert [v.kind for v in f.vehicles] == ["rover", "multirotor"]
    assert all(in_range(v.gcs_remote) for v in f.vehicles)
    # The quad starts hovering 8 m up (the scenario's start_alt_m).
    assert f.truth(2)["position_ned_m"][2] == pytest.approx(-8.0, abs=0.5)


def test_binary_lookup_order(tmp_path, monkeypatch):
    exe = tmp_path / "explicit"
    env = tmp_path / "env"
    on_path = tmp_path / "bin" / "mavswarm"
    for p in (exe, env, on_path):
        p.parent.mkdir(exist_ok=True)
        p.write_text("#!/bin/sh\n")
        p.chmod(0o755)
    monkeypatch.setenv("MAVSWARM_BIN", str(env))
    monkeypatch.setenv("PATH", str(on_path.parent))
    monkeypatch.setattr(binary_mod, "installed_binary", lambda: tmp_path / "installed")
    assert find_binary(exe) == str(exe)
    assert find_binary() == str(env)
    monkeypatch.delenv("MAVSWARM_BIN")
    assert find_binary() == str(tmp_path / "installed")
    monkeypatch.setattr(binary_mod, "installed_binary", lambda: None)
    assert find_binary() == str(on_path)
    monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))
    with pytest.raises(FileNotFoundError, match="MAVSWARM_BIN"):
        find_binary()
    monkeypatch.setenv("MAVSWARM_BIN", str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="no such file"):
        find_binary()


INNER = '''
import os, signal

PIDS = []

def test_session_fleet_first(mavswarm_fleet_session):
    PIDS.append(mavswarm_fleet_session.proc.pid)
    assert [v.kind for v in mavswarm_fleet_session.vehicles] == ["rover"]

def test_session_fleet_shared_then_fails(mavswarm_fleet_session, mavswarm_fleet):
    assert mavswarm_fleet_session.proc.pid == PIDS[0]
    print("PIDS", PIDS[0], mavswarm_fleet.proc.pid)
    assert mavswarm_fleet.proc.pid == -1, "failing on purpose"
'''


def plugin_args() -> list[str]:
    """`-p mavswarm.pytest_plugin` unless the installed package's entry
    point loads it already; with PYTHONPATH to python/ either way."""
    installed = any(ep.value == "mavswarm.pytest_plugin" for ep in entry_points(group="pytest11"))
    return [] if installed else ["-p", "mavswarm.pytest_plugin"]


def test_plugin_options_session_fixture_and_failure_report(tmp_path):
    (tmp_path / "test_inner.py").write_text(INNER)
    (tmp_path / "pytest.ini").write_text("[pytest]\nmavswarm_session_fleet = rover:1\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python"), "MAVSWARM_BIN": "/nonexistent"}
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist", *plugin_args(),
         "--mavswarm-bin", binary(), "--mavswarm-speed", "3",
         "-s", str(tmp_path / "test_inner.py")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
    )
    text = out.stdout + out.stderr
    assert out.returncode == 1, text
    assert "1 failed, 1 passed" in text, text
    # The failing test's report carries both fleets' output, the header
    # showing --mavswarm-speed and every vehicle line.
    sections = re.findall(r"mavswarm output \(pid (\d+), running\)", text)
    assert len(set(sections)) == 2, text
    assert "speed 3" in text and re.search(r"vehicle 0 sysid 1 type ground_rover", text), text
    pids = [int(x) for x in re.search(r"PIDS (\d+) (\d+)", text).groups()]
    for pid in pids:
        assert str(pid) in sections
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # stopped after the failing test and the session


def test_reserved_ports_are_held_until_a_client_binds_over_them():
    """The launcher's reservations: consecutive ports the OS gave, that no
    plain bind can take (another fleet, a port-0 socket) but a client with
    SO_REUSEADDR can, which then gets the datagrams; closed, they are free."""
    held = reserve_ports(3)
    ports = [s.getsockname()[1] for s in held]
    assert ports == [ports[0], ports[0] + 1, ports[0] + 2]
    plain = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    with pytest.raises(OSError):
        plain.bind(("127.0.0.1", ports[1]))
    plain.close()
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    client.bind(("127.0.0.1", ports[1]))
    client.settimeout(2)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.sendto(b"x", ("127.0.0.1", ports[1]))
    assert client.recv(16) == b"x"
    for s in [client, tx, *held]:
        s.close()
    free = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    free.bind(("127.0.0.1", ports[1]))
    free.close()


def test_a_scenario_with_its_own_link_table_gets_os_ports(mavswarm_fleet_factory):
    """A [link] table without ports (here: a first system ID) keeps its keys
    and gets the OS-picked ports added."""
    f = mavswarm_fleet_factory(scenario_text='[[fleet]]\nparams = "quad"\ncount = 2\n\n[link]\nfirst_sysid = 7\n')
    assert f.sysids == [7, 8]
    assert all(in_range(p) for v in f.vehicles for p in (v.gcs_local, v.api_local, v.gcs_remote, v.api_remote))
    assert len({v.gcs_local for v in f.vehicles} | {v.api_local for v in f.vehicles}) == 4
