"""What vehicles sense, over real UDP with pymavlink: a quad hovering 10 m
before a box face streams DISTANCE_SENSOR (forward, id 1) with the distance,
its neighbour beside the box reads nothing (max + 1), and each streams the
other as ADSB_VEHICLE (ICAO address = sysid, callsign MAVSW<sysid>)."""
from __future__ import annotations

import time

from pymavlink import mavutil

from conftest import start_fleet

SCENARIO = """
[spawn]
start_alt_m = 5.0

[[fleet]]
params = "quad"
count = 2
positions_ned_m = [[0.0, 0.0], [0.0, 20.0]]
rangefinder = "forward"
proximity_range_m = 40
proximity_rate_hz = 10
adsb_range_m = 500

[[obstacle]]
type = "box"
center_ned_m = [12.5, 0.0, -5.0]
size_m = [5.0, 10.0, 10.0]
"""


def connect(vehicle):
    m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{vehicle.gcs_local}", source_system=255)
    m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    assert hb is not None, "no HEARTBEAT"
    return m


def collect(m, kinds, seconds):
    """Every message of `kinds` from the vehicle link within `seconds`."""
    out = []
    deadline = time.monotonic() + seconds
    last_hb = 0.0
    while time.monotonic() < deadline:
        now = time.monotonic()
        if now - last_hb > 1.0:
            m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            last_hb = now
        msg = m.recv_match(type=kinds, blocking=True, timeout=0.2)
        if msg is not None:
            out.append(msg)
    return out


def test_distance_sensor_and_adsb_vehicle_arrive_with_the_right_values():
    with start_fleet([], scenario=SCENARIO) as fleet:
        a, b = fleet.vehicles
        ma, mb = connect(a), connect(b)
        # Let the quads settle in their hover.
        time.sleep(1.0)
        got_a = collect(ma, ["DISTANCE_SENSOR", "ADSB_VEHICLE", "LOCAL_POSITION_NED"], 3.0)
        got_b = collect(mb, ["DISTANCE_SENSOR", "ADSB_VEHICLE", "GLOBAL_POSITION_INT"], 3.0)

        ds_a = [m for m in got_a if m.get_type() == "DISTANCE_SENSOR"]
        # 10 Hz for 3 s (at real time; allow for slack).
        assert len(ds_a) >= 15, len(ds_a)
        pos = [m for m in got_a if m.get_type() == "LOCAL_POSITION_NED"][-1]
        true_cm = (10.0 - pos.x) * 100.0
        last = ds_a[-1]
        assert last.id == 1
        assert last.orientation == mavutil.mavlink.MAV_SENSOR_ROTATION_NONE
        assert last.type == mavutil.mavlink.MAV_DISTANCE_SENSOR_LASER
        assert last.min_distance == 20 and last.max_distance == 4000
        assert abs(last.current_distance - true_cm) <= 0.01 * true_cm, (last.current_distance, true_cm)

        ds_b = [m for m in got_b if m.get_type() == "DISTANCE_SENSOR"]
        assert ds_b and all(m.current_distance == 4001 for m in ds_b), [m.current_distance for m in ds_b]

        adsb_a = [m for m in got_a if m.get_type() == "ADSB_VEHICLE"]
        assert 2 <= len(adsb_a) <= 5, len(adsb_a)
        for m in adsb_a:
            assert m.ICAO_address == b.sysid
            assert m.callsign == f"MAVSW{b.sysid}"
            assert m.emitter_type == mavutil.mavlink.ADSB_EMITTER_TYPE_UAV
            assert m.tslc == 1
            flags = m.flags
            for f in ("VALID_COORDS", "VALID_ALTITUDE", "VALID_HEADING", "VALID_VELOCITY", "VALID_CALLSIGN", "SIMULATED"):
                assert flags & getattr(mavutil.mavlink, f"ADSB_FLAGS_{f}"), f
        gpi_b = [m for m in got_b if m.get_type() == "GLOBAL_POSITION_INT"][-1]
        last = adsb_a[-1]
        assert abs(last.lat - gpi_b.lat) < 50 and abs(last.lon - gpi_b.lon) < 50, (last, gpi_b)
        assert abs(last.altitude - gpi_b.alt) < 500, (last.altitude, gpi_b.alt)

        adsb_b = [m for m in got_b if m.get_type() == "ADSB_VEHICLE"]
        assert adsb_b and all(m.ICAO_address == a.sysid and m.callsign == f"MAVSW{a.sysid}" for m in adsb_b)
        ma.close()
        mb.close()
