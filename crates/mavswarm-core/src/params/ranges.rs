//! The documented valid range (unit, min, max) of every numeric key of every
//! params schema, keyed by the params-file key path. One table per schema,
//! used by file validation and by PARAM_SET alike (both go through the
//! schema's `validate`), and printed by `mavswarm params AIRFRAME`.
//!
//! A key path names one value: `airframe.mass_kg`,
//! `airframe.inertia_kg_m2[0][1]`. Entries of arrays whose length varies
//! (`rotors.positions_frd_m`) are written with empty brackets
//! (`rotors.positions_frd_m[][]`) and match any index. Flags (TOML booleans)
//! have the range 0…1.
//!
//! The ranges are physical bounds (a 10 g to 10 t aircraft, inertia from
//! 1e-6 to 1e5 kg·m², time constants from 1 ms), wide enough for every
//! built-in airframe, narrow enough that no single value can put NaN or
//! infinity into the model. Combinations a range cannot catch (an inertia
//! tensor that is not positive definite or badly conditioned, a mass the
//! rotors cannot lift, damping too stiff for the integrator) are checked by
//! each schema's `validate` next to its range check.

use crate::math::Real;
use crate::params::VehicleKind;
use crate::params::check::{Checker, ParamError};
use crate::params::sensors::SENSOR_RANGES;
use crate::params::table::{LeafKind, leaves};

/// The valid range of one params-file key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// The params-file key path (`airframe.mass_kg`); `[]` matches any index.
    pub key: &'static str,
    /// The unit, as written in docs (`kg`, `kg·m²`, `1/rad`, `-` for none).
    pub unit: &'static str,
    /// The smallest valid value.
    pub min: Real,
    /// The largest valid value.
    pub max: Real,
}

impl Range {
    /// True when `v` is finite and within `[min, max]`, give or take the
    /// rounding of a REAL32 (a client that sets a bound over MAVLink sends
    /// the nearest float, which may lie just outside).
    pub fn contains(&self, v: Real) -> bool {
        const F32_EPS: Real = f32::EPSILON as Real;
        v.is_finite()
            && v >= self.min - self.min.abs() * F32_EPS
            && v <= self.max + self.max.abs() * F32_EPS
    }

    /// `[min, max] unit`, for messages and listings.
    pub fn describe(&self) -> String {
        let (lo, hi) = (number(self.min), number(self.max));
        if self.unit == "-" {
            format!("[{lo}, {hi}]")
        } else {
            format!("[{lo}, {hi}] {}", self.unit)
        }
    }
}

/// Refuses an outer loop whose gain exceeds the loop it commands: each
/// entry is (outer gain, inner gain, outer key, inner key or expression),
/// keys in `c`'s section.
///
/// # Errors
/// [`ParamError`] naming the outer key.
pub fn check_nested_loops(
    c: &Checker,
    pairs: &[(Real, Real, &str, &str)],
) -> Result<(), ParamError> {
    for &(outer, inner, ko, ki) in pairs {
        if outer > inner {
            return Err(c.fail(
                ko,
                format!(
                    "expected at most control.{ki} = {} (an outer loop slower than the loop it commands), got {}",
                    number(inner),
                    number(outer)
                ),
            ));
        }
    }
    Ok(())
}

/// `v` for people: plain for everyday magnitudes, in exponent form for
/// very large or very small ones (`1e30`, `1e-6`).
pub fn number(v: Real) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

const fn r(key: &'static str, unit: &'static str, min: Real, max: Real) -> Range {
    Range {
        key,
        unit,
        min,
        max,
    }
}

/// The physics step the stability checks assume, s: the default
/// `sim.physics_rate_hz` of 250 Hz. A time constant of the model or a loop
/// must span a few of these for the explicit RK4 step to follow it (RK4
/// alone is stable down to about 0.36 steps; the checks keep a margin for
/// coupling and for controllers acting on the state).
pub const PHYSICS_DT_REF_S: Real = 1.0 / 250.0;
/// Smallest time constant of a damped motion, in physics steps.
pub const TIME_CONSTANT_MIN_STEPS: Real = 4.0;

