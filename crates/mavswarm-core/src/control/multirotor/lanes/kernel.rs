//! The lane kernel of the inner loops on AVX (see the parent module).

use super::super::rate_mix::{MixLimits, saturated_mix};
use super::super::*;
use super::x4::{M4, X4};
use super::{ConstLanes, InnerJob, k};
use crate::model::lanes::LANES;

type L = X4;

/// A quaternion per lane (w, i, j, k as nalgebra's).
#[derive(Clone, Copy)]
struct Q {
    w: L,
    i: L,
    j: L,
    k: L,
}

/// A 3-vector per lane.
#[derive(Clone, Copy)]
struct V {
    x: L,
    y: L,
    z: L,
}

/// [`quat::mul`] lane by lane.
#[inline(always)]
fn mul(a: &Q, b: &Q) -> Q {
    let (a0, a1, a2, a3) = (a.i, a.j, a.k, a.w);
    let (b0, b1, b2, b3) = (b.i, b.j, b.k, b.w);
    Q {
        w: a3 * b3 - a0 * b0 - a1 * b1 - a2 * b2,
        i: a3 * b0 + a0 * b3 + a1 * b2 - a2 * b1,
        j: a3 * b1 - a0 * b2 + a1 * b3 + a2 * b0,
        k: a3 * b2 + a0 * b1 - a1 * b0 + a2 * b3,
    }
}

/// [`quat::conj`] lane by lane.
#[inline(always)]
fn conj(q: &Q) -> Q {
    Q {
        w: q.w,
        i: -q.i,
        j: -q.j,
        k: -q.k,
    }
}

/// The cross product as nalgebra's (and `quat`'s).
#[inline(always)]
fn cross(a: &V, b: &V) -> V {
    V {
        x: a.y * b.z - a.z * b.y,
        y: a.z * b.x - a.x * b.z,
        z: a.x * b.y - a.y * b.x,
    }
}

/// The dot product as nalgebra's for three components: `(a + b) + c`.
#[inline(always)]
fn dot(a: &V, b: &V) -> L {
    a.x * b.x + a.y * b.y + a.z * b.z
}

/// [`quat::rotate`] lane by lane.
#[inline(always)]
fn rotate(q: &Q, v: &V) -> V {
    let u = V {
        x: q.i,
        y: q.j,
        z: q.k,
    };
    let c = cross(&u, v);
    let two = L::splat(2.0);
    let t = V {
        x: c.x * two,
        y: c.y * two,
        z: c.z * two,
    };
    let c = cross(&u, &t);
    V {
        x: t.x * q.w + c.x + v.x,
        y: t.y * q.w + c.y + v.y,
        z: t.z * q.w + c.z + v.z,
    }
}

#[inline(always)]
fn select_q(mask: M4, a: &Q, b: &Q) -> Q {
    Q {
        w: L::select(mask, a.w, b.w),
        i: L::select(mask, a.i, b.i),
        j: L::select(mask, a.j, b.j),
        k: L::select(mask, a.k, b.k),
    }
}

/// One value of each lane's item.
#[inline(always)]
fn gather<T: ?Sized>(items: &[&T; LANES], f: impl Fn(&T) -> Real) -> L {
    L::new([f(items[0]), f(items[1]), f(items[2]), f(items[3])])
}

/// One condition of each lane's item.
#[inline(always)]
fn gather_mask<T: ?Sized>(items: &[&T; LANES], f: impl Fn(&T) -> bool) -> M4 {
    M4::new([f(items[0]), f(items[1]), f(items[2]), f(items[3])])
}

/// The constants of the lanes: row `i` of [`k`].
#[derive(Clone, Copy)]
struct Consts<'a>(&'a ConstLanes);

impl Consts<'_> {
    #[inline(always)]
    fn get(self, i: usize) -> L {
        L::new(self.0.rows[i])
    }
}

