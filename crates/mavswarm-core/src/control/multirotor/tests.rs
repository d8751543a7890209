use super::*;
use crate::params::VehicleParams;

fn model(name: &str) -> MultirotorModel {
    match crate::params::test_multirotor(name) {
        VehicleParams::Multirotor(p) => p.model(),
        other => panic!("{name} is a multirotor, got {}", other.name()),
    }
}

/// A xorshift stream of values in [-0.5, 0.5) from `seed`.
fn uniform(seed: u64) -> impl FnMut() -> Real {
    let mut x = seed;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as Real / (1u64 << 53) as Real - 0.5
    }
}

/// The rate loop and mixer as they were written before the vector
/// form: three [`Pid`]s, the moment, [`Mixer::mix`], the rotor speeds.
struct Scalar {
    pids: [Pid; 3],
}

impl Scalar {
    fn new(g: &McGains, gravity: Real) -> Self {
        let _ = gravity;
        let big = 1e9;
        let rp = PidGains {
            kp: g.rate_rp_p,
            ki: g.rate_rp_i,
            kd: g.rate_rp_d,
            i_limit: 20.0,
            out_limit: big,
        };
        let yaw = PidGains {
            kp: g.rate_yaw_p,
            ki: g.rate_yaw_i,
            kd: 0.0,
            i_limit: 5.0,
            out_limit: big,
        };
        Self {
            pids: [Pid::new(rp), Pid::new(rp), Pid::new(yaw)],
        }
    }

    fn step(
        &mut self,
        c: &MultirotorController,
        w: Vector3,
        rate_sp: Vector3,
        thrust_n: Real,
        dt_s: Real,
    ) -> RotorCommand {
        let mut ang_acc = Vector3::zeros();
        for i in 0..3 {
            ang_acc[i] = self.pids[i].update(rate_sp[i], w[i], 0.0, dt_s);
        }
        let i = c.principal_inertia.expect("principal");
        let moment = i.component_mul(&ang_acc) + w.cross(&i.component_mul(&w));
        let thrusts = c.mixer.mix(
            &Wrench {
                thrust_n,
                moment_frd_nm: [moment.x, moment.y, moment.z],
            },
            c.t_min,
            c.t_max,
        );
        let mut cmd = [0.0; MAX_ROTORS];
        for i in 0..c.n {
            let w = (thrusts[i].max(0.0) * c.k_t_inv).sqrt();
            cmd[i] = w.clamp(c.speed_min, c.speed_max);
        }
        RotorCommand(cmd)
    }
}

#[test]
fn the_vector_rate_loop_and_mixer_equal_the_scalar_path_bit_for_bit() {
    // Quads and hexas, rates and setpoints from gentle to saturating
    // (the mixer's trade-offs) and signed zeros, with resets between
    // runs: every command and integrator as the scalar path's.
    let mut r = uniform(0x2545_F491_4F6C_DD1D);
    let mut saturated = 0;
    for name in ["quad", "hexa"] {
        let m = model(name);
        let mut c = MultirotorController::new(&m, McGains::default());
        let mut reference = Scalar::new(&c.gains, c.gravity);
        let dt = 1.0 / 250.0;
        let hover = c.mass_kg * c.gravity;
        for run in 0..200 {
            let scale = [0.01, 0.3, 3.0, 30.0][run % 4];
            let zeros = run % 5 == 0;
            for _ in 0..50 {
                let mut w = Vector3::new(r(), r(), r()) * scale;
                let mut sp = Vector3::new(r(), r(), r()) * scale;
                if zeros {
                    w = Vector3::new(0.0, -0.0, w.z);
                    sp = Vector3::new(-0.0, 0.0, 0.0);
                }
                let thrust = hover * (1.0 + 2.0 * r() * scale.min(1.0));
                let s = RigidBodyState {
                    rates_frd_radps: w,
                    ..RigidBodyState::default()
                };
                // The build for the CPU's SIMD extensions, on a copy, and
                // the baseline build: both as the scalar path.
                let mut simd = c.clone();
                let vector = super::rate_mix::rates_and_mix_simd(&mut simd, &s, sp, thrust, dt);
                let ours = c.rates_and_mix(&s, sp, thrust, dt);
                let theirs = reference.step(&c, w, sp, thrust, dt);
                let bits = |c: &RotorCommand| c.0.map(Real::to_bits);
                assert_eq!(bits(&ours), bits(&theirs), "{name} run {run}");
                assert_eq!(bits(&vector), bits(&theirs), "{name} run {run}, SIMD build");
                assert_eq!(simd.rate_pids, c.rate_pids, "{name} run {run}, SIMD build");
                for i in 0..3 {
                    assert_eq!(
                        c.rate_pids.integral[i].to_bits(),
                        reference.pids[i].integral().to_bits(),
                        "{name} run {run} axis {i}"
                    );
                }
                let u = c.mixer.mix_unlimited(&Wrench {
                    thrust_n: thrust,
                    moment_frd_nm: [0.0; 3],
                });
                if ours.0[..c.n]
                    .iter()
                    .any(|&v| v == c.speed_max || v == c.speed_min)
                    || u[0] > c.t_max
                {
                    saturated += 1;
                }
            }
            if run % 7 == 6 {
                c.reset();
                reference.pids.iter_mut().for_each(Pid::reset);
            }
        }
    }
    assert!(saturated > 100, "the saturated paths ran {saturated} times");
}

