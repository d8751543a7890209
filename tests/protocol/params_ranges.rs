//! Parameter ranges: every key of every params schema has a documented
//! range, the built-in airframes are inside theirs, out-of-range and
//! model-breaking values are refused (files with a ConfigError naming the
//! key, PARAM_SET through `Agent::set_airframe_param`), and whatever is
//! accepted flies with a finite state.

use mavswarm::airframe::{self, BUILTIN};
use mavswarm::math::Vector3;
use mavswarm::params::VehicleParams;
use mavswarm::params::ranges;
use mavswarm::params::table::leaves;
use mavswarm::vehicle::{Command, Outcome, VehicleKind};
use mavswarm::world::World;

use crate::common;
use common::{run_for, world_of};

fn schema_leaves(p: &VehicleParams) -> (VehicleKind, Vec<mavswarm::params::table::Leaf>) {
    match p {
        VehicleParams::Multirotor(x) => (VehicleKind::Multirotor, leaves(x.as_ref())),
        VehicleParams::FixedWing(x) => (VehicleKind::FixedWing, leaves(x.as_ref())),
        VehicleParams::Rover(x) => (VehicleKind::Rover, leaves(x.as_ref())),
        VehicleParams::Boat(x) => (VehicleKind::Boat, leaves(x.as_ref())),
    }
}

fn parse(name: &str, text: &str) -> Result<VehicleParams, mavswarm::config::ConfigError> {
    let v: toml::Value = toml::from_str(text).expect("TOML");
    airframe::from_toml_value(
        &airframe::Source {
            file: name.into(),
            prefix: String::new(),
        },
        v,
    )
}

#[test]
fn every_leaf_of_every_builtin_airframe_has_a_range_and_is_inside_it() {
    for (name, _) in BUILTIN {
        let p = airframe::load(name, std::path::Path::new(".")).expect("built-in validates");
        let (schema, ls) = schema_leaves(&p);
        assert!(ls.len() > 20, "{name}: {} leaves", ls.len());
        for l in ls {
            let r = ranges::range_of(schema, &l.key)
                .unwrap_or_else(|| panic!("{name}: {} has no range entry", l.key));
            assert!(
                r.contains(l.value),
                "{name}: {} = {} outside {:?}",
                l.key,
                l.value,
                r
            );
            assert!(!r.unit.is_empty() && r.min <= r.max, "{name}: {r:?}");
        }
    }
}

#[test]
fn every_range_entry_is_used_by_some_builtin_or_a_pattern() {
    // No stale entries: each exact key is a leaf of a built-in airframe of
    // its schema (pattern entries with `[]` are for variable-length arrays).
    let mut used = std::collections::HashSet::new();
    for (name, _) in BUILTIN {
        let p = airframe::load(name, std::path::Path::new(".")).unwrap();
        let (schema, ls) = schema_leaves(&p);
        for l in ls {
            used.insert((
                format!("{schema:?}"),
                ranges::range_of(schema, &l.key).unwrap().key,
            ));
        }
        // The `[battery]` table is not a generated parameter: its leaves
        // under their own key.
        #[derive(serde::Serialize)]
        struct B<'a> {
            battery: &'a mavswarm::params::battery::BatteryParams,
        }
        for l in mavswarm::params::table::leaves(&B {
            battery: p.battery(),
        }) {
            used.insert((
                format!("{schema:?}"),
                ranges::range_of(schema, &l.key).unwrap().key,
            ));
        }
    }
    for schema in [
        VehicleKind::Multirotor,
        VehicleKind::FixedWing,
        VehicleKind::Rover,
        VehicleKind::Boat,
    ] {
        for t in ranges::tables(schema) {
            for r in *t {
                // The `[sensors]` keys are optional, absent from the
                // built-ins (tests/flight/sensors.rs checks them).
                assert!(
                    r.key.contains("[]")
                        || r.key.starts_with("sensors.")
                        || used.contains(&(format!("{schema:?}"), r.key)),
                    "{schema:?}: {} matches no key of a built-in airframe",
                    r.key
                );
            }
        }
    }
}

