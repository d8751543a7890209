//! The settings and reports of an agent: its configuration, its events,
//! its landed state, its failsafe actions and what it sees of a base.

use crate::math::{Real, Vector3};
use crate::vehicle::battery::BatteryLevel;
use crate::vehicle::mission::{MissionConfig, MissionEvent};
use crate::vehicle::{FlightMode, Severity, VehicleKind};

/// Whether the vehicle is on the ground or flying (MAV_LANDED_STATE).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LandedState {
    /// Resting on the ground.
    OnGround,
    /// Flying.
    InAir,
    /// Climbing out in a takeoff.
    Takeoff,
    /// Descending to land.
    Landing,
}

/// Something that happened in a step, for the link to announce.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The mode changed.
    ModeChanged(FlightMode),
    /// Armed or disarmed.
    ArmedChanged(bool),
    /// A message for the operator (STATUSTEXT).
    Text {
        /// How urgent it is.
        severity: Severity,
        /// The text (at most 50 characters travel in one STATUSTEXT).
        text: String,
    },
    /// Mission progress (MISSION_CURRENT, MISSION_ITEM_REACHED).
    Mission(MissionEvent),
    /// The GCS data link was declared lost: no GCS HEARTBEAT for the
    /// data-link loss timeout (only while the failsafe is enabled).
    DatalinkLost,
    /// The data-link loss failsafe switched to this mode.
    DatalinkFailsafe(FlightMode),
    /// The battery reached a lower level (once per level; again after a
    /// recharge through the control endpoint).
    BatteryLevel {
        /// The level reached.
        level: BatteryLevel,
        /// The reported terminal voltage, V.
        voltage_v: Real,
        /// The reported charge consumed, mAh.
        consumed_mah: Real,
    },
    /// The battery failsafe switched to this mode.
    BatteryFailsafe(FlightMode),
    /// A GCS HEARTBEAT arrived after the link had been declared lost.
    DatalinkRegained,
    /// The vehicle left its geofence (once per breach: the next one
    /// counts after it came back inside).
    FenceBreach {
        /// The limit broken.
        breach: crate::env::fence::Breach,
        /// What the vehicle does about it.
        action: FenceAction,
    },
    /// The vehicle touched something (one event per contact: it is not
    /// repeated while the contact lasts).
    Collision(Collision),
    /// The vehicle crashed and stopped (a collision with the crash
    /// response, an impact on the ground or the water, or a state that
    /// went bad).
    Crashed {
        /// Why, for the operator (`ground impact at 7.2 m/s`).
        reason: String,
    },
    /// A fault was injected or cleared (type `ok`).
    Fault(crate::vehicle::faults::FaultEntry),
    /// A boat ran aground on the shore, or a rover stopped at the water's
    /// edge: it stays on its side.
    Stopped {
        /// Why (`aground on the shore`, `at the water's edge`).
        reason: String,
    },
}

/// What a vehicle collided with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CollisionWith {
    /// Another fleet vehicle, by its fleet ID ([`AgentConfig::fleet_id`]).
    Vehicle(u32),
    /// An obstacle of the environment, by its index.
    Obstacle(usize),
}

/// A collision: with what, where and how fast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// The other party.
    pub with: CollisionWith,
    /// Where the vehicle was, local NED m.
    pub pos_ned_m: Vector3,
    /// The relative speed at contact, m/s.
    pub rel_speed_mps: Real,
}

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

/// The default position-loss failsafe delay, s (PX4 COM_POS_FS_DELAY).
pub const DEFAULT_POSITION_LOSS_TIMEOUT_S: Real = 1.0;

