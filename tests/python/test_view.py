"""The live view (`mavswarm run --view`, `mavswarm view DIR`) in a real
browser: Debian's chromium, driven by Playwright for Python through the
system executable (no browser download). Without chromium or Playwright the
tests skip and say why.

Every value the page shows is checked against the protocol (pymavlink) or
the control endpoint's own routes; waits are bounded, nothing is timed.
Ports: 35000-35990 (the fleets' links from 35000, control ports from 35900).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import pytest

from conftest import ROOT, binary, start_fleet
from helpers import Gcs, mavlink

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - the skip says it
    sync_playwright = None

CHROMIUM = os.environ.get("MAVSWARM_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
PORT_BASE = 35000
ARTIFACTS = ROOT / "tests" / "python" / "artifacts"
# The built-in default fleet (three quads, a plane, a rover, a boat) with its
# pond, on this file's ports.
POND = (
    "fleet = []\n\n[[water.area]]\n"
    "polygon_ned_m = [[-150.0, 22.5], [-150.0, 200.0], [150.0, 200.0], [150.0, 22.5]]\n"
)
DEFAULT_FLEET = ["--fleet", "quad:3", "--fleet", "plane:1", "--fleet", "rover:1", "--fleet", "boat:1"]
KINDS = {1: "multirotor", 2: "multirotor", 3: "multirotor", 4: "plane", 5: "rover", 6: "boat"}

if sync_playwright is None:
    pytestmark = pytest.mark.skip(
        reason="browser tests skipped: Playwright for Python is not installed "
        "(pip install -r tests/python/requirements.txt)")
elif CHROMIUM is None:
    pytestmark = pytest.mark.skip(
        reason="browser tests skipped: no chromium on PATH (apt-get install chromium, "
        "or set MAVSWARM_CHROMIUM to a Chromium executable)")


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        yield b
        b.close()


def http(port: int, method: str, path: str, body: dict | None = None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, method=method,
                                 headers={"Content-Type": "application/json"} if body is not None else {})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def view_url(fleet) -> str:
    return fleet.wait_line(r"^view (http://127\.0\.0\.1:\d+/)$").group(1)


def open_page(browser, url: str, frames: int = 3):
    """The page at `url` once it drew `frames` frames, and the list its
    console errors and uncaught exceptions go to."""
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))
    page.goto(url)
    page.wait_for_function(f"Number(document.body.dataset.frames || 0) >= {frames}", timeout=20_000)
    return page, errors


def rows(page) -> dict[int, dict[str, str]]:
    """The vehicle list as shown: sysid -> {column: text}."""
    out = {}
    for tr in page.locator("#vehicle-table tbody tr").all():
        cells = {c: tr.locator(f"td.{c}").inner_text() for c in ("sysid", "kind", "mode", "armed", "alt", "speed")}
        out[int(cells["sysid"])] = cells
    return out


def wait_rows(page, n: int) -> None:
    page.wait_for_function(f"document.querySelectorAll('#vehicle-table tbody tr').length === {n}", timeout=10_000)


def alt_js(sysid: int) -> str:
    return f"Number(document.querySelector('#vehicle-table tbody tr[data-sysid=\"{sysid}\"] td.alt').textContent)"


def test_the_page_lists_the_default_fleet_by_kind_without_console_errors(browser):
    control = 35900
    with start_fleet([*DEFAULT_FLEET, "--view", "--control-port", str(control)], scenario=POND,
                     port_base=PORT_BASE) as fleet:
        url = view_url(fleet)
        assert url == f"http://127.0.0.1:{control}/"
        out = fleet.output
        assert out.index(f"view {url}") < out.index("ready"), out
        page, errors = open_page(browser, url)
        wait_rows(page, 6)
        shown = rows(page)
        assert {s: r["kind"] for s, r in shown.items()} == KINDS
        # The same vehicles the control endpoint lists, by MAV_TYPE.
        types = {v["sysid"]: v["type"] for v in http(control, "GET", "/vehicles")}
        assert types == {1: "quadrotor", 2: "quadrotor", 3: "quadrotor", 4: "fixed_wing",
                         5: "ground_rover", 6: "surface_boat"}
        assert all(r["armed"] == "no" and float(r["alt"]) == 0.0 for r in shown.values()), shown
        # The boat's pond is drawn from GET /view/world.
        assert page.evaluate("S.world.water.length") == 1
        page.close()
        assert errors == [], errors


def test_the_altitude_shown_rises_after_a_takeoff(browser):
    control = 35901
    with start_fleet(["--fleet", "quad:1", "--view", "--control-port", str(control), "--speed", "2"],
                     port_base=PORT_BASE) as fleet:
        page, errors = open_page(browser, view_url(fleet))
        wait_rows(page, 1)
        assert page.evaluate(alt_js(1)) == 0.0
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            assert gcs.heartbeat(1) is not None
            assert gcs.arm(1) == mavlink.MAV_RESULT_ACCEPTED
            assert gcs.takeoff(1, 8.0) == mavlink.MAV_RESULT_ACCEPTED
            page.wait_for_function(f"{alt_js(1)} > 7.0", timeout=30_000)
            # What the page shows is what the vehicle reports, once it holds.
            msg, used = gcs.wait_position(1, (None, None, -8.0), tol=0.3, max_speed=0.2, sim_timeout=20)
            assert used is not None, msg
        page.wait_for_function(f"Math.abs({alt_js(1)} - 8.0) < 0.5", timeout=10_000)
        row = rows(page)[1]
        assert row["armed"] == "yes"
        assert page.evaluate("S.vals[5] & 2") == 2, "the state byte says in the air"
        page.close()
        assert errors == [], errors


def test_pause_stops_the_clock_on_the_page_and_on_get_clock(browser):
    control = 35902
    with start_fleet(["--fleet", "quad:1", "--view", "--control-port", str(control)],
                     port_base=PORT_BASE) as fleet:
        page, errors = open_page(browser, view_url(fleet))
        page.click("#btn-pause")
        page.wait_for_function("document.getElementById('clock-paused').textContent === 'paused'", timeout=10_000)
        shown = page.inner_text("#clock-time")
        c1 = http(control, "GET", "/clock")
        assert c1["paused"] is True
        frames = page.evaluate("S.frames")
        # Frames keep coming while paused; the time they carry does not move.
        page.wait_for_function(f"S.frames >= {frames + 5}", timeout=10_000)
        assert page.inner_text("#clock-time") == shown
        c2 = http(control, "GET", "/clock")
        assert c2["sim_time_s"] == c1["sim_time_s"] and c2["ticks"] == c1["ticks"]
        assert float(shown.split()[0]) == pytest.approx(c1["sim_time_s"], abs=0.01)
        page.click("#btn-resume")
        page.wait_for_function(f"S.clock.sim_time_s > {c1['sim_time_s']} + 0.5", timeout=10_000)
        assert http(control, "GET", "/clock")["paused"] is False
        page.close()
        assert errors == [], errors


def test_a_spawn_from_the_form_adds_a_vehicle_that_heartbeats_on_its_printed_port(browser):
    control = 35903
    with start_fleet(["--fleet", "quad:1", "--view", "--control-port", str(control)],
                     port_base=PORT_BASE) as fleet:
        page, errors = open_page(browser, view_url(fleet))
        wait_rows(page, 1)
        since = len(fleet.output)
        page.select_option("#spawn-params", "rover")
        page.fill("#spawn-n", "12")
        page.fill("#spawn-e", "-8")
        page.click("#btn-spawn")
        page.wait_for_function("document.getElementById('spawn-result').dataset.sysid !== undefined", timeout=10_000)
        sysid = int(page.get_attribute("#spawn-result", "data-sysid"))
        gcs_local = page.get_attribute("#spawn-result", "data-gcs")
        line = fleet.wait_line(rf"^vehicle \d+ sysid {sysid} type ground_rover .* gcs (\S+) -> ", since=since)
        assert line.group(1) == gcs_local
        wait_rows(page, 2)
        assert rows(page)[sysid]["kind"] == "rover"
        # A GCS talking to the printed port gets the new vehicle's heartbeat.
        with Gcs(f"udpout:{gcs_local}") as gcs:
            hb = None
            for _ in range(10):
                gcs.m.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                hb = gcs.heartbeat(sysid, timeout=1.0)
                if hb is not None:
                    break
            assert hb is not None, f"no HEARTBEAT from sysid {sysid} on {gcs_local}"
            assert hb.type == mavlink.MAV_TYPE_GROUND_ROVER
        # It stands where the form put it.
        page.wait_for_function(
            f"(() => {{ const i = S.meta.findIndex(m => m[2] === {sysid}); "
            "return i >= 0 && S.vals[i * 7] === 120 && S.vals[i * 7 + 1] === -80; })()", timeout=10_000)
        page.close()
        assert errors == [], errors


def test_a_screenshot_of_the_default_fleet_flying(browser):
    control = 35904
    with start_fleet([*DEFAULT_FLEET, "--view", "--control-port", str(control), "--speed", "2"],
                     scenario=POND, port_base=PORT_BASE) as fleet:
        page, errors = open_page(browser, view_url(fleet))
        wait_rows(page, 6)
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            for sysid, alt in ((1, 10.0), (2, 15.0), (3, 20.0), (4, 40.0)):
                assert gcs.heartbeat(sysid) is not None
                assert gcs.arm(sysid) == mavlink.MAV_RESULT_ACCEPTED
                assert gcs.takeoff(sysid, alt) == mavlink.MAV_RESULT_ACCEPTED
            page.wait_for_function(f"{alt_js(3)} > 15 && {alt_js(4)} > 20", timeout=60_000)
        page.click("#btn-fit")
        page.wait_for_timeout(500)
        in_air = page.evaluate("[0,1,2,3].filter(i => S.vals[i * 7 + 5] & 2).length")
        assert in_air == 4
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        path = ARTIFACTS / "view-default-fleet.png"
        page.screenshot(path=str(path))
        print(f"\nlive view screenshot: {path}")
        assert path.stat().st_size > 10_000
        page.close()
        assert errors == [], errors


def test_mavswarm_view_replays_a_recording_with_a_time_slider(browser, tmp_path):
    rec = tmp_path / "rec"
    with start_fleet(["--fleet", "quad:1", "--record", str(rec), "--speed", "4", "--duration", "12"],
                     port_base=PORT_BASE) as fleet:
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            assert gcs.heartbeat(1) is not None
            assert gcs.arm(1) == mavlink.MAV_RESULT_ACCEPTED
            assert gcs.takeoff(1, 6.0) == mavlink.MAV_RESULT_ACCEPTED
        assert fleet.proc.wait(timeout=60) == 0
    proc = subprocess.Popen([binary(), "view", str(rec), "--port", "35910"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        while "ready" not in lines:
            line = proc.stdout.readline()
            assert line, f"mavswarm view exited with {proc.wait()}: {lines}"
            lines.append(line.rstrip("\n"))
        assert "view http://127.0.0.1:35910/" in lines, lines
        page, errors = open_page(browser, "http://127.0.0.1:35910/", frames=1)
        assert page.is_visible("#replay-bar")
        assert not page.is_visible("#btn-pause"), "no clock controls over a recording"
        wait_rows(page, 1)
        assert rows(page)[1]["kind"] == "multirotor"
        assert page.evaluate(alt_js(1)) == 0.0
        # The slider's end: the vehicle up at its takeoff altitude.
        page.eval_on_selector("#slider", "s => { s.value = 1000; s.dispatchEvent(new Event('input')); }")
        page.wait_for_function(f"Math.abs({alt_js(1)} - 6.0) < 0.5", timeout=10_000)
        assert float(page.inner_text("#clock-time").split()[0]) == pytest.approx(12.0, abs=0.2)
        page.eval_on_selector("#slider", "s => { s.value = 0; s.dispatchEvent(new Event('input')); }")
        page.wait_for_function(f"{alt_js(1)} < 0.5", timeout=10_000)
        # The recording's events are listed.
        assert "arm" in page.inner_text("#events") or page.evaluate("S.replay.doc.events.length") > 0
        page.close()
        assert errors == [], errors
    finally:
        proc.terminate()
        proc.wait(timeout=10)
