//! The side-by-side flight comparison: arm, take off to 10 m, a 20 m
//! position step north, land, for each built-in multirotor, stepped on a
//! headless [`World`] (no MAVLink). Rise time (10 → 90 %), settling time
//! (last time outside ± 0.5 m), overshoot and land-to-disarm time.
//!
//! These rows are judged against the project's own limits ([`LIMITS`]):
//! consistency checks. The comparison with a real autopilot, flown by the
//! procedure of a measured ArduCopter SITL flight, is
//! [`super::ardupilot`].

use super::Check;
use crate::math::Real;
use crate::vehicle::{Command, Outcome};
use crate::world::World;

/// The vehicles compared, side by side.
pub const VEHICLES: &[&str] = &["quad", "hexa"];

/// Takeoff altitude, m.
pub const TAKEOFF_ALT_M: Real = 10.0;
/// Position step, m (north).
pub const STEP_M: Real = 20.0;
/// Settling band, m.
pub const BAND_M: Real = 0.5;

/// Figures of one flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightMetrics {
    /// The airframe flown.
    pub vehicle: String,
    /// Takeoff: time from 10 % to 90 % of the altitude, s.
    pub takeoff_rise_s: Real,
    /// Takeoff: time from the command to the last exit from ± 0.5 m, s.
    pub takeoff_settle_s: Real,
    /// Takeoff: overshoot above the target altitude, %.
    pub takeoff_overshoot_pct: Real,
    /// Step: time from 10 % to 90 % of the step, s.
    pub step_rise_s: Real,
    /// Step: time from the setpoint to the last exit from ± 0.5 m, s.
    pub step_settle_s: Real,
    /// Step: overshoot past the target, % of the step.
    pub step_overshoot_pct: Real,
    /// Land: time from the land command to disarmed on the ground, s.
    pub land_to_disarm_s: Real,
}

/// One row of the comparison: name, unit, accessor and the project's
/// upper limit.
pub type Metric = (&'static str, &'static str, fn(&FlightMetrics) -> Real, Real);

/// The project's limits on each figure (no published reference figure).
pub const LIMITS: &[Metric] = &[
    (
        "takeoff rise time 10 → 90 %",
        "s",
        |m| m.takeoff_rise_s,
        10.0,
    ),
    (
        "takeoff settling (± 0.5 m)",
        "s",
        |m| m.takeoff_settle_s,
        15.0,
    ),
    ("takeoff overshoot", "%", |m| m.takeoff_overshoot_pct, 10.0),
    ("20 m step rise time 10 → 90 %", "s", |m| m.step_rise_s, 8.0),
    (
        "20 m step settling (± 0.5 m)",
        "s",
        |m| m.step_settle_s,
        15.0,
    ),
    ("20 m step overshoot", "%", |m| m.step_overshoot_pct, 20.0),
    (
        "land (from 10 m) to disarm",
        "s",
        |m| m.land_to_disarm_s,
        30.0,
    ),
];

/// Rise (10 → 90 %), settle and overshoot (%) of `trace` (time, value)
/// going from `from` to `to`, times from `t0`.
fn response(trace: &[(Real, Real)], t0: Real, from: Real, to: Real) -> (Real, Real, Real) {
    let span = to - from;
    let frac = |y: Real| (y - from) / span;
    let first = |f: Real| {
        trace
            .iter()
            .find(|s| frac(s.1) >= f)
            .map_or(Real::INFINITY, |s| s.0)
    };
    let rise = first(0.9) - first(0.1);
    let settle = trace
        .iter()
        .filter(|s| (s.1 - to).abs() > BAND_M)
        .map(|s| s.0)
        .fold(t0, Real::max)
        - t0;
    let peak = trace.iter().map(|s| frac(s.1)).fold(Real::MIN, Real::max);
    (rise, settle, ((peak - 1.0) * 100.0).max(0.0))
}

