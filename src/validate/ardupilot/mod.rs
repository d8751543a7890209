//! A real autopilot beside the model: the flight measured on ArduCopter
//! 4.8.0-dev SITL ([`REFERENCE_CSV`], `assets/reference-flights/`,
//! entry F1 of `docs/references.md`) flown again with the ArduPilot-flavoured
//! `quad` on a headless [`World`], by the same procedure:
//!
//! 1. GUIDED, arm, take off to 10 m;
//! 2. wait until |z + 10| < 0.3 m and |v_z| < 0.2 m/s, then 2 s more;
//! 3. one position-only setpoint to (20, 0, −10) NED m;
//! 4. wait until within 0.2 m and below 0.1 m/s, then 5 s more;
//! 5. LAND, and wait for the automatic disarm.
//!
//! Each milestone of the reference is set beside the model's with their
//! ratio ([`MILESTONES`]), and the trajectories of the move are compared
//! after aligning the position commands (RMS of the 3-D difference over
//! the reference's move, [`MOVE_RMS_LIMIT_M`]).
//!
//! Limits, what a user comparing against ArduPilot would accept: each
//! timing, speed and attitude milestone within ± 25 % of the reference,
//! the overshoot within a factor of 2 either way; the cross-track and
//! altitude errors during the move, a few centimetres on ArduPilot, are
//! held to an absolute 0.5 m (a ratio of two near-zero figures says
//! nothing); the trajectories within 2 m RMS (10 % of the step).
//!
//! The `quad`'s own gains (tuned for PX4's x500) settle the step faster
//! and overshoot less than ArduCopter does (both outside the limits), so
//! the ArduPilot flavour's default tuning
//! ([`crate::scenario::ARDUPILOT_MULTIROTOR_TUNING`]: the position
//! controller's gains and limits found to meet every limit) is what the
//! comparison flies; the report
//! shows the untuned flight beside it. Where the model cannot follow
//! ArduCopter, the report says so: it has no jerk limit (ArduPilot's
//! S-curve), so its move starts sooner and differs in shape, which no
//! time shift removes ([`best_shift`]).

use super::Check;
use crate::math::Real;
use crate::world::World;

/// The measured flight, as copied from the reference-flights folder
/// (20 Hz of sim time).
pub const REFERENCE_CSV: &str =
    include_str!("../../../assets/reference-flights/ardupilot_copter_4.8_guided_speedup1.csv");

/// The citation the data's README asks for.
pub const CITATION: &str = "ArduCopter 4.8.0-dev SITL, upstream commit \
    64a9c7877bcfd358903a0dbbe6c67711fc0838e5, built-in `quad` model, `copter.parm` defaults, \
    measured on a 2-core x86-64 Linux machine";

/// The source cell of every row of the comparison.
pub const SRC: &str = "ArduCopter 4.8.0-dev SITL reference flight [F1]";

/// The position step, NED m.
pub const TARGET_NED_M: [Real; 3] = [20.0, 0.0, -10.0];
/// Takeoff altitude, m.
pub const TAKEOFF_ALT_M: Real = 10.0;
/// Limit on the RMS difference of the two trajectories over the move, m
/// (10 % of the 20 m step).
pub const MOVE_RMS_LIMIT_M: Real = 2.0;

/// The figures of one flight of the procedure.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ApFlight {
    /// Arm (and takeoff command) → 9.5 m, s.
    pub arm_to_9_5_s: Real,
    /// Takeoff command → settled at 10 m (|z + 10| < 0.3, |v_z| < 0.2), s.
    pub takeoff_settled_s: Real,
    /// Position command → within 5, 1, 0.5 and 0.2 m of the target, s.
    pub within_s: [Real; 4],
    /// Position command → settled (< 0.2 m, < 0.1 m/s), s.
    pub move_settled_s: Real,
    /// Overshoot past the target in x, m.
    pub overshoot_m: Real,
    /// Peak horizontal speed during the move, m/s.
    pub peak_speed_mps: Real,
    /// Peak |pitch| during the move, °.
    pub peak_pitch_deg: Real,
    /// Largest cross-track |y| during the move, m.
    pub max_cross_track_m: Real,
    /// Largest altitude error |z + 10| during the move, m.
    pub max_alt_err_m: Real,
    /// LAND → disarmed, s.
    pub land_to_disarm_s: Real,
    /// The move: (time from the position command s, NED m), until LAND.
    pub track: Vec<(Real, [Real; 3])>,
}

