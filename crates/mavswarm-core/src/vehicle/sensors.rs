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
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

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

/// One sensor's fault handling around its samples of type `T`.
#[derive(Debug, Clone)]
struct Channel<T> {
    mode: SensorFaultMode,
    /// What the sensor reports now.
    out: Option<T>,
    /// The time of the latest good (Ok, Wrong, Slow, Delayed, on) sample, s.
    last_good_s: Option<Real>,
    /// Samples waiting out a Delayed fault: (due time, sample).
    delayed: VecDeque<(Real, T)>,
    /// Samples a Slow fault skips before the next.
    slow_skip: u32,
    /// Intermittent: on now, and when it switches.
    on: bool,
    toggle_s: Real,
}

impl<T> Default for Channel<T> {
    fn default() -> Self {
        Self {
            mode: SensorFaultMode::Ok,
            out: None,
            last_good_s: None,
            delayed: VecDeque::new(),
            slow_skip: 0,
            on: true,
            toggle_s: Real::NEG_INFINITY,
        }
    }
}

impl<T: Copy> Channel<T> {
    fn set_mode(&mut self, mode: SensorFaultMode) {
        if mode != self.mode {
            self.mode = mode;
            self.delayed.clear();
            self.slow_skip = 0;
            self.on = true;
            self.toggle_s = Real::NEG_INFINITY;
        }
    }

    /// Feeds a new sample taken at `t`; `garbage` draws a random one and
    /// `wrong` offsets one.
    fn feed(
        &mut self,
        t: Real,
        sample: T,
        rng: &mut ChaCha8Rng,
        garbage: impl FnOnce(&mut ChaCha8Rng) -> T,
        wrong: impl FnOnce(T) -> T,
    ) {
        use SensorFaultMode as M;
        let good = |c: &mut Self, v: T| {
            c.out = Some(v);
            c.last_good_s = Some(t);
        };
        match self.mode {
            M::Ok => good(self, sample),
            M::Off => self.out = None,
            M::Stuck => {}
            M::Garbage => self.out = Some(garbage(rng)),
            M::Wrong => good(self, wrong(sample)),
            M::Slow => {
                if self.slow_skip == 0 {
                    good(self, sample);
                    self.slow_skip = FAULT_SLOW_FACTOR as u32 - 1;
                } else {
                    self.slow_skip -= 1;
                }
            }
            M::Delayed => {
                self.delayed.push_back((t + FAULT_DELAY_S, sample));
                while let Some(&(due, v)) = self.delayed.front() {
                    if due > t + 1e-9 {
                        break;
                    }
                    self.delayed.pop_front();
                    good(self, v);
                }
            }
            M::Intermittent => {
                if t >= self.toggle_s {
                    if self.toggle_s.is_finite() {
                        self.on = !self.on;
                    }
                    let (lo, hi) = FAULT_INTERMITTENT_S;
                    self.toggle_s = t + rng.random_range(lo..hi);
                }
                if self.on {
                    good(self, sample);
                } else {
                    self.out = None;
                }
            }
        }
    }

    /// True when the sensor is healthy as an autopilot sees it: data that
    /// keeps coming (not off, stuck, or in an off spell).
    fn healthy(&self) -> bool {
        match self.mode {
            SensorFaultMode::Off | SensorFaultMode::Stuck => false,
            SensorFaultMode::Intermittent => self.on,
            _ => true,
        }
    }
}

/// A first-order Gauss–Markov process of stationary σ `sigma` and
/// correlation time `tau_s`, advanced by `dt_s`.
fn gauss_markov(x: &mut Real, sigma: Real, tau_s: Real, dt_s: Real, rng: &mut ChaCha8Rng) {
    if sigma == 0.0 {
        *x = 0.0;
        return;
    }
    let phi = (-dt_s / tau_s).exp();
    *x = phi * *x + sigma * (1.0 - phi * phi).sqrt() * normal(rng);
}

fn normal(rng: &mut ChaCha8Rng) -> Real {
    rng.sample(StandardNormal)
}

/// Three normal numbers scaled by `sigma` (none drawn when it is 0).
fn normal3(rng: &mut ChaCha8Rng, sigma: Real) -> Vector3 {
    if sigma == 0.0 {
        return Vector3::zeros();
    }
    Vector3::new(normal(rng), normal(rng), normal(rng)) * sigma
}

