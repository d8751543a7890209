//! The fixed-wing body of an agent: model, autopilot and the mode logic that
//! turns the flight mode into autopilot targets.
//!
//! Per neutral mode: Hold / PosHold / Reposition orbit `nav.hold_pos_ned_m`
//! at its altitude; AltHold flies straight on the held heading; Guided
//! orbits a position setpoint, follows a velocity setpoint's course, or an
//! attitude target's roll, pitch and thrust; Takeoff rolls (or launches) on
//! the spawn heading, climbs out to the takeoff altitude, then holds;
//! Land approaches home on the runway heading, flares, touches down and
//! rolls out (the agent disarms); RTL flies home and orbits at the RTL
//! altitude (PX4 behaviour).

use crate::control::fixed_wing::{FixedWingController, FwTarget, Lateral, Longitudinal, Speed};
use crate::control::guidance::{LineFollower, OrbitFollower};
use crate::env::atmosphere::AirState;
use crate::math::{Real, UnitQuaternion, Vector3, wrap_pi};
use crate::model::fixed_wing::{
    Consts, FixedWingEnv, FixedWingInput, FixedWingLanes, FixedWingModel, FixedWingState,
    GroundContact, Prepared, Surfaces, Trim, lanes_key,
};
use crate::params::fixed_wing::{FixedWingParams, FwFlight, LaunchMethod};
use crate::vehicle::agent::{AgentConfig, Core};
use crate::vehicle::body::{
    KindPolicy, ParamValue, RawState, VehicleBody, body_any, generated_params,
    rigid_body_kinematics, rigid_raw_state, with_generated_param,
};
use crate::vehicle::{FlightMode, Severity, VehicleKind};

mod modes;

/// Phases of takeoff and landing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FwPhase {
    /// No takeoff or landing in progress.
    None,
    /// Rolling on the runway (or just launched) towards rotation.
    TakeoffRoll,
    /// Climbing out on the runway heading.
    ClimbOut,
    /// Orbiting to join the final approach.
    Join,
    /// On the glide slope.
    Final,
    /// Flaring.
    Flare,
    /// On the wheels after touchdown.
    Rollout,
}

/// The bank a plane without a position circles at, rad (PX4 FW_GPSF_R,
/// 15°).
pub const FW_GPSF_ROLL_RAD: Real = 15.0 * std::f64::consts::PI / 180.0;

/// A fixed-wing aircraft's model, state and autopilot.
#[derive(Debug, Clone)]
pub struct FixedWingBody {
    /// The airframe ([`FixedWingBody::model`]): changed only through
    /// [`VehicleBody::set_air`] and [`FixedWingBody::set_params`], which
    /// keep `consts` its constants.
    model: FixedWingModel,
    /// The integrated state.
    pub state: FixedWingState,
    /// The autopilot.
    pub ctrl: FixedWingController,
    /// Takeoff and landing settings.
    pub flight: FwFlight,
    /// Trim at the cruise airspeed.
    pub trim: Trim,
    /// The command computed at the last controller tick, applied from the
    /// next physics tick on (zero-order hold with one tick of delay).
    pub held_cmd: Surfaces,
    /// The environment the model sees.
    pub env: FixedWingEnv,
    /// Takeoff / landing phase.
    pub phase: FwPhase,
    /// True after a crash: the vehicle has stopped.
    pub crashed: bool,
    /// Runway heading, rad (the spawn heading).
    pub runway_yaw_rad: Real,
    /// Where the takeoff started, NED m.
    runway_start_ned_m: Vector3,
    on_wheels: bool,
    last_mode: FlightMode,
    /// The params in force (changed at run time through parameters).
    pub params: FixedWingParams,
    /// The positions of stuck surfaces (aileron, elevator, rudder), rad.
    stuck: [Option<Real>; 3],
    /// The physics ticks per controller tick.
    control_every: crate::vehicle::every::TicksPerRun,
    /// Parked this tick: disarmed at rest on its wheels with the surfaces
    /// and the throttle at zero, so neither the autopilot nor the physics
    /// run (the brakes hold it, wind or not): a parked plane costs only
    /// its telemetry.
    parked: bool,
    /// [`FixedWingModel::consts`] of `model`, worked out again whenever the
    /// model changes (its density or its params).
    consts: Consts,
    /// Names `model` and `consts` for the world's lanes, which keep a
    /// plane's constant rows while its key is the same: a new one from
    /// `lanes_key` whenever they change. (A clone shares it, and the same
    /// model, until one of them changes.)
    lanes_key: u64,
    /// This tick's physics, between `step` and `step_finish`.
    pending: Option<Pending>,
    /// Its result, once stepped (`step_physics` or the world's lanes).
    stepped: Option<FixedWingState>,
}

