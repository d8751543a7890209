//! The wire form of a stored item: the one it was decoded from, or an
//! encoding of its typed command for items that carry none.

use super::{WireItem, cmd, frame};
use crate::math::Real;
use crate::vehicle::mission::{
    AltitudeRef, JumpRepeat, MissionCommand, MissionItem, MissionTarget,
};

/// The wire form of a stored item: the one it was decoded from (seq as
/// stored), or else its encoding.
pub fn wire_of(item: &MissionItem) -> WireItem {
    match item.attachment.get::<WireItem>() {
        Some(w) => WireItem {
            seq: item.seq,
            ..*w
        },
        None => encode(item),
    }
}

/// The wire forms of a stored list.
pub fn wire_list(items: &[MissionItem]) -> Vec<WireItem> {
    items.iter().map(wire_of).collect()
}

/// degE7 of degrees (saturating; non-finite: 0).
fn deg_e7(v: Real) -> i32 {
    if v.is_finite() {
        (v * 1e7)
            .round()
            .clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    } else {
        0
    }
}

/// Frame, x, y, z of a target (unset altitude: NaN, "here": lat = lon = 0;
/// a local position in MISSION_ITEM_INT's 1e-4 m).
fn encode_target(t: &MissionTarget) -> (u8, i32, i32, f32) {
    match *t {
        MissionTarget::Global {
            lat_lon_deg,
            alt_m,
            alt_ref,
        } => {
            let f = match alt_ref {
                AltitudeRef::Msl => frame::GLOBAL_INT,
                AltitudeRef::Home => frame::GLOBAL_RELATIVE_ALT_INT,
                AltitudeRef::Terrain => frame::GLOBAL_TERRAIN_ALT_INT,
            };
            let (x, y) = lat_lon_deg.map_or((0, 0), |(a, o)| (deg_e7(a), deg_e7(o)));
            (f, x, y, alt_m.map_or(f32::NAN, |z| z as f32))
        }
        MissionTarget::Local { pos_ned_m: p } => {
            let e4 = |v: Real| {
                (v * 1e4)
                    .round()
                    .clamp(f64::from(i32::MIN), f64::from(i32::MAX))
            };
            (frame::LOCAL_NED, e4(p.x) as i32, e4(p.y) as i32, p.z as f32)
        }
    }
}

/// The MISSION_ITEM_INT fields of a typed item (for items that carry no
/// wire form; unsupported commands have no number and become a
/// NAV_DELAY of 0 s, the nearest harmless item).
pub fn encode(item: &MissionItem) -> WireItem {
    let (command, params) = command_and_params(&item.command);
    let (frame, x, y, z) = item
        .command
        .target()
        .map_or((frame::MISSION, 0, 0, 0.0), encode_target);
    WireItem {
        seq: item.seq,
        frame,
        command,
        current: false,
        autocontinue: item.autocontinue,
        params,
        x,
        y,
        z,
    }
}

/// MAV_CMD and params 1–4 of a command.
fn command_and_params(c: &MissionCommand) -> (u16, [f32; 4]) {
    let nan = f32::NAN;
    let f = |v: Real| v as f32;
    let pick = |inclusion: bool, yes: u16, no: u16| if inclusion { yes } else { no };
    match *c {
        MissionCommand::Waypoint {
            hold_s,
            acceptance_m,
            yaw_deg,
            ..
        } => {
            let p2 = acceptance_m.map_or(0.0, f);
            (
                cmd::NAV_WAYPOINT,
                [f(hold_s), p2, 0.0, yaw_deg.map_or(nan, f)],
            )
        }
        MissionCommand::LoiterUnlimited { .. } => (cmd::NAV_LOITER_UNLIM, [0.0, 0.0, 0.0, nan]),
        MissionCommand::LoiterTurns {
            turns,
            radius_m,
            clockwise,
            ..
        } => {
            let r = if clockwise { radius_m } else { -radius_m };
            (cmd::NAV_LOITER_TURNS, [f(turns), 0.0, f(r), nan])
        }
        MissionCommand::LoiterTime { time_s, .. } => {
            (cmd::NAV_LOITER_TIME, [f(time_s), 0.0, 0.0, nan])
        }
        MissionCommand::ReturnToLaunch => (cmd::NAV_RETURN_TO_LAUNCH, [0.0; 4]),
        MissionCommand::Land { .. } => (cmd::NAV_LAND, [0.0, 0.0, 0.0, nan]),
        MissionCommand::Takeoff { .. } => (cmd::NAV_TAKEOFF, [0.0, 0.0, 0.0, nan]),
        MissionCommand::Delay { delay_s } => (cmd::NAV_DELAY, [f(delay_s), -1.0, -1.0, -1.0]),
        MissionCommand::DoJump { target_seq, repeat } => {
            let r = match repeat {
                JumpRepeat::Forever => -1.0,
                JumpRepeat::Times(n) => n as f32,
            };
            let t = target_seq.map_or(-1.0, f32::from);
            (cmd::DO_JUMP, [t, r, 0.0, 0.0])
        }
        MissionCommand::DoChangeSpeed { speed_mps } => {
            let v = speed_mps.map_or(-1.0, f);
            (cmd::DO_CHANGE_SPEED, [1.0, v, -1.0, 0.0])
        }
        MissionCommand::DoSetHome { use_current, .. } => {
            let p1 = f32::from(u8::from(use_current));
            (cmd::DO_SET_HOME, [p1, 0.0, 0.0, 0.0])
        }
        MissionCommand::FenceVertex {
            inclusion,
            vertex_count,
            ..
        } => (
            pick(
                inclusion,
                cmd::NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                cmd::NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
            ),
            [f(vertex_count), 0.0, 0.0, 0.0],
        ),
        MissionCommand::FenceCircle {
            inclusion,
            radius_m,
            ..
        } => (
            pick(
                inclusion,
                cmd::NAV_FENCE_CIRCLE_INCLUSION,
                cmd::NAV_FENCE_CIRCLE_EXCLUSION,
            ),
            [f(radius_m), 0.0, 0.0, 0.0],
        ),
        MissionCommand::FenceReturnPoint { .. } => (cmd::NAV_FENCE_RETURN_POINT, [0.0; 4]),
        MissionCommand::RallyPoint { .. } => (cmd::NAV_RALLY_POINT, [0.0; 4]),
        MissionCommand::Unsupported { .. } => (cmd::NAV_DELAY, [0.0, -1.0, -1.0, -1.0]),
    }
}
