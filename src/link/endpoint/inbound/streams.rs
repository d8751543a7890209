//! Stream rate requests: MAV_CMD_SET_MESSAGE_INTERVAL (per message, per
//! link) and ArduPilot's REQUEST_DATA_STREAM groups.

use mavlink::MessageData;

use crate::link::dialect::*;
use crate::link::endpoint::Endpoint;
use crate::link::ids::LinkIndex;
use crate::math::Real;
use crate::vehicle::{Agent, Outcome};

/// The slowest HEARTBEAT a peer may ask for, µs (1 Hz, the default).
const MAX_HEARTBEAT_INTERVAL_US: f32 = 1.0e6;

/// The streams REQUEST_DATA_STREAM `id` (an ArduPilot stream group) covers.
pub(super) fn data_stream_ids(id: MavDataStream) -> &'static [u32] {
    use MavDataStream::*;
    match id {
        MAV_DATA_STREAM_ALL => &[
            SYS_STATUS_DATA::ID,
            GPS_RAW_INT_DATA::ID,
            ATTITUDE_DATA::ID,
            GLOBAL_POSITION_INT_DATA::ID,
            LOCAL_POSITION_NED_DATA::ID,
            VFR_HUD_DATA::ID,
            SYSTEM_TIME_DATA::ID,
        ],
        MAV_DATA_STREAM_RAW_SENSORS => &[
            HIGHRES_IMU_DATA::ID,
            SCALED_IMU_DATA::ID,
            SCALED_PRESSURE_DATA::ID,
        ],
        MAV_DATA_STREAM_EXTENDED_STATUS => &[SYS_STATUS_DATA::ID, GPS_RAW_INT_DATA::ID],
        MAV_DATA_STREAM_POSITION => &[GLOBAL_POSITION_INT_DATA::ID, LOCAL_POSITION_NED_DATA::ID],
        MAV_DATA_STREAM_EXTRA1 => &[ATTITUDE_DATA::ID],
        MAV_DATA_STREAM_EXTRA2 => &[VFR_HUD_DATA::ID],
        MAV_DATA_STREAM_EXTRA3 => &[
            SYSTEM_TIME_DATA::ID,
            BATTERY_STATUS_DATA::ID,
            EKF_STATUS_REPORT_DATA::ID,
        ],
        MAV_DATA_STREAM_RC_CHANNELS => &[RC_CHANNELS_DATA::ID, RC_CHANNELS_RAW_DATA::ID],
        _ => &[],
    }
}

impl Endpoint {
    /// MAV_CMD_SET_MESSAGE_INTERVAL: param1 the message ID, param2 the
    /// interval (µs; 0 the default, negative disables).
    pub(super) fn set_message_interval(
        &mut self,
        agent: &Agent,
        p: [f32; 7],
        link: LinkIndex,
    ) -> Outcome {
        let (id, us) = (p[0], p[1]);
        if !id.is_finite() || !us.is_finite() {
            Outcome::Denied
        } else if id as u32 == HEARTBEAT_DATA::ID
            && !(0.0..=MAX_HEARTBEAT_INTERVAL_US).contains(&us)
        {
            // The heartbeat cannot be silenced or slowed below
            // 1 Hz: GCSs take a vehicle for lost without it (PX4
            // refuses to disable it).
            Outcome::Denied
        } else if super::super::Streams::index(id as u32).is_some()
            && super::super::flavor_sends(self.flavor, id as u32)
        {
            let id = id as u32;
            let interval_s = if us == 0.0 {
                super::super::interval_for(super::super::default_rate_hz(self.flavor, link, id))
            } else if us < 0.0 {
                -1.0
            } else {
                f64::from(us) * 1e-6
            };
            self.set_stream(agent, link, id, interval_s);
            Outcome::Accepted
        } else {
            Outcome::Unsupported
        }
    }

    /// Sets stream `msg_id`'s interval on link `link` only (PX4 and
    /// ArduPilot keep rates per link), due at once, and refits the link's
    /// grid to its fastest stream.
    pub(super) fn set_stream(
        &mut self,
        agent: &Agent,
        link: LinkIndex,
        msg_id: u32,
        interval_s: Real,
    ) {
        let now = agent.time_s();
        if let Some(i) = super::super::Streams::index(msg_id) {
            self.streams.set(link, i, interval_s, now);
        }
        self.grids[link.get()] = super::super::StreamGrid {
            period_s: self.streams.grid_period_s(link),
            next_due_s: now,
        };
    }
}
