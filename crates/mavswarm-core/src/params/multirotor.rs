//! The multirotor params file (`params/quad.toml` and friends).

use serde::Deserialize;

use crate::control::mixer::Mixer;
use crate::control::multirotor::McGains;
use crate::math::{Matrix3, Real, Vector3};
use crate::model::RigidBody;
use crate::model::multirotor::{MAX_ROTORS, MultirotorModel, Rotor};
use crate::params::check::{self, Checker, ParamError, Rule};
use crate::params::ranges::{self, INERTIA_MIN_KG_M2, check_spd};
use crate::params::sensors::SensorNoiseParams;

/// Largest ratio of largest to smallest principal inertia.
pub const INERTIA_CONDITION_MAX: Real = 1e4;
/// Largest linear drag per kg of mass, 1/s.
pub const DRAG_PER_MASS_MAX: Real = 50.0;
/// Largest thrust-to-weight ratio.
pub const THRUST_TO_WEIGHT_MAX: Real = 20.0;
/// Largest moment constant k_Q / k_T, m.
pub const MOMENT_CONSTANT_MAX_M: Real = 0.2;
/// Largest ratio of the attitude-loop rate to the position-loop rate.
pub const LOOP_RATIO_MAX: Real = 50.0;
/// Smallest radius of gyration sqrt(I / mass) per arm length.
pub const GYRATION_PER_ARM_MIN: Real = 1.0 / 50.0;
/// Largest radius of gyration sqrt(I / mass) per arm length.
pub const GYRATION_PER_ARM_MAX: Real = 2.0;
/// Largest roll/pitch/yaw angular acceleration the rotors can produce,
/// rad/s² (the built-ins: about 400 roll/pitch, 14 yaw).
pub const ANGULAR_ACCEL_MAX_RADPS2: Real = 1e4;
/// Largest product of a rate-loop P gain and the loop's lag (the motor
/// time constant plus one controller period): above about 2 a P loop
/// with that lag rings and then diverges (the built-ins: 0.58 roll/pitch,
/// 0.23 yaw).
pub const RATE_LOOP_GAIN_LAG_MAX: Real = 2.0;

/// A multirotor airframe.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct MultirotorParams {
    /// Always `"multirotor"`.
    pub kind: String,
    /// A short name for the airframe (`x500`).
    pub name: String,
    /// Mass properties and drag.
    pub airframe: Airframe,
    /// Rotor layout and propulsion.
    pub rotors: Rotors,
    /// Autopilot gains and limits.
    #[serde(default)]
    pub control: McGains,
    /// The battery pack (`[battery]`; every key optional, the kind's default
    /// pack otherwise). Not part of the generated parameters.
    #[serde(
        default = "crate::params::battery::default_multirotor",
        deserialize_with = "crate::params::battery::de_multirotor",
        skip_serializing
    )]
    pub battery: crate::params::battery::BatteryParams,
    /// Navigation-sensor noise and timing (`[sensors]`; absent: exact).
    #[serde(default, skip_serializing_if = "SensorNoiseParams::is_off")]
    pub sensors: SensorNoiseParams,
}

/// Mass, inertia and drag.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Airframe {
    /// Take-off mass, kg.
    pub mass_kg: Real,
    /// Full inertia tensor about the centre of mass, body FRD, kg·m², rows.
    pub inertia_kg_m2: [[Real; 3]; 3],
    /// Linear drag per body axis, N per m/s of air-relative velocity.
    pub drag_frd_n_per_mps: [Real; 3],
}

/// The rotor layout names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// Four rotors in an X, PX4 order: front-right CCW, back-left CCW,
    /// front-left CW, back-right CW.
    QuadX,
    /// Four rotors in a +, PX4 order: right CCW, left CCW, front CW, back CW.
    QuadPlus,
    /// Six rotors in an X, PX4 order.
    HexaX,
    /// Positions and spins given in `positions_frd_m` and `spin_ccw`.
    Custom,
}

