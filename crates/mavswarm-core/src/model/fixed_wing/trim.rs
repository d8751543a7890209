//! Trim and linearisation: straight-and-level trim by Newton's method and
//! the Jacobians of the Euler-angle equations around it.

use super::*;

/// A straight-and-level trim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// Airspeed, m/s.
    pub airspeed_mps: Real,
    /// Angle of attack (= pitch, level flight), rad.
    pub alpha_rad: Real,
    /// Sideslip, rad.
    pub beta_rad: Real,
    /// Actuator positions.
    pub surfaces: Surfaces,
    /// Largest |residual| of (u̇, v̇, ẇ, ṗ, q̇, ṙ) at the solution.
    pub residual: Real,
}

impl Trim {
    /// The rigid-body state of this trim at `pos_ned_m` heading `yaw_rad`.
    pub fn body_state(&self, pos_ned_m: Vector3, yaw_rad: Real) -> RigidBodyState {
        let va = self.airspeed_mps;
        let (a, b) = (self.alpha_rad, self.beta_rad);
        RigidBodyState {
            pos_ned_m,
            vel_frd_mps: Vector3::new(va * a.cos() * b.cos(), va * b.sin(), va * a.sin() * b.cos()),
            quat: UnitQuaternion::from_euler_angles(0.0, a, yaw_rad).into_inner(),
            rates_frd_radps: Vector3::zeros(),
        }
    }

    /// The full state (body plus actuators at trim).
    pub fn state(&self, pos_ned_m: Vector3, yaw_rad: Real) -> FixedWingState {
        FixedWingState {
            body: self.body_state(pos_ned_m, yaw_rad),
            surfaces: self.surfaces,
        }
    }
}

impl FixedWingModel {
    /// Solves straight, wings-level, constant-altitude flight at
    /// `airspeed_mps` in still air: unknowns α, δe, δt, β, δa, δr; residuals
    /// u̇, ẇ, q̇, v̇, ṗ, ṙ. Newton's method with a finite-difference
    /// Jacobian, started from α = 0.05, δe = −0.1, δt = 0.8 (where the propeller still gives thrust). Returns None
    /// when it does not converge (for example below the stall speed) or the
    /// solution is outside the actuator limits.
    pub fn trim(&self, airspeed_mps: Real) -> Option<Trim> {
        if !(airspeed_mps.is_finite() && airspeed_mps > 0.0) {
            return None;
        }
        let resid = |x: &[Real; 6]| self.trim_residual(airspeed_mps, x);
        let mut x = [0.05, -0.1, 0.8, 0.0, 0.0, 0.0];
        for _ in 0..50 {
            let r = resid(&x);
            let rn = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            if !rn.is_finite() {
                return None;
            }
            if rn < 1e-11 {
                break;
            }
            let jac = trim_jacobian(&resid, &x);
            let rv = nalgebra::SVector::<Real, 6>::from_column_slice(&r);
            let dx = jac.lu().solve(&rv)?;
            for i in 0..6 {
                // Damped steps keep the first iterations inside the
                // attached-flow region.
                x[i] -= dx[i].clamp(-0.2, 0.2);
            }
        }
        let r = resid(&x);
        let residual = r.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if residual > 1e-6 || !self.trim_inside_limits(&x) || x[0] >= self.aero.stall_alpha_rad {
            return None;
        }
        Some(trim_of(airspeed_mps, &x, residual))
    }

    /// The trim residuals u̇, ẇ, q̇, v̇, ṗ, ṙ of the unknowns `x` (α, δe,
    /// δt, β, δa, δr) at `airspeed_mps` in still air.
    fn trim_residual(&self, airspeed_mps: Real, x: &[Real; 6]) -> [Real; 6] {
        let t = trim_of(airspeed_mps, x, 0.0);
        let b = t.body_state(Vector3::zeros(), 0.0);
        let (f, m) = self.forces_moments(&b, &t.surfaces, &Vector3::zeros());
        let d = self.body.derivative(&b, &f, &m);
        [
            d.vel_frd_mps.x,
            d.vel_frd_mps.z,
            d.rates_frd_radps.y,
            d.vel_frd_mps.y,
            d.rates_frd_radps.x,
            d.rates_frd_radps.z,
        ]
    }

    /// True when the trim's elevator, throttle, aileron and rudder (`x`:
    /// α, δe, δt, β, δa, δr) are within the actuator limits.
    fn trim_inside_limits(&self, x: &[Real; 6]) -> bool {
        let a = &self.actuators;
        x[1] >= a[0].min
            && x[1] <= a[0].max
            && x[2] >= a[3].min
            && x[2] <= a[3].max
            && x[4] >= a[1].min
            && x[4] <= a[1].max
            && x[5] >= a[2].min
            && x[5] <= a[2].max
    }

