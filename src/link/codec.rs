//! Datagrams ↔ MAVLink messages. MAVLink 1 and 2 come in; MAVLink 2 goes
//! out. A datagram may hold several frames.

use mavlink::error::MessageReadError;
use mavlink::{MavHeader, MavlinkReader, Message, MessageData};

use crate::link::dialect::{
    COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, MavMessage, SETUP_SIGNING_DATA,
};
use crate::link::signing::{Checker, Verdict};

/// A COMMAND_LONG or COMMAND_INT whose command ID the dialect does not know:
/// it cannot be decoded into a message, but it still deserves an
/// UNSUPPORTED answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownCommand {
    /// The command ID.
    pub command: u16,
    /// Its target system.
    pub target_system: u8,
    /// Its target component.
    pub target_component: u8,
}

/// One decoded frame.
// Boxing the message would cost an allocation per inbound frame for a rare
// variant; frames are moved once, into the inbound queue.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Frame {
    /// A message of the dialect.
    Message(MavMessage),
    /// A command the dialect does not know.
    UnknownCommand(UnknownCommand),
}

/// What decoding one datagram found.
#[derive(Debug, Default)]
pub struct Decoded {
    /// The frames, in order.
    pub frames: Vec<(MavHeader, Frame)>,
    /// Frames with a valid CRC whose payload did not decode (unknown enum
    /// value…).
    pub bad_frames: u32,
    /// Unsigned frames dropped because the link requires signing.
    pub unsigned: u32,
    /// Signed frames dropped: wrong key, replayed or stale timestamp.
    pub bad_signature: u32,
    /// SETUP_SIGNING frames (taken out of `frames`: the link handles them),
    /// each with whether it carried a valid signature.
    pub setup_signing: Vec<(MavHeader, SETUP_SIGNING_DATA, bool)>,
    /// The raw bytes of each of [`Decoded::frames`], in order, when
    /// [`decode_kept`] was asked to keep them (for a recording); empty
    /// otherwise.
    pub raw: Vec<Box<[u8]>>,
}

impl Decoded {
    /// Frames seen, accepted or not (what a datagram costs to decode).
    pub fn frames_seen(&self) -> u32 {
        self.frames.len() as u32
            + self.bad_frames
            + self.unsigned
            + self.bad_signature
            + self.setup_signing.len() as u32
    }
}

/// Decodes every frame of `datagram`. Bytes that are not a valid frame are
/// skipped; a datagram that yields nothing is the caller's to count.
pub fn decode(datagram: &[u8]) -> Decoded {
    decode_checked(datagram, None)
}

/// Decodes every frame of `datagram`, checking signatures with `checker`
/// when given: frames it rejects are counted in [`Decoded::unsigned`] or
/// [`Decoded::bad_signature`] and left out. SETUP_SIGNING frames go to
/// [`Decoded::setup_signing`] rather than [`Decoded::frames`].
pub fn decode_checked(datagram: &[u8], checker: Option<&Checker>) -> Decoded {
    decode_kept(datagram, checker, false)
}

