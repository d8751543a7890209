//! The multirotor body of an agent: model, autopilot and the mode logic that
//! turns the flight mode into an autopilot target.

use crate::control::guidance::orbit_point;
use crate::control::multirotor::{McTarget, MultirotorController};
use crate::env::atmosphere::AirState;
use crate::math::{Real, UnitQuaternion, Vector3};
use crate::model::lanes::{LaneAirframe, MultirotorLanes};
use crate::model::multirotor::{
    MAX_ROTORS, MotorLag, MultirotorEnv, MultirotorModel, MultirotorState, RotorCommand,
};
use crate::params::MultirotorParams;
use crate::vehicle::agent::{AgentConfig, BaseView, Core};
use crate::vehicle::body::{
    KindPolicy, ParamValue, RawState, VehicleBody, body_any, rigid_body_kinematics, rigid_raw_state,
};
use crate::vehicle::command::AttitudeTarget;
use crate::vehicle::{FlightMode, OrbitYaw, Sticks, VehicleKind};

/// A multirotor's model, state and autopilot.
///
/// What every tick reads comes first, in declaration order (`repr(C)`), so
/// that it shares few cache lines.
#[derive(Debug, Clone)]
#[repr(C)]
pub struct MultirotorBody {
    /// Motor-lag factors of the last step length (recomputed when the step
    /// length or the params change).
    lag: MotorLag,
    /// Physics ticks per controller tick at the step length of `lag`.
    ticks_per_ctrl: u64,
    /// The ground plane under the vehicle in the current step, NED down, m.
    ground_down_m: Real,
    /// Whether the vehicle rests on the ground after the current step.
    contact: bool,
    /// The integrated state.
    pub state: MultirotorState,
    /// The command computed at the last controller tick, applied from the
    /// next physics tick on (zero-order hold with one tick of delay).
    pub held_cmd: RotorCommand,
    /// The rotor command of the current physics step (the one held from
    /// the controller tick before).
    applied_cmd: RotorCommand,
    /// The environment the model sees.
    pub env: MultirotorEnv,
    /// The airframe in lane form at the step length of `lag` (`None` when
    /// its inertia is not diagonal).
    lane_airframe: Option<LaneAirframe>,
    /// The autopilot.
    pub ctrl: MultirotorController,
    /// The airframe.
    pub model: MultirotorModel,
    /// While resting on a mobile base's deck: the position offset in the
    /// base's heading frame (m) and the yaw offset (rad).
    pub on_deck: Option<(Vector3, Real)>,
    /// The params in force (changed at run time through parameters; boxed,
    /// as the per-tick path does not read them).
    pub params: Box<MultirotorParams>,
    /// How long the land detector has seen the vehicle resting just over
    /// the ground, slow, with nothing asking it up, s.
    near_ground_s: Real,
    /// Parked this tick: disarmed on the ground at rest with the rotors
    /// stopped, so neither the autopilot nor the physics run (the ground
    /// holds it, wind or not): a parked vehicle costs only its telemetry.
    parked: bool,
}

/// Rotor speeds below this count as stopped for parking, rad/s (a rotor
/// spinning down reaches it about 9 s after disarming; it is then set to 0).
const PARKED_ROTOR_RADPS: Real = 1e-3;

/// The land detector (`AgentConfig::land_detector_all_modes`): a vehicle
/// this close over the ground, m, ...
const LAND_DETECT_HEIGHT_M: Real = 0.15;
/// ... moving slower than this, m/s, ...
const LAND_DETECT_SPEED_MPS: Real = 0.25;
/// ... for this long, s, has touched down: the rotors go to idle and it
/// settles (PX4's detector takes about as long).
const LAND_DETECT_S: Real = 1.0;
/// Horizontal speed at full stick in position control, m/s (PX4
/// MPC_VEL_MANUAL).
const STICK_SPEED_XY_MPS: Real = 10.0;
/// Climb or sink rate at full throttle stick, m/s (PX4 MPC_Z_VEL_MAX_UP).
const STICK_CLIMB_MPS: Real = 3.0;
/// Yaw rate at full yaw stick, rad/s (PX4 MPC_MAN_Y_MAX, 150 °/s).
const STICK_YAW_RATE_RADPS: Real = 150.0 * std::f64::consts::PI / 180.0;
/// Below this horizontal speed a centred-stick brake becomes a position
/// hold, m/s.
const STICK_BRAKE_DONE_MPS: Real = 0.3;
/// The velocity-loop lag the orbit's centripetal lead makes up for, s.
const ORBIT_LAG_S: Real = 0.5;

