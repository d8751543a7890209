//! Injected faults: what is broken on a vehicle now, and what can be
//! broken at all.
//!
//! The units and types are those of MAVSDK's failure plugin (and PX4's
//! `failure` command); the MAVLink numbers live in the link layer. A fault
//! comes from a MAV_CMD_INJECT_FAILURE (PX4 flavor, with SYS_FAILURE_EN
//! set), the scenario's `[[fault]]` schedule or the control endpoint, and
//! acts on the physics and the reports alike:
//!
//! | unit | types | effect |
//! | --- | --- | --- |
//! | `motor` | `off` | instance `n` (1-based, 0 all): the rotor, propeller or drive stops; a multirotor's allocation leaves it out |
//! | `servo` | `off`, `stuck` | plane: 1 aileron, 2 elevator, 3 rudder (off: neutral; stuck: held where it was); rover: 1 steering |
//! | `gps`, `baro`, `mag`, `gyro`, `accel` | every type (`ok` clears) | the sensor's reports and what the autopilot makes of them ([`crate::vehicle::sensors`]: off gives no data, a GPS no fix and then the position-loss failsafe; wrong adds the sensor's fixed offset) |
//! | `airspeed` | as the sensors | the plane's airspeed report |
//! | `battery` | `off`, `garbage`, `wrong` | the battery monitor: off reads 0 V and 0 %, garbage reads full, wrong reads `value` (0..1) as the state of charge; the pack itself drains as before |
//! | `rc_signal` | `off` | pilot input (MANUAL_CONTROL) is ignored: the stick-loss failsafe fires |
//! | `mavlink_signal` | `off` | every datagram to and from the vehicle is dropped: the data-link failsafe fires |
//!
//! `ok` clears a unit's fault (instance 0: every instance). The rest
//! (optical flow, VIO, distance sensor, avoidance) are refused as
//! unsupported: the vehicles carry no such unit.

use crate::math::Real;

/// What can fail (MAVSDK's `FailureUnit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultUnit {
    /// The gyroscope.
    Gyro,
    /// The accelerometer.
    Accel,
    /// The magnetometer.
    Mag,
    /// The barometer.
    Baro,
    /// The GNSS receiver.
    Gps,
    /// An optical-flow sensor (none fitted).
    OpticalFlow,
    /// Visual-inertial odometry (none fitted).
    Vio,
    /// A distance sensor.
    DistanceSensor,
    /// The airspeed sensor (planes).
    Airspeed,
    /// The battery.
    Battery,
    /// A motor (rotor, propeller or drive).
    Motor,
    /// A servo (control surface or steering).
    Servo,
    /// Obstacle avoidance (none running).
    Avoidance,
    /// The RC (pilot) signal.
    RcSignal,
    /// The MAVLink link.
    MavlinkSignal,
}

impl FaultUnit {
    /// Every unit.
    pub const ALL: [Self; 15] = [
        Self::Gyro,
        Self::Accel,
        Self::Mag,
        Self::Baro,
        Self::Gps,
        Self::OpticalFlow,
        Self::Vio,
        Self::DistanceSensor,
        Self::Airspeed,
        Self::Battery,
        Self::Motor,
        Self::Servo,
        Self::Avoidance,
        Self::RcSignal,
        Self::MavlinkSignal,
    ];

    /// The name scenario files and the control endpoint use (`motor`,
    /// `gps`, `rc_signal`…).
    pub fn name(self) -> &'static str {
        match self {
            Self::Gyro => "gyro",
            Self::Accel => "accel",
            Self::Mag => "mag",
            Self::Baro => "baro",
            Self::Gps => "gps",
            Self::OpticalFlow => "optical_flow",
            Self::Vio => "vio",
            Self::DistanceSensor => "distance_sensor",
            Self::Airspeed => "airspeed",
            Self::Battery => "battery",
            Self::Motor => "motor",
            Self::Servo => "servo",
            Self::Avoidance => "avoidance",
            Self::RcSignal => "rc_signal",
            Self::MavlinkSignal => "mavlink_signal",
        }
    }

    /// The unit of a name ([`FaultUnit::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|u| u.name() == name)
    }

    /// The index of a sensor unit in [`Faults`]' sensor table.
    fn sensor_index(self) -> Option<usize> {
        match self {
            Self::Gyro => Some(0),
            Self::Accel => Some(1),
            Self::Mag => Some(2),
            Self::Baro => Some(3),
            Self::Gps => Some(4),
            Self::Airspeed => Some(5),
            _ => None,
        }
    }
}

