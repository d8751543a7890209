//! The recording hook-up: what the runner and the batch hand a
//! [`crate::record::Recorder`] — truth rows filled from the agents, their
//! events translated, commands and their answers.

use crate::env::geodesy::{GeoPoint, LocalFrame};
use crate::link::dialect::MavMessage;
use crate::math::Real;
use crate::record::truth::mode_name;
use crate::record::{EventRecord, RecordSink, TruthRow};
use crate::vehicle::{Agent, CollisionWith, Event, FenceAction, MissionEvent};

/// A recording being fed: the sink and the truth decimation.
#[derive(Debug, Clone)]
pub struct Tap {
    /// Where records go.
    pub sink: RecordSink,
    /// Physics ticks between two truth rows.
    truth_every: u64,
    dt_s: Real,
}

impl Tap {
    /// Truth rows at `truth_rate_hz` (rounded to a whole number of physics
    /// steps of `dt_s`, at least one).
    pub fn new(sink: RecordSink, dt_s: Real, truth_rate_hz: Real) -> Self {
        let every = (1.0 / (dt_s * truth_rate_hz)).round().max(1.0) as u64;
        Self {
            sink,
            truth_every: every,
            dt_s,
        }
    }

    /// True when an agent at simulated time `t_s` is due a truth row.
    pub fn truth_due(&self, t_s: Real) -> bool {
        ((t_s / self.dt_s).round() as u64).is_multiple_of(self.truth_every)
    }

    /// Queues `agent`'s truth row and the events it has pending (not taken:
    /// the link still announces them) into `events`.
    pub fn after_step(
        &self,
        sysid: u8,
        agent: &Agent,
        frame: &LocalFrame,
        state: &mut VehicleTapState,
    ) {
        let t = agent.time_s();
        if self.truth_due(t) {
            self.sink.truth(sysid, truth_row(agent, frame));
        }
        for e in agent.pending_events() {
            if let Some(r) = event_record(e) {
                state.events.push((t, r));
            }
        }
    }

    /// Sends the events collected in `state` (in the order of the fleet,
    /// so that the event log does not depend on thread scheduling);
    /// returns how many.
    pub fn flush_events(&self, sysid: u8, state: &mut VehicleTapState) -> usize {
        let n = state.events.len();
        for (t, e) in state.events.drain(..) {
            self.sink.event(sysid, t, e);
        }
        n
    }
}

/// Per-vehicle state of a [`Tap`]: the events of the current tick.
#[derive(Debug, Default, Clone)]
pub struct VehicleTapState {
    events: Vec<(Real, EventRecord)>,
}

/// The ground-truth row of `agent` now.
pub fn truth_row(agent: &Agent, frame: &LocalFrame) -> TruthRow {
    let pos = agent.pos_ned_m();
    let g = frame.to_geo(&pos);
    let q = agent.attitude();
    let c = q.coords; // [x, y, z, w]
    let air = agent
        .fixed_wing()
        .map(|f| f.model().air_data(&f.state.body, &f.env.wind_ned_mps));
    let aircraft = agent.kind().is_aircraft();
    let a = agent.actuators();
    TruthRow {
        time_s: agent.time_s(),
        pos_ned_m: [pos.x, pos.y, pos.z],
        lat_deg: g.lat_deg,
        lon_deg: g.lon_deg,
        alt_msl_m: g.alt_msl_m,
        vel_ned_mps: agent.vel_ned_mps().into(),
        attitude_wxyz: [c[3], c[0], c[1], c[2]],
        rates_frd_radps: agent.rates_frd_radps().into(),
        airspeed_mps: aircraft.then(|| agent.airspeed_mps()),
        alpha_rad: air.map(|d| d.alpha_rad),
        beta_rad: air.map(|d| d.beta_rad),
        actuators: a,
        target: agent.active_target(),
        mode: agent.mode(),
        armed: agent.armed(),
        landed: agent.landed_state(),
        wind_ned_mps: agent.wind_ned_mps().into(),
        power_w: agent.power_w(),
        battery_v: Some(agent.battery().voltage_v()),
        battery_a: Some(agent.battery().current_a()),
        battery_soc: Some(agent.battery().soc()),
        local_ned_m: agent.local_pos_ned_m().into(),
    }
}

/// The `spawn` event of `agent`.
pub fn spawn_record(agent: &Agent) -> EventRecord {
    EventRecord::Spawn {
        kind: agent.kind().name().to_string(),
        name: agent.name().to_string(),
    }
}

/// The events that introduce `agent` to a recording: its `spawn`, and a
/// `mission_uploaded` for the mission it already holds (a scenario's
/// `[[fleet]] mission`), so that the summary counts its items and the plot
/// draws its waypoints.
pub fn spawn_records(agent: &Agent, frame: &LocalFrame) -> Vec<EventRecord> {
    let mut out = vec![spawn_record(agent)];
    if !agent
        .mission()
        .items(crate::vehicle::MissionType::Mission)
        .is_empty()
    {
        out.push(EventRecord::MissionUploaded {
            items: agent.mission().total(),
            waypoints_ned_m: mission_waypoints_ned_m(agent, frame),
        });
    }
    out
}

