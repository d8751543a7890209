//! `.tlog` telemetry logs as MAVProxy writes them: before each raw MAVLink
//! frame, its time as a big-endian `u64` of microseconds since the Unix
//! epoch. pymavlink's `mavutil.mavlink_connection("x.tlog")`, MAVExplorer
//! and QGroundControl's log replay read this.
//!
//! The stamp is the scenario epoch plus simulated time, never the wall
//! clock, so two runs of one scenario give byte-identical logs.

use std::io::{self, Write};

/// Largest MAVLink frame: a v2 frame with a 255-byte payload and a
/// signature (10 header + 255 payload + 2 CRC + 13 signature bytes).
pub const MAX_FRAME_LEN: usize = 280;

/// Bytes of the timestamp before each frame.
pub const STAMP_LEN: usize = 8;

/// First byte of a MAVLink 1 frame.
const MAGIC_V1: u8 = 0xFE;
/// First byte of a MAVLink 2 frame.
const MAGIC_V2: u8 = 0xFD;
/// `incompat_flags` bit of a signed MAVLink 2 frame.
const FLAG_SIGNED: u8 = 0x01;

/// The tlog stamp of simulated time `time_s` after `epoch_unix_us`, in
/// microseconds since the Unix epoch (negative or non-finite times clamp to
/// the epoch).
///
/// # Example
/// ```
/// use mavswarm::record::tlog::stamp_us;
/// assert_eq!(stamp_us(1_767_225_600_000_000, 1.5), 1_767_225_601_500_000);
/// ```
pub fn stamp_us(epoch_unix_us: u64, time_s: f64) -> u64 {
    let us = if time_s.is_finite() && time_s > 0.0 {
        (time_s * 1e6).round() as u64
    } else {
        0
    };
    epoch_unix_us.saturating_add(us)
}

/// The length of the MAVLink frame at the start of `bytes`, from its
/// header (v1 or v2, signed or not); None when `bytes` does not start with
/// a frame's magic byte or is too short to hold its header.
pub fn frame_len(bytes: &[u8]) -> Option<usize> {
    match *bytes.first()? {
        MAGIC_V1 => Some(usize::from(*bytes.get(1)?) + 8),
        MAGIC_V2 => {
            let payload = usize::from(*bytes.get(1)?);
            let signed = *bytes.get(2)? & FLAG_SIGNED != 0;
            Some(payload + 12 + if signed { 13 } else { 0 })
        }
        _ => None,
    }
}

/// Writes tlog records into `W`. Each record (stamp and frame) goes to the
/// writer in one `write_all` of a reused buffer, so a buffered writer that
/// is flushed between records only ever holds whole records.
#[derive(Debug)]
pub struct TlogWriter<W: Write> {
    out: W,
    epoch_unix_us: u64,
    buf: Vec<u8>,
}

impl<W: Write> TlogWriter<W> {
    /// A writer stamping frames with `epoch_unix_us` (Unix µs of simulated
    /// t = 0, e.g. the scenario's `[sim] epoch_unix_s` × 10⁶) plus simulated
    /// time.
    pub fn new(out: W, epoch_unix_us: u64) -> Self {
        Self {
            out,
            epoch_unix_us,
            buf: Vec::with_capacity(STAMP_LEN + MAX_FRAME_LEN),
        }
    }

    /// Appends one frame seen at simulated time `time_s`.
    ///
    /// # Errors
    /// The writer's I/O error.
    pub fn write_frame(&mut self, time_s: f64, frame: &[u8]) -> io::Result<()> {
        self.buf.clear();
        self.buf
            .extend_from_slice(&stamp_us(self.epoch_unix_us, time_s).to_be_bytes());
        self.buf.extend_from_slice(frame);
        self.out.write_all(&self.buf)
    }

    /// The underlying writer.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
    }

    /// Gives back the underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}

/// One record read back from a tlog.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TlogRecord<'a> {
    /// The stamp, Unix µs.
    pub stamp_us: u64,
    /// The raw MAVLink frame.
    pub frame: &'a [u8],
}

/// The whole records of a tlog, in order. Reading stops at the first record
/// that is cut short (a log whose writer was killed) or whose frame does not
/// start with a MAVLink magic byte; the second value is the number of
/// bytes that were read as whole records.
pub fn read_records(bytes: &[u8]) -> (Vec<TlogRecord<'_>>, usize) {
    let mut out = Vec::new();
    let mut at = 0;
    while bytes.len() - at > STAMP_LEN {
        let rest = &bytes[at + STAMP_LEN..];
        let Some(len) = frame_len(rest) else { break };
        if rest.len() < len {
            break;
        }
        let mut stamp = [0u8; STAMP_LEN];
        stamp.copy_from_slice(&bytes[at..at + STAMP_LEN]);
        out.push(TlogRecord {
            stamp_us: u64::from_be_bytes(stamp),
            frame: &rest[..len],
        });
        at += STAMP_LEN + len;
    }
    (out, at)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A v2 HEARTBEAT-shaped frame (payload 9 bytes, unsigned): the bytes
    /// after the header do not matter to the tlog layer.
    fn frame(seq: u8) -> Vec<u8> {
        let mut f = vec![MAGIC_V2, 9, 0, 0, seq, 1, 1, 0, 0, 0];
        f.extend_from_slice(&[0; 9]);
        f.extend_from_slice(&[0xAB, 0xCD]);
        f
    }

    #[test]
    fn records_are_a_big_endian_stamp_then_the_frame() {
        let mut w = TlogWriter::new(Vec::new(), 1_000_000);
        w.write_frame(0.25, &frame(7)).unwrap();
        let bytes = w.into_inner();
        assert_eq!(&bytes[..8], &1_250_000u64.to_be_bytes());
        assert_eq!(&bytes[8..], frame(7).as_slice());
    }

    #[test]
    fn frame_len_knows_v1_v2_and_signed_frames() {
        assert_eq!(frame_len(&frame(0)), Some(21));
        assert_eq!(frame_len(&[MAGIC_V2, 9, FLAG_SIGNED]), Some(34));
        assert_eq!(frame_len(&[MAGIC_V1, 9]), Some(17));
        assert_eq!(frame_len(&[0x00, 9]), None);
        assert_eq!(frame_len(&[MAGIC_V2]), None);
    }

    #[test]
    fn a_log_cut_at_any_byte_reads_back_its_whole_records_only() {
        let mut w = TlogWriter::new(Vec::new(), 0);
        for i in 0..4 {
            w.write_frame(f64::from(i), &frame(i as u8)).unwrap();
        }
        let bytes = w.into_inner();
        let rec = 8 + 21;
        for cut in 0..=bytes.len() {
            let (records, used) = read_records(&bytes[..cut]);
            assert_eq!(records.len(), cut / rec, "cut at {cut}");
            assert_eq!(used, records.len() * rec);
            for (i, r) in records.iter().enumerate() {
                assert_eq!(r.stamp_us, i as u64 * 1_000_000);
                assert_eq!(r.frame, frame(i as u8).as_slice());
            }
        }
    }

    #[test]
    fn stamps_clamp_bad_times_to_the_epoch() {
        assert_eq!(stamp_us(5, -1.0), 5);
        assert_eq!(stamp_us(5, f64::NAN), 5);
        assert_eq!(stamp_us(u64::MAX, 1.0), u64::MAX);
    }
}