#[test]
fn the_multirotor_parameter_table_maps_onto_ranged_keys() {
    let p = airframe::load("quad", std::path::Path::new(".")).unwrap();
    let VehicleParams::Multirotor(m) = p else {
        panic!("quad")
    };
    for s in mavswarm::params::table::MULTIROTOR {
        let r = ranges::range_of(VehicleKind::Multirotor, s.key)
            .unwrap_or_else(|| panic!("{} -> {} has no range", s.name, s.key));
        assert!(r.contains((s.get)(&m)), "{}", s.name);
    }
}

#[test]
fn an_out_of_range_file_value_names_the_file_the_key_and_the_range() {
    let text = include_str!("../../params/quad.toml").replace("mass_kg = 2.064", "mass_kg = 1e30");
    let e = parse("big_quad.toml", &text).unwrap_err();
    assert_eq!(e.key(), Some("airframe.mass_kg"), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("big_quad.toml"), "{msg}");
    assert!(msg.contains("[0.01, 10000] kg"), "{msg}");

    let text =
        include_str!("../../params/plane.toml").replace("chord_m = 0.18994", "chord_m = 1e30");
    let e = parse("plane.toml", &text).unwrap_err();
    assert_eq!(e.key(), Some("geometry.chord_m"), "{e}");

    let text = include_str!("../../params/boat.toml")
        .replace("damping_linear = [77.55,", "damping_linear = [1e30,");
    let e = parse("boat.toml", &text).unwrap_err();
    assert_eq!(e.key(), Some("hull.damping_linear[0]"), "{e}");

    let text = include_str!("../../params/quad.toml").replace("rate_hz = 250.0", "rate_hz = 1e30");
    let e = parse("quad.toml", &text).unwrap_err();
    assert_eq!(e.key(), Some("control.rate_hz"), "{e}");
}

#[test]
fn a_vanishing_inertia_is_a_config_error_not_a_panic() {
    let quad = include_str!("../../params/quad.toml").replace(
        "inertia_kg_m2 = [[0.02167, 0.0, 0.0], [0.0, 0.02167, 0.0], [0.0, 0.0, 0.040]]",
        "inertia_kg_m2 = [[1e-300, 0.0, 0.0], [0.0, 1e-300, 0.0], [0.0, 0.0, 1e-300]]",
    );
    let e = parse("tiny.toml", &quad).unwrap_err();
    assert_eq!(e.key(), Some("airframe.inertia_kg_m2"), "{e}");
    // Badly conditioned, each value in range.
    let quad = include_str!("../../params/quad.toml").replace(
        "inertia_kg_m2 = [[0.02167, 0.0, 0.0], [0.0, 0.02167, 0.0], [0.0, 0.0, 0.040]]",
        "inertia_kg_m2 = [[1e-6, 0.0, 0.0], [0.0, 0.02167, 0.0], [0.0, 0.0, 1e3]]",
    );
    let e = parse("skewed.toml", &quad).unwrap_err();
    assert_eq!(e.key(), Some("airframe.inertia_kg_m2"), "{e}");
    let plane = include_str!("../../params/plane.toml")
        .replace("jx_kg_m2 = 0.8244", "jx_kg_m2 = 1e-300")
        .replace("jxz_kg_m2 = 0.1204", "jxz_kg_m2 = 0.0");
    assert!(parse("plane.toml", &plane).is_err());
    let boat = include_str!("../../params/boat.toml").replace(
        "mass_matrix = [[85.5, 0.0, 0.0], [0.0, 162.5, 12.25], [0.0, 12.25, 42.65]]",
        "mass_matrix = [[1e-300, 0.0, 0.0], [0.0, 1e-300, 0.0], [0.0, 0.0, 1e-300]]",
    );
    let e = parse("boat.toml", &boat).unwrap_err();
    assert_eq!(e.key(), Some("hull.mass_matrix"), "{e}");
}

/// Position and attitude finite, and the vehicle within `reach_m` of home.
fn sane(world: &World, reach_m: f64) -> Result<(), String> {
    let a = &world.agents[0];
    let p = a.pos_ned_m();
    let q = a.attitude();
    let v = a.vel_ned_mps();
    if !(p.iter().all(|x| x.is_finite())
        && v.iter().all(|x| x.is_finite())
        && q.coords.iter().all(|x| x.is_finite()))
    {
        return Err(format!("non-finite state: pos {p:?} vel {v:?} att {q:?}"));
    }
    if p.norm() > reach_m {
        return Err(format!("flew away to {p:?}"));
    }
    Ok(())
}

