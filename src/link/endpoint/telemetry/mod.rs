//! Telemetry: the streams scheduled in simulated time and the events
//! announced. The messages themselves are built beside it: the vehicle's
//! identity (`identity`), its state (`state`), its health (`health`), its
//! sensors (`sensors`) and its RC input (`rc`).

mod health;
mod identity;
mod rc;
mod sensors;
mod state;

pub use health::{GEOFENCE_SENSOR, HEALTHY_SENSORS, enabled_bits, health_bits, sensor_bits};
pub use identity::{ARDUPILOT_CAPABILITIES, ARDUPILOT_VERSION, PX4_CAPABILITIES, PX4_VERSION};
pub use rc::RC_OVERRIDE_TIME_S;
pub use sensors::sensor_messages;
use state::TickShared;

use super::units::statustext;
use super::{Endpoint, LinkSel};
use crate::link::dialect::*;
use crate::link::flavor::Flavor;
use crate::link::ids::LinkIndex;
use crate::math::Real;
use crate::vehicle::{Agent, Event};
use mavlink::MessageData;

/// The number of telemetry streams ([`STREAMS`]).
pub(super) const STREAM_COUNT: usize = STREAMS.len();

/// The schedule of every stream of [`STREAMS`] (same order) on each of the
/// vehicle's links (0 the GCS link, 1 the API link), array by array, so
/// that a tick's check of what is due reads one small array per link.
#[derive(Debug, Clone)]
pub(super) struct Streams {
    /// Current interval, s; ≤ 0 disables.
    interval_s: [[Real; STREAM_COUNT]; 2],
    /// When the stream is next due, s: +∞ while it is disabled, so that
    /// the check of what is due is one comparison.
    next_due_s: [[Real; STREAM_COUNT]; 2],
}

impl Streams {
    /// Every stream at `interval_s(link, msg_id)` (≤ 0: off), due at once.
    pub(super) fn new(interval_s: impl Fn(LinkIndex, u32) -> Real) -> Self {
        let mut s = Self {
            interval_s: [[-1.0; STREAM_COUNT]; 2],
            next_due_s: [[Real::INFINITY; STREAM_COUNT]; 2],
        };
        for link in LinkIndex::ALL {
            for (i, &(msg_id, ..)) in STREAMS.iter().enumerate() {
                s.set(link, i, interval_s(link, msg_id), 0.0);
            }
        }
        s
    }

    /// The index of stream `msg_id` in [`STREAMS`].
    pub(super) fn index(msg_id: u32) -> Option<usize> {
        STREAMS.iter().position(|s| s.0 == msg_id)
    }

    /// Sets stream `i`'s interval on `link` (≤ 0: off), next due at
    /// `due_s`.
    pub(super) fn set(&mut self, link: LinkIndex, i: usize, interval_s: Real, due_s: Real) {
        let l = link.get();
        self.interval_s[l][i] = interval_s;
        self.next_due_s[l][i] = if interval_s > 0.0 {
            due_s
        } else {
            Real::INFINITY
        };
    }

    /// The grid a link's streams leave on: as fine as its fastest enabled
    /// stream (the heartbeat's 1 s at the coarsest).
    pub(super) fn grid_period_s(&self, link: LinkIndex) -> Real {
        self.interval_s[link.get()]
            .iter()
            .copied()
            .filter(|&i| i > 0.0)
            .fold(1.0, Real::min)
    }
}

/// When one link's streams next go out. They leave together, on a grid as
/// fine as the link's fastest stream, so the frames due between two grid
/// points share one datagram; each stream keeps its own schedule and
/// leaves at the first grid point at or after its due time, so its average
/// rate is kept (a 30 Hz stream on a 100 Hz grid leaves 30 or 40 ms apart).
#[derive(Debug, Clone, Copy)]
pub(super) struct StreamGrid {
    pub(super) period_s: Real,
    pub(super) next_due_s: Real,
}

