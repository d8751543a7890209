"""Small MAVSDK 4.1.0 helpers: a quiet GROUND_STATION instance, discovery,
and bounded waits on telemetry streams. No pytest-asyncio: tests run their
bodies with `asyncio.run(...)`."""

from __future__ import annotations

import asyncio
import contextlib

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.logging import log_subscribe

from example_flows import first  # noqa: F401  (one helper for both MAVSDK lines)
from mavswarm.fleet import mavsdk_url

_quiet = False


def quiet() -> None:
    """Silences MAVSDK's own stdout logging (once per process)."""
    global _quiet
    if not _quiet:
        log_subscribe(lambda level, msg, file, line: True)
        _quiet = True


@contextlib.asynccontextmanager
async def mavsdk_gcs(*urls: str):
    """A MAVSDK GROUND_STATION instance (245/190) with these connections."""
    quiet()
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        for url in urls:
            await m.add_any_connection(url)
        yield m


@contextlib.asynccontextmanager
async def drone_on(port: int, timeout: float = 10.0):
    """(mavsdk, system) for the autopilot whose API link streams to `port`
    (`mavsdk_url`: udpout to its API port when a fleet of this process has
    it)."""
    async with mavsdk_gcs(mavsdk_url(port)) as m:
        system = await m.first_autopilot(timeout_s=timeout)
        assert system is not None, f"MAVSDK found no autopilot on {mavsdk_url(port)} in {timeout} s"
        yield m, system


def run(coro, timeout: float = 120.0):
    """Runs a test body with an overall bound."""
    return asyncio.run(asyncio.wait_for(coro, timeout))