/// Per-agent settings that are not airframe params.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// Spawn position, NED from home, m (z is the start altitude, negative up).
    pub spawn_ned_m: Vector3,
    /// Initial heading, rad.
    pub spawn_yaw_rad: Real,
    /// Guided mode needs a setpoint stream (PX4 OFFBOARD rule) when true.
    pub guided_needs_stream: bool,
    /// Setpoint-stream loss timeout, s (PX4 COM_OF_LOSS_T), counted in
    /// simulated time scaled by the input time scale (see
    /// [`Agent::set_input_time_scale`](crate::vehicle::Agent::set_input_time_scale)).
    pub setpoint_timeout_s: Real,
    /// Data-link loss timeout, s (PX4 COM_DL_LOSS_T, ArduPilot
    /// FS_GCS_TIMEOUT): this long without a GCS HEARTBEAT, counted like
    /// `setpoint_timeout_s`, trips the data-link loss failsafe.
    pub datalink_loss_timeout_s: Real,
    /// What the data-link loss failsafe does (PX4 NAV_DLL_ACT, ArduPilot
    /// FS_GCS_ENABLE; disabled by default).
    pub datalink_loss_action: FailsafeAction,
    /// True when MAV_CMD_INJECT_FAILURE is honoured (PX4 SYS_FAILURE_EN;
    /// off by default). Faults from the scenario and the control endpoint
    /// do not need it.
    pub failure_injection: bool,
    /// What the vehicle does once a motor failure is detected (PX4
    /// COM_ACT_FAIL_ACT; disabled by default: it flies on what is left).
    pub motor_failure_action: FailsafeAction,
    /// Position-loss failsafe delay, s: this long after the estimate lost
    /// its position (no usable GPS fix for
    /// [`POSITION_STALE_S`](crate::vehicle::sensors::POSITION_STALE_S)) the
    /// failsafe acts (PX4 COM_POS_FS_DELAY 1 s; ArduPilot's EKF failsafe
    /// after 1 s of bad variances). Simulated time.
    pub position_loss_timeout_s: Real,
    /// What the position-loss failsafe does with an aircraft in the air
    /// (PX4: multirotor Descend, shown as AUTO_LAND; ArduCopter
    /// FS_EKF_ACTION 1 Land): `Land`, the default. Fixed wings loiter
    /// (Hold) instead, ground vehicles stop (Hold); `Disabled` does nothing.
    pub position_loss_action: FailsafeAction,
    /// Default takeoff altitude above home, m (PX4 MIS_TAKEOFF_ALT).
    pub takeoff_alt_m: Real,
    /// Return altitude above home, m (PX4 RTL_RETURN_ALT).
    pub rtl_alt_m: Real,
    /// Disarm after this long armed on the ground without taking off, s
    /// (PX4 COM_DISARM_PRFLT; ≤ 0 disables).
    pub disarm_preflight_s: Real,
    /// Disarm this long after touchdown, s (PX4 COM_DISARM_LAND): in LAND
    /// and RTL, and in every mode after a flight when
    /// `land_detector_all_modes` is set.
    pub disarm_land_s: Real,
    /// Mission conventions (home item, end of mission) of the flavor.
    pub mission: MissionConfig,
    /// The mobile base station (agent index of a rover or boat) a
    /// multirotor returns to and lands on in RTL (None: home).
    pub base_index: Option<usize>,
    /// The mode a vehicle starting on the ground is in: `Hold` (PX4), or
    /// `Manual`, which is the kind's manual mode (a multirotor's is
    /// `Stabilized`; ArduPilot's STABILIZE / `INITIAL_MODE` MANUAL).
    pub start_mode: FlightMode,
    /// The mode a completed takeoff switches to: `Hold` (PX4 Hold) or
    /// `Guided` (ArduPilot: GUIDED, holding the takeoff point until told
    /// otherwise).
    pub after_takeoff: FlightMode,
    /// DO_REPOSITION holds the point in Guided (ArduPilot: GUIDED flies
    /// there and stays GUIDED; MAVProxy's `guided LAT LON ALT`) when true;
    /// in Hold (PX4: Hold at the point) when false. Planes circle it in
    /// Hold either way.
    pub reposition_in_guided: bool,
    /// The vehicle's number in the fleet, for collision reports (the
    /// runner sets it to the MAVLink system ID; 0 when unset).
    pub fleet_id: u32,
    /// The radius of the sphere that stands for the vehicle in collision
    /// checks, m (`None`: the kind's default, [`KindPolicy`]).
    ///
    /// [`KindPolicy`]: crate::vehicle::body::KindPolicy
    pub collision_radius_m: Option<Real>,
    /// After the automatic disarm on the ground the mode stays as it was
    /// (ArduPilot keeps LAND or RTL) when true; PX4 switches to Hold.
    pub keep_mode_after_disarm: bool,
    /// A takeoff command while flying is refused (ArduPilot: only a vehicle
    /// on the ground takes off; a takeoff already under way is left alone).
    pub takeoff_only_on_ground: bool,
    /// The land detector runs in every mode (PX4): a vehicle resting on the
    /// ground under any setpoint counts as landed and disarms after
    /// `disarm_land_s`. When false only LAND and RTL disarm after
    /// `disarm_land_s`, the other modes after `disarm_preflight_s`.
    pub land_detector_all_modes: bool,
    /// How LAND and RTL descend.
    pub descent: DescentProfile,
    /// Sticks older than this count as lost, s (PX4 COM_RC_LOSS_T),
    /// counted like `setpoint_timeout_s`.
    pub stick_loss_timeout_s: Real,
    /// What the stick-loss failsafe does in a mode that takes sticks (PX4
    /// NAV_RCL_ACT, ArduPilot FS_THR_ENABLE; disabled by default, as in
    /// SITL).
    pub stick_loss_action: FailsafeAction,
    /// Follow mode's geometry and source.
    pub follow: FollowConfig,
    /// The geofence's enable, action and altitude limit.
    pub fence: FenceConfig,
    /// What the vehicle senses (range sensors, traffic; all off by
    /// default).
    pub sensors: SensorConfig,
    /// The battery's state of charge at the start, 0..1 (scenario
    /// `battery_soc`; 1 by default).
    pub battery_soc: Real,
    /// Overrides the pack's `drain` when set (scenario `[battery] drain`).
    pub battery_drain: Option<bool>,
    /// The battery levels and what each does.
    pub battery_failsafe: BatteryFailsafe,
    /// Where the vehicle's local NED frame (LOCAL_POSITION_NED,
    /// SET_POSITION_TARGET_LOCAL_NED, HOME_POSITION x/y/z,
    /// GPS_GLOBAL_ORIGIN) has its origin: its own first position, as PX4
    /// and ArduPilot set the EKF origin (default), or the fleet's home.
    pub local_origin: LocalOrigin,
    /// A multirotor on the ground in Guided stays there, whatever its
    /// setpoint, until a takeoff command (ArduCopter: GUIDED runs its
    /// position controller only once the land detector has been cleared
    /// by a takeoff). PX4's OFFBOARD takes off towards a setpoint above.
    pub guided_takeoff_required: bool,
    /// ArduPilot's mode rules for takeoff and arming: NAV_TAKEOFF only in
    /// Guided and PosHold (ArduCopter GUIDED, LOITER, POSHOLD: the modes
    /// whose `has_user_takeoff` is true for a navigating takeoff), and no
    /// arming in Land, Return-to-launch, Hold (BRAKE), Orbit (CIRCLE) and
    /// Follow (their `allows_arming` is false).
    pub ardupilot_mode_rules: bool,
    /// Guided position targets without a heading face the target while
    /// they fly to it (ArduPilot WP_YAW_BEHAVIOR 2, the default: the
    /// vehicle turns towards the next waypoint), and DO_CHANGE_SPEED
    /// limits their horizontal speed (WPNAV_SPEED). PX4's OFFBOARD keeps
    /// the heading it is given and ignores DO_CHANGE_SPEED.
    pub guided_like_auto: bool,
    /// Return-to-launch goes to the nearest of home and the rally points
    /// (ArduPilot RALLY_INCL_HOME 1) and lands there.
    pub rtl_to_rally: bool,
}

