//! The parameter tables: where each parameter's value lives ([`Slot`]),
//! the autopilot parameters of each flavor as static tables, their ranges
//! and the action codes they carry. The protocol that serves them is the
//! parent module.

use crate::link::dialect::MavParamType;
use crate::link::flavor::Flavor;
use crate::link::ids::SystemId;
use crate::math::Real;
use crate::vehicle::{Agent, FailsafeAction};

/// Where a parameter's value lives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Slot {
    /// An airframe parameter of the agent (by name).
    Airframe,
    /// Another name of airframe parameter `.0` (its entry index), in
    /// units `.1` times its own (ArduPilot's WPNAV_SPEED, cm/s, for
    /// MC_SPD_XY_MAX, m/s).
    AirframeAlias(u16, Real),
    /// `AgentConfig::takeoff_alt_m`, scaled (1 = m, 100 = cm).
    TakeoffAlt(Real),
    /// `AgentConfig::rtl_alt_m`, scaled.
    RtlAlt(Real),
    /// `AgentConfig::setpoint_timeout_s`.
    OffboardLoss,
    /// `AgentConfig::datalink_loss_timeout_s`.
    DatalinkLossTimeout,
    /// `AgentConfig::datalink_loss_action`, numbered per flavor.
    DatalinkLossAction,
    /// `AgentConfig::disarm_preflight_s`.
    DisarmPreflight,
    /// `AgentConfig::disarm_land_s`.
    DisarmLand,
    /// A field of `AgentConfig::descent`, scaled (1 = m or m/s, 100 = cm
    /// or cm/s).
    Descent(DescentField, Real),
    /// `AgentConfig::stick_loss_timeout_s`.
    StickLossTimeout,
    /// `AgentConfig::stick_loss_action`, numbered per flavor.
    StickLossAction,
    /// SYS_FAILURE_EN: MAV_CMD_INJECT_FAILURE honoured.
    FailureInjection,
    /// COM_ACT_FAIL_ACT: the motor-failure action.
    MotorFailureAction,
    /// A field of `AgentConfig::follow`.
    Follow(FollowField),
    /// `AgentConfig::fence.action`, numbered per flavor; the code last set
    /// (ArduPilot has several codes for one action).
    FenceAction(Real),
    /// `AgentConfig::fence.enabled` (0/1).
    FenceEnable,
    /// `AgentConfig::fence.max_alt_m`, m (0: none).
    FenceAltMax,
    /// A threshold of `AgentConfig::battery_failsafe`.
    BatteryThreshold(BatteryField),
    /// PX4 COM_LOW_BAT_ACT (the critical and emergency actions); the code
    /// last set.
    Px4LowBatAct(Real),
    /// ArduPilot BATT_FS_LOW_ACT (false) or BATT_FS_CRT_ACT (true); the
    /// code last set.
    ApBatteryAct(bool, Real),
    /// The pack's capacity, mAh (read-only: set in the params file).
    BatteryCapacity,
    /// The pack's cell count (read-only: set in the params file).
    BatteryCells,
    /// `AgentConfig::position_loss_timeout_s` (PX4 COM_POS_FS_DELAY).
    PositionLossDelay,
    /// `AgentConfig::position_loss_action` as ArduCopter's FS_EKF_ACTION
    /// (1 Land, 2 AltHold, 3 Land even in Stabilize); the code last set.
    EkfAction(Real),
    /// A value kept here (identity, arming checks…).
    Local(Real),
    /// The system ID, in a table: [`seeded`] makes it a `Local` holding
    /// the vehicle's.
    SysId,
}

/// FS_EKF_ACTION of a position-loss action: Land 1, Hold (flown as
/// ArduCopter's AltHold: level, altitude held, no position) 2.
pub(super) fn ekf_action_code(action: FailsafeAction) -> Real {
    match action {
        FailsafeAction::Hold => 2.0,
        _ => 1.0,
    }
}

/// Which threshold of [`crate::vehicle::BatteryFailsafe`] a parameter
/// holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum BatteryField {
    LowRemaining,
    CriticalRemaining,
    EmergencyRemaining,
    LowVoltage,
    CriticalVoltage,
    LowMah,
    CriticalMah,
}

