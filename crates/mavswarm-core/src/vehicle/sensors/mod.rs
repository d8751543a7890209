//! The navigation sensors of a vehicle: GPS, barometer, IMU (gyro and
//! accelerometer), magnetometer and airspeed, with the noise, bias and
//! timing of [`SensorNoise`], the faults of [`SensorFaultMode`], and the
//! position estimate the autopilot flies on.
//!
//! - **GPS**: per axis, a first-order Gauss–Markov error (stationary σ
//!   `gps_bias_sigma_*`, correlation time `gps_bias_tau_s`) plus white
//!   noise (`gps_noise_*`), sampled at `gps_rate_hz`, released
//!   `gps_latency_s` later. eph/epv report the total σ.
//! - **Barometer**: altitude error = Gauss–Markov drift plus white noise,
//!   turned into pressure with the air's density (50 Hz).
//! - **IMU**: white noise of density N (σ = N·√rate per sample) plus a bias
//!   that random-walks with K·√Δt per sample (Allan angle/velocity random
//!   walk and rate random walk), at `imu_rate_hz`. The accelerometer reads
//!   the specific force (acceleration less gravity) in the body frame.
//! - **Magnetometer**: the earth field ([`EARTH_FIELD_NED_GAUSS`]) seen
//!   through the attitude rotated by a white heading error.
//! - **Estimate**: the truth plus the GPS's slowly varying error (an EKF
//!   follows it: it cannot tell it from motion) plus the GPS white noise
//!   low-passed with [`EKF_WHITE_TAU_S`]; the vertical from the barometer
//!   (PX4's default height source): its drift plus its low-passed noise.
//!
//! All randomness comes from the generator the world passes in (one
//! stream per agent, apart from the wind's). With exact figures and no
//! fault, no number is drawn and nothing reported changes.

use std::collections::VecDeque;

use rand::Rng;

use crate::math::{GRAVITY_MPS2, Real, UnitQuaternion, Vector3};
use crate::model::rigid_body::VelSample;
use crate::params::SensorNoise;

/// The earth magnetic field the magnetometer sees, NED, gauss (a
/// mid-latitude field without declination: 0.21 G north, 0.42 G down).
pub const EARTH_FIELD_NED_GAUSS: [Real; 3] = [0.21, 0.0, 0.42];
/// Time constant with which the estimate follows the GPS's white noise, s
/// (an EKF weighting GPS against the IMU).
pub const EKF_WHITE_TAU_S: Real = 1.0;
/// Without a usable GPS fix for this long the position is invalid, s
/// (a slow GPS at a fifth of 5 Hz still counts).
pub const POSITION_STALE_S: Real = 1.5;
/// The barometer's sample rate, Hz.
pub const BARO_RATE_HZ: Real = 50.0;
/// The extra latency of a [`SensorFaultMode::Delayed`] sensor, s.
pub const FAULT_DELAY_S: Real = 1.0;
/// A [`SensorFaultMode::Slow`] sensor delivers one sample in this many.
pub const FAULT_SLOW_FACTOR: Real = 5.0;
/// An [`SensorFaultMode::Intermittent`] sensor switches on or off after a
/// uniformly drawn time in this range, s.
pub const FAULT_INTERMITTENT_S: (Real, Real) = (0.5, 2.0);
/// The offset of a [`SensorFaultMode::Wrong`] GPS, NED m (20 m north).
pub const WRONG_GPS_NED_M: [Real; 3] = [20.0, 0.0, 0.0];
/// The offset of a wrong barometer, altitude m (reads 20 m high).
pub const WRONG_BARO_M: Real = 20.0;
/// The offset of a wrong gyro, rad/s per axis.
pub const WRONG_GYRO_RADPS: Real = 0.1;
/// The offset of a wrong accelerometer, m/s² per axis.
pub const WRONG_ACCEL_MPS2: Real = 1.0;
/// The heading offset of a wrong magnetometer, deg.
pub const WRONG_MAG_DEG: Real = 30.0;
/// The offset of a wrong airspeed sensor, m/s.
pub const WRONG_AIRSPEED_MPS: Real = -5.0;

