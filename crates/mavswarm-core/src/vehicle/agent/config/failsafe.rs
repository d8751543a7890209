//! The failsafe settings of an agent: the geofence and its action, the
//! failsafe actions, the battery levels and the descent profile.

use crate::math::Real;
use crate::vehicle::battery::BatteryLevel;
use crate::vehicle::{FlightMode, VehicleKind};

/// What a geofence breach makes the vehicle do (PX4 `GF_ACTION`,
/// ArduPilot `FENCE_ACTION`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FenceAction {
    /// Nothing: the fence is not checked (PX4 GF_ACTION 0).
    None,
    /// Report the breach only (PX4 1 Warning, ArduPilot 0 Report only).
    Warn,
    /// Hold where it is (PX4 2 Hold, the PX4 default; ArduPilot 4 Brake).
    #[default]
    Hold,
    /// Return to launch (PX4 3 Return; ArduPilot 1 RTL, 3 and 5 SmartRTL,
    /// which is RTL here).
    ReturnToLaunch,
    /// Land where it is (PX4 5 Land, ArduPilot 2 Land; ground vehicles
    /// hold).
    Land,
    /// Flight termination: the motors stop and the vehicle falls (PX4 4
    /// Terminate).
    Terminate,
}

/// The geofence settings of an agent (the zones come from the stored
/// fence list).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceConfig {
    /// The fence is checked when true (ArduPilot `FENCE_ENABLE`; true by
    /// default here, unlike ArduPilot's 0: a fence that was uploaded or
    /// set by the scenario is enforced unless FENCE_ENABLE is set to 0).
    pub enabled: bool,
    /// What a breach does.
    pub action: FenceAction,
    /// The highest the vehicle may be above home, m (PX4
    /// `GF_MAX_VER_DIST`, ArduPilot `FENCE_ALT_MAX`; None: no limit).
    pub max_alt_m: Option<Real>,
    /// How often the fence is checked, s of simulated time.
    pub check_interval_s: Real,
}

impl Default for FenceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            action: FenceAction::Hold,
            max_alt_m: None,
            check_interval_s: 0.1,
        }
    }
}

/// What the data-link (GCS heartbeat) loss failsafe does when it trips
/// (PX4 `NAV_DLL_ACT`, ArduPilot `FS_GCS_ENABLE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailsafeAction {
    /// No failsafe (the default of PX4 and ArduPilot).
    #[default]
    #[serde(alias = "none")]
    Disabled,
    /// Hold position (PX4 Hold; aircraft hover or loiter, ground vehicles stop).
    Hold,
    /// Return to launch (and land there).
    #[serde(rename = "return", alias = "rtl", alias = "return_to_launch")]
    ReturnToLaunch,
    /// Land where it is (aircraft only).
    Land,
}

impl FailsafeAction {
    /// The mode the action switches to (None when disabled).
    pub fn mode(self) -> Option<FlightMode> {
        match self {
            Self::Disabled => None,
            Self::Hold => Some(FlightMode::Hold),
            Self::ReturnToLaunch => Some(FlightMode::ReturnToLaunch),
            Self::Land => Some(FlightMode::Land),
        }
    }

    /// True when a vehicle of `kind` can carry the action out (only
    /// aircraft land).
    pub fn possible_for(self, kind: VehicleKind) -> bool {
        self != Self::Land || kind.is_aircraft()
    }
}

/// The battery levels (low, critical, emergency) and their actions (PX4
/// BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR, COM_LOW_BAT_ACT; ArduPilot
/// BATT_LOW_VOLT, BATT_CRT_VOLT, BATT_LOW_MAH, BATT_CRT_MAH,
/// BATT_FS_LOW_ACT, BATT_FS_CRT_ACT). A level is reached when any of its
/// enabled thresholds is crossed (a threshold of 0 is disabled); each
/// level is announced once, and its action taken once, when armed and
/// flying (ground vehicles: armed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryFailsafe {
    /// Low when the remaining fraction is below this (PX4 BAT_LOW_THR).
    pub low_remaining: Real,
    /// Critical below this fraction (PX4 BAT_CRIT_THR).
    pub critical_remaining: Real,
    /// Emergency below this fraction (PX4 BAT_EMERGEN_THR).
    pub emergency_remaining: Real,
    /// Low when the resting voltage is below this, V (ArduPilot
    /// BATT_LOW_VOLT).
    pub low_voltage_v: Real,
    /// Critical below this resting voltage, V (ArduPilot BATT_CRT_VOLT).
    pub critical_voltage_v: Real,
    /// Low when the remaining charge is below this, mAh (ArduPilot
    /// BATT_LOW_MAH).
    pub low_mah: Real,
    /// Critical below this remaining charge, mAh (ArduPilot BATT_CRT_MAH).
    pub critical_mah: Real,
    /// What the low level does (PX4: a warning only; ArduPilot
    /// BATT_FS_LOW_ACT).
    pub low_action: FailsafeAction,
    /// What the critical level does (PX4 COM_LOW_BAT_ACT; ArduPilot
    /// BATT_FS_CRT_ACT).
    pub critical_action: FailsafeAction,
    /// What the emergency level does (PX4: Land unless COM_LOW_BAT_ACT is
    /// 0; ArduPilot has no emergency level).
    pub emergency_action: FailsafeAction,
}