/// The streams and their default rates (Hz; 0 off): for the PX4 flavor on
/// the GCS link (PX4's "normal" set, as `mavlink start -u 18570` in SITL)
/// and on the API link (PX4's "onboard" set, as `-m onboard` on 14580),
/// from `streams_mode_normal` / `streams_mode_onboard` in PX4's
/// `mavlink_main.cpp` (an "unlimited" GPS_RAW_INT there is every GPS
/// sample: 10 Hz here); and for the ArduPilot flavor, on both links.
pub(super) const STREAMS: &[(u32, [Real; 2], Real)] = &[
    (HEARTBEAT_DATA::ID, [1.0, 1.0], 1.0),
    (SYS_STATUS_DATA::ID, [1.0, 5.0], 1.0),
    (ATTITUDE_DATA::ID, [15.0, 100.0], 50.0),
    (ATTITUDE_QUATERNION_DATA::ID, [10.0, 50.0], 50.0),
    (LOCAL_POSITION_NED_DATA::ID, [1.0, 30.0], 30.0),
    (GLOBAL_POSITION_INT_DATA::ID, [5.0, 50.0], 30.0),
    (GPS_RAW_INT_DATA::ID, [5.0, 10.0], 5.0),
    (VFR_HUD_DATA::ID, [4.0, 10.0], 4.0),
    (EXTENDED_SYS_STATE_DATA::ID, [1.0, 5.0], 2.0),
    (BATTERY_STATUS_DATA::ID, [0.5, 0.5], 1.0),
    (HOME_POSITION_DATA::ID, [0.5, 0.5], 0.5),
    (SYSTEM_TIME_DATA::ID, [0.0, 1.0], 1.0),
    // PX4's mission manager sends it on every link (1 Hz while idle).
    (MISSION_CURRENT_DATA::ID, [1.0, 1.0], 1.0),
    (RC_CHANNELS_DATA::ID, [5.0, 20.0], 2.0),
    (SCALED_PRESSURE_DATA::ID, [1.0, 1.0], 1.0),
    (WIND_COV_DATA::ID, [0.5, 10.0], 1.0),
    (HIGHRES_IMU_DATA::ID, [0.0, 50.0], 50.0),
    (SCALED_IMU_DATA::ID, [0.0, 0.0], 10.0),
    (EKF_STATUS_REPORT_DATA::ID, [0.0, 0.0], 1.0),
    (ESTIMATOR_STATUS_DATA::ID, [0.5, 1.0], 0.0),
    (RC_CHANNELS_RAW_DATA::ID, [0.0, 0.0], 2.0),
];

/// The default rate (Hz; 0 off) of stream `msg_id` on link `link` for `flavor`, from [`STREAMS`]; 0 for a message not streamed.
pub(super) fn default_rate_hz(flavor: Flavor, link: LinkIndex, msg_id: u32) -> Real {
    STREAMS
        .iter()
        .find(|s| s.0 == msg_id)
        .map_or(0.0, |&(_, px4, ardupilot)| match flavor {
            Flavor::Px4 => px4[link.get()],
            Flavor::Ardupilot => ardupilot,
        })
}

/// An interval (s) for a rate (Hz): ≤ 0 (off) for a rate of 0.
pub(super) fn interval_for(hz: Real) -> Real {
    if hz > 0.0 { 1.0 / hz } else { -1.0 }
}

/// The streams only one flavor sends: ArduPilot's EKF_STATUS_REPORT (its
/// EXTRA3 group) and RC_CHANNELS_RAW (its RC_CHANNELS group), PX4's
/// ESTIMATOR_STATUS (`mavlink_main.cpp`, 0.5 Hz).
pub(super) fn flavor_sends(flavor: Flavor, msg_id: u32) -> bool {
    match msg_id {
        EKF_STATUS_REPORT_DATA::ID | RC_CHANNELS_RAW_DATA::ID => flavor == Flavor::Ardupilot,
        ESTIMATOR_STATUS_DATA::ID => flavor == Flavor::Px4,
        _ => true,
    }
}

/// The streams that run by default only for a vehicle whose sensors are
/// modelled (`[sensors]` in its params); any vehicle sends them on
/// request (SET_MESSAGE_INTERVAL, ArduPilot RAW_SENSORS).
pub(super) const SENSOR_MODEL_STREAMS: &[u32] = &[HIGHRES_IMU_DATA::ID, SCALED_IMU_DATA::ID];

impl Endpoint {
    /// Pushes the telemetry due at the agent's current time, and announces
    /// its events (a HEARTBEAT right after a mode or arming change).
    pub fn tick(&mut self, agent: &mut Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = agent.time_s();
        let heartbeat_now = self.announce_events(agent, out);
        if heartbeat_now {
            out.push((LinkSel::Both, self.heartbeat(agent)));
        }
        // GPS_GLOBAL_ORIGIN once the origin is known, and again whenever it
        // moves (PX4's stream sends on change only; GPS_GLOBAL_ORIGIN.hpp).
        if agent.position_valid() {
            let origin = agent.local_origin_ned_m();
            if self.origin_announced != Some(origin) {
                self.origin_announced = Some(origin);
                out.push((LinkSel::Both, self.gps_global_origin(agent)));
            }
        }
        self.rc_override_tick(agent);
        self.mission.tick(agent, out);
        // Streams any pending PARAM_REQUEST_LIST at a bounded rate.
        self.params.tick(agent, out);
        // Each link's streams leave together on its grid (see StreamGrid).
        let mut go = [false; 2];
        for (g, go) in self.grids.iter_mut().zip(&mut go) {
            if now + 1e-9 >= g.next_due_s {
                *go = true;
                let next = g.next_due_s + g.period_s;
                g.next_due_s = if next < now { now + g.period_s } else { next };
            }
        }
        if go[0] || go[1] {
            let shared = TickShared::default();
            for (i, &(msg_id, ..)) in STREAMS.iter().enumerate() {
                let mut due = [false; 2];
                let st = &mut self.streams;
                for l in 0..2 {
                    // A disabled stream is never due (+∞).
                    if !go[l] || now + 1e-9 < st.next_due_s[l][i] {
                        continue;
                    }
                    let interval = st.interval_s[l][i];
                    let next = st.next_due_s[l][i] + interval;
                    st.next_due_s[l][i] = if next < now { now + interval } else { next };
                    due[l] = true;
                }
                let sel = match due {
                    [true, true] => LinkSel::Both,
                    [true, false] => LinkSel::Only(LinkIndex::GCS),
                    [false, true] => LinkSel::Only(LinkIndex::API),
                    [false, false] => continue,
                };
                if msg_id == HEARTBEAT_DATA::ID && heartbeat_now {
                    continue;
                }
                self.message_into(agent, msg_id, &shared, |m| out.push((sel, m)));
            }
        }
        self.sensor_streams(agent, out);
    }

