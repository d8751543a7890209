//! The 6-DOF rigid body of equations (1)–(6).
//!
//! State: NED position, body-frame (FRD) velocity `[U, V, W]`, attitude as a
//! unit quaternion (body → NED), body rates `[P, Q, R]`. Forces and moments
//! are given in the body frame at the centre of mass, gravity excluded: the
//! body adds gravity itself, rotated into the body frame as in (6).

use crate::math::{GRAVITY_MPS2, Matrix3, Quaternion, Real, UnitQuaternion, Vector3};
use crate::model::OdeState;

/// A velocity kept as a body holds it, for a reader that may never need it
/// in NED (the exact IMU's specific force is read far less often than the
/// body steps): the rotation is done by [`VelSample::ned`], on read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VelSample {
    /// Already in NED, m/s.
    Ned(Vector3),
    /// Body-frame velocity (FRD, m/s) with the attitude quaternion as the
    /// state stores it (normalised on read, as [`RigidBodyState::attitude`]
    /// does).
    Body {
        /// Attitude, body → NED, unnormalised.
        quat: Quaternion,
        /// Velocity, FRD, m/s.
        vel_frd_mps: Vector3,
    },
}

impl VelSample {
    /// The velocity in NED, m/s.
    pub fn ned(&self) -> Vector3 {
        match *self {
            Self::Ned(v) => v,
            Self::Body { quat, vel_frd_mps } => UnitQuaternion::new_normalize(quat) * vel_frd_mps,
        }
    }
}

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

    /// The velocity as stored (body frame, with the attitude), rotated into
    /// NED only when [`VelSample::ned`] reads it: the same figure as
    /// [`RigidBodyState::vel_ned_mps`], bit for bit.
    pub fn vel_sample(&self) -> VelSample {
        VelSample::Body {
            quat: self.quat,
            vel_frd_mps: self.vel_frd_mps,
        }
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
    #[inline]
    fn add_scaled(&self, d: &Self, h: Real) -> Self {
        Self {
            pos_ned_m: self.pos_ned_m + d.pos_ned_m * h,
            vel_frd_mps: self.vel_frd_mps + d.vel_frd_mps * h,
            quat: self.quat + d.quat * h,
            rates_frd_radps: self.rates_frd_radps + d.rates_frd_radps * h,
        }
    }

    fn rk4_combine(&self, k: [&Self; 4], h: Real) -> Self {
        let (a, b) = (h / 6.0, h / 3.0);
        let f = |x: Real, d: [Real; 4]| x + a * (d[0] + d[3]) + b * (d[1] + d[2]);
        let v3 = |x: &Vector3, d: [&Vector3; 4]| {
            Vector3::new(
                f(x.x, [d[0].x, d[1].x, d[2].x, d[3].x]),
                f(x.y, [d[0].y, d[1].y, d[2].y, d[3].y]),
                f(x.z, [d[0].z, d[1].z, d[2].z, d[3].z]),
            )
        };
        let q = |x: &Quaternion, d: [&Quaternion; 4]| {
            Quaternion::new(
                f(x.w, [d[0].w, d[1].w, d[2].w, d[3].w]),
                f(x.i, [d[0].i, d[1].i, d[2].i, d[3].i]),
                f(x.j, [d[0].j, d[1].j, d[2].j, d[3].j]),
                f(x.k, [d[0].k, d[1].k, d[2].k, d[3].k]),
            )
        };
        Self {
            pos_ned_m: v3(&self.pos_ned_m, k.map(|k| &k.pos_ned_m)),
            vel_frd_mps: v3(&self.vel_frd_mps, k.map(|k| &k.vel_frd_mps)),
            quat: q(&self.quat, k.map(|k| &k.quat)),
            rates_frd_radps: v3(&self.rates_frd_radps, k.map(|k| &k.rates_frd_radps)),
        }
    }

    fn project(&mut self) {
        let n = self.quat.norm();
        if n > 0.0 {
            self.quat *= 1.0 / n;
        }
    }
}

