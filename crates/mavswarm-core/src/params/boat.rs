//! The boat params file (`params/boat.toml`): Fossen's 3-DOF form.

use serde::Deserialize;

use crate::control::ground::GroundGains;
use crate::math::{Matrix3, Real, Vector3};
use crate::model::surface::BoatModel;
use crate::params::check::{self, Checker, ParamError, Rule, join};
use crate::params::common::kind_params;
use crate::params::ground::check_gains;
use crate::params::ranges;

/// Largest ratio of largest to smallest eigenvalue of the mass matrix.
pub const MASS_CONDITION_MAX: Real = 1e6;
/// Largest damping per unit of the matching mass-matrix diagonal (linear:
/// 1/s; quadratic: 1/m or 1/rad).
pub const DAMPING_PER_MASS_MAX: Real = 100.0;
/// Largest surge acceleration the thrusters can give the hull from rest
/// (both at full thrust, forward or reverse, over M11), m/s² (the Otter:
/// 2.8 forward, 1.6 reverse).
pub const SURGE_ACCEL_MAX_MPS2: Real = 20.0;
/// Largest yaw acceleration the thrusters can give the hull from rest
/// (full forward on one side, full reverse on the other, over M33),
/// rad/s² (the Otter: 1.8).
pub const YAW_ACCEL_MAX_RADPS2: Real = 20.0;
/// Smallest damping time constant, in physics steps (see
/// [`ranges::PHYSICS_DT_REF_S`]): M_kk / D_k for the linear damping and
/// M_kk / (2 D_kk U) at the top speed U for the quadratic (the Otter:
/// 250, 20 and 30 steps).
pub const DAMPING_TIME_CONSTANT_MIN_STEPS: Real = ranges::TIME_CONSTANT_MIN_STEPS;
/// Largest product of a speed or yaw-rate P gain and the loop's lag (the
/// thruster time constant plus one controller period); the I gain at
/// most P / lag (the Routh bound of a PI loop on an integrator behind a
/// lag). The Otter: 0.12 surge, 0.48 yaw rate.
pub const LOOP_GAIN_LAG_MAX: Real = 2.0;

kind_params! {
    /// A surface vessel.
    pub struct BoatParams, file "file::BoatParams",
        battery "crate::params::battery::default_boat" "crate::params::battery::de_boat",
    {
        /// Hull: mass matrix and damping.
        pub hull: Hull,
        /// The two thrusters.
        pub thrusters: Thrusters,
        /// Autopilot gains and limits.
        #[serde(default)]
        pub control: GroundGains,
    }
}

/// Hull figures in the 3-DOF (surge, sway, yaw) form.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Hull {
    /// Mass matrix M = M_RB + M_A over (u, v, r), rows.
    pub mass_matrix: [[Real; 3]; 3],
    /// Linear damping (X_u, Y_v, N_r), positive, N·s/m, N·s/m, N·m·s.
    pub damping_linear: [Real; 3],
    /// Quadratic damping (X_uu, Y_vv, N_rr), positive.
    pub damping_quadratic: [Real; 3],
    /// Deck height above the waterline, m.
    pub deck_height_m: Real,
    /// Deck radius, m.
    pub deck_radius_m: Real,
}

/// Two propellers, port and starboard.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Thrusters {
    /// Lateral offset of each propeller from the centre line, m.
    pub arm_m: Real,
    /// Thrust coefficient forward, N/(rad/s)².
    pub k_pos_n_per_radps2: Real,
    /// Thrust coefficient reverse, N/(rad/s)².
    pub k_neg_n_per_radps2: Real,
    /// Highest propeller speed, rad/s.
    pub speed_max_radps: Real,
    /// Lowest (reverse) propeller speed, rad/s (negative).
    pub speed_min_radps: Real,
    /// Propeller time constant, s.
    pub tau_s: Real,
}