/// Rotor layout and propulsion.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Rotors {
    /// The layout.
    pub layout: Layout,
    /// Distance from the centre of mass to each hub, m (not for `custom`).
    pub arm_length_m: Option<Real>,
    /// Hub positions, body FRD, m (only for `custom`).
    pub positions_frd_m: Option<Vec<[Real; 3]>>,
    /// Spin per rotor, true for counter-clockwise seen from above (only for
    /// `custom`).
    pub spin_ccw: Option<Vec<bool>>,
    /// Thrust coefficient k_T: thrust = k_T ω², N/(rad/s)².
    pub thrust_coeff_n_per_radps2: Real,
    /// Drag-torque coefficient k_Q: torque = k_Q ω², N·m/(rad/s)².
    pub torque_coeff_nm_per_radps2: Real,
    /// Lowest rotor speed while armed (idle), rad/s.
    pub speed_min_radps: Real,
    /// Highest rotor speed, rad/s.
    pub speed_max_radps: Real,
    /// Motor time constant spinning up, s.
    pub tau_up_s: Real,
    /// Motor time constant spinning down, s.
    pub tau_down_s: Real,
}

fn ring(n: usize, arm: Real, first_deg: Real, spins: &[Real], order: &[usize]) -> Vec<Rotor> {
    // `order[k]` is the angular slot (clockwise from the nose, in steps of
    // 360/n starting at `first_deg`) of rotor k.
    order
        .iter()
        .zip(spins)
        .map(|(&slot, &spin)| {
            let a = (first_deg + 360.0 * slot as Real / n as Real).to_radians();
            Rotor {
                pos_frd_m: Vector3::new(arm * a.cos(), arm * a.sin(), 0.0),
                spin,
            }
        })
        .collect()
}

impl Rotors {
    /// The rotors this layout describes.
    pub fn rotors(&self) -> Vec<Rotor> {
        let arm = self.arm_length_m.unwrap_or(0.0);
        match self.layout {
            // Slots clockwise from 45°: 0 FR, 1 BR, 2 BL, 3 FL.
            Layout::QuadX => ring(4, arm, 45.0, &[1.0, 1.0, -1.0, -1.0], &[0, 2, 3, 1]),
            // Slots clockwise from 0°: 0 F, 1 R, 2 B, 3 L.
            Layout::QuadPlus => ring(4, arm, 0.0, &[1.0, 1.0, -1.0, -1.0], &[1, 3, 0, 2]),
            // Slots clockwise from 30°: 0 30°, 1 90°, 2 150°, 3 210°, 4 270°, 5 330°.
            Layout::HexaX => ring(
                6,
                arm,
                30.0,
                &[-1.0, 1.0, -1.0, 1.0, 1.0, -1.0],
                &[1, 4, 5, 2, 0, 3],
            ),
            Layout::Custom => self
                .positions_frd_m
                .iter()
                .flatten()
                .zip(self.spin_ccw.iter().flatten())
                .map(|(p, &ccw)| Rotor {
                    pos_frd_m: Vector3::new(p[0], p[1], p[2]),
                    spin: if ccw { 1.0 } else { -1.0 },
                })
                .collect(),
        }
    }
}

