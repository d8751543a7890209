//! The `[sensors]` table of a params file: the noise, bias and timing of
//! the vehicle's navigation sensors (GPS, barometer, IMU, magnetometer).
//!
//! Not to be confused with the scenario's per-fleet range sensors
//! (`rangefinder_down`, `proximity_ring_sectors` …), which say what a
//! vehicle can see around it; this table says how well it knows where it
//! is. Every key is optional; with no key and no preset the sensors are
//! exact (the reports are the ground truth, as before the table existed).
//!
//! ```toml
//! [sensors]
//! preset = "typical"       # "none" (default) | "typical": fills the keys not given
//! gps_bias_sigma_h_m = 1.0 # override one figure of the preset
//! ```

use serde::{Deserialize, Serialize};

use crate::math::Real;
use crate::params::check::ParamError;

/// The sensor presets (`sensors.preset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorPreset {
    /// Exact sensors (every figure 0 unless given).
    #[default]
    None,
    /// A typical small drone: u-blox M8/M9-class GPS, MS5611-class
    /// barometer, ICM-20602/MPU-6000-class IMU, HMC5883/IST8310-class
    /// magnetometer (see [`SensorNoise::TYPICAL`] for the figures and
    /// their sources).
    Typical,
}

/// The `[sensors]` table as written: every figure optional, taken from
/// the preset when not given. See [`SensorNoise`] for the meaning of each
/// key.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorNoiseParams {
    /// The preset the keys not given come from.
    #[serde(default, skip_serializing_if = "is_none_preset")]
    pub preset: SensorPreset,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// GPS slowly varying error σ per horizontal axis, m.
    pub gps_bias_sigma_h_m: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// GPS slowly varying error σ vertical, m.
    pub gps_bias_sigma_v_m: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Correlation time of the GPS slowly varying error, s.
    pub gps_bias_tau_s: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// GPS white noise σ per horizontal axis, m.
    pub gps_noise_h_m: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// GPS white noise σ vertical, m.
    pub gps_noise_v_m: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// GPS solution rate, Hz.
    pub gps_rate_hz: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// GPS latency, s.
    pub gps_latency_s: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Satellites used with a good fix.
    pub gps_satellites: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Barometric altitude white noise σ, m.
    pub baro_noise_m: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Barometric drift σ, m.
    pub baro_drift_sigma_m: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Correlation time of the barometric drift, s.
    pub baro_drift_tau_s: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Gyro noise density, rad/s/√Hz.
    pub gyro_noise_density_radps_per_sqrt_hz: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Gyro bias random walk, rad/s²/√Hz.
    pub gyro_bias_walk_radps2_per_sqrt_hz: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Accelerometer noise density, m/s²/√Hz.
    pub accel_noise_density_mps2_per_sqrt_hz: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub accel_bias_walk_mps3_per_sqrt_hz: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// IMU sample rate, Hz.
    pub imu_rate_hz: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Magnetometer heading noise σ, deg.
    pub mag_heading_noise_deg: Option<Real>,
}

fn is_none_preset(p: &SensorPreset) -> bool {
    *p == SensorPreset::None
}

