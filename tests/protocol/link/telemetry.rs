//! Telemetry answered message by message: SYS_STATUS's geofence bits, the
//! air data (SCALED_PRESSURE, WIND_COV, airspeed) and TERRAIN_CHECK.

use super::*;
use mavswarm::link::ids::{LinkIndex, SystemId};

fn sys_status(r: &mut Rig) -> SYS_STATUS_DATA {
    let mut out = Vec::new();
    r.ep.handle(
        &mut r.world.agents[0],
        &GCS,
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::default()
        }),
        LinkIndex::GCS,
        &mut out,
    );
    out.into_iter()
        .find_map(|(_, m)| match m {
            MavMessage::SYS_STATUS(s) => Some(s),
            _ => None,
        })
        .expect("SYS_STATUS")
}

#[test]
fn sys_status_reports_a_geofence_only_with_a_fence_loaded() {
    for flavor in [Flavor::Px4, Flavor::Ardupilot] {
        let mut r = rig(flavor);
        let fence = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
        let s = sys_status(&mut r);
        assert!(
            !s.onboard_control_sensors_present.contains(fence),
            "{flavor:?}"
        );
        assert!(!s.onboard_control_sensors_enabled.contains(fence));
        // Healthy (not breached) with or without a fence, as ArduPilot
        // reports it: MAVProxy reads a cleared bit as a breach.
        assert!(s.onboard_control_sensors_health.contains(fence));
        let gps = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS;
        assert!(s.onboard_control_sensors_health.contains(gps));
        let t = MavMissionType::MAV_MISSION_TYPE_FENCE;
        r.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 1,
            target_system: 1,
            target_component: 1,
            mission_type: t,
            ..MISSION_COUNT_DATA::default()
        }));
        let out = r.send(mission_item_int(
            0,
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            t,
            0,
            (473_977_420, 85_455_940, 0.0),
        ));
        assert!(
            out.iter().any(|m| matches!(m, MavMessage::MISSION_ACK(a)
                if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)),
            "{out:?}"
        );
        let s = sys_status(&mut r);
        assert!(s.onboard_control_sensors_present.contains(fence));
        assert!(s.onboard_control_sensors_enabled.contains(fence));
        assert!(s.onboard_control_sensors_health.contains(fence));
    }
}

/// The messages a MAV_CMD_REQUEST_MESSAGE for `id` brings.
fn request(r: &mut Rig, id: u32) -> Vec<MavMessage> {
    let mut out = Vec::new();
    r.ep.handle(
        &mut r.world.agents[0],
        &GCS,
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: id as f32,
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            target_system: 1,
            target_component: 1,
            ..COMMAND_LONG_DATA::default()
        }),
        LinkIndex::GCS,
        &mut out,
    );
    out.into_iter().map(|(_, m)| m).collect()
}

#[test]
fn scaled_pressure_wind_and_airspeed_follow_the_air() {
    use mavlink::MessageData;
    use mavswarm::env::atmosphere::Atmosphere;
    use mavswarm::env::wind::WindConfig;
    let world = world_of(&["quad:1"]).with_environment(
        0,
        WindConfig {
            wind_ned_mps: [3.0, 4.0, 0.0],
            ..WindConfig::default()
        },
    );
    let ep = Endpoint::new(&world.agents[0], SystemId::MIN, Flavor::Px4, *world.frame());
    let mut r = Rig { world, ep };
    r.run(1.0);
    // Home is at 488 m MSL: ISA there.
    let isa = Atmosphere::default().at_geometric(488.0);
    let p = request(&mut r, SCALED_PRESSURE_DATA::ID)
        .into_iter()
        .find_map(|m| match m {
            MavMessage::SCALED_PRESSURE(p) => Some(p),
            _ => None,
        })
        .expect("SCALED_PRESSURE");
    assert!(
        (f64::from(p.press_abs) - isa.pressure_pa / 100.0).abs() < 0.05,
        "press_abs {} hPa, ISA {} hPa",
        p.press_abs,
        isa.pressure_pa / 100.0
    );
    assert!((95_000.0..96_000.0).contains(&(f64::from(p.press_abs) * 100.0)));
    assert_eq!(
        i32::from(p.temperature),
        ((isa.temperature_k - 273.15) * 100.0).round() as i32
    );
    let w = request(&mut r, WIND_COV_DATA::ID)
        .into_iter()
        .find_map(|m| match m {
            MavMessage::WIND_COV(w) => Some(w),
            _ => None,
        })
        .expect("WIND_COV");
    assert_eq!((w.wind_x, w.wind_y, w.wind_z), (3.0, 4.0, 0.0));
    // On the ground, still: the airspeed is the wind's 5 m/s.
    assert!((r.world.agents[0].airspeed_mps() - 5.0).abs() < 1e-6);
}

#[test]
fn terrain_check_is_answered_with_the_terrain_height() {
    let mut r = rig(Flavor::Ardupilot);
    r.run(0.5);
    let out = r.send(MavMessage::TERRAIN_CHECK(TERRAIN_CHECK_DATA {
        lat: 473_977_420,
        lon: 85_455_940,
    }));
    let rep = out
        .iter()
        .find_map(|m| match m {
            MavMessage::TERRAIN_REPORT(t) => Some(t.clone()),
            _ => None,
        })
        .expect("TERRAIN_REPORT");
    // No height map: flat ground at home's 488 m; the vehicle is on it.
    assert_eq!((rep.lat, rep.lon), (473_977_420, 85_455_940));
    assert!((rep.terrain_height - 488.0).abs() < 1e-3, "{rep:?}");
    assert!(rep.current_height.abs() < 0.05, "{rep:?}");
    assert_eq!(rep.pending, 0);
}