/// Where a vehicle's local NED frame has its origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LocalOrigin {
    /// Where the vehicle first had a position: its spawn point, on the
    /// ground beneath it (PX4 and ArduPilot set the EKF origin at the first
    /// GPS fix). A script that flies LOCAL_NED setpoints flies each vehicle
    /// around its own spawn point.
    #[default]
    Vehicle,
    /// The fleet's home (the scenario's `[home]`): one frame for every
    /// vehicle, as the world's NED positions.
    Fleet,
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

/// How follow mode places the vehicle relative to its target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowConfig {
    /// Follow mode may be entered (ArduPilot FOLL_ENABLE; always for PX4).
    pub enabled: bool,
    /// Height above home, m (PX4 FLW_TGT_HT).
    pub height_m: Real,
    /// Horizontal distance from the target, m (PX4 FLW_TGT_DST).
    pub distance_m: Real,
    /// Angle from the target's heading to the vehicle, rad, clockwise (0
    /// in front, π behind; PX4 FLW_TGT_FA).
    pub angle_rad: Real,
    /// Target filter, 0 (raw) .. 1 (sluggish) (PX4 FLW_TGT_RS).
    pub responsiveness: Real,
    /// A fixed NED offset from the target instead of distance, angle and
    /// height, m (ArduPilot FOLL_OFS_X/Y/Z; all zero: the offset at mode
    /// entry).
    pub offset_ned_m: Option<Vector3>,
    /// A fleet vehicle to follow (agent index; ArduPilot FOLL_SYSID).
    pub index: Option<usize>,
}

