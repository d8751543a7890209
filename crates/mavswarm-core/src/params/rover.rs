//! The rover params file (`params/rover.toml`, `params/rover_skid.toml`).

use serde::Deserialize;

use crate::control::ground::GroundGains;
use crate::math::{GRAVITY_MPS2, Real};
use crate::model::ground::{RoverModel, Steering};
use crate::params::check::{self, ParamError, Rule, join};
use crate::params::common::kind_params;
pub use crate::params::ground::{GAIN_RULES, check_gains};

/// Steering kinds as written in params.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SteeringKind {
    /// Car-like front-wheel steering.
    Ackermann,
    /// Differential (skid) steering.
    Skid,
}

kind_params! {
    /// A ground rover.
    pub struct RoverParams, file "file::RoverParams",
        battery "crate::params::battery::default_rover" "crate::params::battery::de_rover",
    {
        /// Chassis and drive.
        pub chassis: Chassis,
        /// Autopilot gains and limits.
        #[serde(default)]
        pub control: GroundGains,
    }
}

/// Chassis, drive and steering figures.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Chassis {
    /// Steering kind.
    pub steering: SteeringKind,
    /// Mass, kg.
    pub mass_kg: Real,
    /// Top speed on the flat, m/s.
    pub speed_max_mps: Real,
    /// Acceleration at full throttle from rest, m/s².
    pub accel_max_mps2: Real,
    /// Largest braking deceleration, m/s².
    pub brake_max_mps2: Real,
    /// Tyre friction coefficient μ.
    pub friction_coeff: Real,
    /// Rolling-resistance coefficient.
    pub rolling_coeff: Real,
    /// Wheelbase, m.
    pub wheelbase_m: Real,
    /// Track width, m.
    pub track_m: Real,
    /// Largest wheel angle, deg (Ackermann).
    pub steer_max_deg: Real,
    /// Yaw rate at full differential, deg/s (skid).
    pub yaw_rate_max_degps: Real,
    /// Steering lag, s.
    pub steer_tau_s: Real,
    /// Deck height above the ground, m.
    pub deck_height_m: Real,
    /// Deck radius, m.
    pub deck_radius_m: Real,
}

/// The `[chassis]` checks, in the order their failures are reported.
/// Every key is also in [`crate::params::ranges::ROVER`], checked after
/// these (with its own message, so these stay).
pub const CHASSIS_RULES: &[Rule<RoverParams>] = &[
    Rule::positive("chassis", "mass_kg", |p| p.chassis.mass_kg),
    Rule::positive("chassis", "speed_max_mps", |p| p.chassis.speed_max_mps),
    Rule::positive("chassis", "accel_max_mps2", |p| p.chassis.accel_max_mps2),
    Rule::positive("chassis", "brake_max_mps2", |p| p.chassis.brake_max_mps2),
    Rule::positive("chassis", "friction_coeff", |p| p.chassis.friction_coeff),
    Rule::positive("chassis", "wheelbase_m", |p| p.chassis.wheelbase_m),
    Rule::positive("chassis", "track_m", |p| p.chassis.track_m),
    Rule::positive("chassis", "yaw_rate_max_degps", |p| {
        p.chassis.yaw_rate_max_degps
    }),
    Rule::positive("chassis", "steer_tau_s", |p| p.chassis.steer_tau_s),
    Rule::positive("chassis", "deck_radius_m", |p| p.chassis.deck_radius_m),
    Rule::non_negative("chassis", "rolling_coeff", |p| p.chassis.rolling_coeff),
    Rule::non_negative("chassis", "deck_height_m", |p| p.chassis.deck_height_m),
    Rule::within("chassis", "steer_max_deg", 1.0, 60.0, |p| {
        p.chassis.steer_max_deg
    }),
    Rule::check(
        "chassis",
        "accel_max_mps2",
        "at most the traction limit friction_coeff × g",
        |p| {
            let h = &p.chassis;
            if h.accel_max_mps2 > h.friction_coeff * GRAVITY_MPS2 {
                return Err(format!(
                    "expected at most the traction limit friction_coeff × g = {:.2} m/s²",
                    h.friction_coeff * GRAVITY_MPS2
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "chassis",
        "speed_max_mps",
        "speed_max_mps / accel_max_mps2 at least 0.1 s",
        |p| {
            let h = &p.chassis;
            if h.speed_max_mps / h.accel_max_mps2 < 0.1 {
                return Err(format!(
                    "speed_max_mps / accel_max_mps2 = {:.3e} s is below 0.1 s (top speed reached faster than the physics can follow)",
                    h.speed_max_mps / h.accel_max_mps2
                ));
            }
            Ok(())
        },
    ),
];

impl RoverParams {
    /// Range checks, naming the key of the first failure: the
    /// [`CHASSIS_RULES`], the `[control]` gains ([`check_gains`]), the
    /// range tables ([`crate::params::ranges::check`]) and the battery.
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        check::run(prefix, self, CHASSIS_RULES)?;
        check_gains(&join(prefix, "control"), &self.control)?;
        crate::params::ranges::check(crate::params::VehicleKind::Rover, self, prefix)?;
        self.common
            .battery
            .validate(crate::params::VehicleKind::Rover, prefix)
    }

    /// The model these params describe.
    pub fn model(&self) -> RoverModel {
        let h = &self.chassis;
        RoverModel {
            steering: match h.steering {
                SteeringKind::Ackermann => Steering::Ackermann,
                SteeringKind::Skid => Steering::Skid,
            },
            mass_kg: h.mass_kg,
            speed_max_mps: h.speed_max_mps,
            accel_max_mps2: h.accel_max_mps2,
            brake_max_mps2: h.brake_max_mps2,
            friction_coeff: h.friction_coeff,
            rolling_coeff: h.rolling_coeff,
            wheelbase_m: h.wheelbase_m,
            track_m: h.track_m,
            steer_max_rad: h.steer_max_deg.to_radians(),
            yaw_rate_max_radps: h.yaw_rate_max_degps.to_radians(),
            steer_tau_s: h.steer_tau_s,
            deck_height_m: h.deck_height_m,
            deck_radius_m: h.deck_radius_m,
            gravity_mps2: GRAVITY_MPS2,
        }
    }
}
