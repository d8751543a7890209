"""The README's commands, run as the README gives them.

- "A first flight in a minute": the demo command (`cargo run --release --
  run missions/demo.toml --view`, with the built binary for `cargo run
  --release --`) prints the view's URL before `ready`; the page loads in
  Chromium and lists the four vehicles; the quad and the plane climb (the
  altitude the page shows rises), the rover and the boat drive off.
- "Connecting clients": the MAVSDK and pymavlink snippets, taken from the
  README's text, run against a fleet of the default kinds on free ports
  (the README's ports replaced by the fleet's) and take vehicle 0 off;
  MAVProxy on the fleet's GCS port (the README's command, with
  test_mavproxy's `--no-state` runner) sees it and the README's PX4 mode
  tip is accepted.

The fleets here take free ports (the demo's scenario gets a [link] table
from the launcher); the default fleet on the PX4 ports is checked in
test_pymavlink_basic.py, the one file that uses those ports. The test
command itself is what runs this file.
"""
from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, binary, launch_fleet

README = (ROOT / "README.md").read_text()
DEFAULT_KINDS = ["--fleet", "quad:3", "--fleet", "plane:1", "--fleet", "rover:1", "--fleet", "boat:1"]


def snippet(name: str) -> str:
    """The ```python block after `<!-- snippet: NAME -->` in the README."""
    m = re.search(rf"<!-- snippet: {name} -->\s*```python\n(.*?)```", README, re.S)
    assert m, f"README has no ```python block after <!-- snippet: {name} -->"
    return m.group(1)


def sh_block_after(heading: str) -> list[str]:
    """The commands of the first ```sh block under the README's `## heading`."""
    sec = README.split(f"\n## {heading}\n", 1)[1]
    block = sec.split("```sh\n", 1)[1].split("```", 1)[0]
    return [line.split("#", 1)[0].strip() for line in block.strip().split("\n")]


def run_snippet(code: str, timeout: float = 90.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)