fn uniform3(rng: &mut ChaCha8Rng, half: Real) -> Vector3 {
    Vector3::new(
        rng.random_range(-half..half),
        rng.random_range(-half..half),
        rng.random_range(-half..half),
    )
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

    /// Advances the sensors to `truth.time_s` (one physics step of `dt_s`
    /// since the last call).
    pub fn step(&mut self, truth: &SensorTruth, dt_s: Real, rng: &mut ChaCha8Rng) {
        let t = truth.time_s;
        let n = self.noise;
        if !self.is_modelled() {
            self.step_exact(t, VelSample::Ned(truth.vel_ned_mps));
            return;
        }
        // Accelerometer truth: the acceleration over the last IMU interval.
        if t + 1e-9 >= self.imu_next_s {
            let period = (1.0 / n.imu_rate_hz).max(dt_s);
            if let Some((t0, v0)) = self.prev_vel
                && t > t0
            {
                self.accel_ned_mps2 = (truth.vel_ned_mps - v0) / (t - t0);
            }
            self.prev_vel = Some((t, truth.vel_ned_mps));
            self.imu_next_s = (self.imu_next_s + period).max(t + 0.5 * dt_s);
            self.step_imu(truth, period, rng);
        }
        if t + 1e-9 >= self.baro_next_s {
            let period = (1.0 / BARO_RATE_HZ).max(dt_s);
            self.baro_next_s = (self.baro_next_s + period).max(t + 0.5 * dt_s);
            self.step_baro(truth, period, rng);
        }
        if t + 1e-9 >= self.gps_next_s {
            let period = (1.0 / n.gps_rate_hz).max(dt_s);
            self.gps_next_s = (self.gps_next_s + period).max(t + 0.5 * dt_s);
            self.sample_gps(truth, period, rng);
        }
        // Release the fixes whose latency has passed.
        while let Some(p) = self.gps_pending.front().copied() {
            if p.due_s > t + 1e-9 {
                break;
            }
            self.gps_pending.pop_front();
            let wrong = |mut f: GpsReading| {
                f.pos_ned_m += Vector3::from(WRONG_GPS_NED_M);
                f
            };
            let garbage = |r: &mut ChaCha8Rng| GpsReading {
                pos_ned_m: p.fix.pos_ned_m + uniform3(r, 1000.0),
                vel_ned_mps: uniform3(r, 30.0),
                ..p.fix
            };
            self.gps.feed(t, p.fix, rng, garbage, wrong);
        }
        self.update_estimate(t);
    }

    fn step_imu(&mut self, truth: &SensorTruth, period_s: Real, rng: &mut ChaCha8Rng) {
        let n = self.noise;
        let t = truth.time_s;
        let rate = 1.0 / period_s;
        // Bias random walk, then white noise.
        self.gyro_bias_radps += normal3(rng, n.gyro_bias_walk_radps2_per_sqrt_hz * period_s.sqrt());
        self.accel_bias_mps2 += normal3(rng, n.accel_bias_walk_mps3_per_sqrt_hz * period_s.sqrt());
        let gyro = truth.rates_frd_radps
            + self.gyro_bias_radps
            + normal3(rng, n.gyro_noise_density_radps_per_sqrt_hz * rate.sqrt());
        let f_ned = self.accel_ned_mps2 - Vector3::new(0.0, 0.0, GRAVITY_MPS2);
        let accel = truth.attitude.inverse_transform_vector(&f_ned)
            + self.accel_bias_mps2
            + normal3(rng, n.accel_noise_density_mps2_per_sqrt_hz * rate.sqrt());
        let dpsi = if n.mag_heading_noise_deg == 0.0 {
            0.0
        } else {
            n.mag_heading_noise_deg.to_radians() * normal(rng)
        };
        let field = Vector3::from(EARTH_FIELD_NED_GAUSS);
        let mag_of = |q: &UnitQuaternion, dpsi: Real| {
            let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, dpsi) * q;
            rot.inverse_transform_vector(&field)
        };
        let mag = mag_of(&truth.attitude, dpsi);
        let att = truth.attitude;
        self.gyro.feed(
            t,
            gyro,
            rng,
            |r| uniform3(r, 2000.0_f64.to_radians()),
            |v| v + Vector3::repeat(WRONG_GYRO_RADPS),
        );
        self.accel.feed(
            t,
            accel,
            rng,
            |r| uniform3(r, 16.0 * GRAVITY_MPS2),
            |v| v + Vector3::repeat(WRONG_ACCEL_MPS2),
        );
        self.mag.feed(
            t,
            mag,
            rng,
            |r| uniform3(r, 0.6),
            |_| mag_of(&att, dpsi + WRONG_MAG_DEG.to_radians()),
        );
        self.airspeed.feed(
            t,
            truth.airspeed_mps,
            rng,
            |r| r.random_range(0.0..60.0),
            |v| (v + WRONG_AIRSPEED_MPS).max(0.0),
        );
    }

    fn step_baro(&mut self, truth: &SensorTruth, period_s: Real, rng: &mut ChaCha8Rng) {
        let n = self.noise;
        gauss_markov(
            &mut self.baro_drift_m,
            n.baro_drift_sigma_m,
            n.baro_drift_tau_s,
            period_s,
            rng,
        );
        let white = if n.baro_noise_m == 0.0 {
            0.0
        } else {
            n.baro_noise_m * normal(rng)
        };
        let a = 1.0 - (-period_s / EKF_WHITE_TAU_S).exp();
        self.baro_white_lp_m += a * (white - self.baro_white_lp_m);
        let err = self.baro_drift_m + white;
        let rho_g = truth.density_kg_m3 * GRAVITY_MPS2;
        let p = |e: Real| truth.pressure_pa - rho_g * e;
        self.baro.feed(
            truth.time_s,
            (p(err), err),
            rng,
            |r| {
                let e = r.random_range(-500.0..500.0);
                (p(e), e)
            },
            |_| (p(err + WRONG_BARO_M), err + WRONG_BARO_M),
        );
    }

    fn sample_gps(&mut self, truth: &SensorTruth, period_s: Real, rng: &mut ChaCha8Rng) {
        let n = self.noise;
        let b = &mut self.gps_bias_ned_m;
        for (i, sigma) in [
            n.gps_bias_sigma_h_m,
            n.gps_bias_sigma_h_m,
            n.gps_bias_sigma_v_m,
        ]
        .into_iter()
        .enumerate()
        {
            gauss_markov(&mut b[i], sigma, n.gps_bias_tau_s, period_s, rng);
        }
        let white = Vector3::new(n.gps_noise_h_m, n.gps_noise_h_m, n.gps_noise_v_m);
        let w = if white == Vector3::zeros() {
            Vector3::zeros()
        } else {
            Vector3::new(normal(rng), normal(rng), normal(rng)).component_mul(&white)
        };
        let a = 1.0 - (-period_s / EKF_WHITE_TAU_S).exp();
        self.gps_white_lp_ned_m += (w - self.gps_white_lp_ned_m) * a;
        let fix = GpsReading {
            pos_ned_m: truth.pos_ned_m + *b + w,
            vel_ned_mps: truth.vel_ned_mps,
            eph_m: n.gps_sigma_h_m(),
            epv_m: n.gps_sigma_v_m(),
            fix: GpsFix::Fix3d,
            satellites: n.gps_satellites.clamp(0.0, 255.0) as u8,
        };
        self.gps_pending.push_back(PendingFix {
            due_s: truth.time_s + n.gps_latency_s,
            fix,
        });
    }

    /// The estimate's error: horizontally the GPS's slowly varying error
    /// and low-passed noise (plus a wrong GPS's offset) while the GPS is
    /// usable, frozen otherwise; vertically the barometer's drift and
    /// low-passed noise, or the GPS's while the barometer is unusable.
    fn update_estimate(&mut self, t: Real) {
        let gps_ok = self.position_valid(t) && self.gps.out.is_some();
        if gps_ok {
            let mut e = self.gps_bias_ned_m + self.gps_white_lp_ned_m;
            if self.gps.mode == SensorFaultMode::Wrong {
                e += Vector3::from(WRONG_GPS_NED_M);
            }
            self.est_error_ned_m.x = e.x;
            self.est_error_ned_m.y = e.y;
            self.est_error_ned_m.z = e.z;
        }
        let baro_ok = self.baro.healthy() && self.baro.mode != SensorFaultMode::Garbage;
        if baro_ok {
            let wrong = if self.baro.mode == SensorFaultMode::Wrong {
                WRONG_BARO_M
            } else {
                0.0
            };
            // A baro reading high puts the estimate higher (more negative down).
            self.est_error_ned_m.z = -(self.baro_drift_m + self.baro_white_lp_m + wrong);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn truth(t: Real) -> SensorTruth {
        SensorTruth {
            time_s: t,
            pos_ned_m: Vector3::new(1.0, 2.0, -10.0),
            vel_ned_mps: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rates_frd_radps: Vector3::zeros(),
            pressure_pa: 101_000.0,
            density_kg_m3: 1.2,
            airspeed_mps: 0.0,
        }
    }

    #[test]
    fn exact_sensors_report_the_truth_and_draw_nothing() {
        let mut s = SensorSuite::new(SensorNoise::EXACT);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let before = rng.clone();
        for k in 1..=500 {
            s.step(&truth(k as Real * 0.004), 0.004, &mut rng);
        }
        assert_eq!(rng, before, "no draw");
        let r = s.exact_readings(&truth(2.0));
        assert_eq!(r.gps.expect("fix").pos_ned_m, truth(0.0).pos_ned_m);
        assert_eq!(
            r.accel_frd_mps2,
            Some(Vector3::new(0.0, 0.0, -GRAVITY_MPS2))
        );
        assert_eq!(s.estimate_error_ned_m(), Vector3::zeros());
        assert!(!s.is_modelled());
    }

    #[test]
    fn a_gps_off_loses_the_fix_and_then_the_position() {
        let mut s = SensorSuite::new(SensorNoise::EXACT);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for k in 1..=250 {
            s.step(&truth(k as Real * 0.004), 0.004, &mut rng);
        }
        assert!(s.position_valid(1.0));
        s.set_fault(SensorId::Gps, SensorFaultMode::Off, &truth(1.0));
        for k in 251..=500 {
            s.step(&truth(k as Real * 0.004), 0.004, &mut rng);
        }
        assert!(s.readings().gps.is_none());
        assert!(!s.healthy(SensorId::Gps));
        assert!(s.position_valid(2.0), "within the stale limit");
        assert!(!s.position_valid(2.0 + POSITION_STALE_S));
    }
}
