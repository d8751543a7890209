//! The rover body of an agent (its mode logic, shared with the boat, is
//! [`crate::vehicle::ground_modes`]).

use crate::control::ground::{Demand, GroundGains, Guidance, PlanarMeas, Route};
use crate::control::pid::{Pid, PidGains};
use crate::math::{Real, UnitQuaternion, Vector3};
use crate::model::ground::{
    GroundSurface, RoverCommand, RoverInput, RoverModel, RoverState, Steering,
};
use crate::model::integrator::FixedPoint;
use crate::params::RoverParams;
use crate::vehicle::VehicleKind;
use crate::vehicle::agent::{AgentConfig, Core};
use crate::vehicle::body::{
    KindPolicy, ParamValue, RawState, VehicleBody, body_any, generated_params, with_generated_param,
};
use crate::vehicle::ground_modes::{LegMemory, mode_target};

/// A rover's model, state and autopilot.
#[derive(Debug, Clone)]
pub struct RoverBody {
    /// The chassis.
    pub model: RoverModel,
    /// The integrated state.
    pub state: RoverState,
    /// Waypoint guidance.
    pub guidance: Guidance,
    /// The gains.
    pub gains: GroundGains,
    speed_pid: Pid,
    yaw_pid: Pid,
    /// The command computed at the last controller tick, applied from the
    /// next physics tick on.
    pub held_cmd: RoverCommand,
    /// The ground under the rover.
    pub ground: GroundSurface,
    /// The wind at the rover, NED m/s (set by the world).
    pub wind_ned_mps: Vector3,
    /// A waypoint route flown in Mission mode (None: Mission is refused).
    pub route: Option<Route>,
    /// The latest guidance demand (for logs and tests).
    pub demand: Demand,
    leg: LegMemory,
    /// The params in force (changed at run time through parameters).
    pub params: RoverParams,
    /// The steering command a stuck steering servo holds.
    stuck: Option<Real>,
    /// The last step's fixed point (a braked rover at rest): the model is
    /// not stepped while it holds.
    still: FixedPoint<RoverState, RoverInput>,
    /// The ticks between two autopilot updates.
    control_every: crate::vehicle::every::TicksPerRun,
}

impl RoverBody {
    pub(crate) fn new(p: &RoverParams) -> Self {
        let model = p.model();
        let g = p.control;
        let turns = model.steering == Steering::Skid;
        let cap = match model.steering {
            Steering::Skid => model.yaw_rate_max_radps,
            Steering::Ackermann => g.cruise_speed_mps / model.min_turn_radius_m().max(1e-3),
        };
        Self {
            params: p.clone(),
            guidance: Guidance::new(g, cap, model.min_turn_radius_m(), turns),
            gains: g,
            speed_pid: Pid::new(PidGains {
                kp: g.speed_p,
                ki: g.speed_i,
                kd: 0.0,
                i_limit: 0.3 * model.accel_max_mps2,
                // The drive's limit: the integrator stops while saturated.
                out_limit: (model.accel_max_mps2 + model.rolling_coeff * model.gravity_mps2)
                    .max(model.brake_max_mps2),
            }),
            yaw_pid: Pid::new(PidGains {
                kp: g.yaw_rate_p,
                ki: g.yaw_rate_i,
                kd: 0.0,
                i_limit: 0.3,
                out_limit: 1.0,
            }),
            model,
            state: RoverState::default(),
            held_cmd: RoverCommand::default(),
            stuck: None,
            still: FixedPoint::default(),
            control_every: Default::default(),
            ground: GroundSurface::default(),
            wind_ned_mps: Vector3::zeros(),
            route: None,
            demand: Demand::default(),
            leg: LegMemory::default(),
        }
    }

    /// Puts the rover at `pos_ned_m` (on the ground) with heading `yaw_rad`, at rest.
    fn place_on_ground(&mut self, pos_ned_m: Vector3, yaw_rad: Real) {
        self.state = RoverState {
            pos_ned_m,
            yaw_rad,
            ..RoverState::default()
        };
        self.ground.down_m = 0.0;
        self.model.follow_surface(&mut self.state, &self.ground);
        self.held_cmd = RoverCommand::default();
        self.speed_pid.reset();
        self.yaw_pid.reset();
        self.guidance.reset();
    }

