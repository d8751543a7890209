//! The sensors' step: the IMU, barometer and GPS sampled at their rates
//! with their noise and faults, and the position estimate updated.

use rand_chacha::ChaCha8Rng;

use super::channel::{gauss_markov, normal, normal3, uniform3};
use super::*;

impl SensorSuite {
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
