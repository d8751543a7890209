//! The fixed-wing params file (`params/plane.toml`).

use serde::Deserialize;

use crate::control::fixed_wing::FwGains;
use crate::math::{Matrix3, Real};
use crate::model::RigidBody;
use crate::model::fixed_wing::{Actuator, AeroCoeffs, FixedWingModel, Ground, Propulsion};
use crate::params::check::{self, ParamError, Rule};
use crate::params::common::kind_params;
use crate::params::ranges::{self, INERTIA_MIN_KG_M2, check_spd};

mod rules;
pub use rules::{COMBINATION_RULES, KEY_RULES};

/// A body axis, for the checks made per axis.
#[derive(Debug, Clone, Copy)]
enum Axis {
    Roll,
    Pitch,
    Yaw,
}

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

kind_params! {
    /// A fixed-wing airframe.
    pub struct FixedWingParams, file "file::FixedWingParams",
        battery "crate::params::battery::default_fixed_wing" "crate::params::battery::de_fixed_wing",
    {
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
    }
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
        self.common
            .battery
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
