//! Autopilot flavors: how modes are numbered and announced.

use serde::Deserialize;

use crate::link::dialect::MavAutopilot;
use crate::math::Real;
use crate::vehicle::{
    BatteryFailsafe, BatteryLevel, FailsafeAction, FenceAction, FlightMode, Severity, VehicleKind,
};

/// Which autopilot a vehicle pretends to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Flavor {
    /// PX4: packed main/sub custom modes, NaN for unused params.
    #[default]
    Px4,
    /// ArduPilot: mode numbers per vehicle kind.
    Ardupilot,
}

/// PX4 main modes.
mod px4 {
    pub const MANUAL: u8 = 1;
    pub const ALTCTL: u8 = 2;
    pub const POSCTL: u8 = 3;
    pub const AUTO: u8 = 4;
    pub const OFFBOARD: u8 = 6;
    pub const STABILIZED: u8 = 7;
    pub const AUTO_READY: u8 = 1;
    pub const AUTO_TAKEOFF: u8 = 2;
    pub const AUTO_LOITER: u8 = 3;
    pub const AUTO_MISSION: u8 = 4;
    pub const AUTO_RTL: u8 = 5;
    pub const AUTO_LAND: u8 = 6;
    pub const AUTO_FOLLOW_TARGET: u8 = 8;
    pub const POSCTL_ORBIT: u8 = 1;
}

/// ArduCopter mode numbers.
mod copter {
    pub const STABILIZE: u32 = 0;
    pub const ALT_HOLD: u32 = 2;
    pub const AUTO: u32 = 3;
    pub const GUIDED: u32 = 4;
    pub const LOITER: u32 = 5;
    pub const RTL: u32 = 6;
    pub const CIRCLE: u32 = 7;
    pub const LAND: u32 = 9;
    pub const FOLLOW: u32 = 23;
    pub const POSHOLD: u32 = 16;
    pub const BRAKE: u32 = 17;
}

/// ArduPilot Rover mode numbers (also used by boats, FRAME_CLASS 2).
mod rover {
    pub const MANUAL: u32 = 0;
    pub const ACRO: u32 = 1;
    pub const STEERING: u32 = 3;
    pub const HOLD: u32 = 4;
    pub const LOITER: u32 = 5;
    pub const FOLLOW: u32 = 6;
    pub const AUTO: u32 = 10;
    pub const RTL: u32 = 11;
    pub const SMART_RTL: u32 = 12;
    pub const GUIDED: u32 = 15;
}

/// ArduPlane mode numbers.
mod plane {
    pub const MANUAL: u32 = 0;
    pub const CIRCLE: u32 = 1;
    pub const STABILIZE: u32 = 2;
    pub const FBWA: u32 = 5;
    pub const FBWB: u32 = 6;
    pub const CRUISE: u32 = 7;
    pub const AUTO: u32 = 10;
    pub const RTL: u32 = 11;
    pub const LOITER: u32 = 12;
    pub const TAKEOFF: u32 = 13;
    pub const GUIDED: u32 = 15;
}

impl Flavor {
    /// The data-link loss timeout of this flavor unless configured, s (PX4
    /// COM_DL_LOSS_T 10 s, ArduPilot FS_GCS_TIMEOUT 5 s).
    pub fn default_datalink_loss_timeout_s(self) -> Real {
        match self {
            Self::Px4 => crate::vehicle::DEFAULT_DATALINK_LOSS_TIMEOUT_S,
            Self::Ardupilot => 5.0,
        }
    }

    /// The data-link loss action as its parameter value: PX4 NAV_DLL_ACT
    /// (0 disabled, 1 Hold, 2 Return, 3 Land), ArduPilot FS_GCS_ENABLE
    /// (0 disabled, 1 RTL, 5 Land, 7 Brake, which is Hold here).
    pub fn datalink_loss_code(self, action: FailsafeAction) -> i32 {
        match (self, action) {
            (_, FailsafeAction::Disabled) => 0,
            (Self::Px4, FailsafeAction::Hold) => 1,
            (Self::Px4, FailsafeAction::ReturnToLaunch) => 2,
            (Self::Px4, FailsafeAction::Land) => 3,
            (Self::Ardupilot, FailsafeAction::ReturnToLaunch) => 1,
            (Self::Ardupilot, FailsafeAction::Land) => 5,
            (Self::Ardupilot, FailsafeAction::Hold) => 7,
        }
    }

