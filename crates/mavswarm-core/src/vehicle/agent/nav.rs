//! The agent's navigation sensors, its position estimate, the sensor
//! faults and the position-loss failsafe.

use super::Agent;
use super::core::TIME_EPS_S;
use crate::math::{Real, Vector3};
use crate::params::SensorNoise;
use crate::stream::LazyStream;
use crate::vehicle::sensors::{SensorFaultMode, SensorId, SensorReadings, SensorTruth};
use crate::vehicle::{FailsafeAction, FlightMode, Severity};

impl Agent {
    /// The step of exact sensors, which reads only the vehicle's own state
    /// (the velocity sample, see [`Agent::step_sensors`]), so it runs in the
    /// agent's chunk right after its step; false (nothing done) when the
    /// sensors are modelled, whose step waits for the tick's contacts. A
    /// second call at the same time replaces the sample.
    pub(crate) fn step_exact_sensors(&mut self) -> bool {
        if self.sensors.is_modelled() {
            return false;
        }
        // Only the velocity (no truth to build), as the body stores it
        // (rotated when read).
        let v = self.body.vel_sample();
        self.sensors.step_exact(self.core.time_s, v);
        true
    }

    /// Advances the sensors by one physics step of `dt_s` (the world's
    /// job, after the physics and the contacts, with the agent's own
    /// random stream) and updates the estimate the autopilot flies on.
    pub(crate) fn step_sensors(&mut self, rng: &mut LazyStream, dt_s: Real) {
        if self.step_exact_sensors() {
            return;
        }
        let truth = self.sensor_truth();
        self.sensors.step(&truth, dt_s, rng.rng());
        self.update_estimate();
    }

    fn sensor_truth(&self) -> SensorTruth {
        SensorTruth {
            time_s: self.core.time_s,
            pos_ned_m: self.pos_ned_m(),
            vel_ned_mps: self.vel_ned_mps(),
            attitude: self.attitude(),
            rates_frd_radps: self.rates_frd_radps(),
            pressure_pa: self.core.air.pressure_pa,
            density_kg_m3: self.core.air.density_kg_m3,
            airspeed_mps: self.airspeed_mps(),
        }
    }

    fn update_estimate(&mut self) {
        let err = self.sensors.estimate_error_ned_m();
        self.core.nav_error_ned_m = if err.iter().all(|v| v.is_finite()) {
            err
        } else {
            Vector3::zeros()
        };
        let valid = self.sensors.position_valid(self.core.time_s);
        if valid != self.core.position_valid {
            self.core.position_valid = valid;
            if valid {
                self.core.position_lost_since_s = None;
                self.core.position_failsafe_acted = false;
                self.core.text(Severity::Info, "Position regained");
            } else {
                self.core.position_lost_since_s = Some(self.core.time_s);
                self.core
                    .text(Severity::Critical, "Position estimate lost (no GPS)");
            }
        }
    }

    /// The position-loss failsafe: once the estimate has had no position
    /// for [`AgentConfig::position_loss_timeout_s`](super::AgentConfig),
    /// an armed aircraft in the air switches once to the action's mode (a
    /// multirotor descends without position control, as PX4's Descend and
    /// ArduPilot's LAND without GPS do; a fixed wing loiters), a ground
    /// vehicle stops.
    pub(super) fn step_position_loss(&mut self) {
        let Some(since) = self.core.position_lost_since_s else {
            return;
        };
        let action = self.core.config.position_loss_action;
        if self.core.position_failsafe_acted || action == FailsafeAction::Disabled {
            return;
        }
        if self.core.time_s - since + TIME_EPS_S < self.core.config.position_loss_timeout_s {
            return;
        }
        self.core.position_failsafe_acted = true;
        let flying = !self.core.landed || !self.kind().is_aircraft();
        if !self.core.armed || !flying {
            return;
        }
        let target = self.kind().position_loss_mode(action);
        if self.core.mode == target || self.core.mode == FlightMode::Land {
            return;
        }
        self.core
            .text(Severity::Critical, "Failsafe: no position, descending");
        self.enter(target);
    }

    /// Sets the fault of one sensor (the hook of MAV_CMD_INJECT_FAILURE):
    /// [`SensorFaultMode::Ok`] repairs it. Works with exact sensors too
    /// (the reports then come from the sensor models, still exact while
    /// working). Faults draw from the agent's seeded stream
    /// (deterministic).
    pub fn set_sensor_fault(&mut self, id: SensorId, mode: SensorFaultMode) {
        let truth = self.sensor_truth();
        self.sensors.set_fault(id, mode, &truth);
    }

    /// The fault mode of one sensor.
    pub fn sensor_fault(&self, id: SensorId) -> SensorFaultMode {
        self.sensors.fault(id)
    }

    /// True when the sensor delivers fresh data (for SYS_STATUS health).
    pub fn sensor_healthy(&self, id: SensorId) -> bool {
        !self.sensors.is_modelled() || self.sensors.healthy(id)
    }

    /// What the sensors report now (the IMU from the first physics step on;
    /// with exact sensors and no fault, the truth).
    pub fn sensor_readings(&self) -> SensorReadings {
        if self.sensors.is_modelled() {
            self.sensors.readings()
        } else {
            self.sensors.exact_readings(&self.sensor_truth())
        }
    }

    /// True when the reports come from the sensor models (noise
    /// configured, a GPS latency, or a fault set once); false: the vehicle
    /// reports its ground truth exactly.
    pub fn sensors_modelled(&self) -> bool {
        self.sensors.is_modelled()
    }

    /// The sensor figures of this vehicle (its params' `[sensors]`).
    pub fn sensor_noise(&self) -> &SensorNoise {
        self.sensors.noise()
    }

    /// The position the autopilot believes, NED m: the truth plus the
    /// estimate's error (the truth with exact sensors).
    pub fn estimate_pos_ned_m(&self) -> Vector3 {
        self.pos_ned_m() + self.core.nav_error_ned_m
    }

    /// True while the estimate has a position (always with exact sensors
    /// and no GPS fault).
    pub fn position_valid(&self) -> bool {
        self.core.position_valid
    }
}
