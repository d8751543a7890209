//! Fixed-wing checks against the Aerosonde (Beard & McLain, references.md
//! C1): trim α and δe, the trim thrust, the five linear modes and the
//! open-loop hold of the trim.

use super::Check;
use crate::math::{Real, Vector3};
use crate::model::fixed_wing::{FixedWingInput, FixedWingModel, FixedWingState, Surfaces};
use crate::params::VehicleParams;

const G: &str = "fixed wing";
const SRC: &str = "Beard & McLain Aerosonde, mavsim chap5_check.py [C1]";

/// The built-in plane's model (the Aerosonde).
pub fn model() -> FixedWingModel {
    match crate::airframe::load("plane", std::path::Path::new(".")).expect("built-in plane") {
        VehicleParams::FixedWing(p) => p.model(),
        other => panic!("not a plane: {}", other.name()),
    }
}

/// Trim at 25 m/s, straight and level: α and δe within 5 % of the
/// reference, the thrust balance (≈ 10.33 N, the throttle itself is not a
/// hard target: entry C1) and the trim residual.
pub fn trim() -> Vec<Check> {
    let m = model();
    let t = m.trim(25.0).expect("trim at 25 m/s");
    let (_, thrust, _) = m.propeller(25.0, t.surfaces.throttle);
    vec![
        Check::rel(
            G,
            "trim α at 25 m/s",
            SRC,
            t.alpha_rad,
            0.050011,
            0.05,
            "rad",
        ),
        Check::rel(
            G,
            "trim δe at 25 m/s",
            SRC,
            t.surfaces.elevator_rad,
            -0.124778,
            0.05,
            "rad",
        ),
        Check::abs(
            G,
            "trim thrust at 25 m/s",
            "10.33 N trim solved with the public parameters [C1]",
            thrust,
            10.33,
            0.3,
            "N",
        ),
        Check::within(
            G,
            "trim residual (force and moment balance)",
            "0",
            "trim definition",
            t.residual,
            Real::NEG_INFINITY,
            1e-9,
            "",
        ),
    ]
}

/// The eigenvalue of `eig` nearest to `want` (re, im).
fn nearest(eig: &[(Real, Real)], want: (Real, Real)) -> (Real, Real) {
    *eig.iter()
        .min_by(|a, b| {
            let da = (a.0 - want.0).hypot(a.1 - want.1);
            let db = (b.0 - want.0).hypot(b.1 - want.1);
            da.total_cmp(&db)
        })
        .expect("eigenvalues")
}

fn eigs(a: &nalgebra::SMatrix<Real, 5, 5>) -> Vec<(Real, Real)> {
    a.complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect()
}

fn fmt_eig(e: (Real, Real)) -> String {
    if e.1 == 0.0 {
        super::num(e.0)
    } else {
        format!("{} ± {}j", super::num(e.0), super::num(e.1))
    }
}

/// The five modes of the linearisation at the 25 m/s trim: each
/// eigenvalue within 10 % (distance over magnitude) of the reference, and
/// the real and imaginary parts each within 10 % too, except the phugoid's
/// real part (its damping comes from the thrust's speed derivative; the
/// reference was linearised at the course's propeller operating point,
/// not at the public-parameter trim, entry C1).
pub fn modes() -> Vec<Check> {
    let m = model();
    let t = m.trim(25.0).expect("trim");
    let (lon, lat) = m.linearise(&t);
    let (el, ea) = (eigs(&lon), eigs(&lat));
    let mut out = Vec::new();
    for (name, set, want) in [
        ("short period", &el, (-4.879, 9.870)),
        ("phugoid", &el, (-0.104, 0.489)),
        ("roll subsidence", &ea, (-22.44, 0.0)),
        ("Dutch roll", &ea, (-1.141, 4.655)),
        ("spiral", &ea, (0.0894, 0.0)),
    ] {
        let got = nearest(set, (want.0, want.1));
        let got = (got.0, got.1.abs());
        let err = (got.0 - want.0).hypot(got.1 - want.1) / want.0.hypot(want.1);
        let re_ok = name == "phugoid" || ((got.0 - want.0) / want.0).abs() < 0.10;
        let im_ok = want.1 == 0.0 || ((got.1 - want.1) / want.1).abs() < 0.10;
        out.push(Check {
            group: G,
            name: format!("{name} eigenvalue"),
            reference: format!("{} 1/s", fmt_eig(want)),
            source: SRC.to_string(),
            measured: format!("{} 1/s ({} %)", fmt_eig(got), super::num(err * 100.0)),
            tolerance: if name == "phugoid" {
                "± 10 % (|Δλ|/|λ| and imaginary part)".to_string()
            } else {
                "± 10 % (|Δλ|/|λ|, real and imaginary parts)".to_string()
            },
            value: err,
            pass: err < 0.10 && re_ok && im_ok,
            consistency: false,
        });
    }
    out
}

/// Steps the bare airframe with the actuators commanded to `cmd`.
pub fn open_loop(
    m: &FixedWingModel,
    s: &mut FixedWingState,
    cmd: Surfaces,
    seconds: Real,
    dt: Real,
) {
    let input = FixedWingInput {
        cmd,
        ..FixedWingInput::default()
    };
    for _ in 0..(seconds / dt).round() as usize {
        m.step(s, &input, dt, 1.0e6);
    }
}

/// Open loop from the trim for 60 s at 250 Hz: altitude within 2 m and
/// airspeed within 0.5 m/s (the trim is an equilibrium; the spiral mode
/// is unstable but slow).
pub fn open_loop_trim_hold() -> Vec<Check> {
    let m = model();
    let t = m.trim(25.0).expect("trim");
    let mut s = t.state(Vector3::new(0.0, 0.0, -100.0), 0.3);
    open_loop(&m, &mut s, t.surfaces, 60.0, 1.0 / 250.0);
    let dz = -(s.body.pos_ned_m.z + 100.0);
    let va = m.air_data(&s.body, &Vector3::zeros()).airspeed_mps;
    vec![
        Check::abs(
            G,
            "open loop at trim, 60 s: altitude change",
            "equilibrium of the trim",
            dz,
            0.0,
            2.0,
            "m",
        ),
        Check::abs(
            G,
            "open loop at trim, 60 s: airspeed",
            "equilibrium of the trim",
            va,
            25.0,
            0.5,
            "m/s",
        ),
    ]
}
