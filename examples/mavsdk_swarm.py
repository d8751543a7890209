#!/usr/bin/env python3
"""A swarm with MAVSDK-Python 4.x: connect N quads, take off together, fly
a line formation, then a circle, keeping a minimum separation, and land.

    python examples/mavsdk_swarm.py --count 4              # starts its own fleet
    python examples/mavsdk_swarm.py --api-ports 14540,14541 # a running `mavswarm run --fleet quad:2`

Without --api-ports the script starts `mavswarm run --fleet quad:N` itself
on ports the OS picks (the mavswarm Python package: `pip install ./python`, or run
from the repository, which finds python/ itself).

Separation is kept by construction: every change of formation is flown
in three phases: each vehicle climbs straight up to its own transit
layer (`--layer-m` apart; the horizontal separation of the formation it
leaves holds), all fly level to their new places (the layers keep them
apart), then all descend straight down (the new formation's spacing holds).
The script watches every pair's distance throughout and exits 1 if it ever
fell below --min-separation-m.

Prints `minimum separation X.XX m` and `done` at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import itertools
import math
import sys
import time
from pathlib import Path

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.logging import log_subscribe

M_PER_DEG_LAT = 111_320.0


def ned_of(ref: tuple[float, float, float], lat: float, lon: float, alt: float) -> tuple[float, float, float]:
    """North, east, up in metres of (lat, lon, alt AMSL) from `ref`."""
    lat0, lon0, alt0 = ref
    return ((lat - lat0) * M_PER_DEG_LAT, (lon - lon0) * M_PER_DEG_LAT * math.cos(math.radians(lat0)), alt - alt0)


def geo_of(ref: tuple[float, float, float], north: float, east: float, up: float) -> tuple[float, float, float]:
    lat0, lon0, alt0 = ref
    return (lat0 + north / M_PER_DEG_LAT, lon0 + east / (M_PER_DEG_LAT * math.cos(math.radians(lat0))), alt0 + up)


class Drone:
    """One vehicle: its MAVSDK plugins and latest position (n, e, up from the
    swarm's reference)."""

    def __init__(self, sysid: int, system):
        self.sysid = sysid
        self.action = ActionAsync(system)
        self.telemetry = TelemetryAsync(system)
        self.geo: tuple[float, float, float] | None = None
        self.in_air = False
        self.armed = False

    async def watch(self) -> None:
        async def position():
            async for p in self.telemetry.subscribe_position():
                self.geo = (p.latitude_deg, p.longitude_deg, p.absolute_altitude_m)

        async def in_air():
            async for a in self.telemetry.subscribe_in_air():
                self.in_air = a

        async def armed():
            async for a in self.telemetry.subscribe_armed():
                self.armed = a

        await asyncio.gather(position(), in_air(), armed())


class Swarm:
    def __init__(self, drones: list[Drone], min_sep_m: float, speed: float):
        self.drones = drones
        self.min_sep_m = min_sep_m
        self.speed = speed
        self.ref: tuple[float, float, float] | None = None
        self.closest_m = math.inf

    def ned(self, d: Drone) -> tuple[float, float, float]:
        assert d.geo is not None and self.ref is not None
        return ned_of(self.ref, *d.geo)

    async def monitor(self) -> None:
        """Tracks the smallest distance between any two airborne drones."""
        while True:
            if self.ref is not None and all(d.geo for d in self.drones):
                for a, b in itertools.combinations(self.drones, 2):
                    if a.in_air or b.in_air:
                        self.closest_m = min(self.closest_m, math.dist(self.ned(a), self.ned(b)))
            await asyncio.sleep(0.02 / self.speed)

    async def until(self, what: str, cond, sim_s: float) -> None:
        """Waits for `cond()` (bounded by `sim_s` simulated seconds)."""
        deadline = time.monotonic() + sim_s / self.speed + 10
        while not cond():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{what}: not within {sim_s} s simulated")
            await asyncio.sleep(0.05)

    async def goto_all(self, what: str, targets: list[tuple[float, float, float]], tol_m: float = 0.6) -> None:
        for d, t in zip(self.drones, targets):
            await d.action.goto_location(*geo_of(self.ref, *t), 0.0)
        await self.until(what, lambda: all(math.dist(self.ned(d), t) < tol_m
                                           for d, t in zip(self.drones, targets)), 90)

    async def change_formation(self, name: str, places: list[tuple[float, float]], alt_m: float,
                               layer_m: float) -> None:
        """Up to the transit layers, across, down into `places` at `alt_m`."""
        now = [self.ned(d) for d in self.drones]
        layers = [alt_m + layer_m * (i + 1) for i in range(len(self.drones))]
        await self.goto_all(f"{name}: climb", [(p[0], p[1], h) for p, h in zip(now, layers)])
        await self.goto_all(f"{name}: across", [(n, e, h) for (n, e), h in zip(places, layers)])
        await self.goto_all(f"{name}: descend", [(n, e, alt_m) for n, e in places])
        print(f"{name} formation reached", flush=True)


def line(n: int, spacing: float, north: float) -> list[tuple[float, float]]:
    return [(north, (i - (n - 1) / 2) * spacing) for i in range(n)]


def circle(n: int, spacing: float, north: float) -> list[tuple[float, float]]:
    # The radius whose chord between neighbours is `spacing`.
    r = spacing / (2 * math.sin(math.pi / n)) if n > 1 else 0.0
    return [(north + r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n)) for i in range(n)]