    /// The data-link loss action of a parameter value, or None for a value
    /// this flavor does not define or the emulator cannot do (PX4
    /// Terminate 5 and Disarm 6; ArduPilot SmartRTL 3 and 4, continue the
    /// mission 2, DO_LAND_START 6).
    pub fn datalink_loss_action(self, code: Real) -> Option<FailsafeAction> {
        if !code.is_finite() || code.fract() != 0.0 {
            return None;
        }
        [
            FailsafeAction::Disabled,
            FailsafeAction::Hold,
            FailsafeAction::ReturnToLaunch,
            FailsafeAction::Land,
        ]
        .into_iter()
        .find(|&a| Real::from(self.datalink_loss_code(a)) == code)
    }

    /// The stick-loss action as its parameter value: PX4 NAV_RCL_ACT (0
    /// disabled, 1 Hold, 2 Return, 3 Land; PX4 has no "disabled" there, 0
    /// stands for its SITL setting of no RC check), ArduPilot FS_THR_ENABLE
    /// (0 disabled, 1 RTL, 3 Land; Hold is not an ArduPilot choice).
    pub fn stick_loss_code(self, action: FailsafeAction) -> i32 {
        match (self, action) {
            (Self::Px4, a) => self.datalink_loss_code(a),
            (Self::Ardupilot, FailsafeAction::ReturnToLaunch) => 1,
            (Self::Ardupilot, FailsafeAction::Land) => 3,
            (Self::Ardupilot, _) => 0,
        }
    }

    /// The stick-loss action of a parameter value, or None.
    pub fn stick_loss_action(self, code: Real) -> Option<FailsafeAction> {
        if !code.is_finite() || code.fract() != 0.0 {
            return None;
        }
        let all = [
            FailsafeAction::Disabled,
            FailsafeAction::Hold,
            FailsafeAction::ReturnToLaunch,
            FailsafeAction::Land,
        ];
        all.into_iter()
            .filter(|&a| self == Self::Px4 || a != FailsafeAction::Hold)
            .find(|&a| Real::from(self.stick_loss_code(a)) == code)
    }

    /// The geofence action as its parameter value: PX4 `GF_ACTION` (0
    /// none, 1 warning, 2 Hold, 3 Return, 4 Terminate, 5 Land), ArduPilot
    /// `FENCE_ACTION` (0 report only, 1 RTL, 2 Land, 4 Brake, which is Hold
    /// here; 3 and 5, SmartRTL, read back as 1).
    pub fn fence_action_code(self, action: FenceAction) -> i32 {
        match (self, action) {
            (Self::Px4, FenceAction::None) => 0,
            (Self::Px4, FenceAction::Warn) => 1,
            (Self::Px4, FenceAction::Hold) => 2,
            (Self::Px4, FenceAction::ReturnToLaunch) => 3,
            (Self::Px4, FenceAction::Terminate) => 4,
            (Self::Px4, FenceAction::Land) => 5,
            (Self::Ardupilot, FenceAction::None | FenceAction::Warn) => 0,
            (Self::Ardupilot, FenceAction::ReturnToLaunch) => 1,
            (Self::Ardupilot, FenceAction::Land | FenceAction::Terminate) => 2,
            (Self::Ardupilot, FenceAction::Hold) => 4,
        }
    }

    /// The geofence action of a parameter value (PX4 `GF_ACTION` 0…5,
    /// ArduPilot `FENCE_ACTION` 0…5, SmartRTL 3 and 5 being RTL), or None
    /// for a value outside these.
    pub fn fence_action(self, code: Real) -> Option<FenceAction> {
        if !code.is_finite() || code.fract() != 0.0 {
            return None;
        }
        Some(match (self, code as i64) {
            (Self::Px4, 0) => FenceAction::None,
            (Self::Px4, 1) | (Self::Ardupilot, 0) => FenceAction::Warn,
            (Self::Px4, 2) | (Self::Ardupilot, 4) => FenceAction::Hold,
            (Self::Px4, 3) | (Self::Ardupilot, 1 | 3 | 5) => FenceAction::ReturnToLaunch,
            (Self::Px4, 4) => FenceAction::Terminate,
            (Self::Px4, 5) | (Self::Ardupilot, 2) => FenceAction::Land,
            _ => return None,
        })
    }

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

