//! The battery: drain from the propulsion power, voltage sag under load,
//! the flavors' low/critical levels and their actions, `drain = false`,
//! the scenario keys and the monitor fault hook. Driven tick by tick
//! through `World` (no wall clock).

use mavswarm::link::ids::SystemId;
use std::path::Path;

use mavswarm::link::dialect::*;
use mavswarm::link::{Endpoint, Flavor};
use mavswarm::scenario::Scenario;
use mavswarm::vehicle::{BatteryFault, BatteryLevel, Command, Event, FlightMode};
use mavswarm::world::World;

use crate::common;
use common::params::set;
use common::{run_for, ticks};

fn world(extra: &str, fleet: &str) -> World {
    let text = format!("{extra}\n[[fleet]]\n{fleet}\n");
    Scenario::from_text(Path::new("battery.toml"), &text)
        .expect("valid scenario")
        .build_world()
}

const INT32: MavParamType = MavParamType::MAV_PARAM_TYPE_INT32;
const REAL32: MavParamType = MavParamType::MAV_PARAM_TYPE_REAL32;
const INT8: MavParamType = MavParamType::MAV_PARAM_TYPE_INT8;

#[test]
fn hover_drains_at_the_current_the_power_draws() {
    let mut w = world("[spawn]\nstart_alt_m = 10.0", "params = \"quad\"");
    run_for(&mut w, 5.0);
    let a = &w.agents[0];
    let soc0 = a.battery().soc();
    // Over 20 s of hover: charge drawn against the mean of P / V.
    let n = ticks(&w, 20.0);
    let dt = 20.0 / n as f64;
    let mut expected_ah = 0.0;
    for _ in 0..n {
        w.step();
        let a = &w.agents[0];
        let b = a.battery();
        let load = b.load_w(a.power_w());
        let i = b.current_a();
        assert!(
            (i - load / b.voltage_v()).abs() < 0.05 * i,
            "I {i} vs P/V {}",
            load / b.voltage_v()
        );
        expected_ah += load / b.voltage_v() * dt / 3600.0;
    }
    let a = &w.agents[0];
    let drawn_ah = (soc0 - a.battery().soc()) * 5.0;
    assert!(
        (drawn_ah - expected_ah).abs() < 0.05 * expected_ah,
        "drawn {drawn_ah} Ah, expected {expected_ah} Ah"
    );
    // x500 hover: about 250 W at the rotors, 20–30 A from a 4S pack.
    let i = a.battery().current_a();
    assert!((15.0..40.0).contains(&i), "hover current {i} A");
    let r = a.battery_reading();
    let total_mah = (1.0 - a.battery().soc()) * 5000.0;
    assert!((r.consumed_mah - total_mah).abs() < 1e-6 * total_mah);
    let t = r.time_remaining_s.expect("a time remaining in flight");
    assert!((300.0..1500.0).contains(&t), "time remaining {t} s");
}

#[test]
fn voltage_falls_under_load_and_recovers_at_rest() {
    let mut w = world("", "params = \"quad\"\nbattery_soc = 0.8");
    run_for(&mut w, 0.5);
    let rest_v = w.agents[0].battery().voltage_v();
    w.agents[0].command(Command::Arm);
    w.agents[0].command(Command::Takeoff {
        alt_rel_m: Some(10.0),
    });
    run_for(&mut w, 4.0);
    let load_v = w.agents[0].battery().voltage_v();
    assert!(
        !w.agents[0]
            .landed_state()
            .eq(&mavswarm::vehicle::LandedState::OnGround)
    );
    // I·R: some 25 A through 0.03 Ω.
    assert!(rest_v - load_v > 0.4, "rest {rest_v} V, load {load_v} V");
    w.agents[0].command(Command::Land);
    run_for(&mut w, 20.0);
    assert!(!w.agents[0].armed(), "landed and disarmed");
    run_for(&mut w, 1.0);
    let after_v = w.agents[0].battery().voltage_v();
    assert!(after_v > load_v + 0.4, "after {after_v} V, load {load_v} V");
    // Recovered to the resting voltage of the lower charge.
    assert!(
        after_v < rest_v && after_v > rest_v - 0.2,
        "{after_v} vs {rest_v}"
    );
}

fn takeoff(w: &mut World) {
    w.agents[0].command(Command::Arm);
    w.agents[0].command(Command::Takeoff {
        alt_rel_m: Some(10.0),
    });
}

