//! The one interface every vehicle kind implements: `VehicleBody`.
//!
//! A body is a kind's model, autopilot and state; the [`Agent`] around it
//! holds what every kind shares (modes, arming, navigation, mission,
//! failsafes) in its `Core` and calls the body through this trait only.
//! Adding a kind is a model file, a params file, a body file that
//! implements `VehicleBody`, its registration in `build` and
//! [`VehicleKind::policy`], and an answer in each kind policy of
//! `vehicle/kind.rs` (`docs/adding_a_vehicle_kind.md`).
//!
//! [`Agent`]: crate::vehicle::Agent

use std::any::Any;

use crate::env::atmosphere::AirState;
use crate::math::{Real, UnitQuaternion, Vector3};
use crate::params::VehicleParams;
use crate::params::table::{Leaf, LeafKind, leaves, with_leaf};
use crate::vehicle::VehicleKind;
use crate::vehicle::agent::{AgentConfig, Core};
use crate::vehicle::boat::BoatBody;
use crate::vehicle::faults::FaultTargets;
use crate::vehicle::fixed_wing::FixedWingBody;
use crate::vehicle::multirotor::MultirotorBody;
use crate::vehicle::rover::RoverBody;

/// What the kind-independent logic needs to know of a kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindPolicy {
    /// The kind.
    pub kind: VehicleKind,
    /// Its lower-case name, as params files spell it (`kind = "rover"`).
    pub name: &'static str,
    /// Its name in the view's page and replays (`plane` for the fixed
    /// wing; the others as `name`).
    pub view_name: &'static str,
    /// True for vehicles that fly (ground contact means landed; takeoff
    /// and land apply).
    pub aircraft: bool,
    /// True for kinds that can stop on a point: a mission item's own
    /// acceptance radius is used as given (others use at least the kind's
    /// default, since they circle their hold point).
    pub hovers: bool,
    /// Default waypoint acceptance radius, horizontal, m.
    pub acceptance_horizontal_m: Real,
    /// Default waypoint acceptance, vertical, m (infinite where altitude
    /// does not apply).
    pub acceptance_vertical_m: Real,
    /// Default radius of the sphere that stands for the vehicle in
    /// collision checks, m.
    pub collision_radius_m: Real,
}

impl VehicleKind {
    /// The kind's policy: the one place a kind is registered with the
    /// kind-independent logic.
    pub fn policy(self) -> &'static KindPolicy {
        match self {
            Self::Multirotor => &crate::vehicle::multirotor::POLICY,
            Self::FixedWing => &crate::vehicle::fixed_wing::POLICY,
            Self::Rover => &crate::vehicle::rover::POLICY,
            Self::Boat => &crate::vehicle::boat::POLICY,
        }
    }

    /// True for vehicles that fly (ground contact means landed).
    pub fn is_aircraft(self) -> bool {
        self.policy().aircraft
    }

    /// A lower-case name (`multirotor`, `fixed_wing`, `rover`, `boat`).
    pub fn name(self) -> &'static str {
        self.policy().name
    }
}

/// The stored state in the few numbers the sanity check reads (position,
/// a velocity and a rate of the same magnitude as the true ones, and a sum
/// of the remaining state), read without rotating or normalising.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawState {
    /// Position, NED, m.
    pub pos_ned_m: Vector3,
    /// A velocity whose norm is the speed, m/s (any frame).
    pub vel_mps: Vector3,
    /// A rate vector whose norm is the turn rate, rad/s (any frame).
    pub rates_radps: Vector3,
    /// The sum of the rest of the state (not finite when any of it is not).
    pub rest: Real,
}

/// Actuator slots of `VehicleBody::actuators`.
pub const ACTUATORS: usize = 8;

/// One airframe parameter: name, whether it is an integer, value.
pub type ParamValue = (String, bool, Real);

/// A vehicle kind's model, autopilot and state. Implemented once per kind;
/// [`crate::vehicle::Agent`] dispatches to it.
pub(crate) trait VehicleBody: std::fmt::Debug + Send + Sync {
    /// The kind.
    fn kind(&self) -> VehicleKind;