impl Default for FollowConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            height_m: 8.0,
            distance_m: 8.0,
            angle_rad: std::f64::consts::PI,
            responsiveness: 0.1,
            offset_ned_m: None,
            index: None,
        }
    }
}

/// The data-link loss timeout unless configured otherwise, s (PX4's
/// COM_DL_LOSS_T default; ArduPilot's FS_GCS_TIMEOUT default is 5 s).
pub const DEFAULT_DATALINK_LOSS_TIMEOUT_S: Real = 10.0;

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            spawn_ned_m: Vector3::zeros(),
            spawn_yaw_rad: 0.0,
            guided_needs_stream: true,
            setpoint_timeout_s: 1.0,
            datalink_loss_timeout_s: DEFAULT_DATALINK_LOSS_TIMEOUT_S,
            datalink_loss_action: FailsafeAction::Disabled,
            failure_injection: false,
            motor_failure_action: FailsafeAction::Disabled,
            position_loss_timeout_s: DEFAULT_POSITION_LOSS_TIMEOUT_S,
            position_loss_action: FailsafeAction::Land,
            takeoff_alt_m: 2.5,
            rtl_alt_m: 30.0,
            disarm_preflight_s: 10.0,
            disarm_land_s: 2.0,
            mission: MissionConfig::default(),
            base_index: None,
            start_mode: FlightMode::Hold,
            after_takeoff: FlightMode::Hold,
            reposition_in_guided: false,
            fleet_id: 0,
            collision_radius_m: None,
            keep_mode_after_disarm: false,
            takeoff_only_on_ground: false,
            land_detector_all_modes: true,
            descent: DescentProfile::PX4,
            stick_loss_timeout_s: 0.5,
            stick_loss_action: FailsafeAction::Disabled,
            follow: FollowConfig::default(),
            fence: FenceConfig::default(),
            sensors: SensorConfig::default(),
            battery_soc: 1.0,
            battery_drain: None,
            battery_failsafe: BatteryFailsafe::PX4,
            local_origin: LocalOrigin::Vehicle,
            guided_takeoff_required: false,
            ardupilot_mode_rules: false,
            guided_like_auto: false,
            rtl_to_rally: false,
        }
    }
}

/// What a multirotor knows of its mobile base in a step: copied in by the
/// world before every tick (so serial and parallel stepping agree).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseView {
    /// The centre of the deck's top, NED m.
    pub deck_ned_m: Vector3,
    /// The base's velocity over ground, NED m/s.
    pub vel_ned_mps: Vector3,
    /// The base's heading, rad.
    pub yaw_rad: Real,
    /// The deck radius, m.
    pub deck_radius_m: Real,
}

