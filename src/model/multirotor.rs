//! Multirotor propulsion, equation (10) generalised: any number of rotors at
//! arbitrary body positions and spin directions, thrust `k_T ω²` along body
//! −Z, drag torque `k_Q ω²` about body Z, a first-order motor lag, rotor
//! speeds saturated to `[ω_min, ω_max]`, and linear drag on the body velocity.

use crate::math::{Real, UnitQuaternion, Vector3};
use crate::model::{Dynamics, OdeState, RigidBody, RigidBodyState, rk4_step};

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

impl OdeState for MultirotorState {
    fn add_scaled(&self, d: &Self, h: Real) -> Self {
        let mut w = self.rotor_speed_radps;
        for (wi, di) in w.iter_mut().zip(d.rotor_speed_radps.iter()) {
            *wi += h * di;
        }
        Self {
            body: self.body.add_scaled(&d.body, h),
            rotor_speed_radps: w,
        }
    }
    fn project(&mut self) {
        self.body.project();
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
#[derive(Debug, Clone, Copy, Default)]
pub struct MultirotorEnv {
    /// Wind velocity in NED, m/s (the drag acts on the air-relative velocity).
    pub wind_ned_mps: Vector3,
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

    /// Advances the state by one RK4 step of `dt_s`, then applies ground
    /// contact with a flat ground at NED down = `ground_down_m`. Returns true
    /// when the vehicle rests on the ground after the step.
    pub fn step(
        &self,
        state: &mut MultirotorState,
        cmd: &RotorCommand,
        env: &MultirotorEnv,
        dt_s: Real,
        ground_down_m: Real,
    ) -> bool {
        let input = Input {
            cmd: *cmd,
            env: *env,
        };
        *state = rk4_step(self, state, &input, dt_s);
        self.ground_contact(state, ground_down_m)
    }

    /// Keeps the body on or above the ground plane. When the rotors cannot
    /// lift the weight, the body rests: level, still, yaw kept.
    fn ground_contact(&self, s: &mut MultirotorState, ground_down_m: Real) -> bool {
        if s.body.pos_ned_m.z < ground_down_m {
            return false;
        }
        s.body.pos_ned_m.z = ground_down_m;
        let mut vel_ned = s.body.vel_ned_mps();
        if vel_ned.z > 0.0 {
            vel_ned.z = 0.0;
        }
        let att = s.body.attitude();
        let thrust_up = self.total_thrust_n(&s.rotor_speed_radps) * (att * Vector3::z()).z.abs();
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

/// The held input of one step.
#[derive(Debug, Clone, Copy)]
pub struct Input {
    /// Rotor speed commands.
    pub cmd: RotorCommand,
    /// Environment.
    pub env: MultirotorEnv,
}

impl Dynamics for MultirotorModel {
    type State = MultirotorState;
    type Input = Input;

    fn derivative(&self, s: &MultirotorState, input: &Input) -> MultirotorState {
        let n = self.rotor_count();
        let mut speeds = [0.0; MAX_ROTORS];
        let mut speed_dot = [0.0; MAX_ROTORS];
        for i in 0..n {
            // Saturation block: the motor cannot exceed its limits.
            let w = s.rotor_speed_radps[i].clamp(0.0, self.speed_max_radps);
            speeds[i] = w;
            let target = input.cmd.0[i].clamp(0.0, self.speed_max_radps);
            let tau = if target > w {
                self.tau_up_s
            } else {
                self.tau_down_s
            };
            speed_dot[i] = (target - w) / tau;
        }
        let (mut force, moment) = self.rotor_wrench(&speeds);
        let q = UnitQuaternion::new_unchecked(s.body.quat);
        let air_frd = s.body.vel_frd_mps - q.inverse_transform_vector(&input.env.wind_ned_mps);
        force -= self.drag_frd_n_per_mps.component_mul(&air_frd);
        MultirotorState {
            body: self.body.derivative(&s.body, &force, &moment),
            rotor_speed_radps: speed_dot,
        }
    }
}
