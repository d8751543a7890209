//! Missions flown in a headless world: waypoints, jumps, takeoff, speed,
//! loiter, delay, land and RTL items, altitude frames, the ArduPilot
//! flavour's home item, mission start and progress, determinism and jump
//! chains.

use super::*;

/// Collects the mission events of agent 0 while running until `until` says
/// stop or `max_s` passes.
fn fly(
    world: &mut World,
    max_s: f64,
    mut until: impl FnMut(&[MissionEvent]) -> bool,
) -> Vec<MissionEvent> {
    let mut evs = Vec::new();
    for _ in 0..(max_s / world.dt_s()).round() as usize {
        world.step();
        for e in world.agents[0].drain_events() {
            if let Event::Mission(m) = e {
                evs.push(m);
            }
        }
        if until(&evs) {
            break;
        }
    }
    evs
}

fn reached(evs: &[MissionEvent]) -> Vec<u16> {
    evs.iter()
        .filter_map(|e| match e {
            MissionEvent::ItemReached(s) => Some(*s),
            _ => None,
        })
        .collect()
}

#[test]
fn a_quad_flies_a_three_waypoint_square_to_completion() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let items = square();
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items.clone()), &frame)
        .expect("valid mission");
    assert_eq!(a.command(Command::Arm), Outcome::Accepted);
    assert_eq!(
        a.command(Command::SetMode(FlightMode::Mission)),
        Outcome::Accepted
    );
    let evs = fly(&mut world, 90.0, |e| e.contains(&MissionEvent::Complete));
    assert!(evs.contains(&MissionEvent::Complete), "completed: {evs:?}");
    assert_eq!(
        reached(&evs),
        vec![0, 1, 2],
        "each item reached once, in order"
    );
    let a = &world.agents[0];
    assert_eq!(a.mode(), FlightMode::Hold, "PX4 holds at the end");
    assert_eq!(a.mission().state(), VState::Complete);
    run_for(&mut world, 5.0);
    let last = &items[2];
    let target = frame.to_ned(&mavswarm::env::geodesy::GeoPoint {
        lat_deg: f64::from(last.x) * 1e-7,
        lon_deg: f64::from(last.y) * 1e-7,
        alt_msl_m: frame.origin().alt_msl_m + f64::from(last.z),
    });
    let p = world.agents[0].pos_ned_m();
    let err = (p - target).norm();
    assert!(
        err < 1.0,
        "at the last waypoint within 1 m: {p} vs {target} ({err:.2} m)"
    );
}

#[test]
fn do_jump_repeats_the_given_number_of_times() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut jump = WireItem::new(3, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
    jump.params = [1.0, 2.0, 0.0, 0.0];
    let items = vec![
        wp(0, 0.0, 0.0, 3.0),
        wp(1, 4.0, 0.0, 3.0),
        wp(2, 4.0, 4.0, 3.0),
        jump,
        wp(4, 0.0, 4.0, 3.0),
    ];
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid mission");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let evs = fly(&mut world, 150.0, |e| e.contains(&MissionEvent::Complete));
    assert!(evs.contains(&MissionEvent::Complete), "{evs:?}");
    // 0, then (1, 2, jump) three times (the jump taken twice, then passed),
    // then 4.
    assert_eq!(reached(&evs), vec![0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]);
}