    /// The measurement the guidance sees.
    pub fn meas(&self) -> PlanarMeas {
        PlanarMeas {
            pos_ned_m: self.state.pos_ned_m,
            vel_ned_mps: self.state.vel_ned_mps(),
            yaw_rad: self.state.yaw_rad,
        }
    }

    /// The inner loops: speed → throttle, yaw rate → steering.
    pub fn inner(&mut self, d: &Demand, dt_s: Real) -> RoverCommand {
        let m = &self.model;
        let g = m.gravity_mps2;
        let u = self.state.speed_mps;
        let full = m.accel_max_mps2 + m.rolling_coeff * g;
        let ff =
            m.rolling_coeff * g * d.speed_mps.signum() * (d.speed_mps.abs() > 0.01) as u8 as Real
                + m.drag_coeff_per_m() * d.speed_mps * d.speed_mps.abs();
        let accel = self.speed_pid.update(d.speed_mps, u, ff, dt_s);
        let throttle = if d.speed_mps.abs() < 0.01 && u.abs() < 0.05 {
            self.speed_pid.reset();
            0.0
        } else if accel * u < 0.0 {
            accel / m.brake_max_mps2
        } else {
            accel / full
        }
        .clamp(-1.0, 1.0);
        let r_meas = m.yaw_rate_radps(self.state.steer, u);
        let steer_ff = match m.steering {
            Steering::Skid => d.yaw_rate_radps / m.yaw_rate_max_radps,
            Steering::Ackermann => {
                let v = u
                    .abs()
                    .max(0.3)
                    .copysign(if u.abs() < 0.3 { 1.0 } else { u });
                (d.yaw_rate_radps * m.wheelbase_m / v).atan() / m.steer_max_rad
            }
        };
        let steering = self
            .yaw_pid
            .update(d.yaw_rate_radps, r_meas, steer_ff, dt_s);
        RoverCommand {
            throttle,
            steering: steering.clamp(-1.0, 1.0),
        }
    }

    fn step_autopilot_and_physics(&mut self, core: &mut Core, dt_s: Real, tick: u64) {
        let every = self.control_every.get(self.gains.rate_hz, dt_s);
        let apply = self.held_cmd;
        if tick.is_multiple_of(every) {
            // The autopilot steers on its estimate (truth plus its error).
            let believed = self.state.pos_ned_m + core.nav_error_ned_m;
            let target = mode_target(
                core,
                believed,
                &mut self.leg,
                &mut self.route,
                &self.gains,
                false,
            );
            let ctrl_dt = every as Real * dt_s;
            self.held_cmd = if core.armed {
                let mut meas = self.meas();
                meas.pos_ned_m = believed;
                self.demand = self.guidance.update(&meas, &target, ctrl_dt);
                self.inner(&self.demand.clone(), ctrl_dt)
            } else {
                self.speed_pid.reset();
                self.yaw_pid.reset();
                self.demand = Demand::default();
                // Disarmed: brakes on (a parked rover does not roll).
                let u = self.state.speed_mps;
                RoverCommand {
                    throttle: if u.abs() > 0.01 { -u.signum() } else { 0.0 },
                    steering: 0.0,
                }
            };
        }
        // The terrain under the wheels (height and slope), when the world
        // has one; flat ground otherwise.
        if let Some(g) = core.terrain {
            self.ground = g;
        }
        let mut apply = apply;
        if !core.faults.actuators_clear() {
            let f = &core.faults;
            apply.steering =
                crate::vehicle::faults::servo_output(f.servo(0), apply.steering, &mut self.stuck);
            if f.motor_off(0) {
                apply.throttle = 0.0;
            }
        }
        let input = RoverInput {
            cmd: apply,
            ground: self.ground,
            wind_ned_mps: self.wind_ned_mps,
        };
        let model = &self.model;
        self.still.step(&mut self.state, &input, dt_s, |s, i, dt| {
            model.step(s, i, dt);
        });
        core.set_landed(true);
    }
}

