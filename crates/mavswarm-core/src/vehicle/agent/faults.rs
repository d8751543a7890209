//! Faults on an agent: injecting and clearing them, and the motor-failure
//! detector that acts on one (PX4 COM_ACT_FAIL_ACT).

use super::Agent;
use super::config::Event;
use crate::math::Real;
use crate::vehicle::faults::{FaultEntry, FaultRefusal, FaultType, FaultUnit, Faults};
use crate::vehicle::{FlightMode, Outcome, Severity};

/// How long a motor must be off before the failure detector reports it, s
/// (PX4's actuator-failure detection needs a few hundred ms of a current
/// or thrust mismatch).
pub const MOTOR_FAILURE_DETECT_S: Real = 0.3;

/// The sensor model behind a sensor fault unit.
fn sensor_id(unit: FaultUnit) -> Option<crate::vehicle::sensors::SensorId> {
    use crate::vehicle::sensors::SensorId;
    Some(match unit {
        FaultUnit::Gyro => SensorId::Gyro,
        FaultUnit::Accel => SensorId::Accel,
        FaultUnit::Mag => SensorId::Mag,
        FaultUnit::Baro => SensorId::Baro,
        FaultUnit::Gps => SensorId::Gps,
        FaultUnit::Airspeed => SensorId::Airspeed,
        _ => return None,
    })
}

impl Agent {
    /// The faults active now.
    pub fn faults(&self) -> &Faults {
        &self.core.faults
    }

    /// Injects (or, with [`FaultType::Ok`], clears) a fault, after
    /// checking that this vehicle has the unit and instance and that the
    /// unit can fail this way. The event and a STATUSTEXT tell the
    /// operator.
    ///
    /// # Errors
    /// [`FaultRefusal`] when the vehicle cannot have this fault (nothing
    /// changes).
    pub fn inject_fault(&mut self, f: FaultEntry) -> Result<(), FaultRefusal> {
        let targets = self.body.fault_targets();
        targets.check(&f)?;
        self.core.faults.apply(&f, targets.motors, targets.servos);
        if let Some(id) = sensor_id(f.unit) {
            self.set_sensor_fault(id, f.ty);
        }
        if f.unit == FaultUnit::Battery {
            use crate::vehicle::battery::BatteryFault;
            self.core.battery.set_fault(match f.ty {
                FaultType::Off => Some(BatteryFault::Off),
                FaultType::Garbage => Some(BatteryFault::Wrong { reported_soc: 1.0 }),
                FaultType::Wrong => Some(BatteryFault::Wrong {
                    reported_soc: f.value,
                }),
                _ => None,
            });
        }
        if self.core.faults.motors_off == 0 {
            self.core.motor_failure_since_s = None;
        } else if f.unit == FaultUnit::Motor && f.ty != FaultType::Ok {
            self.core
                .motor_failure_since_s
                .get_or_insert(self.core.time_s);
        }
        let what = if f.instance == 0 {
            f.unit.name().to_string()
        } else {
            format!("{} {}", f.unit.name(), f.instance)
        };
        let text = if f.ty == FaultType::Ok {
            format!("Failure cleared: {what}")
        } else {
            format!("Failure injected: {what} {}", f.ty.name())
        };
        self.core.text(Severity::Warning, text);
        self.core.events.push(Event::Fault(f));
        Ok(())
    }

    /// [`Agent::inject_fault`] as a command outcome: UNSUPPORTED for a
    /// unit the vehicle lacks or a type it cannot fail with, DENIED for an
    /// instance it does not have.
    pub fn inject_fault_outcome(&mut self, f: FaultEntry) -> Outcome {
        match self.inject_fault(f) {
            Ok(()) => Outcome::Accepted,
            Err(FaultRefusal::Unsupported { .. }) => Outcome::Unsupported,
            Err(FaultRefusal::NoSuchInstance { .. } | FaultRefusal::BadValue { .. }) => {
                Outcome::Denied
            }
        }
    }

    /// The motor-failure detector: once a motor has been off for
    /// [`MOTOR_FAILURE_DETECT_S`] in flight, reports it and (once per
    /// failure) switches to the configured action's mode.
    pub(super) fn step_motor_failure(&mut self) {
        let Some(since) = self.core.motor_failure_since_s else {
            return;
        };
        if self.core.time_s - since < MOTOR_FAILURE_DETECT_S {
            return;
        }
        self.core.motor_failure_since_s = None;
        let flying = !self.core.landed || !self.kind().is_aircraft();
        if !self.core.armed || !flying {
            return;
        }
        self.core.text(Severity::Critical, "Motor failure detected");
        let action = self.core.config.motor_failure_action;
        let Some(target) = action.mode() else {
            return;
        };
        let keep = match self.core.mode {
            FlightMode::Land => true,
            FlightMode::ReturnToLaunch => target != FlightMode::Land,
            m => m == target,
        };
        if !keep && action.possible_for(self.kind()) {
            self.enter(target);
        }
    }
}
