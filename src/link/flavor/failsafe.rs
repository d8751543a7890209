//! The failsafe and fence parameters as each flavor numbers them: the
//! data-link, stick-loss, fence and battery actions, to and from their
//! parameter codes (NAV_DLL_ACT / FS_GCS_ENABLE, COM_RCL_EXCEPT, GF_ACTION
//! / FENCE_ACTION, COM_LOW_BAT_ACT / BATT_FS_*).

use crate::link::Flavor;

use crate::math::Real;
use crate::vehicle::{BatteryFailsafe, FailsafeAction, FenceAction, VehicleKind};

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
}
