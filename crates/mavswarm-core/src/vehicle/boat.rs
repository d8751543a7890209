//! The boat body of an agent: Fossen 3-DOF model, guidance, surge-speed and
//! yaw-rate loops, and the differential allocation of the two thrusters.

use crate::control::ground::{Demand, GroundGains, Guidance, PlanarMeas, Route};
use crate::control::pid::{Pid, PidGains};
use crate::math::{Real, UnitQuaternion, Vector3};
use crate::model::integrator::FixedPoint;
use crate::model::surface::{BoatInput, BoatModel, BoatState, ThrusterCommand, WaterEnv};
use crate::params::BoatParams;
use crate::vehicle::VehicleKind;
use crate::vehicle::agent::{AgentConfig, Core};
use crate::vehicle::body::{
    KindPolicy, ParamValue, RawState, VehicleBody, body_any, generated_params, with_generated_param,
};
use crate::vehicle::ground_modes::{LegMemory, mode_target};

/// A boat's model, state and autopilot.
#[derive(Debug, Clone)]
pub struct BoatBody {
    /// The hull and thrusters.
    pub model: BoatModel,
    /// The integrated state.
    pub state: BoatState,
    /// Waypoint guidance and station keeping.
    pub guidance: Guidance,
    /// The gains.
    pub gains: GroundGains,
    speed_pid: Pid,
    yaw_pid: Pid,
    /// The command computed at the last controller tick, applied from the
    /// next physics tick on.
    pub held_cmd: ThrusterCommand,
    /// The water: current and surface height.
    pub water: WaterEnv,
    /// A waypoint route flown in Mission mode.
    pub route: Option<Route>,
    /// The latest guidance demand.
    pub demand: Demand,
    leg: LegMemory,
    /// The params in force (changed at run time through parameters).
    pub params: BoatParams,
    /// The last step's fixed point (at rest on still water, thrusters
    /// off): the model is not stepped while it holds.
    still: FixedPoint<BoatState, BoatInput>,
    /// The ticks between two autopilot updates.
    control_every: crate::vehicle::every::TicksPerRun,
}

impl BoatBody {
    pub(crate) fn new(p: &BoatParams) -> Self {
        let model = p.model();
        let g = p.control;
        let (t_fwd, _) = model.thrust_limits_n();
        let x_max = 2.0 * t_fwd;
        let n_max = 2.0 * t_fwd * model.thruster_arm_m;
        // Yaw rate the thrusters can hold against damping.
        let (dl, dq) = (model.damping_linear.z, model.damping_quadratic.z);
        let r_cap = if dq > 0.0 {
            (-dl + (dl * dl + 4.0 * dq * 0.5 * n_max).sqrt()) / (2.0 * dq)
        } else {
            0.5 * n_max / dl
        };
        Self {
            params: p.clone(),
            guidance: Guidance::new(g, r_cap, 0.0, true),
            gains: g,
            speed_pid: Pid::new(PidGains {
                kp: g.speed_p * model.mass[(0, 0)],
                ki: g.speed_i * model.mass[(0, 0)],
                kd: 0.0,
                i_limit: 0.5 * x_max,
                out_limit: x_max,
            }),
            yaw_pid: Pid::new(PidGains {
                kp: g.yaw_rate_p * model.mass[(2, 2)],
                ki: g.yaw_rate_i * model.mass[(2, 2)],
                kd: 0.0,
                i_limit: 0.3 * n_max,
                out_limit: n_max,
            }),
            model,
            state: BoatState::default(),
            held_cmd: ThrusterCommand::default(),
            water: WaterEnv::default(),
            route: None,
            demand: Demand::default(),
            leg: LegMemory::default(),
            still: FixedPoint::default(),
            control_every: Default::default(),
        }
    }

    /// Puts the boat at `pos_ned_m` on the water with heading `yaw_rad`, at
    /// rest relative to the water.
    fn place_on_water(&mut self, pos_ned_m: Vector3, yaw_rad: Real) {
        self.state = BoatState {
            pos_ned_m: Vector3::new(pos_ned_m.x, pos_ned_m.y, self.water.surface_down_m),
            yaw_rad,
            ..BoatState::default()
        };
        self.held_cmd = ThrusterCommand::default();
        self.speed_pid.reset();
        self.yaw_pid.reset();
        self.guidance.reset();
    }

