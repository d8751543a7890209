"""The live view (`mavswarm run --view`, `mavswarm view DIR`) in a real
browser: Debian's chromium, driven by Playwright for Python through the
system executable (no browser download). Without chromium or Playwright the
tests skip and say why.

Every value the page shows is checked against the protocol (pymavlink) or
the control endpoint's own routes; waits are bounded, nothing is timed.
Ports: the OS picks them all (conftest.start_fleet; `--control-port 0`
and `view --port 0`, read back from the printed lines).
"""

from __future__ import annotations

import json
import os
import re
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


def replay_url(proc: subprocess.Popen) -> str:
    """The address `mavswarm view DIR --port 0` printed (the port the OS
    picked), read up to its `ready` line."""
    lines: list[str] = []
    while "ready" not in lines:
        line = proc.stdout.readline()
        assert line, f"mavswarm view exited with {proc.wait()}: {lines}"
        lines.append(line.rstrip("\n"))
    urls = [m.group(1) for m in map(re.compile(r"^view (http://127\.0\.0\.1:(\d+)/)$").match, lines) if m]
    assert len(urls) == 1 and not urls[0].endswith(":0/"), lines
    return urls[0]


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
        cells = {c: tr.locator(f"td.{c}").inner_text()
                 for c in ("sysid", "kind", "mode", "state", "alt", "speed", "soc", "link", "faults")}
        out[int(cells["sysid"])] = cells
    return out


def wait_rows(page, n: int) -> None:
    page.wait_for_function(f"document.querySelectorAll('#vehicle-table tbody tr').length === {n}", timeout=10_000)


def alt_js(sysid: int) -> str:
    return f"Number(document.querySelector('#vehicle-table tbody tr[data-sysid=\"{sysid}\"] td.alt').textContent)"


def test_the_page_lists_the_default_fleet_by_kind_without_console_errors(browser):
    with start_fleet([*DEFAULT_FLEET, "--view", "--control-port", "0"], scenario=POND) as fleet:
        control = fleet.control_port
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
        assert all(r["state"] == "off" and float(r["alt"]) == 0.0 for r in shown.values()), shown
        assert all(r["link"] == "ok" and r["faults"] == "–" for r in shown.values()), shown
        # The boat's pond is drawn from GET /view/world.
        assert page.evaluate("S.world.water.length") == 1
        page.close()
        assert errors == [], errors


def test_the_altitude_shown_rises_after_a_takeoff(browser):
    with start_fleet(["--fleet", "quad:1", "--view", "--control-port", "0", "--speed", "2"]) as fleet:
        control = fleet.control_port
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
        assert row["state"] == "in air"
        assert page.evaluate("S.vals[5] & 2") == 2, "the state byte says in the air"
        page.close()
        assert errors == [], errors