/// How a milestone is judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Limit {
    /// The ratio model / reference within `1 ± x`.
    Ratio(Real),
    /// The ratio within `1/x … x`.
    Factor(Real),
    /// The model's figure at most this, in the milestone's unit.
    AtMost(Real),
}

/// One milestone: name, unit, the published figure, the accessor and the
/// limit.
pub type Milestone = (
    &'static str,
    &'static str,
    Real,
    fn(&ApFlight) -> Real,
    Limit,
);

/// The milestones of the reference flight (its README's table, speedup 1).
pub const MILESTONES: &[Milestone] = &[
    (
        "arm → 9.5 m",
        "s",
        7.90,
        |f| f.arm_to_9_5_s,
        Limit::Ratio(0.25),
    ),
    (
        "takeoff command → settled at 10 m",
        "s",
        8.70,
        |f| f.takeoff_settled_s,
        Limit::Ratio(0.25),
    ),
    (
        "position command → within 5 m",
        "s",
        4.05,
        |f| f.within_s[0],
        Limit::Ratio(0.25),
    ),
    (
        "position command → within 1 m",
        "s",
        5.10,
        |f| f.within_s[1],
        Limit::Ratio(0.25),
    ),
    (
        "position command → within 0.5 m",
        "s",
        5.30,
        |f| f.within_s[2],
        Limit::Ratio(0.25),
    ),
    (
        "position command → within 0.2 m",
        "s",
        5.45,
        |f| f.within_s[3],
        Limit::Ratio(0.25),
    ),
    (
        "position command → settled (< 0.2 m, < 0.1 m/s)",
        "s",
        9.70,
        |f| f.move_settled_s,
        Limit::Ratio(0.25),
    ),
    (
        "overshoot in x",
        "m",
        0.404,
        |f| f.overshoot_m,
        Limit::Factor(2.0),
    ),
    (
        "peak speed",
        "m/s",
        6.60,
        |f| f.peak_speed_mps,
        Limit::Ratio(0.25),
    ),
    (
        "peak pitch",
        "°",
        25.8,
        |f| f.peak_pitch_deg,
        Limit::Ratio(0.25),
    ),
    (
        "max cross-track during the move",
        "m",
        0.033,
        |f| f.max_cross_track_m,
        Limit::AtMost(0.5),
    ),
    (
        "max altitude error during the move",
        "m",
        0.053,
        |f| f.max_alt_err_m,
        Limit::AtMost(0.5),
    ),
    (
        "LAND → disarmed",
        "s",
        22.6,
        |f| f.land_to_disarm_s,
        Limit::Ratio(0.25),
    ),
];

impl Limit {
    /// True when `got` against `want` is within the limit.
    pub fn pass(self, got: Real, want: Real) -> bool {
        let r = got / want;
        got.is_finite()
            && match self {
                Self::Ratio(x) => (r - 1.0).abs() <= x,
                Self::Factor(x) => r >= 1.0 / x && r <= x,
                Self::AtMost(x) => got <= x,
            }
    }

    /// The limit as text.
    pub fn text(self, unit: &str) -> String {
        match self {
            Self::Ratio(x) => format!("ratio 1 ± {}", super::num(x)),
            Self::Factor(x) => format!("ratio {} … {}", super::num(1.0 / x), super::num(x)),
            Self::AtMost(x) => format!("≤ {} {unit}", super::num(x)),
        }
    }
}

/// A row of the reference flight: (sim time s, phase, NED m, velocity NED
/// m/s, pitch °, armed).
type RefRow = (Real, String, [Real; 3], [Real; 3], Real, bool);

/// The reference flight parsed.
fn reference_rows() -> Vec<RefRow> {
    let mut lines = REFERENCE_CSV.lines();
    let head: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name);
    let c = [
        "sim_time_s",
        "x_n_m",
        "y_e_m",
        "z_d_m",
        "vx_mps",
        "vy_mps",
        "vz_mps",
        "pitch_deg",
    ]
    .map(col);
    let (phase, armed) = (col("phase"), col("armed"));
    lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |i: Option<usize>| -> Real {
                i.and_then(|i| f.get(i)?.parse().ok()).unwrap_or(Real::NAN)
            };
            Some((
                num(c[0]),
                (*f.get(phase?)?).to_string(),
                [num(c[1]), num(c[2]), num(c[3])],
                [num(c[4]), num(c[5]), num(c[6])],
                num(c[7]),
                f.get(armed?)? == &"1",
            ))
        })
        .collect()
}

