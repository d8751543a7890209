//! Datagrams ↔ MAVLink messages. MAVLink 1 and 2 come in; MAVLink 2 goes
//! out. A datagram may hold several frames.

use mavlink::error::MessageReadError;
use mavlink::{MavHeader, MavlinkReader};

use crate::link::dialect::MavMessage;

/// What decoding one datagram found.
#[derive(Debug, Default)]
pub struct Decoded {
    /// The messages, in order.
    pub messages: Vec<(MavHeader, MavMessage)>,
    /// Frames with a valid CRC whose payload did not decode (unknown enum
    /// value, unknown message…).
    pub bad_frames: u32,
}

/// Decodes every frame of `datagram`. Bytes that are not a valid frame are
/// skipped; a datagram that yields nothing is the caller's to count.
pub fn decode(datagram: &[u8]) -> Decoded {
    let mut reader = MavlinkReader::new(datagram);
    let mut out = Decoded::default();
    // Each iteration consumes at least one byte, so this terminates.
    loop {
        match reader.read_any_message::<MavMessage>() {
            Ok(m) => out.messages.push(m),
            Err(MessageReadError::Io(_)) => break,
            Err(MessageReadError::Parse(_)) => out.bad_frames += 1,
        }
    }
    out
}

/// Encodes `msg` as one MAVLink 2 frame into `buf` (cleared first).
pub fn encode(buf: &mut Vec<u8>, sysid: u8, compid: u8, sequence: u8, msg: &MavMessage) {
    buf.clear();
    let header = MavHeader {
        system_id: u32::from(sysid),
        component_id: compid,
        sequence,
    };
    // Writing into a Vec cannot fail.
    let _ = mavlink::write_v2_msg(buf, header, msg);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::*;

    #[test]
    fn round_trip_and_garbage() {
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let mut buf = Vec::new();
        encode(&mut buf, 7, 1, 3, &hb);
        assert_eq!(buf.len(), 21);
        assert_eq!(buf[0], 0xFD);
        let mut two = buf.clone();
        two.extend_from_slice(&buf);
        let d = decode(&two);
        assert_eq!(d.messages.len(), 2);
        assert_eq!(d.messages[0].0.system_id, 7);
        let garbage: Vec<u8> = (0..200u32).map(|i| (i * 37 % 251) as u8).collect();
        assert!(decode(&garbage).messages.is_empty());
        assert!(decode(&[]).messages.is_empty());
        assert!(decode(&buf[..10]).messages.is_empty());
    }
}