/// Mass properties of a rigid body and its equations of motion.
#[derive(Debug, Clone, Copy)]
pub struct RigidBody {
    /// Mass, kg.
    pub mass_kg: Real,
    /// Inertia tensor about the centre of mass in the body frame, kg·m².
    inertia_kg_m2: Matrix3,
    /// Inverse of the inertia tensor.
    inertia_inv: Matrix3,
    /// The diagonals of the tensor and its inverse when the tensor is
    /// diagonal (principal axes along FRD, the common case): the rotational
    /// equations then take a fifth of the multiplications.
    principal: Option<(Vector3, Vector3)>,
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
        let inertia_inv = inertia_kg_m2
            .try_inverse()
            .expect("inertia tensor must be invertible");
        let diagonal = (0..3).all(|i| (0..3).all(|j| i == j || inertia_kg_m2[(i, j)] == 0.0));
        Self {
            mass_kg,
            inertia_kg_m2,
            inertia_inv,
            principal: diagonal.then(|| (inertia_kg_m2.diagonal(), inertia_inv.diagonal())),
            gravity_mps2: GRAVITY_MPS2,
        }
    }

    /// The inertia tensor about the centre of mass, body FRD, kg·m².
    pub fn inertia_kg_m2(&self) -> &Matrix3 {
        &self.inertia_kg_m2
    }

    /// The diagonal of the inertia tensor when the tensor is diagonal
    /// (principal axes along FRD), kg·m².
    pub fn principal_inertia_kg_m2(&self) -> Option<Vector3> {
        self.principal.map(|(i, _)| i)
    }

    /// The diagonal of the inverse inertia tensor when the tensor is
    /// diagonal, 1/(kg·m²).
    pub fn principal_inertia_inv(&self) -> Option<Vector3> {
        self.principal.map(|(_, i)| i)
    }

    /// The inverse of the inertia tensor, 1/(kg·m²).
    pub fn inertia_inv(&self) -> &Matrix3 {
        &self.inertia_inv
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
        self.derivative_rotated(s, &body_to_ned(&s.quat), force_frd_n, moment_frd_nm)
    }

    /// [`RigidBody::derivative`] with the body → NED rotation matrix of
    /// `s.quat` already computed (by [`body_to_ned`]), for models that need
    /// it for their own forces too.
    #[inline(always)]
    pub fn derivative_rotated(
        &self,
        s: &RigidBodyState,
        r_body_to_ned: &Matrix3,
        force_frd_n: &Vector3,
        moment_frd_nm: &Vector3,
    ) -> RigidBodyState {
        let r = r_body_to_ned;
        let w = s.rates_frd_radps;
        // (6): gravity rotated from NED into the body frame, g · Rᵀ ẑ (the
        // bottom row of R).
        let gravity_frd = Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]) * self.gravity_mps2;
        // (1), translational: F = m (v̇ + ω × v).
        let vel_dot = force_frd_n * (1.0 / self.mass_kg) + gravity_frd - w.cross(&s.vel_frd_mps);
        // (1), rotational: M = I ω̇ + ω × I ω.
        let rates_dot = match &self.principal {
            Some((i, i_inv)) => {
                (moment_frd_nm - w.cross(&i.component_mul(&w))).component_mul(i_inv)
            }
            None => self.inertia_inv * (moment_frd_nm - w.cross(&(self.inertia_kg_m2 * w))),
        };
        // (2): position rate is the body velocity rotated into NED.
        let pos_dot = r * s.vel_frd_mps;
        // q̇ = ½ q ⊗ (0, ω).
        let q = &s.quat;
        let (hx, hy, hz) = (0.5 * w.x, 0.5 * w.y, 0.5 * w.z);
        let quat_dot = Quaternion::new(
            -q.i * hx - q.j * hy - q.k * hz,
            q.w * hx + q.j * hz - q.k * hy,
            q.w * hy + q.k * hx - q.i * hz,
            q.w * hz + q.i * hy - q.j * hx,
        );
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

/// The body → NED rotation matrix of a quaternion taken as unit (inside an
/// RK4 stage the quaternion is within rounding of unit norm; the formula is
/// the one `UnitQuaternion` rotations use).
#[inline]
pub fn body_to_ned(q: &Quaternion) -> Matrix3 {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let (wx, wy, wz) = (w * x, w * y, w * z);
    Matrix3::new(
        1.0 - 2.0 * (yy + zz),
        2.0 * (xy - wz),
        2.0 * (xz + wy),
        2.0 * (xy + wz),
        1.0 - 2.0 * (xx + zz),
        2.0 * (yz - wx),
        2.0 * (xz - wy),
        2.0 * (yz + wx),
        1.0 - 2.0 * (xx + yy),
    )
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
