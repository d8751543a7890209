//! Control allocation, generalising equation (11) to any rotor layout.
//!
//! The allocation matrix `A` maps per-rotor thrusts to the wrench
//! `[T, Mx, My, Mz]` (collective thrust up, body moments). The mixer applies
//! its (pseudo-)inverse. When rotors saturate, roll and pitch keep priority:
//! the collective is shifted first, then the yaw share is scaled down.

use nalgebra::{DMatrix, Vector4};

use crate::math::Real;
use crate::model::multirotor::{MAX_ROTORS, Rotor};

/// A wrench: collective thrust (N, upwards along body −Z) and body moments
/// (N·m, FRD).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Collective thrust, N (positive up).
    pub thrust_n: Real,
    /// Roll, pitch and yaw moments, N·m.
    pub moment_frd_nm: [Real; 3],
}

/// The mixer of one rotor layout.
#[derive(Debug, Clone)]
pub struct Mixer {
    n: usize,
    /// A: 4 × n, column i = [1, −y_i, x_i, spin_i·k_Q/k_T] (boxed: only
    /// [`Mixer::wrench_of`] reads it, the per-tick path does not).
    alloc: Box<[[Real; MAX_ROTORS]; 4]>,
    /// pinv(A), n × 4, by columns (one entry per rotor; zero past `n`).
    pinv_cols: [[Real; MAX_ROTORS]; 4],
    /// Rotors left out of the allocation (failed): bit `i` is rotor `i`.
    failed: u32,
}

impl Mixer {
    /// The mixer of `rotors` with thrust and torque coefficients `k_t`, `k_q`.
    ///
    /// # Panics
    /// Panics when the layout cannot produce all four wrench components (the
    /// params validation rejects such layouts first).
    pub fn new(rotors: &[Rotor], k_t: Real, k_q: Real) -> Self {
        Self::without(rotors, k_t, k_q, 0)
    }

    /// The mixer of `rotors` with the rotors of `failed` (bit `i`: rotor
    /// `i`) left out, as an allocator that knows of a motor failure does:
    /// their columns of `A` are zero, so the pseudo-inverse spreads the
    /// wrench over the rest (least squares where they can no longer make
    /// every wrench, as a quadrotor that lost a rotor), and they get no
    /// thrust.
    pub fn without(rotors: &[Rotor], k_t: Real, k_q: Real, failed: u32) -> Self {
        let n = rotors.len();
        let mut a = allocation_matrix(rotors, k_t, k_q);
        for i in 0..n {
            if failed & (1 << i) != 0 {
                a.column_mut(i).fill(0.0);
            }
        }
        let p = a
            .clone()
            .pseudo_inverse(1e-12)
            .expect("allocation matrix pseudo-inverse");
        let mut alloc = [[0.0; MAX_ROTORS]; 4];
        let mut pinv_cols = [[0.0; MAX_ROTORS]; 4];
        for i in 0..n {
            for j in 0..4 {
                alloc[j][i] = a[(j, i)];
                pinv_cols[j][i] = p[(i, j)];
            }
        }
        Self {
            n,
            alloc: Box::new(alloc),
            pinv_cols,
            failed,
        }
    }

    /// The rotors left out (see [`Mixer::without`]).
    pub fn failed(&self) -> u32 {
        self.failed
    }

    /// True when the layout can produce every wrench (rank 4).
    pub fn is_full_rank(rotors: &[Rotor], k_t: Real, k_q: Real) -> bool {
        allocation_matrix(rotors, k_t, k_q).rank(1e-9) == 4
    }

    /// The wrench that per-rotor thrusts produce.
    pub fn wrench_of(&self, thrusts_n: &[Real; MAX_ROTORS]) -> Wrench {
        let mut w = [0.0; 4];
        for (j, wj) in w.iter_mut().enumerate() {
            *wj = (0..self.n).map(|i| self.alloc[j][i] * thrusts_n[i]).sum();
        }
        Wrench {
            thrust_n: w[0],
            moment_frd_nm: [w[1], w[2], w[3]],
        }
    }

    /// The rotor count.
    pub(crate) fn rotor_count(&self) -> usize {
        self.n
    }

    /// pinv(A) by columns: thrust per rotor for a unit of collective,
    /// roll, pitch and yaw (zero past the rotor count).
    pub(crate) fn pinv_columns(&self) -> &[[Real; MAX_ROTORS]; 4] {
        &self.pinv_cols
    }

    #[inline(always)]
    fn apply(&self, w: Vector4<Real>) -> [Real; MAX_ROTORS] {
        let mut t = [0.0; MAX_ROTORS];
        let c = &self.pinv_cols;
        for (i, ti) in t.iter_mut().enumerate().take(self.n) {
            *ti = c[0][i] * w[0] + c[1][i] * w[1] + c[2][i] * w[2] + c[3][i] * w[3];
        }
        t
    }

    /// Per-rotor thrusts for `w`, without limits.
    pub fn mix_unlimited(&self, w: &Wrench) -> [Real; MAX_ROTORS] {
        let m = w.moment_frd_nm;
        self.apply(Vector4::new(w.thrust_n, m[0], m[1], m[2]))
    }

