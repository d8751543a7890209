"""Sensor noise over real UDP with pymavlink: a quad whose params carry
`[sensors] preset = "typical"` streams GPS_RAW_INT (3D fix, eph/epv from
the preset's σ), HIGHRES_IMU and SCALED_IMU with plausible, noisy values."""
from __future__ import annotations

import os
import statistics
import tempfile
import time

from pymavlink import mavutil

from conftest import ROOT, start_fleet



def test_noisy_airframe_streams_noisy_imu_and_gps():
    with open(os.path.join(ROOT, "params", "quad.toml")) as f:
        text = f.read() + '\n[sensors]\npreset = "typical"\n'
    tmp = tempfile.NamedTemporaryFile("w", suffix=".toml", prefix=".test-noisy-", delete=False, dir=ROOT)
    tmp.write(text)
    tmp.close()
    try:
        scenario = f'[[fleet]]\nparams = "{os.path.basename(tmp.name)}"\n'
        with start_fleet(scenario=scenario) as fleet:
            v = fleet.vehicles[0]
            # The API link: PX4's onboard set streams HIGHRES_IMU (50 Hz);
            # SCALED_IMU is in neither of PX4's sets, so it is asked for.
            m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{v.api_local}", source_system=255)
            m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            assert m.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None
            m.mav.command_long_send(v.sysid, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                    mavutil.mavlink.MAVLINK_MSG_ID_SCALED_IMU, 100_000, 0, 0, 0, 0, 0)
            zacc, xgyro, gps = [], [], []
            scaled = None
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and (len(zacc) < 60 or len(gps) < 5 or scaled is None):
                msg = m.recv_match(type=["HIGHRES_IMU", "SCALED_IMU", "GPS_RAW_INT"], blocking=True, timeout=2)
                if msg is None:
                    continue
                t = msg.get_type()
                if t == "HIGHRES_IMU":
                    zacc.append(msg.zacc)
                    xgyro.append(msg.xgyro)
                elif t == "SCALED_IMU":
                    scaled = msg
                else:
                    gps.append(msg)
            assert len(zacc) >= 60, f"{len(zacc)} HIGHRES_IMU"
            # The first message may precede the first IMU sample (zeros).
            zacc, xgyro = zacc[5:], xgyro[5:]
            assert scaled is not None, "no SCALED_IMU"
            assert len(gps) >= 5, f"{len(gps)} GPS_RAW_INT"
            # At rest on the ground: the specific force is −g on z, with
            # noise (ICM-20602-like: σ ≈ 9.8e-4·√250 ≈ 0.015 m/s²).
            assert abs(statistics.mean(zacc) + 9.81) < 0.1
            assert 0.003 < statistics.pstdev(zacc) < 0.1
            assert 0.0002 < statistics.pstdev(xgyro) < 0.01
            assert abs(scaled.zacc + 1000) < 20, scaled.zacc  # mG
            g = gps[-1]
            assert g.fix_type == mavutil.mavlink.GPS_FIX_TYPE_3D_FIX
            assert g.satellites_visible == 14
            # eph/epv: the preset's total σ (1.04 m, 2.09 m) in cm.
            assert g.eph == 104 and g.epv == 209, (g.eph, g.epv)
            assert g.h_acc == 1044
            assert len({(x.lat, x.lon) for x in gps}) > 1, "the fix moves"
    finally:
        os.unlink(tmp.name)
