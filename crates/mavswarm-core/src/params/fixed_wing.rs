//! The fixed-wing params file (`params/plane.toml`).

use serde::Deserialize;

use crate::control::fixed_wing::FwGains;
use crate::math::{Matrix3, Real};
use crate::model::RigidBody;
use crate::model::fixed_wing::{Actuator, AeroCoeffs, FixedWingModel, Ground, Propulsion};
use crate::params::check::{self, ParamError, Rule};
use crate::params::ranges::{self, INERTIA_MIN_KG_M2, check_spd};
use crate::params::sensors::SensorNoiseParams;

/// Smallest wing loading mass / wing area, kg/m².
pub const WING_LOADING_MIN: Real = 1.0;
/// Largest wing loading mass / wing area, kg/m².
pub const WING_LOADING_MAX: Real = 1000.0;
/// Smallest wing aspect ratio span² / area.
pub const ASPECT_RATIO_MIN: Real = 0.5;
/// Largest wing aspect ratio span² / area.
pub const ASPECT_RATIO_MAX: Real = 50.0;
/// Largest propeller tip speed at full throttle standing still, m/s (the
/// speed of sound; the Aerosonde: 155).
pub const PROP_TIP_SPEED_MAX_MPS: Real = 343.0;
/// Largest static thrust at full throttle per weight (the Aerosonde: 0.8).
pub const STATIC_THRUST_TO_WEIGHT_MAX: Real = 5.0;
/// The airspeed at which the damping checks are made, per cruise airspeed.
pub const DAMPING_AIRSPEED_PER_CRUISE: Real = 2.0;
/// Smallest angular-rate time constant of the aero damping derivatives,
/// in physics steps ([`ranges::PHYSICS_DT_REF_S`]). The Aerosonde at twice
/// its cruise: roll 5.5, pitch 24, yaw 63.
pub const AERO_DAMPING_MIN_STEPS: Real = 2.0;
/// Largest product of a damper's (SAS) loop gain at cruise and its lag
/// (the surface time constant plus one controller period): above about 2
/// the damper pumps the motion it should damp (the Aerosonde: roll 0.19,
/// pitch 0.46, yaw 0.14).
pub const DAMPER_GAIN_LAG_MAX: Real = 2.0;

/// A fixed-wing airframe.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FixedWingParams {
    /// Always `"fixed_wing"`.
    pub kind: String,
    /// A short name for the airframe (`aerosonde`).
    pub name: String,
    /// Mass and inertia.
    pub airframe: FwAirframe,
    /// Wing geometry and air density.
    pub geometry: FwGeometry,
    /// Aerodynamic coefficients.
    pub aero: FwAero,
    /// Motor and propeller.
    pub propulsion: FwPropulsion,
    /// Actuator limits and lags.
    pub actuators: FwActuators,
    /// Wheels, runway and touchdown limits.
    pub ground: FwGround,
    /// Takeoff and landing.
    pub flight: FwFlight,
    /// Autopilot gains and limits.
    #[serde(default)]
    pub control: FwGains,
    /// The battery pack (`[battery]`; every key optional, the kind's default
    /// pack otherwise). Not part of the generated parameters.
    #[serde(
        default = "crate::params::battery::default_fixed_wing",
        deserialize_with = "crate::params::battery::de_fixed_wing",
        skip_serializing
    )]
    pub battery: crate::params::battery::BatteryParams,
    /// Navigation-sensor noise and timing (`[sensors]`; absent: exact).
    #[serde(default, skip_serializing_if = "SensorNoiseParams::is_off")]
    pub sensors: SensorNoiseParams,
}

/// Mass and inertia.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwAirframe {
    /// Mass, kg.
    pub mass_kg: Real,
    /// Roll inertia Jx, kg·m².
    pub jx_kg_m2: Real,
    /// Pitch inertia Jy, kg·m².
    pub jy_kg_m2: Real,
    /// Yaw inertia Jz, kg·m².
    pub jz_kg_m2: Real,
    /// Product of inertia Jxz = ∫xz dm, kg·m².
    pub jxz_kg_m2: Real,
}

/// Wing geometry and air density.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwGeometry {
    /// Wing area S, m².
    pub wing_area_m2: Real,
    /// Span b, m.
    pub span_m: Real,
    /// Mean chord c, m.
    pub chord_m: Real,
    /// Air density ρ, kg/m³.
    pub air_density_kg_m3: Real,
}