/// The resolved sensor figures (preset plus the keys given). All
/// standard deviations are 1σ per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    /// GPS slowly varying error (first-order Gauss–Markov), stationary σ per
    /// horizontal axis, m (`gps_bias_sigma_h_m`).
    pub gps_bias_sigma_h_m: Real,
    /// The same, vertical, m (`gps_bias_sigma_v_m`).
    pub gps_bias_sigma_v_m: Real,
    /// Correlation time of the GPS slowly varying error, s
    /// (`gps_bias_tau_s`).
    pub gps_bias_tau_s: Real,
    /// GPS white noise per horizontal axis, σ m (`gps_noise_h_m`).
    pub gps_noise_h_m: Real,
    /// GPS white noise vertical, σ m (`gps_noise_v_m`).
    pub gps_noise_v_m: Real,
    /// GPS solution rate, Hz (`gps_rate_hz`).
    pub gps_rate_hz: Real,
    /// GPS latency: a fix describes the vehicle this long ago, s
    /// (`gps_latency_s`).
    pub gps_latency_s: Real,
    /// Satellites used while the fix is good (`gps_satellites`).
    pub gps_satellites: Real,
    /// Barometric altitude white noise, σ m (`baro_noise_m`).
    pub baro_noise_m: Real,
    /// Barometric drift (first-order Gauss–Markov), stationary σ, m
    /// (`baro_drift_sigma_m`).
    pub baro_drift_sigma_m: Real,
    /// Correlation time of the barometric drift, s (`baro_drift_tau_s`).
    pub baro_drift_tau_s: Real,
    /// Gyro white noise density (Allan angle random walk N),
    /// rad/s/√Hz: a sample at `imu_rate_hz` has σ = N·√rate.
    pub gyro_noise_density_radps_per_sqrt_hz: Real,
    /// Gyro bias random walk (Allan rate random walk K), rad/s²/√Hz.
    pub gyro_bias_walk_radps2_per_sqrt_hz: Real,
    /// Accelerometer white noise density (velocity random walk),
    /// m/s²/√Hz.
    pub accel_noise_density_mps2_per_sqrt_hz: Real,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub accel_bias_walk_mps3_per_sqrt_hz: Real,
    /// IMU sample rate, Hz (at most the physics rate; samples are held
    /// between).
    pub imu_rate_hz: Real,
    /// Magnetometer heading noise, σ deg.
    pub mag_heading_noise_deg: Real,
}

impl SensorNoise {
    /// Exact sensors: no noise, GPS at 5 Hz without latency, 14
    /// satellites, IMU at 250 Hz.
    pub const EXACT: Self = Self {
        gps_bias_sigma_h_m: 0.0,
        gps_bias_sigma_v_m: 0.0,
        gps_bias_tau_s: 60.0,
        gps_noise_h_m: 0.0,
        gps_noise_v_m: 0.0,
        gps_rate_hz: 5.0,
        gps_latency_s: 0.0,
        gps_satellites: 14.0,
        baro_noise_m: 0.0,
        baro_drift_sigma_m: 0.0,
        baro_drift_tau_s: 300.0,
        gyro_noise_density_radps_per_sqrt_hz: 0.0,
        gyro_bias_walk_radps2_per_sqrt_hz: 0.0,
        accel_noise_density_mps2_per_sqrt_hz: 0.0,
        accel_bias_walk_mps3_per_sqrt_hz: 0.0,
        imu_rate_hz: 250.0,
        mag_heading_noise_deg: 0.0,
    };

    /// `preset = "typical"`, a small drone. Sources:
    /// - GPS: u-blox NEO-M8N datasheet (UBX-15031086), 2.5 m CEP
    ///   horizontal → about 1.2 m per axis in all, taken as 1.0 m slowly
    ///   varying (correlation time 60 s, as the PX4 Gazebo GPS plugin's
    ///   `gpsCorrelationTime`) plus 0.3 m white; vertical about twice
    ///   that; 5 Hz; 0.11 s latency (PX4 `EKF2_GPS_DELAY` default 110 ms).
    /// - Barometer: MS5611 (TE datasheet) 0.012 mbar RMS at OSR 4096 ≈
    ///   0.1 m, taken as 0.5 m with prop wash; drift 0.5 m over 5 min.
    /// - IMU: ICM-20602 (TDK DS-000176) gyro 0.004 °/s/√Hz = 7.0e-5
    ///   rad/s/√Hz and accelerometer 100 µg/√Hz = 9.8e-4 m/s²/√Hz; bias
    ///   random walk as the PX4 Gazebo IMU plugin defaults (3.9e-5
    ///   rad/s²/√Hz, 6e-3 m/s³/√Hz); 250 Hz.
    /// - Magnetometer: 1° heading σ (HMC5883L datasheet "1 to 2 degree
    ///   compass heading accuracy").
    pub const TYPICAL: Self = Self {
        gps_bias_sigma_h_m: 1.0,
        gps_bias_sigma_v_m: 2.0,
        gps_bias_tau_s: 60.0,
        gps_noise_h_m: 0.3,
        gps_noise_v_m: 0.6,
        gps_rate_hz: 5.0,
        gps_latency_s: 0.11,
        gps_satellites: 14.0,
        baro_noise_m: 0.5,
        baro_drift_sigma_m: 0.5,
        baro_drift_tau_s: 300.0,
        gyro_noise_density_radps_per_sqrt_hz: 7.0e-5,
        gyro_bias_walk_radps2_per_sqrt_hz: 3.9e-5,
        accel_noise_density_mps2_per_sqrt_hz: 9.8e-4,
        accel_bias_walk_mps3_per_sqrt_hz: 6.0e-3,
        imu_rate_hz: 250.0,
        mag_heading_noise_deg: 1.0,
    };