/// Mass limits of every kind, kg.
pub const MASS_MIN_KG: Real = 0.01;
/// Mass limits of every aircraft, kg.
pub const MASS_MAX_KG: Real = 10_000.0;
/// Principal inertia limits, kg·m².
pub const INERTIA_MIN_KG_M2: Real = 1e-6;
/// Principal inertia limits, kg·m².
pub const INERTIA_MAX_KG_M2: Real = 1e5;

/// The multirotor schema (`params/quad.toml`, `params/hexa.toml`).
pub const MULTIROTOR: &[Range] = &[
    r("airframe.mass_kg", "kg", MASS_MIN_KG, MASS_MAX_KG),
    r(
        "airframe.inertia_kg_m2[0][0]",
        "kg·m²",
        INERTIA_MIN_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r(
        "airframe.inertia_kg_m2[1][1]",
        "kg·m²",
        INERTIA_MIN_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r(
        "airframe.inertia_kg_m2[2][2]",
        "kg·m²",
        INERTIA_MIN_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r(
        "airframe.inertia_kg_m2[][]",
        "kg·m²",
        -INERTIA_MAX_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r("airframe.drag_frd_n_per_mps[]", "N/(m/s)", 0.0, 1e3),
    r("rotors.arm_length_m", "m", 0.01, 10.0),
    r("rotors.positions_frd_m[][]", "m", -10.0, 10.0),
    r("rotors.spin_ccw[]", "flag", 0.0, 1.0),
    r("rotors.thrust_coeff_n_per_radps2", "N/(rad/s)²", 1e-9, 1.0),
    r(
        "rotors.torque_coeff_nm_per_radps2",
        "N·m/(rad/s)²",
        1e-12,
        0.1,
    ),
    r("rotors.speed_min_radps", "rad/s", 0.0, 1e4),
    r("rotors.speed_max_radps", "rad/s", 1.0, 1e4),
    r("rotors.tau_up_s", "s", 1e-3, 2.0),
    r("rotors.tau_down_s", "s", 1e-3, 2.0),
    r("control.rate_hz", "Hz", 50.0, 1000.0),
    r("control.pos_rate_hz", "Hz", 5.0, 250.0),
    r("control.pos_p", "1/s", 0.05, 5.0),
    r("control.vel_xy_p", "1/s", 0.2, 15.0),
    r("control.vel_xy_i", "1/s²", 0.0, 8.0),
    r("control.vel_xy_d", "-", 0.0, 2.0),
    r("control.vel_z_p", "1/s", 0.2, 15.0),
    r("control.vel_z_i", "1/s²", 0.0, 20.0),
    r("control.vel_z_d", "-", 0.0, 2.0),
    r("control.att_rp_p", "1/s", 0.3, 20.0),
    r("control.att_yaw_p", "1/s", 0.1, 15.0),
    r("control.rate_rp_p", "1/s", 1.0, 80.0),
    r("control.rate_rp_i", "1/s²", 0.0, 100.0),
    r("control.rate_rp_d", "-", 0.0, 1.0),
    r("control.rate_yaw_p", "1/s", 0.4, 40.0),
    r("control.rate_yaw_i", "1/s²", 0.0, 40.0),
    r("control.tilt_max_deg", "deg", 1.0, 89.0),
    r("control.speed_xy_max_mps", "m/s", 0.1, 100.0),
    r("control.speed_up_max_mps", "m/s", 0.1, 50.0),
    r("control.speed_down_max_mps", "m/s", 0.1, 50.0),
    r("control.accel_xy_max_mps2", "m/s²", 0.1, 100.0),
    r("control.rate_rp_max_degps", "deg/s", 1.0, 2000.0),
    r("control.rate_yaw_max_degps", "deg/s", 1.0, 2000.0),
    r("control.land_speed_mps", "m/s", 0.05, 10.0),
    r("control.takeoff_speed_mps", "m/s", 0.05, 20.0),
];

/// The fixed-wing schema (`params/plane.toml`).
pub const FIXED_WING: &[Range] = &[
    r("airframe.mass_kg", "kg", MASS_MIN_KG, MASS_MAX_KG),
    r(
        "airframe.jx_kg_m2",
        "kg·m²",
        INERTIA_MIN_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r(
        "airframe.jy_kg_m2",
        "kg·m²",
        INERTIA_MIN_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r(
        "airframe.jz_kg_m2",
        "kg·m²",
        INERTIA_MIN_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r(
        "airframe.jxz_kg_m2",
        "kg·m²",
        -INERTIA_MAX_KG_M2,
        INERTIA_MAX_KG_M2,
    ),
    r("geometry.wing_area_m2", "m²", 1e-3, 1e3),
    r("geometry.span_m", "m", 0.05, 100.0),
    r("geometry.chord_m", "m", 0.01, 20.0),
    r("geometry.air_density_kg_m3", "kg/m³", 0.1, 2.0),
    r("aero.c_l0", "-", -2.0, 2.0),
    r("aero.c_l_alpha_per_rad", "1/rad", 0.1, 20.0),
    r("aero.c_l_q", "-", -50.0, 50.0),
    r("aero.c_l_de_per_rad", "1/rad", -5.0, 5.0),
    r("aero.c_d0", "-", 0.0, 2.0),
    r("aero.c_d_alpha_per_rad", "1/rad", -10.0, 10.0),
    r("aero.c_d_q", "-", -10.0, 10.0),
    r("aero.c_d_de_per_rad", "1/rad", -10.0, 10.0),
    r("aero.c_d_p", "-", 0.0, 2.0),
    r("aero.drag_polar", "flag", 0.0, 1.0),
    r("aero.oswald", "-", 0.3, 1.0),
    r("aero.c_m0", "-", -2.0, 2.0),
    r("aero.c_m_alpha_per_rad", "1/rad", -30.0, -0.05),
    r("aero.c_m_q", "-", -400.0, -0.5),
    r("aero.c_m_de_per_rad", "1/rad", -10.0, -0.02),
    r("aero.stall_sharpness", "-", 1.0, 500.0),
    r("aero.stall_alpha_rad", "rad", 0.05, 1.2),
    r("aero.c_y0", "-", -2.0, 2.0),
    r("aero.c_y_beta_per_rad", "1/rad", -5.0, 0.5),
    r("aero.c_y_p", "-", -5.0, 5.0),
    r("aero.c_y_r", "-", -5.0, 5.0),
    r("aero.c_y_da_per_rad", "1/rad", -1.0, 1.0),
    r("aero.c_y_dr_per_rad", "1/rad", -5.0, 5.0),
    r("aero.c_ell0", "-", -2.0, 2.0),
    r("aero.c_ell_beta_per_rad", "1/rad", -2.0, 2.0),
    r("aero.c_ell_p", "-", -5.0, -0.01),
    r("aero.c_ell_r", "-", -2.0, 2.0),
    r("aero.c_ell_da_per_rad", "1/rad", 5e-3, 2.0),
    r("aero.c_ell_dr_per_rad", "1/rad", -2.0, 2.0),
    r("aero.c_n0", "-", -2.0, 2.0),
    r("aero.c_n_beta_per_rad", "1/rad", -2.0, 2.0),
    r("aero.c_n_p", "-", -2.0, 2.0),
    r("aero.c_n_r", "-", -2.0, -2e-3),
    r("aero.c_n_da_per_rad", "1/rad", -2.0, 2.0),
    r("aero.c_n_dr_per_rad", "1/rad", -2.0, 2.0),
    r("propulsion.prop_diameter_m", "m", 0.02, 10.0),
    r("propulsion.motor_kv_rpm_per_v", "rpm/V", 1.0, 1e4),
    r("propulsion.motor_resistance_ohm", "Ω", 1e-4, 100.0),
    r("propulsion.no_load_current_a", "A", 0.0, 1e3),
    r("propulsion.voltage_max_v", "V", 0.1, 2000.0),
    r("propulsion.c_t[0]", "-", 1e-4, 1.0),
    r("propulsion.c_t[1]", "-", -1.0, 0.05),
    r("propulsion.c_t[2]", "-", -1.0, 0.05),
    r("propulsion.c_q[0]", "-", 1e-6, 1.0),
    r("propulsion.c_q[1]", "-", -1.0, 1.0),
    r("propulsion.c_q[2]", "-", -1.0, 1.0),
    r("actuators.elevator.limit_deg", "deg", 1.0, 60.0),
    r("actuators.elevator.tau_s", "s", 1e-3, 2.0),
    r("actuators.elevator.rate_max_degps", "deg/s", 1.0, 1e4),
    r("actuators.aileron.limit_deg", "deg", 1.0, 60.0),
    r("actuators.aileron.tau_s", "s", 1e-3, 2.0),
    r("actuators.aileron.rate_max_degps", "deg/s", 1.0, 1e4),
    r("actuators.rudder.limit_deg", "deg", 1.0, 60.0),
    r("actuators.rudder.tau_s", "s", 1e-3, 2.0),
    r("actuators.rudder.rate_max_degps", "deg/s", 1.0, 1e4),
    r("actuators.throttle.tau_s", "s", 1e-3, 5.0),
    r("actuators.throttle.rate_max_per_s", "1/s", 0.01, 100.0),
    r("ground.rolling_friction", "-", 0.0, 1.0),
    r("ground.brake_friction", "-", 0.0, 1.5),
    r("ground.steer_per_m", "1/m", 0.0, 10.0),
    r("ground.pitch_on_wheels_deg", "deg", -10.0, 15.0),
    r("ground.pitch_max_deg", "deg", 0.0, 30.0),
    r("ground.touchdown_sink_max_mps", "m/s", 0.01, 50.0),
    r("ground.touchdown_roll_max_deg", "deg", 1.0, 60.0),
    r("flight.launch_speed_mps", "m/s", 0.5, 200.0),
    r("flight.rotate_speed_mps", "m/s", 0.5, 200.0),
    r("flight.climb_out_pitch_deg", "deg", 0.0, 30.0),
    r("flight.climb_out_pitch_alt_m", "m", 0.0, 1000.0),
    r("flight.takeoff_alt_min_m", "m", 1.0, 10_000.0),
    r("flight.glide_slope_deg", "deg", 1.0, 15.0),
    r("flight.approach_length_m", "m", 10.0, 50_000.0),
    r("flight.approach_airspeed_mps", "m/s", 1.0, 200.0),
    r("flight.flare_alt_m", "m", 0.1, 100.0),
    r("flight.flare_sink_mps", "m/s", 0.01, 10.0),
    r("control.rate_hz", "Hz", 10.0, 2000.0),
    r("control.roll_p", "-", 0.05, 15.0),
    r("control.roll_i", "1/s", 0.0, 10.0),
    r("control.roll_damper", "s", 0.0, 1.0),
    r("control.pitch_p", "-", 0.1, 20.0),
    r("control.pitch_i", "1/s", 0.0, 10.0),
    r("control.pitch_damper", "s", 0.0, 3.0),
    r("control.yaw_damper", "s", 0.0, 2.0),
    r("control.yaw_washout_s", "s", 0.01, 100.0),
    r("control.beta_p", "-", 0.0, 10.0),
    r("control.beta_i", "1/s", 0.0, 10.0),
    r("control.course_p", "-", 0.05, 10.0),
    r("control.course_i", "1/s", 0.0, 5.0),
    r("control.alt_p", "1/s", 1e-3, 10.0),
    r("control.climb_p", "rad/(m/s)", 1e-3, 10.0),
    r("control.climb_i", "rad/m", 0.0, 10.0),
    r("control.speed_p", "1/s", 0.01, 50.0),
    r("control.speed_i", "1/s²", 0.0, 50.0),
    r("control.bank_max_deg", "deg", 5.0, 75.0),
    r("control.pitch_max_deg", "deg", 1.0, 60.0),
    r("control.pitch_min_deg", "deg", -60.0, -1.0),
    r("control.climb_rate_max_mps", "m/s", 0.1, 50.0),
    r("control.sink_rate_max_mps", "m/s", 0.1, 50.0),
    r("control.airspeed_cruise_mps", "m/s", 1.0, 200.0),
    r("control.airspeed_min_mps", "m/s", 1.0, 200.0),
    r("control.airspeed_max_mps", "m/s", 1.0, 200.0),
    r("control.stall_margin", "-", 1.0, 3.0),
    r("control.loiter_radius_m", "m", 1.0, 1e5),
    r("control.loiter_clockwise", "flag", 0.0, 1.0),
    r("control.line_gain_per_m", "1/m", 1e-5, 10.0),
    r("control.line_approach_max_deg", "deg", 5.0, 89.0),
    r("control.orbit_gain", "-", 0.01, 100.0),
];

/// The `[control]` table of rovers and boats (ground gains).
const GROUND_CONTROL: &[Range] = &[
    r("control.rate_hz", "Hz", 5.0, 1000.0),
    r("control.cruise_speed_mps", "m/s", 0.01, 100.0),
    r("control.speed_max_mps", "m/s", 0.01, 100.0),
    r("control.decel_plan_mps2", "m/s²", 0.01, 100.0),
    r("control.speed_p", "1/s", 0.01, 1000.0),
    r("control.speed_i", "1/s²", 0.0, 1000.0),
    r("control.heading_p", "1/s", 0.01, 100.0),
    r("control.yaw_rate_max_degps", "deg/s", 1.0, 2000.0),
    r("control.yaw_rate_p", "1/s", 0.01, 1000.0),
    r("control.yaw_rate_i", "1/s²", 0.0, 1000.0),
    r("control.lookahead_m", "m", 0.01, 1000.0),
    r("control.lookahead_time_s", "s", 0.0, 100.0),
    r("control.accept_radius_m", "m", 0.01, 1000.0),
    r("control.corner_error_m", "m", 0.01, 1000.0),
    r("control.station_p", "1/s", 1e-3, 100.0),
    r("control.station_i", "1/s²", 0.0, 100.0),
];

/// The rover schema (`params/rover.toml`, `params/rover_skid.toml`),
/// without its `[control]` table (shared with the boat, see
/// [`ground_control`]).
pub const ROVER: &[Range] = &[
    r("chassis.mass_kg", "kg", MASS_MIN_KG, 1e5),
    r("chassis.speed_max_mps", "m/s", 0.01, 100.0),
    r("chassis.accel_max_mps2", "m/s²", 0.01, 100.0),
    r("chassis.brake_max_mps2", "m/s²", 0.01, 100.0),
    r("chassis.friction_coeff", "-", 0.01, 2.0),
    r("chassis.rolling_coeff", "-", 0.0, 1.0),
    r("chassis.wheelbase_m", "m", 0.01, 20.0),
    r("chassis.track_m", "m", 0.01, 10.0),
    r("chassis.steer_max_deg", "deg", 1.0, 60.0),
    r("chassis.yaw_rate_max_degps", "deg/s", 1.0, 2000.0),
    r("chassis.steer_tau_s", "s", 1e-3, 5.0),
    r("chassis.deck_height_m", "m", 0.0, 10.0),
    r("chassis.deck_radius_m", "m", 0.01, 50.0),
];

/// The boat schema (`params/boat.toml`), without its `[control]` table
/// (shared with the rover, see [`ground_control`]).
pub const BOAT: &[Range] = &[
    r("hull.mass_matrix[0][0]", "kg", 0.1, 1e7),
    r("hull.mass_matrix[1][1]", "kg", 0.1, 1e7),
    r("hull.mass_matrix[2][2]", "kg·m²", 0.01, 1e8),
    r("hull.mass_matrix[][]", "kg, kg·m", -1e7, 1e7),
    r("hull.damping_linear[0]", "N·s/m", 1e-3, 1e6),
    r("hull.damping_linear[1]", "N·s/m", 1e-3, 1e6),
    r("hull.damping_linear[2]", "N·m·s", 1e-3, 1e7),
    r("hull.damping_quadratic[0]", "N·s²/m²", 0.0, 1e6),
    r("hull.damping_quadratic[1]", "N·s²/m²", 0.0, 1e6),
    r("hull.damping_quadratic[2]", "N·m·s²", 0.0, 1e7),
    r("hull.deck_height_m", "m", 0.0, 20.0),
    r("hull.deck_radius_m", "m", 0.01, 100.0),
    r("thrusters.arm_m", "m", 0.01, 50.0),
    r("thrusters.k_pos_n_per_radps2", "N/(rad/s)²", 1e-4, 1.0),
    r("thrusters.k_neg_n_per_radps2", "N/(rad/s)²", 5e-5, 0.7),
    r("thrusters.speed_max_radps", "rad/s", 5.0, 2000.0),
    r("thrusters.speed_min_radps", "rad/s", -2000.0, 0.0),
    r("thrusters.tau_s", "s", 1e-3, 10.0),
];

/// The `[battery]` table of every schema ([`crate::params::battery`]).
pub const BATTERY: &[Range] = &[
    r("battery.capacity_mah", "mAh", 10.0, 1e6),
    r("battery.cells", "-", 1.0, 24.0),
    r("battery.internal_resistance_ohm", "Ω", 1e-4, 10.0),
    r("battery.avionics_w", "W", 0.0, 1000.0),
    r("battery.propulsion_efficiency", "-", 0.1, 1.0),
    r("battery.drain", "flag", 0.0, 1.0),
];

/// The `[control]` table of the rover and the boat.
pub fn ground_control() -> &'static [Range] {
    GROUND_CONTROL
}

/// The tables that together cover the params of `kind`.
pub fn tables(kind: VehicleKind) -> &'static [&'static [Range]] {
    match kind {
        VehicleKind::Multirotor => &[MULTIROTOR, BATTERY, SENSOR_RANGES],
        VehicleKind::FixedWing => &[FIXED_WING, BATTERY, SENSOR_RANGES],
        VehicleKind::Rover => &[ROVER, GROUND_CONTROL, BATTERY, SENSOR_RANGES],
        VehicleKind::Boat => &[BOAT, GROUND_CONTROL, BATTERY, SENSOR_RANGES],
    }
}

/// `key` with every index emptied: `a.b[0][2]` → `a.b[][]`.
fn pattern(key: &str) -> String {
    let mut out = String::with_capacity(key.len());
    let mut in_idx = false;
    for c in key.chars() {
        match c {
            '[' => {
                in_idx = true;
                out.push(c);
            }
            ']' => {
                in_idx = false;
                out.push(c);
            }
            _ if in_idx => {}
            _ => out.push(c),
        }
    }
    out
}

/// The range of `key` (a params-file key path without any scenario prefix)
/// in the params of `kind`: an exact entry first, then one with empty indices.
pub fn range_of(kind: VehicleKind, key: &str) -> Option<&'static Range> {
    let all = || tables(kind).iter().flat_map(|t| t.iter());
    all().find(|r| r.key == key).or_else(|| {
        let p = pattern(key);
        all().find(|r| r.key == p)
    })
}

/// Checks every numeric value of `params` (every leaf
/// [`crate::params::table::leaves`] lists) against its range.
///
/// # Errors
/// [`ParamError`] naming the key under `prefix` and the
/// expected range; also for a key without a range entry (a schema key added
/// without documenting its range).
pub fn check<T: serde::Serialize>(
    kind: VehicleKind,
    params: &T,
    prefix: &str,
) -> Result<(), ParamError> {
    let full = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    // Non-finite numbers first: the leaves below come through JSON, which
    // has no NaN or infinity and would drop them.
    crate::params::check::finite(params, prefix)?;
    for leaf in leaves(params) {
        let Some(range) = range_of(kind, &leaf.key) else {
            return Err(ParamError::new(
                full(&leaf.key),
                "this key has no documented range (see src/params/ranges.rs)",
            ));
        };
        if leaf.kind == LeafKind::Bool {
            continue;
        }
        if !range.contains(leaf.value) {
            return Err(ParamError::new(
                full(&leaf.key),
                format!(
                    "expected a number in {}, got {}",
                    range.describe(),
                    number(leaf.value)
                ),
            ));
        }
    }
    Ok(())
}

/// Checks a symmetric 3×3 inertia-like matrix `m` (kg·m² or the boat's
/// mass matrix) for positive definiteness and conditioning: its smallest
/// eigenvalue is at least `min_eig` and the ratio of largest to smallest
/// at most `max_condition`. Inverting such a matrix is well posed, and the
/// rotational dynamics stay within reach of a fixed-step integrator.
///
/// # Errors
/// A message saying what failed (the caller names the key).
pub fn check_spd(
    m: &crate::math::Matrix3,
    min_eig: Real,
    max_condition: Real,
) -> Result<(), String> {
    if !m.iter().all(|x| x.is_finite()) {
        return Err("expected finite numbers".into());
    }
    let e = m.symmetric_eigenvalues();
    let lo = e.min();
    let hi = e.max();
    if lo.is_nan() || lo <= 0.0 {
        return Err("expected a positive-definite matrix".into());
    }
    if lo < min_eig {
        return Err(format!(
            "expected principal values of at least {}, got {}",
            number(min_eig),
            number(lo)
        ));
    }
    if hi / lo > max_condition {
        return Err(format!(
            "badly conditioned: largest / smallest principal value {:.3e} exceeds {max_condition:e}",
            hi / lo
        ));
    }
    if m.try_inverse().is_none() {
        return Err("expected an invertible matrix".into());
    }
    Ok(())
}