/// The smallest damping time constant, s.
const TAU_MIN_S: Real = DAMPING_TIME_CONSTANT_MIN_STEPS * ranges::PHYSICS_DT_REF_S;

/// The per-key checks, before the range tables: hull and thrusters, in
/// the order their failures are reported (the `[control]` gains follow,
/// [`crate::params::ground::GAIN_RULES`]). Their keys are also in
/// [`ranges::BOAT`], checked after these; the range check words its
/// refusal differently (the range and unit), so these stay.
pub const KEY_RULES: &[Rule<BoatParams>] = &[
    Rule::fails_if(
        "hull",
        "mass_matrix",
        "expected a finite symmetric 3×3 matrix",
        |p| {
            let m = p.mass();
            !m.iter().all(|x| x.is_finite()) || (m - m.transpose()).abs().max() > 1e-9
        },
    ),
    Rule::fails_if(
        "hull",
        "mass_matrix",
        "expected surge decoupled from sway and yaw (M12 = M13 = 0) in the 3-DOF form",
        |p| p.hull.mass_matrix[0][1] != 0.0 || p.hull.mass_matrix[0][2] != 0.0,
    ),
    Rule::fails_if(
        "hull",
        "mass_matrix",
        "expected a positive-definite matrix",
        |p| p.mass().symmetric_eigenvalues().iter().any(|&e| e <= 0.0),
    ),
    // A hull's sway mass (rigid body plus the large sway added mass)
    // exceeds its surge mass; the reverse makes the Munk moment
    // (M22 − M11) u v a strong destabilising yaw moment.
    Rule::check("hull", "mass_matrix", "surge mass at most sway mass", |p| {
        let m = p.hull.mass_matrix;
        if m[0][0] > m[1][1] {
            return Err(format!(
                "expected mass_matrix[0][0] (surge, {}) at most mass_matrix[1][1] (sway, {}): sway added mass exceeds surge added mass",
                ranges::number(m[0][0]),
                ranges::number(m[1][1])
            ));
        }
        Ok(())
    }),
    // Before `model()` inverts it.
    Rule::check(
        "hull",
        "mass_matrix",
        "principal values of at least 0.01, condition at most MASS_CONDITION_MAX",
        |p| ranges::check_spd(&p.mass(), 1e-2, MASS_CONDITION_MAX),
    ),
    Rule::positive("hull", "damping_linear[0]", |p| p.hull.damping_linear[0]),
    Rule::non_negative("hull", "damping_quadratic[0]", |p| {
        p.hull.damping_quadratic[0]
    }),
    Rule::positive("hull", "damping_linear[1]", |p| p.hull.damping_linear[1]),
    Rule::non_negative("hull", "damping_quadratic[1]", |p| {
        p.hull.damping_quadratic[1]
    }),
    Rule::positive("hull", "damping_linear[2]", |p| p.hull.damping_linear[2]),
    Rule::non_negative("hull", "damping_quadratic[2]", |p| {
        p.hull.damping_quadratic[2]
    }),
    Rule::non_negative("hull", "deck_height_m", |p| p.hull.deck_height_m),
    Rule::positive("hull", "deck_radius_m", |p| p.hull.deck_radius_m),
    Rule::positive("thrusters", "arm_m", |p| p.thrusters.arm_m),
    Rule::positive("thrusters", "k_pos_n_per_radps2", |p| {
        p.thrusters.k_pos_n_per_radps2
    }),
    Rule::positive("thrusters", "k_neg_n_per_radps2", |p| {
        p.thrusters.k_neg_n_per_radps2
    }),
    Rule::positive("thrusters", "speed_max_radps", |p| {
        p.thrusters.speed_max_radps
    }),
    Rule::positive("thrusters", "tau_s", |p| p.thrusters.tau_s),
    Rule::fails_if(
        "thrusters",
        "speed_min_radps",
        "expected a number ≤ 0 (reverse)",
        |p| !(p.thrusters.speed_min_radps.is_finite() && p.thrusters.speed_min_radps <= 0.0),
    ),
];

