//! Flavor-neutral commands, modes and setpoints.

use crate::env::bounds;
use crate::math::Real;

/// A flight mode, independent of PX4 or ArduPilot numbering.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FlightMode {
    /// Direct manual control (needs RC; refused without one).
    Manual,
    /// Attitude-stabilised manual control (needs RC; refused without one).
    Stabilized,
    /// Altitude hold.
    AltHold,
    /// Position hold (PX4 POSCTL, ArduPilot LOITER/POSHOLD).
    PosHold,
    /// External setpoints (PX4 OFFBOARD, ArduPilot GUIDED).
    Guided,
    /// Flying the uploaded mission.
    Mission,
    /// Climbing to the takeoff altitude.
    Takeoff,
    /// Descending to land, then disarming.
    Land,
    /// Returning to launch, then landing.
    ReturnToLaunch,
    /// Holding position (PX4 AUTO.LOITER, ArduPilot BRAKE/LOITER/HOLD).
    Hold,
    /// Circling a centre ([`Orbit`]; PX4 Orbit, ArduPilot CIRCLE).
    Orbit,
    /// Following a target ([`FollowTarget`] or a fleet vehicle; PX4
    /// AUTO.FOLLOW_TARGET, ArduPilot FOLLOW).
    Follow,
}

impl FlightMode {
    /// Every mode, in the order they are declared.
    pub const ALL: [Self; 12] = [
        Self::Manual,
        Self::Stabilized,
        Self::AltHold,
        Self::PosHold,
        Self::Guided,
        Self::Mission,
        Self::Takeoff,
        Self::Land,
        Self::ReturnToLaunch,
        Self::Hold,
        Self::Orbit,
        Self::Follow,
    ];

    /// The mode's place in [`FlightMode::ALL`]: an exhaustive match, so a
    /// new mode fails to build here (give it the next index, and list it
    /// in `ALL`, whose length the build checks against the indices).
    pub const fn index(self) -> usize {
        match self {
            Self::Manual => 0,
            Self::Stabilized => 1,
            Self::AltHold => 2,
            Self::PosHold => 3,
            Self::Guided => 4,
            Self::Mission => 5,
            Self::Takeoff => 6,
            Self::Land => 7,
            Self::ReturnToLaunch => 8,
            Self::Hold => 9,
            Self::Orbit => 10,
            Self::Follow => 11,
        }
    }
}

// ALL lists each mode once, at its index, and every index has its mode.
const _: () = {
    assert!(FlightMode::ALL.len() == FlightMode::Follow.index() + 1);
    let mut i = 0;
    while i < FlightMode::ALL.len() {
        assert!(FlightMode::ALL[i].index() == i);
        i += 1;
    }
};

/// Pilot sticks, normalised: roll, pitch and yaw −1..1 (right, forward,
/// clockwise positive), throttle 0..1 (0.5 centred).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sticks {
    /// Roll stick, −1..1 (right positive).
    pub roll: Real,
    /// Pitch stick, −1..1 (forward positive).
    pub pitch: Real,
    /// Throttle stick, 0..1 (0.5 centred: hover or hold altitude).
    pub throttle: Real,
    /// Yaw stick, −1..1 (clockwise positive).
    pub yaw: Real,
}

impl Sticks {
    /// All sticks centred (throttle at mid-stick).
    pub const CENTRED: Self = Self {
        roll: 0.0,
        pitch: 0.0,
        throttle: 0.5,
        yaw: 0.0,
    };

    /// True when every stick is finite and in its range.
    pub fn within_range(&self) -> bool {
        let unit = |v: Real| v.is_finite() && (-1.0..=1.0).contains(&v);
        unit(self.roll)
            && unit(self.pitch)
            && unit(self.yaw)
            && self.throttle.is_finite()
            && (0.0..=1.0).contains(&self.throttle)
    }

    /// A stick value with the centre dead band (±`STICK_DEADBAND`) removed
    /// and the rest rescaled to −1..1.
    pub fn shaped(v: Real) -> Real {
        let a = v.abs();
        if a <= STICK_DEADBAND {
            0.0
        } else {
            v.signum() * (a - STICK_DEADBAND) / (1.0 - STICK_DEADBAND)
        }
    }

    /// The throttle as a climb demand, −1 (full down) .. 1 (full up), with
    /// the dead band around mid-stick.
    pub fn climb(&self) -> Real {
        Self::shaped(2.0 * self.throttle - 1.0)
    }

    /// True when roll, pitch and yaw are inside the dead band.
    pub fn centred_xy(&self) -> bool {
        Self::shaped(self.roll) == 0.0
            && Self::shaped(self.pitch) == 0.0
            && Self::shaped(self.yaw) == 0.0
    }
}

