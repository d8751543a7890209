//! The rate loop and the mixer of the multirotor autopilot: body rates →
//! moments → rotor thrusts → rotor speeds, in vector form for the common
//! airframe (principal-axis inertia, every rotor working), inlined into
//! callers compiled for the SIMD extensions the CPU may have
//! (`inner_tick`, [`rates_and_mix_simd`]).

use super::*;

impl MultirotorController {
    /// Rates → moments → mixer → rotor speeds.
    #[inline(always)]
    pub(super) fn rates_and_mix(
        &mut self,
        s: &RigidBodyState,
        rate_sp: Vector3,
        thrust_n: Real,
        dt_s: Real,
    ) -> RotorCommand {
        let w = s.rates_frd_radps;
        let limits = MixLimits {
            t_min: self.t_min,
            t_max: self.t_max,
            k_t_inv: self.k_t_inv,
            speed_min: self.speed_min,
            speed_max: self.speed_max,
        };
        match &self.principal_inertia {
            // The common airframe, every rotor working: in vector form.
            Some(i) if self.mixer.failed() == 0 => {
                let i = *i;
                if self.n <= 4 {
                    rate_mix::<4>(
                        &mut self.rate_pids,
                        &self.mixer,
                        (&i, &w, &rate_sp),
                        thrust_n,
                        dt_s,
                        &limits,
                    )
                } else {
                    rate_mix::<MAX_ROTORS>(
                        &mut self.rate_pids,
                        &self.mixer,
                        (&i, &w, &rate_sp),
                        thrust_n,
                        dt_s,
                        &limits,
                    )
                }
            }
            principal => {
                let a = self.rate_pids.update(&rate_sp, &w, dt_s);
                let ang_acc = Vector3::new(a.0[0], a.0[1], a.0[2]);
                let moment = match principal {
                    Some(i) => i.component_mul(&ang_acc) + w.cross(&i.component_mul(&w)),
                    None => self.inertia * ang_acc + w.cross(&(self.inertia * w)),
                };
                let thrusts = self.mixer.mix(
                    &Wrench {
                        thrust_n,
                        moment_frd_nm: [moment.x, moment.y, moment.z],
                    },
                    self.t_min,
                    self.t_max,
                );
                let mut cmd = [0.0; MAX_ROTORS];
                for i in 0..self.n {
                    let w = (thrusts[i].max(0.0) * self.k_t_inv).sqrt();
                    cmd[i] = w.clamp(self.speed_min, self.speed_max);
                }
                RotorCommand(cmd)
            }
        }
    }
}

/// The three body-rate PIDs (roll, pitch, yaw) side by side, one lane
/// each (the fourth has zero gains and state), so that they run as vector
/// operations: each lane computes exactly what [`Pid::update`] computes
/// (the same operations in the same order), with no feed-forward. The
/// three always start, run and reset together, so one flag says whether
/// they hold a last measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct RatePids {
    pub(super) kp: [Real; 4],
    pub(super) ki: [Real; 4],
    pub(super) kd: [Real; 4],
    pub(super) i_limit: [Real; 4],
    pub(super) out_limit: [Real; 4],
    pub(super) integral: [Real; 4],
    pub(super) last_meas: [Real; 4],
    pub(super) has_last: bool,
}

impl RatePids {
    pub(super) fn set_gains(&mut self, g: [PidGains; 3]) {
        for (l, g) in g.iter().enumerate() {
            self.kp[l] = g.kp;
            self.ki[l] = g.ki;
            self.kd[l] = g.kd;
            self.i_limit[l] = g.i_limit;
            self.out_limit[l] = g.out_limit;
        }
    }

    pub(super) fn reset(&mut self) {
        self.integral = [0.0; 4];
        self.last_meas = [0.0; 4];
        self.has_last = false;
    }

    pub(super) fn copy_state_from(&mut self, other: &Self) {
        self.integral = other.integral;
        self.last_meas = other.last_meas;
        self.has_last = other.has_last;
    }

