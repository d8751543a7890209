//! Verification and validation: every model and autopilot check against
//! its reference, as data.
//!
//! Each check is one function that runs the model (or a headless
//! [`World`](crate::world::World)) and returns [`Check`] rows: what was
//! measured, the reference with its source, the tolerance and the verdict.
//! `mavswarm validate --report` prints them as a Markdown table
//! ([`Report::markdown`]); the cargo tests (`tests/flight/physics.rs`,
//! `tests/flight/fixed_wing/`, `tests/flight/ground.rs`, `tests/protocol/control.rs`,
//! `tests/flight/validation.rs`) assert on the same rows, so the report and the
//! test suite cannot disagree.
//!
//! Every row that validates cites its source by the ID of its entry in
//! `docs/references.md` (`[C1]`, `[F1]`, …: Beard & McLain's Aerosonde,
//! ArduPilot's rover SITL and Fossen's Otter, MIL-F-8785C Dryden
//! turbulence and the ISA, a flight measured on ArduCopter SITL). Rows
//! that check the model against itself (its own equations, a parameter
//! read back, a symmetry, the project's limits) are consistency checks,
//! listed apart ([`Check::consistency`]). The report fails when a
//! validation row cites nothing or an ID that `docs/references.md` lacks
//! ([`reference_problems`]).
//!
//! ```
//! let rows = mavswarm::validate::multirotor::hover();
//! assert!(rows.iter().all(|c| c.pass), "{rows:?}");
//! ```

pub mod ardupilot;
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
    /// True for a consistency check: the model against itself (its own
    /// equations, a parameter read back, a symmetry, a project limit), not
    /// against an outside source.
    pub consistency: bool,
}

/// `docs/references.md`, the sources every validation row cites.
pub const REFERENCES_MD: &str = include_str!("../../docs/references.md");

/// The IDs `text` cites: `[C1]`, `[F1]`, … (an upper-case letter, then
/// letters, digits or `-`, in square brackets).
pub fn cited_ids(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find('[') {
        rest = &rest[i + 1..];
        let Some(j) = rest.find(']') else { break };
        let id = &rest[..j];
        let ok = id.chars().next().is_some_and(|c| c.is_ascii_uppercase())
            && id
                .chars()
                .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '-');
        if ok {
            out.push(id);
        }
        rest = &rest[j..];
    }
    out
}

/// The entry IDs of a references file: each entry opens with an anchor
/// `<a id="c1"></a>` and a heading `### C1. …`; the IDs are the headings'.
pub fn reference_ids(references_md: &str) -> Vec<String> {
    references_md
        .lines()
        .filter_map(|l| l.strip_prefix("### "))
        .filter_map(|h| h.split_once('.').map(|(id, _)| id.trim().to_string()))
        .filter(|id| !cited_ids(&format!("[{id}]")).is_empty())
        .collect()
}

/// What is wrong with the citations of `checks` against `references_md`:
/// a validation row that cites nothing, a row that cites an ID the file
/// lacks, an entry without its anchor. Empty when every reference can be
/// followed.
pub fn reference_problems(checks: &[Check], references_md: &str) -> Vec<String> {
    let ids = reference_ids(references_md);
    let mut out = Vec::new();
    for id in &ids {
        let anchor = format!("<a id=\"{}\"></a>", id.to_lowercase());
        if !references_md.contains(&anchor) {
            out.push(format!(
                "docs/references.md: entry {id} has no anchor {anchor}"
            ));
        }
    }
    for c in checks {
        let cited = cited_ids(&c.source);
        if cited.is_empty() && !c.consistency {
            out.push(format!(
                "{}: {}: a validation row that cites no entry of docs/references.md",
                c.group, c.name
            ));
        }
        for id in cited {
            if !ids.iter().any(|i| i == id) {
                out.push(format!(
                    "{}: {}: cites [{id}], which docs/references.md lacks",
                    c.group, c.name
                ));
            }
        }
    }
    out
}

/// `source` with each cited ID a link to its entry (`[C1](references.md#c1)`),
/// for a report kept in `docs/`.
pub fn link_citations(source: &str) -> String {
    let mut out = source.to_string();
    let mut seen: Vec<&str> = cited_ids(source);
    seen.dedup();
    for id in seen {
        out = out.replace(
            &format!("[{id}]"),
            &format!("[{id}](references.md#{})", id.to_lowercase()),
        );
    }
    out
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
            consistency: false,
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
            consistency: false,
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
            consistency: false,
        }
    }

    /// The same row as a consistency check (the model against itself).
    #[must_use]
    pub fn consistency(mut self) -> Self {
        self.consistency = true;
        self
    }
}

/// Every row of `rows` as a consistency check.
fn consistent(rows: Vec<Check>) -> Vec<Check> {
    rows.into_iter().map(Check::consistency).collect()
}

/// The rows of `rows` for which `pred` holds as consistency checks.
fn consistent_if(rows: Vec<Check>, pred: impl Fn(&Check) -> bool) -> Vec<Check> {
    rows.into_iter()
        .map(|c| if pred(&c) { c.consistency() } else { c })
        .collect()
}

/// All checks and the flight comparison.
#[derive(Debug, Clone)]
pub struct Report {
    /// Model and autopilot checks, in report order.
    pub checks: Vec<Check>,
    /// The side-by-side flight comparison (arm, take off, step, land).
    pub flights: Vec<flight::FlightMetrics>,
    /// The ArduPilot-flavoured quad flown by the procedure of the
    /// ArduCopter SITL reference flight.
    pub ardupilot: ardupilot::ApFlight,
    /// The same flight with the `quad`'s own gains (shown, not judged).
    pub ardupilot_untuned: ardupilot::ApFlight,
    /// What is wrong with the citations ([`reference_problems`]); each is
    /// also a failed row of `checks`.
    pub reference_problems: Vec<String>,
}

