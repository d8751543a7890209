//! The procedure flown on the model: take off, settle, one position step,
//! settle, land; each step's milestones measured as the reference's were.

use super::{ApFlight, TAKEOFF_ALT_M, TARGET_NED_M, dist};
use crate::math::Real;
use crate::vehicle::{Command, FlightMode, Outcome, Setpoint};
use crate::world::World;

/// Flies the procedure with vehicle 0 of `w` (for tuning experiments).
pub fn fly_world(mut w: World) -> ApFlight {
    let mut f = ApFlight {
        arm_to_9_5_s: Real::INFINITY,
        takeoff_settled_s: Real::INFINITY,
        within_s: [Real::INFINITY; 4],
        move_settled_s: Real::INFINITY,
        land_to_disarm_s: Real::INFINITY,
        ..ApFlight::default()
    };
    let _ = w.agents[0].command(Command::SetMode(FlightMode::Guided));
    if w.agents[0].command(Command::Arm) != Outcome::Accepted {
        return f;
    }
    let _ = w.agents[0].command(Command::Takeoff {
        alt_rel_m: Some(TAKEOFF_ALT_M),
    });
    fly_climb(&mut w, &mut f);
    fly_move(&mut w, &mut f);
    fly_land(&mut w, &mut f);
    f
}

/// Vehicle 0's position and velocity, NED.
fn pos_vel(w: &World) -> ([Real; 3], [Real; 3]) {
    let a = &w.agents[0];
    let (p, v) = (a.pos_ned_m(), a.vel_ned_mps());
    ([p.x, p.y, p.z], [v.x, v.y, v.z])
}

/// The ticks of `s` seconds of `w`.
fn ticks(w: &World, s: Real) -> usize {
    (s / w.dt_s()).round() as usize
}

/// Steps 1–2: climb until settled, then 2 s.
fn fly_climb(w: &mut World, f: &mut ApFlight) {
    let t_arm = w.time_s();
    let mut settled_at = None;
    for _ in 0..ticks(w, 60.0) {
        w.step();
        let (p, v) = pos_vel(w);
        let t = w.time_s() - t_arm;
        if -p[2] >= 9.5 && !f.arm_to_9_5_s.is_finite() {
            f.arm_to_9_5_s = t;
        }
        if settled_at.is_none() && (p[2] + TAKEOFF_ALT_M).abs() < 0.3 && v[2].abs() < 0.2 {
            f.takeoff_settled_s = t;
            settled_at = Some(w.time_s());
        }
        if settled_at.is_some_and(|s| w.time_s() - s >= 2.0) {
            break;
        }
    }
}

/// Steps 3–4: the step to [`TARGET_NED_M`], until settled, then 5 s.
fn fly_move(w: &mut World, f: &mut ApFlight) {
    let sp = Setpoint {
        pos_ned_m: TARGET_NED_M.map(Some),
        ..Setpoint::default()
    };
    let _ = w.agents[0].command(Command::Setpoint(sp));
    let t_cmd = w.time_s();
    let mut settled_at = None;
    for _ in 0..ticks(w, 60.0) {
        w.step();
        let (p, v) = pos_vel(w);
        let t = w.time_s() - t_cmd;
        f.track.push((t, p));
        let d = dist(p, TARGET_NED_M);
        for (i, r) in [5.0, 1.0, 0.5, 0.2].into_iter().enumerate() {
            if d < r && !f.within_s[i].is_finite() {
                f.within_s[i] = t;
            }
        }
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if settled_at.is_none() && d < 0.2 && speed < 0.1 {
            f.move_settled_s = t;
            settled_at = Some(w.time_s());
        }
        f.overshoot_m = f.overshoot_m.max(p[0] - TARGET_NED_M[0]);
        f.peak_speed_mps = f.peak_speed_mps.max(v[0].hypot(v[1]));
        let (_, pitch, _) = w.agents[0].attitude().euler_angles();
        f.peak_pitch_deg = f.peak_pitch_deg.max(pitch.to_degrees().abs());
        f.max_cross_track_m = f.max_cross_track_m.max(p[1].abs());
        f.max_alt_err_m = f.max_alt_err_m.max((p[2] - TARGET_NED_M[2]).abs());
        if settled_at.is_some_and(|s| w.time_s() - s >= 5.0) {
            break;
        }
    }
}

/// Step 5: land, until disarmed.
fn fly_land(w: &mut World, f: &mut ApFlight) {
    let _ = w.agents[0].command(Command::SetMode(FlightMode::Land));
    let t_land = w.time_s();
    for _ in 0..ticks(w, 120.0) {
        w.step();
        if !w.agents[0].armed() {
            f.land_to_disarm_s = w.time_s() - t_land;
            break;
        }
    }
}