/// How a unit fails (MAVSDK's `FailureType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FaultType {
    /// No fault: clears one.
    #[default]
    Ok,
    /// Off: no output at all.
    Off,
    /// Stuck: the last output, frozen.
    Stuck,
    /// Garbage: random output.
    Garbage,
    /// Wrong: consistently offset.
    Wrong,
    /// Slow: output at a reduced rate.
    Slow,
    /// Delayed: output late.
    Delayed,
    /// Intermittent: output on and off.
    Intermittent,
}

impl FaultType {
    /// Every type.
    pub const ALL: [Self; 8] = [
        Self::Ok,
        Self::Off,
        Self::Stuck,
        Self::Garbage,
        Self::Wrong,
        Self::Slow,
        Self::Delayed,
        Self::Intermittent,
    ];

    /// The name scenario files and the control endpoint use.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Off => "off",
            Self::Stuck => "stuck",
            Self::Garbage => "garbage",
            Self::Wrong => "wrong",
            Self::Slow => "slow",
            Self::Delayed => "delayed",
            Self::Intermittent => "intermittent",
        }
    }

    /// The type of a name ([`FaultType::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// The largest instance number a fault may name (motors of the largest
/// airframe; 0 means every instance).
pub const MAX_FAULT_INSTANCE: u32 = 16;

/// Why a fault was not injected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultRefusal {
    /// The vehicle has no such unit, or the unit cannot fail this way
    /// (COMMAND_ACK UNSUPPORTED).
    #[error("{unit} {ty} is not supported on a {kind}")]
    Unsupported {
        /// The unit's name.
        unit: &'static str,
        /// The type's name.
        ty: &'static str,
        /// The vehicle kind's name.
        kind: &'static str,
    },
    /// The value does not fit the fault (COMMAND_ACK DENIED).
    #[error("{unit} {ty}: {expected}, got {value}")]
    BadValue {
        /// The unit's name.
        unit: &'static str,
        /// The type's name.
        ty: &'static str,
        /// What the value must be.
        expected: &'static str,
        /// The value given.
        value: Real,
    },
    /// The instance does not exist on this vehicle (COMMAND_ACK DENIED).
    #[error("{unit} instance {instance} does not exist (0 for all, 1..={count})")]
    NoSuchInstance {
        /// The unit's name.
        unit: &'static str,
        /// The instance asked for.
        instance: u32,
        /// How many the vehicle has.
        count: u32,
    },
}

/// One fault as a list entry (the control endpoint's and the events').
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultEntry {
    /// The unit.
    pub unit: FaultUnit,
    /// The type.
    pub ty: FaultType,
    /// The instance (1-based; 0 for the whole unit).
    pub instance: u32,
    /// The value that goes with it: the state of charge a `wrong` battery
    /// monitor reads (0..1); unused by the other faults (a `wrong` sensor
    /// takes its model's fixed offset). 0 without.
    pub value: Real,
}

/// The faults active on one vehicle. All clear by default.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    /// Sensor faults (gyro, accel, mag, baro, gps, airspeed) with their
    /// values.
    sensors: [(FaultType, Real); 6],
    /// Motors off: bit `i` is motor `i + 1`.
    pub motors_off: u32,
    /// Servos by instance (1-based index − 1): off or stuck.
    pub servos: [FaultType; 3],
    /// The battery's fault and its value.
    pub battery: (FaultType, Real),
    /// The RC signal is lost.
    pub rc_lost: bool,
    /// The MAVLink link is cut.
    pub mavlink_lost: bool,
}

impl Faults {
    /// True when nothing is broken.
    pub fn is_clear(&self) -> bool {
        *self == Self::default()
    }

    /// True when no motor and no servo is broken (a cheaper test than
    /// [`Faults::is_clear`] for the actuator path of every tick).
    pub fn actuators_clear(&self) -> bool {
        self.motors_off == 0 && self.servos == [FaultType::Ok; 3]
    }

    /// The fault of a sensor unit (`Ok` for a unit without, or a unit that
    /// is not a sensor).
    pub fn sensor(&self, unit: FaultUnit) -> FaultType {
        unit.sensor_index()
            .map_or(FaultType::Ok, |i| self.sensors[i].0)
    }