/// The event record of an agent's event (None for mission progress that
/// is not an event of the log: the current item changing).
pub fn event_record(e: &Event) -> Option<EventRecord> {
    Some(match e {
        Event::ModeChanged(m) => EventRecord::ModeChange {
            mode: mode_name(*m).to_string(),
        },
        Event::ArmedChanged(true) => EventRecord::Arm,
        Event::ArmedChanged(false) => EventRecord::Disarm,
        Event::Text { severity, text } => EventRecord::Text {
            severity: format!("{severity:?}").to_lowercase(),
            text: text.clone(),
        },
        Event::Mission(MissionEvent::ItemReached(seq)) => {
            EventRecord::MissionItemReached { seq: *seq }
        }
        Event::Mission(MissionEvent::Complete) => EventRecord::MissionComplete,
        Event::Mission(MissionEvent::CurrentChanged(_)) => return None,
        Event::DatalinkLost => EventRecord::Failsafe {
            kind: "datalink_lost".into(),
            action: "none".into(),
        },
        Event::DatalinkFailsafe(m) => EventRecord::Failsafe {
            kind: "datalink_lost".into(),
            action: mode_name(*m).to_string(),
        },
        Event::BatteryLevel { level, .. } => EventRecord::Failsafe {
            kind: format!("battery_{}", level.name()),
            action: "none".into(),
        },
        Event::BatteryFailsafe(m) => EventRecord::Failsafe {
            kind: "battery".into(),
            action: mode_name(*m).to_string(),
        },
        Event::DatalinkRegained => EventRecord::Failsafe {
            kind: "datalink_regained".into(),
            action: "none".into(),
        },
        Event::Collision(c) => EventRecord::Collision {
            other_sysid: match c.with {
                CollisionWith::Vehicle(id) => u8::try_from(id).ok(),
                CollisionWith::Obstacle(_) => None,
            },
        },
        Event::Crashed { reason } => EventRecord::Crash {
            reason: reason.clone(),
        },
        Event::Stopped { .. } => return None,
        Event::Fault(f) => EventRecord::Fault {
            unit: f.unit.name().to_string(),
            ty: f.ty.name().to_string(),
            instance: f.instance,
        },
        Event::FenceBreach { action, .. } => EventRecord::Failsafe {
            kind: "fence_breach".into(),
            action: match action {
                FenceAction::None | FenceAction::Warn => "none",
                FenceAction::Hold => "hold",
                FenceAction::ReturnToLaunch => "rtl",
                FenceAction::Land => "land",
                FenceAction::Terminate => "terminate",
            }
            .into(),
        },
    })
}

/// The `command` event of an outbound COMMAND_ACK (the answer to a
/// COMMAND_LONG or COMMAND_INT): the command's name and the result.
pub fn command_record(msg: &MavMessage) -> Option<EventRecord> {
    let MavMessage::COMMAND_ACK(ack) = msg else {
        return None;
    };
    let result = format!("{:?}", ack.result);
    let result = result.strip_prefix("MAV_RESULT_").unwrap_or(&result);
    Some(EventRecord::Command {
        command: format!("{:?}", ack.command),
        result: result.to_lowercase(),
    })
}

/// The `mission_uploaded` event of an outbound MISSION_ACK that accepts
/// an upload of a mission proper (not a fence or rally points), with the
/// number of items `agent` now holds (less ArduPilot's home item) and the positions of its navigation
/// items that have one (NED m in `frame`, for the plot).
pub fn mission_uploaded_record(
    msg: &MavMessage,
    agent: &Agent,
    frame: &LocalFrame,
) -> Option<EventRecord> {
    use crate::link::dialect::{MavMissionResult, MavMissionType};
    let MavMessage::MISSION_ACK(ack) = msg else {
        return None;
    };
    (ack.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED
        && ack.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION)
        .then(|| EventRecord::MissionUploaded {
            // As a GCS counts them: ArduPilot's home item is not one.
            items: agent.mission().total(),
            waypoints_ned_m: mission_waypoints_ned_m(agent, frame),
        })
}

/// The positions of the navigation items of `agent`'s mission that name
/// one, NED m: altitudes above home (or terrain, flat here) from home's
/// height, altitudes above sea level through `frame`.
fn mission_waypoints_ned_m(agent: &Agent, frame: &LocalFrame) -> Vec<[f64; 3]> {
    use crate::vehicle::mission::{AltitudeRef, MissionTarget};
    let home = agent.home_ned_m();
    agent
        .mission()
        .items(crate::vehicle::MissionType::Mission)
        .iter()
        .filter(|it| it.command.is_navigation())
        .filter_map(|it| match *it.command.target()? {
            MissionTarget::Local { pos_ned_m } => Some(pos_ned_m),
            MissionTarget::Global {
                lat_lon_deg: Some((lat_deg, lon_deg)),
                alt_m,
                alt_ref,
            } => {
                let mut p = frame.to_ned(&GeoPoint {
                    lat_deg,
                    lon_deg,
                    alt_msl_m: frame.origin().alt_msl_m,
                });
                p.z = match (alt_m, alt_ref) {
                    (None, _) => home.z,
                    (Some(a), AltitudeRef::Msl) => frame.origin().alt_msl_m - a,
                    (Some(a), AltitudeRef::Home | AltitudeRef::Terrain) => home.z - a,
                };
                Some(p)
            }
            MissionTarget::Global { .. } => None,
        })
        .map(|p| [p.x, p.y, p.z])
        .collect()
}

/// The `command` event of a command the dialect does not know (answered
/// UNSUPPORTED).
pub fn unknown_command_record(command: u16) -> EventRecord {
    EventRecord::Command {
        command: command.to_string(),
        result: "unsupported".into(),
    }
}