/// A tick's physics as `step` leaves it to its caller (with the body's
/// `consts`, which do not change between `step` and `step_finish`).
#[derive(Debug, Clone, Copy)]
struct Pending {
    input: FixedWingInput,
    prepared: Prepared,
    dt_s: Real,
    ground_down_m: Real,
}

/// Surface deflections (rad) and throttle below this count as neutral for
/// parking: a surface easing back to neutral after disarming (a first-order
/// lag) gets there about 2 s later; it is then set to 0.
const PARKED_SURFACE: Real = 1e-9;

impl FixedWingBody {
    pub(crate) fn new(p: &FixedWingParams, cfg: &AgentConfig) -> Self {
        let model = p.model();
        let ctrl = FixedWingController::new(&model, p.control);
        let trim = model
            .trim(p.control.airspeed_cruise_mps)
            .expect("params validation checks that the cruise airspeed trims");
        Self {
            params: p.clone(),
            consts: model.consts(),
            lanes_key: lanes_key(),
            model,
            state: FixedWingState::default(),
            ctrl,
            flight: p.flight.clone(),
            trim,
            held_cmd: Surfaces::default(),
            stuck: [None; 3],
            control_every: Default::default(),
            env: FixedWingEnv::default(),
            phase: FwPhase::None,
            crashed: false,
            runway_yaw_rad: cfg.spawn_yaw_rad,
            runway_start_ned_m: cfg.spawn_ned_m,
            on_wheels: true,
            last_mode: FlightMode::Hold,
            parked: false,
            pending: None,
            stepped: None,
        }
    }

    /// The airframe's model (its density follows the air the vehicle is in).
    pub fn model(&self) -> &FixedWingModel {
        &self.model
    }

    /// Throttle, 0..1.
    pub fn throttle(&self) -> Real {
        self.state.surfaces.throttle
    }

    /// True airspeed, m/s.
    pub fn airspeed_mps(&self) -> Real {
        FixedWingModel::air_frd_mps(&self.state.body, &self.env.wind_ned_mps).norm()
    }

    /// On the ground and not taking off: surfaces neutral, throttle idle
    /// (the wheels brake).
    fn idle(&self) -> Surfaces {
        Surfaces::default()
    }

    /// The takeoff roll: full throttle, wings level, nose wheel on the
    /// runway heading.
    fn roll_cmd(&self) -> Surfaces {
        let (_, _, yaw) = self.state.body.attitude().euler_angles();
        let err = wrap_pi(self.runway_yaw_rad - yaw);
        self.model.clamp_surfaces(&Surfaces {
            elevator_rad: 0.0,
            aileron_rad: 0.0,
            // Positive rudder steers left, so a heading error to the right
            // needs negative rudder.
            rudder_rad: -2.0 * err,
            throttle: 1.0,
        })
    }

    fn step_autopilot_and_physics(&mut self, core: &mut Core, dt_s: Real, tick: u64) {
        if self.crashed {
            core.set_landed(true);
            return;
        }
        if core.mode != self.last_mode {
            // A new mode restarts takeoff/landing sequencing.
            self.phase = FwPhase::None;
            self.last_mode = core.mode;
        }
        self.parked = self.parks(core);
        if self.parked {
            // What a step of a disarmed plane at rest does, without the
            // physics that would leave it where it is: the autopilot idles
            // (its command is idle already: `parks` asks for it).
            self.ctrl.reset();
            self.state.surfaces = Surfaces::default();
            core.set_landed(true);
            return;
        }
        let every = self.control_every.get(self.ctrl.gains.rate_hz, dt_s);
        let ctrl_dt = every as Real * dt_s;
        let mut apply = self.held_cmd;
        let k = self.consts;
        if tick.is_multiple_of(every) {
            self.held_cmd = self.compute(core, &k, ctrl_dt);
        }
        let f = &core.faults;
        if !f.actuators_clear() {
            use crate::vehicle::faults::servo_output;
            apply.aileron_rad = servo_output(f.servo(0), apply.aileron_rad, &mut self.stuck[0]);
            apply.elevator_rad = servo_output(f.servo(1), apply.elevator_rad, &mut self.stuck[1]);
            apply.rudder_rad = servo_output(f.servo(2), apply.rudder_rad, &mut self.stuck[2]);
            if f.motor_off(0) {
                apply.throttle = 0.0;
            }
        }
        let input = FixedWingInput {
            cmd: apply,
            env: self.env,
        };
        // The physics is the caller's (`step_physics`, or the world's
        // lanes), then `step_finish`.
        self.pending = Some(Pending {
            prepared: self.model.prepare(&input),
            input,
            dt_s,
            ground_down_m: core.ground_down_m(),
        });
    }