#[test]
fn takeoff_speed_loiter_delay_and_land_items_then_disarm() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut takeoff = WireItem::new(0, cmd::NAV_TAKEOFF, frame::GLOBAL_RELATIVE_ALT, 0, 0, 4.0);
    takeoff.params = [f32::NAN; 4];
    let mut speed = WireItem::new(1, cmd::DO_CHANGE_SPEED, frame::MISSION, 0, 0, f32::NAN);
    speed.params = [1.0, 3.0, -1.0, 0.0];
    let mut loiter = wp(2, 5.0, 0.0, 4.0);
    loiter.command = cmd::NAV_LOITER_TIME;
    loiter.params = [2.0, 0.0, 0.0, 0.0];
    let mut delay = WireItem::new(3, cmd::NAV_DELAY, frame::MISSION, 0, 0, 0.0);
    delay.params = [1.0, -1.0, -1.0, -1.0];
    let mut land = wp(4, 5.0, 5.0, 0.0);
    land.command = cmd::NAV_LAND;
    land.params = [0.0, 0.0, 0.0, f32::NAN];
    let a = &mut world.agents[0];
    a.set_mission_items(
        MissionType::Mission,
        decoded(vec![takeoff, speed, loiter, delay, land]),
        &frame,
    )
    .expect("valid");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let mut max_speed: f64 = 0.0;
    let mut evs = Vec::new();
    for _ in 0..(60.0 / world.dt_s()) as usize {
        world.step();
        max_speed = max_speed.max(world.agents[0].vel_ned_mps().xy().norm());
        for e in world.agents[0].drain_events() {
            if let Event::Mission(m) = e {
                evs.push(m);
            }
        }
        if evs.contains(&MissionEvent::Complete) {
            break;
        }
    }
    assert_eq!(reached(&evs), vec![0, 1, 2, 3, 4]);
    assert!(
        max_speed < 3.3,
        "DO_CHANGE_SPEED 3 m/s limits the speed: {max_speed:.2}"
    );
    assert_eq!(world.agents[0].mode(), FlightMode::Land);
    run_for(&mut world, 20.0);
    let a = &world.agents[0];
    assert!(!a.armed(), "landed and disarmed");
    let target = frame.to_ned(&mavswarm::env::geodesy::GeoPoint {
        lat_deg: f64::from(land.x) * 1e-7,
        lon_deg: f64::from(land.y) * 1e-7,
        alt_msl_m: frame.origin().alt_msl_m,
    });
    let d = (a.pos_ned_m() - target).xy().norm();
    assert!(d < 1.0, "landed at the land item: {d:.2} m off");
}

#[test]
fn rtl_item_returns_and_a_jump_loop_without_nav_items_is_passed() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut jump = WireItem::new(1, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
    jump.params = [1.0, -1.0, 0.0, 0.0]; // to itself, forever
    let rtl = WireItem::new(2, cmd::NAV_RETURN_TO_LAUNCH, frame::MISSION, 0, 0, 0.0);
    let a = &mut world.agents[0];
    a.set_mission_items(
        MissionType::Mission,
        decoded(vec![wp(0, 6.0, 0.0, 4.0), jump, rtl]),
        &frame,
    )
    .expect("valid");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let evs = fly(&mut world, 40.0, |e| e.contains(&MissionEvent::Complete));
    assert_eq!(reached(&evs), vec![0, 1, 2]);
    assert_eq!(world.agents[0].mode(), FlightMode::ReturnToLaunch);
}

#[test]
fn amsl_relative_and_terrain_frames_give_the_same_altitudes() {
    // 0 ≡ 5 AMSL, 3 ≡ 6 relative to home, 10 ≡ 11 terrain (flat ground).
    for (f, z, want_up_m) in [
        (frame::GLOBAL, 494.0, 6.0),
        (frame::GLOBAL_INT, 494.0, 6.0),
        (frame::GLOBAL_RELATIVE_ALT, 6.0, 6.0),
        (frame::GLOBAL_RELATIVE_ALT_INT, 6.0, 6.0),
        (frame::GLOBAL_TERRAIN_ALT, 4.0, 4.0),
        (frame::GLOBAL_TERRAIN_ALT_INT, 4.0, 4.0),
    ] {
        let mut world = world_of("quad:1");
        let frame = *world.frame();
        let mut it = wp(0, 3.0, 3.0, z);
        it.frame = f;
        let a = &mut world.agents[0];
        a.set_mission_items(MissionType::Mission, decoded(vec![it]), &frame)
            .expect("valid");
        a.command(Command::Arm);
        a.command(Command::SetMode(FlightMode::Mission));
        let evs = fly(&mut world, 30.0, |e| e.contains(&MissionEvent::Complete));
        assert!(evs.contains(&MissionEvent::Complete), "frame {f}");
        run_for(&mut world, 4.0);
        let up = -world.agents[0].pos_ned_m().z;
        assert!(
            (up - want_up_m).abs() < 0.3,
            "frame {f}: {up:.2} m up, want {want_up_m}"
        );
    }
}