    /// The value set with a sensor's fault (0 without).
    pub fn sensor_value(&self, unit: FaultUnit) -> Real {
        unit.sensor_index().map_or(0.0, |i| self.sensors[i].1)
    }

    /// True when motor `index` (0-based) is off.
    pub fn motor_off(&self, index: usize) -> bool {
        index < 32 && self.motors_off & (1 << index) != 0
    }

    /// The fault of servo `index` (0-based).
    pub fn servo(&self, index: usize) -> FaultType {
        self.servos.get(index).copied().unwrap_or_default()
    }

    /// Applies a fault that [`Faults::check`] accepted. `motors` and
    /// `servos` are how many the vehicle has.
    pub(crate) fn apply(&mut self, f: &FaultEntry, motors: u32, servos: u32) {
        let on = f.ty != FaultType::Ok;
        let mask = |count: u32| -> u32 {
            if f.instance == 0 {
                if count >= 32 {
                    u32::MAX
                } else {
                    (1 << count) - 1
                }
            } else {
                1 << (f.instance - 1)
            }
        };
        match f.unit {
            FaultUnit::Motor => {
                let m = mask(motors);
                if on {
                    self.motors_off |= m;
                } else {
                    self.motors_off &= !m;
                }
            }
            FaultUnit::Servo => {
                let m = mask(servos);
                for (i, s) in self.servos.iter_mut().enumerate() {
                    if m & (1 << i) != 0 {
                        *s = f.ty;
                    }
                }
            }
            FaultUnit::Battery => self.battery = (f.ty, f.value),
            FaultUnit::RcSignal => self.rc_lost = on,
            FaultUnit::MavlinkSignal => self.mavlink_lost = on,
            u => {
                if let Some(i) = u.sensor_index() {
                    self.sensors[i] = (f.ty, f.value);
                }
            }
        }
    }

    /// The active faults as entries, in unit order.
    pub fn entries(&self) -> Vec<FaultEntry> {
        let mut out = Vec::new();
        let entry = |unit, ty, instance, value| FaultEntry {
            unit,
            ty,
            instance,
            value,
        };
        for u in FaultUnit::ALL {
            if let Some(i) = u.sensor_index() {
                let (ty, v) = self.sensors[i];
                if ty != FaultType::Ok {
                    out.push(entry(u, ty, 0, v));
                }
            }
        }
        if self.battery.0 != FaultType::Ok {
            out.push(entry(FaultUnit::Battery, self.battery.0, 0, self.battery.1));
        }
        for i in 0..32 {
            if self.motor_off(i) {
                out.push(entry(FaultUnit::Motor, FaultType::Off, i as u32 + 1, 0.0));
            }
        }
        for (i, s) in self.servos.iter().enumerate() {
            if *s != FaultType::Ok {
                out.push(entry(FaultUnit::Servo, *s, i as u32 + 1, 0.0));
            }
        }
        if self.rc_lost {
            out.push(entry(FaultUnit::RcSignal, FaultType::Off, 0, 0.0));
        }
        if self.mavlink_lost {
            out.push(entry(FaultUnit::MavlinkSignal, FaultType::Off, 0, 0.0));
        }
        out
    }
}

/// A servo's output under its fault: `off` → neutral (0), `stuck` → the
/// position it had when it stuck (kept in `held`), otherwise the command
/// (and `held` is forgotten).
pub fn servo_output(ty: FaultType, cmd: Real, held: &mut Option<Real>) -> Real {
    match ty {
        FaultType::Off => {
            *held = None;
            0.0
        }
        FaultType::Stuck => *held.get_or_insert(cmd),
        _ => {
            *held = None;
            cmd
        }
    }
}

/// What a vehicle kind lets fail: how many motors and servos it has and
/// whether it has an airspeed sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultTargets {
    /// The kind (its name goes into refusals).
    pub kind: crate::vehicle::VehicleKind,
    /// Motors (rotors, propellers, drives, thrusters).
    pub motors: u32,
    /// Servos (control surfaces, steering).
    pub servos: u32,
    /// True when an airspeed sensor is fitted.
    pub airspeed: bool,
}

