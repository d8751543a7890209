//! Multirotor propulsion, equation (10) generalised: any number of rotors at
//! arbitrary body positions and spin directions, thrust `k_T ω²` along body
//! −Z, drag torque `k_Q ω²` about body Z, a first-order motor lag, rotor
//! speeds saturated to `[ω_min, ω_max]`, and linear drag on the body velocity.

use crate::math::{Real, UnitQuaternion, Vector3};
use crate::model::rigid_body::body_to_ned;
use crate::model::{Dynamics, RigidBody, RigidBodyState, rk4_step_varying};

/// The most rotors a multirotor may have.
pub const MAX_ROTORS: usize = 8;

/// One rotor: where it sits and which way it turns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotor {
    /// Hub position relative to the centre of mass, body FRD, m.
    pub pos_frd_m: Vector3,
    /// +1 for counter-clockwise seen from above (its reaction torque yaws the
    /// body clockwise, i.e. positive about FRD Z), −1 for clockwise.
    pub spin: Real,
}

/// The constant description of a multirotor airframe.
#[derive(Debug, Clone)]
pub struct MultirotorModel {
    /// Mass properties.
    pub body: RigidBody,
    /// The rotors, `rotors.len() <= MAX_ROTORS`.
    pub rotors: Vec<Rotor>,
    /// Thrust coefficient `k_T`, N/(rad/s)².
    pub thrust_coeff: Real,
    /// Drag-torque coefficient `k_Q`, N·m/(rad/s)².
    pub torque_coeff: Real,
    /// Lowest rotor speed while armed, rad/s.
    pub speed_min_radps: Real,
    /// Highest rotor speed, rad/s.
    pub speed_max_radps: Real,
    /// Motor time constant when spinning up, s.
    pub tau_up_s: Real,
    /// Motor time constant when spinning down, s.
    pub tau_down_s: Real,
    /// Linear drag per body axis, N per m/s.
    pub drag_frd_n_per_mps: Vector3,
}

/// The integrated state: rigid body plus rotor speeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultirotorState {
    /// The rigid body.
    pub body: RigidBodyState,
    /// Rotor speeds, rad/s (entries past the rotor count stay zero).
    pub rotor_speed_radps: [Real; MAX_ROTORS],
}

impl Default for MultirotorState {
    fn default() -> Self {
        Self {
            body: RigidBodyState::default(),
            rotor_speed_radps: [0.0; MAX_ROTORS],
        }
    }
}

/// Rotor speed commands, rad/s, one per rotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorCommand(pub [Real; MAX_ROTORS]);

impl Default for RotorCommand {
    fn default() -> Self {
        Self([0.0; MAX_ROTORS])
    }
}

/// The environment a step sees.
#[derive(Debug, Clone, Copy)]
pub struct MultirotorEnv {
    /// Wind velocity in NED, m/s (the drag acts on the air-relative velocity).
    pub wind_ned_mps: Vector3,
    /// Air density over the standard sea-level density (1.225 kg/m³), at
    /// which the rotor coefficients are given: rotor thrust and torque
    /// scale with it (the frame drag is taken at sea level).
    pub density_ratio: Real,
}

impl Default for MultirotorEnv {
    /// Calm air at standard sea-level density.
    fn default() -> Self {
        Self {
            wind_ned_mps: Vector3::zeros(),
            density_ratio: 1.0,
        }
    }
}

impl MultirotorModel {
    /// Number of rotors.
    pub fn rotor_count(&self) -> usize {
        self.rotors.len()
    }

    /// Body-frame force (N) and moment (N·m) of the rotors at given speeds.
    pub fn rotor_wrench(&self, speeds: &[Real; MAX_ROTORS]) -> (Vector3, Vector3) {
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for (r, w) in self.rotors.iter().zip(speeds.iter()) {
            let w2 = w * w;
            let thrust = self.thrust_coeff * w2;
            let f = Vector3::new(0.0, 0.0, -thrust);
            force += f;
            moment += r.pos_frd_m.cross(&f);
            moment.z += r.spin * self.torque_coeff * w2;
        }
        (force, moment)
    }

    /// Total rotor thrust, N.
    pub fn total_thrust_n(&self, speeds: &[Real; MAX_ROTORS]) -> Real {
        speeds[..self.rotor_count()]
            .iter()
            .map(|w| self.thrust_coeff * w * w)
            .sum()
    }

    /// The rotor speed at which all rotors together carry the weight, rad/s.
    pub fn hover_speed_radps(&self) -> Real {
        let weight = self.body.mass_kg * self.body.gravity_mps2;
        (weight / (self.rotor_count() as Real * self.thrust_coeff)).sqrt()
    }

    /// The motor-lag factors of a step of `dt_s`.
    pub fn motor_lag(&self, dt_s: Real) -> MotorLag {
        MotorLag {
            dt_s,
            up_half: (-0.5 * dt_s / self.tau_up_s).exp(),
            up_full: (-dt_s / self.tau_up_s).exp(),
            down_half: (-0.5 * dt_s / self.tau_down_s).exp(),
            down_full: (-dt_s / self.tau_down_s).exp(),
        }
    }

    /// Advances the state by one step of `dt_s`, then applies ground contact
    /// with a flat ground at NED down = `ground_down_m`. Returns true when
    /// the vehicle rests on the ground after the step.
    ///
    /// The rotor speeds follow their first-order lag exactly (the command is
    /// held over the step); the rigid body takes one RK4 step with the rotor
    /// wrench of the start, middle and end of the step.
    pub fn step(
        &self,
        state: &mut MultirotorState,
        cmd: &RotorCommand,
        env: &MultirotorEnv,
        dt_s: Real,
        ground_down_m: Real,
    ) -> bool {
        self.step_with_lag(state, cmd, env, &self.motor_lag(dt_s), ground_down_m)
    }