#[test]
fn holding_still_the_attitude_error_is_the_weighted_yaw_rotation() {
    // Thrust axes aligned (a setpoint that differs from the attitude by a
    // heading change only): PX4's att⁻¹ · (att · yaw) is the weighted yaw
    // rotation itself, which the loop now returns without the products.
    // It equals the products to rounding, and its roll and pitch parts
    // are exactly zero.
    let m = model("quad");
    let mut c = MultirotorController::new(&m, McGains::default());
    assert!(c.yaw_w < 1.0, "the heading is weighted after the tilt");
    let mut identity = 0;
    for k in 0..400 {
        let t = k as Real * 0.37;
        let att = UnitQuaternion::from_euler_angles(0.3 * t.sin(), -0.2 * t.cos(), t);
        let dpsi = [1e-9, -3e-4, 0.05, -0.8, 2.5][k % 5];
        c.set_att_sp(att * UnitQuaternion::from_euler_angles(0.0, 0.0, dpsi));
        let down = down_axis_ned(att.quaternion());
        if quat::rotation_onto(&down, c.att_sp_down_dir) != quat::Between::Identity {
            continue;
        }
        identity += 1;
        let q_err = c.attitude_error(&att, &down);
        assert_eq!((q_err.i, q_err.j), (0.0, 0.0), "case {k}");
        // The products as PX4 writes them, in nalgebra's arithmetic.
        let q = *att.quaternion();
        let mut q_mix = q.conjugate() * c.att_sp.quaternion();
        if q_mix.w < 0.0 {
            q_mix = -q_mix;
        }
        let z = q_mix.k.clamp(-1.0, 1.0);
        let half = c.yaw_w * z.asin();
        let yaw = Quaternion::new(half.cos(), 0.0, 0.0, half.sin());
        let full = q.conjugate() * (q * yaw);
        assert!((q_err.coords - full.coords).norm() < 1e-12, "case {k}");
        assert!((q_err.norm() - 1.0).abs() < 1e-15, "case {k}");
    }
    assert!(identity > 300, "the aligned branch ran {identity} times");
}

/// One lane of [`the_inner_loops_in_lanes_equal_the_scalar_path_bit_for_bit`]'s
/// block `case`, lane `k`: a controller of `m` and the state it flies.
fn lane_case(
    m: &MultirotorModel,
    r: &mut impl FnMut() -> Real,
    case: usize,
    k: usize,
) -> (MultirotorController, RigidBodyState) {
    let mut g = McGains::default();
    match (case + k) % 4 {
        1 => g.att_yaw_p = 7.0,
        2 => g.rate_rp_d = 0.0,
        3 => g.att_rp_p = 4.0,
        _ => {}
    }
    let mut c = MultirotorController::new(m, g);
    let att = UnitQuaternion::from_euler_angles(r() * 2.0, r() * 2.0, r() * 7.0);
    // Every fourth block takes one kind of setpoint in every lane (the
    // kernel skips a product no lane needs).
    let kind = if case.is_multiple_of(4) {
        case / 4
    } else {
        case / 3 + k
    };
    let sp = match kind % 5 {
        0 => att,
        1 => {
            let dpsi = [1e-9, -3e-4, 0.05, 2.5][case % 4];
            att * UnitQuaternion::from_euler_angles(0.0, 0.0, dpsi)
        }
        2 => att * UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, r()),
        _ => UnitQuaternion::from_euler_angles(r(), r(), r() * 7.0),
    };
    c.set_att_sp(sp);
    let hover = c.mass_kg * c.gravity;
    let scale = [0.02, 0.5, 1.0, 4.0][(case + k) % 4];
    c.thrust_ned_n = Vector3::new(r(), r(), -1.0 - r()) * hover * scale;
    c.yaw_ff_radps = match case % 3 {
        0 => 0.0,
        1 => r() * 3.0,
        _ if k.is_multiple_of(2) => 0.0,
        _ => r() * 3.0,
    };
    let s = RigidBodyState {
        quat: *att.quaternion(),
        rates_frd_radps: Vector3::new(r(), r(), r()) * scale * 3.0,
        ..RigidBodyState::default()
    };
    // Integrators running (or fresh: no last measurement).
    if !case.is_multiple_of(5) {
        let mut before = s;
        before.rates_frd_radps *= 0.9;
        c.update_inner(&before, 0.004);
    }
    (c, s)
}

