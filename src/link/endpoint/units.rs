//! Unit and encoding helpers: the scaling to degE7, cm/s and cdeg, ACKs
//! and STATUSTEXT.

use mavlink::MavHeader;

use crate::link::dialect::*;
use crate::link::ids::reply_target;
use crate::math::{Real, wrap_pi};
use crate::vehicle::{Outcome, Severity};

/// Degrees as degE7.
pub(super) fn deg_e7(deg: Real) -> i32 {
    (deg * 1e7).round() as i32
}

/// m/s as cm/s, clamped to the i16 range.
pub(super) fn cm_s(v: Real) -> i16 {
    (v * 100.0).round().clamp(-32_767.0, 32_767.0) as i16
}

/// A heading in [0, 36000) cdeg.
pub(super) fn heading_cdeg(yaw_rad: Real) -> u16 {
    let d = wrap_pi(yaw_rad).to_degrees().rem_euclid(360.0);
    ((d * 100.0).round() as u16) % 36_000
}

/// The COMMAND_ACK of `cmd` to its sender `to`.
pub(super) fn ack(cmd: MavCmd, result: MavResult, to: &MavHeader) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: cmd,
        result,
        progress: 0,
        result_param2: 0,
        target_system: reply_target(to).0,
        target_component: reply_target(to).1,
    })
}

/// An outcome as a MAVLink result.
pub(super) fn mav_result(o: Outcome) -> MavResult {
    match o {
        Outcome::Accepted => MavResult::MAV_RESULT_ACCEPTED,
        Outcome::TemporarilyRejected => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        Outcome::Denied => MavResult::MAV_RESULT_DENIED,
        Outcome::Unsupported => MavResult::MAV_RESULT_UNSUPPORTED,
        Outcome::Failed => MavResult::MAV_RESULT_FAILED,
    }
}

/// A STATUSTEXT (text cut to 50 bytes).
pub fn statustext(severity: Severity, text: &str) -> MavMessage {
    let mut bytes = [0u8; 50];
    let src = text.as_bytes();
    let n = src.len().min(50);
    bytes[..n].copy_from_slice(&src[..n]);
    let severity = match severity {
        Severity::Emergency => MavSeverity::MAV_SEVERITY_EMERGENCY,
        Severity::Alert => MavSeverity::MAV_SEVERITY_ALERT,
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
        Severity::Error => MavSeverity::MAV_SEVERITY_ERROR,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
        Severity::Debug => MavSeverity::MAV_SEVERITY_DEBUG,
    };
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: bytes.into(),
        id: 0,
        chunk_seq: 0,
    })
}
