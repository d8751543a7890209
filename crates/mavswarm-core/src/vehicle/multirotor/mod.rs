//! The multirotor body of an agent: model, autopilot and the mode logic that
//! turns the flight mode into an autopilot target.

use crate::control::guidance::orbit_point;
use crate::control::multirotor::{InnerJob, McTarget, MultirotorController};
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

mod targets;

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
    /// The controller period of an inner-loop tick (attitude and rate
    /// loops, mixer) due this step and not yet run: it runs before the
    /// physics, in the world's lanes with other vehicles'
    /// ([`MultirotorBody::take_inner`]) or alone
    /// ([`MultirotorBody::step_physics`]), into `held_cmd`.
    inner_due: Option<Real>,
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
            inner_due: None,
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
            self.ticks_per_ctrl =
                crate::vehicle::every::ticks_per_run(self.ctrl.gains.rate_hz, dt_s);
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
            let period_s = every as Real * dt_s;
            match self.control_tick(core, period_s) {
                Some(cmd) => self.held_cmd = cmd,
                None => self.inner_due = Some(period_s),
            }
        }
        self.ground_down_m = self.ground_down(core);
    }

    /// One tick of the autopilot over `period_s`: the rotor command it
    /// holds until the next, or `None` when only the inner loops are left
    /// to run (see `inner_due`). An attitude target (guided's
    /// SET_ATTITUDE_TARGET, the sticks in manual and stabilized) when one
    /// applies, else the position loops towards the mode's target; idle or
    /// stopped on the ground and disarmed.
    #[inline(always)]
    fn control_tick(&mut self, core: &mut Core, period_s: Real) -> Option<RotorCommand> {
        let attitude_target = match core.mode {
            FlightMode::Guided => core.nav.attitude_target,
            FlightMode::Manual | FlightMode::Stabilized => {
                Some(self.stick_attitude(core, period_s))
            }
            _ => None,
        };
        if let (true, Some(t)) = (core.armed, attitude_target) {
            // Attitude control (SET_ATTITUDE_TARGET): lifts off once the
            // commanded thrust carries the weight.
            let weight = self.model.body.mass_kg * self.model.body.gravity_mps2;
            Some(
                if core.landed && self.ctrl.thrust_of_fraction(t.thrust) <= weight {
                    self.ctrl.reset();
                    self.ctrl.throttle = 0.0;
                    self.ctrl.idle()
                } else {
                    self.ctrl.update_attitude(&self.state.body, &t, period_s)
                },
            )
        } else if core.armed && !core.landed && !self.ctrl.outer_due() {
            // Between runs of the position loops no target is needed.
            None
        } else if core.armed {
            self.position_control(core, period_s)
        } else {
            self.ctrl.reset();
            Some(RotorCommand::default())
        }
    }

    /// The position loops towards the mode's target (vertical only and
    /// level without a position), with the land detector: idle once on
    /// the ground and not asked up; `None` when the inner loops are left
    /// to run.
    fn position_control(&mut self, core: &mut Core, period_s: Real) -> Option<RotorCommand> {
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
            self.near_ground_s + period_s
        } else {
            0.0
        };
        let touchdown = self.near_ground_s >= LAND_DETECT_S;
        // ArduCopter's GUIDED on the ground waits for a takeoff
        // (mode_guided.cpp: is_disarmed_or_landed → ground handling).
        let held_down =
            core.landed && core.mode == FlightMode::Guided && core.config.guided_takeoff_required;
        if ((core.landed || touchdown) && !wants_up) || held_down {
            self.ctrl.reset();
            self.ctrl.throttle = 0.0;
            return Some(self.ctrl.idle());
        } else if core.nav_error_ned_m == Vector3::zeros() {
            self.ctrl.update_outer(&self.state.body, &target, period_s);
        } else {
            // The position loops fly on the estimate (the inner loops read
            // only the attitude and rates, which it shares).
            let mut believed = self.state.body;
            believed.pos_ned_m += core.nav_error_ned_m;
            self.ctrl.update_outer(&believed, &target, period_s);
        }
        None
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
        if let Some(period_s) = self.inner_due.take() {
            self.held_cmd = self.ctrl.update_inner(&self.state.body, period_s);
        }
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

    /// The inner-loop tick due this step (see `inner_due`) as a job for the
    /// world's lanes, or `None` when none is due or it cannot run in lanes
    /// (then it runs here, on the scalar path), with its lane class
    /// (`MultirotorController::inner_lane_class`). Call before the physics.
    pub(crate) fn take_inner(&mut self) -> Option<(bool, InnerJob<'_>)> {
        let period_s = self.inner_due.take()?;
        let Some(small) = self.ctrl.inner_lane_class() else {
            self.held_cmd = self.ctrl.update_inner(&self.state.body, period_s);
            return None;
        };
        let job = InnerJob {
            ctrl: &mut self.ctrl,
            state: &self.state.body,
            dt_s: period_s,
            cmd: &mut self.held_cmd,
        };
        Some((small, job))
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

    fn lane_body(&mut self) -> crate::vehicle::body::LaneBody<'_> {
        crate::vehicle::body::LaneBody::Multirotor(self)
    }

    body_any!();
}