/// Which field of [`crate::vehicle::DescentProfile`] a parameter holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum DescentField {
    Fast,
    LandHigh,
    SlowFrom,
    SlowAt,
    Slow,
}

/// The follow-mode settings served as parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum FollowField {
    Height,
    Distance,
    AngleDeg,
    Responsiveness,
    Enable,
    /// ArduPilot FOLL_OFS_X/Y/Z (0, 1, 2).
    Offset(usize),
    /// ArduPilot FOLL_SYSID (0: FOLLOW_TARGET messages).
    Sysid,
}

pub(super) fn int_type(flavor: Flavor, ardupilot: MavParamType) -> MavParamType {
    match flavor {
        // PX4 has only INT32 and REAL32.
        Flavor::Px4 => MavParamType::MAV_PARAM_TYPE_INT32,
        Flavor::Ardupilot => ardupilot,
    }
}

/// PX4 COM_ACT_FAIL_ACT of an action: 0 disabled, 1 Auto Loiter (Hold),
/// 2 Auto Land, 3 Auto RTL (4, Terminate, is not taken).
pub(super) fn motor_failure_code(action: FailsafeAction) -> i32 {
    match action {
        FailsafeAction::Disabled => 0,
        FailsafeAction::Hold => 1,
        FailsafeAction::Land => 2,
        FailsafeAction::ReturnToLaunch => 3,
    }
}

/// The action of a COM_ACT_FAIL_ACT value, or None.
pub(super) fn motor_failure_action(code: Real) -> Option<FailsafeAction> {
    [
        FailsafeAction::Disabled,
        FailsafeAction::Hold,
        FailsafeAction::Land,
        FailsafeAction::ReturnToLaunch,
    ]
    .into_iter()
    .find(|&a| Real::from(motor_failure_code(a)) == code)
}

/// The valid range of a local (autopilot) parameter, in its wire units:
/// m or cm for altitudes as the flavor has them, s for timeouts, the
/// action codes for the failsafe action (which then also has to be one the
/// flavor and vehicle take). Documented in `docs/parameters.md`.
pub fn local_range(name: &str) -> Option<(Real, Real)> {
    Some(match name {
        "MAV_SYS_ID" | "SYSID_THISMAV" => (1.0, 255.0),
        "MIS_TAKEOFF_ALT" | "RTL_RETURN_ALT" => (0.1, 10_000.0),
        "PILOT_TKOFF_ALT" | "RTL_ALT" => (10.0, 1_000_000.0),
        "SYS_FAILURE_EN" => (0.0, 1.0),
        "COM_ACT_FAIL_ACT" => (0.0, 3.0),
        "ARMING_CHECK" => (0.0, 2_147_483_647.0),
        "COM_OF_LOSS_T" | "GUID_TIMEOUT" => (0.01, 60.0),
        "COM_DL_LOSS_T" | "FS_GCS_TIMEOUT" => (1.0, 300.0),
        "NAV_DLL_ACT" => (0.0, 7.0),
        "FS_GCS_ENABLE" => (0.0, 7.0),
        "COM_DISARM_PRFLT" | "COM_DISARM_LAND" => (-1.0, 3600.0),
        "DISARM_DELAY" => (0.0, 127.0),
        "MPC_Z_V_AUTO_DN" => (0.5, 4.0),
        "MPC_LAND_SPEED" => (0.1, 4.0),
        "MPC_LAND_ALT1" | "MPC_LAND_ALT2" => (0.0, 122.0),
        "WPNAV_SPEED_DN" => (10.0, 500.0),
        "LAND_SPEED" => (30.0, 200.0),
        "LAND_SPEED_HIGH" => (0.0, 500.0),
        "LAND_ALT_LOW" => (100.0, 10_000.0),
        "FLW_TGT_HT" => (8.0, 1000.0),
        "FLW_TGT_DST" => (1.0, 1000.0),
        "FLW_TGT_FA" => (-180.0, 180.0),
        "FLW_TGT_RS" => (0.0, 1.0),
        "FLW_TGT_ALT_M" => (0.0, 2.0),
        "FLW_TGT_MAX_VEL" => (0.0, 100.0),
        "COM_RC_LOSS_T" => (0.0, 35.0),
        "NAV_RCL_ACT" => (0.0, 3.0),
        "FS_THR_ENABLE" => (0.0, 3.0),
        "FOLL_ENABLE" => (0.0, 1.0),
        "FOLL_OFS_X" | "FOLL_OFS_Y" | "FOLL_OFS_Z" => (-100.0, 100.0),
        "FOLL_SYSID" => (0.0, 255.0),
        "GF_ACTION" | "FENCE_ACTION" => (0.0, 5.0),
        "GF_MAX_VER_DIST" | "FENCE_ALT_MAX" => (0.0, 10_000.0),
        "FENCE_ENABLE" => (0.0, 1.0),
        // PX4 documents 0.12–0.5, 0.05–0.25 and 0.03–0.1; the upper ends
        // are widened so that a test can raise the levels.
        "BAT_LOW_THR" => (0.12, 0.9),
        "BAT_CRIT_THR" => (0.05, 0.9),
        "BAT_EMERGEN_THR" => (0.03, 0.9),
        "COM_LOW_BAT_ACT" => (0.0, 3.0),
        "BATT_LOW_VOLT" | "BATT_CRT_VOLT" => (0.0, 1000.0),
        "BATT_LOW_MAH" | "BATT_CRT_MAH" => (0.0, 1e6),
        "BATT_FS_LOW_ACT" | "BATT_FS_CRT_ACT" => (0.0, 7.0),
        "BAT1_CAPACITY" | "BATT_CAPACITY" => (10.0, 1e6),
        "BAT1_N_CELLS" => (1.0, 24.0),
        "COM_POS_FS_DELAY" => (1.0, 100.0),
        "FS_EKF_ACTION" => (1.0, 3.0),
        _ => return None,
    })
}

