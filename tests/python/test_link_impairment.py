"""Link impairment (issue 16): clients keep working over a lossy, slow
link because their retries and the vehicle's work.

- MAVSDK-Python 4.x uploads a 20-item mission over an API link with 20 %
  loss and 200 ms latency each way, and flies it.
- pymavlink on a GCS link with 20 % loss and 100 ms latency reads every
  parameter (PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for the
  missing ones, as MAVProxy does) and uploads a mission with retries.
- The control route `/vehicles/{sysid}/link` changes a vehicle's
  impairment while running; out-of-range values get 400; the counters of
  `GET /vehicles` show what was dropped.

Ports: the OS picks them (conftest.start_fleet).
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
import time

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.plugins.action import ActionError
from mavsdk.plugins.mission import MissionError
from mavsdk.plugins.mission import MissionItem, MissionPlan

from conftest import start_fleet
from helpers import Gcs, mavlink
from mavsdk_util import drone_on

HOME_LAT, HOME_LON = 47.397742, 8.545594
M_PER_DEG_LAT = 111_195.0
M_PER_DEG_LON = 111_195.0 * math.cos(math.radians(HOME_LAT))

LOSSY_API = """
[link_impairment]
links = "api"
loss = 0.2
latency_ms = 200

[[fleet]]
params = "quad"
"""

LOSSY_GCS = """
[link_impairment]
links = "gcs"
loss = 0.2
latency_ms = 100
jitter_ms = 20

[[fleet]]
params = "quad"
"""


def circle_items(n: int, radius_m: float, alt_m: float) -> list[MissionItem]:
    items = []
    for k in range(n):
        a = 2 * math.pi * k / n
        north, east = radius_m * math.cos(a), radius_m * math.sin(a)
        items.append(
            MissionItem(
                latitude_deg=HOME_LAT + north / M_PER_DEG_LAT,
                longitude_deg=HOME_LON + east / M_PER_DEG_LON,
                relative_altitude_m=alt_m,
                speed_m_s=6.0,
                is_fly_through=True,
            )
        )
    return items


async def persist(what: str, call, tries: int = 4):
    """An application's retry over a lossy link: MAVSDK gives up a command
    after 3 tries and a mission item after 5, which 20 % loss each way (36 %
    per round trip) defeats now and then; a program retries the call."""
    for k in range(tries):
        try:
            return await call(), k
        except (ActionError, MissionError) as e:
            print(f"{what}: attempt {k + 1} failed: {e}")
            if k + 1 == tries:
                raise


async def upload_and_fly(api_remote: int) -> tuple[int, dict]:
    async with drone_on(api_remote, timeout=20.0) as (_, drone):
        mission, action = MissionAsync(drone), ActionAsync(drone)
        plan = MissionPlan(circle_items(20, 6.0, 4.0))
        retried = {}
        _, retried["upload"] = await persist("upload", lambda: mission.upload_mission(plan))
        _, retried["arm"] = await persist("arm", action.arm)
        _, retried["start"] = await persist("start", mission.start_mission)
        last = -1
        async for p in mission.subscribe_mission_progress():
            assert p.total == 20, p
            last = max(last, p.current)
            if p.current == 20:
                break
        return last, retried


def test_mavsdk_uploads_and_flies_20_items_over_a_lossy_slow_api_link():
    with start_fleet(["--speed", "2"], scenario=LOSSY_API) as fleet:
        v = fleet.vehicles[0]
        last, retried = asyncio.run(asyncio.wait_for(upload_and_fly(v.api_remote), timeout=150))
        print(f"mission flown to item {last}; application retries {retried}")
        assert last == 20


def read_all_params(g: Gcs, sysid: int) -> dict[int, str]:
    """As MAVProxy: the list, then each missing index by PARAM_REQUEST_READ."""
    got: dict[int, str] = {}
    count = None
    g.m.mav.param_request_list_send(sysid, 1)
    quiet_until = time.monotonic() + 3.0
    while time.monotonic() < quiet_until:
        msg = g.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if msg is None:
            continue
        count = msg.param_count
        if msg.param_index not in got:
            got[msg.param_index] = msg.param_id
            quiet_until = time.monotonic() + 1.5
        if len(got) == count:
            return got
    assert count, "no PARAM_VALUE at all"
    for _round in range(10):
        missing = [i for i in range(count) if i not in got]
        if not missing:
            break
        for i in missing:
            g.m.mav.param_request_read_send(sysid, 1, b"", i)
        end = time.monotonic() + 1.5
        while time.monotonic() < end and len(got) < count:
            msg = g.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.3)
            if msg is not None and 0 <= msg.param_index < count:
                got.setdefault(msg.param_index, msg.param_id)
    assert len(got) == count, f"{count - len(got)} of {count} parameters never came"
    return got


def upload_with_retries(g: Gcs, sysid: int, items) -> tuple[int, int]:
    """MISSION_COUNT, then answer each MISSION_REQUEST_INT; on a timeout send
    the count again (nothing requested yet) or the last item again, as
    MAVProxy's wp module does. Returns (result, retries)."""
    n = len(items)
    g.m.mav.mission_count_send(sysid, 1, n, 0)
    last_sent = None
    retries = 0
    while retries < 40:
        msg = g.m.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True, timeout=1.0)
        if msg is None:
            retries += 1
            if last_sent is None:
                g.m.mav.mission_count_send(sysid, 1, n, 0)
            else:
                g.m.mav.send(items[last_sent])
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.target_system == g.sysid:
                return msg.type, retries
            continue
        if msg.target_system != g.sysid or not 0 <= msg.seq < n:
            continue
        last_sent = msg.seq
        g.m.mav.send(items[msg.seq])
    raise AssertionError(f"upload gave up after {retries} retries")


