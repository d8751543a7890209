//! The rover params file (`params/rover.toml`, `params/rover_skid.toml`).

use serde::Deserialize;

use crate::control::ground::GroundGains;
use crate::math::{GRAVITY_MPS2, Real};
use crate::model::ground::{RoverModel, Steering};
use crate::params::check::{Checker, ParamError};
use crate::params::sensors::SensorNoiseParams;

/// Steering kinds as written in params.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SteeringKind {
    /// Car-like front-wheel steering.
    Ackermann,
    /// Differential (skid) steering.
    Skid,
}

/// A ground rover.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RoverParams {
    /// Always `"rover"`.
    pub kind: String,
    /// A short name.
    pub name: String,
    /// Chassis and drive.
    pub chassis: Chassis,
    /// Autopilot gains and limits.
    #[serde(default)]
    pub control: GroundGains,
    /// The battery pack (`[battery]`; every key optional, the kind's default
    /// pack otherwise). Not part of the generated parameters.
    #[serde(
        default = "crate::params::battery::default_rover",
        deserialize_with = "crate::params::battery::de_rover",
        skip_serializing
    )]
    pub battery: crate::params::battery::BatteryParams,
    /// Navigation-sensor noise and timing (`[sensors]`; absent: exact).
    #[serde(default, skip_serializing_if = "SensorNoiseParams::is_off")]
    pub sensors: SensorNoiseParams,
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

impl RoverParams {
    /// Range checks, naming the key of the first failure.
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let join = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        let c = Checker::section(prefix, "chassis");
        let h = &self.chassis;
        c.all_positive(&[
            ("mass_kg", h.mass_kg),
            ("speed_max_mps", h.speed_max_mps),
            ("accel_max_mps2", h.accel_max_mps2),
            ("brake_max_mps2", h.brake_max_mps2),
            ("friction_coeff", h.friction_coeff),
            ("wheelbase_m", h.wheelbase_m),
            ("track_m", h.track_m),
            ("yaw_rate_max_degps", h.yaw_rate_max_degps),
            ("steer_tau_s", h.steer_tau_s),
            ("deck_radius_m", h.deck_radius_m),
        ])?;
        c.non_negative("rolling_coeff", h.rolling_coeff)?;
        c.non_negative("deck_height_m", h.deck_height_m)?;
        c.within("steer_max_deg", h.steer_max_deg, 1.0, 60.0)?;
        if h.accel_max_mps2 > h.friction_coeff * GRAVITY_MPS2 {
            return Err(c.fail(
                "accel_max_mps2",
                format!(
                    "expected at most the traction limit friction_coeff × g = {:.2} m/s²",
                    h.friction_coeff * GRAVITY_MPS2
                ),
            ));
        }
        if h.speed_max_mps / h.accel_max_mps2 < 0.1 {
            return Err(c.fail(
                "speed_max_mps",
                format!(
                    "speed_max_mps / accel_max_mps2 = {:.3e} s is below 0.1 s (top speed reached faster than the physics can follow)",
                    h.speed_max_mps / h.accel_max_mps2
                ),
            ));
        }
        check_gains(&join("control"), &self.control)?;
        crate::params::ranges::check(crate::params::VehicleKind::Rover, self, prefix)?;
        self.battery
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

/// Checks a `[control]` table of ground gains.
///
/// # Errors
/// [`ParamError`] naming the key.
pub fn check_gains(prefix: &str, g: &GroundGains) -> Result<(), ParamError> {
    let c = Checker::new(prefix.to_string());
    c.all_positive(&[
        ("rate_hz", g.rate_hz),
        ("cruise_speed_mps", g.cruise_speed_mps),
        ("speed_max_mps", g.speed_max_mps),
        ("decel_plan_mps2", g.decel_plan_mps2),
        ("speed_p", g.speed_p),
        ("heading_p", g.heading_p),
        ("yaw_rate_max_degps", g.yaw_rate_max_degps),
        ("yaw_rate_p", g.yaw_rate_p),
        ("lookahead_m", g.lookahead_m),
        ("accept_radius_m", g.accept_radius_m),
        ("corner_error_m", g.corner_error_m),
        ("station_p", g.station_p),
    ])?;
    c.all_non_negative(&[
        ("speed_i", g.speed_i),
        ("yaw_rate_i", g.yaw_rate_i),
        ("lookahead_time_s", g.lookahead_time_s),
        ("station_i", g.station_i),
    ])?;
    if g.cruise_speed_mps > g.speed_max_mps {
        return Err(c.fail("cruise_speed_mps", "expected at most speed_max_mps"));
    }
    Ok(())
}
