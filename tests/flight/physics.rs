//! Physics tests of the rigid body, the integrator and the multirotor model:
//! hover equilibrium, free fall, torque-free rotation, RK4's order.
//! The reference checks are those of `mavswarm validate --report`
//! (`mavswarm::validate::multirotor`): one implementation, two callers.

use mavswarm::model::multirotor::MAX_ROTORS;
use mavswarm::validate;
use mavswarm::validate::multirotor::quad;

use crate::common;
use common::assert_checks;

#[test]
fn hover_trim_carries_the_weight_and_holds_still() {
    assert_checks(&validate::multirotor::hover());
}

#[test]
fn free_fall_with_rotors_stopped_is_half_g_t_squared() {
    assert_checks(&validate::multirotor::free_fall());
}

#[test]
fn torque_free_body_keeps_its_angular_momentum_energy_and_unit_quaternion() {
    assert_checks(&validate::multirotor::torque_free());
}

#[test]
fn rk4_error_drops_about_sixteen_fold_when_the_step_halves() {
    assert_checks(&validate::multirotor::rk4_order());
}

#[test]
fn rotor_wrench_follows_equation_10() {
    let m = quad();
    // Front-right rotor (index 0) alone: lifts, rolls left (negative roll),
    // pitches up, and yaws clockwise (it spins counter-clockwise).
    let mut w = [0.0; MAX_ROTORS];
    w[0] = 800.0;
    let (f, mo) = m.rotor_wrench(&w);
    let t = m.thrust_coeff * 800.0 * 800.0;
    assert!((f.z + t).abs() < 1e-12);
    assert!(mo.x < 0.0 && mo.y > 0.0 && mo.z > 0.0, "{mo}");
    let arm = 0.246 / 2f64.sqrt();
    assert!((mo.x + arm * t).abs() < 1e-9 && (mo.y - arm * t).abs() < 1e-9);
}