impl FaultTargets {
    /// Whether the fault can be injected on this vehicle: the unit exists,
    /// it fails this way, and the instance exists. `ok` is accepted for
    /// every unit that exists.
    ///
    /// # Errors
    /// [`FaultRefusal`] saying why not.
    pub fn check(&self, f: &FaultEntry) -> Result<(), FaultRefusal> {
        use FaultType as T;
        let unsupported = || FaultRefusal::Unsupported {
            unit: f.unit.name(),
            ty: f.ty.name(),
            kind: self.kind.name(),
        };
        let (supported, count) = match f.unit {
            FaultUnit::Gyro
            | FaultUnit::Accel
            | FaultUnit::Mag
            | FaultUnit::Baro
            | FaultUnit::Gps => (true, 1),
            FaultUnit::Airspeed => (self.airspeed, 1),
            FaultUnit::Motor => (
                matches!(f.ty, T::Ok | T::Off) && self.motors > 0,
                self.motors,
            ),
            FaultUnit::Servo => (
                matches!(f.ty, T::Ok | T::Off | T::Stuck) && self.servos > 0,
                self.servos,
            ),
            FaultUnit::Battery => (matches!(f.ty, T::Ok | T::Off | T::Garbage | T::Wrong), 1),
            FaultUnit::RcSignal | FaultUnit::MavlinkSignal => (matches!(f.ty, T::Ok | T::Off), 1),
            FaultUnit::OpticalFlow
            | FaultUnit::Vio
            | FaultUnit::DistanceSensor
            | FaultUnit::Avoidance => (false, 0),
        };
        if !supported {
            return Err(unsupported());
        }
        let bad_value = |expected| FaultRefusal::BadValue {
            unit: f.unit.name(),
            ty: f.ty.name(),
            expected,
            value: f.value,
        };
        if !f.value.is_finite() {
            return Err(bad_value("expected a finite number"));
        }
        if f.unit == FaultUnit::Battery && f.ty == T::Wrong && !(0.0..=1.0).contains(&f.value) {
            return Err(bad_value("expected the state of charge it reads, 0..1"));
        }
        if f.instance > count.max(1) || (f.instance > 0 && count == 0) {
            return Err(FaultRefusal::NoSuchInstance {
                unit: f.unit.name(),
                instance: f.instance,
                count,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEXA: FaultTargets = FaultTargets {
        kind: crate::vehicle::VehicleKind::Multirotor,
        motors: 6,
        servos: 0,
        airspeed: false,
    };

    fn entry(unit: FaultUnit, ty: FaultType, instance: u32) -> FaultEntry {
        FaultEntry {
            unit,
            ty,
            instance,
            value: 0.0,
        }
    }

    #[test]
    fn names_round_trip() {
        for u in FaultUnit::ALL {
            assert_eq!(FaultUnit::from_name(u.name()), Some(u));
        }
        for t in FaultType::ALL {
            assert_eq!(FaultType::from_name(t.name()), Some(t));
        }
        assert_eq!(FaultUnit::from_name("engine"), None);
    }

    #[test]
    fn a_motor_goes_off_and_comes_back() {
        let mut f = Faults::default();
        let off = entry(FaultUnit::Motor, FaultType::Off, 2);
        HEXA.check(&off).unwrap();
        f.apply(&off, 6, 0);
        assert!(f.motor_off(1) && !f.motor_off(0));
        assert_eq!(f.entries().len(), 1);
        f.apply(&entry(FaultUnit::Motor, FaultType::Ok, 0), 6, 0);
        assert!(f.is_clear());
        f.apply(&entry(FaultUnit::Motor, FaultType::Off, 0), 6, 0);
        assert_eq!(f.motors_off, 0b11_1111);
    }

    #[test]
    fn what_the_vehicle_lacks_is_refused() {
        let err = HEXA
            .check(&entry(FaultUnit::Motor, FaultType::Off, 7))
            .unwrap_err();
        assert!(matches!(err, FaultRefusal::NoSuchInstance { count: 6, .. }));
        for (u, t) in [
            (FaultUnit::Servo, FaultType::Stuck),
            (FaultUnit::Airspeed, FaultType::Off),
            (FaultUnit::Motor, FaultType::Stuck),
            (FaultUnit::OpticalFlow, FaultType::Off),
            (FaultUnit::RcSignal, FaultType::Garbage),
        ] {
            assert!(
                matches!(
                    HEXA.check(&entry(u, t, 0)),
                    Err(FaultRefusal::Unsupported { .. })
                ),
                "{u:?} {t:?}"
            );
        }
        HEXA.check(&entry(FaultUnit::Gps, FaultType::Off, 0))
            .unwrap();
        HEXA.check(&entry(FaultUnit::Gps, FaultType::Off, 2))
            .unwrap_err();
    }
}