/// The checks across keys, after the range tables (every key is then in
/// its range), in the order their failures are reported.
pub const COMBINATION_RULES: &[Rule<BoatParams>] = &[
    Rule::check(
        "hull",
        "damping_linear[0]",
        "damping / mass at most DAMPING_PER_MASS_MAX",
        |p| p.damping_per_mass(0, false),
    ),
    Rule::check(
        "hull",
        "damping_quadratic[0]",
        "damping / mass at most DAMPING_PER_MASS_MAX",
        |p| p.damping_per_mass(0, true),
    ),
    Rule::check(
        "hull",
        "damping_linear[1]",
        "damping / mass at most DAMPING_PER_MASS_MAX",
        |p| p.damping_per_mass(1, false),
    ),
    Rule::check(
        "hull",
        "damping_quadratic[1]",
        "damping / mass at most DAMPING_PER_MASS_MAX",
        |p| p.damping_per_mass(1, true),
    ),
    Rule::check(
        "hull",
        "damping_linear[2]",
        "damping / mass at most DAMPING_PER_MASS_MAX",
        |p| p.damping_per_mass(2, false),
    ),
    Rule::check(
        "hull",
        "damping_quadratic[2]",
        "damping / mass at most DAMPING_PER_MASS_MAX",
        |p| p.damping_per_mass(2, true),
    ),
    Rule::fails_if(
        "thrusters",
        "speed_max_radps",
        "the thrust limits are not finite",
        |p| {
            let (t_max, t_min) = p.thrust_limits();
            !(t_max.is_finite() && t_min.is_finite())
        },
    ),
    // Thruster authority against the hull's inertia.
    Rule::check(
        "thrusters",
        "k_pos_n_per_radps2",
        "surge acceleration at most SURGE_ACCEL_MAX_MPS2",
        |p| p.surge_authority(true),
    ),
    Rule::check(
        "thrusters",
        "k_neg_n_per_radps2",
        "surge acceleration at most SURGE_ACCEL_MAX_MPS2",
        |p| p.surge_authority(false),
    ),
    Rule::check(
        "thrusters",
        "arm_m",
        "yaw acceleration at most YAW_ACCEL_MAX_RADPS2",
        |p| {
            let (t_max, t_min) = p.thrust_limits();
            let yaw_accel = (t_max + t_min) * p.thrusters.arm_m / p.mass()[(2, 2)];
            if yaw_accel > YAW_ACCEL_MAX_RADPS2 {
                return Err(format!(
                    "the thrusters give a yaw acceleration of {} rad/s² over mass_matrix[2][2], expected at most {YAW_ACCEL_MAX_RADPS2} rad/s²",
                    ranges::number(yaw_accel)
                ));
            }
            Ok(())
        },
    ),
    // Damping time constants at the speeds the thrusters reach.
    Rule::check(
        "hull",
        "damping_linear[0]",
        "time constant at least TAU_MIN_S",
        |p| p.linear_time_constant(0),
    ),
    Rule::check(
        "hull",
        "damping_quadratic[0]",
        "time constant at the top speed at least TAU_MIN_S",
        |p| p.quadratic_time_constant(0),
    ),
    Rule::check(
        "hull",
        "damping_linear[1]",
        "time constant at least TAU_MIN_S",
        |p| p.linear_time_constant(1),
    ),
    Rule::check(
        "hull",
        "damping_quadratic[1]",
        "time constant at the top speed at least TAU_MIN_S",
        |p| p.quadratic_time_constant(1),
    ),
    Rule::check(
        "hull",
        "damping_linear[2]",
        "time constant at least TAU_MIN_S",
        |p| p.linear_time_constant(2),
    ),
    Rule::check(
        "hull",
        "damping_quadratic[2]",
        "time constant at the top speed at least TAU_MIN_S",
        |p| p.quadratic_time_constant(2),
    ),
    Rule::fails_if(
        "hull",
        "mass_matrix",
        "expected an invertible matrix",
        |p| p.mass().try_inverse().is_none(),
    ),
    Rule::check(
        "hull",
        "mass_matrix",
        "coupled time constant at least TAU_MIN_S",
        |p| p.coupled_time_constant(),
    ),
    // The control loops act through the thrusters' lag.
    Rule::check(
        "control",
        "speed_p",
        "gain × lag at most LOOP_GAIN_LAG_MAX",
        |p| p.loop_p(p.control.speed_p),
    ),
    Rule::check("control", "speed_i", "at most speed_p / lag", |p| {
        p.loop_i("speed_p", p.control.speed_p, p.control.speed_i)
    }),
    Rule::check(
        "control",
        "yaw_rate_p",
        "gain × lag at most LOOP_GAIN_LAG_MAX",
        |p| p.loop_p(p.control.yaw_rate_p),
    ),
    Rule::check("control", "yaw_rate_i", "at most yaw_rate_p / lag", |p| {
        p.loop_i("yaw_rate_p", p.control.yaw_rate_p, p.control.yaw_rate_i)
    }),
    Rule::check("control", "heading_p", "at most yaw_rate_p", |p| {
        nested(p.control.heading_p, p.control.yaw_rate_p, "yaw_rate_p")
    }),
    Rule::check("control", "station_p", "at most speed_p", |p| {
        nested(p.control.station_p, p.control.speed_p, "speed_p")
    }),
];