/// Every model check, in report order (the flight comparisons' checks
/// included, last), each marked validation or consistency: Newton's and
/// Euler's laws, free fall, RK4's order, the trim residual and hold, the
/// project's step and flight limits, a rover's parameters read back, the
/// boat's symmetry and damping equilibrium and its drift with the current
/// are the model against itself.
pub fn all_checks(flights: &[flight::FlightMetrics], ap: &ardupilot::ApFlight) -> Vec<Check> {
    let mut c = Vec::new();
    c.extend(consistent(multirotor::hover()));
    c.extend(consistent(multirotor::free_fall()));
    c.extend(consistent(multirotor::torque_free()));
    c.extend(consistent(multirotor::rk4_order()));
    c.extend(consistent(multirotor::step_response()));
    c.extend(consistent_if(fixed_wing::trim(), |c| {
        c.name.contains("residual")
    }));
    c.extend(fixed_wing::modes());
    c.extend(consistent(fixed_wing::open_loop_trim_hold()));
    c.extend(consistent(ground::rover_top_speed_and_acceleration()));
    c.extend(consistent(ground::rover_speed_step()));
    c.extend(consistent(ground::turning()));
    c.extend(consistent_if(ground::boat_surge(), |c| {
        !c.name.contains("U_max")
    }));
    c.extend(consistent(ground::boat_current_drift()));
    c.extend(environment::isa());
    c.extend(environment::dryden_scales());
    c.extend(environment::dryden_statistics());
    c.extend(consistent(flight::checks(flights)));
    c.extend(ardupilot::checks(ap));
    c
}

impl Report {
    /// Runs every check (a few seconds in a release build).
    pub fn run() -> Self {
        let flights = flight::compare();
        let ardupilot = ardupilot::fly();
        let checks = all_checks(&flights, &ardupilot);
        let mut r = Self::from_checks(checks, flights, ardupilot, REFERENCES_MD);
        r.ardupilot_untuned = ardupilot::fly_world(ardupilot::world_untuned());
        r
    }

    /// A report of `checks` whose citations are checked against
    /// `references_md`: each problem becomes a failed row (group
    /// `references`), so the report, and `validate --report`, fail.
    pub fn from_checks(
        mut checks: Vec<Check>,
        flights: Vec<flight::FlightMetrics>,
        ardupilot: ardupilot::ApFlight,
        references_md: &str,
    ) -> Self {
        let reference_problems = reference_problems(&checks, references_md);
        for p in &reference_problems {
            checks.push(Check {
                group: "references",
                name: p.clone(),
                reference: "an entry of docs/references.md".into(),
                source: "docs/references.md".into(),
                measured: "missing".into(),
                tolerance: "every citation resolves".into(),
                value: Real::NAN,
                pass: false,
                consistency: false,
            });
        }
        Self {
            checks,
            flights,
            ardupilot,
            ardupilot_untuned: ardupilot::ApFlight::default(),
            reference_problems,
        }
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

    /// (validation rows, consistency rows).
    pub fn kinds(&self) -> (usize, usize) {
        let consistency = self.checks.iter().filter(|c| c.consistency).count();
        (self.checks.len() - consistency, consistency)
    }

    /// The report as Markdown: the validation table (each source linked
    /// to its entry of `references.md`), the consistency table, then the
    /// flight tables.
    pub fn markdown(&self) -> String {
        let cell = |s: &str| s.replace('|', "\\|");
        let (pass, fail) = self.counts();
        let (validation, consistency) = self.kinds();
        let mut out = String::from("## Model and autopilot checks\n\n");
        out.push_str(&format!(
            "{pass} passed, {fail} failed (`mavswarm validate --report`): {validation} validation \
             rows against a cited source, {consistency} consistency rows.\n\n"
        ));
        let table = |out: &mut String, consistency: bool| {
            out.push_str(
                "| model | check | reference | source | measured | tolerance | result |\n",
            );
            out.push_str("| --- | --- | --- | --- | --- | --- | --- |\n");
            for c in self.checks.iter().filter(|c| c.consistency == consistency) {
                out.push_str(&format!(
                    "| {} | {} | {} | {} | {} | {} | {} |\n",
                    c.group,
                    cell(&c.name),
                    cell(&c.reference),
                    cell(&link_citations(&c.source)),
                    cell(&c.measured),
                    cell(&c.tolerance),
                    if c.pass { "pass" } else { "**FAIL**" }
                ));
            }
        };
        out.push_str("### Validation: the model against a cited source\n\n");
        out.push_str(
            "Each source links to its entry in [references.md](references.md): the \
             publication or measurement, and the figures used.\n\n",
        );
        table(&mut out, false);
        out.push_str("\n### Consistency: the model against itself\n\n");
        out.push_str(
            "Its own equations (Newton, Euler, RK4's order, the trim), a parameter read \
             back, a symmetry, the project's own limits. These catch bugs; they are not \
             evidence that the model matches a real vehicle.\n\n",
        );
        table(&mut out, true);
        out.push('\n');
        out.push_str(&ardupilot::markdown(
            &self.ardupilot,
            &self.ardupilot_untuned,
        ));
        out.push('\n');
        out.push_str(&flight::markdown(&self.flights));
        out
    }
}
