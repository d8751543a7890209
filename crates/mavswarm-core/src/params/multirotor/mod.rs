//! The multirotor params file (`params/quad.toml` and friends).

use serde::Deserialize;

use crate::control::mixer::Mixer;
use crate::control::multirotor::McGains;
use crate::math::{Matrix3, Real, Vector3};
use crate::model::RigidBody;
use crate::model::multirotor::{MAX_ROTORS, MultirotorModel, Rotor};
use crate::params::check::{self, Checker, ParamError, Rule};
use crate::params::common::kind_params;
use crate::params::ranges::{self, INERTIA_MIN_KG_M2, check_spd};

mod rules;
pub use rules::{COMBINATION_RULES, KEY_RULES};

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

kind_params! {
    /// A multirotor airframe.
    pub struct MultirotorParams, file "file::MultirotorParams",
        battery "crate::params::battery::default_multirotor" "crate::params::battery::de_multirotor",
    {
        /// Mass properties and drag.
        pub airframe: Airframe,
        /// Rotor layout and propulsion.
        pub rotors: Rotors,
        /// Autopilot gains and limits.
        #[serde(default)]
        pub control: McGains,
    }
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
    /// Range and consistency checks, naming the key of the first failure:
    /// the [`KEY_RULES`], the range tables ([`ranges::check`]), the
    /// battery, then the [`COMBINATION_RULES`].
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        check::run(prefix, self, KEY_RULES)?;
        ranges::check(super::VehicleKind::Multirotor, self, prefix)?;
        self.common
            .battery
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