    /// PX4 COM_LOW_BAT_ACT of the critical and emergency actions: 0
    /// warning only, 2 Land (at critical and emergency), 3 Return at
    /// critical and Land at emergency (1, the Return of PX4 before v1.13,
    /// reads back as 3).
    pub fn px4_low_bat_code(fs: &BatteryFailsafe) -> i32 {
        match (fs.critical_action, fs.emergency_action) {
            (FailsafeAction::Disabled, FailsafeAction::Disabled) => 0,
            (FailsafeAction::Land, _) => 2,
            _ => 3,
        }
    }

    /// Applies PX4 COM_LOW_BAT_ACT `code` to `fs`; false (nothing changes)
    /// for a code PX4 does not define.
    pub fn px4_set_low_bat(fs: &mut BatteryFailsafe, code: Real) -> bool {
        let (crit, emerg) = match code {
            0.0 => (FailsafeAction::Disabled, FailsafeAction::Disabled),
            1.0 | 3.0 => (FailsafeAction::ReturnToLaunch, FailsafeAction::Land),
            2.0 => (FailsafeAction::Land, FailsafeAction::Land),
            _ => return false,
        };
        fs.critical_action = crit;
        fs.emergency_action = emerg;
        true
    }

    /// ArduPilot BATT_FS_LOW_ACT / BATT_FS_CRT_ACT of an action, per
    /// vehicle: Copter 0 none, 1 Land, 2 RTL, 7 Brake (Hold here); Rover
    /// and boat 0 none, 1 RTL, 2 Hold; Plane 0 none, 1 RTL, 2 Land. None
    /// for an action the vehicle has no code for.
    pub fn ardupilot_battery_code(kind: VehicleKind, action: FailsafeAction) -> Option<i32> {
        use FailsafeAction::*;
        match kind {
            VehicleKind::Multirotor => match action {
                Disabled => Some(0),
                Land => Some(1),
                ReturnToLaunch => Some(2),
                Hold => Some(7),
            },
            VehicleKind::Rover | VehicleKind::Boat => match action {
                Disabled => Some(0),
                ReturnToLaunch => Some(1),
                Hold => Some(2),
                Land => None,
            },
            VehicleKind::FixedWing => match action {
                Disabled => Some(0),
                ReturnToLaunch => Some(1),
                Land => Some(2),
                Hold => None,
            },
        }
    }