/// Clearance over the deck kept while returning to a mobile base, m.
const BASE_CLEARANCE_M: Real = 3.0;

/// Beyond this horizontal distance from its target a guided go-to turns to
/// face it (with `AgentConfig::guided_like_auto`), m (ArduCopter stops
/// turning within 2 m, where the bearing becomes noise).
const GUIDED_YAW_MIN_DIST_M: Real = 2.0;

fn rot_z(v: Vector3, yaw: Real) -> Vector3 {
    let (c, s) = (yaw.cos(), yaw.sin());
    Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

impl MultirotorBody {
    pub(crate) fn new(p: &MultirotorParams, _cfg: &AgentConfig) -> Self {
        let model = p.model();
        let ctrl = MultirotorController::new(&model, p.control);
        Self {
            state: MultirotorState::default(),
            ctrl,
            held_cmd: RotorCommand::default(),
            env: MultirotorEnv::default(),
            params: Box::new(p.clone()),
            on_deck: None,
            lag: model.motor_lag(0.0),
            lane_airframe: None,
            ticks_per_ctrl: 1,
            applied_cmd: RotorCommand::default(),
            ground_down_m: 0.0,
            contact: false,
            near_ground_s: 0.0,
            parked: false,
            model,
        }
    }

    /// Replaces the params, keeping the state: the model and the controller
    /// take the new values from the next tick on.
    ///
    /// # Errors
    /// The validation error when the new set is invalid (nothing changes).
    pub fn set_params(
        &mut self,
        p: MultirotorParams,
    ) -> Result<(), crate::params::check::ParamError> {
        p.validate("")?;
        self.model = p.model();
        self.lag = self.model.motor_lag(0.0);
        let mut ctrl = MultirotorController::new(&self.model, p.control);
        ctrl.copy_state_from(&self.ctrl);
        self.ctrl = ctrl;
        *self.params = p;
        Ok(())
    }

    fn target(&self, core: &mut Core) -> McTarget {
        // Where the autopilot believes it is.
        let pos = self.state.body.pos_ned_m + core.nav_error_ned_m;
        let nav = core.nav;
        let hold = |p: Vector3, yaw: Real| McTarget {
            pos_ned_m: [Some(p.x), Some(p.y), Some(p.z)],
            yaw_rad: Some(yaw),
            speed_xy_max_mps: nav.cruise_speed_mps,
            ..McTarget::default()
        };
        match core.mode {
            FlightMode::Takeoff => McTarget {
                speed_up_max_mps: Some(self.ctrl.gains.takeoff_speed_mps),
                ..hold(nav.takeoff_target_ned_m, nav.hold_yaw_rad)
            },
            FlightMode::Mission if nav.mission_takeoff => McTarget {
                speed_up_max_mps: Some(self.ctrl.gains.takeoff_speed_mps),
                ..hold(nav.takeoff_target_ned_m, nav.hold_yaw_rad)
            },
            FlightMode::Land => land_at(nav.hold_pos_ned_m, nav.hold_yaw_rad, self.descent(core)),
            FlightMode::Guided => {
                let sp = nav.setpoint;
                let mut t = McTarget {
                    pos_ned_m: sp.pos_ned_m,
                    vel_ned_mps: sp.vel_ned_mps,
                    yaw_rad: sp.yaw_rad,
                    yaw_rate_radps: sp.yaw_rate_radps,
                    ..McTarget::default()
                };
                if core.config.guided_like_auto
                    && let [Some(n), Some(e), _] = sp.pos_ned_m
                {
                    // ArduCopter: a go-to flies at WPNAV_SPEED (DO_CHANGE_SPEED
                    // sets it) and, without a heading, turns to face its
                    // target (WP_YAW_BEHAVIOR 2) until within 2 m.
                    t.speed_xy_max_mps = nav.cruise_speed_mps;
                    if sp.yaw_rad.is_none() && sp.yaw_rate_radps.is_none() {
                        let (dn, de) = (n - pos.x, e - pos.y);
                        if dn.hypot(de) > GUIDED_YAW_MIN_DIST_M {
                            core.nav.hold_yaw_rad = de.atan2(dn);
                        }
                        t.yaw_rad = Some(core.nav.hold_yaw_rad);
                    }
                }
                t
            }
            FlightMode::ReturnToLaunch if nav.base_index.is_some() && core.base.is_some() => {
                let base = core.base.expect("checked");
                self.base_target(core, &base)
            }
            FlightMode::ReturnToLaunch => {
                // Home, or the rally point RTL chose (same altitudes).
                let home = nav.rtl_point_ned_m.unwrap_or(nav.home_ned_m);
                let rtl_z = (home.z - core.config.rtl_alt_m).min(nav.hold_pos_ned_m.z);
                match nav.rtl_phase {
                    0 => {
                        if (pos.z - rtl_z).abs() < 0.5 {
                            core.nav.rtl_phase = 1;
                        }
                        hold(
                            Vector3::new(nav.hold_pos_ned_m.x, nav.hold_pos_ned_m.y, rtl_z),
                            nav.hold_yaw_rad,
                        )
                    }
                    1 => {
                        let target = Vector3::new(home.x, home.y, rtl_z);
                        if (pos - target).xy().norm() < 1.0 {
                            core.nav.rtl_phase = 2;
                        }
                        hold(target, nav.hold_yaw_rad)
                    }
                    _ => land_at(home, nav.hold_yaw_rad, self.descent(core)),
                }
            }
            FlightMode::PosHold | FlightMode::AltHold => self.stick_target(core),
            FlightMode::Orbit if nav.orbit.is_some() => {
                let o = nav.orbit.expect("checked");
                let c = o.centre_ned_m;
                let p = orbit_point(
                    [c.x, c.y],
                    o.radius_m,
                    o.speed_mps,
                    [pos.x, pos.y],
                    ORBIT_LAG_S,
                );
                let (yaw_rad, yaw_rate_radps) = match o.yaw {
                    OrbitYaw::TowardsCentre => (Some(p.bearing_to_centre_rad), None),
                    OrbitYaw::Initial => (Some(nav.hold_yaw_rad), None),
                    OrbitYaw::Tangent => (Some(p.course_rad), None),
                    OrbitYaw::Uncontrolled => (None, Some(0.0)),
                    OrbitYaw::Sticks => (
                        None,
                        Some(Sticks::shaped(core.sticks().yaw) * STICK_YAW_RATE_RADPS),
                    ),
                };
                McTarget {
                    pos_ned_m: [Some(p.pos_ne_m[0]), Some(p.pos_ne_m[1]), Some(c.z)],
                    vel_ned_mps: [Some(p.vel_ne_mps[0]), Some(p.vel_ne_mps[1]), None],
                    yaw_rad,
                    yaw_rate_radps,
                    speed_xy_max_mps: Some(o.speed_mps * 1.5 + 1.0),
                    ..McTarget::default()
                }
            }
            FlightMode::Follow => self.follow_target(core),
            _ => hold(nav.hold_pos_ned_m, nav.hold_yaw_rad),
        }
    }

    /// The descent speed of LAND and RTL at the current height over the
    /// ground (`AgentConfig::descent`), m/s.
    fn descent(&self, core: &Core) -> Real {
        let height = self.ground_down_m - self.state.body.pos_ned_m.z;
        core.config.descent.speed_at(height)
    }

    /// Position control (PX4 POSCTL, ArduPilot LOITER and POSHOLD) and
    /// altitude control (ALTCTL, ALT_HOLD): the sticks give the horizontal
    /// velocity (body frame), the climb rate and the yaw rate; centred,
    /// the vehicle brakes and holds where it stopped (altitude control
    /// holds the altitude and stops, but keeps no horizontal position).
    fn stick_target(&self, core: &mut Core) -> McTarget {
        // Where the autopilot believes it is.
        let pos = self.state.body.pos_ned_m + core.nav_error_ned_m;
        let vel = self.state.body.vel_ned_mps();
        let st = core.sticks();
        let yaw = self.state.body.attitude().euler_angles().2;
        let (fwd, right) = (Sticks::shaped(st.pitch), Sticks::shaped(st.roll));
        let climb = st.climb();
        let yaw_in = Sticks::shaped(st.yaw);
        let nav = &mut core.nav;
        let mut t = McTarget::default();
        if fwd != 0.0 || right != 0.0 {
            let v = rot_z(Vector3::new(fwd, right, 0.0) * STICK_SPEED_XY_MPS, yaw);
            t.vel_ned_mps[0] = Some(v.x);
            t.vel_ned_mps[1] = Some(v.y);
            nav.hold_pos_ned_m.x = pos.x;
            nav.hold_pos_ned_m.y = pos.y;
        } else if core.mode == FlightMode::AltHold || vel.xy().norm() > STICK_BRAKE_DONE_MPS {
            t.vel_ned_mps[0] = Some(0.0);
            t.vel_ned_mps[1] = Some(0.0);
            nav.hold_pos_ned_m.x = pos.x;
            nav.hold_pos_ned_m.y = pos.y;
        } else {
            t.pos_ned_m[0] = Some(nav.hold_pos_ned_m.x);
            t.pos_ned_m[1] = Some(nav.hold_pos_ned_m.y);
        }
        if climb != 0.0 {
            t.vel_ned_mps[2] = Some(-climb * STICK_CLIMB_MPS);
            nav.hold_pos_ned_m.z = pos.z;
        } else {
            t.pos_ned_m[2] = Some(nav.hold_pos_ned_m.z);
        }
        if yaw_in != 0.0 {
            t.yaw_rate_radps = Some(yaw_in * STICK_YAW_RATE_RADPS);
            nav.hold_yaw_rad = yaw;
        } else {
            t.yaw_rad = Some(nav.hold_yaw_rad);
        }
        t
    }

    /// Follow mode: a point at the follow offset from the target (PX4:
    /// distance and angle from the target's heading at a height above home;
    /// ArduPilot: a NED offset), with the target's velocity as feed-forward,
    /// facing the target. Without a target, hold.
    fn follow_target(&self, core: &mut Core) -> McTarget {
        // Where the autopilot believes it is.
        let pos = self.state.body.pos_ned_m + core.nav_error_ned_m;
        let nav = core.nav;
        let Some(tg) = core.follow_target() else {
            return McTarget {
                pos_ned_m: [
                    Some(nav.hold_pos_ned_m.x),
                    Some(nav.hold_pos_ned_m.y),
                    Some(nav.hold_pos_ned_m.z),
                ],
                yaw_rad: Some(nav.hold_yaw_rad),
                ..McTarget::default()
            };
        };
        let f = core.config.follow;
        let goal = match nav.follow_offset_ned_m {
            Some(o) => tg.pos_ned_m + o,
            None => {
                let v = tg.vel_ned_mps.xy();
                // The target's heading from its velocity; standing still,
                // keep the bearing the vehicle has from it.
                let bearing = if v.norm() > 0.3 {
                    v.y.atan2(v.x) + f.angle_rad
                } else {
                    let d = (pos - tg.pos_ned_m).xy();
                    if d.norm() > 0.1 {
                        d.y.atan2(d.x)
                    } else {
                        nav.hold_yaw_rad + f.angle_rad
                    }
                };
                let (s, c) = bearing.sin_cos();
                Vector3::new(
                    tg.pos_ned_m.x + f.distance_m * c,
                    tg.pos_ned_m.y + f.distance_m * s,
                    nav.home_ned_m.z - f.height_m,
                )
            }
        };
        // Responsiveness: 0 tracks the goal itself, 1 lags it by 2 s of
        // the target's motion.
        let lead = 1.0 - f.responsiveness.clamp(0.0, 1.0);
        let to_target = (tg.pos_ned_m - pos).xy();
        let yaw = if to_target.norm() > 1.0 {
            to_target.y.atan2(to_target.x)
        } else {
            nav.hold_yaw_rad
        };
        core.nav.hold_yaw_rad = yaw;
        core.nav.hold_pos_ned_m = goal;
        let vff = tg.vel_ned_mps * lead;
        McTarget {
            pos_ned_m: [Some(goal.x), Some(goal.y), Some(goal.z)],
            vel_ned_mps: [Some(vff.x), Some(vff.y), None],
            yaw_rad: Some(yaw),
            ..McTarget::default()
        }
    }

    /// Manual and stabilized: roll and pitch from the sticks up to the
    /// tilt limit, the yaw rate from the yaw stick, the collective from
    /// the throttle (mid-stick is hover).
    fn stick_attitude(&self, core: &mut Core, dt_s: Real) -> AttitudeTarget {
        let st = core.sticks();
        let tilt = self.ctrl.gains.tilt_max_deg.to_radians();
        core.nav.hold_yaw_rad = crate::math::wrap_pi(
            core.nav.hold_yaw_rad + Sticks::shaped(st.yaw) * STICK_YAW_RATE_RADPS * dt_s,
        );
        let weight = self.model.body.mass_kg * self.model.body.gravity_mps2;
        let hover = (weight / self.ctrl.thrust_of_fraction(1.0)).clamp(0.05, 0.95);
        let thrust = if st.throttle <= 0.5 {
            st.throttle / 0.5 * hover
        } else {
            hover + (st.throttle - 0.5) / 0.5 * (1.0 - hover)
        };
        AttitudeTarget {
            attitude: Some(UnitQuaternion::from_euler_angles(
                st.roll * tilt,
                -st.pitch * tilt,
                core.nav.hold_yaw_rad,
            )),
            rates_frd_radps: None,
            thrust,
        }
    }

    /// RTL to a mobile base: keep altitude (at least 3 m over the deck), fly
    /// to the base's current position with its velocity as feed-forward,
    /// then descend onto the deck while tracking it.
    fn base_target(&self, core: &mut Core, base: &BaseView) -> McTarget {
        let pos = self.state.body.pos_ned_m;
        let vel = self.state.body.vel_ned_mps();
        let nav = core.nav;
        let deck = base.deck_ned_m;
        let ret_z = nav.hold_pos_ned_m.z.min(deck.z - BASE_CLEARANCE_M);
        let err = (deck - pos).xy().norm();
        let track = |z: Option<Real>, vz: Option<Real>| McTarget {
            pos_ned_m: [Some(deck.x), Some(deck.y), z],
            vel_ned_mps: [Some(base.vel_ned_mps.x), Some(base.vel_ned_mps.y), vz],
            yaw_rad: Some(nav.hold_yaw_rad),
            speed_xy_max_mps: nav
                .cruise_speed_mps
                .map(|v| v + base.vel_ned_mps.xy().norm()),
            speed_down_max_mps: vz,
            ..McTarget::default()
        };
        match nav.rtl_phase {
            0 => {
                if (pos.z - ret_z).abs() < 0.5 {
                    core.nav.rtl_phase = 1;
                }
                McTarget {
                    pos_ned_m: [
                        Some(nav.hold_pos_ned_m.x),
                        Some(nav.hold_pos_ned_m.y),
                        Some(ret_z),
                    ],
                    yaw_rad: Some(nav.hold_yaw_rad),
                    ..McTarget::default()
                }
            }
            1 => {
                let rel_speed = (vel - base.vel_ned_mps).xy().norm();
                if err < 0.3 * base.deck_radius_m.max(0.5) && rel_speed < 0.5 {
                    core.nav.rtl_phase = 2;
                }
                track(Some(ret_z), None)
            }
            _ => {
                if err > 2.0 * base.deck_radius_m.max(0.5) && pos.z < deck.z - 0.5 {
                    core.nav.rtl_phase = 1;
                    core.nav.hold_pos_ned_m.z = pos.z;
                }
                track(None, Some(self.ctrl.gains.land_speed_mps))
            }
        }
    }

    /// The ground plane under the multirotor (NED down, m): the base's deck
    /// when over it, home otherwise.
    fn ground_down(&self, core: &Core) -> Real {
        let pos = self.state.body.pos_ned_m;
        match core.base {
            Some(b)
                if core.nav.base_index.is_some()
                    && (pos - b.deck_ned_m).xy().norm() <= b.deck_radius_m
                    && pos.z <= b.deck_ned_m.z + 0.05 =>
            {
                b.deck_ned_m.z
            }
            _ => core.ground_down_m(),
        }
    }

    /// The first part of a step, before the physics: the autopilot (at its
    /// own rate) and the ground under the vehicle.
    fn step_control(&mut self, core: &mut Core, dt_s: Real, tick: u64) {
        if self.lag.dt_s != dt_s {
            self.lag = self.model.motor_lag(dt_s);
            self.lane_airframe = LaneAirframe::new(&self.model, &self.lag);
            self.ticks_per_ctrl = ((1.0 / (self.ctrl.gains.rate_hz * dt_s)).round() as u64).max(1);
        }
        let every = self.ticks_per_ctrl;
        self.parked = self.parks(core);
        if self.parked {
            self.state.rotor_speed_radps = [0.0; MAX_ROTORS];
            self.applied_cmd = RotorCommand::default();
            self.ground_down_m = self.state.body.pos_ned_m.z;
            return;
        }
        // The command held from the controller tick before drives this step;
        // a motor that is off gets none (its rotor spins down with the
        // motor lag), and the allocation leaves it out.
        self.applied_cmd = self.held_cmd;
        let off = core.faults.motors_off;
        if off != 0 || self.ctrl.failed_rotors() != 0 {
            self.ctrl.set_failed_rotors(&self.model, off);
            for (i, w) in self.applied_cmd.0.iter_mut().enumerate() {
                if off & (1 << i) != 0 {
                    *w = 0.0;
                }
            }
        }
        if every == 1 || tick.is_multiple_of(every) {
            let attitude_target = match core.mode {
                FlightMode::Guided => core.nav.attitude_target,
                FlightMode::Manual | FlightMode::Stabilized => {
                    Some(self.stick_attitude(core, every as Real * dt_s))
                }
                _ => None,
            };
            self.held_cmd = if let (true, Some(t)) = (core.armed, attitude_target) {
                // Attitude control (SET_ATTITUDE_TARGET): lifts off once the
                // commanded thrust carries the weight.
                let weight = self.model.body.mass_kg * self.model.body.gravity_mps2;
                if core.landed && self.ctrl.thrust_of_fraction(t.thrust) <= weight {
                    self.ctrl.reset();
                    self.ctrl.throttle = 0.0;
                    self.ctrl.idle()
                } else {
                    self.ctrl
                        .update_attitude(&self.state.body, &t, every as Real * dt_s)
                }
            } else if core.armed && !core.landed && !self.ctrl.outer_due() {
                // Between runs of the position loops no target is needed.
                self.ctrl
                    .update_inner(&self.state.body, every as Real * dt_s)
            } else if core.armed {
                let mut target = self.target(core);
                if !core.position_valid {
                    // No position: vertical control only, level.
                    target.pos_ned_m[0] = None;
                    target.pos_ned_m[1] = None;
                    target.vel_ned_mps[0] = None;
                    target.vel_ned_mps[1] = None;
                    target.level_xy = true;
                }
                let pos = self.state.body.pos_ned_m;
                let believed_z = pos.z + core.nav_error_ned_m.z;
                let wants_up = target.pos_ned_m[2].is_some_and(|z| z < believed_z - 0.1)
                    || target.vel_ned_mps[2].is_some_and(|vz| vz < -0.1);
                let resting = core.config.land_detector_all_modes
                    && !core.landed
                    && !wants_up
                    && self.ground_down_m - pos.z < LAND_DETECT_HEIGHT_M
                    && self.state.body.vel_ned_mps().norm() < LAND_DETECT_SPEED_MPS;
                self.near_ground_s = if resting {
                    self.near_ground_s + every as Real * dt_s
                } else {
                    0.0
                };
                let touchdown = self.near_ground_s >= LAND_DETECT_S;
                // ArduCopter's GUIDED on the ground waits for a takeoff
                // (mode_guided.cpp: is_disarmed_or_landed → ground handling).
                let held_down = core.landed
                    && core.mode == FlightMode::Guided
                    && core.config.guided_takeoff_required;
                if ((core.landed || touchdown) && !wants_up) || held_down {
                    self.ctrl.reset();
                    self.ctrl.throttle = 0.0;
                    self.ctrl.idle()
                } else if core.nav_error_ned_m == Vector3::zeros() {
                    self.ctrl
                        .update(&self.state.body, &target, every as Real * dt_s)
                } else {
                    // The position loops fly on the estimate.
                    let mut believed = self.state.body;
                    believed.pos_ned_m += core.nav_error_ned_m;
                    self.ctrl.update(&believed, &target, every as Real * dt_s)
                }
            } else {
                self.ctrl.reset();
                RotorCommand::default()
            };
        }
        self.ground_down_m = self.ground_down(core);
    }

    /// True when this tick parks the vehicle (see `parked`): disarmed,
    /// resting on the ground where it was (not on a base's deck), still,
    /// its rotors stopped and commanded to stay stopped.
    fn parks(&self, core: &Core) -> bool {
        let b = &self.state.body;
        !core.armed
            && self.contact
            && self.on_deck.is_none()
            && core.base.is_none()
            && self.held_cmd == RotorCommand::default()
            && b.vel_frd_mps == Vector3::zeros()
            && b.rates_frd_radps == Vector3::zeros()
            && b.pos_ned_m.z == self.ground_down(core)
            && self
                .state
                .rotor_speed_radps
                .iter()
                .all(|w| w.abs() < PARKED_ROTOR_RADPS)
    }

    /// True when the vehicle is parked this tick: the world leaves its
    /// physics out (its state stays as it is).
    pub(crate) fn parked(&self) -> bool {
        self.parked
    }

    /// The physics of the step, alone (the world steps fleets in lanes:
    /// [`MultirotorBody::push_physics`]).
    pub(crate) fn step_physics(&mut self) {
        if self.parked {
            return;
        }
        self.contact = self.model.step_with_lag(
            &mut self.state,
            &self.applied_cmd,
            &self.env,
            &self.lag,
            self.ground_down_m,
        );
    }

    /// Puts the physics of the step into a lane of `lanes` when the airframe
    /// can be stepped in lanes; [`MultirotorBody::take_physics`] takes the
    /// result back.
    pub(crate) fn push_physics<const N: usize>(
        &self,
        lanes: &mut MultirotorLanes<N>,
    ) -> Option<usize> {
        let airframe = self.lane_airframe.as_ref()?;
        Some(lanes.push(airframe, &self.state, &self.applied_cmd, &self.env))
    }

    /// Takes the stepped state of lane `lane` back, then the ground contact.
    pub(crate) fn take_physics<const N: usize>(&mut self, lanes: &MultirotorLanes<N>, lane: usize) {
        lanes.store(lane, &mut self.state);
        self.contact = self
            .model
            .ground_contact(&mut self.state, &self.env, self.ground_down_m);
    }

    /// The last part of a step, after the physics: landed state, riding a
    /// base's deck, the end of a takeoff.
    pub(crate) fn step_finish(&mut self, core: &mut Core) {
        let (on_ground, ground) = (self.contact, self.ground_down_m);
        core.set_landed(on_ground);
        self.ride_base(core, on_ground, ground);
        if core.mode == FlightMode::Takeoff {
            let target = core.nav.takeoff_target_ned_m;
            let believed_z = self.state.body.pos_ned_m.z + core.nav_error_ned_m.z;
            if (believed_z - target.z).abs() < 0.3 {
                core.finish_takeoff(target);
            }
        }
    }
}

impl MultirotorBody {
    /// While resting on a base's deck, moves with it: position and heading
    /// follow the base, velocity is the base's.
    fn ride_base(&mut self, core: &Core, on_ground: bool, ground: Real) {
        let Some(b) = core
            .base
            .filter(|b| on_ground && (ground - b.deck_ned_m.z).abs() < 1e-9)
        else {
            self.on_deck = None;
            return;
        };
        let (offset, dyaw) = *self.on_deck.get_or_insert_with(|| {
            let p = self.state.body.pos_ned_m;
            let yaw = self.state.body.attitude().euler_angles().2;
            (rot_z(p - b.deck_ned_m, -b.yaw_rad), yaw - b.yaw_rad)
        });
        let p = b.deck_ned_m + rot_z(offset, b.yaw_rad);
        self.state.body.pos_ned_m = Vector3::new(p.x, p.y, b.deck_ned_m.z);
        self.state
            .body
            .set_attitude(UnitQuaternion::from_euler_angles(
                0.0,
                0.0,
                b.yaw_rad + dyaw,
            ));
        self.state.body.set_vel_ned(b.vel_ned_mps);
    }
}

fn land_at(p: Vector3, yaw: Real, speed: Real) -> McTarget {
    McTarget {
        pos_ned_m: [Some(p.x), Some(p.y), None],
        vel_ned_mps: [None, None, Some(speed)],
        yaw_rad: Some(yaw),
        speed_down_max_mps: Some(speed),
        ..McTarget::default()
    }
}

/// The multirotor's policy.
pub const POLICY: KindPolicy = KindPolicy {
    kind: VehicleKind::Multirotor,
    name: "multirotor",
    view_name: "multirotor",
    aircraft: true,
    hovers: true,
    acceptance_horizontal_m: 1.0,
    acceptance_vertical_m: 0.8,
    // rotor tips of a 450-550 mm frame.
    collision_radius_m: 0.5,
};

impl VehicleBody for MultirotorBody {
    fn fault_targets(&self) -> crate::vehicle::faults::FaultTargets {
        crate::vehicle::faults::FaultTargets {
            kind: VehicleKind::Multirotor,
            motors: self.model.rotor_count() as u32,
            servos: 0,
            airspeed: false,
        }
    }

    fn kind(&self) -> VehicleKind {
        VehicleKind::Multirotor
    }

    /// At rest, or spinning at hover when `flying`.
    fn place(&mut self, pos_ned_m: Vector3, yaw_rad: Real, flying: bool) {
        self.state = MultirotorState::default();
        self.state.body.pos_ned_m = pos_ned_m;
        self.state
            .body
            .set_attitude(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad));
        self.ctrl.reset();
        let w = if flying {
            self.model.hover_speed_radps()
        } else {
            0.0
        };
        let mut speeds = [0.0; MAX_ROTORS];
        speeds[..self.model.rotor_count()]
            .iter_mut()
            .for_each(|s| *s = w);
        self.state.rotor_speed_radps = speeds;
        self.held_cmd = RotorCommand(speeds);
        self.on_deck = None;
        self.near_ground_s = 0.0;
    }

    /// The autopilot and the ground under the vehicle; the physics is
    /// stepped apart (in lanes where the airframe allows).
    fn step(&mut self, core: &mut Core, dt_s: Real, tick: u64) {
        self.step_control(core, dt_s, tick);
    }

    fn steps_physics_apart(&self) -> bool {
        true
    }

    fn parked(&self) -> bool {
        self.parked
    }

    fn step_physics(&mut self) {
        Self::step_physics(self);
    }

    fn step_finish(&mut self, core: &mut Core) {
        Self::step_finish(self, core);
    }

    rigid_body_kinematics!(state.body);

    fn raw_state(&self) -> RawState {
        rigid_raw_state(&self.state.body)
    }

    /// Total thrust over the maximum.
    fn throttle(&self) -> Real {
        let max = self.model.rotor_count() as Real
            * self.model.thrust_coeff
            * self.model.speed_max_radps.powi(2);
        self.model.total_thrust_n(&self.state.rotor_speed_radps) / max
    }

    fn wind_ned_mps(&self) -> Vector3 {
        self.env.wind_ned_mps
    }

    fn set_air(&mut self, wind_ned_mps: Vector3, air: &AirState) {
        self.env.wind_ned_mps = wind_ned_mps;
        self.env.density_ratio = air.density_ratio();
    }

    fn actuators(&self) -> [Option<Real>; crate::vehicle::body::ACTUATORS] {
        let mut a = [None; crate::vehicle::body::ACTUATORS];
        let max = self.model.speed_max_radps;
        for (slot, w) in a
            .iter_mut()
            .zip(&self.state.rotor_speed_radps[..self.model.rotor_count()])
        {
            *slot = Some(if max > 0.0 { w / max } else { 0.0 });
        }
        a
    }

    /// Rotor torque times speed, summed.
    fn power_w(&self) -> Real {
        if self.parked {
            // The rotors are stopped (set to 0 when it parked): the sum
            // below gives +0 too.
            return 0.0;
        }
        // The sum as `Iterator::sum` of the rotors' terms takes it (from
        // −0, which the first term replaces exactly), over the fixed rotor
        // slots.
        let (kq, n) = (self.model.torque_coeff, self.model.rotor_count());
        let mut p = -0.0;
        for (i, w) in self.state.rotor_speed_radps.iter().enumerate() {
            if i < n {
                p += kq * w * w * w;
            }
        }
        p
    }

    fn rotor_count(&self) -> usize {
        self.model.rotor_count()
    }

    /// The curated names of `docs/parameters.md`.
    fn params(&self) -> Vec<ParamValue> {
        crate::params::table::MULTIROTOR
            .iter()
            .map(|s| (s.name.to_string(), s.int, (s.get)(&self.params)))
            .collect()
    }

    fn set_param(&mut self, name: &str, value: Real, _config: &AgentConfig) -> bool {
        let Some(spec) = crate::params::table::MULTIROTOR
            .iter()
            .find(|s| s.name == name)
        else {
            return false;
        };
        let mut p = (*self.params).clone();
        (spec.set)(&mut p, value);
        self.set_params(p).is_ok()
    }

    body_any!();
}
