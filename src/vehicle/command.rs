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