/// The per-key checks, before the range tables: airframe and rotors, in
/// the order their failures are reported. Their keys are also in
/// [`ranges::MULTIROTOR`], checked after these; the range check words its
/// refusal differently (the range and unit), so these stay.
pub const KEY_RULES: &[Rule<MultirotorParams>] = &[
    Rule::positive("airframe", "mass_kg", |p| p.airframe.mass_kg),
    Rule::fails_if(
        "airframe",
        "inertia_kg_m2",
        "expected a finite symmetric 3×3 matrix",
        |p| {
            let i = p.inertia();
            !i.iter().all(|x| x.is_finite()) || (i - i.transpose()).abs().max() > 1e-12
        },
    ),
    Rule::fails_if(
        "airframe",
        "inertia_kg_m2",
        "expected a positive-definite matrix",
        |p| {
            p.inertia()
                .symmetric_eigenvalues()
                .iter()
                .any(|&e| e <= 0.0)
        },
    ),
    // Before anything inverts it (`RigidBody::new`).
    Rule::check(
        "airframe",
        "inertia_kg_m2",
        "principal values of at least INERTIA_MIN_KG_M2, condition at most INERTIA_CONDITION_MAX",
        |p| check_spd(&p.inertia(), INERTIA_MIN_KG_M2, INERTIA_CONDITION_MAX),
    ),
    Rule::non_negative("airframe", "drag_frd_n_per_mps[0]", |p| {
        p.airframe.drag_frd_n_per_mps[0]
    }),
    Rule::non_negative("airframe", "drag_frd_n_per_mps[1]", |p| {
        p.airframe.drag_frd_n_per_mps[1]
    }),
    Rule::non_negative("airframe", "drag_frd_n_per_mps[2]", |p| {
        p.airframe.drag_frd_n_per_mps[2]
    }),
    Rule::positive("rotors", "thrust_coeff_n_per_radps2", |p| {
        p.rotors.thrust_coeff_n_per_radps2
    }),
    Rule::positive("rotors", "torque_coeff_nm_per_radps2", |p| {
        p.rotors.torque_coeff_nm_per_radps2
    }),
    Rule::non_negative("rotors", "speed_min_radps", |p| p.rotors.speed_min_radps),
    Rule::positive("rotors", "speed_max_radps", |p| p.rotors.speed_max_radps),
    Rule::fails_if(
        "rotors",
        "speed_min_radps",
        "expected less than speed_max_radps",
        |p| p.rotors.speed_min_radps >= p.rotors.speed_max_radps,
    ),
    Rule::positive("rotors", "tau_up_s", |p| p.rotors.tau_up_s),
    Rule::positive("rotors", "tau_down_s", |p| p.rotors.tau_down_s),
    // Layout "custom": positions and spins, one per rotor.
    Rule::fails_if(
        "rotors",
        "positions_frd_m",
        "layout \"custom\" needs positions_frd_m and spin_ccw",
        |p| {
            p.rotors.layout == Layout::Custom
                && (p.rotors.positions_frd_m.is_none() || p.rotors.spin_ccw.is_none())
        },
    ),
    Rule::check(
        "rotors",
        "spin_ccw",
        "one entry per rotor position (custom)",
        |p| match custom(p) {
            Some((pos, spin)) if pos.len() != spin.len() => Err(format!(
                "expected {} entries, one per rotor position",
                pos.len()
            )),
            _ => Ok(()),
        },
    ),
    Rule::check(
        "rotors",
        "positions_frd_m",
        "4 to MAX_ROTORS rotors (custom)",
        |p| match custom(p) {
            Some((pos, _)) if pos.len() < 4 || pos.len() > MAX_ROTORS => Err(format!(
                "expected 4 to {MAX_ROTORS} rotors, got {}",
                pos.len()
            )),
            _ => Ok(()),
        },
    ),
    Rule::fails_if(
        "rotors",
        "positions_frd_m",
        "expected finite numbers",
        |p| custom(p).is_some_and(|(pos, _)| pos.iter().flatten().any(|x| !x.is_finite())),
    ),
    // The named layouts: the arm length.
    Rule::fails_if(
        "rotors",
        "arm_length_m",
        "missing key: expected the arm length in m",
        |p| p.rotors.layout != Layout::Custom && p.rotors.arm_length_m.is_none(),
    ),
    Rule::check(
        "rotors",
        "arm_length_m",
        "a positive number (named layouts)",
        |p| match (p.rotors.layout, p.rotors.arm_length_m) {
            (Layout::Custom, _) | (_, None) => Ok(()),
            (_, Some(arm)) => check::expect_positive(arm),
        },
    ),
];