    /// The physics of this tick's step, on the scalar path.
    pub(crate) fn step_physics(&mut self) {
        if let Some(p) = &self.pending {
            let next = self
                .model
                .integrate(&self.consts, &self.state, &p.prepared, p.dt_s);
            self.stepped = Some(next);
        }
    }

    /// Loads this tick's physics into the next lane of `lanes` (see
    /// [`FixedWingLanes::push`]): its lane, or None when there is none to
    /// step or the block is full.
    pub(crate) fn push_physics<const N: usize>(
        &self,
        lanes: &mut FixedWingLanes<N>,
    ) -> Option<usize> {
        let p = self.pending.as_ref()?;
        lanes.push(
            self.lanes_key,
            &self.model,
            &self.consts,
            &self.state,
            &p.prepared,
            p.dt_s,
        )
    }

    /// True when this tick has physics to step (see `push_physics`).
    pub(crate) fn has_physics(&self) -> bool {
        self.pending.is_some()
    }

    /// Takes the stepped state of lane `lane` of `lanes`.
    pub(crate) fn take_physics<const N: usize>(&mut self, lanes: &FixedWingLanes<N>, lane: usize) {
        self.stepped = Some(lanes.state(lane));
    }

    /// The end of this tick's step, after its physics: the surfaces within
    /// their limits, the ground's contact (a crash, the wheels), landed,
    /// the end of a takeoff.
    fn finish(&mut self, core: &mut Core) {
        let Some(p) = self.pending.take() else {
            return;
        };
        if self.stepped.is_none() {
            let next = self
                .model
                .integrate(&self.consts, &self.state, &p.prepared, p.dt_s);
            self.stepped = Some(next);
        }
        // Read in place: the state is copied once, into `state`.
        let next = self.stepped.as_ref().expect("stepped just above");
        let contact =
            self.model
                .finish_step(&mut self.state, next, &p.input, p.dt_s, p.ground_down_m);
        self.stepped = None;
        match contact {
            GroundContact::Crashed => {
                self.crashed = true;
                self.held_cmd = Surfaces::default();
                self.state.surfaces = Surfaces::default();
                core.text(Severity::Critical, "Crashed: hard or unlevel touchdown");
                core.events.push(crate::vehicle::Event::Crashed {
                    reason: "hard or unlevel touchdown".into(),
                });
                core.set_armed(false);
                core.set_landed(true);
                return;
            }
            GroundContact::OnWheels => self.on_wheels = true,
            GroundContact::Airborne => self.on_wheels = false,
        }
        // Landed: on the wheels and not carrying the weight on the wings
        // (slow), so a takeoff roll at speed counts as still on the ground.
        core.set_landed(self.on_wheels);
        self.check_takeoff_done(core);
    }

    /// True when this tick parks the vehicle (see `parked`): disarmed, on
    /// its wheels on the ground where it was, still, with no stuck surface
    /// or stopped motor to apply, the autopilot idle and every surface and
    /// the throttle back at neutral.
    fn parks(&self, core: &Core) -> bool {
        let b = &self.state.body;
        let s = &self.state.surfaces;
        !core.armed
            && self.on_wheels
            && core.faults.actuators_clear()
            && self.held_cmd == Surfaces::default()
            && b.vel_frd_mps == Vector3::zeros()
            && b.rates_frd_radps == Vector3::zeros()
            && b.pos_ned_m.z == core.ground_down_m()
            && [s.elevator_rad, s.aileron_rad, s.rudder_rad, s.throttle]
                .iter()
                .all(|x| x.abs() < PARKED_SURFACE)
    }