#[test]
fn loiter_turns_circle_the_centre_at_the_radius() {
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut speed = WireItem::new(1, cmd::DO_CHANGE_SPEED, frame::MISSION, 0, 0, 0.0);
    speed.params = [1.0, 2.0, -1.0, 0.0];
    let mut turns = wp(2, 0.0, 0.0, 5.0);
    turns.command = cmd::NAV_LOITER_TURNS;
    turns.params = [1.0, 0.0, 6.0, 0.0]; // one clockwise turn of 6 m
    let a = &mut world.agents[0];
    a.set_mission_items(
        MissionType::Mission,
        decoded(vec![wp(0, 0.0, 0.0, 5.0), speed, turns]),
        &frame,
    )
    .expect("valid");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let evs = fly(&mut world, 30.0, |e| {
        e.contains(&MissionEvent::ItemReached(2))
    });
    assert!(evs.contains(&MissionEvent::ItemReached(2)));
    let centre = world.agents[0].pos_ned_m();
    // One turn of 2π·6 m at 2 m/s takes 18.8 s: sample the middle of it.
    let mut dist = Vec::new();
    let mut east_min: f64 = 0.0;
    let mut east_max: f64 = 0.0;
    for k in 0..(18.0 / world.dt_s()) as usize {
        world.step();
        let d = world.agents[0].pos_ned_m() - centre;
        if k as f64 * world.dt_s() > 5.0 {
            dist.push(d.xy().norm());
            east_min = east_min.min(d.y);
            east_max = east_max.max(d.y);
        }
    }
    let mean = dist.iter().sum::<f64>() / dist.len() as f64;
    assert!(
        (mean - 6.0).abs() < 1.0,
        "mean distance from the centre {mean:.2} m, radius 6 m"
    );
    assert!(
        east_min < -4.0 && east_max > 4.0,
        "went round: east {east_min:.1}..{east_max:.1}"
    );
    let evs = fly(&mut world, 10.0, |e| e.contains(&MissionEvent::Complete));
    assert!(evs.contains(&MissionEvent::Complete), "the turns end");
}

#[test]
fn ardupilot_skips_home_item_and_stays_in_auto_at_the_end() {
    let (mut world, _) = scenario_world(
        "[[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n",
        "apm.toml",
    );
    let frame = *world.frame();
    let mut home = WireItem::new(
        0,
        cmd::NAV_WAYPOINT,
        frame::GLOBAL,
        HOME_LAT_E7,
        HOME_LON_E7,
        488.0,
    );
    home.current = true;
    let mut items = vec![home];
    items.extend([wp(1, 6.0, 0.0, 4.0), wp(2, 6.0, 6.0, 4.0)]);
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid");
    assert_eq!(a.mission().current(), 1, "home is not flown");
    assert_eq!(a.mission().total(), 2, "home is not counted");
    a.command(Command::Arm);
    assert_eq!(a.start_mission(), Outcome::Accepted);
    let evs = fly(&mut world, 60.0, |e| e.contains(&MissionEvent::Complete));
    assert_eq!(reached(&evs), vec![1, 2]);
    run_for(&mut world, 1.0);
    assert_eq!(
        world.agents[0].mode(),
        FlightMode::Mission,
        "ArduPilot stays in AUTO"
    );
    assert_eq!(world.agents[0].mission().state(), VState::Complete);
}

#[test]
fn mission_start_command_and_progress_messages() {
    let mut rig = Rig::new(Flavor::Px4);
    rig.upload(&square(), MavMissionType::MAV_MISSION_TYPE_MISSION);
    rig.world.agents[0].command(Command::Arm);
    let r = rig.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_MISSION_START,
        target_system: 1,
        target_component: 1,
        ..COMMAND_LONG_DATA::default()
    }));
    assert!(r.iter().any(|(_, m)| matches!(m,
        MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED)));
    let mut reached = Vec::new();
    let mut states = Vec::new();
    for _ in 0..90 {
        for (_, m) in rig.run(1.0) {
            match m {
                MavMessage::MISSION_ITEM_REACHED(r) => reached.push(r.seq),
                MavMessage::MISSION_CURRENT(c) => {
                    assert_eq!(c.total, 3);
                    states.push(c.mission_state);
                }
                _ => {}
            }
        }
        if states.last() == Some(&MissionState::MISSION_STATE_COMPLETE) {
            break;
        }
    }
    assert_eq!(reached, vec![0, 1, 2]);
    assert!(states.contains(&MissionState::MISSION_STATE_ACTIVE));
    assert_eq!(states.last(), Some(&MissionState::MISSION_STATE_COMPLETE));
}