def test_the_two_commands_are_the_ones_ci_runs():
    assert sh_block_after("Two commands") == ["cargo run --release", "scripts/test.sh"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert re.search(r"^(exec )?(bash )?scripts/test\.sh\b", ci, re.M), ci


def test_the_demo_prints_the_view_url_and_its_vehicles_fly():
    from test_view import CHROMIUM, alt_js, open_page, rows, sync_playwright, wait_rows

    [cmd] = [c for c in sh_block_after("A first flight in a minute") if c]
    prefix = "cargo run --release -- "
    assert cmd.startswith(prefix), cmd
    args = cmd[len(prefix):].split()
    assert args[:2] == ["run", "missions/demo.toml"] and "--view" in args, args
    scenario = ROOT / args[1]
    extra = [a for a in args[2:]] + ["--speed", "4"]
    fleet = launch_fleet(scenario=scenario, args=extra, binary=binary(), cwd=ROOT, control=False,
                         wait_ready=False, timeout=30)
    try:
        out = fleet.output
        url = fleet.wait_line(r"^view (http://127\.0\.0\.1:\d+/)$").group(1)
        assert out.index(f"view {url}") < out.index("ready"), out
        assert [v.kind for v in fleet.vehicles] == ["multirotor", "fixed_wing", "rover", "boat"]
        if sync_playwright is None or CHROMIUM is None:
            pytest.skip("the demo's page is not checked: no Playwright or no chromium "
                        "(apt-get install chromium; pip install -r tests/python/requirements.txt)")
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                  args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
            try:
                page, errors = open_page(b, url)
                wait_rows(page, 4)
                shown = rows(page)
                assert {s: r["kind"] for s, r in shown.items()} == {
                    1: "multirotor", 2: "plane", 3: "rover", 4: "boat"}, shown
                # The scenario arms at 1 s and starts the missions at 2 s:
                # the quad climbs to its 10 m, the plane rolls and climbs.
                page.wait_for_function(f"{alt_js(1)} > 5 && {alt_js(2)} > 5", timeout=60_000)
                page.close()
                assert errors == [], errors
            finally:
                b.close()
        # The ground vehicles drove off their spawn points on their loops.
        from mavswarm import Control
        ctl = Control(url)
        start = {3: (0.0, 5.0), 4: (0.0, 40.0)}
        for sysid, (n0, e0) in start.items():
            n, e, _ = ctl.truth(sysid)["position_ned_m"]
            assert math.hypot(n - n0, e - e0) > 3.0, f"vehicle {sysid} still at ({n:.1f}, {e:.1f})"
    finally:
        fleet.stop()


def test_the_pymavlink_snippet_takes_vehicle_0_off():
    code = snippet("pymavlink")
    assert "udpout:127.0.0.1:18570" in code
    with launch_fleet(args=DEFAULT_KINDS, binary=binary(), cwd=ROOT, timeout=30) as fleet:
        v = fleet.vehicles[0]
        r = run_snippet(code.replace("127.0.0.1:18570", f"127.0.0.1:{v.gcs_local}"))
        assert r.returncode == 0, r.stdout + r.stderr
        m = re.search(r"system (\d+) at ([\d.]+) m", r.stdout)
        assert m, r.stdout + r.stderr
        assert int(m.group(1)) == v.sysid and float(m.group(2)) > 3.9, r.stdout
        # The ground truth agrees: vehicle 0 is in the air, the others are not.
        assert fleet.truth(v.sysid)["position_ned_m"][2] < -3.5
        assert all(fleet.truth(o.sysid)["position_ned_m"][2] > -0.5 for o in fleet.vehicles[1:])


def test_the_mavsdk_snippet_takes_vehicle_0_off():
    pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python 4.x is not installed in this venv")
    code = snippet("mavsdk")
    assert "udpin://127.0.0.1:14540" in code
    with launch_fleet(args=DEFAULT_KINDS, binary=binary(), cwd=ROOT, timeout=30) as fleet:
        v = fleet.vehicles[0]
        r = run_snippet(code.replace("udpin://127.0.0.1:14540", v.mavsdk))
        assert r.returncode == 0, r.stdout + r.stderr
        m = re.search(r"flying at ([\d.]+) m", r.stdout)
        assert m and float(m.group(1)) >= 2.0, r.stdout + r.stderr
        assert fleet.truth(v.sysid)["position_ned_m"][2] < -1.5
        assert all(fleet.truth(o.sysid)["position_ned_m"][2] > -0.5 for o in fleet.vehicles[1:])


def test_every_docs_page_the_readme_names_exists():
    names = set(re.findall(r"\]\((docs/[\w.-]+\.md)\)", README))
    assert len(names) > 10, names
    assert all((ROOT / n).is_file() for n in names), [n for n in names if not (ROOT / n).is_file()]
    assert Path(ROOT / "docs" / "img" / "live-view.png").stat().st_size > 10_000


def test_the_mavproxy_command_sees_the_fleet_and_sets_a_px4_mode(tmp_path):
    from test_mavproxy import MavProxy

    m = re.search(r"```sh\n(mavproxy\.py --master=udpin:127\.0\.0\.1:14550)\n```", README)
    assert m, "README has no mavproxy.py block"
    tip = re.search(r"for PX4 use `(long DO_SET_MODE [\d ]+)`", README)
    assert tip, "README has no DO_SET_MODE tip for PX4"
    with launch_fleet(args=DEFAULT_KINDS, binary=binary(), cwd=ROOT, timeout=30) as fleet:
        port = fleet.vehicles[0].gcs_remote
        assert m.group(1).split("udpin:127.0.0.1:")[1] == "14550"
        with MavProxy(port, tmp_path) as mp:
            assert mp.wait_for(r"online system 1|Detected vehicle 1:1", 20) is not None, mp.output()
            n = len(mp.lines)
            mp.send("vehicle 1")
            mp.send(tip.group(1))
            hit = mp.wait_for(r"Got COMMAND_ACK: DO_SET_MODE: (\w+)", 10, n)
            assert hit is not None and hit[2].group(1) == "ACCEPTED", mp.output()
        assert fleet.truth(1)["mode"] != "hold", fleet.truth(1)["mode"]