impl RoverBody {
    /// Replaces the params, keeping the vehicle's motion, route and demand:
    /// the model and the autopilot take the new values from the next tick.
    ///
    /// # Errors
    /// The validation error when the new set is invalid (nothing changes).
    pub fn set_params(&mut self, p: RoverParams) -> Result<(), crate::params::check::ParamError> {
        p.validate("")?;
        let fresh = Self::new(&p);
        *self = Self {
            state: self.state,
            held_cmd: self.held_cmd,
            ground: self.ground,
            route: self.route.take(),
            demand: self.demand,
            ..fresh
        };
        Ok(())
    }
}

/// The rover's policy.
pub const POLICY: KindPolicy = KindPolicy {
    kind: VehicleKind::Rover,
    name: "rover",
    view_name: "rover",
    aircraft: false,
    hovers: true,
    acceptance_horizontal_m: 2.0,
    // Altitude does not apply on the ground.
    acceptance_vertical_m: Real::INFINITY,
    // a small rover.
    collision_radius_m: 0.6,
};

impl VehicleBody for RoverBody {
    /// One drive and the steering.
    fn fault_targets(&self) -> crate::vehicle::faults::FaultTargets {
        crate::vehicle::faults::FaultTargets {
            kind: VehicleKind::Rover,
            motors: 1,
            servos: 1,
            airspeed: false,
        }
    }

    fn kind(&self) -> VehicleKind {
        VehicleKind::Rover
    }

    fn wind_ned_mps(&self) -> Vector3 {
        self.wind_ned_mps
    }

    fn set_air(&mut self, wind_ned_mps: Vector3, _air: &crate::env::atmosphere::AirState) {
        self.wind_ned_mps = wind_ned_mps;
    }

    /// On the ground, whatever `flying` says.
    fn place(&mut self, pos_ned_m: Vector3, yaw_rad: Real, _flying: bool) {
        self.place_on_ground(pos_ned_m, yaw_rad);
    }

    fn step(&mut self, core: &mut Core, dt_s: Real, tick: u64) {
        self.step_autopilot_and_physics(core, dt_s, tick);
    }

    fn pos_ned_m(&self) -> Vector3 {
        self.state.pos_ned_m
    }

    fn vel_ned_mps(&self) -> Vector3 {
        self.state.vel_ned_mps()
    }

    fn attitude(&self) -> UnitQuaternion {
        self.state.attitude()
    }

    /// Flat ground: yaw rate only.
    fn rates_frd_radps(&self) -> Vector3 {
        Vector3::new(
            0.0,
            0.0,
            self.model
                .yaw_rate_radps(self.state.steer, self.state.speed_mps),
        )
    }

    fn raw_state(&self) -> RawState {
        let s = &self.state;
        RawState {
            pos_ned_m: s.pos_ned_m,
            vel_mps: Vector3::new(s.speed_mps, 0.0, 0.0),
            rates_radps: Vector3::zeros(),
            rest: s.yaw_rad + s.steer + s.pitch_rad + s.roll_rad,
        }
    }

    fn actuators(&self) -> [Option<Real>; crate::vehicle::body::ACTUATORS] {
        let mut out = [None; crate::vehicle::body::ACTUATORS];
        out[0] = Some(self.held_cmd.steering);
        out[1] = Some(self.held_cmd.throttle);
        out
    }

    /// The drive's mechanical power at the wheels
    /// ([`RoverModel::drive_power_w`](crate::model::ground::RoverModel::drive_power_w)).
    fn power_w(&self) -> Real {
        self.model.drive_power_w(&self.state, &self.held_cmd)
    }

    /// The magnitude of the drive command.
    fn throttle(&self) -> Real {
        self.held_cmd.throttle.abs().min(1.0)
    }

    fn deck(&self) -> Option<(Real, Real)> {
        Some((self.model.deck_height_m, self.model.deck_radius_m))
    }

    fn has_route(&self) -> bool {
        self.route.is_some()
    }

    fn params(&self) -> Vec<ParamValue> {
        generated_params(&self.params)
    }

    fn set_param(&mut self, name: &str, value: Real, _config: &AgentConfig) -> bool {
        with_generated_param(&self.params, name, value).is_some_and(|p| self.set_params(p).is_ok())
    }

    body_any!();
}