def test_pause_stops_the_clock_on_the_page_and_on_get_clock(browser):
    with start_fleet(["--fleet", "quad:1", "--view", "--control-port", "0"]) as fleet:
        control = fleet.control_port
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
    with start_fleet(["--fleet", "quad:1", "--view", "--control-port", "0"]) as fleet:
        control = fleet.control_port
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
    with start_fleet([*DEFAULT_FLEET, "--view", "--control-port", "0", "--speed", "2"],
                     scenario=POND) as fleet:
        control = fleet.control_port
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
    with start_fleet(["--fleet", "quad:1", "--record", str(rec), "--speed", "4", "--duration", "12"]) as fleet:
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as gcs:
            assert gcs.heartbeat(1) is not None
            assert gcs.arm(1) == mavlink.MAV_RESULT_ACCEPTED
            assert gcs.takeoff(1, 6.0) == mavlink.MAV_RESULT_ACCEPTED
        assert fleet.proc.wait(timeout=60) == 0
    proc = subprocess.Popen([binary(), "view", str(rec), "--port", "0"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = replay_url(proc)
        page, errors = open_page(browser, url, frames=1)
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


# ---------- a swarm: 50 and 1000 vehicles ----------

def swarm(n: int) -> str:
    """n vehicles on a grid 6 m apart: quads, planes, rovers and boats 2:1:1:1
    (in that order: the rovers are the fourth fifth of the fleet)."""
    counts = {"quad": 2 * n // 5, "plane": n // 5, "rover": n // 5}
    counts["boat"] = n - sum(counts.values())
    text = '[spawn]\nlayout = "grid"\nspacing_m = 6.0\n'
    for k, c in counts.items():
        text += f'[[fleet]]\nparams = "{k}"\ncount = {c}\n'
    return text


def drawn_after(page, frames: int = 2) -> None:
    """Waits until the page drew again after `frames` more frames."""
    f = page.evaluate("S.frames")
    page.wait_for_function(f"S.frames >= {f + frames}", timeout=30_000)
    d = page.evaluate("S.drawCount")
    page.wait_for_function(f"S.drawCount > {d}", timeout=10_000)


def overlapping_labels(page) -> list:
    """Pairs of drawn label boxes (and group badges) that intersect, from
    the page's own layout (CSS pixels)."""
    boxes = page.evaluate("[...S.drawn.labels, ...S.drawn.clusters].map(b => b.slice(0, 5))")
    bad = []
    order = sorted(range(len(boxes)), key=lambda k: boxes[k][0])
    for a_i, i in enumerate(order):
        a = boxes[i]
        for j in order[a_i + 1:]:
            b = boxes[j]
            if b[0] >= a[0] + a[2]:
                break
            if a[1] < b[1] + b[3] and b[1] < a[1] + a[3]:
                bad.append((a, b))
    return bad


def outside_view(page) -> list:
    """Vehicles whose drawn position is outside the map canvas."""
    return page.evaluate("""(() => { const d = S.drawn, out = [];
        for (let i = 0; i < d.ids.length; i++) {
          const x = d.xy[2 * i], y = d.xy[2 * i + 1];
          if (!(x >= 2 && y >= 2 && x <= d.w - 2 && y <= d.h - 2)) out.push([d.ids[i], x, y]);
        }
        return out; })()""")


def wait_sim(port: int, seconds: float, timeout: float = 60.0) -> float:
    """Waits until the simulated clock moved `seconds` on; the time then."""
    t0 = http(port, "GET", "/clock")["sim_time_s"]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        t = http(port, "GET", "/clock")["sim_time_s"]
        if t >= t0 + seconds:
            return t
        time.sleep(0.05)
    raise AssertionError(f"the clock did not move {seconds} s in {timeout} s wall")


def bump(port: int, a: dict, b: dict, times: int) -> float:
    """Teleports rover `b` onto rover `a` and back, `times` contacts; the
    simulated time of the last one."""
    pa, pb = a["position_ned_m"], b["position_ned_m"]
    q = f"?network={b['network']}" if b["network"] else ""
    last = 0.0
    for _ in range(times):
        http(port, "POST", f"/vehicles/{b['sysid']}/teleport{q}",
             {"position_ned_m": [pa[0], pa[1] + 0.3, 0.0], "yaw_deg": 0.0})
        last = wait_sim(port, 0.3)
        http(port, "POST", f"/vehicles/{b['sysid']}/teleport{q}",
             {"position_ned_m": [pb[0], pb[1], 0.0], "yaw_deg": 0.0})
        wait_sim(port, 0.3)
    return last


def check_swarm(browser, fleet, control: int, n: int, shot: str) -> None:
    page, errors = open_page(browser, view_url(fleet), frames=3)
    page.wait_for_function(f"S.meta.length === {n}", timeout=30_000)
    drawn_after(page)
    # Opens on the fleet: every vehicle inside the map, no label over another.
    assert outside_view(page) == [], "vehicles outside the view after load"
    assert overlapping_labels(page) == []
    shown = page.evaluate("S.drawn.labels.length + S.drawn.clusters.reduce((a, c) => a + c[5], 0)")
    assert shown >= n * 0.9, f"{shown} of {n} vehicles labelled or counted in a group"
    # The debug line states the cost of a frame.
    assert re.match(r"draw \d+\.\d ms", page.inner_text("#debug")), page.inner_text("#debug")
    # The table fits the panel at 1400 px: no horizontal scrolling.
    assert page.evaluate("(() => { const w = document.getElementById('table-wrap'); return w.scrollWidth <= w.clientWidth; })()")
    # A collision: two rovers touch three times.
    vehicles = [v for v in http(control, "GET", "/vehicles") if v["type"] == "ground_rover"]
    a, b = vehicles[0], vehicles[1]
    assert a["network"] == b["network"]
    last = bump(control, a, b, 3)
    page.wait_for_function("S.drawn.collisions >= 1", timeout=60_000)
    assert page.evaluate("S.drawn.crashes") == 0, "a collision is not drawn as a crash"
    assert page.evaluate("S.vals.filter((x, k) => k % 7 === 5 && (x & 8)).length") == 0, "nothing crashed"
    pair = f"{min(a['sysid'], b['sysid'])}|{max(a['sysid'], b['sysid'])}"
    line = page.locator(f'#events .ev.collision[data-pair="{pair}"]')
    page.wait_for_function(
        f"(() => {{ const e = document.querySelector('#events .ev.collision[data-pair=\"{pair}\"]'); "
        "return e && e.dataset.count === '3'; })()", timeout=20_000)
    assert line.count() == 1, "one line for the pair"
    assert "3 contacts" in line.inner_text(), line.inner_text()
    # The type filter keeps it, another type hides it.
    page.select_option("#ev-type", "mode")
    assert page.locator("#events .ev.collision").count() == 0
    page.select_option("#ev-type", "collision")
    page.fill("#ev-vehicle", str(b["sysid"]))
    page.wait_for_function("document.querySelectorAll('#events .ev.collision').length === 1", timeout=5_000)
    page.select_option("#ev-type", "")
    page.fill("#ev-vehicle", "")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{shot}-collision.png"))
    # The marks fade: none left once the fade time passed.
    fade = page.evaluate("FADE_S")
    page.wait_for_function(f"S.clock.sim_time_s > {last + fade + 0.5}", timeout=180_000)
    drawn_after(page, 1)
    assert page.evaluate("S.drawn.collisions") == 0
    assert page.locator(f'#events .ev.collision[data-pair="{pair}"]').count() == 1, "the event stays listed"
    # Events that say what happened: a mode change of a climbing quad, a
    # motor failed and a cut link on a quad on the ground (network 0,
    # sysid 10), which the table shows too.
    page.wait_for_function(
        "[...document.querySelectorAll('#events .ev.mode')].some(e => e.textContent.includes('mode Takeoff → Hold'))",
        timeout=240_000)
    http(control, "POST", "/vehicles/10/faults", {"unit": "motor", "type": "off", "instance": 1})
    http(control, "PUT", "/vehicles/10/link", {"cut": True})
    page.wait_for_function(
        "[...document.querySelectorAll('#events .ev.fault')].some(e => e.textContent.includes('motor 1 failed'))"
        " && [...document.querySelectorAll('#events .ev.link')].some(e => e.textContent.includes('link cut'))",
        timeout=20_000)
    sel = '#vehicle-table tbody tr[data-sysid="10"][data-network="0"]'
    page.wait_for_function(f"document.querySelector('{sel} td.faults').textContent === 'motor 1 off'"
                           f" && document.querySelector('{sel} td.link').textContent === 'cut'", timeout=10_000)
    # Altitude: colours by height above ground, and the strip chart of two
    # selected vehicles (a click selects and centres, shift-click adds).
    page.select_option("#opt-colour", "height")
    page.click('#vehicle-table tbody tr[data-sysid="1"][data-network="0"]')
    page.click('#vehicle-table tbody tr[data-sysid="3"][data-network="0"]', modifiers=["Shift"])
    assert page.evaluate("S.sel") == [0, 2], "vehicle ids 0 and 2"
    drawn_after(page, 1)
    assert page.evaluate("S.drawn.labels.filter(b => b[5] === 0 || b[5] === 2).length") == 2, "selected labels shown"
    assert overlapping_labels(page) == []
    page.wait_for_timeout(700)
    page.screenshot(path=str(ARTIFACTS / f"{shot}-height.png"))
    page.select_option("#opt-colour", "state")
    # Zoomed in, labels still never overlap.
    page.click("#btn-zoom-in")
    page.click("#btn-zoom-in")
    drawn_after(page, 1)
    assert overlapping_labels(page) == []
    assert page.evaluate("S.drawn.labels.length") > 0
    page.click("#btn-fit")
    drawn_after(page, 1)
    path = ARTIFACTS / f"{shot}.png"
    page.screenshot(path=str(path))
    print(f"\nscreenshot: {path}")
    page.close()
    assert errors == [], errors


def take_off(fleet, index_alts) -> None:
    """Arms and takes off each (vehicle index, altitude) through its own
    API link (the shared GCS port of a big fleet carries more than pymavlink
    reads)."""
    for index, alt in index_alts:
        v = fleet.vehicles[index]
        sysid = v.sysid
        with Gcs(f"udpout:127.0.0.1:{v.api_local}") as gcs:
            gcs.send_heartbeat()
            assert gcs.heartbeat(sysid, timeout=30) is not None
            assert gcs.arm(sysid, timeout=15) == mavlink.MAV_RESULT_ACCEPTED
            assert gcs.takeoff(sysid, alt, timeout=15) == mavlink.MAV_RESULT_ACCEPTED


def test_50_vehicles_open_fitted_with_labels_apart_and_collisions_that_fade(browser):
    with start_fleet(["--view", "--control-port", "0"], scenario=swarm(50), timeout=60) as fleet:
        control = fleet.control_port
        assert len(fleet.vehicles) == 50
        # Some quads up at different heights, for the colours and the chart.
        take_off(fleet, [(i, 12.0 + 4 * i) for i in range(8)])
        check_swarm(browser, fleet, control, 50, "view-50")


@pytest.mark.timeout(900)
def test_1000_vehicles_open_fitted_with_labels_apart_and_collisions_that_fade(browser):
    # 2000 sockets on ports the OS picks; the API links stream nowhere
    # (api_remote 0: they answer only who sends), the GCS links to one held
    # port.
    with start_fleet(["--view", "--control-port", "0"], scenario=swarm(1000), timeout=120,
                     api_remote=0) as fleet:
        control = fleet.control_port
        assert len(fleet.vehicles) == 1000
        take_off(fleet, [(i, 12.0 + 4 * i) for i in range(8)])
        check_swarm(browser, fleet, control, 1000, "view-1000")


def test_the_default_fleet_at_home_has_its_six_labels_apart(browser):
    with start_fleet([*DEFAULT_FLEET, "--view", "--control-port", "0"], scenario=POND) as fleet:
        control = fleet.control_port
        page, errors = open_page(browser, view_url(fleet))
        wait_rows(page, 6)
        drawn_after(page)
        assert outside_view(page) == []
        assert overlapping_labels(page) == []
        assert sorted(page.evaluate("S.drawn.labels.map(b => b[4])")) == ["1", "2", "3", "4", "5", "6"]
        # A click on a row selects the vehicle and centres the map on it.
        page.click('#vehicle-table tbody tr[data-sysid="4"]')
        drawn_after(page, 1)
        assert page.evaluate("S.sel") == [3]
        x, y, w, h = page.evaluate("(() => { const i = S.rowOf.get(3); return [S.drawn.xy[2*i], S.drawn.xy[2*i+1], S.drawn.w, S.drawn.h]; })()")
        assert abs(x - w / 2) < 2 and abs(y - h / 2) < 2, (x, y, w, h)
        assert not page.evaluate("S.autoFit"), "the user's view is kept"
        # Sorting by a column.
        page.click('#vehicle-table th[data-key="kind"]')
        kinds = [r["kind"] for r in rows_in_order(page)]
        assert kinds == sorted(kinds), kinds
        # Below 1100 px the panel goes under the map, the table still fits.
        page.set_viewport_size({"width": 900, "height": 900})
        page.wait_for_timeout(300)
        m = page.locator("#mapwrap").bounding_box()
        p = page.locator("#panel").bounding_box()
        assert p["y"] >= m["y"] + m["height"] - 1, (m, p)
        assert page.evaluate("(() => { const w = document.getElementById('table-wrap'); return w.scrollWidth <= w.clientWidth; })()")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "view-narrow.png"), full_page=True)
        page.close()
        assert errors == [], errors


def rows_in_order(page) -> list[dict[str, str]]:
    return [{c: tr.locator(f"td.{c}").inner_text() for c in ("sysid", "kind")}
            for tr in page.locator("#vehicle-table tbody tr").all()]


def read_truth(path: Path) -> dict[str, list[float]]:
    import csv
    with path.open() as f:
        r = csv.DictReader(f)
        cols: dict[str, list[float]] = {"time_s": [], "pos_n_m": [], "pos_e_m": []}
        for row in r:
            for c in cols:
                cols[c].append(float(row[c]))
    return cols


def interp(t: list[float], v: list[float], x: float) -> float:
    import bisect
    k = max(0, min(len(t) - 2, bisect.bisect_right(t, x) - 1))
    f = 0.0 if t[k + 1] == t[k] else min(1.0, max(0.0, (x - t[k]) / (t[k + 1] - t[k])))
    return v[k] + f * (v[k + 1] - v[k])


def test_a_replay_opens_on_frame_0_fitted_and_seeks_to_the_time_in_its_address(browser, tmp_path):
    rec = tmp_path / "rec"
    with start_fleet(["--fleet", "quad:2", "--fleet", "plane:1", "--record", str(rec), "--speed", "4",
                      "--duration", "32"]) as fleet:
        take_off(fleet, [(0, 10.0), (1, 20.0), (2, 40.0)])
        assert fleet.proc.wait(timeout=90) == 0
    proc = subprocess.Popen([binary(), "view", str(rec), "--port", "0"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = replay_url(proc)
        page, errors = open_page(browser, url, frames=1)
        page.wait_for_function("S.drawCount > 0", timeout=10_000)
        t0 = page.evaluate("S.replay.t0")
        assert page.evaluate("S.replay.t") == t0, "opens on the first frame"
        assert page.evaluate("location.hash") == f"#t={t0:.1f}"
        assert "real-time factor" not in page.inner_text("body")
        # Every track, whole, inside the view.
        view = page.evaluate("({cx: S.view.cx, cy: S.view.cy, k: S.view.scale, w: S.drawn.w, h: S.drawn.h})")
        truth = {int(p.stem.split("-")[1]): read_truth(p) for p in rec.glob("truth-*.csv")}
        assert sorted(truth) == [1, 2, 3]

        def px(n, e):
            return view["w"] / 2 + (e - view["cx"]) * view["k"], view["h"] / 2 - (n - view["cy"]) * view["k"]
        for sysid, tr in truth.items():
            for n, e in zip(tr["pos_n_m"], tr["pos_e_m"]):
                x, y = px(n, e)
                assert 0 <= x <= view["w"] and 0 <= y <= view["h"], (sysid, n, e, x, y, view)
        spread = max(max(tr["pos_e_m"]) - min(tr["pos_e_m"]) for tr in truth.values())
        assert spread * view["k"] > 100, "the recording fills the view, not a corner of it"
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "view-replay-start.png"))
        # The address follows the slider.
        page.eval_on_selector("#slider", "s => { s.value = 500; s.dispatchEvent(new Event('input')); }")
        half = page.evaluate("S.replay.t")
        assert page.evaluate("location.hash") == f"#t={half:.1f}"
        page.close()
        # #t=25 opens on 25 s: the plane is drawn where the recording has it.
        page, errors2 = open_page(browser, url + "#t=25", frames=1)
        page.wait_for_function("S.drawCount > 0 && S.replay && S.replay.t === 25", timeout=10_000)
        drawn_after_replay = page.evaluate("S.drawCount")
        page.wait_for_function(f"S.drawCount >= {drawn_after_replay}", timeout=5_000)
        view = page.evaluate("({cx: S.view.cx, cy: S.view.cy, k: S.view.scale, w: S.drawn.w, h: S.drawn.h})")
        for sysid, tr in truth.items():
            n = interp(tr["time_s"], tr["pos_n_m"], 25.0)
            e = interp(tr["time_s"], tr["pos_e_m"], 25.0)
            want = px(n, e)
            got = page.evaluate(f"(() => {{ const i = S.rowOf.get({sysid}); return [S.drawn.xy[2*i], S.drawn.xy[2*i+1]]; }})()")
            assert abs(got[0] - want[0]) <= 1.0 and abs(got[1] - want[1]) <= 1.0, (sysid, got, want, view)
        # The clock panel is redrawn twice a second: wait for its first figure.
        page.wait_for_function(
            "!isNaN(parseFloat(document.getElementById('clock-time').textContent))", timeout=5_000)
        assert float(page.inner_text("#clock-time").split()[0]) == pytest.approx(25.0, abs=0.01)
        assert "real-time factor" not in page.inner_text("body")
        # The events say what happened, in the order it happened.
        text = page.inner_text("#events")
        assert "armed" in text and "mode " in text, text
        # Editing the address seeks too.
        page.evaluate("location.hash = '#t=10'")
        page.wait_for_function("S.replay.t === 10", timeout=5_000)
        # The sentences the recording's events become (items count from 1,
        # of the uploaded items; the mode before comes from the last change).
        said = page.evaluate("""replayEvents({modes: [], events: [
            {t_s: 1, sysid: 1, event: 'mode_change', mode: 'hold'},
            {t_s: 2, sysid: 1, event: 'mission_uploaded', items: 7},
            {t_s: 3, sysid: 1, event: 'mode_change', mode: 'mission'},
            {t_s: 4, sysid: 1, event: 'mission_item_reached', seq: 2},
            {t_s: 5, sysid: 1, event: 'fault', unit: 'motor', type: 'off', instance: 1},
            {t_s: 6, sysid: 1, event: 'fault', unit: 'motor', type: 'ok', instance: 1},
            {t_s: 7, sysid: 1, event: 'mode_change', mode: 'return_to_launch'}]}, {}).map(e => e.text)""")
        assert said == ["mode Hold", "mission of 7 items uploaded", "mode Hold → Mission", "item 3 of 7 reached",
                        "motor 1 failed", "motor 1 restored", "mode Mission → RTL"], said
        # A strip chart for a selected vehicle over the whole run.
        page.click('#vehicle-table tbody tr[data-sysid="3"]')
        page.wait_for_function("!document.getElementById('details').hidden", timeout=5_000)
        page.wait_for_timeout(700)
        page.screenshot(path=str(ARTIFACTS / "view-replay-25s.png"))
        page.close()
        assert errors == [] and errors2 == [], errors + errors2
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_a_mission_flown_live_is_told_item_by_item(browser):
    """The live events of a mission come from the frames' mission item and
    count: uploaded, mode Hold → Mission, each item reached, complete."""
    from pymavlink import mavwp
    from test_mission import ML, SQUARE, command, connect, upload, waypoint
    with start_fleet(["--fleet", "quad:1", "--view", "--control-port", "0", "--speed", "2"]) as fleet:
        control = fleet.control_port
        page, errors = open_page(browser, view_url(fleet))
        v = fleet.vehicles[0]
        m = connect(v.gcs_local)
        loader = mavwp.MAVWPLoader(target_system=v.sysid, target_component=1)
        for i, (n, e, a) in enumerate(SQUARE):
            loader.add(waypoint(v.sysid, i, n, e, a))
        assert upload(m, v.sysid, loader) == ML.MAV_MISSION_ACCEPTED
        assert command(m, v.sysid, ML.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ML.MAV_RESULT_ACCEPTED
        assert command(m, v.sysid, ML.MAV_CMD_DO_SET_MODE, 29, 4, 4) == ML.MAV_RESULT_ACCEPTED
        n = len(SQUARE)
        page.wait_for_function(
            f"[...document.querySelectorAll('#events .ev.mission')].some(e => e.textContent.includes('mission complete'))",
            timeout=90_000)
        lines = [e.inner_text().split("\n")[-1] for e in page.locator("#events .ev").all()]
        said = [t for t in reversed(lines) if "mission" in t or "item" in t or "mode" in t]
        assert f"mission of {n} items uploaded" in said[0], said
        assert "mode Hold → Mission" in said, said
        items = [t for t in said if t.startswith("item ")]
        assert items[:n - 1] == [f"item {k} of {n} reached" for k in range(1, n)], said
        assert items[-1] == f"item {n} of {n} reached: mission complete", said
        m.close()
        page.close()
        assert errors == [], errors