    /// Total GPS error σ per horizontal axis (slowly varying and white), m:
    /// what eph and h_acc report.
    pub fn gps_sigma_h_m(&self) -> Real {
        self.gps_bias_sigma_h_m.hypot(self.gps_noise_h_m)
    }

    /// Total GPS error σ vertical, m: what epv and v_acc report.
    pub fn gps_sigma_v_m(&self) -> Real {
        self.gps_bias_sigma_v_m.hypot(self.gps_noise_v_m)
    }

    /// True when every noise figure is zero (the sensors report the truth,
    /// possibly late or slow).
    pub fn is_exact(&self) -> bool {
        [
            self.gps_bias_sigma_h_m,
            self.gps_bias_sigma_v_m,
            self.gps_noise_h_m,
            self.gps_noise_v_m,
            self.baro_noise_m,
            self.baro_drift_sigma_m,
            self.gyro_noise_density_radps_per_sqrt_hz,
            self.gyro_bias_walk_radps2_per_sqrt_hz,
            self.accel_noise_density_mps2_per_sqrt_hz,
            self.accel_bias_walk_mps3_per_sqrt_hz,
            self.mag_heading_noise_deg,
        ]
        .iter()
        .all(|&v| v == 0.0)
    }
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self::EXACT
    }
}

impl SensorNoiseParams {
    /// True when the table is absent or empty (the sensors are exact and
    /// the table is not listed among the params).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    /// The figures in force: each key given, else the preset's.
    pub fn resolve(&self) -> SensorNoise {
        let base = match self.preset {
            SensorPreset::None => SensorNoise::EXACT,
            SensorPreset::Typical => SensorNoise::TYPICAL,
        };
        let pick = |v: Option<Real>, d: Real| v.unwrap_or(d);
        SensorNoise {
            gps_bias_sigma_h_m: pick(self.gps_bias_sigma_h_m, base.gps_bias_sigma_h_m),
            gps_bias_sigma_v_m: pick(self.gps_bias_sigma_v_m, base.gps_bias_sigma_v_m),
            gps_bias_tau_s: pick(self.gps_bias_tau_s, base.gps_bias_tau_s),
            gps_noise_h_m: pick(self.gps_noise_h_m, base.gps_noise_h_m),
            gps_noise_v_m: pick(self.gps_noise_v_m, base.gps_noise_v_m),
            gps_rate_hz: pick(self.gps_rate_hz, base.gps_rate_hz),
            gps_latency_s: pick(self.gps_latency_s, base.gps_latency_s),
            gps_satellites: pick(self.gps_satellites, base.gps_satellites),
            baro_noise_m: pick(self.baro_noise_m, base.baro_noise_m),
            baro_drift_sigma_m: pick(self.baro_drift_sigma_m, base.baro_drift_sigma_m),
            baro_drift_tau_s: pick(self.baro_drift_tau_s, base.baro_drift_tau_s),
            gyro_noise_density_radps_per_sqrt_hz: pick(
                self.gyro_noise_density_radps_per_sqrt_hz,
                base.gyro_noise_density_radps_per_sqrt_hz,
            ),
            gyro_bias_walk_radps2_per_sqrt_hz: pick(
                self.gyro_bias_walk_radps2_per_sqrt_hz,
                base.gyro_bias_walk_radps2_per_sqrt_hz,
            ),
            accel_noise_density_mps2_per_sqrt_hz: pick(
                self.accel_noise_density_mps2_per_sqrt_hz,
                base.accel_noise_density_mps2_per_sqrt_hz,
            ),
            accel_bias_walk_mps3_per_sqrt_hz: pick(
                self.accel_bias_walk_mps3_per_sqrt_hz,
                base.accel_bias_walk_mps3_per_sqrt_hz,
            ),
            imu_rate_hz: pick(self.imu_rate_hz, base.imu_rate_hz),
            mag_heading_noise_deg: pick(self.mag_heading_noise_deg, base.mag_heading_noise_deg),
        }
    }