    /// Puts the body at `pos_ned_m` with heading `yaw_rad`, at rest (on
    /// the ground or the water), or in flight at its trim when `flying`
    /// (aircraft only; others ignore it).
    fn place(&mut self, pos_ned_m: Vector3, yaw_rad: Real, flying: bool);

    /// The autopilot (at its own rate) and the physics of one tick, except
    /// where [`VehicleBody::steps_physics_apart`] says the caller steps the
    /// physics.
    fn step(&mut self, core: &mut Core, dt_s: Real, tick: u64);

    /// True when [`VehicleBody::step`] leaves the physics to the caller
    /// (who runs [`VehicleBody::step_physics`] or steps it in lanes).
    fn steps_physics_apart(&self) -> bool {
        false
    }

    /// True while the vehicle is parked: disarmed at rest on the ground,
    /// held there by it, so the last tick ran neither its autopilot nor its
    /// physics, and the world leaves its wind alone too.
    fn parked(&self) -> bool {
        false
    }

    /// The physics of one tick, for bodies that step it apart.
    fn step_physics(&mut self) {}

    /// After the physics: ground contact, landed state, the end of a
    /// takeoff.
    fn step_finish(&mut self, _core: &mut Core) {}

    /// Position, NED from the local origin, m.
    fn pos_ned_m(&self) -> Vector3;

    /// Velocity over ground, NED, m/s.
    fn vel_ned_mps(&self) -> Vector3;

    /// [`VehicleBody::vel_ned_mps`] as the body stores it, rotated only
    /// when read.
    fn vel_sample(&self) -> crate::model::rigid_body::VelSample {
        crate::model::rigid_body::VelSample::Ned(self.vel_ned_mps())
    }

    /// Attitude, body (FRD) → NED.
    fn attitude(&self) -> UnitQuaternion;

    /// Body rates, FRD, rad/s.
    fn rates_frd_radps(&self) -> Vector3;

    /// The state as the sanity check reads it.
    fn raw_state(&self) -> RawState;

    /// Collective throttle or drive command, 0..1.
    fn throttle(&self) -> Real;

    /// Speed through the air, m/s (ground vehicles: over ground).
    fn airspeed_mps(&self) -> Real {
        self.vel_ned_mps().norm()
    }

    /// The wind at the vehicle, NED m/s, and the air it flies in.
    fn set_air(&mut self, wind_ned_mps: Vector3, air: &AirState);

    /// The wind the body feels now (the last [`VehicleBody::set_air`]),
    /// NED m/s.
    fn wind_ned_mps(&self) -> Vector3;

    /// Shaft power the propulsion draws, W (0 without a power model).
    fn power_w(&self) -> Real {
        0.0
    }

    /// The actuator commands, normalised, for the truth log: multirotor
    /// rotor speeds over their maximum (0..1, one per rotor); fixed wing
    /// aileron, elevator, rudder (−1..1) and throttle (0..1); rover
    /// steering and throttle (−1..1); boat differential and mean thrust
    /// command (−1..1). `None` where a kind has no such actuator.
    fn actuators(&self) -> [Option<Real>; ACTUATORS] {
        [None; ACTUATORS]
    }

    /// Number of rotors (0 for kinds without).
    fn rotor_count(&self) -> usize {
        0
    }

    /// The motors and servos a fault may name, and whether an airspeed
    /// sensor is fitted.
    fn fault_targets(&self) -> FaultTargets;

    /// A landing deck on top, for multirotors to ride: (height above the
    /// body's reference, m; radius, m).
    fn deck(&self) -> Option<(Real, Real)> {
        None
    }

    /// True when a route set in code gives mission mode something to do
    /// without an uploaded mission.
    fn has_route(&self) -> bool {
        false
    }

    /// The airframe parameters.
    fn params(&self) -> Vec<ParamValue>;

    /// Sets one airframe parameter with immediate effect; false (and
    /// nothing changes) for an unknown name or a rejected value.
    fn set_param(&mut self, name: &str, value: Real, config: &AgentConfig) -> bool;

    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn VehicleBody>;

    /// For the kind-specific accessors ([`crate::vehicle::Agent::rover`]).
    fn as_any(&self) -> &dyn Any;