/// The kernel over `R` rotor slots (at least every job's rotor count), for
/// 1 to [`LANES`] jobs, with the constants kept in `cache`.
///
/// # Safety
/// The CPU must have AVX.
#[target_feature(enable = "avx")]
pub(super) unsafe fn kernel<const R: usize>(
    slots: &mut [Option<InnerJob<'_>>],
    cache: &mut ConstLanes,
) {
    let count = slots.len();
    // Lanes past the jobs repeat the last job; their results are dropped.
    let job = |l: usize| slots[l.min(count - 1)].as_ref().expect("a job per slot");
    let jobs: [&InnerJob<'_>; LANES] = [job(0), job(1), job(2), job(3)];
    let ctrls: [&MultirotorController; LANES] = [0, 1, 2, 3].map(|l| &*jobs[l].ctrl);
    cache.load(&ctrls);
    let kc = Consts(cache);

    // The attitude and the thrust along the body's down axis
    // (`down_axis_ned`, the thrust clamp and the throttle of `inner_tick`).
    let att = Q {
        w: gather(&jobs, |j| j.state.quat.w),
        i: gather(&jobs, |j| j.state.quat.i),
        j: gather(&jobs, |j| j.state.quat.j),
        k: gather(&jobs, |j| j.state.quat.k),
    };
    let (one, two) = (L::splat(1.0), L::splat(2.0));
    let z_now = V {
        x: two * (att.i * att.k + att.w * att.j),
        y: two * (att.j * att.k - att.w * att.i),
        z: one - two * (att.i * att.i + att.j * att.j),
    };
    let f = V {
        x: gather(&ctrls, |c| c.thrust_ned_n.x),
        y: gather(&ctrls, |c| c.thrust_ned_n.y),
        z: gather(&ctrls, |c| c.thrust_ned_n.z),
    };
    let thrust = (-dot(&f, &z_now)).clamp(L::splat(0.0), kc.get(k::THRUST_MAX));
    let throttle = thrust * kc.get(k::THROTTLE_PER_N);

    let q_err = attitude_error(&ctrls, kc, &att, &z_now);
    let rate_sp = rates_for(&ctrls, kc, &att, &q_err);
    let dt = gather(&jobs, |j| j.dt_s);
    let w = V {
        x: gather(&jobs, |j| j.state.rates_frd_radps.x),
        y: gather(&jobs, |j| j.state.rates_frd_radps.y),
        z: gather(&jobs, |j| j.state.rates_frd_radps.z),
    };
    let (acc, integral) = rate_pids(&ctrls, kc, &rate_sp, &w, dt);

    // The moment: I·ω̇ + ω × (I·ω).
    let iv = V {
        x: kc.get(k::INERTIA),
        y: kc.get(k::INERTIA + 1),
        z: kc.get(k::INERTIA + 2),
    };
    let iw = V {
        x: iv.x * w.x,
        y: iv.y * w.y,
        z: iv.z * w.z,
    };
    let cr = cross(&w, &iw);
    let m = V {
        x: iv.x * acc[0] + cr.x,
        y: iv.y * acc[1] + cr.y,
        z: iv.z * acc[2] + cr.z,
    };
    let speed = mix::<R>(&ctrls[..count], kc, thrust, &m);

    let throttle = throttle.to_array();
    let integral = [
        integral[0].to_array(),
        integral[1].to_array(),
        integral[2].to_array(),
    ];
    let meas = [w.x.to_array(), w.y.to_array(), w.z.to_array()];
    for (l, slot) in slots.iter_mut().enumerate() {
        let job = slot.as_mut().expect("a job per slot");
        let c = &mut *job.ctrl;
        c.outer_countdown = c.outer_countdown.saturating_sub(1);
        c.throttle = throttle[l];
        let p = &mut c.rate_pids;
        for a in 0..3 {
            p.integral[a] = integral[a][l];
            p.last_meas[a] = meas[a][l];
        }
        p.has_last = true;
        let mut cmd = [0.0; MAX_ROTORS];
        for (out, s) in cmd[..c.n].iter_mut().zip(&speed) {
            *out = s[l];
        }
        *job.cmd = RotorCommand(cmd);
    }
}

/// The allocation by columns, its range check and the saturated mixes of
/// `ctrls` (the lanes in use), then the rotor speeds (`rate_mix`), rotor
/// by rotor.
#[inline(always)]
fn mix<const R: usize>(
    ctrls: &[&MultirotorController],
    kc: Consts<'_>,
    thrust: L,
    m: &V,
) -> [[Real; LANES]; R] {
    let zero = L::splat(0.0);
    let (t_min, t_max) = (kc.get(k::T_MIN), kc.get(k::T_MAX));
    let rotors = kc.get(k::ROTORS);
    let mut t = [zero; R];
    let mut within = rotors.ge(zero);
    for (r, t) in t.iter_mut().enumerate() {
        let col = |c: usize| kc.get(k::COLS + 4 * r + c);
        *t = col(0) * thrust + col(1) * m.x + col(2) * m.y + col(3) * m.z;
        let past = rotors.le(L::splat(r as Real));
        within = within & (past | (t.ge(t_min) & t.le(t_max)));
    }
    if !within.all() {
        // The saturated mixes, lane by lane on the scalar code.
        let within = within.to_array();
        let mut rows = [[0.0; LANES]; R];
        for (row, t) in rows.iter_mut().zip(&t) {
            *row = t.to_array();
        }
        let (thrust, mx, my, mz) = (
            thrust.to_array(),
            m.x.to_array(),
            m.y.to_array(),
            m.z.to_array(),
        );
        for (l, c) in ctrls.iter().enumerate() {
            if within[l] {
                continue;
            }
            let limits = MixLimits {
                t_min: c.t_min,
                t_max: c.t_max,
                k_t_inv: c.k_t_inv,
                speed_min: c.speed_min,
                speed_max: c.speed_max,
            };
            let moment = Vector3::new(mx[l], my[l], mz[l]);
            let sat = saturated_mix(&c.mixer, thrust[l], &moment, &limits);
            for (row, s) in rows.iter_mut().zip(sat) {
                row[l] = s;
            }
        }
        for (t, row) in t.iter_mut().zip(rows) {
            *t = L::new(row);
        }
    }
    let k_t_inv = kc.get(k::K_T_INV);
    let (speed_min, speed_max) = (kc.get(k::SPEED_MIN), kc.get(k::SPEED_MAX));
    let mut speed = [[0.0; LANES]; R];
    for (s, t) in speed.iter_mut().zip(t) {
        *s = (t.max(zero) * k_t_inv)
            .sqrt()
            .clamp(speed_min, speed_max)
            .to_array();
    }
    speed
}

/// The shortest rotation of each lane's thrust axis `down` onto its
/// setpoint's ([`quat::rotation_onto`]): the rotation, and the lanes
/// where it is the identity and where the axes are opposite.
#[inline(always)]
fn tilt(ctrls: &[&MultirotorController; LANES], down: &V) -> (Q, M4, M4) {
    let has_b = gather_mask(ctrls, |c| c.att_sp_down_dir.is_some());
    let b = |a: usize| gather(ctrls, |c| c.att_sp_down_dir.map_or(0.0, |d| d[a]));
    let nb = V {
        x: b(0),
        y: b(1),
        z: b(2),
    };
    let (zero, one) = (L::splat(0.0), L::splat(1.0));
    let sq = dot(down, down);
    let n = sq.sqrt();
    let na = V {
        x: down.x / n,
        y: down.y / n,
        z: down.z / n,
    };
    let c = cross(&na, &nb);
    let cos = dot(&na, &nb);
    let sin2 = dot(&c, &c);
    let both = sq.gt(zero) & has_b;
    let degenerate =
        sin2.le(L::splat(Real::EPSILON * Real::EPSILON)) | cos.le(L::splat(-1.0)) | cos.ge(one);
    let negative = cos.lt(zero);
    let identity = !both | (degenerate & !negative);
    let opposite = both & degenerate & negative;
    let w = one + cos;
    let nq = (w * w + sin2).sqrt();
    let q = Q {
        w: w / nq,
        i: c.x / nq,
        j: c.y / nq,
        k: c.z / nq,
    };
    (q, identity, opposite)
}

/// [`MultirotorController::attitude_error`] lane by lane.
#[inline(always)]
fn attitude_error(ctrls: &[&MultirotorController; LANES], kc: Consts<'_>, att: &Q, down: &V) -> Q {
    let q_des = Q {
        w: gather(ctrls, |c| c.att_sp.w),
        i: gather(ctrls, |c| c.att_sp.i),
        j: gather(ctrls, |c| c.att_sp.j),
        k: gather(ctrls, |c| c.att_sp.k),
    };
    let yaw_w = kc.get(k::YAW_W);
    let (q_tilt, identity, opposite) = tilt(ctrls, down);
    let (zero, one) = (L::splat(0.0), L::splat(1.0));

    // quat::identity_times(att) where the axes agree, q_tilt · att else.
    // identity_times' test of each coordinate (its bits without the sign,
    // less one, below the largest finite number's) is 0 < |x| ≤ MAX.
    let plain_coord = |x: L| {
        let abs = L::select(x.lt(zero), -x, x);
        abs.gt(zero) & abs.le(L::splat(Real::MAX))
    };
    let att_plain =
        plain_coord(att.i) & plain_coord(att.j) & plain_coord(att.k) & plain_coord(att.w);
    // Each product only when a lane takes it (the others' lanes are
    // selected away either way).
    let times_id = if (identity & !att_plain).none() {
        *att
    } else {
        let id = Q {
            w: one,
            i: zero,
            j: zero,
            k: zero,
        };
        select_q(att_plain, att, &mul(&id, att))
    };
    let q_red = if identity.all() {
        times_id
    } else {
        select_q(identity, &times_id, &mul(&q_tilt, att))
    };
    let mut q_mix = mul(&conj(&q_red), &q_des);
    let flip = q_mix.w.lt(zero);
    q_mix = select_q(
        flip,
        &Q {
            w: -q_mix.w,
            i: -q_mix.i,
            j: -q_mix.j,
            k: -q_mix.k,
        },
        &q_mix,
    );
    let z = q_mix.k.clamp(L::splat(-1.0), one);
    const TINY: Real = 1.0 / 67_108_864.0;
    let mut s = yaw_w * z;
    let tiny = L::select(z.lt(zero), -z, z).lt(L::splat(TINY));
    if !tiny.all() {
        // asin and sin for the lanes whose heading error is not tiny.
        let (tiny, z_a, w_a) = (tiny.to_array(), z.to_array(), yaw_w.to_array());
        let mut s_a = s.to_array();
        for l in 0..LANES {
            if !tiny[l] {
                s_a[l] = (w_a[l] * z_a[l].asin()).sin();
            }
        }
        s = L::new(s_a);
    }
    let yaw = Q {
        w: (one - s * s).sqrt(),
        i: zero,
        j: zero,
        k: s,
    };
    let weighted = if identity.all() {
        yaw
    } else {
        select_q(identity, &yaw, &mul(&conj(att), &mul(&q_red, &yaw)))
    };
    let whole = yaw_w.ge(one) | opposite;
    if whole.none() {
        weighted
    } else {
        select_q(whole, &mul(&conj(att), &q_des), &weighted)
    }
}

/// [`MultirotorController::rates_for`] lane by lane, from the attitude
/// error `q_err`.
#[inline(always)]
fn rates_for(ctrls: &[&MultirotorController; LANES], kc: Consts<'_>, att: &Q, q_err: &Q) -> [L; 3] {
    let zero = L::splat(0.0);
    let sgn = L::select(q_err.w.lt(zero), L::splat(-1.0), L::splat(1.0));
    let two = L::splat(2.0);
    let e = [
        q_err.i * two * sgn,
        q_err.j * two * sgn,
        q_err.k * two * sgn,
    ];
    let yaw_ff = gather(ctrls, |c| c.yaw_ff_radps);
    let no_ff = yaw_ff.eq(zero);
    let ff = if no_ff.all() {
        [zero; 3]
    } else {
        let down = V {
            x: zero,
            y: zero,
            z: L::splat(1.0),
        };
        let r = rotate(&conj(att), &down);
        [r.x, r.y, r.z].map(|r| L::select(no_ff, zero, r * yaw_ff))
    };
    let (rp_p, yaw_gain) = (kc.get(k::RP_P), kc.get(k::YAW_GAIN));
    let (rp_max, yaw_max) = (kc.get(k::RP_MAX), kc.get(k::YAW_MAX));
    [
        (rp_p * e[0] + ff[0]).clamp(-rp_max, rp_max),
        (rp_p * e[1] + ff[1]).clamp(-rp_max, rp_max),
        (yaw_gain * e[2] + ff[2]).clamp(-yaw_max, yaw_max),
    ]
}

/// The three rate PIDs of every lane ([`RatePids::update`] axis by axis):
/// the angular accelerations and the integrators to keep.
#[inline(always)]
fn rate_pids(
    ctrls: &[&MultirotorController; LANES],
    kc: Consts<'_>,
    sp: &[L; 3],
    w: &V,
    dt: L,
) -> ([L; 3], [L; 3]) {
    let pids: [&RatePids; LANES] = [0, 1, 2, 3].map(|l| &ctrls[l].rate_pids);
    let zero = L::splat(0.0);
    let meas = [w.x, w.y, w.z];
    let slope_ok = gather_mask(&pids, |p| p.has_last) & dt.gt(zero);
    let mut acc = [zero; 3];
    let mut keep = [zero; 3];
    for a in 0..3 {
        let (kp, ki, kd) = (kc.get(k::KP + a), kc.get(k::KI + a), kc.get(k::KD + a));
        let integral = gather(&pids, |p| p.integral[a]);
        let m = meas[a];
        let err = sp[a] - m;
        let slope = -(m - gather(&pids, |p| p.last_meas[a])) / dt;
        let d = L::select(slope_ok & kd.ne(zero), slope, zero);
        let unsat = kp * err + integral + kd * d + zero;
        let out_limit = kc.get(k::OUT_LIMIT + a);
        let out = unsat.clamp(-out_limit, out_limit);
        let i_limit = kc.get(k::I_LIMIT + a);
        let next = (integral + ki * err * dt).clamp(-i_limit, i_limit);
        let saturated_same_way = unsat.ne(out) & (err * unsat).gt(zero);
        acc[a] = out;
        keep[a] = L::select(saturated_same_way, integral, next);
    }
    (acc, keep)
}
