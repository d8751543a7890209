//! The parameter protocol: refusals, PARAM_ERROR, the streamed list.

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