#[test]
fn a_mission_flight_is_deterministic() {
    let run = || {
        let mut world = world_of("quad:1");
        let frame = *world.frame();
        let a = &mut world.agents[0];
        a.set_mission_items(MissionType::Mission, decoded(square()), &frame)
            .expect("valid");
        a.command(Command::Arm);
        a.command(Command::SetMode(FlightMode::Mission));
        run_for(&mut world, 12.0);
        (world.state_hash(), world.agents[0].mission().current())
    };
    assert_eq!(run(), run());
}

#[test]
fn a_takeoff_with_1999_jumps_back_to_it_reaches_at_most_two_items_a_step() {
    // The legal storm: TAKEOFF, then 1999 DO_JUMPs to item 0, forever.
    // Reaching the takeoff altitude makes the loop free of flying, so each
    // physics step may reach one navigation item and one jump, no more.
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut items = vec![WireItem::new(
        0,
        cmd::NAV_TAKEOFF,
        frame::GLOBAL_RELATIVE_ALT,
        0,
        0,
        3.0,
    )];
    for seq in 1..2000 {
        let mut jump = WireItem::new(seq, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
        jump.params = [0.0, -1.0, 0.0, 0.0];
        items.push(jump);
    }
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid mission");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let steps = (20.0 / world.dt_s()).round() as usize;
    let mut worst = 0;
    let mut total = 0;
    for _ in 0..steps {
        world.step();
        let n = world.agents[0]
            .drain_events()
            .filter(|e| matches!(e, Event::Mission(MissionEvent::ItemReached(_))))
            .count();
        worst = worst.max(n);
        total += n;
    }
    assert!(worst <= 2, "{worst} items reached in one step");
    assert!(total > 0, "the takeoff was reached");
    assert!(world.agents[0].pos_ned_m().iter().all(|x| x.is_finite()));
}

#[test]
fn a_chain_of_jumps_without_a_navigation_item_ends_the_mission() {
    // Jumps forward over nothing but jumps: 1 → 3 → 5 → … each a legal
    // forward jump, more than PX4's ten in a row without a navigation item.
    let mut world = world_of("quad:1");
    let frame = *world.frame();
    let mut items = vec![wp(0, 0.0, 0.0, 3.0)];
    for seq in 1..40u16 {
        let mut jump = WireItem::new(seq, cmd::DO_JUMP, frame::MISSION, 0, 0, 0.0);
        jump.params = [f32::from(seq + 1), 1.0, 0.0, 0.0];
        items.push(jump);
    }
    items.push(wp(40, 6.0, 0.0, 3.0));
    let a = &mut world.agents[0];
    a.set_mission_items(MissionType::Mission, decoded(items), &frame)
        .expect("valid mission");
    a.command(Command::Arm);
    a.command(Command::SetMode(FlightMode::Mission));
    let mut texts = Vec::new();
    let mut evs = Vec::new();
    for _ in 0..(30.0 / world.dt_s()).round() as usize {
        world.step();
        for e in world.agents[0].drain_events() {
            match e {
                Event::Text { text, .. } => texts.push(text),
                Event::Mission(m) => evs.push(m),
                _ => {}
            }
        }
        if evs.contains(&MissionEvent::Complete) {
            break;
        }
    }
    assert!(evs.contains(&MissionEvent::Complete), "{evs:?}");
    assert!(
        texts.iter().any(|t| t.contains("DO JUMP is cycling")),
        "{texts:?}"
    );
    assert!(
        !reached(&evs).contains(&40),
        "the last waypoint is not flown"
    );
}