    /// The Euler-angle state derivative used for linearisation:
    /// x = [pn, pe, pd, u, v, w, φ, θ, ψ, p, q, r], actuators held at `s`.
    pub fn euler_derivative(&self, x: &[Real; 12], s: &Surfaces) -> [Real; 12] {
        let (phi, theta, psi) = (x[6], x[7], x[8]);
        let b = RigidBodyState {
            pos_ned_m: Vector3::new(x[0], x[1], x[2]),
            vel_frd_mps: Vector3::new(x[3], x[4], x[5]),
            quat: UnitQuaternion::from_euler_angles(phi, theta, psi).into_inner(),
            rates_frd_radps: Vector3::new(x[9], x[10], x[11]),
        };
        let (f, m) = self.forces_moments(&b, s, &Vector3::zeros());
        let d = self.body.derivative(&b, &f, &m);
        let (p, q, r) = (x[9], x[10], x[11]);
        // Equation (5).
        let (sp, cp) = phi.sin_cos();
        let (tt, ct) = (theta.tan(), theta.cos());
        let phi_dot = p + sp * tt * q + cp * tt * r;
        let theta_dot = cp * q - sp * r;
        let psi_dot = (sp * q + cp * r) / ct;
        [
            d.pos_ned_m.x,
            d.pos_ned_m.y,
            d.pos_ned_m.z,
            d.vel_frd_mps.x,
            d.vel_frd_mps.y,
            d.vel_frd_mps.z,
            phi_dot,
            theta_dot,
            psi_dot,
            d.rates_frd_radps.x,
            d.rates_frd_radps.y,
            d.rates_frd_radps.z,
        ]
    }

    /// Numerical linearisation about a trim (actuators fixed): the
    /// longitudinal matrix in [u, w, q, θ, h] and the lateral one in
    /// [v, p, r, φ, ψ] (central differences).
    pub fn linearise(
        &self,
        trim: &Trim,
    ) -> (nalgebra::SMatrix<Real, 5, 5>, nalgebra::SMatrix<Real, 5, 5>) {
        let b = trim.body_state(Vector3::zeros(), 0.0);
        let x0 = [
            0.0,
            0.0,
            0.0,
            b.vel_frd_mps.x,
            b.vel_frd_mps.y,
            b.vel_frd_mps.z,
            0.0,
            trim.alpha_rad,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        // h = −pd: index 2 with a sign flip on both sides.
        let lon = [(3, 1.0), (5, 1.0), (10, 1.0), (7, 1.0), (2, -1.0)];
        let lat = [(4, 1.0), (9, 1.0), (11, 1.0), (6, 1.0), (8, 1.0)];
        let build = |idx: &[(usize, Real); 5]| {
            let mut a = nalgebra::SMatrix::<Real, 5, 5>::zeros();
            for (j, &(xj, sj)) in idx.iter().enumerate() {
                let h = 1e-6;
                let mut xp = x0;
                xp[xj] += h * sj;
                let mut xm = x0;
                xm[xj] -= h * sj;
                let fp = self.euler_derivative(&xp, &trim.surfaces);
                let fm = self.euler_derivative(&xm, &trim.surfaces);
                for (i, &(xi, si)) in idx.iter().enumerate() {
                    a[(i, j)] = si * (fp[xi] - fm[xi]) / (2.0 * h);
                }
            }
            a
        };
        (build(&lon), build(&lat))
    }
}

/// The trim of the unknowns `x` (α, δe, δt, β, δa, δr) at `airspeed_mps`.
fn trim_of(airspeed_mps: Real, x: &[Real; 6], residual: Real) -> Trim {
    Trim {
        airspeed_mps,
        alpha_rad: x[0],
        beta_rad: x[3],
        surfaces: Surfaces {
            elevator_rad: x[1],
            aileron_rad: x[4],
            rudder_rad: x[5],
            throttle: x[2],
        },
        residual,
    }
}

/// The central-difference Jacobian of the residuals `resid` at `x`.
fn trim_jacobian(
    resid: &impl Fn(&[Real; 6]) -> [Real; 6],
    x: &[Real; 6],
) -> nalgebra::SMatrix<Real, 6, 6> {
    let mut jac = nalgebra::SMatrix::<Real, 6, 6>::zeros();
    for j in 0..6 {
        let h = 1e-7;
        let mut xp = *x;
        xp[j] += h;
        let mut xm = *x;
        xm[j] -= h;
        let (rp, rm) = (resid(&xp), resid(&xm));
        for i in 0..6 {
            jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
        }
    }
    jac
}
