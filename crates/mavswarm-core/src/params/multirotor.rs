//! The multirotor params file (`params/quad.toml` and friends).

use serde::Deserialize;

use crate::control::mixer::Mixer;
use crate::control::multirotor::McGains;
use crate::math::{Matrix3, Real, Vector3};
use crate::model::RigidBody;
use crate::model::multirotor::{MAX_ROTORS, MultirotorModel, Rotor};
use crate::params::check::{Checker, ParamError};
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

impl MultirotorParams {
    /// Range and consistency checks, naming the key of the first failure.
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let a = Checker::section(prefix, "airframe");
        a.positive("mass_kg", self.airframe.mass_kg)?;
        let i = self.inertia();
        if !i.iter().all(|x| x.is_finite()) || (i - i.transpose()).abs().max() > 1e-12 {
            return Err(a.fail("inertia_kg_m2", "expected a finite symmetric 3×3 matrix"));
        }
        if i.symmetric_eigenvalues().iter().any(|&e| e <= 0.0) {
            return Err(a.fail("inertia_kg_m2", "expected a positive-definite matrix"));
        }
        // Before anything inverts it (`RigidBody::new`).
        check_spd(&i, INERTIA_MIN_KG_M2, INERTIA_CONDITION_MAX)
            .map_err(|m| a.fail("inertia_kg_m2", m))?;
        for (k, d) in self.airframe.drag_frd_n_per_mps.iter().enumerate() {
            a.non_negative(&format!("drag_frd_n_per_mps[{k}]"), *d)?;
        }
        let r = Checker::section(prefix, "rotors");
        let rt = &self.rotors;
        r.positive("thrust_coeff_n_per_radps2", rt.thrust_coeff_n_per_radps2)?;
        r.positive("torque_coeff_nm_per_radps2", rt.torque_coeff_nm_per_radps2)?;
        r.non_negative("speed_min_radps", rt.speed_min_radps)?;
        r.positive("speed_max_radps", rt.speed_max_radps)?;
        if rt.speed_min_radps >= rt.speed_max_radps {
            return Err(r.fail("speed_min_radps", "expected less than speed_max_radps"));
        }
        r.positive("tau_up_s", rt.tau_up_s)?;
        r.positive("tau_down_s", rt.tau_down_s)?;
        match rt.layout {
            Layout::Custom => {
                let (Some(p), Some(s)) = (&rt.positions_frd_m, &rt.spin_ccw) else {
                    return Err(r.fail(
                        "positions_frd_m",
                        "layout \"custom\" needs positions_frd_m and spin_ccw",
                    ));
                };
                if p.len() != s.len() {
                    return Err(r.fail(
                        "spin_ccw",
                        format!("expected {} entries, one per rotor position", p.len()),
                    ));
                }
                if p.len() < 4 || p.len() > MAX_ROTORS {
                    return Err(r.fail(
                        "positions_frd_m",
                        format!("expected 4 to {MAX_ROTORS} rotors, got {}", p.len()),
                    ));
                }
                if p.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(r.fail("positions_frd_m", "expected finite numbers"));
                }
            }
            _ => {
                let Some(arm) = rt.arm_length_m else {
                    return Err(r.fail("arm_length_m", "missing key: expected the arm length in m"));
                };
                r.positive("arm_length_m", arm)?;
            }
        }
        ranges::check(super::VehicleKind::Multirotor, self, prefix)?;
        self.battery
            .validate(super::VehicleKind::Multirotor, prefix)?;
        let drag_max = self
            .airframe
            .drag_frd_n_per_mps
            .iter()
            .copied()
            .fold(0.0, Real::max);
        if drag_max / self.airframe.mass_kg > DRAG_PER_MASS_MAX {
            return Err(a.fail(
                "drag_frd_n_per_mps",
                format!(
                    "drag / mass {:.3} 1/s exceeds {DRAG_PER_MASS_MAX} 1/s (the velocity would relax faster than the physics step can follow)",
                    drag_max / self.airframe.mass_kg
                ),
            ));
        }
        if !Mixer::is_full_rank(
            &rt.rotors(),
            rt.thrust_coeff_n_per_radps2,
            rt.torque_coeff_nm_per_radps2,
        ) {
            return Err(r.fail(
                "layout",
                "the rotors cannot produce independent roll, pitch and yaw",
            ));
        }
        let model = self.model();
        let weight = model.body.mass_kg * model.body.gravity_mps2;
        let t_max =
            model.rotor_count() as Real * rt.thrust_coeff_n_per_radps2 * rt.speed_max_radps.powi(2);
        if t_max <= weight * 1.05 {
            return Err(r.fail(
                "speed_max_radps",
                format!("maximum thrust {t_max:.2} N cannot lift the weight {weight:.2} N"),
            ));
        }
        if t_max > weight * THRUST_TO_WEIGHT_MAX {
            return Err(r.fail(
                "speed_max_radps",
                format!(
                    "maximum thrust {t_max:.3e} N is more than {THRUST_TO_WEIGHT_MAX} × the weight {weight:.3} N"
                ),
            ));
        }
        let t_idle =
            model.rotor_count() as Real * rt.thrust_coeff_n_per_radps2 * rt.speed_min_radps.powi(2);
        if t_idle >= weight * 0.9 {
            return Err(r.fail(
                "speed_min_radps",
                format!(
                    "idle thrust {t_idle:.3e} N is not below 0.9 × the weight {weight:.3} N (the vehicle could not descend)"
                ),
            ));
        }
        let moment_m = rt.torque_coeff_nm_per_radps2 / rt.thrust_coeff_n_per_radps2;
        if moment_m > MOMENT_CONSTANT_MAX_M {
            return Err(r.fail(
                "torque_coeff_nm_per_radps2",
                format!(
                    "k_Q / k_T = {moment_m:.3e} m exceeds {MOMENT_CONSTANT_MAX_M} m (propeller drag torque per newton of thrust)"
                ),
            ));
        }
        // Inertia against mass and size: the principal moments of a rigid
        // body obey the triangle inequality (each at most the sum of the
        // other two), and its radii of gyration lie within reach of the
        // arms. A tensor that breaks either drives the gyroscopic term
        // ω × Iω far beyond what the fixed physics step integrates.
        let e = self.inertia().symmetric_eigenvalues();
        let (e0, e1, e2) = (e[0], e[1], e[2]);
        let sum = e0 + e1 + e2;
        for p in [e0, e1, e2] {
            if p > (sum - p) * (1.0 + 1e-6) {
                return Err(a.fail(
                    "inertia_kg_m2",
                    format!(
                        "principal moments ({}, {}, {}) kg·m² break the triangle inequality (each at most the sum of the other two): no rigid body has them",
                        ranges::number(e0),
                        ranges::number(e1),
                        ranges::number(e2)
                    ),
                ));
            }
        }
        let arm = model
            .rotors
            .iter()
            .map(|r| r.pos_frd_m.norm())
            .fold(0.0, Real::max);
        let mass = self.airframe.mass_kg;
        let (lo, hi) = (arm * GYRATION_PER_ARM_MIN, arm * GYRATION_PER_ARM_MAX);
        for (k, p) in [
            ("inertia_kg_m2[0][0]", i[(0, 0)]),
            ("inertia_kg_m2[1][1]", i[(1, 1)]),
            ("inertia_kg_m2[2][2]", i[(2, 2)]),
        ] {
            let gyration = (p / mass).sqrt();
            if !(lo..=hi).contains(&gyration) {
                return Err(a.fail(
                    k,
                    format!(
                        "radius of gyration sqrt({k} / mass_kg) = {} m outside [arm / 50, 2 × arm] = [{}, {}] m (arm {} m)",
                        ranges::number(gyration),
                        ranges::number(lo),
                        ranges::number(hi),
                        ranges::number(arm)
                    ),
                ));
            }
        }
        // Control authority: the largest angular acceleration the rotors
        // can give (all thrust at the arm, all drag torque about z).
        let n = model.rotor_count() as Real;
        let w2 = rt.speed_max_radps.powi(2);
        for (k, torque, p) in [
            (
                "inertia_kg_m2[0][0]",
                n * rt.thrust_coeff_n_per_radps2 * w2 * arm,
                i[(0, 0)],
            ),
            (
                "inertia_kg_m2[1][1]",
                n * rt.thrust_coeff_n_per_radps2 * w2 * arm,
                i[(1, 1)],
            ),
            (
                "inertia_kg_m2[2][2]",
                n * rt.torque_coeff_nm_per_radps2 * w2,
                i[(2, 2)],
            ),
        ] {
            let accel = torque / p;
            if accel > ANGULAR_ACCEL_MAX_RADPS2 {
                return Err(a.fail(
                    k,
                    format!(
                        "the rotors give up to {} rad/s² about this axis (largest torque {} N·m / {k}), expected at most {} rad/s²",
                        ranges::number(accel),
                        ranges::number(torque),
                        ranges::number(ANGULAR_ACCEL_MAX_RADPS2)
                    ),
                ));
            }
        }
        let c = Checker::section(prefix, "control");
        let g = &self.control;
        c.all_positive(&[
            ("rate_hz", g.rate_hz),
            ("pos_rate_hz", g.pos_rate_hz),
            ("pos_p", g.pos_p),
            ("vel_xy_p", g.vel_xy_p),
            ("vel_z_p", g.vel_z_p),
            ("att_rp_p", g.att_rp_p),
            ("att_yaw_p", g.att_yaw_p),
            ("rate_rp_p", g.rate_rp_p),
            ("rate_yaw_p", g.rate_yaw_p),
            ("speed_xy_max_mps", g.speed_xy_max_mps),
            ("speed_up_max_mps", g.speed_up_max_mps),
            ("speed_down_max_mps", g.speed_down_max_mps),
            ("accel_xy_max_mps2", g.accel_xy_max_mps2),
            ("rate_rp_max_degps", g.rate_rp_max_degps),
            ("rate_yaw_max_degps", g.rate_yaw_max_degps),
            ("land_speed_mps", g.land_speed_mps),
            ("takeoff_speed_mps", g.takeoff_speed_mps),
        ])?;
        c.all_non_negative(&[
            ("vel_xy_i", g.vel_xy_i),
            ("vel_xy_d", g.vel_xy_d),
            ("vel_z_i", g.vel_z_i),
            ("vel_z_d", g.vel_z_d),
            ("rate_rp_i", g.rate_rp_i),
            ("rate_rp_d", g.rate_rp_d),
            ("rate_yaw_i", g.rate_yaw_i),
        ])?;
        c.within("tilt_max_deg", g.tilt_max_deg, 1.0, 89.0)?;
        if g.rate_hz / g.pos_rate_hz > LOOP_RATIO_MAX {
            return Err(c.fail(
                "pos_rate_hz",
                format!(
                    "expected at least control.rate_hz / {LOOP_RATIO_MAX} = {} Hz (the position loops run every rate_hz / pos_rate_hz attitude ticks), got {}",
                    g.rate_hz / LOOP_RATIO_MAX,
                    g.pos_rate_hz
                ),
            ));
        }
        // Cascade stability: the rate loops act through the motors (their
        // time constant) one controller period late; each outer loop is
        // slower than the loop it commands.
        let lag = rt.tau_up_s.max(rt.tau_down_s) + 1.0 / g.rate_hz;
        for (k, gain) in [("rate_rp_p", g.rate_rp_p), ("rate_yaw_p", g.rate_yaw_p)] {
            if gain * lag > RATE_LOOP_GAIN_LAG_MAX {
                return Err(c.fail(
                    k,
                    format!(
                        "expected at most {} 1/s ({RATE_LOOP_GAIN_LAG_MAX} / (max(rotors.tau_up_s, rotors.tau_down_s) + 1 / control.rate_hz) = {RATE_LOOP_GAIN_LAG_MAX} / {} s), got {}: the rate loop would diverge",
                        ranges::number(RATE_LOOP_GAIN_LAG_MAX / lag),
                        ranges::number(lag),
                        ranges::number(gain)
                    ),
                ));
            }
        }
        let vel_lag = rt.tau_up_s.max(rt.tau_down_s) + 1.0 / g.pos_rate_hz;
        if g.vel_z_p * vel_lag > RATE_LOOP_GAIN_LAG_MAX {
            return Err(c.fail(
                "vel_z_p",
                format!(
                    "expected at most {} 1/s ({RATE_LOOP_GAIN_LAG_MAX} / (max(rotors.tau_up_s, rotors.tau_down_s) + 1 / control.pos_rate_hz)), got {}: the climb-rate loop would diverge",
                    ranges::number(RATE_LOOP_GAIN_LAG_MAX / vel_lag),
                    ranges::number(g.vel_z_p)
                ),
            ));
        }
        ranges::check_nested_loops(
            &c,
            &[
                (g.att_rp_p, g.rate_rp_p, "att_rp_p", "rate_rp_p"),
                (g.att_yaw_p, g.rate_yaw_p, "att_yaw_p", "rate_yaw_p"),
                (g.vel_xy_p, 2.0 * g.att_rp_p, "vel_xy_p", "2 × att_rp_p"),
                (g.pos_p, g.vel_xy_p, "pos_p", "vel_xy_p"),
            ],
        )?;
        if g.pos_rate_hz > g.rate_hz {
            return Err(c.fail(
                "pos_rate_hz",
                format!(
                    "expected at most control.rate_hz = {} Hz (the position loops run every few ticks of the attitude loops), got {}",
                    g.rate_hz, g.pos_rate_hz
                ),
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