    fn compute(&mut self, core: &mut Core, k: &Consts, dt_s: Real) -> Surfaces {
        if !core.armed {
            self.ctrl.reset();
            return self.idle();
        }
        if Self::taking_off(core) {
            self.sequence_takeoff(core);
            if self.phase == FwPhase::TakeoffRoll {
                self.ctrl.reset();
                return self.roll_cmd();
            }
        } else if self.on_wheels && core.mode != FlightMode::Land {
            // On the ground outside a takeoff: stay put.
            self.ctrl.reset();
            return self.idle();
        }
        // Guidance and control fly on the estimate: the position the
        // autopilot believes (truth plus its error), restored after.
        let truth = self.state.body.pos_ned_m;
        self.state.body.pos_ned_m = truth + core.nav_error_ned_m;
        let target = self.target(core);
        let out = target.map(|t| {
            self.ctrl.update_with(
                &self.model,
                k,
                &self.state,
                &self.env.wind_ned_mps,
                &t,
                dt_s,
            )
        });
        self.state.body.pos_ned_m = truth;
        match out {
            Some(c) => c,
            None => {
                self.ctrl.reset();
                if self.phase == FwPhase::Rollout {
                    let mut c = self.roll_cmd();
                    c.throttle = 0.0;
                    c
                } else {
                    self.roll_cmd()
                }
            }
        }
    }

    /// In Takeoff mode, or flying a mission's NAV_TAKEOFF item (which
    /// starts from the runway like the Takeoff mode).
    /// Where the takeoff started (the runway's start), NED m.
    pub fn runway_start_ned_m(&self) -> Vector3 {
        self.runway_start_ned_m
    }
}

impl FixedWingBody {
    /// Replaces the params, keeping the flight (state, phase, runway): the
    /// model, trim and autopilot are rebuilt from the new set (the
    /// autopilot's integrators restart).
    ///
    /// # Errors
    /// The validation error when the new set is invalid (nothing changes).
    pub fn set_params(
        &mut self,
        p: FixedWingParams,
        cfg: &AgentConfig,
    ) -> Result<(), crate::params::check::ParamError> {
        p.validate("")?;
        let fresh = Self::new(&p, cfg);
        self.model = fresh.model;
        self.consts = fresh.consts;
        self.lanes_key = fresh.lanes_key;
        self.ctrl = fresh.ctrl;
        self.flight = fresh.flight;
        self.trim = fresh.trim;
        self.params = fresh.params;
        Ok(())
    }
}

/// The fixed wing's policy.
pub const POLICY: KindPolicy = KindPolicy {
    kind: VehicleKind::FixedWing,
    name: "fixed_wing",
    view_name: "plane",
    aircraft: true,
    // It circles its hold point instead of stopping on it.
    hovers: false,
    // A plane orbits its hold point at the loiter radius (100 m for the
    // Aerosonde): a waypoint is reached on the orbit.
    acceptance_horizontal_m: 120.0,
    acceptance_vertical_m: 10.0,
    // half the Aerosonde's 2.9 m span.
    collision_radius_m: 1.5,
};

impl VehicleBody for FixedWingBody {
    /// One propeller; aileron, elevator and rudder; an airspeed sensor.
    fn fault_targets(&self) -> crate::vehicle::faults::FaultTargets {
        crate::vehicle::faults::FaultTargets {
            kind: VehicleKind::FixedWing,
            motors: 1,
            servos: 3,
            airspeed: true,
        }
    }

    fn kind(&self) -> VehicleKind {
        VehicleKind::FixedWing
    }

