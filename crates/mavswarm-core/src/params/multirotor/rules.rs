//! The multirotor params' checks as tables of rules ([`KEY_RULES`],
//! [`COMBINATION_RULES`]), which [`MultirotorParams::validate`] runs.

use super::*;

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
