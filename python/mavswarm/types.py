"""The shapes of the control endpoint's answers, as TypedDicts: what
`mavswarm.Control` returns (docs/control.md has every route). Keys marked
optional in a class with `total=False` appear only where they apply."""

from __future__ import annotations

from typing import List, TypedDict


class Clock(TypedDict):
    """`GET /clock`, and the answer of pause, resume, step, speed and reset."""

    sim_time_s: float
    ticks: int
    physics_rate_hz: float
    speed: float
    paused: bool
    real_time_factor: float
    vehicles: int


class Spawned(TypedDict):
    """A vehicle's identity and ports: the answer of `POST /vehicles` and
    `DELETE /vehicles/{sysid}`."""

    id: int
    network: int
    sysid: int
    type: str
    kind: str
    airframe: str
    flavor: str
    gcs_local: str
    gcs_remote: str
    api_local: str
    api_remote: str


class Battery(TypedDict):
    """A vehicle's battery in `GET /vehicles`."""

    soc: float
    voltage_v: float
    current_a: float
    consumed_mah: float
    energy_j: float
    reported_remaining: float
    level: str
    drain: bool


class LinkCounters(TypedDict, total=False):
    """One link's counters in `GET /vehicles` (`gcs_link`, `api_link`):
    datagrams and frames in and out, dropped frames by cause, the link
    impairment's counts, `peers` and `signing`."""

    rx_datagrams: int
    rx_messages: int
    rx_malformed: int
    rx_unsigned: int
    rx_bad_signature: int
    rx_over_budget: int
    rx_dropped: int
    rx_cut: int
    rx_errors: int
    tx_datagrams: int
    tx_frames: int
    tx_errors: int
    tx_impair_dropped: int
    rx_impair_dropped: int
    impaired: bool
    peers: int
    signing: str


class Fault(TypedDict):
    """One active fault (`GET`/`POST /vehicles/{sysid}/faults`)."""

    unit: str
    type: str
    instance: int
    value: float


class VehicleState(Spawned):
    """One vehicle of `GET /vehicles` (and the answer of a teleport): its
    identity and ports, and its ground truth."""

    position_ned_m: List[float]
    velocity_ned_mps: List[float]
    attitude_deg: List[float]
    lat_lon_alt: List[float]
    armed: bool
    mode: str
    landed_state: str
    gcs_link: LinkCounters
    api_link: LinkCounters
    faults: List[Fault]
    battery: Battery


class _EventBase(TypedDict):
    seq: int
    t_s: float
    sysid: int
    network: int
    kind: str
    pos_ned_m: List[float]


class Event(_EventBase, total=False):
    """One world event of `GET /events` (`collision`, `crash`, `stopped`,
    `fence_breach`); the optional keys where they apply."""

    other_sysid: int
    obstacle: str
    rel_speed_mps: float
    reason: str


class Events(TypedDict):
    """`GET /events?since=N`."""

    events: List[Event]
    next: int
    dropped: int


__all__ = ["Battery", "Clock", "Event", "Events", "Fault", "LinkCounters", "Spawned", "VehicleState"]