#[test]
fn px4_critical_level_returns_and_low_only_warns() {
    // 30 % with BAT_LOW_THR 0.35: PX4 warns ("Return advised") only.
    let mut w = world("", "params = \"quad\"\nbattery_soc = 0.3");
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    assert_eq!(
        set(&mut ep, &mut w, "BAT_LOW_THR", 0.35, REAL32) as f32,
        0.35
    );
    assert_eq!(set(&mut ep, &mut w, "COM_LOW_BAT_ACT", 3.0, INT32), 3.0);
    takeoff(&mut w);
    run_for(&mut w, 3.0);
    let a = &w.agents[0];
    assert_eq!(a.battery_level(), BatteryLevel::Low);
    assert_eq!(a.mode(), FlightMode::Takeoff);
    let ev: Vec<Event> = w.agents[0].drain_events().collect();
    assert_eq!(
        ev.iter()
            .filter(|e| matches!(e, Event::BatteryLevel { .. }))
            .count(),
        1
    );
    // Critical at 35 % (COM_LOW_BAT_ACT 3: Return at critical).
    let mut w = world("", "params = \"quad\"\nbattery_soc = 0.3");
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    set(&mut ep, &mut w, "BAT_LOW_THR", 0.4, REAL32);
    set(&mut ep, &mut w, "BAT_CRIT_THR", 0.35, REAL32);
    set(&mut ep, &mut w, "COM_LOW_BAT_ACT", 3.0, INT32);
    // On the ground: announced, not acted on.
    run_for(&mut w, 0.5);
    assert_eq!(w.agents[0].battery_level(), BatteryLevel::Critical);
    takeoff(&mut w);
    run_for(&mut w, 3.0);
    let a = &w.agents[0];
    assert_eq!(a.mode(), FlightMode::ReturnToLaunch);
    assert!(
        w.agents[0]
            .drain_events()
            .any(|e| e == Event::BatteryFailsafe(FlightMode::ReturnToLaunch))
    );
    // Home is here: it lands and disarms.
    run_for(&mut w, 40.0);
    assert!(!w.agents[0].armed());
    // An unknown COM_LOW_BAT_ACT is refused.
    assert_eq!(set(&mut ep, &mut w, "COM_LOW_BAT_ACT", 5.0, INT32), 3.0);
}

#[test]
fn the_issue_scenario_scheduled_battery_returns_to_launch() {
    // A scheduled battery at 30 % with a low threshold of 35 %: ArduPilot
    // BATT_LOW_MAH (35 % of 5000 mAh) and BATT_FS_LOW_ACT 2 (RTL).
    let sc = Scenario::from_text(
        Path::new("battery.toml"),
        "[spawn]\nstart_alt_m = 15.0\n[[script]]\nt_s = 2.0\naction = \"battery\"\nsoc = 0.3\n\
         [[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n",
    )
    .expect("valid scenario");
    let mut w = sc.build_world();
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Ardupilot, *w.frame());
    assert_eq!(set(&mut ep, &mut w, "BATT_LOW_MAH", 1750.0, REAL32), 1750.0);
    assert_eq!(set(&mut ep, &mut w, "BATT_FS_LOW_ACT", 2.0, INT8), 2.0);
    assert_eq!(set(&mut ep, &mut w, "BATT_CAPACITY", 5000.0, INT32), 5000.0);
    assert_eq!(set(&mut ep, &mut w, "BATT_CAPACITY", 6000.0, INT32), 5000.0);
    let mut script = mavswarm::scenario::script::ScriptRunner::new(&sc.script);
    run_for(&mut w, 1.0);
    assert_eq!(w.agents[0].mode(), FlightMode::Hold, "full: holding");
    for _ in 0..ticks(&w, 3.0) {
        script.apply_due(&mut w);
        w.step();
    }
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
    assert_eq!(w.agents[0].battery_level(), BatteryLevel::Low);
    // Land first: a landing is not turned into a return.
    let mut w = world(
        "[spawn]\nstart_alt_m = 15.0",
        "params = \"quad\"\nflavor = \"ardupilot\"",
    );
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Ardupilot, *w.frame());
    set(&mut ep, &mut w, "BATT_CRT_VOLT", 14.8, REAL32);
    set(&mut ep, &mut w, "BATT_FS_CRT_ACT", 1.0, INT8);
    w.agents[0].set_battery_soc(0.1).unwrap();
    run_for(&mut w, 0.5);
    assert_eq!(w.agents[0].mode(), FlightMode::Land);
    assert_eq!(w.agents[0].battery_level(), BatteryLevel::Critical);
}

