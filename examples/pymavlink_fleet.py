#!/usr/bin/env python3
"""A heterogeneous fleet with pymavlink: one GCS connection sees a quad, a
plane, a rover and a boat (one MAVLink network, one system ID each), arms
them all and sends each kind the command it flies: the quad takes off to
10 m, the plane takes off to 40 m (and loiters), the rover and the boat go
to a point 40 m north (DO_REPOSITION). It prints every vehicle's kind,
distance north of its start and height once per simulated second.

    python examples/pymavlink_fleet.py                   # starts its own fleet
    python examples/pymavlink_fleet.py --gcs-port 14550  # a running fleet (mavswarm run --fleet ...)

Prints `<sysid> <type> reached` for each vehicle that got where it was
sent within --seconds of simulated time, then `done` (exit 1 if one did not).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

MAV = mavutil.mavlink
M_PER_DEG_LAT = 111_320.0
NAN = float("nan")
TYPES = {MAV.MAV_TYPE_QUADROTOR: "quad", MAV.MAV_TYPE_HEXAROTOR: "hexa", MAV.MAV_TYPE_FIXED_WING: "plane",
         MAV.MAV_TYPE_GROUND_ROVER: "rover", MAV.MAV_TYPE_SURFACE_BOAT: "boat"}


def command(conn, sysid: int, cmd: int, *params: float, timeout: float = 5.0) -> int:
    """COMMAND_LONG to (sysid, 1); the result of its COMMAND_ACK."""
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(sysid, 1, cmd, 0, *p)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
        if ack is not None and ack.get_srcSystem() == sysid and ack.command == cmd:
            return ack.result
    raise TimeoutError(f"no COMMAND_ACK for {cmd} from {sysid}")


def discover(conn, want: int, timeout: float = 20.0) -> dict[int, str]:
    """{sysid: kind} of the autopilots heard (HEARTBEAT from component 1)."""
    found: dict[int, str] = {}
    deadline = time.monotonic() + timeout
    while len(found) < want and time.monotonic() < deadline:
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
        if hb is not None and hb.get_srcComponent() == 1 and hb.autopilot != MAV.MAV_AUTOPILOT_INVALID:
            found[hb.get_srcSystem()] = TYPES.get(hb.type, f"type{hb.type}")
    return found


def fly(gcs_port: int, count: int, seconds: float) -> int:
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=250, source_component=191)
    try:
        fleet = discover(conn, count)
        print("fleet: " + ", ".join(f"{s} {k}" for s, k in sorted(fleet.items())), flush=True)
        # Where each started (GLOBAL_POSITION_INT), then what each is sent to do.
        start: dict[int, object] = {}
        while len(start) < len(fleet):
            m = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
            if m is None:
                raise TimeoutError("no GLOBAL_POSITION_INT")
            start.setdefault(m.get_srcSystem(), m)
        goals: dict[int, tuple[str, float]] = {}  # sysid: (what, value) checked below
        for sysid, kind in sorted(fleet.items()):
            assert command(conn, sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1) == MAV.MAV_RESULT_ACCEPTED, sysid
            if kind in ("quad", "hexa"):
                assert command(conn, sysid, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 10) == 0
                goals[sysid] = ("alt", 10.0)
            elif kind == "plane":
                assert command(conn, sysid, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 40) == 0
                goals[sysid] = ("alt", 40.0)
            else:
                s = start[sysid]
                lat = s.lat / 1e7 + 40.0 / M_PER_DEG_LAT
                res = command(conn, sysid, MAV.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, lat, s.lon / 1e7, 0)
                assert res == MAV.MAV_RESULT_ACCEPTED, f"{sysid} DO_REPOSITION: {res}"
                goals[sysid] = ("north", 40.0)

        reached: set[int] = set()
        t0 = None
        last_print = -1
        last: dict[int, tuple[float, float]] = {}
        while len(reached) < len(goals):
            m = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
            if m is None:
                raise TimeoutError("the fleet stopped streaming")
            sysid, t = m.get_srcSystem(), m.time_boot_ms / 1000.0
            t0 = t if t0 is None else t0
            if t - t0 > seconds:
                break
            what, value = goals.get(sysid, ("", 0.0))
            north = (m.lat - start[sysid].lat) / 1e7 * M_PER_DEG_LAT
            last[sysid] = (north, m.relative_alt / 1000)
            if sysid not in reached and (
                    (what == "alt" and abs(m.relative_alt / 1000 - value) < 2.0)
                    or (what == "north" and abs(north - value) < 2.0)):
                reached.add(sysid)
                print(f"{sysid} {fleet[sysid]} reached", flush=True)
            if int(t) != last_print and sysid == min(fleet):
                last_print = int(t)
                print(f"t={t:6.1f} s  " + "  ".join(
                    f"{s} {fleet[s]} N {last[s][0]:6.1f} m up {last[s][1]:5.1f} m" for s in sorted(last)), flush=True)
        missing = sorted(set(goals) - reached)
        if missing:
            print(f"not reached within {seconds} s: {missing}", file=sys.stderr)
            return 1
        print("done", flush=True)
        return 0
    finally:
        with contextlib.suppress(Exception):
            conn.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--gcs-port", type=int, help="the GCS port of a running fleet (default: start one)")
    p.add_argument("--count", type=int, default=4, help="vehicles to wait for with --gcs-port")
    p.add_argument("--seconds", type=float, default=90.0, help="simulated seconds to get there")
    p.add_argument("--speed", type=float, default=1.0, help="--speed of the fleet started here")
    p.add_argument("--binary", help="the mavswarm binary (default: MAVSWARM_BIN, the package's, PATH)")
    args = p.parse_args(argv)
    if args.gcs_port:
        return fly(args.gcs_port, args.count, args.seconds)
    try:
        import mavswarm
    except ImportError:  # running from the repository
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
        import mavswarm
    specs = ["quad:1", "plane:1", "rover:1", "boat:1"]
    with mavswarm.running_fleet(fleet=specs, speed=args.speed, binary=args.binary) as f:
        return fly(f.vehicles[0].gcs_remote, len(f.vehicles), args.seconds)


if __name__ == "__main__":
    sys.exit(main())