/// The stick dead band around the centre, as a fraction of full stick.
pub const STICK_DEADBAND: Real = 0.05;

/// Which way an orbiting vehicle points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrbitYaw {
    /// Nose towards the centre (the default).
    #[default]
    TowardsCentre,
    /// Keep the heading it had when the orbit began.
    Initial,
    /// Not controlled.
    Uncontrolled,
    /// Nose along the direction of travel.
    Tangent,
    /// From the yaw stick.
    Sticks,
}

/// A circle to fly ([`Command::Orbit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// Centre, NED from home, m (z: the altitude to orbit at).
    pub centre_ned_m: crate::math::Vector3,
    /// Radius, m: positive clockwise (seen from above), negative
    /// counter-clockwise.
    pub radius_m: Real,
    /// Tangential speed, m/s (positive).
    pub speed_mps: Real,
    /// Heading behaviour.
    pub yaw: OrbitYaw,
}

/// The smallest and largest orbit radius, m.
pub const ORBIT_RADIUS_M: (Real, Real) = (1.0, 10_000.0);

/// A target to follow ([`Command::FollowTarget`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowTarget {
    /// Position, NED from home, m.
    pub pos_ned_m: crate::math::Vector3,
    /// Velocity, NED, m/s.
    pub vel_ned_mps: crate::math::Vector3,
}

/// What an axis or yaw setpoint may hold.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint {
    /// Position per NED axis, m (None: not controlled by position).
    pub pos_ned_m: [Option<Real>; 3],
    /// Velocity per NED axis, m/s (None: not given).
    pub vel_ned_mps: [Option<Real>; 3],
    /// Yaw, rad.
    pub yaw_rad: Option<Real>,
    /// Yaw rate, rad/s.
    pub yaw_rate_radps: Option<Real>,
}

impl Setpoint {
    /// True when every given value is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_ned_m
            .iter()
            .chain(self.vel_ned_mps.iter())
            .chain([self.yaw_rad, self.yaw_rate_radps].iter())
            .flatten()
            .all(|x| x.is_finite())
    }
}

pub use crate::control::AttitudeTarget;

/// A command to a vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Arm the motors.
    Arm,
    /// Disarm; in the air only when forced.
    Disarm {
        /// Disarm even in the air.
        force: bool,
    },
    /// Take off to an altitude above home (None: the vehicle's default).
    Takeoff {
        /// Altitude above home, m.
        alt_rel_m: Option<Real>,
    },
    /// Land here.
    Land,
    /// Return to launch.
    ReturnToLaunch,
    /// Switch mode.
    SetMode(FlightMode),
    /// A guided/offboard setpoint.
    Setpoint(Setpoint),
    /// A guided/offboard attitude target (counts as a setpoint for the
    /// offboard stream rules).
    Attitude(AttitudeTarget),
    /// Go to a position and hold there (DO_REPOSITION): hover for a
    /// multirotor, orbit for a plane, stop or keep station for a rover or a
    /// boat.
    Reposition {
        /// Target, NED from home, m.
        pos_ned_m: crate::math::Vector3,
        /// Heading on arrival, rad (None: keep).
        yaw_rad: Option<Real>,
    },
    /// Give a multirotor a mobile base station (a rover or boat of the
    /// fleet, by agent index) to return to and land on; None clears it
    /// (MAV_CMD_DO_FOLLOW with param1 = the base's system ID, 0 clears).
    SetBase {
        /// Agent index of the base.
        index: Option<usize>,
    },
    /// Change the cruise speed (DO_CHANGE_SPEED), m/s; None resets to the
    /// airframe default.
    ChangeSpeed {
        /// Ground speed (or airspeed for a plane), m/s.
        speed_mps: Option<Real>,
    },
    /// Pilot sticks (normalised as in [`Sticks`]); used in the modes that
    /// take sticks.
    Sticks {
        /// −1..1, right positive.
        roll: Real,
        /// −1..1, forward positive.
        pitch: Real,
        /// 0..1, 0.5 centred.
        throttle: Real,
        /// −1..1, clockwise positive.
        yaw: Real,
    },
    /// Fly a circle and switch to [`FlightMode::Orbit`] (multirotors and
    /// planes).
    Orbit(Orbit),
    /// Where the follow target is now (follow mode tracks it).
    FollowTarget(FollowTarget),
    /// Turn to a heading and keep it (MAV_CMD_CONDITION_YAW): the held
    /// heading, and the heading of a guided setpoint, until the next
    /// go-to.
    Heading {
        /// Heading, rad from north, clockwise.
        yaw_rad: Real,
    },
}