fn run(world: &mut World, seconds: Real, trace: &mut Vec<(Real, Real)>, pick: fn(&World) -> Real) {
    for _ in 0..(seconds / world.dt_s()).round() as usize {
        world.step();
        trace.push((world.time_s(), pick(world)));
    }
}

/// Flies the sequence with `airframe` and measures it.
pub fn fly(airframe: &str) -> FlightMetrics {
    let mut w = super::multirotor::world_of(airframe);
    assert_eq!(w.agents[0].command(Command::Arm), Outcome::Accepted);
    let t0 = w.time_s();
    assert_eq!(
        w.agents[0].command(Command::Takeoff {
            alt_rel_m: Some(TAKEOFF_ALT_M)
        }),
        Outcome::Accepted
    );
    let mut up = Vec::new();
    run(&mut w, 20.0, &mut up, |w| -w.agents[0].pos_ned_m().z);
    let (takeoff_rise_s, takeoff_settle_s, takeoff_overshoot_pct) =
        response(&up, t0, 0.0, TAKEOFF_ALT_M);
    let t1 = w.time_s();
    let sp = super::multirotor::hold_at(STEP_M, 0.0, -TAKEOFF_ALT_M);
    let step = super::multirotor::fly_setpoint(&mut w, sp, 25.0);
    let (step_rise_s, step_settle_s, step_overshoot_pct) = response(&step, t1, 0.0, STEP_M);
    let t2 = w.time_s();
    assert_eq!(w.agents[0].command(Command::Land), Outcome::Accepted);
    let mut land_to_disarm_s = Real::INFINITY;
    for _ in 0..(60.0 / w.dt_s()).round() as usize {
        w.step();
        if !w.agents[0].armed() {
            land_to_disarm_s = w.time_s() - t2;
            break;
        }
    }
    FlightMetrics {
        vehicle: airframe.to_string(),
        takeoff_rise_s,
        takeoff_settle_s,
        takeoff_overshoot_pct,
        step_rise_s,
        step_settle_s,
        step_overshoot_pct,
        land_to_disarm_s,
    }
}

/// Flies every vehicle of [`VEHICLES`].
pub fn compare() -> Vec<FlightMetrics> {
    VEHICLES.iter().map(|v| fly(v)).collect()
}

const NO_FIGURE: &str = "project limit (ArduPilot: see its reference flight)";
const SRC: &str = "project limit";

/// The checks of the comparison: each figure under its limit.
pub fn checks(flights: &[FlightMetrics]) -> Vec<Check> {
    let mut out = Vec::new();
    for f in flights {
        for (name, unit, get, limit) in LIMITS {
            out.push(Check::within(
                "flight",
                &format!("{} {name}", f.vehicle),
                NO_FIGURE,
                SRC,
                get(f),
                0.0,
                *limit,
                unit,
            ));
        }
    }
    out
}

/// The side-by-side table: one column per vehicle, then the reference
/// autopilot's figure and the project limit.
pub fn markdown(flights: &[FlightMetrics]) -> String {
    let mut out = String::from("## Flight comparison\n\n");
    out.push_str(&format!(
        "Arm, take off to {} m, {} m position step north, land; stepped on a headless World (no MAVLink).\n\n",
        super::num(TAKEOFF_ALT_M),
        super::num(STEP_M)
    ));
    out.push_str("| figure |");
    for f in flights {
        out.push_str(&format!(" {} |", f.vehicle));
    }
    out.push_str(" reference | limit | result |\n|---|");
    for _ in flights {
        out.push_str("---|");
    }
    out.push_str("---|---|---|\n");
    for (name, unit, get, limit) in LIMITS {
        out.push_str(&format!("| {name} |"));
        let mut ok = true;
        for f in flights {
            let v = get(f);
            ok &= v.is_finite() && (0.0..=*limit).contains(&v);
            out.push_str(&format!(" {} {unit} |", super::num(v)));
        }
        out.push_str(&format!(
            " {NO_FIGURE} | ≤ {} {unit} | {} |\n",
            super::num(*limit),
            if ok { "pass" } else { "**FAIL**" }
        ));
    }
    out
}