#[test]
fn ground_vehicles_drain_and_return() {
    let mut w = world("", "params = \"rover\"\nflavor = \"ardupilot\"");
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Ardupilot, *w.frame());
    set(&mut ep, &mut w, "BATT_LOW_MAH", 1000.0, REAL32);
    assert_eq!(set(&mut ep, &mut w, "BATT_FS_LOW_ACT", 1.0, INT8), 1.0);
    // Copter's Land (1) is Rover's RTL; Rover has no code 7.
    assert_eq!(set(&mut ep, &mut w, "BATT_FS_LOW_ACT", 7.0, INT8), 1.0);
    w.agents[0].command(Command::Arm);
    w.agents[0].command(Command::Reposition {
        pos_ned_m: mavswarm::math::Vector3::new(40.0, 0.0, 0.0),
        yaw_rad: None,
    });
    run_for(&mut w, 5.0);
    assert!(w.agents[0].power_w() > 1.0, "rover drive power");
    w.agents[0].set_battery_soc(0.1).unwrap();
    run_for(&mut w, 0.1);
    assert_eq!(w.agents[0].mode(), FlightMode::ReturnToLaunch);
    // A boat under way draws thrust power.
    let mut w = world("", "params = \"boat\"");
    w.agents[0].command(Command::Arm);
    w.agents[0].command(Command::Reposition {
        pos_ned_m: mavswarm::math::Vector3::new(50.0, 0.0, 0.0),
        yaw_rad: None,
    });
    run_for(&mut w, 10.0);
    let p = w.agents[0].power_w();
    assert!((20.0..5000.0).contains(&p), "boat power {p} W");
    assert!(w.agents[0].battery().soc() < 1.0);
}

#[test]
fn no_drain_keeps_the_old_fixed_battery() {
    let mut w = world(
        "[spawn]\nstart_alt_m = 10.0\n[battery]\ndrain = false",
        "params = \"quad\"",
    );
    run_for(&mut w, 30.0);
    let r = w.agents[0].battery_reading();
    assert_eq!(r.remaining, 1.0);
    assert!((r.voltage_v - 16.2).abs() < 1e-9);
    assert_eq!(r.consumed_mah, 0.0);
    assert!(r.current_a > 10.0, "the current still shows the load");
}

#[test]
fn a_battery_off_fault_reads_empty_and_lands() {
    let mut w = world("[spawn]\nstart_alt_m = 10.0", "params = \"quad\"");
    let mut ep = Endpoint::new(&w.agents[0], SystemId::MIN, Flavor::Px4, *w.frame());
    set(&mut ep, &mut w, "COM_LOW_BAT_ACT", 2.0, INT32);
    w.agents[0].set_battery_fault(Some(BatteryFault::Off));
    run_for(&mut w, 0.1);
    let r = w.agents[0].battery_reading();
    assert_eq!((r.voltage_v, r.remaining), (0.0, 0.0));
    assert!(w.agents[0].battery().soc() > 0.99, "the pack is fine");
    assert_eq!(w.agents[0].battery_level(), BatteryLevel::Emergency);
    assert_eq!(w.agents[0].mode(), FlightMode::Land);
    w.agents[0].set_battery_fault(None);
    assert_eq!(w.agents[0].battery_level(), BatteryLevel::Ok);
}

#[test]
fn scenario_battery_keys_are_checked() {
    let bad = |text: &str| {
        Scenario::from_text(Path::new("bad.toml"), text)
            .unwrap_err()
            .to_string()
    };
    let e = bad("[[fleet]]\nparams = \"quad\"\nbattery_soc = 1.5\n");
    assert!(e.contains("fleet[0].battery_soc"), "{e}");
    let e = bad("[battery]\nsoc = -0.1\n[[fleet]]\nparams = \"quad\"\n");
    assert!(e.contains("battery.soc"), "{e}");
    let e = bad("[battery]\nvolts = 3\n[[fleet]]\nparams = \"quad\"\n");
    assert!(e.contains("volts"), "{e}");
    let e = bad("[[script]]\nt_s = 1.0\naction = \"battery\"\n[[fleet]]\nparams = \"quad\"\n");
    assert!(e.contains("script[0].soc"), "{e}");
    let e = bad(
        "[[fleet]]\ninline = { kind = \"rover\", name = \"r\", chassis = { steering = \"skid\", \
         mass_kg = 3.0, speed_max_mps = 5.0, accel_max_mps2 = 5.0, brake_max_mps2 = 5.0, \
         friction_coeff = 1.0, rolling_coeff = 0.02, wheelbase_m = 0.3, track_m = 0.3, \
         steer_max_deg = 30.0, yaw_rate_max_degps = 90.0, steer_tau_s = 0.1, deck_height_m = 0.2, \
         deck_radius_m = 0.3 }, battery = { cells = 40 } }\n",
    );
    assert!(e.contains("battery.cells"), "{e}");
    // The scenario's soc applies where a fleet entry gives none.
    let s = Scenario::from_text(
        Path::new("ok.toml"),
        "[battery]\nsoc = 0.5\n[[fleet]]\nparams = \"quad\"\n[[fleet]]\nparams = \"quad\"\nbattery_soc = 0.25\n",
    )
    .unwrap();
    assert_eq!(s.vehicles[0].agent.battery_soc, 0.5);
    assert_eq!(s.vehicles[1].agent.battery_soc, 0.25);
}