/// [`decode_checked`], also keeping a copy of each accepted frame's raw
/// bytes in [`Decoded::raw`] when `keep_raw`.
pub fn decode_kept(datagram: &[u8], checker: Option<&Checker>, keep_raw: bool) -> Decoded {
    let mut reader = MavlinkReader::new(datagram);
    let mut out = Decoded::default();
    // Each iteration consumes at least one byte, so this terminates.
    loop {
        let raw = match reader.read_any_raw_message::<MavMessage>() {
            Ok(raw) => raw,
            Err(MessageReadError::Io(_)) => break,
            Err(MessageReadError::Parse(_)) => {
                out.bad_frames += 1;
                continue;
            }
        };
        let signed = match checker.map_or(Verdict::Accept { signed: false }, |c| c.check(&raw)) {
            Verdict::Accept { signed } => signed,
            Verdict::Unsigned => {
                out.unsigned += 1;
                continue;
            }
            Verdict::BadSignature => {
                out.bad_signature += 1;
                continue;
            }
        };
        let header = MavHeader {
            system_id: raw.system_id(),
            component_id: raw.component_id(),
            sequence: raw.sequence(),
        };
        let id = raw.message_id();
        let before = out.frames.len();
        match MavMessage::parse(raw.version(), id, raw.payload()) {
            Ok(MavMessage::SETUP_SIGNING(s)) => out.setup_signing.push((header, s, signed)),
            Ok(m) => out.frames.push((header, Frame::Message(m))),
            Err(_) if id == COMMAND_LONG_DATA::ID || id == COMMAND_INT_DATA::ID => {
                // Both share the layout of the fields needed here: the
                // command at bytes 28..30 and the targets at 30 and 31
                // (MAVLink 2 trims trailing zero bytes, so pad first).
                let mut p = [0u8; 64];
                let n = raw.payload().len().min(64);
                p[..n].copy_from_slice(&raw.payload()[..n]);
                out.frames.push((
                    header,
                    Frame::UnknownCommand(UnknownCommand {
                        command: u16::from_le_bytes([p[28], p[29]]),
                        target_system: p[30],
                        target_component: p[31],
                    }),
                ));
            }
            Err(_) => out.bad_frames += 1,
        }
        if keep_raw && out.frames.len() > before {
            let bytes = match &raw {
                mavlink::MAVLinkMessageRaw::V1(m) => m.raw_bytes(),
                mavlink::MAVLinkMessageRaw::V2(m) => m.raw_bytes(),
            };
            out.raw.push(bytes.into());
        }
    }
    out
}

#[cfg(test)]
fn crc_accumulate(byte: u8, crc: u16) -> u16 {
    let mut tmp = byte ^ (crc & 0xff) as u8;
    tmp ^= tmp << 4;
    let t = u16::from(tmp);
    (crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4)
}

/// The MAVLink checksum: CRC-16/MCRF4XX (X.25's polynomial, reflected,
/// initial 0xFFFF, no final xor), the C library's `crc_accumulate`, on
/// sixteen-byte tables (several bytes per step instead of one).
const MAVLINK_CRC: crc::Crc<u16, crc::Table<16>> =
    crc::Crc::<u16, crc::Table<16>>::new(&crc::CRC_16_MCRF4XX);

/// The MAVLink CRC (X.25) of `bytes` (a frame without its start byte and
/// checksum) followed by the message's CRC_EXTRA.
pub fn frame_crc(bytes: &[u8], extra_crc: u8) -> u16 {
    let mut d = MAVLINK_CRC.digest();
    d.update(bytes);
    d.update(&[extra_crc]);
    d.finalize()
}

/// Writes the checksum of the unsigned MAVLink 2 frame `frame` (start
/// byte to checksum, of a message whose CRC_EXTRA is `extra_crc`) into its
/// last two bytes, after its header or payload changed.
pub fn reseal(frame: &mut [u8], extra_crc: u8) {
    let end = frame.len() - 2;
    let crc = frame_crc(&frame[1..end], extra_crc);
    frame[end..].copy_from_slice(&crc.to_le_bytes());
}

/// A MAVLink 2 COMMAND_ACK frame for a command ID the dialect's enum cannot
/// hold (built by hand: same bytes the typed encoder would write).
pub fn encode_raw_command_ack(
    buf: &mut Vec<u8>,
    sysid: u8,
    compid: u8,
    sequence: u8,
    command: u16,
    result: u8,
    to: (u8, u8),
) {
    let mut payload = [0u8; 10];
    payload[..2].copy_from_slice(&command.to_le_bytes());
    payload[2] = result;
    payload[8] = to.0;
    payload[9] = to.1;
    let mut len = payload.len();
    while len > 1 && payload[len - 1] == 0 {
        len -= 1;
    }
    let id = COMMAND_ACK_DATA::ID.to_le_bytes();
    buf.clear();
    buf.extend_from_slice(&[
        0xFD, len as u8, 0, 0, sequence, sysid, compid, id[0], id[1], id[2],
    ]);
    buf.extend_from_slice(&payload[..len]);
    let crc = frame_crc(&buf[1..], COMMAND_ACK_DATA::EXTRA_CRC);
    buf.extend_from_slice(&crc.to_le_bytes());
}