    /// Velocity over ground, NED m/s.
    pub fn vel_ned_mps(&self) -> Vector3 {
        self.state.vel_ned_mps(&self.water.current_ned_mps)
    }

    /// The measurement the guidance sees (GNSS: position, velocity over
    /// ground, heading; no water-speed sensor).
    pub fn meas(&self) -> PlanarMeas {
        PlanarMeas {
            pos_ned_m: self.state.pos_ned_m,
            vel_ned_mps: self.vel_ned_mps(),
            yaw_rad: self.state.yaw_rad,
        }
    }

    /// Differential allocation of surge force `x_n` and yaw moment `n_nm` to
    /// the two propellers (T1 port, T2 starboard; τ_N = l (T1 − T2)), yaw
    /// first: the yaw moment is kept and the surge force reduced to fit.
    pub fn allocate(&self, x_n: Real, n_nm: Real) -> ThrusterCommand {
        let m = &self.model;
        let (t_max, t_min) = m.thrust_limits_n();
        let l = m.thruster_arm_m;
        let half_diff = (n_nm / (2.0 * l)).clamp(-(t_max - t_min) / 2.0, (t_max - t_min) / 2.0);
        // Both T = x/2 ± half_diff must lie in [t_min, t_max].
        let hi = t_max - half_diff.abs();
        let lo = t_min + half_diff.abs();
        let half_x = (0.5 * x_n).clamp(lo.min(hi), hi.max(lo));
        let t1 = half_x + half_diff;
        let t2 = half_x - half_diff;
        ThrusterCommand([m.speed_for_thrust(t1), m.speed_for_thrust(t2)])
    }

    /// The inner loops: surge speed → X (damping feed-forward + PI), yaw rate
    /// → N (damping feed-forward + PI), then the allocation.
    pub fn inner(&mut self, d: &Demand, dt_s: Real) -> ThrusterCommand {
        let v = self.vel_ned_mps();
        let psi = self.state.yaw_rad;
        let u_ground = v.x * psi.cos() + v.y * psi.sin();
        let r = self.state.nu_rel.z;
        let m = &self.model;
        let x_ff = m.surge_damping_n(d.speed_mps);
        let rd = d.yaw_rate_radps;
        let n_ff = (m.damping_linear.z + m.damping_quadratic.z * rd.abs()) * rd;
        if d.speed_mps.abs() < 1e-3 && rd.abs() < 1e-3 && u_ground.abs() < 0.05 {
            self.speed_pid.reset();
            self.yaw_pid.reset();
            return ThrusterCommand::default();
        }
        let x = self.speed_pid.update(d.speed_mps, u_ground, x_ff, dt_s);
        let n = self.yaw_pid.update(rd, r, n_ff, dt_s);
        self.allocate(x, n)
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
                true,
            );
            let ctrl_dt = every as Real * dt_s;
            self.held_cmd = if core.armed {
                let mut meas = self.meas();
                meas.pos_ned_m = believed;
                self.demand = self.guidance.update(&meas, &target, ctrl_dt);
                let d = self.demand;
                self.inner(&d, ctrl_dt)
            } else {
                self.speed_pid.reset();
                self.yaw_pid.reset();
                self.demand = Demand::default();
                ThrusterCommand::default()
            };
        }
        let mut apply = apply;
        for (i, n) in apply.0.iter_mut().enumerate() {
            if core.faults.motor_off(i) {
                *n = 0.0;
            }
        }
        let input = BoatInput {
            cmd: apply,
            water: self.water,
        };
        let model = &self.model;
        self.still.step(&mut self.state, &input, dt_s, |s, i, dt| {
            model.step(s, i, dt);
        });
        core.set_landed(true);
    }
}