/// The threshold `f` of `fs`.
pub(super) fn battery_field(
    fs: &mut crate::vehicle::BatteryFailsafe,
    f: BatteryField,
) -> &mut Real {
    match f {
        BatteryField::LowRemaining => &mut fs.low_remaining,
        BatteryField::CriticalRemaining => &mut fs.critical_remaining,
        BatteryField::EmergencyRemaining => &mut fs.emergency_remaining,
        BatteryField::LowVoltage => &mut fs.low_voltage_v,
        BatteryField::CriticalVoltage => &mut fs.critical_voltage_v,
        BatteryField::LowMah => &mut fs.low_mah,
        BatteryField::CriticalMah => &mut fs.critical_mah,
    }
}

/// ArduPilot BATT_FS_LOW_ACT (`critical` false) or BATT_FS_CRT_ACT of the
/// agent's battery failsafe (0 for an action its kind has no code for).
pub(super) fn ap_battery_code(agent: &Agent, critical: bool) -> Real {
    let fs = &agent.config().battery_failsafe;
    let action = if critical {
        fs.critical_action
    } else {
        fs.low_action
    };
    Real::from(Flavor::ardupilot_battery_code(agent.kind(), action).unwrap_or(0))
}

/// ArduCopter's names of multirotor airframe parameters: (name, airframe
/// parameter, its units per the airframe parameter's).
pub(super) const ARDUPILOT_MC_ALIASES: &[(&str, &str, Real)] = &[
    ("WPNAV_SPEED", "MC_SPD_XY_MAX", 100.0),
    ("WPNAV_ACCEL", "MC_ACC_XY_MAX", 100.0),
    ("PSC_POSXY_P", "MC_POS_P", 1.0),
    ("PSC_VELXY_P", "MC_VXY_P", 1.0),
    ("PSC_VELXY_I", "MC_VXY_I", 1.0),
    ("PSC_VELXY_D", "MC_VXY_D", 1.0),
];

/// MAVLink's parameter types, short.
pub(super) const REAL: MavParamType = MavParamType::MAV_PARAM_TYPE_REAL32;
pub(super) const INT8: MavParamType = MavParamType::MAV_PARAM_TYPE_INT8;
pub(super) const INT16: MavParamType = MavParamType::MAV_PARAM_TYPE_INT16;
pub(super) const INT32: MavParamType = MavParamType::MAV_PARAM_TYPE_INT32;

