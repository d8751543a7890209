//! What an agent senses of its surroundings: its mobile base, its range
//! sensors and their settings, and the traffic of the fleet.

use crate::math::{Real, Vector3};

/// What a multirotor knows of its mobile base in a step: copied in by the
/// world before every tick (so serial and parallel stepping agree).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseView {
    /// The centre of the deck's top, NED m.
    pub deck_ned_m: Vector3,
    /// The base's velocity over ground, NED m/s.
    pub vel_ned_mps: Vector3,
    /// The base's heading, rad.
    pub yaw_rad: Real,
    /// The deck radius, m.
    pub deck_radius_m: Real,
}

/// The most sectors of a proximity ring (OBSTACLE_DISTANCE carries 72).
pub const MAX_RING_SECTORS: u8 = 72;

/// The nearest distance the range sensors measure, m.
pub const SENSOR_MIN_RANGE_M: Real = 0.2;

/// Range of [`SensorConfig::max_range_m`], m.
pub const SENSOR_RANGE_RANGE_M: (Real, Real) = (1.0, 500.0);

/// Range of [`SensorConfig::rate_hz`], Hz.
pub const SENSOR_RATE_RANGE_HZ: (Real, Real) = (1.0, 50.0);

/// Range of [`SensorConfig::adsb_range_m`], m.
pub const ADSB_RANGE_RANGE_M: (Real, Real) = (1.0, 100_000.0);

/// What a vehicle senses around it: range sensors (a downward and a
/// forward rangefinder, a ring of horizontal sectors) against the
/// obstacles, the ground and the other vehicles, and the traffic of the
/// fleet within a range. All off by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// A rangefinder looking straight down (world vertical): the height
    /// above the terrain, an obstacle's roof or a vehicle below.
    pub rangefinder_down: bool,
    /// A rangefinder along the body's forward axis (with pitch and roll).
    pub rangefinder_forward: bool,
    /// Horizontal sectors of a proximity ring around the heading (0: no
    /// ring; at most [`MAX_RING_SECTORS`]): sector `i` looks
    /// `i · 360° / ring_sectors` clockwise from the heading, level.
    pub ring_sectors: u8,
    /// The range of the range sensors, m.
    pub max_range_m: Real,
    /// How often the range sensors and the traffic are updated, Hz.
    pub rate_hz: Real,
    /// Fleet vehicles within this distance are traffic (`None`: no
    /// traffic), m.
    pub adsb_range_m: Option<Real>,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            rangefinder_down: false,
            rangefinder_forward: false,
            ring_sectors: 0,
            max_range_m: 40.0,
            rate_hz: 10.0,
            adsb_range_m: None,
        }
    }
}

impl SensorConfig {
    /// True when a range sensor (rangefinder or ring) is fitted.
    pub fn has_range_sensors(&self) -> bool {
        self.rangefinder_down || self.rangefinder_forward || self.ring_sectors > 0
    }

    /// True when anything is sensed (range sensors or traffic).
    pub fn any(&self) -> bool {
        self.has_range_sensors() || self.adsb_range_m.is_some()
    }

    /// The angle between ring sectors, rad (0 without a ring).
    pub fn ring_increment_rad(&self) -> Real {
        if self.ring_sectors == 0 {
            0.0
        } else {
            std::f64::consts::TAU / Real::from(self.ring_sectors)
        }
    }
}

/// The latest range readings of a vehicle, m: `None` where nothing is
/// within [`SensorConfig::max_range_m`] (or the sensor is not fitted).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Proximity {
    /// Simulated time of the readings, s (NaN before the first).
    pub time_s: Real,
    /// The downward rangefinder: distance straight down, m.
    pub down_m: Option<Real>,
    /// The forward rangefinder: distance along the body's forward axis, m.
    pub forward_m: Option<Real>,
    /// The ring, one reading a sector, sector 0 along the heading and the
    /// others clockwise ([`SensorConfig::ring_sectors`] of them), m.
    pub ring_m: Vec<Option<Real>>,
}

/// Another fleet vehicle within [`SensorConfig::adsb_range_m`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Traffic {
    /// Its fleet ID ([`AgentConfig::fleet_id`](super::AgentConfig::fleet_id), the MAVLink system ID).
    pub fleet_id: u32,
    /// Its position, local NED m.
    pub pos_ned_m: Vector3,
    /// Its velocity, NED m/s.
    pub vel_ned_mps: Vector3,
    /// Its course over ground when it moves faster than 0.5 m/s
    /// horizontally, else its heading, rad from north towards east.
    pub heading_rad: Real,
}
