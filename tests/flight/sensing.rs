//! What vehicles sense: the forward and downward rangefinders and the
//! proximity ring against obstacles, the ground and other vehicles, and
//! the fleet traffic as ADSB_VEHICLE.

use crate::common;
use mavswarm::link::ids::SystemId;

use mavswarm::env::Environment;
use mavswarm::env::obstacles::{Obstacle, Obstacles};
use mavswarm::env::terrain::Terrain;
use mavswarm::link::dialect::*;
use mavswarm::link::endpoint::sensor_messages;
use mavswarm::link::{Endpoint, Flavor, LinkSel};
use mavswarm::math::Vector3;
use mavswarm::vehicle::{Command, SensorConfig};
use mavswarm::world::World;

use common::{run_for, world_of};

/// A box whose south face is at `north_m`, 10 m wide and tall, around 5 m
/// up.
fn wall_at(north_m: f64) -> Obstacle {
    Obstacle::Box {
        center_ned_m: Vector3::new(north_m + 2.5, 0.0, -5.0),
        half_size_m: Vector3::new(2.5, 5.0, 5.0),
        yaw_rad: 0.0,
    }
}

fn with_wall(world: World, north_m: f64) -> World {
    world.with_geometry(Environment {
        obstacles: Obstacles::new(vec![wall_at(north_m)]).expect("obstacles"),
        ..Environment::default()
    })
}

/// Arms agent `i` and places it hovering at `pos_ned_m` with `yaw_rad`.
fn hover_at(world: &mut World, i: usize, pos_ned_m: Vector3, yaw_rad: f64) {
    let a = &mut world.agents[i];
    a.command(Command::Arm);
    assert!(a.armed());
    assert!(a.teleport(pos_ned_m, yaw_rad));
}

fn sensors(forward: bool, down: bool, ring: u8) -> SensorConfig {
    SensorConfig {
        rangefinder_forward: forward,
        rangefinder_down: down,
        ring_sectors: ring,
        max_range_m: 40.0,
        rate_hz: 10.0,
        adsb_range_m: None,
    }
}

/// A quad hovering 10 m in front of a box face (heading north, the face
/// 10 m north of it).
fn quad_before_wall(cfg: SensorConfig) -> World {
    let mut world = world_of(&["quad:1"]);
    world.agents[0].config_mut().sensors = cfg;
    let mut world = with_wall(world, 10.0);
    hover_at(&mut world, 0, Vector3::new(0.0, 0.0, -5.0), 0.0);
    run_for(&mut world, 2.0);
    world
}