/// Aerodynamic coefficients (per rad where angular).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwAero {
    /// Lift coefficient at α = 0.
    pub c_l0: Real,
    /// Lift slope C_Lα, 1/rad.
    pub c_l_alpha_per_rad: Real,
    /// Lift due to pitch rate C_Lq (per c/2Va).
    pub c_l_q: Real,
    /// Lift due to elevator C_Lδe, 1/rad.
    pub c_l_de_per_rad: Real,
    /// Drag at α = 0 (linear drag model only).
    pub c_d0: Real,
    /// Drag slope C_Dα (linear drag model only), 1/rad.
    pub c_d_alpha_per_rad: Real,
    /// Drag due to pitch rate C_Dq.
    pub c_d_q: Real,
    /// Drag due to elevator C_Dδe, 1/rad.
    pub c_d_de_per_rad: Real,
    /// Parasitic drag C_Dp of the quadratic polar.
    pub c_d_p: Real,
    /// True: C_D = C_Dp + (C_L0 + C_Lα α)²/(π e AR); false: C_D0 + C_Dα α.
    pub drag_polar: bool,
    /// Oswald efficiency e.
    pub oswald: Real,
    /// Pitching moment at α = 0.
    pub c_m0: Real,
    /// Pitch stiffness C_mα, 1/rad (negative: stable).
    pub c_m_alpha_per_rad: Real,
    /// Pitch damping C_mq (per c/2Va).
    pub c_m_q: Real,
    /// Elevator power C_mδe, 1/rad.
    pub c_m_de_per_rad: Real,
    /// Sharpness M of the blend to flat-plate coefficients past the stall.
    pub stall_sharpness: Real,
    /// Stall angle α₀, rad.
    pub stall_alpha_rad: Real,
    /// Side force at β = 0.
    pub c_y0: Real,
    /// Side force due to sideslip C_Yβ, 1/rad.
    pub c_y_beta_per_rad: Real,
    /// Side force due to roll rate (per b/2Va).
    pub c_y_p: Real,
    /// Side force due to yaw rate (per b/2Va).
    pub c_y_r: Real,
    /// Side force due to aileron, 1/rad.
    pub c_y_da_per_rad: Real,
    /// Side force due to rudder, 1/rad.
    pub c_y_dr_per_rad: Real,
    /// Rolling moment at β = 0.
    pub c_ell0: Real,
    /// Dihedral effect C_lβ, 1/rad.
    pub c_ell_beta_per_rad: Real,
    /// Roll damping C_lp (per b/2Va).
    pub c_ell_p: Real,
    /// Roll due to yaw rate C_lr (per b/2Va).
    pub c_ell_r: Real,
    /// Aileron power C_lδa, 1/rad.
    pub c_ell_da_per_rad: Real,
    /// Roll due to rudder C_lδr, 1/rad.
    pub c_ell_dr_per_rad: Real,
    /// Yawing moment at β = 0.
    pub c_n0: Real,
    /// Weathercock stability C_nβ, 1/rad.
    pub c_n_beta_per_rad: Real,
    /// Yaw due to roll rate C_np (per b/2Va).
    pub c_n_p: Real,
    /// Yaw damping C_nr (per b/2Va).
    pub c_n_r: Real,
    /// Adverse yaw of the aileron C_nδa, 1/rad.
    pub c_n_da_per_rad: Real,
    /// Rudder power C_nδr, 1/rad.
    pub c_n_dr_per_rad: Real,
}

/// Motor and propeller.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwPropulsion {
    /// Propeller diameter, m.
    pub prop_diameter_m: Real,
    /// Motor KV, rpm per volt.
    pub motor_kv_rpm_per_v: Real,
    /// Winding resistance, Ω.
    pub motor_resistance_ohm: Real,
    /// No-load current, A.
    pub no_load_current_a: Real,
    /// Battery voltage at full throttle, V.
    pub voltage_max_v: Real,
    /// Thrust coefficient fit [C_T0, C_T1, C_T2] in the advance ratio J.
    pub c_t: [Real; 3],
    /// Torque coefficient fit [C_Q0, C_Q1, C_Q2] in J.
    pub c_q: [Real; 3],
}

/// One surface's limits and lag.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwSurface {
    /// Largest deflection either way, degrees.
    pub limit_deg: Real,
    /// First-order time constant, s.
    pub tau_s: Real,
    /// Largest rate, deg/s.
    pub rate_max_degps: Real,
}

/// The throttle channel.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwThrottle {
    /// First-order time constant, s.
    pub tau_s: Real,
    /// Largest rate, 1/s (full range per second).
    pub rate_max_per_s: Real,
}

/// Actuator limits and lags.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwActuators {
    /// Elevator.
    pub elevator: FwSurface,
    /// Aileron.
    pub aileron: FwSurface,
    /// Rudder.
    pub rudder: FwSurface,
    /// Throttle.
    pub throttle: FwThrottle,
}

/// Wheels, runway and touchdown limits.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwGround {
    /// Rolling friction coefficient.
    pub rolling_friction: Real,
    /// Braking friction coefficient (throttle idle).
    pub brake_friction: Real,
    /// Nose-wheel steering, yaw rate per m/s of speed per rad of rudder, 1/m.
    pub steer_per_m: Real,
    /// Pitch resting on the wheels, degrees.
    pub pitch_on_wheels_deg: Real,
    /// Pitch at which the tail strikes, degrees.
    pub pitch_max_deg: Real,
    /// Hardest survivable touchdown sink rate, m/s.
    pub touchdown_sink_max_mps: Real,
    /// Largest survivable roll at touchdown, degrees.
    pub touchdown_roll_max_deg: Real,
}

/// How the plane leaves the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LaunchMethod {
    /// A takeoff roll on the runway heading.
    Runway,
    /// A hand or catapult launch at `launch_speed_mps`.
    Catapult,
}

/// Takeoff and landing.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FwFlight {
    /// `runway` or `catapult`.
    pub launch: LaunchMethod,
    /// Speed given by a catapult or hand launch, m/s.
    pub launch_speed_mps: Real,
    /// Airspeed at which the takeoff roll rotates, m/s.
    pub rotate_speed_mps: Real,
    /// Pitch held while climbing out, degrees.
    pub climb_out_pitch_deg: Real,
    /// Height above ground below which the climb-out holds that pitch, m.
    pub climb_out_pitch_alt_m: Real,
    /// Lowest takeoff altitude above home, m (lower requests are raised).
    pub takeoff_alt_min_m: Real,
    /// Glide-slope angle of the final approach, degrees.
    pub glide_slope_deg: Real,
    /// Length of the final approach, m.
    pub approach_length_m: Real,
    /// Approach airspeed, m/s.
    pub approach_airspeed_mps: Real,
    /// Height of the flare, m.
    pub flare_alt_m: Real,
    /// Sink rate aimed for at touchdown, m/s.
    pub flare_sink_mps: Real,
}