/// Arms, takes off (aircraft) and goes somewhere for a few seconds.
fn fly(world: &mut World) -> Result<(), String> {
    let kind = world.agents[0].kind();
    let a = &mut world.agents[0];
    if a.command(Command::Arm) != Outcome::Accepted {
        // Refusing to arm is a safe outcome; the state must still be sane.
        run_for(world, 1.0);
        return sane(world, 100.0);
    }
    match kind {
        VehicleKind::Multirotor => {
            a.command(Command::Takeoff {
                alt_rel_m: Some(5.0),
            });
            run_for(world, 6.0);
            sane(world, 500.0)?;
            world.agents[0].command(Command::Reposition {
                pos_ned_m: Vector3::new(20.0, 10.0, -8.0),
                yaw_rad: None,
            });
            run_for(world, 6.0);
            sane(world, 500.0)
        }
        VehicleKind::FixedWing => {
            a.command(Command::Takeoff { alt_rel_m: None });
            run_for(world, 25.0);
            sane(world, 3000.0)?;
            world.agents[0].command(Command::Reposition {
                pos_ned_m: Vector3::new(300.0, 0.0, -50.0),
                yaw_rad: None,
            });
            run_for(world, 10.0);
            sane(world, 3000.0)
        }
        VehicleKind::Rover | VehicleKind::Boat => {
            a.command(Command::Reposition {
                pos_ned_m: Vector3::new(30.0, 10.0, 0.0),
                yaw_rad: None,
            });
            run_for(world, 10.0);
            sane(world, 2000.0)
        }
    }
}

const EXTREMES: [f64; 6] = [1e30, -1e30, 1e-30, 3.4e38, 0.0, -1.0];

