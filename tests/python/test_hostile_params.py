"""Hostile parameter traffic against the real binary.

(a) The boat crash: PARAM_SET HL_DMPNG_LNR0 = 1e30 (and the other damping
    and mass values an attacker found) on the boat of the default fleet,
    then ARM and DO_REPOSITION. Every value is refused (the PARAM_VALUE echo
    carries the value in force, PARAM_ERROR VALUE_OUT_OF_RANGE goes to the
    requester), the process stays up and the boat still answers and moves.
(b) PARAM_REQUEST_LIST ten (and a hundred) times a second to the plane: every vehicle's
    heartbeat still arrives at 1 Hz of simulated time, and the plane's
    parameter list still arrives complete.

Ports: the OS picks them (conftest.start_fleet).
"""

from __future__ import annotations

import math
import subprocess
import time

import pytest
from conftest import ROOT, binary, start_fleet
from helpers import NAN, Gcs, mavlink

DEFAULT_FLEET = ["--fleet", "quad:3", "--fleet", "plane:1", "--fleet", "rover:1", "--fleet", "boat:1"]

# (name, value) the attacker used; each crashed or poisoned the boat.
HOSTILE_BOAT = [
    ("HL_DMPNG_LNR0", 1e30),
    ("HL_DMPNG_LNR1", 1e30),
    ("HL_DMPNG_QDRTC0", 1e30),
    ("HL_DMPNG_QDRTC1", 3.4e38),
    ("HL_DMPNG_QDRTC2", 1e30),
    ("HL_MSS_MTRX00", 1e-30),
    ("HL_DMPNG_LNR0", math.inf),
    ("HL_DMPNG_LNR0", NAN),
]


def read_param(gcs: Gcs, sysid: int, name: str):
    gcs.m.mav.param_request_read_send(sysid, 1, name.encode(), -1)
    return gcs.wait("PARAM_VALUE", cond=lambda m: m.param_id == name, sysid=sysid, timeout=3)


def test_hostile_boat_parameters_are_refused_and_the_boat_keeps_working():
    with start_fleet(DEFAULT_FLEET) as fleet:
        boat = next(v for v in fleet.vehicles if v.type == "surface_boat")
        with Gcs(f"udpin:127.0.0.1:{boat.api_remote}") as gcs:
            assert gcs.heartbeat(boat.sysid) is not None, "no heartbeat from the boat"
            for name, value in HOSTILE_BOAT:
                before = read_param(gcs, boat.sysid, name)
                assert before is not None, f"no PARAM_VALUE for {name}"
                gcs.drain()
                gcs.m.mav.param_set_send(boat.sysid, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32)
                echo = gcs.wait("PARAM_VALUE", cond=lambda m: m.param_id == name, sysid=boat.sysid, timeout=3)
                assert echo is not None, f"no echo for {name}={value}"
                assert echo.param_value == before.param_value, (
                    f"{name}={value} accepted: echo {echo.param_value}, was {before.param_value}")
                err = gcs.wait("PARAM_ERROR", cond=lambda m: m.param_id == name, sysid=boat.sysid, timeout=3)
                assert err is not None, f"no PARAM_ERROR for {name}={value}"
                assert err.error == mavlink.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, f"{name}: error {err.error}"
                assert err.target_system == gcs.sysid, f"PARAM_ERROR to {err.target_system}"
            # Arm and send it 30 m north: this panicked the process before.
            gp = gcs.wait("GLOBAL_POSITION_INT", sysid=boat.sysid, timeout=3)
            assert gp is not None
            start = gcs.wait("LOCAL_POSITION_NED", sysid=boat.sysid, timeout=3)
            assert gcs.arm(boat.sysid) == mavlink.MAV_RESULT_ACCEPTED
            lat = gp.lat / 1e7 + 30.0 / 111_195.0
            lon = gp.lon / 1e7
            res = gcs.command_result(
                boat.sysid, mavlink.MAV_CMD_DO_REPOSITION, (-1, 1, 0, NAN, lat, lon, 0))
            assert res == mavlink.MAV_RESULT_ACCEPTED, f"DO_REPOSITION: {res}"
            # Over ten seconds of simulated time the boat answers and heads north.
            t0 = start.time_boot_ms / 1000.0
            last = start
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and last.time_boot_ms / 1000.0 < t0 + 10.0:
                m = gcs.wait("LOCAL_POSITION_NED", sysid=boat.sysid, timeout=3)
                assert m is not None, "the boat stopped sending positions"
                last = m
            assert fleet.proc.poll() is None, "the process died:\n" + "\n".join(fleet.output[-30:])
            assert all(math.isfinite(x) for x in (last.x, last.y, last.vx, last.vy)), f"{last}"
            assert last.x - start.x > 3.0, f"the boat did not head north: {start.x:.1f} -> {last.x:.1f}"
            assert gcs.heartbeat(boat.sysid, timeout=3) is not None
            again = read_param(gcs, boat.sysid, "HL_DMPNG_LNR0")
            assert again is not None and abs(again.param_value - 77.55) < 1e-3