/// The per-key checks, before the range tables, section by section, in
/// the order their failures are reported. Every key is also in
/// [`ranges::FIXED_WING`], checked after these (with its own message, so
/// these stay).
pub const KEY_RULES: &[Rule<FixedWingParams>] = &[
    Rule::positive("airframe", "mass_kg", |p| p.airframe.mass_kg),
    Rule::positive("airframe", "jx_kg_m2", |p| p.airframe.jx_kg_m2),
    Rule::positive("airframe", "jy_kg_m2", |p| p.airframe.jy_kg_m2),
    Rule::positive("airframe", "jz_kg_m2", |p| p.airframe.jz_kg_m2),
    Rule::finite("airframe", "jxz_kg_m2", |p| p.airframe.jxz_kg_m2),
    Rule::fails_if(
        "airframe",
        "jxz_kg_m2",
        "expected Jx·Jz > Jxz² (a positive-definite inertia tensor)",
        |p| {
            let af = &p.airframe;
            af.jx_kg_m2 * af.jz_kg_m2 <= af.jxz_kg_m2 * af.jxz_kg_m2
        },
    ),
    // Before anything inverts it (`RigidBody::new`).
    Rule::check(
        "airframe",
        "jxz_kg_m2",
        "an inertia tensor with principal values of at least INERTIA_MIN_KG_M2, condition at most INERTIA_CONDITION_MAX",
        |p| {
            check_spd(
                &p.inertia(),
                INERTIA_MIN_KG_M2,
                crate::params::multirotor::INERTIA_CONDITION_MAX,
            )
            .map_err(|m| format!("the inertia tensor: {m}"))
        },
    ),
    Rule::positive("geometry", "wing_area_m2", |p| p.geometry.wing_area_m2),
    Rule::positive("geometry", "span_m", |p| p.geometry.span_m),
    Rule::positive("geometry", "chord_m", |p| p.geometry.chord_m),
    Rule::within("geometry", "air_density_kg_m3", 0.1, 2.0, |p| {
        p.geometry.air_density_kg_m3
    }),
    Rule::finite("aero", "c_l0", |p| p.aero.c_l0),
    Rule::finite("aero", "c_l_q", |p| p.aero.c_l_q),
    Rule::finite("aero", "c_l_de_per_rad", |p| p.aero.c_l_de_per_rad),
    Rule::finite("aero", "c_d_alpha_per_rad", |p| p.aero.c_d_alpha_per_rad),
    Rule::finite("aero", "c_d_q", |p| p.aero.c_d_q),
    Rule::finite("aero", "c_d_de_per_rad", |p| p.aero.c_d_de_per_rad),
    Rule::finite("aero", "c_m0", |p| p.aero.c_m0),
    Rule::finite("aero", "c_y0", |p| p.aero.c_y0),
    Rule::finite("aero", "c_y_beta_per_rad", |p| p.aero.c_y_beta_per_rad),
    Rule::finite("aero", "c_y_p", |p| p.aero.c_y_p),
    Rule::finite("aero", "c_y_r", |p| p.aero.c_y_r),
    Rule::finite("aero", "c_y_da_per_rad", |p| p.aero.c_y_da_per_rad),
    Rule::finite("aero", "c_y_dr_per_rad", |p| p.aero.c_y_dr_per_rad),
    Rule::finite("aero", "c_ell0", |p| p.aero.c_ell0),
    Rule::finite("aero", "c_ell_beta_per_rad", |p| p.aero.c_ell_beta_per_rad),
    Rule::finite("aero", "c_ell_r", |p| p.aero.c_ell_r),
    Rule::finite("aero", "c_ell_dr_per_rad", |p| p.aero.c_ell_dr_per_rad),
    Rule::finite("aero", "c_n0", |p| p.aero.c_n0),
    Rule::finite("aero", "c_n_beta_per_rad", |p| p.aero.c_n_beta_per_rad),
    Rule::finite("aero", "c_n_p", |p| p.aero.c_n_p),
    Rule::finite("aero", "c_n_da_per_rad", |p| p.aero.c_n_da_per_rad),
    Rule::finite("aero", "c_n_dr_per_rad", |p| p.aero.c_n_dr_per_rad),
    Rule::positive("aero", "c_l_alpha_per_rad", |p| p.aero.c_l_alpha_per_rad),
    Rule::non_negative("aero", "c_d0", |p| p.aero.c_d0),
    Rule::non_negative("aero", "c_d_p", |p| p.aero.c_d_p),
    Rule::within("aero", "oswald", 0.3, 1.0, |p| p.aero.oswald),
    Rule::positive("aero", "stall_sharpness", |p| p.aero.stall_sharpness),
    Rule::within("aero", "stall_alpha_rad", 0.05, 1.2, |p| {
        p.aero.stall_alpha_rad
    }),
    // Static stability and damping: the autopilot assumes them.
    Rule::fails_if(
        "aero",
        "c_m_alpha_per_rad",
        "expected a negative pitch stiffness (statically stable airframe)",
        |p| !p.aero.c_m_alpha_per_rad.is_finite() || p.aero.c_m_alpha_per_rad >= 0.0,
    ),
    Rule::check("aero", "c_m_q", "a negative number", |p| {
        negative(p.aero.c_m_q)
    }),
    Rule::check("aero", "c_ell_p", "a negative number", |p| {
        negative(p.aero.c_ell_p)
    }),
    Rule::check("aero", "c_n_r", "a negative number", |p| {
        negative(p.aero.c_n_r)
    }),
    Rule::check("aero", "c_m_de_per_rad", "a negative number", |p| {
        negative(p.aero.c_m_de_per_rad)
    }),
    Rule::fails_if(
        "aero",
        "c_ell_da_per_rad",
        "expected a positive aileron power (positive aileron rolls right)",
        |p| !p.aero.c_ell_da_per_rad.is_finite() || p.aero.c_ell_da_per_rad <= 0.0,
    ),
    Rule::positive("propulsion", "prop_diameter_m", |p| {
        p.propulsion.prop_diameter_m
    }),
    Rule::positive("propulsion", "motor_kv_rpm_per_v", |p| {
        p.propulsion.motor_kv_rpm_per_v
    }),
    Rule::positive("propulsion", "motor_resistance_ohm", |p| {
        p.propulsion.motor_resistance_ohm
    }),
    Rule::non_negative("propulsion", "no_load_current_a", |p| {
        p.propulsion.no_load_current_a
    }),
    Rule::positive("propulsion", "voltage_max_v", |p| {
        p.propulsion.voltage_max_v
    }),
    Rule::finite("propulsion", "c_t[0]", |p| p.propulsion.c_t[0]),
    Rule::finite("propulsion", "c_q[0]", |p| p.propulsion.c_q[0]),
    Rule::finite("propulsion", "c_t[1]", |p| p.propulsion.c_t[1]),
    Rule::finite("propulsion", "c_q[1]", |p| p.propulsion.c_q[1]),
    Rule::finite("propulsion", "c_t[2]", |p| p.propulsion.c_t[2]),
    Rule::finite("propulsion", "c_q[2]", |p| p.propulsion.c_q[2]),
    Rule::positive("propulsion", "c_t[0]", |p| p.propulsion.c_t[0]),
    Rule::positive("propulsion", "c_q[0]", |p| p.propulsion.c_q[0]),
    Rule::within("actuators", "elevator.limit_deg", 1.0, 60.0, |p| {
        p.actuators.elevator.limit_deg
    }),
    Rule::positive("actuators", "elevator.tau_s", |p| {
        p.actuators.elevator.tau_s
    }),
    Rule::positive("actuators", "elevator.rate_max_degps", |p| {
        p.actuators.elevator.rate_max_degps
    }),
    Rule::within("actuators", "aileron.limit_deg", 1.0, 60.0, |p| {
        p.actuators.aileron.limit_deg
    }),
    Rule::positive("actuators", "aileron.tau_s", |p| p.actuators.aileron.tau_s),
    Rule::positive("actuators", "aileron.rate_max_degps", |p| {
        p.actuators.aileron.rate_max_degps
    }),
    Rule::within("actuators", "rudder.limit_deg", 1.0, 60.0, |p| {
        p.actuators.rudder.limit_deg
    }),
    Rule::positive("actuators", "rudder.tau_s", |p| p.actuators.rudder.tau_s),
    Rule::positive("actuators", "rudder.rate_max_degps", |p| {
        p.actuators.rudder.rate_max_degps
    }),
    Rule::positive("actuators", "throttle.tau_s", |p| {
        p.actuators.throttle.tau_s
    }),
    Rule::positive("actuators", "throttle.rate_max_per_s", |p| {
        p.actuators.throttle.rate_max_per_s
    }),
    Rule::within("ground", "rolling_friction", 0.0, 1.0, |p| {
        p.ground.rolling_friction
    }),
    Rule::within("ground", "brake_friction", 0.0, 1.5, |p| {
        p.ground.brake_friction
    }),
    Rule::non_negative("ground", "steer_per_m", |p| p.ground.steer_per_m),
    Rule::within("ground", "pitch_on_wheels_deg", -10.0, 15.0, |p| {
        p.ground.pitch_on_wheels_deg
    }),
    Rule::within("ground", "pitch_max_deg", 0.0, 30.0, |p| {
        p.ground.pitch_max_deg
    }),
    Rule::fails_if(
        "ground",
        "pitch_max_deg",
        "expected at least pitch_on_wheels_deg",
        |p| p.ground.pitch_max_deg < p.ground.pitch_on_wheels_deg,
    ),
    Rule::positive("ground", "touchdown_sink_max_mps", |p| {
        p.ground.touchdown_sink_max_mps
    }),
    Rule::within("ground", "touchdown_roll_max_deg", 1.0, 60.0, |p| {
        p.ground.touchdown_roll_max_deg
    }),
    Rule::positive("flight", "launch_speed_mps", |p| p.flight.launch_speed_mps),
    Rule::positive("flight", "rotate_speed_mps", |p| p.flight.rotate_speed_mps),
    Rule::within("flight", "climb_out_pitch_deg", 0.0, 30.0, |p| {
        p.flight.climb_out_pitch_deg
    }),
    Rule::non_negative("flight", "climb_out_pitch_alt_m", |p| {
        p.flight.climb_out_pitch_alt_m
    }),
    Rule::positive("flight", "takeoff_alt_min_m", |p| {
        p.flight.takeoff_alt_min_m
    }),
    Rule::within("flight", "glide_slope_deg", 1.0, 15.0, |p| {
        p.flight.glide_slope_deg
    }),
    Rule::positive("flight", "approach_length_m", |p| {
        p.flight.approach_length_m
    }),
    Rule::positive("flight", "approach_airspeed_mps", |p| {
        p.flight.approach_airspeed_mps
    }),
    Rule::positive("flight", "flare_alt_m", |p| p.flight.flare_alt_m),
    Rule::positive("flight", "flare_sink_mps", |p| p.flight.flare_sink_mps),
    Rule::positive("control", "rate_hz", |p| p.control.rate_hz),
    Rule::positive("control", "roll_p", |p| p.control.roll_p),
    Rule::positive("control", "pitch_p", |p| p.control.pitch_p),
    Rule::positive("control", "course_p", |p| p.control.course_p),
    Rule::positive("control", "alt_p", |p| p.control.alt_p),
    Rule::positive("control", "climb_p", |p| p.control.climb_p),
    Rule::positive("control", "speed_p", |p| p.control.speed_p),
    Rule::positive("control", "yaw_washout_s", |p| p.control.yaw_washout_s),
    Rule::positive("control", "climb_rate_max_mps", |p| {
        p.control.climb_rate_max_mps
    }),
    Rule::positive("control", "sink_rate_max_mps", |p| {
        p.control.sink_rate_max_mps
    }),
    Rule::positive("control", "airspeed_cruise_mps", |p| {
        p.control.airspeed_cruise_mps
    }),
    Rule::positive("control", "airspeed_min_mps", |p| {
        p.control.airspeed_min_mps
    }),
    Rule::positive("control", "airspeed_max_mps", |p| {
        p.control.airspeed_max_mps
    }),
    Rule::positive("control", "loiter_radius_m", |p| p.control.loiter_radius_m),
    Rule::positive("control", "line_gain_per_m", |p| p.control.line_gain_per_m),
    Rule::positive("control", "orbit_gain", |p| p.control.orbit_gain),
    Rule::non_negative("control", "roll_i", |p| p.control.roll_i),
    Rule::non_negative("control", "roll_damper", |p| p.control.roll_damper),
    Rule::non_negative("control", "pitch_i", |p| p.control.pitch_i),
    Rule::non_negative("control", "pitch_damper", |p| p.control.pitch_damper),
    Rule::non_negative("control", "yaw_damper", |p| p.control.yaw_damper),
    Rule::non_negative("control", "beta_p", |p| p.control.beta_p),
    Rule::non_negative("control", "beta_i", |p| p.control.beta_i),
    Rule::non_negative("control", "course_i", |p| p.control.course_i),
    Rule::non_negative("control", "climb_i", |p| p.control.climb_i),
    Rule::non_negative("control", "speed_i", |p| p.control.speed_i),
    Rule::within("control", "bank_max_deg", 5.0, 75.0, |p| {
        p.control.bank_max_deg
    }),
    Rule::within("control", "pitch_max_deg", 1.0, 60.0, |p| {
        p.control.pitch_max_deg
    }),
    Rule::within("control", "pitch_min_deg", -60.0, -1.0, |p| {
        p.control.pitch_min_deg
    }),
    Rule::within("control", "stall_margin", 1.0, 3.0, |p| {
        p.control.stall_margin
    }),
    Rule::within("control", "line_approach_max_deg", 5.0, 89.0, |p| {
        p.control.line_approach_max_deg
    }),
    Rule::fails_if(
        "control",
        "airspeed_min_mps",
        "expected at most airspeed_max_mps",
        |p| p.control.airspeed_min_mps > p.control.airspeed_max_mps,
    ),
];