async def connect(urls: list[str], timeout_s: float = 20.0):
    log_subscribe(lambda level, msg, file, line: True)  # MAVSDK's own logging off
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    m = Mavsdk(cfg)
    await m.__aenter__()
    for url in urls:
        await m.add_any_connection(url)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        found = {}
        for s in await m.get_systems():
            if await s.is_connected() and await s.has_autopilot():
                found[await s.get_system_id()] = s
        if len(found) >= len(urls):
            return m, [Drone(k, found[k]) for k in sorted(found)]
        await asyncio.sleep(0.2)
    raise TimeoutError(f"only {len(found)} of {len(urls)} vehicles connected")


async def fly(urls: list[str], args: argparse.Namespace) -> int:
    """Flies the swarm over the MAVSDK connection URLs `urls`."""
    m, drones = await connect(urls)
    try:
        swarm = Swarm(drones, args.min_separation_m, args.speed)
        tasks = [asyncio.ensure_future(d.watch()) for d in drones] + [asyncio.ensure_future(swarm.monitor())]
        await swarm.until("positions", lambda: all(d.geo for d in drones), 20)
        # The reference: the first drone's take-off point.
        swarm.ref = drones[0].geo

        # Take off together.
        for d in drones:
            await d.action.set_takeoff_altitude(args.alt_m)
        for d in drones:
            await d.action.arm()
        await asyncio.gather(*(d.action.takeoff() for d in drones))
        await swarm.until("take-off", lambda: all(abs(swarm.ned(d)[2] - args.alt_m) < 0.5 for d in drones), 40)
        print(f"{len(drones)} vehicles at {args.alt_m} m", flush=True)

        north = args.spacing_m * 2
        await swarm.change_formation("line", line(len(drones), args.spacing_m, north), args.alt_m, args.layer_m)
        await swarm.change_formation("circle", circle(len(drones), args.spacing_m, north), args.alt_m,
                                     args.layer_m)

        for d in drones:
            await d.action.land()
        await swarm.until("landing", lambda: all(not d.in_air and not d.armed for d in drones), 60)
        for t in tasks:
            t.cancel()
        print(f"minimum separation {swarm.closest_m:.2f} m", flush=True)
        if swarm.closest_m < args.min_separation_m:
            print(f"separation below {args.min_separation_m} m", file=sys.stderr)
            return 1
        print("done", flush=True)
        return 0
    finally:
        with contextlib.suppress(Exception):
            await m.__aexit__(None, None, None)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=4, help="vehicles to start (without --api-ports)")
    p.add_argument("--api-ports", help="MAVSDK ports of a running fleet, comma-separated (14540,14541,...)")
    p.add_argument("--speed", type=float, default=1.0, help="--speed of the fleet started here")
    p.add_argument("--alt-m", type=float, default=10.0, help="formation altitude above the reference, m")
    p.add_argument("--spacing-m", type=float, default=6.0, help="distance between neighbours, m")
    p.add_argument("--layer-m", type=float, default=3.0, help="vertical distance of the transit layers, m")
    p.add_argument("--min-separation-m", type=float, default=2.5, help="smallest distance allowed, m")
    p.add_argument("--binary", help="the mavswarm binary (default: MAVSWARM_BIN, the package's, PATH)")
    args = p.parse_args(argv)

    if args.api_ports:
        return asyncio.run(fly([f"udpin://127.0.0.1:{int(x)}" for x in args.api_ports.split(",")], args))
    try:
        import mavswarm
    except ImportError:  # running from the repository
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
        import mavswarm
    with mavswarm.running_fleet(fleet=[f"quad:{args.count}"], speed=args.speed, binary=args.binary) as f:
        print(f"started {len(f.vehicles)} quads: MAVSDK {[v.mavsdk for v in f.vehicles]}", flush=True)
        return asyncio.run(fly([v.mavsdk for v in f.vehicles], args))


if __name__ == "__main__":
    sys.exit(main())