    /// Per-rotor thrusts for `w` within `[t_min, t_max]` per rotor, keeping
    /// roll and pitch ahead of collective, and collective ahead of yaw.
    #[inline(always)]
    pub fn mix(&self, w: &Wrench, t_min: Real, t_max: Real) -> [Real; MAX_ROTORS] {
        let m = w.moment_frd_nm;
        let n = self.n;
        if self.failed != 0 {
            return self.mix_without(w, t_min, t_max);
        }
        // Within limits as it is (the common case): nothing to trade off.
        let all = self.apply(Vector4::new(w.thrust_n, m[0], m[1], m[2]));
        if all[..n].iter().all(|t| (t_min..=t_max).contains(t)) {
            return all;
        }
        let col = self.apply(Vector4::new(w.thrust_n, 0.0, 0.0, 0.0));
        let rp = self.apply(Vector4::new(0.0, m[0], m[1], 0.0));
        let yaw = self.apply(Vector4::new(0.0, 0.0, 0.0, m[2]));
        let mut t = [0.0; MAX_ROTORS];
        for i in 0..n {
            t[i] = col[i] + rp[i];
        }
        // Roll/pitch too large for the range: scale them into it around the
        // middle of the range.
        let (lo, hi) = min_max(&t[..n]);
        let range = t_max - t_min;
        if hi - lo > range {
            let (rlo, rhi) = min_max(&rp[..n]);
            let scale = range / (rhi - rlo).max(1e-12);
            let mid = 0.5 * (t_min + t_max);
            for i in 0..n {
                t[i] = mid + rp[i] * scale;
            }
        } else if hi > t_max {
            // Shift the collective down (or up) so that roll/pitch fit.
            let d = hi - t_max;
            t[..n].iter_mut().for_each(|x| *x -= d);
        } else if lo < t_min {
            let d = t_min - lo;
            t[..n].iter_mut().for_each(|x| *x += d);
        }
        // Yaw gets what room is left.
        let mut s: Real = 1.0;
        for i in 0..n {
            let y = yaw[i];
            if y > 0.0 {
                s = s.min(((t_max - t[i]) / y).max(0.0));
            } else if y < 0.0 {
                s = s.min(((t_min - t[i]) / y).max(0.0));
            }
        }
        for i in 0..n {
            t[i] = (t[i] + s * yaw[i]).clamp(t_min, t_max);
        }
        t
    }
}

impl Mixer {
    /// [`Mixer::mix`] with failed rotors: the same priorities over the
    /// rotors that are left; the failed ones get nothing.
    fn mix_without(&self, w: &Wrench, t_min: Real, t_max: Real) -> [Real; MAX_ROTORS] {
        let m = w.moment_frd_nm;
        let live: Vec<usize> = (0..self.n)
            .filter(|i| self.failed & (1 << i) == 0)
            .collect();
        let col = self.apply(Vector4::new(w.thrust_n, 0.0, 0.0, 0.0));
        let rp = self.apply(Vector4::new(0.0, m[0], m[1], 0.0));
        let yaw = self.apply(Vector4::new(0.0, 0.0, 0.0, m[2]));
        let mut t = [0.0; MAX_ROTORS];
        for &i in &live {
            t[i] = col[i] + rp[i];
        }
        let lo = live.iter().map(|&i| t[i]).fold(Real::INFINITY, Real::min);
        let hi = live
            .iter()
            .map(|&i| t[i])
            .fold(Real::NEG_INFINITY, Real::max);
        let range = t_max - t_min;
        if hi - lo > range {
            let rlo = live.iter().map(|&i| rp[i]).fold(Real::INFINITY, Real::min);
            let rhi = live
                .iter()
                .map(|&i| rp[i])
                .fold(Real::NEG_INFINITY, Real::max);
            let scale = range / (rhi - rlo).max(1e-12);
            let mid = 0.5 * (t_min + t_max);
            for &i in &live {
                t[i] = mid + rp[i] * scale;
            }
        } else if hi > t_max {
            live.iter().for_each(|&i| t[i] -= hi - t_max);
        } else if lo < t_min {
            live.iter().for_each(|&i| t[i] += t_min - lo);
        }
        let mut s: Real = 1.0;
        for &i in &live {
            let y = yaw[i];
            if y > 0.0 {
                s = s.min(((t_max - t[i]) / y).max(0.0));
            } else if y < 0.0 {
                s = s.min(((t_min - t[i]) / y).max(0.0));
            }
        }
        for &i in &live {
            t[i] = (t[i] + s * yaw[i]).clamp(t_min, t_max);
        }
        t
    }
}

/// A: 4 × n, column i = [1, −y_i, x_i, spin_i·k_Q/k_T] (thrust up, roll,
/// pitch and yaw per newton of rotor thrust).
fn allocation_matrix(rotors: &[Rotor], k_t: Real, k_q: Real) -> DMatrix<Real> {
    let mut a = DMatrix::<Real>::zeros(4, rotors.len());
    for (i, r) in rotors.iter().enumerate() {
        a[(0, i)] = 1.0;
        a[(1, i)] = -r.pos_frd_m.y;
        a[(2, i)] = r.pos_frd_m.x;
        a[(3, i)] = r.spin * k_q / k_t;
    }
    a
}

fn min_max(x: &[Real]) -> (Real, Real) {
    x.iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}