/// The checks across keys (aspect ratio, authority, loop gains), after
/// the range tables (every key is then in its range), in the order their
/// failures are reported.
pub const COMBINATION_RULES: &[Rule<FixedWingParams>] = &[
    Rule::check(
        "geometry",
        "span_m",
        "aspect ratio span² / wing_area in [ASPECT_RATIO_MIN, ASPECT_RATIO_MAX]",
        |p| {
            let geo = &p.geometry;
            let aspect = geo.span_m * geo.span_m / geo.wing_area_m2;
            if !(ASPECT_RATIO_MIN..=ASPECT_RATIO_MAX).contains(&aspect) {
                return Err(format!(
                    "aspect ratio span² / wing_area = {aspect:.3} outside [{ASPECT_RATIO_MIN}, {ASPECT_RATIO_MAX}]"
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "geometry",
        "chord_m",
        "chord × span / wing_area in [0.2, 5]",
        |p| {
            let geo = &p.geometry;
            let mac = geo.chord_m * geo.span_m / geo.wing_area_m2;
            if !(0.2..=5.0).contains(&mac) {
                return Err(format!(
                    "chord × span / wing_area = {mac:.3} outside [0.2, 5] (the chord does not fit the wing)"
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "airframe",
        "mass_kg",
        "wing loading in [WING_LOADING_MIN, WING_LOADING_MAX]",
        |p| {
            let loading = p.airframe.mass_kg / p.geometry.wing_area_m2;
            if !(WING_LOADING_MIN..=WING_LOADING_MAX).contains(&loading) {
                return Err(format!(
                    "wing loading mass / wing_area = {loading:.3} kg/m² outside [{WING_LOADING_MIN}, {WING_LOADING_MAX}]"
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "airframe",
        "jx_kg_m2",
        "radius of gyration in [span / 100, span]",
        |p| p.gyration("jx_kg_m2", p.airframe.jx_kg_m2),
    ),
    Rule::check(
        "airframe",
        "jy_kg_m2",
        "radius of gyration in [span / 100, span]",
        |p| p.gyration("jy_kg_m2", p.airframe.jy_kg_m2),
    ),
    Rule::check(
        "airframe",
        "jz_kg_m2",
        "radius of gyration in [span / 100, span]",
        |p| p.gyration("jz_kg_m2", p.airframe.jz_kg_m2),
    ),
    // A rigid body's principal moments obey the triangle inequality; a
    // tensor that breaks it drives the gyroscopic term ω × Jω beyond what
    // the physics step integrates.
    Rule::check(
        "airframe",
        "jx_kg_m2",
        "principal moments that obey the triangle inequality",
        |p| {
            let e = p.inertia().symmetric_eigenvalues();
            let sum = e[0] + e[1] + e[2];
            if e.iter().any(|&m| m > (sum - m) * (1.0 + 1e-6)) {
                return Err(format!(
                    "principal moments ({}, {}, {}) kg·m² break the triangle inequality (each at most the sum of the other two): no rigid body has them",
                    ranges::number(e[0]),
                    ranges::number(e[1]),
                    ranges::number(e[2])
                ));
            }
            Ok(())
        },
    ),
    // The roll–yaw rate derivatives dissipate: with C_ℓp, C_nr < 0 the
    // matrix [[C_ℓp, C_ℓr], [C_np, C_nr]] needs a positive determinant,
    // else one lateral rate mode grows without bound.
    Rule::check(
        "aero",
        "c_n_p",
        "c_ell_p × c_n_r > c_ell_r × c_n_p",
        |p| {
            let ar = &p.aero;
            let det = ar.c_ell_p * ar.c_n_r - ar.c_ell_r * ar.c_n_p;
            if det <= 0.0 {
                return Err(format!(
                    "expected c_ell_p × c_n_r > c_ell_r × c_n_p (roll and yaw rate damping that dissipates), got {} ≤ {}",
                    ranges::number(ar.c_ell_p * ar.c_n_r),
                    ranges::number(ar.c_ell_r * ar.c_n_p)
                ));
            }
            Ok(())
        },
    ),
    // The airspeed loop acts through the throttle lag.
    Rule::check(
        "control",
        "speed_p",
        "gain × throttle lag at most DAMPER_GAIN_LAG_MAX",
        |p| {
            let cg = &p.control;
            let speed_lag = p.actuators.throttle.tau_s + 1.0 / cg.rate_hz;
            if cg.speed_p * speed_lag > DAMPER_GAIN_LAG_MAX {
                return Err(format!(
                    "expected at most {} ({DAMPER_GAIN_LAG_MAX} / (actuators.throttle.tau_s + 1 / control.rate_hz)), got {}: the airspeed loop would diverge",
                    ranges::number(DAMPER_GAIN_LAG_MAX / speed_lag),
                    ranges::number(cg.speed_p)
                ));
            }
            Ok(())
        },
    ),
    // Aero rate damping: a moment −q̄·S·l·|C|·(l / 2V)·ω about an axis of
    // inertia J relaxes ω with τ = 4 J / (ρ·V·S·l²·|C|) (l the chord for
    // pitch, the span for roll and yaw). It must span a few physics steps
    // at the fastest airspeed the airframe reaches (taken as twice the
    // cruise airspeed).
    Rule::check(
        "aero",
        "c_ell_p",
        "roll rate time constant at least AERO_DAMPING_MIN_STEPS",
        |p| p.aero_damping(Axis::Roll),
    ),
    Rule::check(
        "aero",
        "c_m_q",
        "pitch rate time constant at least AERO_DAMPING_MIN_STEPS",
        |p| p.aero_damping(Axis::Pitch),
    ),
    Rule::check(
        "aero",
        "c_n_r",
        "yaw rate time constant at least AERO_DAMPING_MIN_STEPS",
        |p| p.aero_damping(Axis::Yaw),
    ),
    // The dampers (SAS) add surface deflection per rad/s: at cruise the
    // loop gain is damper × q̄·S·l·|C_δ| / J, acting through the surface
    // lag and one controller period.
    Rule::check(
        "control",
        "roll_damper",
        "loop gain × lag at most DAMPER_GAIN_LAG_MAX",
        |p| p.damper(Axis::Roll),
    ),
    Rule::check(
        "control",
        "pitch_damper",
        "loop gain × lag at most DAMPER_GAIN_LAG_MAX",
        |p| p.damper(Axis::Pitch),
    ),
    Rule::check(
        "control",
        "yaw_damper",
        "loop gain × lag at most DAMPER_GAIN_LAG_MAX",
        |p| p.damper(Axis::Yaw),
    ),
    // Propulsion against the airframe: a propeller past the speed of
    // sound, or thrust many times the weight, is no aircraft (and
    // accelerates it beyond what the model covers).
    Rule::check(
        "propulsion",
        "voltage_max_v",
        "propeller tip speed at full throttle at most PROP_TIP_SPEED_MAX_MPS",
        |p| {
            let (omega, _, _) = p.model().propeller(0.0, 1.0);
            let tip = omega * p.propulsion.prop_diameter_m / 2.0;
            if !tip.is_finite() || tip > PROP_TIP_SPEED_MAX_MPS {
                return Err(format!(
                    "full throttle spins the propeller to a tip speed of {} m/s (ω {} rad/s × prop_diameter_m / 2), expected at most {PROP_TIP_SPEED_MAX_MPS} m/s",
                    ranges::number(tip),
                    ranges::number(omega)
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "propulsion",
        "voltage_max_v",
        "static thrust at most STATIC_THRUST_TO_WEIGHT_MAX × the weight",
        |p| {
            let model = p.model();
            let (_, thrust, _) = model.propeller(0.0, 1.0);
            let weight = p.airframe.mass_kg * model.body.gravity_mps2;
            if !thrust.is_finite() || thrust > STATIC_THRUST_TO_WEIGHT_MAX * weight {
                return Err(format!(
                    "static thrust at full throttle {} N is more than {STATIC_THRUST_TO_WEIGHT_MAX} × the weight {} N",
                    ranges::number(thrust),
                    ranges::number(weight)
                ));
            }
            Ok(())
        },
    ),
    Rule::check(
        "control",
        "airspeed_cruise_mps",
        "between the stall floor and airspeed_max_mps",
        |p| {
            let cg = &p.control;
            let floor = cg
                .airspeed_min_mps
                .max(cg.stall_margin * p.model().stall_speed_mps());
            if cg.airspeed_cruise_mps < floor || cg.airspeed_cruise_mps > cg.airspeed_max_mps {
                return Err(format!(
                    "expected between the stall floor {floor:.1} m/s and airspeed_max_mps"
                ));
            }
            Ok(())
        },
    ),
    Rule::fails_if(
        "control",
        "airspeed_cruise_mps",
        "the airframe cannot trim for level flight at this airspeed within its actuator limits",
        |p| p.model().trim(p.control.airspeed_cruise_mps).is_none(),
    ),
];

/// `Ok` for a finite negative number, else the message.
fn negative(v: Real) -> Result<(), String> {
    if !v.is_finite() || v >= 0.0 {
        return Err(format!("expected a negative number, got {v}"));
    }
    Ok(())
}

/// A body axis, for the checks made per axis.
#[derive(Debug, Clone, Copy)]
enum Axis {
    Roll,
    Pitch,
    Yaw,
}

impl FixedWingParams {
    /// Range and consistency checks, naming the key of the first failure:
    /// the [`KEY_RULES`], the range tables ([`ranges::check`]), the
    /// battery, then the [`COMBINATION_RULES`].
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        check::run(prefix, self, KEY_RULES)?;
        ranges::check(super::VehicleKind::FixedWing, self, prefix)?;
        self.battery
            .validate(super::VehicleKind::FixedWing, prefix)?;
        check::run(prefix, self, COMBINATION_RULES)
    }

    /// The radius of gyration sqrt(`j` / mass) (`j` the inertia at key
    /// `key`) within [span / 100, span].
    fn gyration(&self, key: &str, j: Real) -> Result<(), String> {
        let span = self.geometry.span_m;
        let gyration = (j / self.airframe.mass_kg).sqrt();
        if gyration < span / 100.0 || gyration > span {
            return Err(format!(
                "radius of gyration sqrt({key} / mass_kg) = {gyration:.3} m outside [span / 100, span] = [{:.3}, {:.3}] m",
                span / 100.0,
                span
            ));
        }
        Ok(())
    }

    /// The rate time constant the aero damping derivative of `axis` gives
    /// at twice the cruise airspeed, against a few physics steps.
    fn aero_damping(&self, axis: Axis) -> Result<(), String> {
        let (ar, af, geo) = (&self.aero, &self.airframe, &self.geometry);
        let (key, cd, j, l, jk, lk) = match axis {
            Axis::Roll => (
                "c_ell_p",
                ar.c_ell_p,
                af.jx_kg_m2,
                geo.span_m,
                "jx_kg_m2",
                "span_m",
            ),
            Axis::Pitch => (
                "c_m_q",
                ar.c_m_q,
                af.jy_kg_m2,
                geo.chord_m,
                "jy_kg_m2",
                "chord_m",
            ),
            Axis::Yaw => (
                "c_n_r",
                ar.c_n_r,
                af.jz_kg_m2,
                geo.span_m,
                "jz_kg_m2",
                "span_m",
            ),
        };
        let v_ref = DAMPING_AIRSPEED_PER_CRUISE * self.control.airspeed_cruise_mps;
        let rho_v_s = geo.air_density_kg_m3 * v_ref * geo.wing_area_m2;
        let tau_min = AERO_DAMPING_MIN_STEPS * ranges::PHYSICS_DT_REF_S;
        let tau = 4.0 * j / (rho_v_s * l * l * cd.abs());
        if tau < tau_min {
            return Err(format!(
                "expected |{key}| at most {} (rate time constant 4 {jk} / (ρ V S {lk}² |{key}|) = {} s at V = {} m/s, twice the cruise airspeed; at least {} s = {AERO_DAMPING_MIN_STEPS} physics steps of 1/250 s), got {}",
                ranges::number(cd.abs() * tau / tau_min),
                ranges::number(tau),
                ranges::number(v_ref),
                ranges::number(tau_min),
                ranges::number(cd)
            ));
        }
        Ok(())
    }

    /// The loop gain of the damper (SAS) of `axis` at cruise times its
    /// lag (the surface time constant plus one controller period).
    fn damper(&self, axis: Axis) -> Result<(), String> {
        let (ar, af, geo, cg, acts) = (
            &self.aero,
            &self.airframe,
            &self.geometry,
            &self.control,
            &self.actuators,
        );
        let (gain, cdelta, j, l, tau_s) = match axis {
            Axis::Roll => (
                cg.roll_damper,
                ar.c_ell_da_per_rad,
                af.jx_kg_m2,
                geo.span_m,
                acts.aileron.tau_s,
            ),
            Axis::Pitch => (
                cg.pitch_damper,
                ar.c_m_de_per_rad,
                af.jy_kg_m2,
                geo.chord_m,
                acts.elevator.tau_s,
            ),
            Axis::Yaw => (
                cg.yaw_damper,
                ar.c_n_dr_per_rad,
                af.jz_kg_m2,
                geo.span_m,
                acts.rudder.tau_s,
            ),
        };
        let qbar = 0.5 * geo.air_density_kg_m3 * cg.airspeed_cruise_mps.powi(2);
        let loop_gain = gain * qbar * geo.wing_area_m2 * l * cdelta.abs() / j;
        let lag = tau_s + 1.0 / cg.rate_hz;
        if loop_gain * lag > DAMPER_GAIN_LAG_MAX {
            return Err(format!(
                "expected at most {} (loop gain {} 1/s at the cruise airspeed × lag {} s exceeds {DAMPER_GAIN_LAG_MAX}: the damper would pump the motion it damps), got {}",
                ranges::number(gain * DAMPER_GAIN_LAG_MAX / (loop_gain * lag)),
                ranges::number(loop_gain),
                ranges::number(lag),
                ranges::number(gain)
            ));
        }
        Ok(())
    }

    /// The inertia tensor, body FRD (products of inertia with the usual
    /// minus sign).
    pub fn inertia(&self) -> Matrix3 {
        let a = &self.airframe;
        Matrix3::new(
            a.jx_kg_m2,
            0.0,
            -a.jxz_kg_m2,
            0.0,
            a.jy_kg_m2,
            0.0,
            -a.jxz_kg_m2,
            0.0,
            a.jz_kg_m2,
        )
    }

    /// The aerodynamic coefficients, per rad.
    fn aero_coeffs(&self) -> AeroCoeffs {
        let ar = &self.aero;
        AeroCoeffs {
            c_l0: ar.c_l0,
            c_l_alpha: ar.c_l_alpha_per_rad,
            c_l_q: ar.c_l_q,
            c_l_de: ar.c_l_de_per_rad,
            c_d0: ar.c_d0,
            c_d_alpha: ar.c_d_alpha_per_rad,
            c_d_q: ar.c_d_q,
            c_d_de: ar.c_d_de_per_rad,
            c_d_p: ar.c_d_p,
            drag_polar: ar.drag_polar,
            oswald: ar.oswald,
            c_m0: ar.c_m0,
            c_m_alpha: ar.c_m_alpha_per_rad,
            c_m_q: ar.c_m_q,
            c_m_de: ar.c_m_de_per_rad,
            stall_sharpness: ar.stall_sharpness,
            stall_alpha_rad: ar.stall_alpha_rad,
            c_y0: ar.c_y0,
            c_y_beta: ar.c_y_beta_per_rad,
            c_y_p: ar.c_y_p,
            c_y_r: ar.c_y_r,
            c_y_da: ar.c_y_da_per_rad,
            c_y_dr: ar.c_y_dr_per_rad,
            c_ell0: ar.c_ell0,
            c_ell_beta: ar.c_ell_beta_per_rad,
            c_ell_p: ar.c_ell_p,
            c_ell_r: ar.c_ell_r,
            c_ell_da: ar.c_ell_da_per_rad,
            c_ell_dr: ar.c_ell_dr_per_rad,
            c_n0: ar.c_n0,
            c_n_beta: ar.c_n_beta_per_rad,
            c_n_p: ar.c_n_p,
            c_n_r: ar.c_n_r,
            c_n_da: ar.c_n_da_per_rad,
            c_n_dr: ar.c_n_dr_per_rad,
        }
    }

    /// The dynamics model these params describe.
    pub fn model(&self) -> FixedWingModel {
        let pr = &self.propulsion;
        let k_v = 60.0 / (std::f64::consts::TAU * pr.motor_kv_rpm_per_v);
        let surf = |s: FwSurface| Actuator {
            min: -s.limit_deg.to_radians(),
            max: s.limit_deg.to_radians(),
            tau_s: s.tau_s,
            rate_max: s.rate_max_degps.to_radians(),
        };
        let th = self.actuators.throttle;
        let gd = &self.ground;
        FixedWingModel {
            body: RigidBody::new(self.airframe.mass_kg, self.inertia()),
            wing_area_m2: self.geometry.wing_area_m2,
            span_m: self.geometry.span_m,
            chord_m: self.geometry.chord_m,
            air_density_kg_m3: self.geometry.air_density_kg_m3,
            aero: self.aero_coeffs(),
            prop: Propulsion {
                prop_diameter_m: pr.prop_diameter_m,
                k_v_vs_per_rad: k_v,
                k_q_nm_per_a: k_v,
                resistance_ohm: pr.motor_resistance_ohm,
                no_load_current_a: pr.no_load_current_a,
                voltage_max_v: pr.voltage_max_v,
                c_t: pr.c_t,
                c_q: pr.c_q,
            },
            actuators: [
                surf(self.actuators.elevator),
                surf(self.actuators.aileron),
                surf(self.actuators.rudder),
                Actuator {
                    min: 0.0,
                    max: 1.0,
                    tau_s: th.tau_s,
                    rate_max: th.rate_max_per_s,
                },
            ],
            ground: Ground {
                rolling_friction: gd.rolling_friction,
                brake_friction: gd.brake_friction,
                steer_per_m: gd.steer_per_m,
                pitch_on_wheels_rad: gd.pitch_on_wheels_deg.to_radians(),
                pitch_max_rad: gd.pitch_max_deg.to_radians(),
                touchdown_sink_max_mps: gd.touchdown_sink_max_mps,
                touchdown_roll_max_rad: gd.touchdown_roll_max_deg.to_radians(),
            },
        }
    }
}