    /// Checks the whole-number key (`gps_satellites`); the ranges of the
    /// others are checked with the schema's ([`SENSOR_RANGES`] ).
    ///
    /// # Errors
    /// [`ParamError`] naming the key under `prefix`.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        if let Some(n) = self.gps_satellites
            && n.fract() != 0.0
        {
            return Err(ParamError::new(
                crate::params::check::join(prefix, "sensors.gps_satellites"),
                format!("expected a whole number of satellites, got {n}"),
            ));
        }
        Ok(())
    }
}

use crate::params::ranges::Range;

const fn r(key: &'static str, unit: &'static str, min: Real, max: Real) -> Range {
    Range {
        key,
        unit,
        min,
        max,
    }
}

/// The ranges of the `[sensors]` keys (shared by every schema).
pub const SENSOR_RANGES: &[Range] = &[
    r("sensors.gps_bias_sigma_h_m", "m", 0.0, 100.0),
    r("sensors.gps_bias_sigma_v_m", "m", 0.0, 100.0),
    r("sensors.gps_bias_tau_s", "s", 0.1, 3600.0),
    r("sensors.gps_noise_h_m", "m", 0.0, 100.0),
    r("sensors.gps_noise_v_m", "m", 0.0, 100.0),
    r("sensors.gps_rate_hz", "Hz", 0.2, 50.0),
    r("sensors.gps_latency_s", "s", 0.0, 2.0),
    r("sensors.gps_satellites", "-", 4.0, 60.0),
    r("sensors.baro_noise_m", "m", 0.0, 50.0),
    r("sensors.baro_drift_sigma_m", "m", 0.0, 100.0),
    r("sensors.baro_drift_tau_s", "s", 0.1, 36_000.0),
    r(
        "sensors.gyro_noise_density_radps_per_sqrt_hz",
        "rad/s/√Hz",
        0.0,
        0.1,
    ),
    r(
        "sensors.gyro_bias_walk_radps2_per_sqrt_hz",
        "rad/s²/√Hz",
        0.0,
        0.01,
    ),
    r(
        "sensors.accel_noise_density_mps2_per_sqrt_hz",
        "m/s²/√Hz",
        0.0,
        1.0,
    ),
    r(
        "sensors.accel_bias_walk_mps3_per_sqrt_hz",
        "m/s³/√Hz",
        0.0,
        0.1,
    ),
    r("sensors.imu_rate_hz", "Hz", 10.0, 1000.0),
    r("sensors.mag_heading_noise_deg", "deg", 0.0, 30.0),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_override_the_preset_and_an_empty_table_is_exact() {
        assert!(SensorNoiseParams::default().resolve().is_exact());
        let p = SensorNoiseParams {
            preset: SensorPreset::Typical,
            gps_noise_h_m: Some(2.0),
            ..SensorNoiseParams::default()
        };
        let n = p.resolve();
        assert_eq!(n.gps_noise_h_m, 2.0);
        assert_eq!(
            n.gps_bias_sigma_h_m,
            SensorNoise::TYPICAL.gps_bias_sigma_h_m
        );
        assert!(!n.is_exact());
        assert!((SensorNoise::TYPICAL.gps_sigma_h_m() - 1.044).abs() < 1e-3);
    }
}