/// The key test: every parameter of every built-in airframe set to each
/// extreme value is either refused (nothing changes) or leaves a vehicle
/// that arms, takes off and flies for a few seconds with a finite state
/// near home. Covers every parameter (the list comes from the agent), so a
/// new key is swept too.
#[test]
fn every_parameter_at_extreme_values_is_refused_or_flies_finite() {
    let mut failures = Vec::new();
    let mut accepted = 0;
    let mut refused = 0;
    for fleet in [
        "quad:1",
        "hexa:1",
        "plane:1",
        "rover:1",
        "rover_skid:1",
        "boat:1",
    ] {
        let names: Vec<(String, f64)> = world_of(&[fleet]).agents[0]
            .airframe_params()
            .into_iter()
            .map(|(n, _, v)| (n, v))
            .collect();
        assert!(names.len() > 20, "{fleet}");
        // The flight itself goes somewhere with the built-in values.
        let mut w = world_of(&[fleet]);
        fly(&mut w).unwrap_or_else(|e| panic!("{fleet} unchanged: {e}"));
        let moved = w.agents[0].pos_ned_m().norm();
        assert!(moved > 5.0, "{fleet}: the test flight moved only {moved} m");
        for (name, before) in &names {
            for v in EXTREMES {
                let mut w = world_of(&[fleet]);
                // PARAM_SET carries a float: what arrives is the f32 value.
                let v = f64::from(v as f32);
                let ok = w.agents[0].set_airframe_param(name, v);
                let now = w.agents[0]
                    .airframe_params()
                    .into_iter()
                    .find(|(n, _, _)| n == name)
                    .map(|(_, _, x)| x)
                    .unwrap();
                if !ok {
                    refused += 1;
                    if now != *before {
                        failures.push(format!("{fleet} {name}={v:e}: refused but changed"));
                    }
                    continue;
                }
                accepted += 1;
                if let Err(e) = fly(&mut w) {
                    failures.push(format!("{fleet} {name}={v:e}: {e}"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {accepted} accepted values ({refused} refused) failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(accepted > 0 && refused > 0);
}

// ---------------------------------------------------------------------------
// The parameter protocol: refusals, PARAM_ERROR, the streamed list.

mod protocol {
    use mavlink::MavHeader;
    use mavswarm::link::dialect::*;
    use mavswarm::link::ids::{LinkIndex, SystemId};
    use mavswarm::link::params::{LIST_BURST, LIST_RATE_HZ};
    use mavswarm::link::{Endpoint, Flavor, LinkSel};
    use mavswarm::world::World;

    const GCS: MavHeader = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };

    fn rig(fleet: &str, flavor: Flavor) -> (World, Endpoint) {
        let w = super::world_of(&[fleet]);
        let ep = Endpoint::new(&w.agents[0], SystemId::MIN, flavor, *w.frame());
        (w, ep)
    }

    fn send(w: &mut World, ep: &mut Endpoint, msg: MavMessage) -> Vec<(LinkSel, MavMessage)> {
        let mut out = Vec::new();
        ep.handle(&mut w.agents[0], &GCS, &msg, LinkIndex::GCS, &mut out);
        out
    }

    fn set(name: &str, v: f32) -> MavMessage {
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: v,
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
    }

    const LIST: MavMessage = MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
    });

    #[test]
    fn a_refused_set_echoes_the_value_in_force_and_sends_param_error() {
        for flavor in [Flavor::Px4, Flavor::Ardupilot] {
            for (fleet, name, bad, old) in [
                ("boat:1", "HL_DMPNG_LNR0", 1e30f32, 77.55f32),
                ("boat:1", "HL_MSS_MTRX00", 1e-30, 85.5),
                ("quad:1", "MASS_KG", 1e30, 2.064),
                ("quad:1", "MC_RATE_HZ", 1e30, 250.0),
                ("plane:1", "GEO_CHORD", 1e30, 0.18994),
                ("plane:1", "AIR_JY", 1e-30, 1.135),
                ("quad:1", "MC_POS_P", f32::NAN, 0.95),
                ("quad:1", "MC_POS_P", f32::INFINITY, 0.95),
            ] {
                let (mut w, mut ep) = rig(fleet, flavor);
                let out = send(&mut w, &mut ep, set(name, bad));
                let what = format!("{flavor:?} {fleet} {name}={bad}");
                match out.as_slice() {
                    [
                        (LinkSel::Both, MavMessage::PARAM_VALUE(v)),
                        (LinkSel::Only(LinkIndex::GCS), MavMessage::PARAM_ERROR(e)),
                    ] => {
                        assert_eq!(v.param_id.to_str().unwrap(), name, "{what}");
                        assert!(
                            (v.param_value - old).abs() < 1e-5,
                            "{what}: echo {}",
                            v.param_value
                        );
                        assert_eq!(
                            e.error,
                            MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
                            "{what}"
                        );
                        assert_eq!(e.param_id.to_str().unwrap(), name, "{what}");
                        assert_eq!(e.param_index, v.param_index as i16, "{what}");
                        assert_eq!((e.target_system, e.target_component), (255, 190), "{what}");
                    }
                    other => panic!("{what}: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn local_autopilot_parameters_have_ranges_too() {
        let (mut w, mut ep) = rig("quad:1", Flavor::Px4);
        for (name, bad) in [
            ("MIS_TAKEOFF_ALT", 1e30f32),
            ("RTL_RETURN_ALT", -1.0),
            ("COM_OF_LOSS_T", 1e30),
            ("COM_DISARM_LAND", 1e30),
        ] {
            let out = send(&mut w, &mut ep, set(name, bad));
            assert!(
                matches!(
                    out.as_slice(),
                    [
                        (_, MavMessage::PARAM_VALUE(_)),
                        (_, MavMessage::PARAM_ERROR(_))
                    ]
                ),
                "{name}={bad}: {out:?}"
            );
            assert!(ep.params.local_range(name).is_some(), "{name}");
        }
        assert_eq!(w.agents[0].config().disarm_land_s, 2.0);
        let out = send(&mut w, &mut ep, set("MIS_TAKEOFF_ALT", 7.5));
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!(w.agents[0].config().takeoff_alt_m, 7.5);
    }

    #[test]
    fn descent_parameters_per_flavor_have_ranges_and_set_the_profile() {
        let (mut w, mut ep) = rig("quad:1", Flavor::Px4);
        for (name, bad, good) in [
            ("MPC_Z_V_AUTO_DN", 10.0f32, 1.2f32),
            ("MPC_LAND_ALT1", -1.0, 12.0),
            ("MPC_LAND_ALT2", 200.0, 4.0),
            ("MPC_LAND_SPEED", 0.0, 0.6),
        ] {
            let out = send(&mut w, &mut ep, set(name, bad));
            assert!(
                matches!(
                    out.as_slice(),
                    [
                        (_, MavMessage::PARAM_VALUE(_)),
                        (_, MavMessage::PARAM_ERROR(_))
                    ]
                ),
                "{name}={bad}: {out:?}"
            );
            let out = send(&mut w, &mut ep, set(name, good));
            assert_eq!(out.len(), 1, "{name}={good}: {out:?}");
        }
        let d = w.agents[0].config().descent;
        assert_eq!(
            (d.fast_mps, d.slow_from_m, d.slow_at_m, d.slow_mps),
            (1.2f32 as f64, 12.0, 4.0, 0.6f32 as f64)
        );
        let (mut w, mut ep) = rig("quad:1", Flavor::Ardupilot);
        for (name, bad, good) in [
            ("WPNAV_SPEED_DN", 5.0f32, 200.0f32),
            ("LAND_SPEED_HIGH", 600.0, 100.0),
            ("LAND_ALT_LOW", 50.0, 500.0),
            ("LAND_SPEED", 20.0, 40.0),
        ] {
            let out = send(&mut w, &mut ep, set(name, bad));
            assert!(
                matches!(
                    out.as_slice(),
                    [
                        (_, MavMessage::PARAM_VALUE(_)),
                        (_, MavMessage::PARAM_ERROR(_))
                    ]
                ),
                "{name}={bad}: {out:?}"
            );
            let out = send(&mut w, &mut ep, set(name, good));
            assert_eq!(out.len(), 1, "{name}={good}: {out:?}");
        }
        let d = w.agents[0].config().descent;
        assert_eq!(
            (
                d.fast_mps,
                d.land_high_mps,
                d.slow_from_m,
                d.slow_at_m,
                d.slow_mps
            ),
            (2.0, 1.0, 5.0, 5.0, 0.4)
        );
        // Only multirotors have them.
        let (_, ep) = rig("rover:1", Flavor::Ardupilot);
        assert!(ep.params.local_range("LAND_SPEED").is_none());
    }

    /// Steps the world and ticks the parameter server until no list is
    /// pending; the PARAM_VALUE sent per tick.
    fn stream(w: &mut World, ep: &mut Endpoint) -> Vec<Vec<PARAM_VALUE_DATA>> {
        let mut ticks = Vec::new();
        for _ in 0..100_000 {
            if !ep.params.listing() {
                break;
            }
            w.step();
            let mut out = Vec::new();
            ep.params.tick(&w.agents[0], &mut out);
            ticks.push(
                out.into_iter()
                    .map(|(sel, m)| {
                        assert_eq!(sel, LinkSel::Only(LinkIndex::GCS));
                        match m {
                            MavMessage::PARAM_VALUE(p) => p,
                            other => panic!("{other:?}"),
                        }
                    })
                    .collect(),
            );
        }
        assert!(!ep.params.listing(), "the list never finished");
        ticks
    }

    #[test]
    fn a_parameter_list_is_streamed_at_a_bounded_rate_and_arrives_complete() {
        let (mut w, mut ep) = rig("plane:1", Flavor::Px4);
        let count = ep.params.count();
        assert!(count > 100);
        let out = send(&mut w, &mut ep, LIST);
        assert!(
            out.is_empty(),
            "nothing in the request's own burst: {out:?}"
        );
        let t0 = w.time_s();
        let ticks = stream(&mut w, &mut ep);
        let elapsed = w.time_s() - t0;
        assert!(ticks.iter().all(|t| t.len() <= LIST_BURST));
        let all: Vec<&PARAM_VALUE_DATA> = ticks.iter().flatten().collect();
        assert_eq!(all.len(), count);
        let mut idx: Vec<u16> = all.iter().map(|p| p.param_index).collect();
        idx.sort_unstable();
        assert_eq!(
            idx,
            (0..count as u16).collect::<Vec<_>>(),
            "every index once"
        );
        assert!(all.iter().all(|p| p.param_count as usize == count));
        // The rate bound, counted in simulated time.
        assert!(
            elapsed >= (count as f64 - 1.0) / LIST_RATE_HZ - 1e-9,
            "{count} values in {elapsed} s of simulated time"
        );
    }

    #[test]
    fn repeated_list_requests_renew_one_stream_instead_of_queueing_lists() {
        let (mut w, mut ep) = rig("plane:1", Flavor::Ardupilot);
        let count = ep.params.count();
        for _ in 0..100 {
            assert!(send(&mut w, &mut ep, LIST).is_empty());
        }
        let all: Vec<PARAM_VALUE_DATA> = stream(&mut w, &mut ep).into_iter().flatten().collect();
        assert_eq!(all.len(), count, "one round, not 100");
        // A request in the middle of a list carries on from where it is
        // and still delivers every index.
        send(&mut w, &mut ep, LIST);
        w.step();
        let mut out = Vec::new();
        for _ in 0..20 {
            w.step();
            ep.params.tick(&w.agents[0], &mut out);
        }
        let first = out.len();
        assert!(first > 0 && first < count);
        send(&mut w, &mut ep, LIST);
        let rest: Vec<PARAM_VALUE_DATA> = stream(&mut w, &mut ep).into_iter().flatten().collect();
        assert_eq!(rest.len(), count, "a full round after the second request");
        let mut idx: Vec<u16> = rest.iter().map(|p| p.param_index).collect();
        idx.sort_unstable();
        idx.dedup();
        assert_eq!(idx.len(), count);
    }

    #[test]
    fn reads_and_echoes_serve_the_cached_values_after_a_set() {
        let (mut w, mut ep) = rig("boat:1", Flavor::Px4);
        let out = send(&mut w, &mut ep, set("CON_CRUISE_SPEED", 1.5));
        assert_eq!(out.len(), 1, "{out:?}");
        let read = send(
            &mut w,
            &mut ep,
            MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                param_index: -1,
                target_system: 1,
                target_component: 1,
                param_id: "CON_CRUISE_SPEED".into(),
            }),
        );
        match read.as_slice() {
            [(_, MavMessage::PARAM_VALUE(p))] => assert_eq!(p.param_value, 1.5),
            other => panic!("{other:?}"),
        }
    }
}

/// The ranges themselves are safe: every parameter of every built-in
/// airframe set to the smallest and the largest value of its range is
/// either refused by a combination check or flies with a finite state.
#[test]
fn every_parameter_at_its_range_bounds_is_refused_or_flies_finite() {
    let mut failures = Vec::new();
    let mut accepted = 0;
    for fleet in [
        "quad:1",
        "hexa:1",
        "plane:1",
        "rover:1",
        "rover_skid:1",
        "boat:1",
    ] {
        let airframe = fleet.trim_end_matches(":1");
        let p = airframe::load(airframe, std::path::Path::new(".")).unwrap();
        let (schema, ls) = schema_leaves(&p);
        // Parameter name -> params-file key.
        let keys: Vec<(String, String)> = match &p {
            VehicleParams::Multirotor(_) => mavswarm::params::table::MULTIROTOR
                .iter()
                .map(|s| (s.name.to_string(), s.key.to_string()))
                .collect(),
            _ => ls.into_iter().map(|l| (l.name, l.key)).collect(),
        };
        for (name, key) in keys {
            let r = ranges::range_of(schema, &key).unwrap();
            if r.unit == "flag" {
                continue;
            }
            for v in [r.min, r.max] {
                let mut w = world_of(&[fleet]);
                let v = f64::from(v as f32);
                if !w.agents[0].set_airframe_param(&name, v) {
                    continue;
                }
                accepted += 1;
                if let Err(e) = fly(&mut w) {
                    failures.push(format!("{fleet} {name}={v:e} ({key}): {e}"));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {accepted} accepted range bounds failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