    /// At rest on the ground, or at the cruise trim when `flying`.
    fn place(&mut self, pos_ned_m: Vector3, yaw_rad: Real, flying: bool) {
        self.ctrl.reset();
        self.phase = FwPhase::None;
        self.crashed = false;
        self.runway_yaw_rad = yaw_rad;
        if flying {
            self.state = self.trim.state(pos_ned_m, yaw_rad);
            self.held_cmd = self.trim.surfaces;
            self.on_wheels = false;
        } else {
            let mut s = FixedWingState::default();
            s.body.pos_ned_m = pos_ned_m;
            s.body
                .set_attitude(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad));
            self.state = s;
            self.held_cmd = Surfaces::default();
            self.on_wheels = true;
        }
    }

    fn step(&mut self, core: &mut Core, dt_s: Real, tick: u64) {
        self.step_autopilot_and_physics(core, dt_s, tick);
    }

    fn parked(&self) -> bool {
        self.parked
    }

    fn steps_physics_apart(&self) -> bool {
        true
    }

    fn step_physics(&mut self) {
        Self::step_physics(self);
    }

    fn step_finish(&mut self, core: &mut Core) {
        self.finish(core);
    }

    rigid_body_kinematics!(state.body);

    fn raw_state(&self) -> RawState {
        rigid_raw_state(&self.state.body)
    }

    fn throttle(&self) -> Real {
        Self::throttle(self)
    }

    fn airspeed_mps(&self) -> Real {
        Self::airspeed_mps(self)
    }

    fn wind_ned_mps(&self) -> Vector3 {
        self.env.wind_ned_mps
    }

    fn set_air(&mut self, wind_ned_mps: Vector3, air: &AirState) {
        self.env.wind_ned_mps = wind_ned_mps;
        // The params give the density at sea level (the references' ρ);
        // the atmosphere scales it with altitude and temperature.
        self.model.air_density_kg_m3 = self.params.geometry.air_density_kg_m3 * air.density_ratio();
        self.consts = self.model.consts();
        self.lanes_key = lanes_key();
    }

    fn actuators(&self) -> [Option<Real>; crate::vehicle::body::ACTUATORS] {
        let s = &self.state.surfaces;
        let [e, a, r, _] = self.model.actuators;
        let norm = |x: Real, lim: crate::model::fixed_wing::Actuator| {
            let m = lim.min.abs().max(lim.max.abs());
            if m > 0.0 { x / m } else { 0.0 }
        };
        let mut out = [None; crate::vehicle::body::ACTUATORS];
        out[0] = Some(norm(s.aileron_rad, a));
        out[1] = Some(norm(s.elevator_rad, e));
        out[2] = Some(norm(s.rudder_rad, r));
        out[3] = Some(s.throttle);
        out
    }

    /// Shaft power: propeller torque times its speed.
    fn power_w(&self) -> Real {
        if self.parked {
            // The motor is stopped (what the propeller gives at rest with
            // the throttle at 0).
            return 0.0;
        }
        let (omega, _, torque) =
            self.model
                .propeller_with(&self.consts, self.airspeed_mps(), self.throttle());
        (omega * torque).abs()
    }

    fn params(&self) -> Vec<ParamValue> {
        generated_params(&self.params)
    }

    fn set_param(&mut self, name: &str, value: Real, config: &AgentConfig) -> bool {
        with_generated_param(&self.params, name, value)
            .is_some_and(|p| self.set_params(p, config).is_ok())
    }

    fn lane_body(&mut self) -> crate::vehicle::body::LaneBody<'_> {
        crate::vehicle::body::LaneBody::FixedWing(self)
    }

    body_any!();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::atmosphere::Atmosphere;

    /// The kept constants are the model's after each way the model
    /// changes: the air at another altitude, and a parameter.
    #[test]
    fn the_kept_constants_follow_the_model() {
        let p: FixedWingParams = toml::from_str(include_str!("../../../../../params/plane.toml"))
            .expect("the shipped plane");
        let cfg = AgentConfig::default();
        let mut b = FixedWingBody::new(&p, &cfg);
        assert_eq!(b.consts, b.model.consts());
        for alt_m in [0.0, 350.0, 2500.0, 9000.0] {
            let before = b.consts;
            b.set_air(
                Vector3::new(3.0, -1.0, 0.0),
                &Atmosphere::default().at_geometric(alt_m),
            );
            assert_eq!(b.consts, b.model.consts(), "at {alt_m} m");
            assert!(
                alt_m == 0.0 || b.consts != before,
                "the density moved at {alt_m} m"
            );
        }
        for (name, value) in [("GEO_SPAN", 3.2), ("PRO_C_Q0", 0.006), ("AER_OSWALD", 0.8)] {
            let before = b.consts;
            assert!(b.set_param(name, value, &cfg), "{name}");
            assert_eq!(b.consts, b.model.consts(), "after {name}");
            assert_ne!(b.consts, before, "{name} changes the constants");
        }
    }
}