/// A sensor of the vehicle, for [`SensorFaultMode`]s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorId {
    /// The gyroscopes.
    Gyro,
    /// The accelerometers.
    Accel,
    /// The magnetometer.
    Mag,
    /// The barometer.
    Baro,
    /// The GPS receiver.
    Gps,
    /// The airspeed sensor (differential pressure).
    Airspeed,
}

impl SensorId {
    /// Every sensor.
    pub const ALL: [Self; 6] = [
        Self::Gyro,
        Self::Accel,
        Self::Mag,
        Self::Baro,
        Self::Gps,
        Self::Airspeed,
    ];

    fn index(self) -> usize {
        self as usize
    }
}

/// What is wrong with a sensor: a fault type of [`crate::vehicle::faults`].
/// For a sensor, `Off` gives no data at all (a GPS: no fix), `Stuck` the
/// last value frozen, `Garbage` random values within the sensor's range,
/// `Wrong` a fixed offset (the `WRONG_*` constants), `Slow` one sample in
/// [`FAULT_SLOW_FACTOR`], `Delayed` [`FAULT_DELAY_S`] of extra latency, and
/// `Intermittent` data on and off at random ([`FAULT_INTERMITTENT_S`]).
pub use crate::vehicle::faults::FaultType as SensorFaultMode;

/// GPS fix types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GpsFix {
    /// No fix.
    NoFix,
    /// A 3D fix.
    Fix3d,
}

/// One GPS solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsReading {
    /// The position reported, NED from home, m.
    pub pos_ned_m: Vector3,
    /// The velocity reported, NED, m/s.
    pub vel_ned_mps: Vector3,
    /// Horizontal 1σ accuracy per axis, m.
    pub eph_m: Real,
    /// Vertical 1σ accuracy, m.
    pub epv_m: Real,
    /// The fix type.
    pub fix: GpsFix,
    /// Satellites used.
    pub satellites: u8,
}

/// What the sensors report now (None: no data from that sensor).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorReadings {
    /// The latest GPS solution.
    pub gps: Option<GpsReading>,
    /// Body rates, FRD, rad/s.
    pub gyro_frd_radps: Option<Vector3>,
    /// Specific force, FRD, m/s² (−9.81 on z at rest and level).
    pub accel_frd_mps2: Option<Vector3>,
    /// Magnetic field, FRD, gauss.
    pub mag_frd_gauss: Option<Vector3>,
    /// Static pressure, Pa.
    pub baro_pressure_pa: Option<Real>,
    /// Barometric altitude error (reading less truth), m.
    pub baro_error_m: Option<Real>,
    /// Airspeed, m/s.
    pub airspeed_mps: Option<Real>,
}

/// The true state the sensors measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorTruth {
    /// Simulated time, s.
    pub time_s: Real,
    /// Position, NED from home, m.
    pub pos_ned_m: Vector3,
    /// Velocity, NED, m/s.
    pub vel_ned_mps: Vector3,
    /// Attitude, body → NED.
    pub attitude: UnitQuaternion,
    /// Body rates, FRD, rad/s.
    pub rates_frd_radps: Vector3,
    /// Static pressure, Pa.
    pub pressure_pa: Real,
    /// Air density, kg/m³.
    pub density_kg_m3: Real,
    /// True airspeed, m/s.
    pub airspeed_mps: Real,
}

/// A GPS solution waiting out the latency.
#[derive(Debug, Clone, Copy)]
struct PendingFix {
    due_s: Real,
    fix: GpsReading,
}

