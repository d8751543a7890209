"""Issue 23: `mavswarm run SCENARIO --record DIR` with a quad and a rover
flying the shipped `.plan` missions, started by `[[script]]` (no GCS
uploads): the scenario's missions are announced (`mission_uploaded`),
counted in summary.json and vehicles.csv, their legs give a tracking error
in the truth CSV, the battery columns are there, and `mavswarm plot` draws
their waypoints."""

from __future__ import annotations

import csv
import json
import subprocess
import tempfile
import time
from pathlib import Path

from conftest import binary, start_fleet

SCENARIO = """
[[fleet]]
params = "quad"
mission = "missions/quad_square.plan"

[[fleet]]
params = "rover"
mission = "missions/rover_loop.plan"

[[script]]
t_s = 1.0
action = "arm"

[[script]]
t_s = 2.0
action = "mission"
"""


def summary_of(rec: Path):
    try:
        return json.loads((rec / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def test_scenario_missions_are_counted_tracked_and_plotted():
    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / "rec"
        with start_fleet(["--speed", "5", "--record", str(rec)], scenario=SCENARIO) as fleet:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                s = summary_of(rec)
                if s and len(s["vehicles"]) == 2 and all(v["mission_complete"] for v in s["vehicles"]):
                    break
                time.sleep(0.5)
            assert fleet.stop() == 0
        s = summary_of(rec)
        got = [(v["kind"], v["mission_items"], v["mission_items_reached"], v["mission_complete"])
               for v in s["vehicles"]]
        assert got == [("multirotor", 6, 6, True), ("rover", 4, 4, True)], got
        quad = s["vehicles"][0]
        assert quad["tracking_by_mode"]["mission"]["rms_m"] > 0.0, quad
        assert quad["max_tracking_error_m"] > 0.0
        assert quad["energy_j"] > quad["shaft_energy_j"] > 0.0
        assert quad["battery_used_mah"] > 0.0 and 0.0 < quad["battery_soc_end"] < 1.0

        events = [json.loads(line) for line in (rec / "events.jsonl").read_text().splitlines()]
        uploads = {e["sysid"]: e for e in events if e["event"] == "mission_uploaded"}
        assert sorted(uploads) == [1, 2], uploads
        assert uploads[1]["items"] == 6 and len(uploads[1]["waypoints_ned_m"]) >= 4

        with open(rec / "truth-1.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        legs = [r for r in rows if r["mode"] == "mission" and r["cross_track_m"] != ""]
        assert len(legs) > 50, len(legs)
        assert any(float(r["cross_track_m"]) > 0.01 for r in legs)
        assert all(r["battery_v"] != "" and r["battery_soc"] != "" for r in rows)
        before_arm = [r for r in rows if r["armed"] == "0"]
        assert before_arm and all(r["target_n_m"] == "" and r["tracking_error_m"] == "" for r in before_arm)

        with open(rec / "vehicles.csv", newline="") as f:
            table = list(csv.DictReader(f))
        assert [(r["mission_items"], r["mission_items_reached"], r["mission_complete"]) for r in table] == \
            [("6", "6", "1"), ("4", "4", "1")], table

        layout = Path(tmp) / "layout.json"
        out = subprocess.run([str(binary()), "plot", str(rec), "--out", str(Path(tmp) / "p.png"),
                              "--layout-json", str(layout)], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        tracks = json.loads(layout.read_text())["tracks"]
        assert all(len(t["waypoints"]) >= 4 for t in tracks), tracks
        assert [t["label"] for t in tracks] == ["sysid 1 multirotor x500", "sysid 2 rover sitl_rover"]
