//! The STATUSTEXTs each flavor announces: data link lost, failsafe and
//! regained, battery levels and failsafe, fence breaches.

use crate::link::Flavor;

use crate::math::Real;
use crate::vehicle::{BatteryLevel, FlightMode, Severity};

impl Flavor {
    /// The STATUSTEXT announcing a geofence breach (critical): PX4
    /// "Geofence violated: …", ArduPilot "Fence Breach: …".
    pub fn fence_breach_text(self, breach: &crate::env::fence::Breach) -> (Severity, String) {
        let why = breach.describe();
        match self {
            Self::Px4 => (Severity::Critical, format!("Geofence violated: {why}")),
            Self::Ardupilot => (Severity::Critical, format!("Fence Breach: {why}")),
        }
    }

    /// The STATUSTEXT (MAV_SEVERITY, text) a vehicle of this flavor sends
    /// when its data link is lost (PX4 "Data link lost", critical;
    /// ArduPilot "GCS Failsafe", warning).
    pub fn datalink_lost_text(self) -> (Severity, &'static str) {
        match self {
            Self::Px4 => (Severity::Critical, "Data link lost"),
            Self::Ardupilot => (Severity::Warning, "GCS Failsafe: data link lost"),
        }
    }

    /// The STATUSTEXT announcing the failsafe's switch to `mode`.
    pub fn datalink_failsafe_text(self, mode: FlightMode) -> (Severity, String) {
        let name = |px4: &str, apm: &str| match self {
            Self::Px4 => px4.to_string(),
            Self::Ardupilot => apm.to_string(),
        };
        let m = match mode {
            FlightMode::ReturnToLaunch => name("Return", "RTL"),
            FlightMode::Land => name("Land", "LAND"),
            _ => name("Hold", "HOLD"),
        };
        match self {
            Self::Px4 => (
                Severity::Warning,
                format!("Failsafe: no data link, switching to {m}"),
            ),
            Self::Ardupilot => (Severity::Warning, format!("GCS Failsafe: {m}")),
        }
    }

    /// The STATUSTEXT announcing a battery level: PX4 "Low battery level!
    /// Return advised" and its kin, ArduPilot "Battery 1 is low 14.10V
    /// used 3500 mAh".
    pub fn battery_level_text(
        self,
        level: BatteryLevel,
        voltage_v: Real,
        consumed_mah: Real,
    ) -> (Severity, String) {
        match self {
            Self::Px4 => match level {
                BatteryLevel::Ok => (Severity::Info, "Battery level OK".into()),
                BatteryLevel::Low => (
                    Severity::Warning,
                    "Low battery level! Return advised".into(),
                ),
                BatteryLevel::Critical => (
                    Severity::Critical,
                    "Critical battery level! Land advised".into(),
                ),
                BatteryLevel::Emergency => (
                    Severity::Emergency,
                    "Dangerously low battery! Land now".into(),
                ),
            },
            Self::Ardupilot => (
                if level >= BatteryLevel::Critical {
                    Severity::Critical
                } else {
                    Severity::Warning
                },
                format!(
                    "Battery 1 is {} {voltage_v:.2}V used {consumed_mah:.0} mAh",
                    level.name()
                ),
            ),
        }
    }

    /// The STATUSTEXT announcing the battery failsafe's switch to `mode`.
    pub fn battery_failsafe_text(self, mode: FlightMode) -> (Severity, String) {
        match (self, mode) {
            (Self::Px4, FlightMode::ReturnToLaunch) => {
                (Severity::Critical, "Battery failsafe: returning".into())
            }
            (Self::Px4, FlightMode::Land) => {
                (Severity::Critical, "Battery failsafe: landing".into())
            }
            (Self::Px4, _) => (Severity::Critical, "Battery failsafe: holding".into()),
            (Self::Ardupilot, m) => {
                let name = match m {
                    FlightMode::ReturnToLaunch => "RTL",
                    FlightMode::Land => "LAND",
                    _ => "HOLD",
                };
                (Severity::Critical, format!("Battery Failsafe: {name}"))
            }
        }
    }

    /// The STATUSTEXT a vehicle sends when its data link is back.
    pub fn datalink_regained_text(self) -> (Severity, &'static str) {
        match self {
            Self::Px4 => (Severity::Info, "Data link regained"),
            Self::Ardupilot => (
                Severity::Warning,
                "GCS Failsafe Cleared: data link regained",
            ),
        }
    }
}