/// The checks across keys, after the range tables (every key is then in
/// its range), in the order their failures are reported.
pub const COMBINATION_RULES: &[Rule<MultirotorParams>] = &[
    Rule::check(
        "airframe",
        "drag_frd_n_per_mps",
        "largest drag / mass at most DRAG_PER_MASS_MAX",
        |p| {
            let per = p
                .airframe
                .drag_frd_n_per_mps
                .iter()
                .copied()
                .fold(0.0, Real::max)
                / p.airframe.mass_kg;
            if per > DRAG_PER_MASS_MAX {
                return Err(format!(
                    "drag / mass {per:.3} 1/s exceeds {DRAG_PER_MASS_MAX} 1/s (the velocity would relax faster than the physics step can follow)"
                ));
            }
            Ok(())
        },
    ),
    Rule::fails_if(
        "rotors",
        "layout",
        "the rotors cannot produce independent roll, pitch and yaw",
        |p| {
            let rt = &p.rotors;
            !Mixer::is_full_rank(
                &rt.rotors(),
                rt.thrust_coeff_n_per_radps2,
                rt.torque_coeff_nm_per_radps2,
            )
        },
    ),
    Rule::check(
        "rotors",
        "speed_max_radps",
        "maximum thrust above 1.05 × the weight",
        |p| {
            let (t_max, weight) = (p.thrust_at(p.rotors.speed_max_radps), p.weight());
            if t_max <= weight * 1.05 {
                return Err(format!(
                    "maximum thrust {t_max:.2} N cannot lift the weight {weight:.2} N"
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "rotors",
        "speed_max_radps",
        "maximum thrust at most THRUST_TO_WEIGHT_MAX × the weight",
        |p| {
            let (t_max, weight) = (p.thrust_at(p.rotors.speed_max_radps), p.weight());
            if t_max > weight * THRUST_TO_WEIGHT_MAX {
                return Err(format!(
                    "maximum thrust {t_max:.3e} N is more than {THRUST_TO_WEIGHT_MAX} × the weight {weight:.3} N"
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "rotors",
        "speed_min_radps",
        "idle thrust below 0.9 × the weight",
        |p| {
            let (t_idle, weight) = (p.thrust_at(p.rotors.speed_min_radps), p.weight());
            if t_idle >= weight * 0.9 {
                return Err(format!(
                    "idle thrust {t_idle:.3e} N is not below 0.9 × the weight {weight:.3} N (the vehicle could not descend)"
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "rotors",
        "torque_coeff_nm_per_radps2",
        "k_Q / k_T at most MOMENT_CONSTANT_MAX_M",
        |p| {
            let moment_m = p.rotors.torque_coeff_nm_per_radps2 / p.rotors.thrust_coeff_n_per_radps2;
            if moment_m > MOMENT_CONSTANT_MAX_M {
                return Err(format!(
                    "k_Q / k_T = {moment_m:.3e} m exceeds {MOMENT_CONSTANT_MAX_M} m (propeller drag torque per newton of thrust)"
                ));
            }
            Ok(())
        },
    ),
    // Inertia against mass and size: the principal moments of a rigid
    // body obey the triangle inequality (each at most the sum of the
    // other two), and its radii of gyration lie within reach of the
    // arms. A tensor that breaks either drives the gyroscopic term
    // ω × Iω far beyond what the fixed physics step integrates.
    Rule::check(
        "airframe",
        "inertia_kg_m2",
        "principal moments that obey the triangle inequality",
        |p| {
            let e = p.inertia().symmetric_eigenvalues();
            let (e0, e1, e2) = (e[0], e[1], e[2]);
            let sum = e0 + e1 + e2;
            if [e0, e1, e2].iter().any(|&m| m > (sum - m) * (1.0 + 1e-6)) {
                return Err(format!(
                    "principal moments ({}, {}, {}) kg·m² break the triangle inequality (each at most the sum of the other two): no rigid body has them",
                    ranges::number(e0),
                    ranges::number(e1),
                    ranges::number(e2)
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "airframe",
        "inertia_kg_m2[0][0]",
        "radius of gyration in [arm / 50, 2 × arm]",
        |p| p.gyration(0),
    ),
    Rule::check(
        "airframe",
        "inertia_kg_m2[1][1]",
        "radius of gyration in [arm / 50, 2 × arm]",
        |p| p.gyration(1),
    ),
    Rule::check(
        "airframe",
        "inertia_kg_m2[2][2]",
        "radius of gyration in [arm / 50, 2 × arm]",
        |p| p.gyration(2),
    ),
    // Control authority: the largest angular acceleration the rotors can
    // give (all thrust at the arm, all drag torque about z).
    Rule::check(
        "airframe",
        "inertia_kg_m2[0][0]",
        "roll acceleration at most ANGULAR_ACCEL_MAX_RADPS2",
        |p| p.authority(0),
    ),
    Rule::check(
        "airframe",
        "inertia_kg_m2[1][1]",
        "pitch acceleration at most ANGULAR_ACCEL_MAX_RADPS2",
        |p| p.authority(1),
    ),
    Rule::check(
        "airframe",
        "inertia_kg_m2[2][2]",
        "yaw acceleration at most ANGULAR_ACCEL_MAX_RADPS2",
        |p| p.authority(2),
    ),
    // The `[control]` keys' positive and ≥ 0 checks that stood here are
    // the range table's (`ranges::MULTIROTOR`, checked just before, with
    // every lower bound ≥ 0): no value reaches them. `tilt_max_deg`'s
    // range has the REAL32 tolerance that this check has not, so it stays.
    Rule::within("control", "tilt_max_deg", 1.0, 89.0, |p| {
        p.control.tilt_max_deg
    }),
    Rule::check(
        "control",
        "pos_rate_hz",
        "at least rate_hz / LOOP_RATIO_MAX",
        |p| {
            let g = &p.control;
            if g.rate_hz / g.pos_rate_hz > LOOP_RATIO_MAX {
                return Err(format!(
                    "expected at least control.rate_hz / {LOOP_RATIO_MAX} = {} Hz (the position loops run every rate_hz / pos_rate_hz attitude ticks), got {}",
                    g.rate_hz / LOOP_RATIO_MAX,
                    g.pos_rate_hz
                ));
            }
            Ok(())
        },
    ),
    // Cascade stability: the rate loops act through the motors (their
    // time constant) one controller period late; each outer loop is
    // slower than the loop it commands.
    Rule::check(
        "control",
        "rate_rp_p",
        "gain × lag at most RATE_LOOP_GAIN_LAG_MAX",
        |p| p.rate_loop(p.control.rate_rp_p),
    ),
    Rule::check(
        "control",
        "rate_yaw_p",
        "gain × lag at most RATE_LOOP_GAIN_LAG_MAX",
        |p| p.rate_loop(p.control.rate_yaw_p),
    ),
    Rule::check(
        "control",
        "vel_z_p",
        "gain × lag at most RATE_LOOP_GAIN_LAG_MAX",
        |p| {
            let (rt, g) = (&p.rotors, &p.control);
            let vel_lag = rt.tau_up_s.max(rt.tau_down_s) + 1.0 / g.pos_rate_hz;
            if g.vel_z_p * vel_lag > RATE_LOOP_GAIN_LAG_MAX {
                return Err(format!(
                    "expected at most {} 1/s ({RATE_LOOP_GAIN_LAG_MAX} / (max(rotors.tau_up_s, rotors.tau_down_s) + 1 / control.pos_rate_hz)), got {}: the climb-rate loop would diverge",
                    ranges::number(RATE_LOOP_GAIN_LAG_MAX / vel_lag),
                    ranges::number(g.vel_z_p)
                ));
            }
            Ok(())
        },
    ),
    Rule::check("control", "att_rp_p", "at most rate_rp_p", |p| {
        nested(p.control.att_rp_p, p.control.rate_rp_p, "rate_rp_p")
    }),
    Rule::check("control", "att_yaw_p", "at most rate_yaw_p", |p| {
        nested(p.control.att_yaw_p, p.control.rate_yaw_p, "rate_yaw_p")
    }),
    Rule::check("control", "vel_xy_p", "at most 2 × att_rp_p", |p| {
        nested(p.control.vel_xy_p, 2.0 * p.control.att_rp_p, "2 × att_rp_p")
    }),
    Rule::check("control", "pos_p", "at most vel_xy_p", |p| {
        nested(p.control.pos_p, p.control.vel_xy_p, "vel_xy_p")
    }),
    Rule::check("control", "pos_rate_hz", "at most rate_hz", |p| {
        let g = &p.control;
        if g.pos_rate_hz > g.rate_hz {
            return Err(format!(
                "expected at most control.rate_hz = {} Hz (the position loops run every few ticks of the attitude loops), got {}",
                g.rate_hz, g.pos_rate_hz
            ));
        }
        Ok(())
    }),
];

/// The positions and spins of a `custom` layout that gives both.
fn custom(p: &MultirotorParams) -> Option<(&[[Real; 3]], &[bool])> {
    match (
        &p.rotors.layout,
        &p.rotors.positions_frd_m,
        &p.rotors.spin_ccw,
    ) {
        (Layout::Custom, Some(pos), Some(spin)) => Some((pos.as_slice(), spin.as_slice())),
        _ => None,
    }
}

/// [`ranges::check_nested_loops`]'s message for one pair of loops
/// (`inner_key` in `[control]`).
fn nested(outer: Real, inner: Real, inner_key: &str) -> Result<(), String> {
    ranges::check_nested_loops(&Checker::new(""), &[(outer, inner, "", inner_key)])
        .map_err(|e| e.message)
}

impl MultirotorParams {
    /// Range and consistency checks, naming the key of the first failure:
    /// the [`KEY_RULES`], the range tables ([`ranges::check`]), the
    /// battery, then the [`COMBINATION_RULES`].
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        check::run(prefix, self, KEY_RULES)?;
        ranges::check(super::VehicleKind::Multirotor, self, prefix)?;
        self.battery
            .validate(super::VehicleKind::Multirotor, prefix)?;
        check::run(prefix, self, COMBINATION_RULES)
    }

    /// The weight, N.
    fn weight(&self) -> Real {
        let model = self.model();
        model.body.mass_kg * model.body.gravity_mps2
    }

    /// The thrust of all rotors at `speed_radps`, N.
    fn thrust_at(&self, speed_radps: Real) -> Real {
        self.model().rotor_count() as Real
            * self.rotors.thrust_coeff_n_per_radps2
            * speed_radps.powi(2)
    }

    /// The longest arm (hub distance from the centre of mass), m.
    fn arm_max_m(&self) -> Real {
        self.model()
            .rotors
            .iter()
            .map(|r| r.pos_frd_m.norm())
            .fold(0.0, Real::max)
    }

    /// The radius of gyration about body axis `k` within reach of the arms.
    fn gyration(&self, k: usize) -> Result<(), String> {
        let arm = self.arm_max_m();
        let (lo, hi) = (arm * GYRATION_PER_ARM_MIN, arm * GYRATION_PER_ARM_MAX);
        let gyration = (self.inertia()[(k, k)] / self.airframe.mass_kg).sqrt();
        if !(lo..=hi).contains(&gyration) {
            return Err(format!(
                "radius of gyration sqrt(inertia_kg_m2[{k}][{k}] / mass_kg) = {} m outside [arm / 50, 2 × arm] = [{}, {}] m (arm {} m)",
                ranges::number(gyration),
                ranges::number(lo),
                ranges::number(hi),
                ranges::number(arm)
            ));
        }
        Ok(())
    }

    /// The largest angular acceleration about body axis `k` the rotors
    /// give: all thrust at the arm (roll, pitch), all drag torque (yaw).
    fn authority(&self, k: usize) -> Result<(), String> {
        let rt = &self.rotors;
        let n = self.model().rotor_count() as Real;
        let w2 = rt.speed_max_radps.powi(2);
        let torque = if k < 2 {
            n * rt.thrust_coeff_n_per_radps2 * w2 * self.arm_max_m()
        } else {
            n * rt.torque_coeff_nm_per_radps2 * w2
        };
        let accel = torque / self.inertia()[(k, k)];
        if accel > ANGULAR_ACCEL_MAX_RADPS2 {
            return Err(format!(
                "the rotors give up to {} rad/s² about this axis (largest torque {} N·m / inertia_kg_m2[{k}][{k}]), expected at most {} rad/s²",
                ranges::number(accel),
                ranges::number(torque),
                ranges::number(ANGULAR_ACCEL_MAX_RADPS2)
            ));
        }
        Ok(())
    }

    /// A rate-loop P `gain` against the loop's lag (the slower motor time
    /// constant plus one controller period).
    fn rate_loop(&self, gain: Real) -> Result<(), String> {
        let lag = self.rotors.tau_up_s.max(self.rotors.tau_down_s) + 1.0 / self.control.rate_hz;
        if gain * lag > RATE_LOOP_GAIN_LAG_MAX {
            return Err(format!(
                "expected at most {} 1/s ({RATE_LOOP_GAIN_LAG_MAX} / (max(rotors.tau_up_s, rotors.tau_down_s) + 1 / control.rate_hz) = {RATE_LOOP_GAIN_LAG_MAX} / {} s), got {}: the rate loop would diverge",
                ranges::number(RATE_LOOP_GAIN_LAG_MAX / lag),
                ranges::number(lag),
                ranges::number(gain)
            ));
        }
        Ok(())
    }

    /// The inertia tensor.
    pub fn inertia(&self) -> Matrix3 {
        let m = self.airframe.inertia_kg_m2;
        Matrix3::new(
            m[0][0], m[0][1], m[0][2], //
            m[1][0], m[1][1], m[1][2], //
            m[2][0], m[2][1], m[2][2],
        )
    }

    /// The dynamics model these params describe.
    pub fn model(&self) -> MultirotorModel {
        let d = self.airframe.drag_frd_n_per_mps;
        MultirotorModel {
            body: RigidBody::new(self.airframe.mass_kg, self.inertia()),
            rotors: self.rotors.rotors(),
            thrust_coeff: self.rotors.thrust_coeff_n_per_radps2,
            torque_coeff: self.rotors.torque_coeff_nm_per_radps2,
            speed_min_radps: self.rotors.speed_min_radps,
            speed_max_radps: self.rotors.speed_max_radps,
            tau_up_s: self.rotors.tau_up_s,
            tau_down_s: self.rotors.tau_down_s,
            drag_frd_n_per_mps: Vector3::new(d[0], d[1], d[2]),
        }
    }
}