impl BoatBody {
    /// Replaces the params, keeping the vehicle's motion, route and demand:
    /// the model and the autopilot take the new values from the next tick.
    ///
    /// # Errors
    /// The validation error when the new set is invalid (nothing changes).
    pub fn set_params(&mut self, p: BoatParams) -> Result<(), crate::params::check::ParamError> {
        p.validate("")?;
        let fresh = Self::new(&p);
        *self = Self {
            state: self.state,
            held_cmd: self.held_cmd,
            water: self.water,
            route: self.route.take(),
            demand: self.demand,
            ..fresh
        };
        Ok(())
    }
}

/// The boat's policy.
pub const POLICY: KindPolicy = KindPolicy {
    kind: VehicleKind::Boat,
    name: "boat",
    view_name: "boat",
    aircraft: false,
    hovers: true,
    acceptance_horizontal_m: 2.0,
    // Altitude does not apply on the water.
    acceptance_vertical_m: Real::INFINITY,
    // Otter-sized: 2 m long.
    collision_radius_m: 1.2,
};

impl VehicleBody for BoatBody {
    /// Two thrusters (1 port, 2 starboard), no servo.
    fn fault_targets(&self) -> crate::vehicle::faults::FaultTargets {
        crate::vehicle::faults::FaultTargets {
            kind: VehicleKind::Boat,
            motors: 2,
            servos: 0,
            airspeed: false,
        }
    }

    fn kind(&self) -> VehicleKind {
        VehicleKind::Boat
    }

    fn wind_ned_mps(&self) -> Vector3 {
        self.water.wind_ned_mps
    }

    fn set_air(&mut self, wind_ned_mps: Vector3, _air: &crate::env::atmosphere::AirState) {
        self.water.wind_ned_mps = wind_ned_mps;
    }

    /// On the water, whatever `flying` says.
    fn place(&mut self, pos_ned_m: Vector3, yaw_rad: Real, _flying: bool) {
        self.place_on_water(pos_ned_m, yaw_rad);
    }

    fn step(&mut self, core: &mut Core, dt_s: Real, tick: u64) {
        self.step_autopilot_and_physics(core, dt_s, tick);
    }

    fn pos_ned_m(&self) -> Vector3 {
        self.state.pos_ned_m
    }

    fn vel_ned_mps(&self) -> Vector3 {
        self.state.vel_ned_mps(&self.water.current_ned_mps)
    }

    fn attitude(&self) -> UnitQuaternion {
        self.state.attitude()
    }

    fn rates_frd_radps(&self) -> Vector3 {
        Vector3::new(0.0, 0.0, self.state.nu_rel.z)
    }

    fn raw_state(&self) -> RawState {
        let s = &self.state;
        RawState {
            pos_ned_m: s.pos_ned_m,
            vel_mps: Vector3::new(s.nu_rel.x, s.nu_rel.y, 0.0),
            rates_radps: Vector3::new(0.0, 0.0, s.nu_rel.z),
            rest: s.yaw_rad + s.n_radps[0] + s.n_radps[1],
        }
    }

    fn actuators(&self) -> [Option<Real>; crate::vehicle::body::ACTUATORS] {
        let [port, stbd] = self.held_cmd.0;
        let max = self.model.n_max_radps;
        let n = |x: Real| if max > 0.0 { x / max } else { 0.0 };
        let mut out = [None; crate::vehicle::body::ACTUATORS];
        out[0] = Some((0.5 * (n(port) - n(stbd))).clamp(-1.0, 1.0));
        out[1] = Some((0.5 * (n(port) + n(stbd))).clamp(-1.0, 1.0));
        out
    }

    /// The propellers' shaft power
    /// ([`BoatModel::shaft_power_w`](crate::model::surface::BoatModel::shaft_power_w)).
    fn power_w(&self) -> Real {
        self.model.shaft_power_w(&self.state)
    }

    /// Mean propeller speed over its maximum.
    fn throttle(&self) -> Real {
        let n = self.state.n_radps;
        (0.5 * (n[0].abs() + n[1].abs()) / self.model.n_max_radps).min(1.0)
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
