#!/usr/bin/env python3
"""What a live viewer costs the runner: runs a mixed fleet (quads, hexas,
planes, rovers, boats in equal shares, aircraft airborne) with `--view`
for a fixed simulated time, once with nobody watching and once with a
viewer, and prints the achieved real-time factor and the runner's CPU
seconds per simulated second for each.

The viewer is either a small stream client (this script reads
/view/stream at --hz and decodes every frame, as the page does) or, with
--browser, the page itself in headless chromium (Playwright).

    python3 scripts/view_bench.py --sizes 1000,5000 --seconds 30
    python3 scripts/view_bench.py --sizes 2000 --browser

Fleets this size bind thousands of UDP ports; run it in a network namespace
of its own so that they cannot collide with anything else on the machine:

    unshare -n sh -c 'ip link set lo up && python3 scripts/view_bench.py ...'
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KINDS = ["quad", "hexa", "plane", "rover", "boat"]
FIELDS = 7


def scenario(n: int) -> str:
    text = '[spawn]\nlayout = "grid"\n'
    for i, k in enumerate(KINDS):
        c = n // len(KINDS) + (1 if i < n % len(KINDS) else 0)
        alt = 0.0 if k in ("rover", "boat") else 10.0
        if c:
            text += f'[[fleet]]\nparams = "{k}"\ncount = {c}\nstart_alt_m = {alt:.1f}\n'
    return text


def cpu_s(pid: int) -> float | None:
    try:
        f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


class StreamClient(threading.Thread):
    """Reads /view/stream and applies every frame (key and delta)."""

    def __init__(self, port: int, hz: float):
        super().__init__(daemon=True)
        self.port, self.hz = port, hz
        self.frames = self.bytes = 0
        self.values: list[int] = []
        self.error = None
        self.stop = False

    def run(self):
        try:
            c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
            c.request("GET", f"/view/stream?hz={self.hz}")
            r = c.getresponse()
            assert r.status == 200, r.status
            for line in r:
                if self.stop:
                    break
                if not line.startswith(b"data: "):
                    continue
                self.bytes += len(line)
                f = json.loads(line[6:])
                if f["key"]:
                    self.values = f["v"]
                else:
                    self.values = [a + d for a, d in zip(self.values, f["v"])]
                self.frames += 1
        except Exception as e:  # the run ended or the stream broke
            self.error = e


def run_once(n: int, seconds: float, viewer: str, hz: float, control: int) -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(scenario(n))
        path = f.name
    binary = os.environ.get("MAVSWARM_BIN", str(ROOT / "target" / "release" / "mavswarm"))
    proc = subprocess.Popen([binary, "run", path, "--view", "--control-port", str(control), "--quiet",
                             "--duration", str(seconds)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    for line in proc.stdout:
        lines.append(line.rstrip())
        if line.strip() == "ready":
            break
    cpu0 = cpu_s(proc.pid)
    client = browser = pw = None
    if viewer == "stream":
        client = StreamClient(control, hz)
        client.start()
    elif viewer == "browser":
        from playwright.sync_api import sync_playwright
        pw = sync_playwright().start()
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", headless=True,
                                     args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.goto(f"http://127.0.0.1:{control}/?hz={hz:g}")
    cpu = cpu0
    while proc.poll() is None:
        c = cpu_s(proc.pid)
        if c is not None:
            cpu = c
        line = proc.stdout.readline()
        if line:
            lines.append(line.rstrip())
    for line in proc.stdout:
        lines.append(line.rstrip())
    page_frames = None
    if browser is not None:
        try:
            page_frames = page.evaluate("S.frames")
        except Exception:
            pass
        browser.close()
        pw.stop()
    os.unlink(path)
    stopped = next((l for l in lines if l.startswith("stopped:")), "")
    m = re.search(r"stopped: ([\d.]+) s simulated in ([\d.]+) s wall .*real-time factor ([\d.]+)", stopped)
    if not m:
        sys.exit(f"no stopped line:\n" + "\n".join(lines[-20:]))
    sim, wall, rtf = map(float, m.groups())
    out = {"n": n, "viewer": viewer, "rtf": rtf, "sim_s": sim, "wall_s": wall,
           "cpu_per_sim_s": (cpu - cpu0) / sim if cpu0 is not None else float("nan")}
    if client is not None:
        client.stop = True
        out["frames_per_s"] = client.frames / wall
        out["kib_per_frame"] = client.bytes / max(1, client.frames) / 1024
    if page_frames is not None:
        out["frames_per_s"] = page_frames / wall
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1000,5000")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--hz", type=float, default=10.0)
    ap.add_argument("--browser", action="store_true", help="the page in headless chromium as the viewer")
    ap.add_argument("--control-port", type=int, default=35950)
    a = ap.parse_args()
    viewer = "browser" if a.browser else "stream"
    print("vehicles  viewer   RTF    runner CPU s per sim s  frames/s  KiB/frame")
    for n in (int(s) for s in a.sizes.split(",")):
        for v in ("none", viewer):
            r = run_once(n, a.seconds, v, a.hz, a.control_port)
            print(f"{r['n']:8d}  {r['viewer']:7s} {r['rtf']:5.2f}  {r['cpu_per_sim_s']:22.2f}  "
                  f"{r.get('frames_per_s', 0):8.1f}  {r.get('kib_per_frame', 0):9.1f}", flush=True)


if __name__ == "__main__":
    main()