    /// For the kind-specific accessors.
    fn as_any_mut(&mut self) -> &mut dyn Any;

    /// The body as the world's lanes step it: a multirotor or a plane, or
    /// neither. One call, where two downcasts would compare type ids.
    fn lane_body(&mut self) -> LaneBody<'_> {
        LaneBody::Neither
    }
}

/// A body the world's lanes may step ([`VehicleBody::lane_body`]).
pub(crate) enum LaneBody<'a> {
    /// A multirotor (its physics and inner loops step in lanes).
    Multirotor(&'a mut crate::vehicle::multirotor::MultirotorBody),
    /// A plane (its physics steps in lanes).
    FixedWing(&'a mut crate::vehicle::fixed_wing::FixedWingBody),
    /// Any other body (it steps its physics itself).
    Neither,
}

impl Clone for Box<dyn VehicleBody> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The body of a vehicle with these params: the registration of every kind.
pub(crate) fn build(params: &VehicleParams, config: &AgentConfig) -> Box<dyn VehicleBody> {
    match params {
        VehicleParams::Multirotor(p) => Box::new(MultirotorBody::new(p, config)),
        VehicleParams::FixedWing(p) => Box::new(FixedWingBody::new(p, config)),
        VehicleParams::Rover(p) => Box::new(RoverBody::new(p)),
        VehicleParams::Boat(p) => Box::new(BoatBody::new(p)),
    }
}

/// What a vehicle of these params lets fail (for checking a scenario's
/// scheduled faults before the world is built).
pub fn fault_targets_of(params: &VehicleParams, config: &AgentConfig) -> FaultTargets {
    build(params, config).fault_targets()
}

/// [`VehicleBody::params`] for a kind whose parameters are generated from
/// its params struct ([`leaves`]).
pub(crate) fn generated_params<T: serde::Serialize>(params: &T) -> Vec<ParamValue> {
    leaves(params)
        .into_iter()
        .map(|l: Leaf| (l.name, l.kind != LeafKind::Real, l.value))
        .collect()
}

/// The params struct with the generated parameter `name` set to `value`,
/// or None for an unknown name or a value that does not fit its type.
pub(crate) fn with_generated_param<T: serde::Serialize + serde::de::DeserializeOwned>(
    params: &T,
    name: &str,
    value: Real,
) -> Option<T> {
    let leaf = leaves(params).into_iter().find(|l| l.name == name)?;
    with_leaf(params, &leaf.key, leaf.kind, value)
}

/// The body's sanity reading for a rigid body (multirotor, plane).
pub(crate) fn rigid_raw_state(s: &crate::model::RigidBodyState) -> RawState {
    RawState {
        pos_ned_m: s.pos_ned_m,
        vel_mps: s.vel_frd_mps,
        rates_radps: s.rates_frd_radps,
        rest: s.quat.coords.sum(),
    }
}

/// [`VehicleBody`]'s pose, velocity and rates for a body whose state is a
/// rigid body (multirotor, plane): the four methods, read from `$state`.
macro_rules! rigid_body_kinematics {
    ($($state:ident).+) => {
        fn pos_ned_m(&self) -> Vector3 {
            self.$($state).+.pos_ned_m
        }

        fn vel_ned_mps(&self) -> Vector3 {
            self.$($state).+.vel_ned_mps()
        }

        fn vel_sample(&self) -> crate::model::rigid_body::VelSample {
            self.$($state).+.vel_sample()
        }

        fn attitude(&self) -> UnitQuaternion {
            self.$($state).+.attitude()
        }

        fn rates_frd_radps(&self) -> Vector3 {
            self.$($state).+.rates_frd_radps
        }
    };
}
pub(crate) use rigid_body_kinematics;

/// The [`VehicleBody`] methods every body writes the same way: the boxed
/// copy and the two `Any` views.
macro_rules! body_any {
    () => {
        fn clone_box(&self) -> Box<dyn $crate::vehicle::body::VehicleBody> {
            Box::new(self.clone())
        }

        fn as_any(&self) -> &dyn std::any::Any {
            self
        }

        fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
            self
        }
    };
}
pub(crate) use body_any;
