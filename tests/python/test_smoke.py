"""Smoke test: the binary starts a fleet, every vehicle heartbeats on its own
ports with its own system ID, and SIGTERM stops it cleanly."""

from pymavlink import mavutil

from conftest import start_fleet


def test_fleet_heartbeats_and_clean_stop():
    with start_fleet(["--fleet", "quad:2", "--fleet", "hexa:1"]) as fleet:
        assert [v.sysid for v in fleet.vehicles] == [1, 2, 3]
        assert [v.type for v in fleet.vehicles] == ["quadrotor", "quadrotor", "hexarotor"]
        gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{fleet.vehicles[0].gcs_remote}")
        seen = {}
        for _ in range(200):
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
            assert hb is not None, "no heartbeat"
            seen[hb.get_srcSystem()] = (hb.get_srcComponent(), hb.type, hb.autopilot)
            if len(seen) == 3:
                break
        assert seen == {
            1: (1, mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_PX4),
            2: (1, mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_PX4),
            3: (1, mavutil.mavlink.MAV_TYPE_HEXAROTOR, mavutil.mavlink.MAV_AUTOPILOT_PX4),
        }
        gcs.close()
        assert fleet.stop() == 0