/// A local (autopilot) parameter of a flavor's table: its name, its wire
/// type and where its value lives. A slot that carries a code (the fence,
/// battery and position-loss actions, the system ID) holds a placeholder
/// here: [`seeded`] fills in the vehicle's value.
pub(super) type LocalSpec = (&'static str, MavParamType, Slot);

/// A placeholder code, replaced by [`seeded`].
pub(super) const SEED: Real = 0.0;

/// PX4's autopilot parameters, after the airframe's (every kind).
pub(super) const PX4_LOCAL: &[LocalSpec] = &[
    ("MAV_SYS_ID", INT32, Slot::SysId),
    ("MIS_TAKEOFF_ALT", REAL, Slot::TakeoffAlt(1.0)),
    ("RTL_RETURN_ALT", REAL, Slot::RtlAlt(1.0)),
    ("SYS_FAILURE_EN", INT32, Slot::FailureInjection),
    ("COM_ACT_FAIL_ACT", INT32, Slot::MotorFailureAction),
    ("COM_OF_LOSS_T", REAL, Slot::OffboardLoss),
    // INT32 in PX4 (whole seconds), unlike COM_OF_LOSS_T.
    ("COM_DL_LOSS_T", INT32, Slot::DatalinkLossTimeout),
    ("NAV_DLL_ACT", INT32, Slot::DatalinkLossAction),
    ("COM_DISARM_PRFLT", REAL, Slot::DisarmPreflight),
    ("COM_DISARM_LAND", REAL, Slot::DisarmLand),
    ("COM_RC_LOSS_T", REAL, Slot::StickLossTimeout),
    ("NAV_RCL_ACT", INT32, Slot::StickLossAction),
    ("FLW_TGT_HT", REAL, Slot::Follow(FollowField::Height)),
    ("FLW_TGT_DST", REAL, Slot::Follow(FollowField::Distance)),
    ("FLW_TGT_FA", REAL, Slot::Follow(FollowField::AngleDeg)),
    (
        "FLW_TGT_RS",
        REAL,
        Slot::Follow(FollowField::Responsiveness),
    ),
    ("FLW_TGT_ALT_M", INT32, Slot::Local(0.0)),
    ("FLW_TGT_MAX_VEL", REAL, Slot::Local(5.0)),
    ("GF_ACTION", INT32, Slot::FenceAction(SEED)),
    ("GF_MAX_VER_DIST", REAL, Slot::FenceAltMax),
    (
        "BAT_LOW_THR",
        REAL,
        Slot::BatteryThreshold(BatteryField::LowRemaining),
    ),
    (
        "BAT_CRIT_THR",
        REAL,
        Slot::BatteryThreshold(BatteryField::CriticalRemaining),
    ),
    (
        "BAT_EMERGEN_THR",
        REAL,
        Slot::BatteryThreshold(BatteryField::EmergencyRemaining),
    ),
    ("COM_LOW_BAT_ACT", INT32, Slot::Px4LowBatAct(SEED)),
    ("BAT1_CAPACITY", REAL, Slot::BatteryCapacity),
    ("BAT1_N_CELLS", INT32, Slot::BatteryCells),
    ("COM_POS_FS_DELAY", INT32, Slot::PositionLossDelay),
];

/// ArduPilot's autopilot parameters, after the airframe's (every kind).
pub(super) const ARDUPILOT_LOCAL: &[LocalSpec] = &[
    ("FS_EKF_ACTION", INT8, Slot::EkfAction(SEED)),
    ("SYSID_THISMAV", INT16, Slot::SysId),
    ("ARMING_CHECK", INT32, Slot::Local(1.0)),
    ("RTL_ALT", INT32, Slot::RtlAlt(100.0)),
    ("PILOT_TKOFF_ALT", REAL, Slot::TakeoffAlt(100.0)),
    ("GUID_TIMEOUT", REAL, Slot::OffboardLoss),
    ("FS_GCS_ENABLE", INT8, Slot::DatalinkLossAction),
    ("FS_GCS_TIMEOUT", REAL, Slot::DatalinkLossTimeout),
    ("DISARM_DELAY", INT8, Slot::DisarmPreflight),
    ("FS_THR_ENABLE", INT8, Slot::StickLossAction),
    ("FOLL_ENABLE", INT8, Slot::Follow(FollowField::Enable)),
    ("FOLL_OFS_X", REAL, Slot::Follow(FollowField::Offset(0))),
    ("FOLL_OFS_Y", REAL, Slot::Follow(FollowField::Offset(1))),
    ("FOLL_OFS_Z", REAL, Slot::Follow(FollowField::Offset(2))),
    ("FOLL_SYSID", INT16, Slot::Follow(FollowField::Sysid)),
    ("FENCE_ENABLE", INT8, Slot::FenceEnable),
    ("FENCE_ACTION", INT8, Slot::FenceAction(SEED)),
    ("FENCE_ALT_MAX", REAL, Slot::FenceAltMax),
    (
        "BATT_LOW_VOLT",
        REAL,
        Slot::BatteryThreshold(BatteryField::LowVoltage),
    ),
    (
        "BATT_CRT_VOLT",
        REAL,
        Slot::BatteryThreshold(BatteryField::CriticalVoltage),
    ),
    (
        "BATT_LOW_MAH",
        REAL,
        Slot::BatteryThreshold(BatteryField::LowMah),
    ),
    (
        "BATT_CRT_MAH",
        REAL,
        Slot::BatteryThreshold(BatteryField::CriticalMah),
    ),
    ("BATT_FS_LOW_ACT", INT8, Slot::ApBatteryAct(false, SEED)),
    ("BATT_FS_CRT_ACT", INT8, Slot::ApBatteryAct(true, SEED)),
    ("BATT_CAPACITY", INT32, Slot::BatteryCapacity),
];

/// PX4's descent profile of a copter (after the other parameters).
pub(super) const PX4_COPTER_DESCENT: &[LocalSpec] = &[
    (
        "MPC_Z_V_AUTO_DN",
        REAL,
        Slot::Descent(DescentField::Fast, 1.0),
    ),
    (
        "MPC_LAND_ALT1",
        REAL,
        Slot::Descent(DescentField::SlowFrom, 1.0),
    ),
    (
        "MPC_LAND_ALT2",
        REAL,
        Slot::Descent(DescentField::SlowAt, 1.0),
    ),
    (
        "MPC_LAND_SPEED",
        REAL,
        Slot::Descent(DescentField::Slow, 1.0),
    ),
];

/// ArduCopter's descent profile, cm and cm/s (after its aliases).
pub(super) const ARDUPILOT_COPTER_DESCENT: &[LocalSpec] = &[
    (
        "WPNAV_SPEED_DN",
        REAL,
        Slot::Descent(DescentField::Fast, 100.0),
    ),
    (
        "LAND_SPEED_HIGH",
        REAL,
        Slot::Descent(DescentField::LandHigh, 100.0),
    ),
    (
        "LAND_ALT_LOW",
        REAL,
        Slot::Descent(DescentField::SlowFrom, 100.0),
    ),
    ("LAND_SPEED", REAL, Slot::Descent(DescentField::Slow, 100.0)),
];

/// `slot` with the vehicle's own code where the table holds a placeholder.
pub(super) fn seeded(slot: Slot, agent: &Agent, flavor: Flavor, sysid: SystemId) -> Slot {
    let c = agent.config();
    match slot {
        Slot::SysId => Slot::Local(Real::from(sysid.get())),
        Slot::FenceAction(_) => {
            Slot::FenceAction(Real::from(flavor.fence_action_code(c.fence.action)))
        }
        Slot::Px4LowBatAct(_) => {
            Slot::Px4LowBatAct(Real::from(Flavor::px4_low_bat_code(&c.battery_failsafe)))
        }
        Slot::ApBatteryAct(critical, _) => {
            Slot::ApBatteryAct(critical, ap_battery_code(agent, critical))
        }
        Slot::EkfAction(_) => Slot::EkfAction(ekf_action_code(c.position_loss_action)),
        other => other,
    }
}
