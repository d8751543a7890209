//! The 6-DOF rigid body of equations (1)–(6).
//!
//! State: NED position, body-frame (FRD) velocity `[U, V, W]`, attitude as a
//! unit quaternion (body → NED), body rates `[P, Q, R]`. Forces and moments
//! are given in the body frame at the centre of mass, gravity excluded: the
//! body adds gravity itself, rotated into the body frame as in (6).

use crate::math::{GRAVITY_MPS2, Matrix3, Quaternion, Real, UnitQuaternion, Vector3};
use crate::model::OdeState;

/// The kinematic and dynamic state of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyState {
    /// Position of the centre of mass in NED, m (z is down: −5 is 5 m up).
    pub pos_ned_m: Vector3,
    /// Velocity of the centre of mass in the body frame (U, V, W), m/s.
    pub vel_frd_mps: Vector3,
    /// Attitude, body → NED. Kept unit by [`OdeState::project`]; inside an
    /// RK4 stage it may drift from unit norm, so it is stored unnormalised.
    pub quat: Quaternion,
    /// Body rates (P, Q, R), rad/s.
    pub rates_frd_radps: Vector3,
}

impl Default for RigidBodyState {
    fn default() -> Self {
        Self {
            pos_ned_m: Vector3::zeros(),
            vel_frd_mps: Vector3::zeros(),
            quat: Quaternion::identity(),
            rates_frd_radps: Vector3::zeros(),
        }
    }
}

impl RigidBodyState {
    /// The attitude as a unit quaternion.
    pub fn attitude(&self) -> UnitQuaternion {
        UnitQuaternion::new_normalize(self.quat)
    }

    /// Sets the attitude.
    pub fn set_attitude(&mut self, q: UnitQuaternion) {
        self.quat = q.into_inner();
    }

    /// Velocity in NED, m/s (equation 2).
    pub fn vel_ned_mps(&self) -> Vector3 {
        self.attitude() * self.vel_frd_mps
    }

    /// Sets the velocity from a NED vector, m/s.
    pub fn set_vel_ned(&mut self, vel_ned_mps: Vector3) {
        self.vel_frd_mps = self.attitude().inverse() * vel_ned_mps;
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_ned_m.iter().all(|x| x.is_finite())
            && self.vel_frd_mps.iter().all(|x| x.is_finite())
            && self.quat.coords.iter().all(|x| x.is_finite())
            && self.rates_frd_radps.iter().all(|x| x.is_finite())
    }
}

impl OdeState for RigidBodyState {
    fn add_scaled(&self, d: &Self, h: Real) -> Self {
        Self {
            pos_ned_m: self.pos_ned_m + d.pos_ned_m * h,
            vel_frd_mps: self.vel_frd_mps + d.vel_frd_mps * h,
            quat: self.quat + d.quat * h,
            rates_frd_radps: self.rates_frd_radps + d.rates_frd_radps * h,
        }
    }

    fn project(&mut self) {
        let n = self.quat.norm();
        if n > 0.0 {
            self.quat /= n;
        }
    }
}

/// Mass properties of a rigid body and its equations of motion.
#[derive(Debug, Clone, Copy)]
pub struct RigidBody {
    /// Mass, kg.
    pub mass_kg: Real,
    /// Inertia tensor about the centre of mass in the body frame, kg·m².
    pub inertia_kg_m2: Matrix3,
    /// Inverse of the inertia tensor.
    pub inertia_inv: Matrix3,
    /// Gravity, m/s² (positive, along NED down).
    pub gravity_mps2: Real,
}

impl RigidBody {
    /// A body with the given mass and inertia tensor.
    ///
    /// # Panics
    /// Panics if the inertia tensor is singular; params validation rejects
    /// such tensors before a body is built.
    pub fn new(mass_kg: Real, inertia_kg_m2: Matrix3) -> Self {
        Self {
            mass_kg,
            inertia_kg_m2,
            inertia_inv: inertia_kg_m2
                .try_inverse()
                .expect("inertia tensor must be invertible"),
            gravity_mps2: GRAVITY_MPS2,
        }
    }

    /// The state derivative under body-frame force and moment (gravity is
    /// added here): equations (1), (2), (6) and the quaternion kinematics that
    /// replace (3)/(5).
    pub fn derivative(
        &self,
        s: &RigidBodyState,
        force_frd_n: &Vector3,
        moment_frd_nm: &Vector3,
    ) -> RigidBodyState {
        let q = UnitQuaternion::new_unchecked(s.quat);
        let w = s.rates_frd_radps;
        // (6): gravity rotated from NED into the body frame.
        let gravity_frd = q.inverse_transform_vector(&Vector3::new(0.0, 0.0, self.gravity_mps2));
        // (1), translational: F = m (v̇ + ω × v).
        let vel_dot = force_frd_n / self.mass_kg + gravity_frd - w.cross(&s.vel_frd_mps);
        // (1), rotational: M = I ω̇ + ω × I ω.
        let rates_dot = self.inertia_inv * (moment_frd_nm - w.cross(&(self.inertia_kg_m2 * w)));
        // (2): position rate is the body velocity rotated into NED.
        let pos_dot = q.transform_vector(&s.vel_frd_mps);
        // q̇ = ½ q ⊗ (0, ω).
        let quat_dot = s.quat * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
        RigidBodyState {
            pos_ned_m: pos_dot,
            vel_frd_mps: vel_dot,
            quat: quat_dot,
            rates_frd_radps: rates_dot,
        }
    }

    /// Angular momentum in NED, kg·m²/s (conserved without external moments).
    pub fn angular_momentum_ned(&self, s: &RigidBodyState) -> Vector3 {
        s.attitude() * (self.inertia_kg_m2 * s.rates_frd_radps)
    }
}

/// A rigid body with constant applied body-frame wrench (gravity added by the
/// body): useful on its own for tests and as the core of other models.
#[derive(Debug, Clone, Copy)]
pub struct FreeBody(pub RigidBody);

impl crate::model::Dynamics for FreeBody {
    type State = RigidBodyState;
    /// Body-frame force (N) and moment (N·m).
    type Input = (Vector3, Vector3);
    fn derivative(&self, s: &RigidBodyState, input: &Self::Input) -> RigidBodyState {
        self.0.derivative(s, &input.0, &input.1)
    }
}