    /// One update of the three towards `sp` from `meas` over `dt_s`: the
    /// angular accelerations (lane 3 is zero).
    #[inline(always)]
    fn update(&mut self, sp: &Vector3, meas: &Vector3, dt_s: Real) -> F<4> {
        let sp = F([sp.x, sp.y, sp.z, 0.0]);
        let m = F([meas.x, meas.y, meas.z, 0.0]);
        let (kp, ki, kd) = (F(self.kp), F(self.ki), F(self.kd));
        let integral = F(self.integral);
        let err = sp - m;
        let mut d = F::ZERO;
        if self.has_last && dt_s > 0.0 {
            let slope = -(m - F(self.last_meas)) / F::splat(dt_s);
            for l in 0..4 {
                if self.kd[l] != 0.0 {
                    d.0[l] = slope.0[l];
                }
            }
        }
        self.last_meas = m.0;
        self.has_last = true;
        let unsat = kp * err + integral + kd * d + F::ZERO;
        let out_limit = F(self.out_limit);
        let out = unsat.clamp(-out_limit, out_limit);
        let i_limit = F(self.i_limit);
        let next = (integral + ki * err * F::splat(dt_s)).clamp(-i_limit, i_limit);
        for l in 0..4 {
            let saturated_same_way = (unsat.0[l] != out.0[l]) && (err.0[l] * unsat.0[l] > 0.0);
            if !saturated_same_way {
                self.integral[l] = next.0[l];
            }
        }
        out
    }
}

/// The rotor limits of the mixer and the thrust-to-speed conversion.
pub(super) struct MixLimits {
    pub(super) t_min: Real,
    pub(super) t_max: Real,
    pub(super) k_t_inv: Real,
    pub(super) speed_min: Real,
    pub(super) speed_max: Real,
}

/// Rates → moments → mixer → rotor speeds of a principal-axis airframe
/// with every rotor working (`R` lanes, at least its rotor count), as
/// vector operations over the axes and the rotors: the mixer's common case
/// (every rotor within its limits as allocated) in lanes, the rest on
/// [`Mixer::mix`]. The same operations per lane as the scalar path, so the
/// same results bit for bit.
#[inline(always)]
fn rate_mix<const R: usize>(
    pids: &mut RatePids,
    mixer: &Mixer,
    (inertia, w, rate_sp): (&Vector3, &Vector3, &Vector3),
    thrust_n: Real,
    dt_s: Real,
    k: &MixLimits,
) -> RotorCommand {
    let a = pids.update(rate_sp, w, dt_s);
    let ang_acc = Vector3::new(a.0[0], a.0[1], a.0[2]);
    let m = inertia.component_mul(&ang_acc) + w.cross(&inertia.component_mul(w));
    let n = mixer.rotor_count();
    let cols = mixer.pinv_columns();
    let col = |j: usize| F::<R>(cols[j][..R].try_into().expect("R <= MAX_ROTORS"));
    let t = col(0) * F::splat(thrust_n)
        + col(1) * F::splat(m.x)
        + col(2) * F::splat(m.y)
        + col(3) * F::splat(m.z);
    let mut within = true;
    for l in 0..n {
        within &= (k.t_min..=k.t_max).contains(&t.0[l]);
    }
    let t = if within {
        t
    } else {
        F(saturated_mix(mixer, thrust_n, &m, k)[..R]
            .try_into()
            .expect("R <= MAX_ROTORS"))
    };
    let speed = (t.max(F::ZERO) * F::splat(k.k_t_inv))
        .sqrt()
        .clamp(F::splat(k.speed_min), F::splat(k.speed_max));
    let mut cmd = [0.0; MAX_ROTORS];
    cmd[..n].copy_from_slice(&speed.0[..n]);
    RotorCommand(cmd)
}

/// [`Mixer::mix`] out of line (the rare case of [`rate_mix`]).
#[cold]
#[inline(never)]
pub(super) fn saturated_mix(
    mixer: &Mixer,
    thrust_n: Real,
    m: &Vector3,
    k: &MixLimits,
) -> [Real; MAX_ROTORS] {
    mixer.mix(
        &Wrench {
            thrust_n,
            moment_frd_nm: [m.x, m.y, m.z],
        },
        k.t_min,
        k.t_max,
    )
}

/// [`MultirotorController::rates_and_mix`] compiled for the SIMD extensions
/// the CPU may have (the same results bit for bit), for the callers outside
/// the attitude loop's tick, which is compiled so as a whole.
#[multiversion(targets("x86_64+avx2+avx", "x86_64+avx"))]
pub(super) fn rates_and_mix_simd(
    c: &mut MultirotorController,
    s: &RigidBodyState,
    rate_sp: Vector3,
    thrust_n: Real,
    dt_s: Real,
) -> RotorCommand {
    c.rates_and_mix(s, rate_sp, thrust_n, dt_s)
}