    /// [`MultirotorModel::step`] with the motor-lag factors computed once
    /// for the step length (`lag.dt_s`), as the hot loop keeps them.
    pub fn step_with_lag(
        &self,
        state: &mut MultirotorState,
        cmd: &RotorCommand,
        env: &MultirotorEnv,
        lag: &MotorLag,
        ground_down_m: Real,
    ) -> bool {
        // ω(t) = c + (ω0 − c) e^(−t/τ), monotonic towards c: the lag's
        // direction does not change within the step. The rotor wrench at
        // the start, middle and end of the step, per rotor: thrust k_T ω²
        // along −Z, moment r × (0, 0, −k_T ω²) + spin k_Q ω² about Z.
        let speed_max = self.speed_max_radps;
        let (kt, kq) = (
            self.thrust_coeff * env.density_ratio,
            self.torque_coeff * env.density_ratio,
        );
        // [thrust, Mx, My, Mz] at the three instants.
        let mut wrench = [[0.0; 4]; 3];
        for ((r, w_now), c) in self
            .rotors
            .iter()
            .zip(state.rotor_speed_radps.iter_mut())
            .zip(cmd.0.iter())
        {
            // Saturation block: the motor cannot exceed its limits.
            let w0 = w_now.clamp(0.0, speed_max);
            let c = c.clamp(0.0, speed_max);
            let (half, full) = if c > w0 {
                (lag.up_half, lag.up_full)
            } else {
                (lag.down_half, lag.down_full)
            };
            let wh = c + (w0 - c) * half;
            let wf = c + (w0 - c) * full;
            *w_now = wf;
            for (acc, w) in wrench.iter_mut().zip([w0, wh, wf]) {
                let w2 = w * w;
                let t = kt * w2;
                acc[0] += t;
                acc[1] -= r.pos_frd_m.y * t;
                acc[2] += r.pos_frd_m.x * t;
                acc[3] += r.spin * kq * w2;
            }
        }
        let stage = |w: &[Real; 4]| Stage {
            force_frd_n: Vector3::new(0.0, 0.0, -w[0]),
            moment_frd_nm: Vector3::new(w[1], w[2], w[3]),
            wind_ned_mps: env.wind_ned_mps,
        };
        let (s0, sh, s1) = (stage(&wrench[0]), stage(&wrench[1]), stage(&wrench[2]));
        state.body = rk4_step_varying(self, &state.body, [&s0, &sh, &s1], lag.dt_s);
        self.ground_contact(state, env, ground_down_m)
    }

    /// Keeps the body on or above the ground plane. When the rotors cannot
    /// lift the weight, the body rests: level, still, yaw kept.
    ///
    /// Returns true when the body rests on the ground.
    pub fn ground_contact(
        &self,
        s: &mut MultirotorState,
        env: &MultirotorEnv,
        ground_down_m: Real,
    ) -> bool {
        if s.body.pos_ned_m.z < ground_down_m {
            return false;
        }
        s.body.pos_ned_m.z = ground_down_m;
        let mut vel_ned = s.body.vel_ned_mps();
        if vel_ned.z > 0.0 {
            vel_ned.z = 0.0;
        }
        let att = s.body.attitude();
        let thrust_up = self.total_thrust_n(&s.rotor_speed_radps)
            * env.density_ratio
            * (att * Vector3::z()).z.abs();
        let weight = self.body.mass_kg * self.body.gravity_mps2;
        if thrust_up < weight {
            let (_, _, yaw) = att.euler_angles();
            s.body
                .set_attitude(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw));
            s.body.vel_frd_mps = Vector3::zeros();
            s.body.rates_frd_radps = Vector3::zeros();
            true
        } else {
            s.body.set_vel_ned(vel_ned);
            false
        }
    }
}

/// Motor-lag factors for one step length: `e^(−h/τ)` over the whole step
/// and half of it, spinning up and down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorLag {
    /// The step length they were computed for, s.
    pub dt_s: Real,
    /// `e^(−h/(2τ_up))`.
    pub up_half: Real,
    /// `e^(−h/τ_up)`.
    pub up_full: Real,
    /// `e^(−h/(2τ_down))`.
    pub down_half: Real,
    /// `e^(−h/τ_down)`.
    pub down_full: Real,
}

/// The input of one RK4 stage of the rigid body: the rotor wrench at the
/// stage's instant and the wind.
#[derive(Debug, Clone, Copy)]
pub struct Stage {
    /// Rotor force, body FRD, N.
    pub force_frd_n: Vector3,
    /// Rotor moment, body FRD, N·m.
    pub moment_frd_nm: Vector3,
    /// Wind velocity, NED, m/s.
    pub wind_ned_mps: Vector3,
}

impl Dynamics for MultirotorModel {
    type State = RigidBodyState;
    type Input = Stage;

    #[inline(always)]
    fn derivative(&self, s: &RigidBodyState, input: &Stage) -> RigidBodyState {
        let r = body_to_ned(&s.quat);
        // Linear drag on the air-relative velocity.
        let air_frd = if input.wind_ned_mps == Vector3::zeros() {
            s.vel_frd_mps
        } else {
            s.vel_frd_mps - r.tr_mul(&input.wind_ned_mps)
        };
        let force = input.force_frd_n - self.drag_frd_n_per_mps.component_mul(&air_frd);
        self.body
            .derivative_rotated(s, &r, &force, &input.moment_frd_nm)
    }
}