/// The move of the reference flight: (time from the position command s,
/// NED m), from the position command to LAND.
pub fn reference_track() -> Vec<(Real, [Real; 3])> {
    let rows = reference_rows();
    let Some(t0) = rows.iter().find(|r| r.1 == "goto").map(|r| r.0) else {
        return Vec::new();
    };
    rows.iter()
        .filter(|r| r.1 == "goto")
        .map(|r| (r.0 - t0, r.2))
        .collect()
}

/// The ArduPilot-flavoured `quad` on a headless world, with the flavour's
/// default tuning ([`crate::scenario::ARDUPILOT_MULTIROTOR_TUNING`], which
/// every ArduPilot-flavoured multirotor gets: `run`, `batch`, spawns).
pub fn world() -> World {
    crate::scenario::Scenario::parse(
        std::path::Path::new("<validate ardupilot>"),
        "[[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n",
        &[],
    )
    .expect("built-in scenario")
    .build_world()
}

/// The ArduPilot-flavoured `quad` with the built-in `quad`'s own position
/// controller (tuned for PX4's x500), for comparison.
pub fn world_untuned() -> World {
    let mut w = world();
    let crate::params::VehicleParams::Multirotor(own) =
        crate::airframe::load("quad", std::path::Path::new(".")).expect("built-in quad")
    else {
        unreachable!("the built-in quad is a multirotor")
    };
    if let Some(m) = w.agents[0].multirotor_mut() {
        let mut p = (*m.params).clone();
        p.control = own.control;
        m.set_params(p)
            .expect("the quad's own gains are within the params' ranges");
    }
    w
}

/// The distance between two NED points, m.
fn dist(p: [Real; 3], q: [Real; 3]) -> Real {
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// Flies the procedure with the ArduPilot-flavoured `quad` and measures
/// it as the reference was measured.
pub fn fly() -> ApFlight {
    fly_world(world())
}

/// RMS of the 3-D difference between the model's move and the
/// reference's, position commands aligned, over the reference's move
/// (model positions interpolated at the reference's times), m.
pub fn move_rms_m(model: &[(Real, [Real; 3])], reference: &[(Real, [Real; 3])]) -> Real {
    let at = |t: Real| -> Option<[Real; 3]> {
        let i = model.partition_point(|s| s.0 < t);
        let (a, b) = (model.get(i.checked_sub(1)?)?, model.get(i)?);
        let k = ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
        Some([0, 1, 2].map(|j| a.1[j] + k * (b.1[j] - a.1[j])))
    };
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, p) in reference {
        match at(*t) {
            Some(q) => {
                sum += dist(p.to_owned(), q).powi(2);
                n += 1;
            }
            // The model's record ended: it stayed where it last was.
            None => {
                if let Some(last) = model.last() {
                    sum += dist(*p, last.1).powi(2);
                    n += 1;
                }
            }
        }
    }
    if n == 0 {
        Real::INFINITY
    } else {
        (sum / n as Real).sqrt()
    }
}

/// The time shift of the model's move, s, within ± 2 s, that best aligns
/// it with the reference's (positive: the model leads), and the RMS
/// difference at that shift, m.
pub fn best_shift(model: &[(Real, [Real; 3])], reference: &[(Real, [Real; 3])]) -> (Real, Real) {
    (-40..=40)
        .map(|k| {
            let s = Real::from(k) * 0.05;
            let shifted: Vec<_> = model.iter().map(|(t, p)| (t - s, *p)).collect();
            (s, move_rms_m(&shifted, reference))
        })
        .fold((0.0, Real::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
}

/// The comparison's checks: every milestone within its limit, and the
/// trajectory within [`MOVE_RMS_LIMIT_M`].
pub fn checks(f: &ApFlight) -> Vec<Check> {
    let mut out: Vec<Check> = MILESTONES
        .iter()
        .map(|(name, unit, want, get, limit)| {
            let got = get(f);
            Check {
                group: "ardupilot",
                name: format!("ArduPilot-flavoured quad: {name}"),
                reference: format!("{} {unit}", super::num(*want)),
                source: SRC.to_string(),
                measured: format!(
                    "{} {unit} (ratio {})",
                    super::num(got),
                    super::num(got / want)
                ),
                tolerance: limit.text(unit),
                value: got,
                pass: limit.pass(got, *want),
                consistency: false,
            }
        })
        .collect();
    let rms = move_rms_m(&f.track, &reference_track());
    out.push(Check::within(
        "ardupilot",
        "ArduPilot-flavoured quad: RMS position difference over the move (commands aligned)",
        "0 m (the same trajectory)",
        SRC,
        rms,
        0.0,
        MOVE_RMS_LIMIT_M,
        "m",
    ));
    out
}
mod procedure;
mod report;

pub use procedure::fly_world;
pub use report::markdown;