/// [`ranges::check_nested_loops`]'s message for one pair of loops
/// (`inner_key` in `[control]`).
fn nested(outer: Real, inner: Real, inner_key: &str) -> Result<(), String> {
    ranges::check_nested_loops(&Checker::new(""), &[(outer, inner, "", inner_key)])
        .map_err(|e| e.message)
}

impl BoatParams {
    /// The mass matrix.
    pub fn mass(&self) -> Matrix3 {
        let m = self.hull.mass_matrix;
        Matrix3::new(
            m[0][0], m[0][1], m[0][2], //
            m[1][0], m[1][1], m[1][2], //
            m[2][0], m[2][1], m[2][2],
        )
    }

    /// Range checks, naming the key of the first failure: the
    /// [`KEY_RULES`], the `[control]` gains ([`check_gains`]), the range
    /// tables ([`ranges::check`]), the battery, then the
    /// [`COMBINATION_RULES`].
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        check::run(prefix, self, KEY_RULES)?;
        check_gains(&join(prefix, "control"), &self.control)?;
        ranges::check(crate::params::VehicleKind::Boat, self, prefix)?;
        self.common
            .battery
            .validate(crate::params::VehicleKind::Boat, prefix)?;
        check::run(prefix, self, COMBINATION_RULES)
    }

    /// Full forward and full reverse thrust of one thruster, N.
    fn thrust_limits(&self) -> (Real, Real) {
        let th = &self.thrusters;
        (
            th.k_pos_n_per_radps2 * th.speed_max_radps.powi(2),
            th.k_neg_n_per_radps2 * th.speed_min_radps.powi(2),
        )
    }

    /// The top speeds (unit, speed) per axis the thrusters reach: the top
    /// speed U solves thrust = D U + D_q U² (surge, also used for sway)
    /// and the top yaw rate the same for the yaw moment.
    fn top_speeds(&self) -> [(&'static str, Real); 3] {
        let (hl, th) = (&self.hull, &self.thrusters);
        let (t_max, t_min) = self.thrust_limits();
        let top = |force: Real, d: Real, q: Real| {
            if q > 0.0 {
                (-d + (d * d + 4.0 * q * force).sqrt()) / (2.0 * q)
            } else {
                force / d
            }
        };
        let u_top = top(2.0 * t_max, hl.damping_linear[0], hl.damping_quadratic[0]);
        let r_top = top(
            (t_max + t_min) * th.arm_m,
            hl.damping_linear[2],
            hl.damping_quadratic[2],
        );
        [("m/s", u_top), ("m/s", u_top), ("rad/s", r_top)]
    }

    /// Damping per unit of inertia along axis `k` (linear, or quadratic):
    /// how fast each motion relaxes. The allocation and the fixed-step
    /// integrator need it bounded.
    fn damping_per_mass(&self, k: usize, quadratic: bool) -> Result<(), String> {
        let m = self.mass()[(k, k)];
        if quadratic {
            let per = self.hull.damping_quadratic[k] / m;
            if per > DAMPING_PER_MASS_MAX {
                return Err(format!(
                    "damping / mass_matrix[{k}][{k}] = {per:.3e} per m (or rad) exceeds {DAMPING_PER_MASS_MAX}"
                ));
            }
        } else {
            let per = self.hull.damping_linear[k] / m;
            if per > DAMPING_PER_MASS_MAX {
                return Err(format!(
                    "damping / mass_matrix[{k}][{k}] = {per:.3e} 1/s exceeds {DAMPING_PER_MASS_MAX} 1/s"
                ));
            }
        }
        Ok(())
    }

    /// Full `forward` (or reverse) thrust of both thrusters against the
    /// surge inertia.
    fn surge_authority(&self, forward: bool) -> Result<(), String> {
        let (t_max, t_min) = self.thrust_limits();
        let (thrust, what) = if forward {
            (t_max, "forward")
        } else {
            (t_min, "reverse")
        };
        let accel = 2.0 * thrust / self.mass()[(0, 0)];
        if accel > SURGE_ACCEL_MAX_MPS2 {
            return Err(format!(
                "full {what} thrust 2 × {} N over mass_matrix[0][0] gives a surge acceleration of {} m/s², expected at most {SURGE_ACCEL_MAX_MPS2} m/s²",
                ranges::number(thrust),
                ranges::number(accel)
            ));
        }
        Ok(())
    }

    /// The linear damping time constant along axis `k`.
    fn linear_time_constant(&self, k: usize) -> Result<(), String> {
        let mk = self.mass()[(k, k)];
        let d = self.hull.damping_linear[k];
        let tau = mk / d;
        if tau < TAU_MIN_S {
            return Err(format!(
                "expected at most {} (time constant mass_matrix[{k}][{k}] / damping_linear[{k}] = {} s, at least {} s = {DAMPING_TIME_CONSTANT_MIN_STEPS} physics steps of 1/250 s), got {}",
                ranges::number(mk / TAU_MIN_S),
                ranges::number(tau),
                ranges::number(TAU_MIN_S),
                ranges::number(d)
            ));
        }
        Ok(())
    }

    /// The quadratic damping time constant along axis `k` at the top
    /// speed the thrusters reach.
    fn quadratic_time_constant(&self, k: usize) -> Result<(), String> {
        let mk = self.mass()[(k, k)];
        let q = self.hull.damping_quadratic[k];
        let (unit, speed) = self.top_speeds()[k];
        if q > 0.0 {
            let tau = mk / (2.0 * q * speed);
            if tau.is_nan() || tau < TAU_MIN_S {
                return Err(format!(
                    "expected at most {} (time constant mass_matrix[{k}][{k}] / (2 damping_quadratic[{k}] U) = {} s at the top speed U = {} {unit} the thrusters reach, at least {} s = {DAMPING_TIME_CONSTANT_MIN_STEPS} physics steps of 1/250 s), got {}",
                    ranges::number(mk / (2.0 * TAU_MIN_S * speed)),
                    ranges::number(tau),
                    ranges::number(speed),
                    ranges::number(TAU_MIN_S),
                    ranges::number(q)
                ));
            }
        }
        Ok(())
    }

    /// Coupled: the sway–yaw entries of the mass matrix mix the motions,
    /// so the fastest mode is the largest eigenvalue of M⁻¹ D (D the
    /// damping slope at the top speeds), computed in the symmetric form
    /// D^½ M⁻¹ D^½.
    fn coupled_time_constant(&self) -> Result<(), String> {
        let hl = &self.hull;
        let speeds = self.top_speeds();
        let d_eff: Vec<Real> = (0..3)
            .map(|k| hl.damping_linear[k] + 2.0 * hl.damping_quadratic[k] * speeds[k].1)
            .collect();
        let d_half = Matrix3::from_diagonal(&Vector3::new(
            d_eff[0].sqrt(),
            d_eff[1].sqrt(),
            d_eff[2].sqrt(),
        ));
        // The rule before refuses a matrix without an inverse.
        let Some(m_inv) = self.mass().try_inverse() else {
            return Ok(());
        };
        let sym = d_half * m_inv * d_half;
        let sym = (sym + sym.transpose()) * 0.5;
        let fastest = sym.symmetric_eigenvalues().max();
        if !fastest.is_finite() || fastest * TAU_MIN_S > 1.0 {
            return Err(format!(
                "with the damping, the fastest coupled motion relaxes in {} s (1 / largest eigenvalue of M⁻¹ D at the top speeds), expected at least {} s = {DAMPING_TIME_CONSTANT_MIN_STEPS} physics steps of 1/250 s",
                ranges::number(1.0 / fastest),
                ranges::number(TAU_MIN_S)
            ));
        }
        Ok(())
    }

    /// The lag of the control loops: the thruster time constant plus one
    /// controller period, s.
    fn loop_lag_s(&self) -> Real {
        self.thrusters.tau_s + 1.0 / self.control.rate_hz
    }

    /// A speed or yaw-rate loop's P gain `p` against the lag.
    fn loop_p(&self, p: Real) -> Result<(), String> {
        let lag = self.loop_lag_s();
        if p * lag > LOOP_GAIN_LAG_MAX {
            return Err(format!(
                "expected at most {} ({LOOP_GAIN_LAG_MAX} / (thrusters.tau_s + 1 / control.rate_hz) = {LOOP_GAIN_LAG_MAX} / {} s), got {}: the loop would diverge",
                ranges::number(LOOP_GAIN_LAG_MAX / lag),
                ranges::number(lag),
                ranges::number(p)
            ));
        }
        Ok(())
    }

    /// A PI loop's I gain `i` at most its P gain `p` (`[control]` key
    /// `kp`) over the lag.
    fn loop_i(&self, kp: &str, p: Real, i: Real) -> Result<(), String> {
        let lag = self.loop_lag_s();
        if i * lag > p {
            return Err(format!(
                "expected at most control.{kp} / (thrusters.tau_s + 1 / control.rate_hz) = {}, got {}: the loop would diverge",
                ranges::number(p / lag),
                ranges::number(i)
            ));
        }
        Ok(())
    }

    /// The model these params describe.
    pub fn model(&self) -> BoatModel {
        let mass = self.mass();
        let d = self.hull.damping_linear;
        let q = self.hull.damping_quadratic;
        let th = &self.thrusters;
        BoatModel {
            mass,
            mass_inv: mass.try_inverse().expect("validated positive definite"),
            damping_linear: Vector3::new(d[0], d[1], d[2]),
            damping_quadratic: Vector3::new(q[0], q[1], q[2]),
            thruster_arm_m: th.arm_m,
            k_pos: th.k_pos_n_per_radps2,
            k_neg: th.k_neg_n_per_radps2,
            n_max_radps: th.speed_max_radps,
            n_min_radps: th.speed_min_radps,
            tau_n_s: th.tau_s,
            deck_height_m: self.hull.deck_height_m,
            deck_radius_m: self.hull.deck_radius_m,
        }
    }
}