@pytest.mark.parametrize("rate_hz", [10, 100])
def test_param_list_flood_keeps_every_heartbeat_and_the_list_arrives_complete(rate_hz):
    with start_fleet(DEFAULT_FLEET) as fleet:
        plane = next(v for v in fleet.vehicles if v.type == "fixed_wing")
        sysids = sorted(v.sysid for v in fleet.vehicles)
        # Every vehicle streams to the shared GCS port; the plane's API link
        # carries the requests and the list.
        with Gcs(f"udpin:127.0.0.1:{fleet.vehicles[0].gcs_remote}") as tele, \
                Gcs(f"udpin:127.0.0.1:{plane.api_remote}") as api:
            assert api.heartbeat(plane.sysid) is not None
            for s in sysids:
                assert tele.heartbeat(s) is not None, f"no heartbeat from {s}"
            tele.drain()
            indices: set[int] = set()
            count = None
            beats = {s: 0 for s in sysids}
            # Simulated time per vehicle: first and last ATTITUDE time_boot_ms,
            # heartbeats counted between them.
            first: dict[int, float] = {}
            last: dict[int, float] = {}
            next_request = 0.0
            requests = 0
            end = time.monotonic() + 8.0
            while time.monotonic() < end:
                now = time.monotonic()
                if now >= next_request:
                    api.m.mav.param_request_list_send(plane.sysid, 1)
                    requests += 1
                    next_request = now + 1.0 / rate_hz
                m = api.m.recv_match(blocking=False)
                while m is not None:
                    if m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == plane.sysid:
                        indices.add(m.param_index)
                        count = m.param_count
                    m = api.m.recv_match(blocking=False)
                m = tele.m.recv_match(blocking=True, timeout=0.2 / rate_hz)
                while m is not None:
                    s = m.get_srcSystem()
                    if s in beats and m.get_srcComponent() == 1:
                        if m.get_type() == "ATTITUDE":
                            t = m.time_boot_ms / 1000.0
                            first.setdefault(s, t)
                            last[s] = t
                        elif m.get_type() == "HEARTBEAT" and s in first:
                            beats[s] += 1
                    m = tele.m.recv_match(blocking=False)
            assert requests >= 5 * rate_hz, f"only {requests} requests sent"
            assert fleet.proc.poll() is None, "the process died"
            for s in sysids:
                span = last.get(s, 0.0) - first.get(s, 0.0)
                assert span > 5.0, f"system {s}: only {span:.1f} s of simulated time seen"
                # 1 Hz heartbeats over `span` s of simulated time.
                assert span - 1.5 <= beats[s] <= span + 1.5, (
                    f"system {s}: {beats[s]} heartbeats in {span:.1f} s of simulated time")
            assert count is not None and count > 100, f"param_count {count}"
            assert indices == set(range(count)), (
                f"list incomplete: {len(indices)} of {count}, missing {sorted(set(range(count)) - indices)[:10]}")


def test_out_of_range_params_files_exit_2_naming_the_file_key_and_range(tmp_path):
    """`validate`, `params FILE` and `run` on params with a vanishing inertia
    (which panicked: "inertia tensor must be invertible") or an absurd
    mass: exit code 2 and a message naming the file and the key."""
    quad = (ROOT / "params" / "quad.toml").read_text()
    cases = {
        "tiny_inertia.toml": (
            quad.replace("inertia_kg_m2 = [[0.02167, 0.0, 0.0], [0.0, 0.02167, 0.0], [0.0, 0.0, 0.040]]",
                         "inertia_kg_m2 = [[1e-300, 0.0, 0.0], [0.0, 1e-300, 0.0], [0.0, 0.0, 1e-300]]"),
            "airframe.inertia_kg_m2"),
        "huge_mass.toml": (quad.replace("mass_kg = 2.064", "mass_kg = 1e30"), "airframe.mass_kg"),
    }
    for name, (text, key) in cases.items():
        assert text != quad, name
        params = tmp_path / name
        params.write_text(text)
        scenario = tmp_path / f"scenario-{name}"
        scenario.write_text(f'[[fleet]]\nparams = "{params}"\n')
        for args in (["validate", str(scenario)], ["params", str(params)], ["run", str(scenario), "--duration", "1"]):
            r = subprocess.run([binary(), *args], cwd=ROOT, capture_output=True, text=True, timeout=20)
            out = r.stdout + r.stderr
            assert r.returncode == 2, f"{args}: exit code {r.returncode}:\n{out}"
            assert "panicked" not in out, f"{args}:\n{out}"
            assert name in out and key in out, f"{args}: does not name {name} and {key}:\n{out}"
    r = subprocess.run([binary(), "params", str(tmp_path / "huge_mass.toml")], cwd=ROOT, capture_output=True, text=True, timeout=20)
    assert "[0.01, 10000] kg" in r.stderr, r.stderr