/// The sensor state of one vehicle.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    noise: SensorNoise,
    gps: Channel<GpsReading>,
    gyro: Channel<Vector3>,
    accel: Channel<Vector3>,
    mag: Channel<Vector3>,
    baro: Channel<(Real, Real)>,
    airspeed: Channel<Real>,
    gps_next_s: Real,
    imu_next_s: Real,
    baro_next_s: Real,
    /// GPS slowly varying error, NED m.
    gps_bias_ned_m: Vector3,
    /// The GPS white noise low-passed as the estimate follows it, NED m.
    gps_white_lp_ned_m: Vector3,
    gps_pending: VecDeque<PendingFix>,
    baro_drift_m: Real,
    baro_white_lp_m: Real,
    gyro_bias_radps: Vector3,
    accel_bias_mps2: Vector3,
    /// The velocity and time of the previous IMU sample (for the specific
    /// force).
    prev_vel: Option<(Real, Vector3)>,
    accel_ned_mps2: Vector3,
    /// Exact sensors: the velocity samples of the two latest steps (the
    /// older first), from which [`SensorSuite::exact_readings`] computes
    /// the specific force when it is read.
    exact_vel: [Option<(Real, VelSample)>; 2],
    /// [`SensorSuite::is_modelled`], kept: noise or a latency at creation
    /// (the figures are fixed then), or any sensor's fault once (then the
    /// reports go through the models even with exact figures).
    modelled: bool,
    /// The estimate's error (estimate less truth), NED m.
    est_error_ned_m: Vector3,
}

impl SensorSuite {
    /// The sensors of a vehicle with the figures `noise`.
    pub fn new(noise: SensorNoise) -> Self {
        Self {
            noise,
            // The estimator starts with a position (from t = 0).
            gps: Channel {
                last_good_s: Some(0.0),
                ..Channel::default()
            },
            gyro: Channel::default(),
            accel: Channel::default(),
            mag: Channel::default(),
            baro: Channel::default(),
            airspeed: Channel::default(),
            gps_next_s: 0.0,
            imu_next_s: 0.0,
            baro_next_s: 0.0,
            gps_bias_ned_m: Vector3::zeros(),
            gps_white_lp_ned_m: Vector3::zeros(),
            gps_pending: VecDeque::new(),
            baro_drift_m: 0.0,
            baro_white_lp_m: 0.0,
            gyro_bias_radps: Vector3::zeros(),
            accel_bias_mps2: Vector3::zeros(),
            prev_vel: None,
            accel_ned_mps2: Vector3::zeros(),
            exact_vel: [None; 2],
            modelled: !noise.is_exact() || noise.gps_latency_s > 0.0,
            est_error_ned_m: Vector3::zeros(),
        }
    }

    /// The figures in force.
    pub fn noise(&self) -> &SensorNoise {
        &self.noise
    }

    /// True when the reports come from the models: noise configured, a
    /// latency, or a fault set once. Otherwise the vehicle reports its
    /// ground truth exactly (the default).
    pub fn is_modelled(&self) -> bool {
        self.modelled
    }

    /// The step of exact sensors at `time_s`: only the velocity sample, for
    /// the IMU's specific force ([`SensorSuite::exact_readings`] computes
    /// it from the two latest samples when it is read).
    pub fn step_exact(&mut self, time_s: Real, vel: VelSample) {
        match self.exact_vel[1] {
            Some((t1, _)) if time_s <= t1 => self.exact_vel[1] = Some((time_s, vel)),
            last => self.exact_vel = [last, Some((time_s, vel))],
        }
    }

    /// The acceleration over the latest step of exact sensors, NED m/s²
    /// (zero before two steps).
    fn exact_accel_ned_mps2(&self) -> Vector3 {
        match self.exact_vel {
            [Some((t0, v0)), Some((t1, v1))] => (v1.ned() - v0.ned()) / (t1 - t0),
            _ => Vector3::zeros(),
        }
    }

    /// Sets the fault mode of one sensor; `truth` is the vehicle's state
    /// now (what the models start from when a fault switches them on).
    pub fn set_fault(&mut self, id: SensorId, mode: SensorFaultMode, truth: &SensorTruth) {
        if mode != SensorFaultMode::Ok && !self.is_modelled() {
            // The models take over from the exact readings of now (once
            // the sensors were stepped).
            if let Some((t1, v1)) = self.exact_vel[1] {
                let r = self.exact_readings(truth);
                self.accel_ned_mps2 = self.exact_accel_ned_mps2();
                self.prev_vel = Some((t1, v1.ned()));
                self.gps.out = r.gps;
                self.gps.last_good_s = Some(truth.time_s);
                self.gyro.out = r.gyro_frd_radps;
                self.accel.out = r.accel_frd_mps2;
                self.mag.out = r.mag_frd_gauss;
                self.baro.out = r.baro_pressure_pa.map(|p| (p, 0.0));
                self.airspeed.out = r.airspeed_mps;
                self.gps_next_s = truth.time_s;
                self.imu_next_s = truth.time_s;
                self.baro_next_s = truth.time_s;
            }
        }
        if mode != SensorFaultMode::Ok {
            self.modelled = true;
        }
        match id {
            SensorId::Gyro => self.gyro.set_mode(mode),
            SensorId::Accel => self.accel.set_mode(mode),
            SensorId::Mag => self.mag.set_mode(mode),
            SensorId::Baro => self.baro.set_mode(mode),
            SensorId::Gps => self.gps.set_mode(mode),
            SensorId::Airspeed => self.airspeed.set_mode(mode),
        }
    }