fn distance_sensors(msgs: &[MavMessage]) -> Vec<DISTANCE_SENSOR_DATA> {
    msgs.iter()
        .filter_map(|m| match m {
            MavMessage::DISTANCE_SENSOR(d) => Some(d.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn forward_rangefinder_reads_the_box_face_within_one_percent() {
    let world = quad_before_wall(sensors(true, false, 0));
    let a = &world.agents[0];
    let true_m = 10.0 - a.pos_ned_m().x;
    let got = a.proximity().forward_m.expect("the wall is in range");
    assert!((got - true_m).abs() <= 0.01 * true_m, "{got} vs {true_m}");
    let d = distance_sensors(&sensor_messages(a));
    assert_eq!(d.len(), 1);
    let d = &d[0];
    assert_eq!(d.id, 1);
    assert_eq!(
        d.orientation,
        MavSensorOrientation::MAV_SENSOR_ROTATION_NONE
    );
    assert_eq!(d.mavtype, MavDistanceSensor::MAV_DISTANCE_SENSOR_LASER);
    assert_eq!(d.max_distance, 4000);
    assert_eq!(d.min_distance, 20);
    let cm = f64::from(d.current_distance);
    assert!(
        (cm - true_m * 100.0).abs() <= true_m,
        "{cm} cm vs {true_m} m"
    );
}

#[test]
fn nothing_in_range_reads_max_plus_one() {
    let world = quad_before_wall(SensorConfig {
        max_range_m: 5.0,
        ..sensors(true, false, 0)
    });
    let a = &world.agents[0];
    assert_eq!(a.proximity().forward_m, None);
    let d = distance_sensors(&sensor_messages(a));
    assert_eq!(d[0].current_distance, 501);
}

#[test]
fn down_rangefinder_reads_height_above_ground() {
    // Flat ground (home's height) and a flat terrain 3 m below home.
    let world = quad_before_wall(sensors(false, true, 0));
    let a = &world.agents[0];
    let h = -a.pos_ned_m().z;
    let got = a.proximity().down_m.expect("ground in range");
    assert!((got - h).abs() < 0.01, "{got} vs {h}");
    let d = distance_sensors(&sensor_messages(a));
    assert_eq!(d[0].id, 0);
    assert_eq!(
        d[0].orientation,
        MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270
    );
    assert!((f64::from(d[0].current_distance) - h * 100.0).abs() <= 1.0);

    let mut world = world_of(&["quad:1"]);
    world.agents[0].config_mut().sensors = sensors(false, true, 0);
    let home = world.frame().origin().alt_msl_m;
    let mut world = world.with_geometry(Environment {
        terrain: Some(Terrain::Flat {
            alt_msl_m: home - 3.0,
        }),
        ..Environment::default()
    });
    hover_at(&mut world, 0, Vector3::new(0.0, 0.0, -5.0), 0.0);
    run_for(&mut world, 1.0);
    let a = &world.agents[0];
    let h = -a.pos_ned_m().z + 3.0;
    let got = a.proximity().down_m.expect("terrain in range");
    assert!((got - h).abs() < 0.01, "{got} vs {h}");
}

#[test]
fn ring_sees_the_box_in_the_right_sector() {
    // Heading east: the wall to the north is 270° clockwise, sector 6 of 8.
    let mut world = world_of(&["quad:1"]);
    world.agents[0].config_mut().sensors = sensors(false, false, 8);
    let mut world = with_wall(world, 10.0);
    hover_at(
        &mut world,
        0,
        Vector3::new(0.0, 0.0, -5.0),
        std::f64::consts::FRAC_PI_2,
    );
    run_for(&mut world, 2.0);
    let p = world.agents[0].proximity();
    assert_eq!(p.ring_m.len(), 8);
    for (k, r) in p.ring_m.iter().enumerate() {
        if k == 6 {
            let r = r.expect("the wall");
            assert!((r - 10.0).abs() < 0.2, "{r}");
        } else {
            assert_eq!(*r, None, "sector {k}");
        }
    }
    let msgs = sensor_messages(&world.agents[0]);
    let MavMessage::OBSTACLE_DISTANCE(o) = &msgs[0] else {
        panic!("expected OBSTACLE_DISTANCE, got {msgs:?}");
    };
    assert_eq!(o.frame, MavFrame::MAV_FRAME_BODY_FRD);
    assert_eq!(o.increment_f, 45.0);
    assert_eq!(o.angle_offset, 0.0);
    assert!((f64::from(o.distances[6]) - 1000.0).abs() < 20.0);
    assert_eq!(o.distances[0], 4001);
    assert!(o.distances[8..].iter().all(|&d| d == u16::MAX));
}

#[test]
fn rays_see_other_vehicles() {
    let mut world = world_of(&["quad:2"]);
    world.agents[0].config_mut().sensors = sensors(true, false, 0);
    hover_at(&mut world, 0, Vector3::new(0.0, 0.0, -5.0), 0.0);
    hover_at(&mut world, 1, Vector3::new(8.0, 0.0, -5.0), 0.0);
    run_for(&mut world, 1.0);
    let r = world.agents[1].collision_radius_m();
    let true_m = (world.agents[1].pos_ned_m() - world.agents[0].pos_ned_m()).norm() - r;
    let got = world.agents[0]
        .proximity()
        .forward_m
        .expect("the other quad");
    assert!((got - true_m).abs() < 0.1, "{got} vs {true_m}");
}

#[test]
fn adsb_lists_the_neighbours_within_range() {
    let mut world = world_of(&["quad:4"]);
    world.agents[0].config_mut().sensors = SensorConfig {
        adsb_range_m: Some(100.0),
        ..SensorConfig::default()
    };
    let pos = [(0.0, 0.0), (30.0, 0.0), (0.0, -60.0), (300.0, 0.0)];
    for (i, (n, e)) in pos.into_iter().enumerate() {
        hover_at(&mut world, i, Vector3::new(n, e, -10.0), 0.0);
    }
    let mut ep = Endpoint::new(&world.agents[0], SystemId::MIN, Flavor::Px4, *world.frame());
    let mut adsb = Vec::new();
    for _ in 0..common::ticks(&world, 3.0) {
        world.step();
        let mut out = Vec::new();
        ep.tick(&mut world.agents[0], &mut out);
        for (sel, m) in out {
            if let MavMessage::ADSB_VEHICLE(v) = m {
                assert_eq!(sel, LinkSel::Both, "ADS-B traffic goes to both links");
                adsb.push(v);
            }
        }
    }
    let ids: Vec<u32> = world.agents[0]
        .traffic()
        .iter()
        .map(|t| t.fleet_id)
        .collect();
    assert_eq!(ids, vec![2, 3]);
    // 1 Hz per neighbour over 3 s: three rounds of two.
    assert!((4..=8).contains(&adsb.len()), "{}", adsb.len());
    assert!(adsb.len().is_multiple_of(2));
    for v in &adsb {
        assert!(v.ICAO_address == 2 || v.ICAO_address == 3);
        let cs: String = v.callsign.to_str().unwrap_or_default().to_string();
        assert_eq!(cs, format!("MAVSW{}", v.ICAO_address));
        assert_eq!(v.emitter_type, AdsbEmitterType::ADSB_EMITTER_TYPE_UAV);
        assert!(v.flags.contains(AdsbFlags::ADSB_FLAGS_SIMULATED));
        assert_eq!(v.tslc, 1);
        let a = &world.agents[v.ICAO_address as usize - 1];
        let g = world.frame().to_geo(&a.pos_ned_m());
        assert!((f64::from(v.lat) * 1e-7 - g.lat_deg).abs() < 1e-5);
        assert!((f64::from(v.lon) * 1e-7 - g.lon_deg).abs() < 1e-5);
        assert!((f64::from(v.altitude) / 1000.0 - g.alt_msl_m).abs() < 0.5);
    }
}

#[test]
fn sensors_off_by_default_send_nothing() {
    let mut world = world_of(&["quad:2"]);
    let mut ep = Endpoint::new(&world.agents[0], SystemId::MIN, Flavor::Px4, *world.frame());
    for _ in 0..common::ticks(&world, 2.0) {
        world.step();
        let mut out = Vec::new();
        ep.tick(&mut world.agents[0], &mut out);
        assert!(!out.iter().any(|(_, m)| matches!(
            m,
            MavMessage::DISTANCE_SENSOR(_)
                | MavMessage::OBSTACLE_DISTANCE(_)
                | MavMessage::ADSB_VEHICLE(_)
        )));
    }
    assert!(world.agents[0].traffic().is_empty());
    assert!(world.agents[0].proximity().time_s.is_nan());
}

#[test]
fn rays_meet_sloped_terrain() {
    use mavswarm::env::geodesy::GeoPoint;
    use mavswarm::env::terrain::HeightGrid;
    // A ramp rising northwards: 2 m below home at the vehicle, 0.5 m per m.
    let mut world = world_of(&["quad:1"]);
    world.agents[0].config_mut().sensors = sensors(true, true, 4);
    let f = *world.frame();
    let o = f.origin();
    let plane = |n: f64| o.alt_msl_m - 2.0 + 0.5 * n;
    let (nc, nr, step) = (41usize, 41usize, 0.0002);
    let (west, north) = (o.lon_deg - 20.0 * step, o.lat_deg + 20.0 * step);
    let h: Vec<f32> = (0..nr)
        .flat_map(|r| {
            (0..nc).map(move |c| {
                let p = f.to_ned(&GeoPoint {
                    lat_deg: north - r as f64 * step,
                    lon_deg: west + c as f64 * step,
                    alt_msl_m: o.alt_msl_m,
                });
                plane(p.x) as f32
            })
        })
        .collect();
    let grid = HeightGrid::from_samples(nc, nr, west, north, step, step, h).expect("grid");
    let mut world = world.with_geometry(Environment {
        terrain: Some(Terrain::placed(grid, &f)),
        ..Environment::default()
    });
    hover_at(&mut world, 0, Vector3::new(0.0, 0.0, -5.0), 0.0);
    run_for(&mut world, 1.0);
    let a = &world.agents[0];
    let p = a.pos_ned_m();
    let height = (o.alt_msl_m - plane(p.x)) - p.z;
    let down = a.proximity().down_m.expect("ground below");
    assert!((down - height).abs() < 0.05 * height, "{down} vs {height}");
    // Level ray north meets the ramp where 0.5 n = height (from p.x on).
    let want = height / 0.5;
    let fwd = a.proximity().forward_m.expect("the ramp ahead");
    assert!((fwd - want).abs() < 0.05 * want, "{fwd} vs {want}");
    let ring = &a.proximity().ring_m;
    assert!((ring[0].expect("ramp") - want).abs() < 0.05 * want);
    // South, downhill: nothing within 40 m.
    assert_eq!(ring[2], None);
}
