//! The settings of an agent ([`AgentConfig`]: spawn, local frame, follow,
//! failsafe delays) and, in their own files, what it reports (events,
//! landed state, collisions), its failsafe settings and what it senses.

mod events;
mod failsafe;
mod sensing;

pub use events::{Collision, CollisionWith, Event, LandedState};
pub use failsafe::{BatteryFailsafe, DescentProfile, FailsafeAction, FenceAction, FenceConfig};
pub use sensing::{
    ADSB_RANGE_RANGE_M, BaseView, MAX_RING_SECTORS, Proximity, SENSOR_MIN_RANGE_M,
    SENSOR_RANGE_RANGE_M, SENSOR_RATE_RANGE_HZ, SensorConfig, Traffic,
};

use crate::math::{Real, Vector3};
use crate::vehicle::FlightMode;
use crate::vehicle::mission::MissionConfig;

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