/// The most sectors of a proximity ring (OBSTACLE_DISTANCE carries 72).
pub const MAX_RING_SECTORS: u8 = 72;
/// The nearest distance the range sensors measure, m.
pub const SENSOR_MIN_RANGE_M: Real = 0.2;
/// Range of [`SensorConfig::max_range_m`], m.
pub const SENSOR_RANGE_RANGE_M: (Real, Real) = (1.0, 500.0);
/// Range of [`SensorConfig::rate_hz`], Hz.
pub const SENSOR_RATE_RANGE_HZ: (Real, Real) = (1.0, 50.0);
/// Range of [`SensorConfig::adsb_range_m`], m.
pub const ADSB_RANGE_RANGE_M: (Real, Real) = (1.0, 100_000.0);

/// What a vehicle senses around it: range sensors (a downward and a
/// forward rangefinder, a ring of horizontal sectors) against the
/// obstacles, the ground and the other vehicles, and the traffic of the
/// fleet within a range. All off by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// A rangefinder looking straight down (world vertical): the height
    /// above the terrain, an obstacle's roof or a vehicle below.
    pub rangefinder_down: bool,
    /// A rangefinder along the body's forward axis (with pitch and roll).
    pub rangefinder_forward: bool,
    /// Horizontal sectors of a proximity ring around the heading (0: no
    /// ring; at most [`MAX_RING_SECTORS`]): sector `i` looks
    /// `i · 360° / ring_sectors` clockwise from the heading, level.
    pub ring_sectors: u8,
    /// The range of the range sensors, m.
    pub max_range_m: Real,
    /// How often the range sensors and the traffic are updated, Hz.
    pub rate_hz: Real,
    /// Fleet vehicles within this distance are traffic (`None`: no
    /// traffic), m.
    pub adsb_range_m: Option<Real>,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            rangefinder_down: false,
            rangefinder_forward: false,
            ring_sectors: 0,
            max_range_m: 40.0,
            rate_hz: 10.0,
            adsb_range_m: None,
        }
    }
}

impl SensorConfig {
    /// True when a range sensor (rangefinder or ring) is fitted.
    pub fn has_range_sensors(&self) -> bool {
        self.rangefinder_down || self.rangefinder_forward || self.ring_sectors > 0
    }

    /// True when anything is sensed (range sensors or traffic).
    pub fn any(&self) -> bool {
        self.has_range_sensors() || self.adsb_range_m.is_some()
    }

    /// The angle between ring sectors, rad (0 without a ring).
    pub fn ring_increment_rad(&self) -> Real {
        if self.ring_sectors == 0 {
            0.0
        } else {
            std::f64::consts::TAU / Real::from(self.ring_sectors)
        }
    }
}

/// The latest range readings of a vehicle, m: `None` where nothing is
/// within [`SensorConfig::max_range_m`] (or the sensor is not fitted).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Proximity {
    /// Simulated time of the readings, s (NaN before the first).
    pub time_s: Real,
    /// The downward rangefinder: distance straight down, m.
    pub down_m: Option<Real>,
    /// The forward rangefinder: distance along the body's forward axis, m.
    pub forward_m: Option<Real>,
    /// The ring, one reading a sector, sector 0 along the heading and the
    /// others clockwise ([`SensorConfig::ring_sectors`] of them), m.
    pub ring_m: Vec<Option<Real>>,
}

/// Another fleet vehicle within [`SensorConfig::adsb_range_m`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Traffic {
    /// Its fleet ID ([`AgentConfig::fleet_id`], the MAVLink system ID).
    pub fleet_id: u32,
    /// Its position, local NED m.
    pub pos_ned_m: Vector3,
    /// Its velocity, NED m/s.
    pub vel_ned_mps: Vector3,
    /// Its course over ground when it moves faster than 0.5 m/s
    /// horizontally, else its heading, rad from north towards east.
    pub heading_rad: Real,
}