/// The fastest body rate and yaw rate a setpoint may ask for, rad/s.
pub const RATE_MAX_RADPS: Real = 100.0;

fn within_ned(pos: [Option<Real>; 3]) -> bool {
    let [n, e, d] = pos;
    let h = |v: Option<Real>| v.is_none_or(|v| v.is_finite() && v.abs() <= bounds::HORIZONTAL_M);
    h(n) && h(e) && d.is_none_or(|d| bounds::check_alt(-d).is_ok())
}

fn within_speed(v: Option<Real>) -> bool {
    v.is_none_or(|v| v.is_finite() && v.abs() <= bounds::SPEED_MAX_MPS)
}

fn within_rate(v: Option<Real>) -> bool {
    v.is_none_or(|v| v.is_finite() && v.abs() <= RATE_MAX_RADPS)
}

impl Command {
    /// True when every value the command carries is finite and inside the
    /// world bound ([`crate::env::bounds`]): positions, altitudes, speeds
    /// up to [`bounds::SPEED_MAX_MPS`], rates up to [`RATE_MAX_RADPS`],
    /// yaw angles within ±4π. A vehicle denies any other.
    pub fn within_bounds(&self) -> bool {
        let yaw_ok = |y: Option<Real>| {
            y.is_none_or(|y| y.is_finite() && y.abs() <= 4.0 * std::f64::consts::PI)
        };
        match self {
            Self::Takeoff { alt_rel_m } => alt_rel_m.is_none_or(|a| bounds::check_alt(a).is_ok()),
            Self::Setpoint(s) => {
                within_ned(s.pos_ned_m)
                    && s.vel_ned_mps.iter().all(|v| within_speed(*v))
                    && yaw_ok(s.yaw_rad)
                    && within_rate(s.yaw_rate_radps)
            }
            Self::Attitude(t) => {
                t.thrust.is_finite()
                    && t.rates_frd_radps
                        .is_none_or(|r| r.iter().all(|x| within_rate(Some(*x))))
                    && t.attitude
                        .is_none_or(|q| q.coords.iter().all(|x| x.is_finite()))
            }
            Self::Reposition { pos_ned_m, yaw_rad } => {
                bounds::check_ned(pos_ned_m).is_ok() && yaw_ok(*yaw_rad)
            }
            Self::ChangeSpeed { speed_mps } => within_speed(*speed_mps),
            Self::Sticks {
                roll,
                pitch,
                throttle,
                yaw,
            } => Sticks {
                roll: *roll,
                pitch: *pitch,
                throttle: *throttle,
                yaw: *yaw,
            }
            .within_range(),
            Self::Orbit(o) => {
                bounds::check_ned(&o.centre_ned_m).is_ok()
                    && o.radius_m.is_finite()
                    && (ORBIT_RADIUS_M.0..=ORBIT_RADIUS_M.1).contains(&o.radius_m.abs())
                    && o.speed_mps.is_finite()
                    && o.speed_mps > 0.0
                    && o.speed_mps <= bounds::SPEED_MAX_MPS
            }
            Self::FollowTarget(t) => {
                bounds::check_ned(&t.pos_ned_m).is_ok()
                    && t.vel_ned_mps.iter().all(|v| within_speed(Some(*v)))
            }
            Self::Heading { yaw_rad } => yaw_ok(Some(*yaw_rad)),
            Self::Arm
            | Self::Disarm { .. }
            | Self::Land
            | Self::ReturnToLaunch
            | Self::SetMode(_)
            | Self::SetBase { .. } => true,
        }
    }
}

/// How urgent an operator message is, most urgent first (the link maps it
/// to MAV_SEVERITY).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    /// The vehicle is unusable (stopped as crashed).
    Emergency,
    /// Act now.
    Alert,
    /// A failure (a crash, a failsafe that must be seen).
    Critical,
    /// An error.
    Error,
    /// Something went wrong but the vehicle copes (a failsafe).
    Warning,
    /// Normal but significant.
    Notice,
    /// Progress (armed, takeoff, landing).
    Info,
    /// Debugging detail.
    Debug,
}

/// How a vehicle answered a command (maps to MAV_RESULT).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Done or started.
    Accepted,
    /// Not now, maybe later (for example OFFBOARD without a setpoint stream).
    TemporarilyRejected,
    /// Not in this state (for example takeoff while disarmed).
    Denied,
    /// This vehicle cannot do it at all.
    Unsupported,
    /// Tried and failed.
    Failed,
}