def http(port: int, method: str, path: str, body: dict | None = None) -> tuple[int, dict]:
    data = b"" if body is None else json.dumps(body).encode()
    head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n"
    if body is not None:
        head += f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(head.encode() + b"\r\n" + data)
        out = b""
        while chunk := s.recv(65536):
            out += chunk
    head_part, _, payload = out.partition(b"\r\n\r\n")
    return int(head_part.split(b" ", 2)[1]), json.loads(payload) if payload else {}


def test_pymavlink_reads_every_parameter_and_uploads_a_mission_over_a_lossy_gcs_link():
    with start_fleet(["--control-port", "0"], scenario=LOSSY_GCS) as fleet:
        control = fleet.control_port
        v = fleet.vehicles[0]
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as g:
            hb = g.m.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
            assert hb is not None
            g.send_heartbeat()
            params = read_all_params(g, v.sysid)
            assert len(params) > 20

            items = []
            for k in range(15):
                a = 2 * math.pi * k / 15
                lat = int((HOME_LAT + 8 * math.cos(a) / M_PER_DEG_LAT) * 1e7)
                lon = int((HOME_LON + 8 * math.sin(a) / M_PER_DEG_LON) * 1e7)
                items.append(
                    mavlink.MAVLink_mission_item_int_message(
                        v.sysid, 1, k, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                        mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 1, 0, float("nan"), lat, lon, 5.0, 0,
                    )
                )
            result, retries = upload_with_retries(g, v.sysid, items)
            assert result == mavlink.MAV_MISSION_ACCEPTED, result

        code, state = http(control, "GET", f"/vehicles/{v.sysid}/link")
        assert code == 200, state
        assert state["gcs"]["up"]["loss"] == 0.2 and state["api"]["up"]["loss"] == 0.0
        code, vs = http(control, "GET", "/vehicles")
        gcs = vs[0]["gcs_link"]
        # 20 % of everything both ways: drops counted on both sides.
        assert gcs["rx_impair_dropped"] > 0 and gcs["tx_impair_dropped"] > 0, gcs
        assert gcs["tx_impair_delayed"] > 0 and gcs["impaired"], gcs
        sent = gcs["tx_impair_dropped"] + gcs["tx_impair_delayed"]
        rate = gcs["tx_impair_dropped"] / sent
        print(f"GCS downlink: {gcs['tx_impair_dropped']} of {sent} datagrams lost ({rate:.3f}), "
              f"uplink {gcs['rx_impair_dropped']} messages lost; mission retries {retries}")
        assert 0.14 < rate < 0.26, rate

        # Out of range: 400 naming the key, nothing changed.
        for body, key in [({"loss": 1.5}, "loss"), ({"up": {"latency_ms": -1}}, "up.latency_ms"),
                          ({"bandwidth_bytes_per_s": 3}, "bandwidth_bytes_per_s"),
                          ({"cut": 1}, "cut"), ({"los": 0.1}, "los"), ({"preset": "x"}, "preset")]:
            code, err = http(control, "PUT", f"/vehicles/{v.sysid}/link", body)
            assert code == 400 and key in err["error"], (body, code, err)
        code, again = http(control, "GET", f"/vehicles/{v.sysid}/link")
        assert again == state

        # A perfect link, then a cut: nothing comes any more; restored.
        code, s = http(control, "PUT", f"/vehicles/{v.sysid}/link", {"preset": "wifi", "cut": True})
        assert code == 200 and s["cut"] and s["gcs"]["down"]["latency_ms"] == 2.0, s
        with Gcs(f"udpin:127.0.0.1:{v.gcs_remote}") as g:
            g.m.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)  # one in flight
            assert g.m.recv_match(type="HEARTBEAT", blocking=True, timeout=2.5) is None
            code, s = http(control, "PUT", f"/vehicles/{v.sysid}/link", {"cut": False})
            assert code == 200 and not s["cut"] and s["gcs"]["down"]["latency_ms"] == 2.0, s
            assert g.m.recv_match(type="HEARTBEAT", blocking=True, timeout=3.0) is not None