impl BatteryFailsafe {
    /// PX4's defaults: 15 %, 7 %, 5 %, warnings only (COM_LOW_BAT_ACT 0).
    pub const PX4: Self = Self {
        low_remaining: 0.15,
        critical_remaining: 0.07,
        emergency_remaining: 0.05,
        low_voltage_v: 0.0,
        critical_voltage_v: 0.0,
        low_mah: 0.0,
        critical_mah: 0.0,
        low_action: FailsafeAction::Disabled,
        critical_action: FailsafeAction::Disabled,
        emergency_action: FailsafeAction::Disabled,
    };
    /// ArduPilot's defaults: every threshold and action 0 (ArduCopter's
    /// BATT_LOW_VOLT 10.5 V is for a 3S pack and is not applied).
    pub const ARDUPILOT: Self = Self {
        low_remaining: 0.0,
        critical_remaining: 0.0,
        emergency_remaining: 0.0,
        ..Self::PX4
    };

    /// The level of a reading.
    pub fn level(&self, r: &crate::vehicle::battery::BatteryReading) -> BatteryLevel {
        let below = |v: Real, thr: Real| thr > 0.0 && v < thr;
        if below(r.remaining, self.emergency_remaining) {
            BatteryLevel::Emergency
        } else if below(r.remaining, self.critical_remaining)
            || below(r.resting_v, self.critical_voltage_v)
            || below(r.remaining_mah, self.critical_mah)
        {
            BatteryLevel::Critical
        } else if below(r.remaining, self.low_remaining)
            || below(r.resting_v, self.low_voltage_v)
            || below(r.remaining_mah, self.low_mah)
        {
            BatteryLevel::Low
        } else {
            BatteryLevel::Ok
        }
    }

    /// The action of a level (none for `Ok`).
    pub fn action(&self, level: BatteryLevel) -> FailsafeAction {
        match level {
            BatteryLevel::Ok => FailsafeAction::Disabled,
            BatteryLevel::Low => self.low_action,
            BatteryLevel::Critical => self.critical_action,
            BatteryLevel::Emergency => self.emergency_action,
        }
    }
}

impl Default for BatteryFailsafe {
    fn default() -> Self {
        Self::PX4
    }
}

/// How a multirotor descends in LAND and in the last phase of RTL: at
/// `fast_mps` down to `slow_from_m` above the ground, slowing linearly to
/// `slow_mps` at `slow_at_m`, and at `slow_mps` below (PX4
/// MPC_Z_V_AUTO_DN, MPC_LAND_ALT1, MPC_LAND_ALT2, MPC_LAND_SPEED;
/// ArduPilot WPNAV_SPEED_DN or LAND_SPEED_HIGH above LAND_ALT_LOW,
/// LAND_SPEED below, which is `slow_from_m == slow_at_m`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DescentProfile {
    /// Descent speed high up, m/s (PX4 MPC_Z_V_AUTO_DN, ArduPilot
    /// WPNAV_SPEED_DN).
    pub fast_mps: Real,
    /// When positive, the landing descent speed high up instead of
    /// `fast_mps`, m/s (ArduPilot LAND_SPEED_HIGH; 0: `fast_mps`).
    pub land_high_mps: Real,
    /// Height above the ground where the slowdown starts, m.
    pub slow_from_m: Real,
    /// Height above the ground from which `slow_mps` holds, m.
    pub slow_at_m: Real,
    /// Descent speed near the ground, m/s.
    pub slow_mps: Real,
}

impl DescentProfile {
    /// PX4's defaults: 1.5 m/s down to 10 m, 0.7 m/s from 5 m.
    pub const PX4: Self = Self {
        fast_mps: 1.5,
        land_high_mps: 0.0,
        slow_from_m: 10.0,
        slow_at_m: 5.0,
        slow_mps: 0.7,
    };
    /// ArduCopter's defaults: WPNAV_SPEED_DN 1.5 m/s (LAND_SPEED_HIGH 0)
    /// down to LAND_ALT_LOW 10 m, LAND_SPEED 0.5 m/s below.
    pub const ARDUPILOT: Self = Self {
        fast_mps: 1.5,
        land_high_mps: 0.0,
        slow_from_m: 10.0,
        slow_at_m: 10.0,
        slow_mps: 0.5,
    };

    /// The descent speed at `height_m` above the ground, m/s.
    pub fn speed_at(&self, height_m: Real) -> Real {
        let fast = if self.land_high_mps > 0.0 {
            self.land_high_mps
        } else {
            self.fast_mps
        };
        if height_m >= self.slow_from_m {
            fast
        } else if height_m <= self.slow_at_m || self.slow_from_m <= self.slow_at_m {
            self.slow_mps
        } else {
            let f = (height_m - self.slow_at_m) / (self.slow_from_m - self.slow_at_m);
            self.slow_mps + f * (fast - self.slow_mps)
        }
    }
}
