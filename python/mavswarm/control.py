"""A client of the emulator's HTTP control endpoint (`mavswarm run
--control-port`): ground truth, pause, resume, step, speed, teleport,
reset, spawn, remove, faults. Standard library only."""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from collections.abc import Sequence
from typing import Any, List, cast

from .types import Clock, Events, Fault, Spawned, VehicleState


class ControlError(RuntimeError):
    """An error answer of the control endpoint: its HTTP status and message."""

    def __init__(self, status: int, message: str, route: str):
        super().__init__(f"{route}: {status} {message}")
        self.status = status
        self.message = message
        self.route = route


class Control:
    """The control endpoint at `url` (`http://127.0.0.1:PORT`). Every method
    returns the decoded JSON answer, typed by the TypedDicts of
    `mavswarm.types`, and raises ControlError on an error status."""

    def __init__(self, url: str, timeout_s: float = 30.0):
        self.url = url.rstrip("/")
        self.timeout_s = timeout_s

    def request(self, method: str, route: str, body: dict[str, Any] | None = None) -> Any:
        """`method route` with `body` as JSON; the decoded answer."""
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + route, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                text = resp.read().decode()
        except urllib.error.HTTPError as e:
            raw = e.read().decode(errors="replace")
            try:
                msg = json.loads(raw).get("error", raw)
            except (ValueError, AttributeError):
                msg = raw
            raise ControlError(e.code, msg, f"{method} {route}") from None
        return json.loads(text) if text else None

    # ---- the clock -------------------------------------------------------

    def clock(self) -> Clock:
        """`GET /clock`: sim_time_s, ticks, physics_rate_hz, speed, paused,
        real_time_factor, vehicles."""
        return cast(Clock, self.request("GET", "/clock"))

    def sim_time_s(self) -> float:
        """The simulated time, s."""
        return float(self.clock()["sim_time_s"])

    def pause(self) -> Clock:
        """`POST /pause`; the clock."""
        return cast(Clock, self.request("POST", "/pause", {}))

    def resume(self) -> Clock:
        """`POST /resume`; the clock."""
        return cast(Clock, self.request("POST", "/resume", {}))

    def step(self, seconds: float) -> Clock:
        """`POST /step`: runs `seconds` of simulated time (while paused) and
        answers once they ran; the clock."""
        return cast(Clock, self.request("POST", "/step", {"seconds": seconds}))

    def speed(self, speed: float) -> Clock:
        """`POST /speed`: simulated seconds per wall second; the clock."""
        return cast(Clock, self.request("POST", "/speed", {"speed": speed}))

    def reset(self) -> Clock:
        """`POST /reset`: time 0 and the scenario's fleet; the clock."""
        return cast(Clock, self.request("POST", "/reset", {}))

    # ---- vehicles --------------------------------------------------------

    def vehicles(self) -> List[VehicleState]:
        """`GET /vehicles`: every vehicle with its ground truth
        (position_ned_m, velocity_ned_mps, attitude_deg, lat_lon_alt, armed,
        mode, landed_state, ...)."""
        return cast(List[VehicleState], self.request("GET", "/vehicles"))

    def truth(self, sysid: int, network: int = 0) -> VehicleState:
        """The ground truth of the vehicle `sysid` (of `network`)."""
        for v in self.vehicles():
            if v["sysid"] == sysid and v.get("network", 0) == network:
                return v
        raise KeyError(f"no vehicle with sysid {sysid} in network {network}")

    def spawn(self, params: str, position_ned_m: Sequence[float] = (0.0, 0.0, 0.0), yaw_deg: float = 0.0,
              flavor: str = "px4") -> Spawned:
        """`POST /vehicles`: a new vehicle (`params`: a built-in airframe or
        a params file); its sysid and ports."""
        return cast(Spawned, self.request("POST", "/vehicles", {"params": params, "position_ned_m": list(position_ned_m),
                                                  "yaw_deg": yaw_deg, "flavor": flavor}))

    def remove(self, sysid: int, network: int | None = None) -> Spawned:
        """`DELETE /vehicles/{sysid}`: the removed vehicle."""
        return cast(Spawned, self.request("DELETE", f"/vehicles/{sysid}{_net(network)}"))

    def teleport(self, sysid: int, position_ned_m: Sequence[float], yaw_deg: float = 0.0,
                 network: int | None = None) -> VehicleState:
        """`POST /vehicles/{sysid}/teleport`: its new state."""
        return cast(VehicleState, self.request("POST", f"/vehicles/{sysid}/teleport{_net(network)}",
                            {"position_ned_m": list(position_ned_m), "yaw_deg": yaw_deg}))

    def faults(self, sysid: int, network: int | None = None) -> List[Fault]:
        """`GET /vehicles/{sysid}/faults`: its active faults."""
        return cast(List[Fault], self.request("GET", f"/vehicles/{sysid}/faults{_net(network)}"))

    def inject_fault(self, sysid: int, unit: str, type: str = "off", instance: int = 0, value: float = 0.0,
                     network: int | None = None) -> List[Fault]:
        """`POST /vehicles/{sysid}/faults` (type `ok` clears): its active
        faults."""
        return cast(List[Fault], self.request("POST", f"/vehicles/{sysid}/faults{_net(network)}",
                            {"unit": unit, "type": type, "instance": instance, "value": value}))


    def events(self, since: int = 0) -> Events:
        """`GET /events?since=N`: the world events after sequence number
        `since` (collisions, crashes, stops, fence breaches)."""
        return cast(Events, self.request("GET", f"/events?since={since}"))


def _net(network: int | None) -> str:
    return "" if network is None else f"?network={network}"
