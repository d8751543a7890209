//! Every params-file value as a named parameter (at most 16 characters, the
//! MAVLink limit), readable and settable while running with immediate
//! effect. The mapping is documented in `docs/parameters.md`.

use crate::math::Real;
use crate::params::MultirotorParams;

/// One named parameter over a params struct `T`.
pub struct ParamSpec<T> {
    /// The name, at most 16 characters.
    pub name: &'static str,
    /// True for integer parameters.
    pub int: bool,
    /// Reads the value.
    pub get: fn(&T) -> Real,
    /// Writes the value (validation happens afterwards, on the whole set).
    pub set: fn(&mut T, Real),
}

macro_rules! real {
    ($name:literal, $($path:tt)+) => {
        ParamSpec { name: $name, int: false, get: |p| p.$($path)+, set: |p, v| p.$($path)+ = v }
    };
}

/// The multirotor's parameters: airframe, rotors and autopilot gains.
pub const MULTIROTOR: &[ParamSpec<MultirotorParams>] = &[
    real!("MASS_KG", airframe.mass_kg),
    real!("INERTIA_XX", airframe.inertia_kg_m2[0][0]),
    real!("INERTIA_YY", airframe.inertia_kg_m2[1][1]),
    real!("INERTIA_ZZ", airframe.inertia_kg_m2[2][2]),
    ParamSpec {
        name: "INERTIA_XY",
        int: false,
        get: |p| p.airframe.inertia_kg_m2[0][1],
        set: |p, v| {
            p.airframe.inertia_kg_m2[0][1] = v;
            p.airframe.inertia_kg_m2[1][0] = v;
        },
    },
    ParamSpec {
        name: "INERTIA_XZ",
        int: false,
        get: |p| p.airframe.inertia_kg_m2[0][2],
        set: |p, v| {
            p.airframe.inertia_kg_m2[0][2] = v;
            p.airframe.inertia_kg_m2[2][0] = v;
        },
    },
    ParamSpec {
        name: "INERTIA_YZ",
        int: false,
        get: |p| p.airframe.inertia_kg_m2[1][2],
        set: |p, v| {
            p.airframe.inertia_kg_m2[1][2] = v;
            p.airframe.inertia_kg_m2[2][1] = v;
        },
    },
    real!("DRAG_X", airframe.drag_frd_n_per_mps[0]),
    real!("DRAG_Y", airframe.drag_frd_n_per_mps[1]),
    real!("DRAG_Z", airframe.drag_frd_n_per_mps[2]),
    ParamSpec {
        name: "ROT_ARM_M",
        int: false,
        get: |p| p.rotors.arm_length_m.unwrap_or(0.0),
        set: |p, v| p.rotors.arm_length_m = Some(v),
    },
    real!("ROT_KT", rotors.thrust_coeff_n_per_radps2),
    real!("ROT_KQ", rotors.torque_coeff_nm_per_radps2),
    real!("ROT_SPD_MIN", rotors.speed_min_radps),
    real!("ROT_SPD_MAX", rotors.speed_max_radps),
    real!("ROT_TAU_UP", rotors.tau_up_s),
    real!("ROT_TAU_DN", rotors.tau_down_s),
    real!("MC_RATE_HZ", control.rate_hz),
    real!("MC_POS_P", control.pos_p),
    real!("MC_VXY_P", control.vel_xy_p),
    real!("MC_VXY_I", control.vel_xy_i),
    real!("MC_VXY_D", control.vel_xy_d),
    real!("MC_VZ_P", control.vel_z_p),
    real!("MC_VZ_I", control.vel_z_i),
    real!("MC_VZ_D", control.vel_z_d),
    real!("MC_ATT_RP_P", control.att_rp_p),
    real!("MC_ATT_Y_P", control.att_yaw_p),
    real!("MC_RATE_RP_P", control.rate_rp_p),
    real!("MC_RATE_RP_I", control.rate_rp_i),
    real!("MC_RATE_RP_D", control.rate_rp_d),
    real!("MC_RATE_Y_P", control.rate_yaw_p),
    real!("MC_RATE_Y_I", control.rate_yaw_i),
    real!("MC_TILT_MAX", control.tilt_max_deg),
    real!("MC_SPD_XY_MAX", control.speed_xy_max_mps),
    real!("MC_SPD_UP_MAX", control.speed_up_max_mps),
    real!("MC_SPD_DN_MAX", control.speed_down_max_mps),
    real!("MC_ACC_XY_MAX", control.accel_xy_max_mps2),
    real!("MC_RATE_RP_MAX", control.rate_rp_max_degps),
    real!("MC_RATE_Y_MAX", control.rate_yaw_max_degps),
    real!("MC_LAND_SPD", control.land_speed_mps),
    real!("MC_TKO_SPD", control.takeoff_speed_mps),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_fit_mavlink_and_are_unique() {
        let mut seen = std::collections::HashSet::new();
        for p in MULTIROTOR {
            assert!(p.name.len() <= 16, "{}", p.name);
            assert!(seen.insert(p.name), "duplicate {}", p.name);
        }
    }
}
