"""MAVProxy 1.8.75 `wp load`, `wp list` and `wp set` against an
ArduPilot-flavored vehicle, scripted through stdin (requirements §11)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from conftest import ROOT, start_fleet


def mavproxy() -> str:
    exe = Path(sys.executable).with_name("mavproxy.py")
    return str(exe) if exe.exists() else (shutil.which("mavproxy.py") or "mavproxy.py")


def test_mavproxy_wp_load_list_and_set():
    scenario = '[[fleet]]\nparams = "quad"\nflavor = "ardupilot"\n'
    wpl = ROOT / "missions" / "quad_square_ardupilot.waypoints"
    rows = len(wpl.read_text().splitlines()) - 1
    with start_fleet([], scenario=scenario) as fleet:
        v = fleet.vehicles[0]
        # MAVProxy executes commands as it reads them, so they are paced.
        script = f'sleep 5; echo "wp load {wpl}"; sleep 4; echo "wp list"; sleep 4; echo "wp set 2"; sleep 3'
        with tempfile.TemporaryDirectory() as cwd:
            out = subprocess.run(
                f"({script}) | timeout 60 {mavproxy()} --master=udpout:127.0.0.1:{v.gcs_local} --no-state",
                shell=True,
                cwd=cwd,
                capture_output=True,
                text=True,
            ).stdout
    assert f"Loaded {rows} waypoints" in out, out
    assert f"Sent all {rows} waypoints" in out, out
    assert "Got MISSION_ACK: TYPE_MISSION: ACCEPTED" in out, out
    assert f"Requesting {rows} waypoints" in out, out
    # The listing shows every row, home included, with the file's values.
    listing = [l for l in out.splitlines() if " cur=" in l and " auto=" in l]
    assert len(listing) == rows, listing
    assert listing[1].startswith("22 3 47.3977420000 8.5455940000 10.000000"), listing
    assert "DO_SET_MISSION_CURRENT: ACCEPTED" in out, out
    assert "waypoint 2" in out, out
