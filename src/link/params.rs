//! The MAVLink parameter protocol of one vehicle: the airframe parameters of
//! the agent plus the autopilot parameters clients themselves read, per
//! flavor. Integers travel bytewise in the float under PX4 and C-cast under
//! ArduPilot; the PARAM_VALUE echo carries the stored name, type and value.
//!
//! Serving is O(1) per value: the airframe values are cached here (and
//! refreshed in one pass after a successful set), names are looked up in a
//! hash map. A PARAM_REQUEST_LIST is not answered in one burst: as PX4
//! does, the list is streamed, [`LIST_RATE_HZ`] values per second of
//! simulated time per reply link, from [`ParamServer::tick`] (called every
//! physics tick). A request while a list is still streaming on that link
//! does not queue another list: the cursor carries on and sends one full
//! round from where it is. A paused simulation streams nothing.
//!
//! A PARAM_SET with a value out of the parameter's range (see
//! `docs/parameters.md`), one that would break the model, or one that is
//! not finite is refused: the PARAM_VALUE echo carries the value still in
//! force, and the requester also gets PARAM_ERROR
//! `MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE` (both flavors).

use mavlink::MavHeader;

use crate::link::dialect::*;
use crate::link::endpoint::LinkSel;
use crate::link::flavor::Flavor;
use crate::link::ids::reply_target;
use crate::math::Real;
use crate::vehicle::{Agent, FailsafeAction};

/// Where a parameter's value lives.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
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
}

/// FS_EKF_ACTION of a position-loss action: Land 1, Hold (flown as
/// ArduCopter's AltHold: level, altitude held, no position) 2.
fn ekf_action_code(action: FailsafeAction) -> Real {
    match action {
        FailsafeAction::Hold => 2.0,
        _ => 1.0,
    }
}

/// Which threshold of [`crate::vehicle::BatteryFailsafe`] a parameter
/// holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BatteryField {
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
enum DescentField {
    Fast,
    LandHigh,
    SlowFrom,
    SlowAt,
    Slow,
}

/// The follow-mode settings served as parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FollowField {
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

#[derive(Debug, Clone)]
struct Entry {
    name: String,
    kind: MavParamType,
    slot: Slot,
    /// Valid range of a local parameter, in its wire units (airframe
    /// parameters are checked by the params validation).
    range: Option<(Real, Real)>,
}

/// PARAM_VALUE messages per second of simulated time that a streamed
/// parameter list sends on one link (PX4 spreads its list over a few
/// seconds too).
pub const LIST_RATE_HZ: Real = 400.0;

/// At most this many PARAM_VALUE of one list per tick (a long tick, at a
/// low physics rate, does not burst).
pub const LIST_BURST: usize = 8;

/// A parameter list being streamed to one link.
#[derive(Debug, Clone, Copy)]
struct ListCursor {
    link: LinkSel,
    /// The index sent next.
    next: usize,
    /// Values still to send in this round.
    remaining: usize,
    /// Values that may go out now (fractional credit of the rate).
    credit: Real,
}

/// The parameter table and protocol of one vehicle.
#[derive(Debug, Clone)]
pub struct ParamServer {
    flavor: Flavor,
    /// This vehicle's system ID.
    sysid: u8,
    /// The first system ID of the fleet (FOLL_SYSID maps to agent indices
    /// from it).
    pub first_sysid: u8,
    entries: Vec<Entry>,
    /// Entry indices sorted by name (a binary search finds one: a few
    /// hundred bytes per vehicle where a hash map took kilobytes).
    index: Vec<u16>,
    /// The airframe values (entries `0..airframe.len()`), cached.
    airframe: Vec<Real>,
    /// Lists being streamed, one per reply link.
    lists: Vec<ListCursor>,
    /// Simulated time of the last [`ParamServer::tick`].
    last_tick_s: Option<Real>,
}

