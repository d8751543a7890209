"""`mavswarm run --record DIR` against the real binary (issue 14, phase 2).

A PX4 quad is flown with pymavlink (arm, takeoff to 10 m, a 2-item mission,
land, disarm) while the run records; then the recording is read back:
pymavlink reads the .tlog (one HEARTBEAT per simulated second; its
GLOBAL_POSITION_INT agrees with the truth CSV within a centimetre at the
same times), the truth CSV shows the 10 m climb, and events.jsonl lists
arm, takeoff, the items reached, landing and disarm in order. A `kill -9`
of a recording run leaves files that parse up to their last whole record,
and an unwritable directory stops the run at start with exit code 1.

Ports: the OS picks them (conftest.start_fleet).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from pymavlink import mavutil, mavwp

from conftest import ROOT, binary, start_fleet
from mavswarm.fleet import os_link_table

ML = mavutil.mavlink
EPOCH_S = 1_767_225_600  # the default [sim] epoch_unix_s, 2026-01-01T00:00:00Z
HOME_LAT = 47.397742
M_PER_DEG_LAT = 111_195.0
M_PER_DEG_LON = 111_195.0 * math.cos(math.radians(HOME_LAT))
HOME_LON = 8.545594
PX4_MISSION = (29, 4, 4)


def connect(port: int):
    m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=245, source_component=190)
    m.mav.heartbeat_send(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    assert m.wait_heartbeat(timeout=10) is not None, "no HEARTBEAT"
    return m


_beat = [0.0]


def beat(m):
    now = time.monotonic()
    if now - _beat[0] >= 0.5:
        _beat[0] = now
        m.mav.heartbeat_send(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def recv(m, types, timeout=10.0, condition=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        beat(m)
        msg = m.recv_match(type=types, blocking=True, timeout=0.5, condition=condition)
        if msg is not None:
            return msg
    raise AssertionError(f"no {types} ({condition}) within {timeout} s")


def command(m, sysid, cmd, *params):
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(sysid, 1, cmd, 0, *p)
    return recv(m, "COMMAND_ACK", condition=f"COMMAND_ACK.command=={cmd}").result


def waypoint(sysid, seq, north, east, alt):
    x = round((HOME_LAT + north / M_PER_DEG_LAT) * 1e7)
    y = round((HOME_LON + east / M_PER_DEG_LON) * 1e7)
    return ML.MAVLink_mission_item_int_message(
        sysid, 1, seq, ML.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, ML.MAV_CMD_NAV_WAYPOINT, 0, 1,
        0.0, 1.0, 0.0, float("nan"), x, y, alt, 0)


def upload(m, sysid, loader):
    m.mav.mission_count_send(sysid, 1, loader.count(), 0)
    while True:
        msg = recv(m, ["MISSION_REQUEST_INT", "MISSION_ACK"])
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        m.mav.send(loader.wp(msg.seq))


def read_truth(path: Path):
    text = path.read_text()
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    return header, [dict(zip(header, r)) for r in body if len(r) == len(header)]


def fly(m, sysid):
    assert command(m, sysid, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
    assert command(m, sysid, ML.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, 10) == ML.MAV_RESULT_ACCEPTED
    recv(m, "GLOBAL_POSITION_INT", timeout=60, condition="GLOBAL_POSITION_INT.relative_alt>9700")
    loader = mavwp.MAVWPLoader(target_system=sysid, target_component=1)
    for i, (n, e) in enumerate([(8.0, 0.0), (8.0, 8.0)]):
        loader.add(waypoint(sysid, i, n, e, 10.0))
    assert upload(m, sysid, loader) == ML.MAV_MISSION_ACCEPTED
    assert command(m, sysid, ML.MAV_CMD_DO_SET_MODE, *PX4_MISSION) == ML.MAV_RESULT_ACCEPTED
    reached = []
    while len(reached) < 2:
        reached.append(recv(m, "MISSION_ITEM_REACHED", timeout=60).seq)
    assert reached == [0, 1]
    assert command(m, sysid, ML.MAV_CMD_NAV_LAND, 0, 0, 0, float("nan"), 0, 0, 0) == ML.MAV_RESULT_ACCEPTED
    # Landed and disarmed (PX4 disarms a few seconds after touchdown).
    recv(m, "HEARTBEAT", timeout=90,
         condition=f"HEARTBEAT.get_srcSystem()=={sysid} and not (HEARTBEAT.base_mode & 128)")


def test_recorded_flight_reads_back():
    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / "rec"
        with start_fleet(["--fleet", "quad:1", "--speed", "3", "--record", str(rec)]) as fleet:
            v = fleet.vehicles[0]
            m = connect(v.gcs_local)
            fly(m, v.sysid)
            m.close()
            assert fleet.stop() == 0
        names = sorted(p.name for p in rec.iterdir())
        for f in [f"vehicle-{v.sysid}.tlog", f"truth-{v.sysid}.csv", "events.jsonl", "summary.json", "vehicles.csv"]:
            assert f in names, names
        summary = json.loads((rec / "summary.json").read_text())
        duration = summary["duration_s"]
        assert summary["write_failed"] is False and summary["dropped_records"] == 0

        header, truth = read_truth(rec / f"truth-{v.sysid}.csv")
        assert len(header) == 54 and header[0] == "time_s"
        by_time = {round(float(r["time_s"]) * 1e4): r for r in truth}
        ups = [-float(r["pos_d_m"]) for r in truth]
        assert ups[0] < 0.5 and max(ups) > 9.5, "the commanded 10 m climb"

        events = [json.loads(line) for line in (rec / "events.jsonl").read_text().splitlines()]
        # The vehicle also sends a HEARTBEAT at once on an arming or mode
        # change (as PX4 does), besides the 1 Hz stream on whole seconds.
        change_times = [e["t_s"] for e in events if e["event"] in ("arm", "disarm", "mode_change")]
        log = mavutil.mavlink_connection(str(rec / f"vehicle-{v.sysid}.tlog"))
        heartbeats, matched, stamps = 0, 0, []
        while True:
            msg = log.recv_match()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            stamps.append(msg._timestamp)
            if msg.get_srcSystem() != v.sysid:
                continue
            if msg.get_type() == "HEARTBEAT":
                t = msg._timestamp - EPOCH_S
                # A change's HEARTBEAT may fall within 5 ms of a whole
                # second: it is a change's, not the stream's.
                if any(abs(t - c) < 0.005 for c in change_times):
                    continue
                assert abs(t - round(t)) < 0.005, f"HEARTBEAT at {t} s"
                heartbeats += 1
            elif msg.get_type() == "GLOBAL_POSITION_INT":
                t = msg._timestamp - EPOCH_S
                row = by_time.get(round(t * 1e4))
                if row is None:
                    continue
                dn = (msg.lat * 1e-7 - float(row["lat_deg"])) * M_PER_DEG_LAT
                de = (msg.lon * 1e-7 - float(row["lon_deg"])) * M_PER_DEG_LON
                du = msg.alt * 1e-3 - float(row["alt_msl_m"])
                assert max(abs(dn), abs(de), abs(du)) < 0.01, (t, dn, de, du)
                matched += 1
        assert abs(heartbeats - duration) <= 1.0, (heartbeats, duration)
        assert matched >= 10, matched
        assert stamps == sorted(stamps), "tlog stamps in time order"
        assert EPOCH_S <= stamps[0] and stamps[-1] <= EPOCH_S + duration + 0.01

        times = [e["t_s"] for e in events]
        assert times == sorted(times)
        names = [e["event"] + (":" + e.get("mode", str(e.get("seq", "")))) for e in events]
        want = ["spawn:", "arm:", "mode_change:takeoff", "mission_item_reached:0", "mission_item_reached:1",
                "mode_change:land", "disarm:"]
        pos = 0
        for w in want:
            assert w in names[pos:], f"{w} after {names[:pos]} in {names}"
            pos = names.index(w, pos) + 1
        uploads = [e for e in events if e["event"] == "mission_uploaded"]
        assert [u["items"] for u in uploads] == [2], uploads
        # The uploaded waypoints, NED from the origin (home), within 5 cm.
        got = uploads[0]["waypoints_ned_m"]
        assert len(got) == 2, got
        for (n, e, d), (wn, we) in zip(got, [(8.0, 0.0), (8.0, 8.0)]):
            assert abs(n - wn) < 0.05 and abs(e - we) < 0.05 and abs(d + 10.0) < 0.05, got
        cmds = [e for e in events if e["event"] == "command"]
        assert any(c["command"] == "MAV_CMD_COMPONENT_ARM_DISARM" and c["result"] == "accepted" for c in cmds)
        assert any(c["command"] == "MAV_CMD_NAV_TAKEOFF" and c["result"] == "accepted" for c in cmds)


def test_kill_9_leaves_files_that_parse():
    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / "rec"
        with start_fleet(["--fleet", "quad:1", "--speed", "2", "--record", str(rec)]) as fleet:
            time.sleep(3.0)  # the writer flushes at least once a wall second
            fleet.proc.send_signal(signal.SIGKILL)
            fleet.proc.wait()
        sysid = fleet.vehicles[0].sysid
        data = (rec / f"vehicle-{sysid}.tlog").read_bytes()
        assert len(data) > 0
        log = mavutil.mavlink_connection(str(rec / f"vehicle-{sysid}.tlog"))
        n = 0
        while (msg := log.recv_match()) is not None:
            if msg.get_type() != "BAD_DATA":
                n += 1
        assert n > 10
        text = (rec / f"truth-{sysid}.csv").read_text()
        lines = text.split("\n")
        complete = lines[:-1]  # after the last newline: at most a cut record
        assert len(complete) > 2
        width = len(complete[0].split(","))
        assert all(len(line.split(",")) == width for line in complete)
        for line in (rec / "events.jsonl").read_text().split("\n")[:-1]:
            json.loads(line)


def test_unwritable_record_dir_is_an_error_at_start():
    with tempfile.TemporaryDirectory() as tmp:
        blocker = Path(tmp) / "file"
        blocker.write_text("not a directory")
        bad = blocker / "rec"
        scenario = Path(tmp) / "s.toml"
        # It must fail before binding: every port 0 (nothing streams anywhere).
        scenario.write_text("fleet = []\n" + os_link_table(0, 0))
        r = subprocess.run([binary(), "run", str(scenario), "--fleet", "quad:1", "--record", str(bad)],
                           cwd=ROOT, capture_output=True, text=True, timeout=30)
        assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
        assert str(bad) in r.stderr
        assert "ready" not in r.stdout