    /// The action of an ArduPilot BATT_FS_LOW_ACT / BATT_FS_CRT_ACT code,
    /// or None for a code the vehicle does not define or the emulator
    /// cannot do (Terminate, Parachute, QuadPlane modes). SmartRTL (Copter
    /// 3 and 4, Rover 3 and 4) and DO_LAND_START (Copter 6) are RTL here.
    pub fn ardupilot_battery_action(kind: VehicleKind, code: Real) -> Option<FailsafeAction> {
        use FailsafeAction::*;
        if !code.is_finite() || code.fract() != 0.0 {
            return None;
        }
        let code = code as i64;
        if code == 0 {
            return Some(Disabled);
        }
        // The `_` arms are over codes, not kinds.
        match kind {
            VehicleKind::Multirotor => match code {
                1 => Some(Land),
                2 | 3 | 4 | 6 => Some(ReturnToLaunch),
                7 => Some(Hold),
                _ => None,
            },
            VehicleKind::Rover | VehicleKind::Boat => match code {
                1 | 3 | 4 => Some(ReturnToLaunch),
                2 => Some(Hold),
                _ => None,
            },
            VehicleKind::FixedWing => match code {
                1 => Some(ReturnToLaunch),
                2 => Some(Land),
                _ => None,
            },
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

    /// HEARTBEAT.autopilot.
    pub fn autopilot(self) -> MavAutopilot {
        match self {
            Self::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            Self::Ardupilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        }
    }

    /// HEARTBEAT.custom_mode of a mode.
    pub fn custom_mode(self, kind: VehicleKind, mode: FlightMode) -> u32 {
        match self {
            Self::Px4 => {
                let (main, sub) = match mode {
                    FlightMode::Manual => (px4::MANUAL, 0),
                    FlightMode::Stabilized => (px4::STABILIZED, 0),
                    FlightMode::AltHold => (px4::ALTCTL, 0),
                    FlightMode::PosHold => (px4::POSCTL, 0),
                    FlightMode::Guided => (px4::OFFBOARD, 0),
                    FlightMode::Mission => (px4::AUTO, px4::AUTO_MISSION),
                    FlightMode::Takeoff => (px4::AUTO, px4::AUTO_TAKEOFF),
                    FlightMode::Land => (px4::AUTO, px4::AUTO_LAND),
                    FlightMode::ReturnToLaunch => (px4::AUTO, px4::AUTO_RTL),
                    FlightMode::Hold => (px4::AUTO, px4::AUTO_LOITER),
                    FlightMode::Orbit => (px4::POSCTL, px4::POSCTL_ORBIT),
                    FlightMode::Follow => (px4::AUTO, px4::AUTO_FOLLOW_TARGET),
                };
                (u32::from(main) << 16) | (u32::from(sub) << 24)
            }
            Self::Ardupilot => match kind {
                VehicleKind::Multirotor => match mode {
                    FlightMode::Manual | FlightMode::Stabilized => copter::STABILIZE,
                    FlightMode::AltHold => copter::ALT_HOLD,
                    FlightMode::PosHold => copter::LOITER,
                    FlightMode::Guided | FlightMode::Takeoff => copter::GUIDED,
                    FlightMode::Mission => copter::AUTO,
                    FlightMode::Land => copter::LAND,
                    FlightMode::ReturnToLaunch => copter::RTL,
                    FlightMode::Hold => copter::BRAKE,
                    FlightMode::Orbit => copter::CIRCLE,
                    FlightMode::Follow => copter::FOLLOW,
                },
                VehicleKind::Rover | VehicleKind::Boat => match mode {
                    FlightMode::Manual => rover::MANUAL,
                    FlightMode::Stabilized => rover::ACRO,
                    FlightMode::AltHold => rover::STEERING,
                    FlightMode::PosHold => rover::LOITER,
                    FlightMode::Guided | FlightMode::Takeoff => rover::GUIDED,
                    FlightMode::Mission => rover::AUTO,
                    FlightMode::ReturnToLaunch => rover::RTL,
                    // Never entered by ground vehicles.
                    FlightMode::Hold | FlightMode::Land | FlightMode::Orbit => rover::HOLD,
                    FlightMode::Follow => rover::FOLLOW,
                },
                // ArduPlane has no LAND mode: landing is part of AUTO.
                VehicleKind::FixedWing => match mode {
                    FlightMode::Manual => plane::MANUAL,
                    FlightMode::Stabilized => plane::STABILIZE,
                    FlightMode::AltHold => plane::FBWB,
                    FlightMode::PosHold => plane::CRUISE,
                    FlightMode::Guided => plane::GUIDED,
                    FlightMode::Mission | FlightMode::Land => plane::AUTO,
                    FlightMode::Takeoff => plane::TAKEOFF,
                    FlightMode::ReturnToLaunch => plane::RTL,
                    FlightMode::Hold | FlightMode::Orbit => plane::LOITER,
                    FlightMode::Follow => plane::GUIDED,
                },
            },
        }
    }

    /// The mode a DO_SET_MODE asks for (PX4: p2 main, p3 sub; ArduPilot: p2
    /// mode number), or None for a mode this flavor does not know.
    pub fn decode_set_mode(self, kind: VehicleKind, p2: f32, p3: f32) -> Option<FlightMode> {
        if !p2.is_finite() || p2 < 0.0 {
            return None;
        }
        match self {
            Self::Px4 => {
                let main = p2 as u32;
                let sub = if p3.is_finite() && p3 >= 0.0 {
                    p3 as u32
                } else {
                    0
                };
                Self::decode_px4(main, sub)
            }
            Self::Ardupilot => Self::decode_ardupilot_exact(kind, p2 as u32),
        }
    }

    /// The mode of a packed custom_mode word (SET_MODE), or None.
    pub fn decode_custom_mode(self, kind: VehicleKind, custom_mode: u32) -> Option<FlightMode> {
        match self {
            Self::Px4 => Self::decode_px4((custom_mode >> 16) & 0xff, custom_mode >> 24),
            Self::Ardupilot => Self::decode_ardupilot_exact(kind, custom_mode),
        }
    }

    fn decode_px4(main: u32, sub: u32) -> Option<FlightMode> {
        let main = u8::try_from(main).ok()?;
        let sub = u8::try_from(sub).ok()?;
        Some(match (main, sub) {
            (px4::MANUAL, _) => FlightMode::Manual,
            (px4::ALTCTL, _) => FlightMode::AltHold,
            (px4::POSCTL, px4::POSCTL_ORBIT) => FlightMode::Orbit,
            (px4::POSCTL, _) => FlightMode::PosHold,
            (px4::OFFBOARD, _) => FlightMode::Guided,
            (px4::STABILIZED, _) => FlightMode::Stabilized,
            (px4::AUTO, px4::AUTO_TAKEOFF) => FlightMode::Takeoff,
            (px4::AUTO, px4::AUTO_LOITER | px4::AUTO_READY) => FlightMode::Hold,
            (px4::AUTO, px4::AUTO_MISSION) => FlightMode::Mission,
            (px4::AUTO, px4::AUTO_RTL) => FlightMode::ReturnToLaunch,
            (px4::AUTO, px4::AUTO_LAND) => FlightMode::Land,
            (px4::AUTO, px4::AUTO_FOLLOW_TARGET) => FlightMode::Follow,
            _ => return None,
        })
    }

    /// An ArduPilot mode number only when the HEARTBEAT would show that very
    /// number for the resulting mode: modes this emulator folds into another
    /// (copter POSHOLD into LOITER, plane CIRCLE into LOITER, rover
    /// SMART_RTL into RTL…) are refused rather than reported as a different
    /// mode than the one asked for.
    fn decode_ardupilot_exact(kind: VehicleKind, number: u32) -> Option<FlightMode> {
        Self::decode_ardupilot(kind, number)
            .filter(|&m| Self::Ardupilot.custom_mode(kind, m) == number)
            .or_else(|| Self::ardupilot_alias(kind, number))
    }

    /// ArduPilot mode numbers flown as another mode and shown as asked
    /// (the endpoint keeps the number while the mode lasts,
    /// [`Flavor::shown_as`]): copter POSHOLD is flown as LOITER's position
    /// control, plane FBWA as STABILIZE's stick-to-attitude.
    fn ardupilot_alias(kind: VehicleKind, number: u32) -> Option<FlightMode> {
        match kind {
            VehicleKind::Multirotor => (number == copter::POSHOLD).then_some(FlightMode::PosHold),
            VehicleKind::FixedWing => (number == plane::FBWA).then_some(FlightMode::Stabilized),
            VehicleKind::Rover | VehicleKind::Boat => None,
        }
    }

    /// The custom-mode number to show for `mode` entered by asking for
    /// `number` (SET_MODE or DO_SET_MODE), when it differs from the mode's
    /// own number: the aliases of [`Flavor::decode_custom_mode`].
    pub fn shown_as(self, kind: VehicleKind, mode: FlightMode, number: u32) -> Option<u32> {
        (self == Self::Ardupilot
            && Self::ardupilot_alias(kind, number) == Some(mode)
            && self.custom_mode(kind, mode) != number)
            .then_some(number)
    }

    fn decode_ardupilot(kind: VehicleKind, number: u32) -> Option<FlightMode> {
        match kind {
            VehicleKind::Multirotor => Some(match number {
                copter::STABILIZE => FlightMode::Stabilized,
                copter::ALT_HOLD => FlightMode::AltHold,
                copter::AUTO => FlightMode::Mission,
                copter::GUIDED => FlightMode::Guided,
                copter::LOITER | copter::POSHOLD => FlightMode::PosHold,
                copter::RTL => FlightMode::ReturnToLaunch,
                copter::LAND => FlightMode::Land,
                copter::BRAKE => FlightMode::Hold,
                copter::CIRCLE => FlightMode::Orbit,
                copter::FOLLOW => FlightMode::Follow,
                _ => return None,
            }),
            VehicleKind::Rover | VehicleKind::Boat => Some(match number {
                rover::MANUAL => FlightMode::Manual,
                rover::ACRO => FlightMode::Stabilized,
                rover::STEERING => FlightMode::AltHold,
                rover::HOLD => FlightMode::Hold,
                rover::LOITER | rover::FOLLOW => FlightMode::PosHold,
                rover::AUTO => FlightMode::Mission,
                rover::RTL | rover::SMART_RTL => FlightMode::ReturnToLaunch,
                rover::GUIDED => FlightMode::Guided,
                _ => return None,
            }),
            VehicleKind::FixedWing => Some(match number {
                plane::MANUAL => FlightMode::Manual,
                plane::STABILIZE | plane::FBWA => FlightMode::Stabilized,
                plane::FBWB => FlightMode::AltHold,
                plane::CRUISE => FlightMode::PosHold,
                plane::AUTO => FlightMode::Mission,
                plane::RTL => FlightMode::ReturnToLaunch,
                plane::LOITER | plane::CIRCLE => FlightMode::Hold,
                plane::TAKEOFF => FlightMode::Takeoff,
                plane::GUIDED => FlightMode::Guided,
                _ => return None,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn px4_custom_modes_match_the_table() {
        let f = Flavor::Px4;
        let k = VehicleKind::Multirotor;
        assert_eq!(f.custom_mode(k, FlightMode::Hold), 50_593_792);
        assert_eq!(f.custom_mode(k, FlightMode::Guided), 393_216);
        assert_eq!(f.custom_mode(k, FlightMode::Land), 100_925_440);
        assert_eq!(f.custom_mode(k, FlightMode::Takeoff), 33_816_576);
        for m in [
            FlightMode::Manual,
            FlightMode::Stabilized,
            FlightMode::AltHold,
            FlightMode::PosHold,
            FlightMode::Guided,
            FlightMode::Mission,
            FlightMode::Takeoff,
            FlightMode::Land,
            FlightMode::ReturnToLaunch,
            FlightMode::Hold,
        ] {
            for f in [Flavor::Px4, Flavor::Ardupilot] {
                let cm = f.custom_mode(k, m);
                let back = f.decode_custom_mode(k, cm).expect("known");
                if f == Flavor::Px4 || !matches!(m, FlightMode::Manual | FlightMode::Takeoff) {
                    assert_eq!(back, m, "{f:?} {m:?}");
                }
            }
        }
        assert_eq!(f.decode_set_mode(k, 4.0, 3.0), Some(FlightMode::Hold));
        assert_eq!(f.decode_set_mode(k, 9.0, 0.0), None);
        assert_eq!(f.decode_set_mode(k, f32::NAN, 0.0), None);
    }

    #[test]
    fn datalink_loss_codes_round_trip_and_refuse_the_rest() {
        for f in [Flavor::Px4, Flavor::Ardupilot] {
            for a in [
                FailsafeAction::Disabled,
                FailsafeAction::Hold,
                FailsafeAction::ReturnToLaunch,
                FailsafeAction::Land,
            ] {
                let code = Real::from(f.datalink_loss_code(a));
                assert_eq!(f.datalink_loss_action(code), Some(a), "{f:?} {a:?}");
            }
            for bad in [-1.0, 0.5, 4.0, 6.0, 8.0, f64::NAN, f64::INFINITY] {
                assert_eq!(f.datalink_loss_action(bad), None, "{f:?} {bad}");
            }
        }
        let px4 = Flavor::Px4;
        assert_eq!(
            px4.datalink_loss_action(2.0),
            Some(FailsafeAction::ReturnToLaunch)
        );
        assert_eq!(px4.datalink_loss_action(5.0), None, "terminate");
        let apm = Flavor::Ardupilot;
        assert_eq!(
            apm.datalink_loss_action(1.0),
            Some(FailsafeAction::ReturnToLaunch)
        );
        assert_eq!(apm.datalink_loss_action(5.0), Some(FailsafeAction::Land));
        for smart_rtl_or_auto in [2.0, 3.0, 6.0] {
            assert_eq!(apm.datalink_loss_action(smart_rtl_or_auto), None);
        }
    }

    #[test]
    fn ardupilot_poshold_is_flown_as_loiter_and_shown_as_poshold() {
        let (f, k) = (Flavor::Ardupilot, VehicleKind::Multirotor);
        assert_eq!(
            f.decode_custom_mode(k, copter::POSHOLD),
            Some(FlightMode::PosHold)
        );
        assert_eq!(
            f.shown_as(k, FlightMode::PosHold, copter::POSHOLD),
            Some(16)
        );
        // LOITER is the mode's own number: nothing to remember.
        assert_eq!(f.shown_as(k, FlightMode::PosHold, copter::LOITER), None);
        assert_eq!(Flavor::Px4.shown_as(k, FlightMode::PosHold, 16), None);
    }

    #[test]
    fn ardupilot_rover_modes_round_trip() {
        let f = Flavor::Ardupilot;
        for k in [VehicleKind::Rover, VehicleKind::Boat] {
            assert_eq!(f.custom_mode(k, FlightMode::Hold), 4);
            assert_eq!(f.custom_mode(k, FlightMode::Mission), 10);
            assert_eq!(f.custom_mode(k, FlightMode::ReturnToLaunch), 11);
            assert_eq!(f.custom_mode(k, FlightMode::Guided), 15);
            assert_eq!(f.custom_mode(k, FlightMode::Manual), 0);
            for n in [0, 1, 3, 4, 5, 10, 11, 15] {
                let m = f.decode_custom_mode(k, n).expect("known");
                assert_eq!(f.custom_mode(k, m), n, "{k:?} {n}");
            }
            // SMART_RTL and FOLLOW would show as RTL and LOITER: refused.
            assert_eq!(f.decode_custom_mode(k, 12), None);
            assert_eq!(f.decode_custom_mode(k, 6), None);
            assert_eq!(f.decode_custom_mode(k, 7), None);
        }
    }

    #[test]
    fn ardupilot_plane_modes_round_trip() {
        let f = Flavor::Ardupilot;
        let k = VehicleKind::FixedWing;
        assert_eq!(f.custom_mode(k, FlightMode::Hold), 12);
        assert_eq!(f.custom_mode(k, FlightMode::Guided), 15);
        assert_eq!(f.custom_mode(k, FlightMode::Takeoff), 13);
        assert_eq!(f.custom_mode(k, FlightMode::ReturnToLaunch), 11);
        for m in [
            FlightMode::Manual,
            FlightMode::Stabilized,
            FlightMode::AltHold,
            FlightMode::PosHold,
            FlightMode::Guided,
            FlightMode::Mission,
            FlightMode::Takeoff,
            FlightMode::ReturnToLaunch,
            FlightMode::Hold,
        ] {
            assert_eq!(
                f.decode_custom_mode(k, f.custom_mode(k, m)),
                Some(m),
                "{m:?}"
            );
        }
        // FBWA is flown as STABILIZE and shown as FBWA (the endpoint keeps
        // the number); CIRCLE would show as LOITER: refused.
        assert_eq!(f.decode_set_mode(k, 5.0, 0.0), Some(FlightMode::Stabilized));
        assert_eq!(f.shown_as(k, FlightMode::Stabilized, 5), Some(5));
        assert_eq!(f.shown_as(k, FlightMode::Stabilized, 2), None);
        assert_eq!(f.decode_set_mode(k, 1.0, 0.0), None);
        assert_eq!(f.decode_set_mode(k, 99.0, 0.0), None);
        // PX4 planes use the same main/sub encoding as multirotors.
        assert_eq!(Flavor::Px4.custom_mode(k, FlightMode::Hold), 50_593_792);
    }
}