fn int_type(flavor: Flavor, ardupilot: MavParamType) -> MavParamType {
    match flavor {
        // PX4 has only INT32 and REAL32.
        Flavor::Px4 => MavParamType::MAV_PARAM_TYPE_INT32,
        Flavor::Ardupilot => ardupilot,
    }
}

/// PX4 COM_ACT_FAIL_ACT of an action: 0 disabled, 1 Auto Loiter (Hold),
/// 2 Auto Land, 3 Auto RTL (4, Terminate, is not taken).
fn motor_failure_code(action: FailsafeAction) -> i32 {
    match action {
        FailsafeAction::Disabled => 0,
        FailsafeAction::Hold => 1,
        FailsafeAction::Land => 2,
        FailsafeAction::ReturnToLaunch => 3,
    }
}

/// The action of a COM_ACT_FAIL_ACT value, or None.
fn motor_failure_action(code: Real) -> Option<FailsafeAction> {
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
fn battery_field(fs: &mut crate::vehicle::BatteryFailsafe, f: BatteryField) -> &mut Real {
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
fn ap_battery_code(agent: &Agent, critical: bool) -> Real {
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
const ARDUPILOT_MC_ALIASES: &[(&str, &str, Real)] = &[
    ("WPNAV_SPEED", "MC_SPD_XY_MAX", 100.0),
    ("WPNAV_ACCEL", "MC_ACC_XY_MAX", 100.0),
    ("PSC_POSXY_P", "MC_POS_P", 1.0),
    ("PSC_VELXY_P", "MC_VXY_P", 1.0),
    ("PSC_VELXY_I", "MC_VXY_I", 1.0),
    ("PSC_VELXY_D", "MC_VXY_D", 1.0),
];

impl ParamServer {
    /// The table of `agent` under `flavor`, with indices stable for the run.
    pub fn new(agent: &Agent, flavor: Flavor, sysid: u8) -> Self {
        let real = MavParamType::MAV_PARAM_TYPE_REAL32;
        let airframe_params = agent.airframe_params();
        let airframe: Vec<Real> = airframe_params.iter().map(|(_, _, v)| *v).collect();
        let mut entries: Vec<Entry> = airframe_params
            .into_iter()
            .map(|(name, int, _)| Entry {
                name,
                kind: if int {
                    int_type(flavor, MavParamType::MAV_PARAM_TYPE_INT32)
                } else {
                    real
                },
                slot: Slot::Airframe,
                range: None,
            })
            .collect();
        let e = |name: &str, kind: MavParamType, slot: Slot| Entry {
            name: name.to_string(),
            kind,
            slot,
            range: local_range(name),
        };
        let fence_code = Real::from(flavor.fence_action_code(agent.config().fence.action));
        match flavor {
            Flavor::Px4 => entries.extend([
                e(
                    "MAV_SYS_ID",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::Local(f64::from(sysid)),
                ),
                e("MIS_TAKEOFF_ALT", real, Slot::TakeoffAlt(1.0)),
                e("RTL_RETURN_ALT", real, Slot::RtlAlt(1.0)),
                e(
                    "SYS_FAILURE_EN",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::FailureInjection,
                ),
                e(
                    "COM_ACT_FAIL_ACT",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::MotorFailureAction,
                ),
                e("COM_OF_LOSS_T", real, Slot::OffboardLoss),
                // INT32 in PX4 (whole seconds), unlike COM_OF_LOSS_T.
                e(
                    "COM_DL_LOSS_T",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::DatalinkLossTimeout,
                ),
                e(
                    "NAV_DLL_ACT",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::DatalinkLossAction,
                ),
                e("COM_DISARM_PRFLT", real, Slot::DisarmPreflight),
                e("COM_DISARM_LAND", real, Slot::DisarmLand),
                e("COM_RC_LOSS_T", real, Slot::StickLossTimeout),
                e(
                    "NAV_RCL_ACT",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::StickLossAction,
                ),
                e("FLW_TGT_HT", real, Slot::Follow(FollowField::Height)),
                e("FLW_TGT_DST", real, Slot::Follow(FollowField::Distance)),
                e("FLW_TGT_FA", real, Slot::Follow(FollowField::AngleDeg)),
                e(
                    "FLW_TGT_RS",
                    real,
                    Slot::Follow(FollowField::Responsiveness),
                ),
                e(
                    "FLW_TGT_ALT_M",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::Local(0.0),
                ),
                e("FLW_TGT_MAX_VEL", real, Slot::Local(5.0)),
                e(
                    "GF_ACTION",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::FenceAction(fence_code),
                ),
                e("GF_MAX_VER_DIST", real, Slot::FenceAltMax),
                e(
                    "BAT_LOW_THR",
                    real,
                    Slot::BatteryThreshold(BatteryField::LowRemaining),
                ),
                e(
                    "BAT_CRIT_THR",
                    real,
                    Slot::BatteryThreshold(BatteryField::CriticalRemaining),
                ),
                e(
                    "BAT_EMERGEN_THR",
                    real,
                    Slot::BatteryThreshold(BatteryField::EmergencyRemaining),
                ),
                e(
                    "COM_LOW_BAT_ACT",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::Px4LowBatAct(Real::from(Flavor::px4_low_bat_code(
                        &agent.config().battery_failsafe,
                    ))),
                ),
                e("BAT1_CAPACITY", real, Slot::BatteryCapacity),
                e(
                    "BAT1_N_CELLS",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::BatteryCells,
                ),
                e(
                    "COM_POS_FS_DELAY",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::PositionLossDelay,
                ),
            ]),
            Flavor::Ardupilot => entries.extend([
                e(
                    "FS_EKF_ACTION",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::EkfAction(ekf_action_code(agent.config().position_loss_action)),
                ),
                e(
                    "SYSID_THISMAV",
                    MavParamType::MAV_PARAM_TYPE_INT16,
                    Slot::Local(f64::from(sysid)),
                ),
                e(
                    "ARMING_CHECK",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::Local(1.0),
                ),
                e(
                    "RTL_ALT",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::RtlAlt(100.0),
                ),
                e("PILOT_TKOFF_ALT", real, Slot::TakeoffAlt(100.0)),
                e("GUID_TIMEOUT", real, Slot::OffboardLoss),
                e(
                    "FS_GCS_ENABLE",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::DatalinkLossAction,
                ),
                e("FS_GCS_TIMEOUT", real, Slot::DatalinkLossTimeout),
                e(
                    "DISARM_DELAY",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::DisarmPreflight,
                ),
                e(
                    "FS_THR_ENABLE",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::StickLossAction,
                ),
                e(
                    "FOLL_ENABLE",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::Follow(FollowField::Enable),
                ),
                e("FOLL_OFS_X", real, Slot::Follow(FollowField::Offset(0))),
                e("FOLL_OFS_Y", real, Slot::Follow(FollowField::Offset(1))),
                e("FOLL_OFS_Z", real, Slot::Follow(FollowField::Offset(2))),
                e(
                    "FOLL_SYSID",
                    MavParamType::MAV_PARAM_TYPE_INT16,
                    Slot::Follow(FollowField::Sysid),
                ),
                e(
                    "FENCE_ENABLE",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::FenceEnable,
                ),
                e(
                    "FENCE_ACTION",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::FenceAction(fence_code),
                ),
                e("FENCE_ALT_MAX", real, Slot::FenceAltMax),
                e(
                    "BATT_LOW_VOLT",
                    real,
                    Slot::BatteryThreshold(BatteryField::LowVoltage),
                ),
                e(
                    "BATT_CRT_VOLT",
                    real,
                    Slot::BatteryThreshold(BatteryField::CriticalVoltage),
                ),
                e(
                    "BATT_LOW_MAH",
                    real,
                    Slot::BatteryThreshold(BatteryField::LowMah),
                ),
                e(
                    "BATT_CRT_MAH",
                    real,
                    Slot::BatteryThreshold(BatteryField::CriticalMah),
                ),
                e(
                    "BATT_FS_LOW_ACT",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::ApBatteryAct(false, ap_battery_code(agent, false)),
                ),
                e(
                    "BATT_FS_CRT_ACT",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::ApBatteryAct(true, ap_battery_code(agent, true)),
                ),
                e(
                    "BATT_CAPACITY",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::BatteryCapacity,
                ),
            ]),
        }
        if agent.kind().flies_as_copter() && flavor == Flavor::Ardupilot {
            // ArduCopter's names for the position controller's gains and
            // limits (the flavour's defaults: scenario::ARDUPILOT_MULTIROTOR_TUNING).
            for (name, of, k) in ARDUPILOT_MC_ALIASES {
                if let Some(i) = entries.iter().position(|e| e.name == *of) {
                    entries.push(e(name, real, Slot::AirframeAlias(i as u16, *k)));
                }
            }
        }
        if agent.kind().flies_as_copter() {
            use DescentField::*;
            let d = |name: &str, f: DescentField, k: Real| e(name, real, Slot::Descent(f, k));
            match flavor {
                Flavor::Px4 => entries.extend([
                    d("MPC_Z_V_AUTO_DN", Fast, 1.0),
                    d("MPC_LAND_ALT1", SlowFrom, 1.0),
                    d("MPC_LAND_ALT2", SlowAt, 1.0),
                    d("MPC_LAND_SPEED", Slow, 1.0),
                ]),
                Flavor::Ardupilot => entries.extend([
                    d("WPNAV_SPEED_DN", Fast, 100.0),
                    d("LAND_SPEED_HIGH", LandHigh, 100.0),
                    d("LAND_ALT_LOW", SlowFrom, 100.0),
                    d("LAND_SPEED", Slow, 100.0),
                ]),
            }
        }
        entries.shrink_to_fit();
        let mut index: Vec<u16> = (0..entries.len() as u16).collect();
        index.sort_by(|&a, &b| {
            entries[usize::from(a)]
                .name
                .cmp(&entries[usize::from(b)].name)
        });
        Self {
            flavor,
            sysid,
            first_sysid: 1,
            entries,
            index,
            airframe,
            lists: Vec::new(),
            last_tick_s: None,
        }
    }

    /// Number of parameters.
    pub fn count(&self) -> usize {
        self.entries.len()
    }

    /// The valid range `(min, max)` of parameter `name` in its wire units,
    /// when it is a local (autopilot) parameter; airframe parameters have
    /// theirs in [`crate::params::ranges`].
    pub fn local_range(&self, name: &str) -> Option<(Real, Real)> {
        self.find_name(name).and_then(|i| self.entries[i].range)
    }

    /// True while a parameter list is still streaming on some link.
    pub fn listing(&self) -> bool {
        !self.lists.is_empty()
    }

    fn value(&self, agent: &Agent, i: usize) -> Real {
        let e = &self.entries[i];
        let c = agent.config();
        match e.slot {
            Slot::Airframe => self.airframe.get(i).copied().unwrap_or(f64::NAN),
            Slot::AirframeAlias(of, k) => self
                .airframe
                .get(usize::from(of))
                .map_or(f64::NAN, |v| v * k),
            Slot::TakeoffAlt(k) => c.takeoff_alt_m * k,
            Slot::RtlAlt(k) => c.rtl_alt_m * k,
            Slot::OffboardLoss => c.setpoint_timeout_s,
            Slot::DatalinkLossTimeout => c.datalink_loss_timeout_s,
            Slot::DatalinkLossAction => {
                Real::from(self.flavor.datalink_loss_code(c.datalink_loss_action))
            }
            Slot::DisarmPreflight => c.disarm_preflight_s,
            Slot::DisarmLand => c.disarm_land_s,
            Slot::Descent(f, k) => {
                let d = &c.descent;
                k * match f {
                    DescentField::Fast => d.fast_mps,
                    DescentField::LandHigh => d.land_high_mps,
                    DescentField::SlowFrom => d.slow_from_m,
                    DescentField::SlowAt => d.slow_at_m,
                    DescentField::Slow => d.slow_mps,
                }
            }
            Slot::StickLossTimeout => c.stick_loss_timeout_s,
            Slot::StickLossAction => Real::from(self.flavor.stick_loss_code(c.stick_loss_action)),
            Slot::FailureInjection => Real::from(u8::from(c.failure_injection)),
            Slot::MotorFailureAction => Real::from(motor_failure_code(c.motor_failure_action)),
            Slot::Follow(f) => {
                let fc = &c.follow;
                match f {
                    FollowField::Height => fc.height_m,
                    FollowField::Distance => fc.distance_m,
                    FollowField::AngleDeg => fc.angle_rad.to_degrees(),
                    FollowField::Responsiveness => fc.responsiveness,
                    FollowField::Enable => Real::from(u8::from(fc.enabled)),
                    FollowField::Offset(k) => fc.offset_ned_m.map_or(0.0, |o| o[k]),
                    FollowField::Sysid => fc
                        .index
                        .map_or(0.0, |i| (i + usize::from(self.first_sysid)) as Real),
                }
            }
            Slot::FenceAction(code) => {
                if self.flavor.fence_action(code) == Some(c.fence.action) {
                    code
                } else {
                    Real::from(self.flavor.fence_action_code(c.fence.action))
                }
            }
            Slot::FenceEnable => Real::from(u8::from(c.fence.enabled)),
            Slot::FenceAltMax => c.fence.max_alt_m.unwrap_or(0.0),
            Slot::BatteryThreshold(f) => *battery_field(&mut c.battery_failsafe.clone(), f),
            Slot::Px4LowBatAct(code) => {
                let now = Flavor::px4_low_bat_code(&c.battery_failsafe);
                // 1 (PX4's old Return) reads back as set.
                if code == 1.0 && now == 3 {
                    code
                } else {
                    Real::from(now)
                }
            }
            Slot::ApBatteryAct(critical, code) => {
                let fs = &c.battery_failsafe;
                let action = if critical {
                    fs.critical_action
                } else {
                    fs.low_action
                };
                if Flavor::ardupilot_battery_action(agent.kind(), code) == Some(action) {
                    code
                } else {
                    ap_battery_code(agent, critical)
                }
            }
            Slot::BatteryCapacity => agent.battery().pack.capacity_mah,
            Slot::BatteryCells => Real::from(agent.battery().pack.cells),
            Slot::PositionLossDelay => c.position_loss_timeout_s,
            // 3 (Land even in Stabilize) reads back as set.
            Slot::EkfAction(code)
                if code == 3.0 && c.position_loss_action == FailsafeAction::Land =>
            {
                code
            }
            Slot::EkfAction(_) => ekf_action_code(c.position_loss_action),
            Slot::Local(v) => v,
        }
    }

    /// Stores `v` in entry `i`; false (nothing changes) for a value the
    /// parameter does not take.
    fn set(&mut self, agent: &mut Agent, i: usize, v: Real) -> bool {
        if !v.is_finite() {
            return false;
        }
        // A bound sent as REAL32 may arrive just outside it.
        const F32_EPS: Real = f32::EPSILON as Real;
        if let Some((lo, hi)) = self.entries[i].range
            && !(lo - lo.abs() * F32_EPS..=hi + hi.abs() * F32_EPS).contains(&v)
        {
            return false;
        }
        let kind = agent.kind();
        let flavor = self.flavor;
        let airframe = match self.entries[i].slot {
            Slot::Airframe => Some((i, v)),
            Slot::AirframeAlias(of, k) => Some((usize::from(of), v / k)),
            _ => None,
        };
        if let Some((of, v)) = airframe {
            let ok = agent.set_airframe_param(&self.entries[of].name, v);
            if ok {
                // One pass: a set can change derived values of others.
                for (k, (_, _, x)) in agent.airframe_params().into_iter().enumerate() {
                    if let Some(c) = self.airframe.get_mut(k) {
                        *c = x;
                    }
                }
            }
            return ok;
        }
        let c = agent.config_mut();
        match &mut self.entries[i].slot {
            Slot::Airframe | Slot::AirframeAlias(..) => unreachable!("handled above"),
            Slot::TakeoffAlt(k) if v > 0.0 => c.takeoff_alt_m = v / *k,
            Slot::RtlAlt(k) if v > 0.0 => c.rtl_alt_m = v / *k,
            Slot::OffboardLoss if v > 0.0 => c.setpoint_timeout_s = v,
            Slot::DatalinkLossTimeout if v > 0.0 => c.datalink_loss_timeout_s = v,
            Slot::DatalinkLossAction => match flavor.datalink_loss_action(v) {
                Some(a) if a.possible_for(kind) => c.datalink_loss_action = a,
                _ => return false,
            },
            Slot::DisarmPreflight => c.disarm_preflight_s = v,
            Slot::DisarmLand => c.disarm_land_s = v,
            Slot::Descent(f, k) => {
                let (d, v) = (&mut c.descent, v / *k);
                match f {
                    DescentField::Fast => d.fast_mps = v,
                    DescentField::LandHigh => d.land_high_mps = v,
                    // ArduPilot's one altitude (LAND_ALT_LOW) is both ends
                    // of the slowdown: a step from fast to slow.
                    DescentField::SlowFrom if flavor == Flavor::Ardupilot => {
                        d.slow_from_m = v;
                        d.slow_at_m = v;
                    }
                    DescentField::SlowFrom => d.slow_from_m = v,
                    DescentField::SlowAt => d.slow_at_m = v,
                    DescentField::Slow => d.slow_mps = v,
                }
            }
            Slot::StickLossTimeout if v > 0.0 => c.stick_loss_timeout_s = v,
            Slot::StickLossAction => match flavor.stick_loss_action(v) {
                Some(a) if a.possible_for(kind) => c.stick_loss_action = a,
                _ => return false,
            },
            Slot::FailureInjection if v.fract() == 0.0 => c.failure_injection = v >= 0.5,
            Slot::MotorFailureAction => match motor_failure_action(v) {
                Some(a) if a.possible_for(kind) => c.motor_failure_action = a,
                _ => return false,
            },
            Slot::Follow(f) => {
                let fc = &mut c.follow;
                match f {
                    FollowField::Height => fc.height_m = v,
                    FollowField::Distance => fc.distance_m = v,
                    FollowField::AngleDeg => fc.angle_rad = v.to_radians(),
                    FollowField::Responsiveness => fc.responsiveness = v,
                    FollowField::Enable if v.fract() == 0.0 => fc.enabled = v >= 0.5,
                    FollowField::Offset(k) => {
                        fc.offset_ned_m
                            .get_or_insert_with(crate::math::Vector3::zeros)[*k] = v;
                    }
                    FollowField::Sysid if v.fract() == 0.0 => {
                        let first = Real::from(self.first_sysid);
                        fc.index = if v < 0.5 {
                            None
                        } else if v >= first && v != Real::from(self.sysid) {
                            Some((v - first) as usize)
                        } else {
                            return false;
                        };
                    }
                    _ => return false,
                }
            }
            Slot::FenceAction(code) => match flavor.fence_action(v) {
                Some(a) => {
                    c.fence.action = a;
                    *code = v;
                }
                None => return false,
            },
            Slot::FenceEnable if v.fract() == 0.0 => c.fence.enabled = v >= 0.5,
            Slot::FenceAltMax => c.fence.max_alt_m = (v > 0.0).then_some(v),
            Slot::BatteryThreshold(f) => *battery_field(&mut c.battery_failsafe, *f) = v,
            Slot::Px4LowBatAct(code) => {
                if v.fract() != 0.0 || !Flavor::px4_set_low_bat(&mut c.battery_failsafe, v) {
                    return false;
                }
                *code = v;
            }
            Slot::ApBatteryAct(critical, code) => {
                match Flavor::ardupilot_battery_action(kind, v) {
                    Some(a) if *critical => c.battery_failsafe.critical_action = a,
                    Some(a) => c.battery_failsafe.low_action = a,
                    None => return false,
                }
                *code = v;
            }
            // Read-only: the pack is set in the params file; the value in
            // force is accepted (a client writing back what it read).
            Slot::BatteryCapacity => return v == agent.battery().pack.capacity_mah.round(),
            Slot::BatteryCells => return v == Real::from(agent.battery().pack.cells),
            Slot::PositionLossDelay => c.position_loss_timeout_s = v,
            Slot::EkfAction(code) if v.fract() == 0.0 => {
                c.position_loss_action = if v == 2.0 {
                    FailsafeAction::Hold
                } else {
                    FailsafeAction::Land
                };
                *code = v;
            }
            Slot::Local(x) => *x = v,
            _ => return false,
        }
        true
    }

    /// The float that carries `v` of `kind` on the wire under this flavor.
    pub fn encode(&self, kind: MavParamType, v: Real) -> f32 {
        if kind == MavParamType::MAV_PARAM_TYPE_REAL32 {
            return v as f32;
        }
        match self.flavor {
            Flavor::Px4 => f32::from_bits(v.round() as i32 as u32),
            Flavor::Ardupilot => v.round() as f32,
        }
    }

    /// The value a wire float of `kind` carries under this flavor.
    pub fn decode(&self, kind: MavParamType, wire: f32) -> Real {
        if kind == MavParamType::MAV_PARAM_TYPE_REAL32 {
            return f64::from(wire);
        }
        match self.flavor {
            Flavor::Px4 => f64::from(wire.to_bits() as i32),
            Flavor::Ardupilot => f64::from(wire),
        }
    }

    fn param_value(&self, agent: &Agent, i: usize) -> MavMessage {
        let e = &self.entries[i];
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: self.encode(e.kind, self.value(agent, i)),
            param_count: self.entries.len() as u16,
            param_index: i as u16,
            param_id: e.name.as_str().into(),
            param_type: e.kind,
        })
    }

    fn find(&self, id: &mavlink::types::CharArray<16>) -> Option<usize> {
        self.find_name(id.to_str().ok()?)
    }

    /// The entry named `name`.
    fn find_name(&self, name: &str) -> Option<usize> {
        self.index
            .binary_search_by(|&i| self.entries[usize::from(i)].name.as_str().cmp(name))
            .ok()
            .map(|k| usize::from(self.index[k]))
    }

    fn error(
        id: &mavlink::types::CharArray<16>,
        index: i16,
        to: &MavHeader,
        error: MavParamError,
    ) -> MavMessage {
        MavMessage::PARAM_ERROR(PARAM_ERROR_DATA {
            param_index: index,
            target_system: reply_target(to).0,
            target_component: reply_target(to).1,
            param_id: *id,
            error,
        })
    }

    /// Starts (or, when one is streaming there, renews for one full round
    /// from where it is) the parameter list to `link`.
    fn request_list(&mut self, link: LinkSel) {
        let count = self.entries.len();
        match self.lists.iter_mut().find(|l| l.link == link) {
            Some(l) => l.remaining = count,
            None => self.lists.push(ListCursor {
                link,
                next: 0,
                remaining: count,
                credit: 1.0,
            }),
        }
    }

    /// Streams the pending parameter lists: at most [`LIST_RATE_HZ`] values
    /// per second of simulated time and [`LIST_BURST`] per call, per link.
    /// Call once per physics tick.
    pub fn tick(&mut self, agent: &Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = agent.time_s();
        let dt = self.last_tick_s.map_or(0.0, |t| (now - t).max(0.0));
        self.last_tick_s = Some(now);
        if self.lists.is_empty() {
            return;
        }
        let count = self.entries.len();
        let mut lists = std::mem::take(&mut self.lists);
        for l in &mut lists {
            l.credit = (l.credit + dt * LIST_RATE_HZ).min(LIST_BURST as Real);
            while l.credit >= 1.0 && l.remaining > 0 && count > 0 {
                let i = l.next % count;
                out.push((l.link, self.param_value(agent, i)));
                l.next = (i + 1) % count;
                l.remaining -= 1;
                l.credit -= 1.0;
            }
        }
        lists.retain(|l| l.remaining > 0);
        self.lists = lists;
    }

    /// Handles a parameter message; returns false when `msg` is not one.
    pub fn handle(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        msg: &MavMessage,
        reply: LinkSel,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) -> bool {
        match msg {
            MavMessage::PARAM_REQUEST_LIST(_) => self.request_list(reply),
            MavMessage::PARAM_REQUEST_READ(r) => {
                let i = if r.param_index >= 0 {
                    Some(r.param_index as usize).filter(|&i| i < self.entries.len())
                } else {
                    self.find(&r.param_id)
                };
                match i {
                    Some(i) => out.push((reply, self.param_value(agent, i))),
                    None => out.push((
                        reply,
                        Self::error(
                            &r.param_id,
                            r.param_index,
                            header,
                            MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                        ),
                    )),
                }
            }
            MavMessage::PARAM_SET(s) => match self.find(&s.param_id) {
                Some(i) => {
                    // Decode with the stored type (a client may send the
                    // type it learned, or a generic one).
                    let kind = self.entries[i].kind;
                    let v = self.decode(
                        if s.param_type == kind {
                            kind
                        } else {
                            s.param_type
                        },
                        s.param_value,
                    );
                    let ok = self.set(agent, i, v);
                    // The echo carries what is now stored: the new value,
                    // or the old one when the value was refused.
                    out.push((LinkSel::Both, self.param_value(agent, i)));
                    if !ok {
                        out.push((
                            reply,
                            Self::error(
                                &s.param_id,
                                i as i16,
                                header,
                                MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
                            ),
                        ));
                    }
                }
                None => out.push((
                    reply,
                    Self::error(
                        &s.param_id,
                        -1,
                        header,
                        MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                    ),
                )),
            },
            _ => return false,
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every built-in airframe's table under both flavors: index, name,
    /// wire type, value and range, one line each.
    fn tables() -> String {
        let mut out = String::new();
        for airframe in ["quad", "hexa", "plane", "rover", "rover_skid", "boat"] {
            let args = vec![format!("{airframe}:1")];
            let s = crate::scenario::Scenario::from_fleet_args(&args, std::path::Path::new("."))
                .expect("built-in fleet");
            let world = s.build_world();
            for flavor in [Flavor::Px4, Flavor::Ardupilot] {
                let p = ParamServer::new(&world.agents[0], flavor, 7);
                out.push_str(&format!(
                    "# {airframe} {flavor:?}: {} parameters\n",
                    p.count()
                ));
                for (i, e) in p.entries.iter().enumerate() {
                    out.push_str(&format!(
                        "{i} {} {:?} {} {:?}\n",
                        e.name,
                        e.kind,
                        p.value(&world.agents[0], i),
                        e.range
                    ));
                }
            }
        }
        out
    }

    /// The parameter tables are users' interface (names, types, order,
    /// defaults): `tests/golden/param_tables.txt` holds them, updated with
    /// `MAVSWARM_UPDATE_GOLDEN=1` by a change that means to alter them.
    #[test]
    fn tables_match_the_golden_file() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/param_tables.txt");
        let got = tables();
        if std::env::var_os("MAVSWARM_UPDATE_GOLDEN").is_some() {
            std::fs::write(&file, &got).expect("write the golden file");
            return;
        }
        let want = std::fs::read_to_string(&file).expect("tests/golden/param_tables.txt");
        assert!(
            got == want,
            "the parameter tables differ from {}",
            file.display()
        );
    }
}
