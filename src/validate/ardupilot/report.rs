//! The report's section on the ArduPilot reference flight: the milestone
//! table, the RMS row and where the model differs.

use super::{
    ApFlight, CITATION, MILESTONES, MOVE_RMS_LIMIT_M, best_shift, move_rms_m, reference_track,
};
use crate::math::Real;

/// The side-by-side table: each milestone of the reference and of the
/// model, their ratio, the limit and the verdict.
pub fn markdown(f: &ApFlight, untuned: &ApFlight) -> String {
    let mut out = String::from("## ArduPilot reference flight\n\n");
    out.push_str(&format!(
        "The procedure of [F1](references.md#f1) ({CITATION}): GUIDED, arm, take off to 10 m, \
         settle and wait 2 s, one position setpoint to (20, 0, −10) m NED, settle and wait 5 s, \
         LAND until disarmed; flown again with the ArduPilot-flavoured `quad` on a headless World, \
         with the ArduPilot flavour's default tuning of its position controller (`scenario::ARDUPILOT_MULTIROTOR_TUNING`) \
         and, for comparison only, with the `quad`'s own gains.\n\n"
    ));
    out.push_str(
        "| milestone | ArduCopter SITL | model (ArduPilot tuning) | ratio | limit | result | model (own gains) |\n",
    );
    out.push_str("|---|---|---|---|---|---|---|\n");
    out.push_str(&milestone_rows(f, untuned));
    let reference = reference_track();
    out.push_str(&rms_row(f, untuned, &reference));
    out.push_str(&differences(f, &reference));
    out
}

/// One table row per milestone: the reference, the model under the
/// flavour's tuning (against the limit) and under the quad's own gains.
fn milestone_rows(f: &ApFlight, untuned: &ApFlight) -> String {
    let mut out = String::new();
    for (name, unit, want, get, limit) in MILESTONES {
        let got = get(f);
        let own = get(untuned);
        out.push_str(&format!(
            "| {name} | {} {unit} | {} {unit} | {} | {} | {} | {} {unit} ({}) |\n",
            crate::validate::num(*want),
            crate::validate::num(got),
            crate::validate::num(got / want),
            limit.text(unit),
            if limit.pass(got, *want) {
                "pass"
            } else {
                "**FAIL**"
            },
            crate::validate::num(own),
            if limit.pass(own, *want) {
                "within"
            } else {
                "outside"
            }
        ));
    }
    out
}

/// The row of the RMS position difference over the move, both flights
/// against `reference`.
fn rms_row(f: &ApFlight, untuned: &ApFlight, reference: &[(Real, [Real; 3])]) -> String {
    let mut out = String::new();
    let rms = move_rms_m(&f.track, reference);
    let own = move_rms_m(&untuned.track, reference);
    out.push_str(&format!(
        "| RMS position difference over the move (commands aligned) | — | {} m | — | ≤ {} m | {} | {} m |\n",
        crate::validate::num(rms),
        crate::validate::num(MOVE_RMS_LIMIT_M),
        if rms <= MOVE_RMS_LIMIT_M {
            "pass"
        } else {
            "**FAIL**"
        },
        crate::validate::num(own),
    ));
    out
}

/// The paragraph on where the model's move differs from `reference`.
fn differences(f: &ApFlight, reference: &[(Real, [Real; 3])]) -> String {
    let mut out = String::new();
    let (shift, at) = best_shift(&f.track, reference);
    let model_at = |t: Real| {
        f.track
            .iter()
            .find(|s| s.0 >= t)
            .or(f.track.last())
            .map_or(Real::NAN, |s| s.1[0])
    };
    let ref_at = |t: Real| {
        reference
            .iter()
            .find(|s| s.0 >= t)
            .map_or(Real::NAN, |s| s.1[0])
    };
    let (worst_t, worst) = reference
        .iter()
        .map(|(t, p)| (*t, model_at(*t) - p[0]))
        .fold(
            (0.0, 0.0),
            |a: (Real, Real), b| if b.1.abs() > a.1.abs() { b } else { a },
        );
    out.push_str(&format!(
        "\nWhere the model differs: ArduCopter starts the move on a jerk-limited S-curve, the \
         model at its acceleration limit at once, so 1.5 s after the command the model is {} m \
         further north; the largest difference is {} m (model − ArduCopter) at {} s. No time \
         shift within ± 2 s aligns them better than {} m RMS (at {} s). ArduCopter's 0.4 m \
         overshoot creeps back over about 8 s; the model's returns at once, so the settling \
         times agree only through the tuning.\n",
        crate::validate::num(model_at(1.5) - ref_at(1.5)),
        crate::validate::num(worst),
        crate::validate::num(worst_t),
        crate::validate::num(at),
        crate::validate::num(shift),
    ));
    out
}
