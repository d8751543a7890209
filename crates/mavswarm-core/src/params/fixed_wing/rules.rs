//! The fixed-wing params' checks as tables of rules ([`KEY_RULES`],
//! [`COMBINATION_RULES`]), which [`FixedWingParams::validate`] runs.

use super::*;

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