    /// DISTANCE_SENSOR and OBSTACLE_DISTANCE at the sensor rate for a
    /// vehicle with range sensors, and ADSB_VEHICLE for each neighbour at
    /// 1 Hz for one with traffic.
    fn sensor_streams(&mut self, agent: &Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let cfg = agent.config().sensors;
        if !cfg.any() {
            return;
        }
        let now = agent.time_s();
        let due = |next: &mut Real, interval_s: Real| {
            if now + 1e-9 < *next {
                return false;
            }
            let n = *next + interval_s;
            *next = if n < now { now + interval_s } else { n };
            true
        };
        if cfg.has_range_sensors() && due(&mut self.sensors_next_due_s, 1.0 / cfg.rate_hz) {
            out.extend(
                sensor_messages(agent)
                    .into_iter()
                    .map(|m| (LinkSel::Both, m)),
            );
        }
        if cfg.adsb_range_m.is_some() && due(&mut self.adsb_next_due_s, ADSB_INTERVAL_S) {
            for t in agent.traffic() {
                out.push((LinkSel::Both, self.adsb_vehicle(t)));
            }
        }
    }

    /// Turns the agent's events into STATUSTEXTs and mission messages;
    /// true when one calls for a HEARTBEAT at once (a mode or arming
    /// change).
    fn announce_events(&mut self, agent: &mut Agent, out: &mut Vec<(LinkSel, MavMessage)>) -> bool {
        let mut heartbeat_now = false;
        let events: Vec<Event> = agent.drain_events().collect();
        for e in events {
            match e {
                Event::ModeChanged(_) | Event::ArmedChanged(_) => heartbeat_now = true,
                Event::Text { severity, text } => {
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::Mission(ev) => self.mission.on_event(ev, out),
                Event::DatalinkLost => {
                    let (severity, text) = self.flavor.datalink_lost_text();
                    out.push((LinkSel::Both, statustext(severity, text)));
                }
                Event::DatalinkFailsafe(mode) => {
                    let (severity, text) = self.flavor.datalink_failsafe_text(mode);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::BatteryLevel {
                    level,
                    voltage_v,
                    consumed_mah,
                } => {
                    let (severity, text) =
                        self.flavor
                            .battery_level_text(level, voltage_v, consumed_mah);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::BatteryFailsafe(mode) => {
                    let (severity, text) = self.flavor.battery_failsafe_text(mode);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                Event::DatalinkRegained => {
                    let (severity, text) = self.flavor.datalink_regained_text();
                    out.push((LinkSel::Both, statustext(severity, text)));
                }
                Event::FenceBreach { breach, .. } => {
                    let (severity, text) = self.flavor.fence_breach_text(&breach);
                    out.push((LinkSel::Both, statustext(severity, &text)));
                }
                // Each comes with its Text event (the STATUSTEXT).
                Event::Collision(_)
                | Event::Crashed { .. }
                | Event::Stopped { .. }
                | Event::Fault(_) => {}
            }
        }
        heartbeat_now
    }
}

/// Each neighbour's ADSB_VEHICLE is sent once a second, s.
const ADSB_INTERVAL_S: Real = 1.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_named_bits_are_the_old_words() {
        assert_eq!(
            HEALTHY_SENSORS.bits(),
            1 | 2 | 4 | 8 | 32 | 0x0020_0000 | 0x0200_0000 | 0x1000_0000
        );
        assert_eq!(GEOFENCE_SENSOR.bits(), 0x0010_0000);
        assert_eq!(PX4_CAPABILITIES.bits(), 57_823);
        assert_eq!(ARDUPILOT_CAPABILITIES.bits(), 188_879);
    }
}