    /// The fault mode of one sensor.
    pub fn fault(&self, id: SensorId) -> SensorFaultMode {
        [
            self.gyro.mode,
            self.accel.mode,
            self.mag.mode,
            self.baro.mode,
            self.gps.mode,
            self.airspeed.mode,
        ][id.index()]
    }

    /// True when the sensor delivers fresh data (not off, stuck or in an
    /// intermittent off spell; garbage and offsets are not detected).
    pub fn healthy(&self, id: SensorId) -> bool {
        match id {
            SensorId::Gyro => self.gyro.healthy(),
            SensorId::Accel => self.accel.healthy(),
            SensorId::Mag => self.mag.healthy(),
            SensorId::Baro => self.baro.healthy(),
            SensorId::Gps => self.gps.healthy() && self.gps.out.is_some(),
            SensorId::Airspeed => self.airspeed.healthy(),
        }
    }

    /// What the sensors report now.
    pub fn readings(&self) -> SensorReadings {
        SensorReadings {
            gps: self.gps.out,
            gyro_frd_radps: self.gyro.out,
            accel_frd_mps2: self.accel.out,
            mag_frd_gauss: self.mag.out,
            baro_pressure_pa: self.baro.out.map(|b| b.0),
            baro_error_m: self.baro.out.map(|b| b.1),
            airspeed_mps: self.airspeed.out,
        }
    }

    /// What exact sensors report of `truth` (the truth itself; the
    /// accelerometer the specific force of the latest step).
    pub fn exact_readings(&self, truth: &SensorTruth) -> SensorReadings {
        let f_ned = self.exact_accel_ned_mps2() - Vector3::new(0.0, 0.0, GRAVITY_MPS2);
        SensorReadings {
            gps: Some(GpsReading {
                pos_ned_m: truth.pos_ned_m,
                vel_ned_mps: truth.vel_ned_mps,
                eph_m: 0.0,
                epv_m: 0.0,
                fix: GpsFix::Fix3d,
                satellites: self.noise.gps_satellites.clamp(0.0, 255.0) as u8,
            }),
            gyro_frd_radps: Some(truth.rates_frd_radps),
            accel_frd_mps2: Some(truth.attitude.inverse_transform_vector(&f_ned)),
            mag_frd_gauss: Some(
                truth
                    .attitude
                    .inverse_transform_vector(&Vector3::from(EARTH_FIELD_NED_GAUSS)),
            ),
            baro_pressure_pa: Some(truth.pressure_pa),
            baro_error_m: Some(0.0),
            airspeed_mps: Some(truth.airspeed_mps),
        }
    }

    /// The estimate's error (estimate less truth), NED m.
    pub fn estimate_error_ned_m(&self) -> Vector3 {
        self.est_error_ned_m
    }

    /// True while the estimate has a position: a usable GPS fix (Ok, wrong,
    /// slow, delayed or in an on spell; garbage is rejected by the
    /// estimator) within [`POSITION_STALE_S`].
    pub fn position_valid(&self, now_s: Real) -> bool {
        self.gps.mode != SensorFaultMode::Garbage
            && self
                .gps
                .last_good_s
                .is_some_and(|t| now_s - t <= POSITION_STALE_S + 1e-9)
    }
}

mod channel;
mod step;

use channel::Channel;

#[cfg(test)]
mod tests;