/// Encodes `msg` as one MAVLink 2 frame into `buf` (cleared first).
pub fn encode(buf: &mut Vec<u8>, sysid: u8, compid: u8, sequence: u8, msg: &MavMessage) {
    buf.clear();
    encode_append(buf, sysid, compid, sequence, msg);
}

/// Appends `msg` as one MAVLink 2 frame to `buf` (for packing several
/// frames into one datagram).
pub fn encode_append(buf: &mut Vec<u8>, sysid: u8, compid: u8, sequence: u8, msg: &MavMessage) {
    let header = MavHeader {
        system_id: u32::from(sysid),
        component_id: compid,
        sequence,
    };
    append_v2(buf, header, msg);
}

/// The bytes of a MAVLink 2 header (after the start byte) and of the
/// checksum.
const V2_HEADER_LEN: usize = 9;
const CHECKSUM_LEN: usize = 2;

/// Appends `msg` as one unsigned MAVLink 2 frame from `header` to `buf`:
/// the bytes `mavlink::write_v2_msg` writes (the payload from the
/// dialect's own serializer, its trailing zeros cut), written in place at
/// the end of `buf` instead of through a zeroed frame buffer and a copy,
/// with the checksum on [`frame_crc`]'s tables. A system ID above 255 is
/// the caller's error (the links' IDs are `u8`); it is cut to its low byte.
pub fn append_v2(buf: &mut Vec<u8>, header: MavHeader, msg: &MavMessage) {
    const PAYLOAD_AT: usize = 1 + V2_HEADER_LEN;
    const MAX_PAYLOAD: usize = mavlink::consts::MAX_PAYLOAD_LEN;
    let start = buf.len();
    buf.resize(start + PAYLOAD_AT + MAX_PAYLOAD + CHECKSUM_LEN, 0);
    let frame = &mut buf[start..];
    let len = msg.ser(
        mavlink::MavlinkVersion::V2,
        &mut frame[PAYLOAD_AT..PAYLOAD_AT + MAX_PAYLOAD],
    );
    let id = msg.message_id();
    let id_le = id.to_le_bytes();
    frame[..PAYLOAD_AT].copy_from_slice(&[
        mavlink::MAV_STX_V2,
        len as u8,
        0, // incompatibility flags: unsigned
        0, // compatibility flags
        header.sequence,
        header.system_id as u8,
        header.component_id,
        id_le[0],
        id_le[1],
        id_le[2],
    ]);
    reseal(
        &mut frame[..PAYLOAD_AT + len + CHECKSUM_LEN],
        MavMessage::extra_crc(id),
    );
    buf.truncate(start + PAYLOAD_AT + len + CHECKSUM_LEN);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::*;
    use mavlink::MessageData;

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
        assert_eq!(d.frames.len(), 2);
        assert_eq!(d.frames[0].0.system_id, 7);
        let garbage: Vec<u8> = (0..200u32).map(|i| (i * 37 % 251) as u8).collect();
        assert!(decode(&garbage).frames.is_empty());
        assert!(decode(&[]).frames.is_empty());
        assert!(decode(&buf[..10]).frames.is_empty());
    }

    /// Every message of the dialect, with its default payload and with
    /// payloads of random bytes (those the dialect can parse), encodes to
    /// the bytes of mavlink's own `write_v2_msg`, header and CRC included.
    #[test]
    fn append_v2_writes_what_mavlink_writes_for_every_message() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let (mut ids, mut frames) = (0, 0);
        for id in 0..=u32::from(u16::MAX) {
            let Some(default) = MavMessage::default_message_from_id(id) else {
                continue;
            };
            ids += 1;
            let mut msgs = vec![default];
            for _ in 0..20 {
                let payload: Vec<u8> = (0..255).map(|_| next() as u8).collect();
                if let Ok(m) = MavMessage::parse(mavlink::MavlinkVersion::V2, id, &payload) {
                    msgs.push(m);
                }
            }
            for m in &msgs {
                let r = next();
                let header = MavHeader {
                    system_id: u32::from(r as u8),
                    component_id: (r >> 8) as u8,
                    sequence: (r >> 16) as u8,
                };
                let mut ours = vec![0xAA; (r >> 24) as usize % 7];
                let mut theirs = ours.clone();
                append_v2(&mut ours, header, m);
                mavlink::write_v2_msg(&mut theirs, header, m).expect("a Vec takes it");
                assert_eq!(ours, theirs, "message {id}: {m:?}");
                frames += 1;
            }
        }
        assert!(
            ids > 200 && frames > 2 * ids,
            "{ids} messages, {frames} frames"
        );
    }

    /// The table CRC equals the C library's byte-wise `crc_accumulate`.
    #[test]
    fn frame_crc_equals_crc_accumulate() {
        for n in 0..300usize {
            let bytes: Vec<u8> = (0..n).map(|i| (i * 131 + n * 7) as u8).collect();
            let extra = n as u8;
            let mut crc = bytes.iter().fold(0xFFFFu16, |c, &b| crc_accumulate(b, c));
            crc = crc_accumulate(extra, crc);
            assert_eq!(frame_crc(&bytes, extra), crc, "{n} bytes");
        }
    }

    #[test]
    fn raw_ack_matches_the_typed_encoder() {
        let typed = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            result: MavResult::MAV_RESULT_UNSUPPORTED,
            progress: 0,
            result_param2: 0,
            target_system: 255,
            target_component: 190,
        });
        let mut a = Vec::new();
        encode(&mut a, 3, 1, 9, &typed);
        let mut b = Vec::new();
        encode_raw_command_ack(&mut b, 3, 1, 9, 400, 3, (255, 190));
        assert_eq!(a, b);
        let mut c = Vec::new();
        encode_raw_command_ack(&mut c, 3, 1, 9, 400, 3, (0, 0));
        encode(
            &mut a,
            3,
            1,
            9,
            &MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                result: MavResult::MAV_RESULT_UNSUPPORTED,
                ..COMMAND_ACK_DATA::default()
            }),
        );
        assert_eq!(a, c);
    }

    #[test]
    fn unknown_command_ids_are_recognised() {
        // A COMMAND_LONG with command 12345 (not in common.xml): build it
        // from a known one and patch the command bytes and CRC.
        let mut raw = mavlink::MAVLinkV2MessageRaw::new();
        let cl = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_NAV_TAKEOFF,
            target_system: 1,
            target_component: 1,
            param7: 5.0,
            ..COMMAND_LONG_DATA::default()
        });
        raw.serialize_message(mavlink::MavHeader::default(), &cl);
        let mut bytes = raw.raw_bytes().to_vec();
        let len = bytes[1] as usize;
        bytes[10 + 28..10 + 30].copy_from_slice(&12345u16.to_le_bytes());
        let mut crc = 0xFFFFu16;
        for &b in &bytes[1..10 + len] {
            crc = crc_accumulate(b, crc);
        }
        crc = crc_accumulate(COMMAND_LONG_DATA::EXTRA_CRC, crc);
        bytes[10 + len..12 + len].copy_from_slice(&crc.to_le_bytes());
        let d = decode(&bytes);
        assert_eq!(d.frames.len(), 1, "{d:?}");
        match &d.frames[0].1 {
            Frame::UnknownCommand(u) => assert_eq!(
                (u.command, u.target_system, u.target_component),
                (12345, 1, 1)
            ),
            other => panic!("{other:?}"),
        }
    }
}