/// What a lane of the kernel must equal bit for bit: the command, the rate
/// integrators and last measurements, the throttle and the countdown.
fn lane_bits(c: &MultirotorController, cmd: &RotorCommand) -> impl PartialEq + std::fmt::Debug {
    let p = &c.rate_pids;
    (
        cmd.0.map(Real::to_bits),
        p.integral.map(Real::to_bits),
        p.last_meas.map(Real::to_bits),
        p.has_last,
        c.throttle.to_bits(),
        c.outer_countdown,
    )
}

#[test]
fn the_inner_loops_in_lanes_equal_the_scalar_path_bit_for_bit() {
    // Blocks of two to four controllers, quads and hexas with gains that
    // weight the heading or not and a rate D or none, against their own
    // scalar update_inner: setpoints equal to the attitude, a heading
    // away (tiny to large), opposite thrust axes and anything else, with
    // and without a yaw-rate feed-forward, gentle to saturating thrust,
    // integrators fresh or running. Every command, integrator, throttle
    // and countdown as the scalar path's.
    let mut r = uniform(0x9E37_79B9_7F4A_7C15);
    let (mut tilted, mut asin, mut opposite, mut saturated) = (0, 0, 0, 0);
    let mut aligned_blocks = 0;
    // Kept across blocks, as the world keeps it: lanes that hold a
    // controller's constants already are not loaded again.
    let mut lanes = InnerLanes::default();
    for (name, small) in [("quad", true), ("hexa", false)] {
        let m = model(name);
        for case in 0..3000 {
            let count = 2 + case % 3;
            let (mut ctrls, states): (Vec<_>, Vec<_>) =
                (0..count).map(|k| lane_case(&m, &mut r, case, k)).unzip();
            let between = |k: usize| {
                quat::rotation_onto(&down_axis_ned(&states[k].quat), ctrls[k].att_sp_down_dir)
            };
            let kinds: Vec<_> = (0..count).map(between).collect();
            tilted += kinds
                .iter()
                .filter(|b| matches!(b, quat::Between::Rotation(_)))
                .count();
            opposite += kinds
                .iter()
                .filter(|b| **b == quat::Between::Opposite)
                .count();
            if kinds.iter().all(|b| *b == quat::Between::Identity) {
                aligned_blocks += 1;
            }
            let dt = [0.004, 0.02, 0.0][case % 7 / 3];
            let mut scalar = ctrls.clone();
            let want: Vec<RotorCommand> = scalar
                .iter_mut()
                .zip(&states)
                .map(|(c, s)| c.update_inner(s, dt))
                .collect();
            let mut got = vec![RotorCommand::default(); count];
            let mut block = InnerBlock::new(small);
            for ((c, s), cmd) in ctrls.iter_mut().zip(&states).zip(got.iter_mut()) {
                assert_eq!(c.inner_lane_class(), Some(small));
                block.push(InnerJob {
                    ctrl: c,
                    state: s,
                    dt_s: dt,
                    cmd,
                });
            }
            block.run(&mut lanes);
            for k in 0..count {
                let theirs = &scalar[k];
                assert_eq!(
                    lane_bits(&ctrls[k], &got[k]),
                    lane_bits(theirs, &want[k]),
                    "{name} case {case} lane {k}"
                );
                let q =
                    theirs.attitude_error(&states[k].attitude(), &down_axis_ned(&states[k].quat));
                if q.k.abs() >= 1.0 / 67_108_864.0 && theirs.yaw_w < 1.0 {
                    asin += 1;
                }
                if want[k].0[..theirs.n]
                    .iter()
                    .any(|&v| v == theirs.speed_max || v == theirs.speed_min)
                {
                    saturated += 1;
                }
            }
        }
    }
    assert!(tilted > 1000 && asin > 1000, "tilted {tilted}, asin {asin}");
    assert!(
        opposite > 100 && saturated > 1000,
        "opposite {opposite}, saturated {saturated}"
    );
    assert!(aligned_blocks > 100, "aligned blocks {aligned_blocks}");
}
