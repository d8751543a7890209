//! Verification and validation: every model and autopilot check against
//! its reference, as data.
//!
//! Each check is one function that runs the model (or a headless
//! [`World`](crate::world::World)) and returns [`Check`] rows: what was
//! measured, the reference with its source, the tolerance and the verdict.
//! `mavswarm validate --report` prints them as a Markdown table
//! ([`Report::markdown`]); the cargo tests (`tests/physics.rs`,
//! `tests/fixed_wing.rs`, `tests/ground.rs`, `tests/control.rs`,
//! `tests/validation.rs`) assert on the same rows, so the report and the
//! test suite cannot disagree.
//!
//! References are those of `references.md` (the project's reference
//! sheet): Beard & McLain's Aerosonde, ArduPilot's rover SITL, Fossen's
//! Otter, MIL-F-8785C Dryden turbulence and the ISA.
//!
//! ```
//! let rows = mavswarm::validate::multirotor::hover();
//! assert!(rows.iter().all(|c| c.pass), "{rows:?}");
//! ```

pub mod environment;
pub mod fixed_wing;
pub mod flight;
pub mod ground;
pub mod multirotor;

use crate::math::Real;

/// One validation check: a measured figure against its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// The model or autopilot the check belongs to ("multirotor", …).
    pub group: &'static str,
    /// What is checked.
    pub name: String,
    /// The reference value or law, with units.
    pub reference: String,
    /// Where the reference comes from.
    pub source: String,
    /// The measured figure, with units.
    pub measured: String,
    /// The tolerance the verdict uses.
    pub tolerance: String,
    /// The measured figure, as a number (for tests and plots).
    pub value: Real,
    /// True when the measured figure is within tolerance.
    pub pass: bool,
}

/// Formats a figure with four significant digits (scientific notation
/// for very small or large magnitudes).
pub fn num(x: Real) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".to_string()
    } else if !x.is_finite() {
        format!("{x}")
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

impl Check {
    /// Relative check: `|got − want| ≤ tol·|want|`.
    pub fn rel(
        group: &'static str,
        name: &str,
        source: &str,
        got: Real,
        want: Real,
        tol: Real,
        unit: &str,
    ) -> Self {
        let err = ((got - want) / want).abs();
        Self {
            group,
            name: name.to_string(),
            reference: format!("{} {unit}", num(want)).trim_end().to_string(),
            source: source.to_string(),
            measured: format!("{} {unit} ({} %)", num(got), num(err * 100.0)).replace("  ", " "),
            tolerance: format!("± {} %", num(tol * 100.0)),
            value: got,
            pass: err <= tol,
        }
    }

    /// Absolute check: `|got − want| ≤ tol`.
    pub fn abs(
        group: &'static str,
        name: &str,
        source: &str,
        got: Real,
        want: Real,
        tol: Real,
        unit: &str,
    ) -> Self {
        Self {
            group,
            name: name.to_string(),
            reference: format!("{} {unit}", num(want)).trim_end().to_string(),
            source: source.to_string(),
            measured: format!("{} {unit}", num(got)).trim_end().to_string(),
            tolerance: format!("± {} {unit}", num(tol)).trim_end().to_string(),
            value: got,
            pass: (got - want).abs() <= tol,
        }
    }

    /// Bound check: `lo ≤ got ≤ hi` against a reference given as text
    /// (`reference`, e.g. "≈ 16 (4th order)").
    #[allow(clippy::too_many_arguments)]
    pub fn within(
        group: &'static str,
        name: &str,
        reference: &str,
        source: &str,
        got: Real,
        lo: Real,
        hi: Real,
        unit: &str,
    ) -> Self {
        let tolerance = if lo == Real::NEG_INFINITY {
            format!("≤ {} {unit}", num(hi))
        } else if hi == Real::INFINITY {
            format!("≥ {} {unit}", num(lo))
        } else {
            format!("{} … {} {unit}", num(lo), num(hi))
        };
        Self {
            group,
            name: name.to_string(),
            reference: reference.to_string(),
            source: source.to_string(),
            measured: format!("{} {unit}", num(got)).trim_end().to_string(),
            tolerance: tolerance.trim_end().to_string(),
            value: got,
            pass: got.is_finite() && got >= lo && got <= hi,
        }
    }
}

/// All checks and the flight comparison.
#[derive(Debug, Clone)]
pub struct Report {
    /// Model and autopilot checks, in report order.
    pub checks: Vec<Check>,
    /// The side-by-side flight comparison (arm, take off, step, land).
    pub flights: Vec<flight::FlightMetrics>,
}

/// Every model check, in report order (the flight comparison's checks
/// included, last).
pub fn all_checks(flights: &[flight::FlightMetrics]) -> Vec<Check> {
    let mut c = Vec::new();
    c.extend(multirotor::hover());
    c.extend(multirotor::free_fall());
    c.extend(multirotor::torque_free());
    c.extend(multirotor::rk4_order());
    c.extend(multirotor::step_response());
    c.extend(fixed_wing::trim());
    c.extend(fixed_wing::modes());
    c.extend(fixed_wing::open_loop_trim_hold());
    c.extend(ground::rover_top_speed_and_acceleration());
    c.extend(ground::rover_speed_step());
    c.extend(ground::turning());
    c.extend(ground::boat_surge());
    c.extend(ground::boat_current_drift());
    c.extend(environment::isa());
    c.extend(environment::dryden_scales());
    c.extend(environment::dryden_statistics());
    c.extend(flight::checks(flights));
    c
}

impl Report {
    /// Runs every check (a few seconds in a release build).
    pub fn run() -> Self {
        let flights = flight::compare();
        let checks = all_checks(&flights);
        Self { checks, flights }
    }

    /// Checks that failed.
    pub fn failures(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| !c.pass)
    }

    /// (passed, failed) counts.
    pub fn counts(&self) -> (usize, usize) {
        let failed = self.failures().count();
        (self.checks.len() - failed, failed)
    }

    /// The report as Markdown: the check table, then the flight table.
    pub fn markdown(&self) -> String {
        let cell = |s: &str| s.replace('|', "\\|");
        let (pass, fail) = self.counts();
        let mut out = String::from("## Model and autopilot checks\n\n");
        out.push_str(&format!(
            "{pass} passed, {fail} failed (`mavswarm validate --report`).\n\n"
        ));
        out.push_str("| model | check | reference | source | measured | tolerance | result |\n");
        out.push_str("| --- | --- | --- | --- | --- | --- | --- |\n");
        for c in &self.checks {
            out.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                c.group,
                cell(&c.name),
                cell(&c.reference),
                cell(&c.source),
                cell(&c.measured),
                cell(&c.tolerance),
                if c.pass { "pass" } else { "**FAIL**" }
            ));
        }
        out.push('\n');
        out.push_str(&flight::markdown(&self.flights));
        out
    }
}
