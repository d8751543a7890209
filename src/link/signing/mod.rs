//! MAVLink 2 message signing for a vehicle's links (see `docs/signing.md`).
//!
//! A vehicle has one [`VehicleSigning`], shared by its two links and their
//! receive tasks. It holds the key (from the scenario's `[link.signing]`
//! table, or set at run time by SETUP_SIGNING), the replay state of every
//! stream heard on either link (the last timestamp per signature link ID,
//! system and component: a frame accepted on one link is a replay on the
//! other), and one outgoing clock for both links.
//!
//! Signing timestamps come from the wall clock (`SystemTime::now()`, as the
//! MAVLink specification asks: 10 µs units since 2015-01-01), are 48 bits
//! and never go backwards nor wrap; an inbound timestamp more than
//! [`FUTURE_WINDOW_S`] ahead of the vehicle's clock is dropped without
//! moving its stream. That is the link layer only: the simulation never sees
//! them, and batch mode has no links, so determinism is unaffected.
//!
//! The key, the policy and the verdicts are in `key`; the per-vehicle
//! state and the per-datagram [`Checker`] here.

mod key;
#[cfg(test)]
mod tests;

pub use key::{KEY_LEN, SigningKey, SigningMode, SigningPolicy, Verdict};

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};

use mavlink::{MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader};

use crate::link::dialect::{MavMessage, SETUP_SIGNING_DATA};
use crate::link::ids::{LinkIndex, SystemId};

/// The MAVLink 2 incompatibility flag of a signed frame.
const IFLAG_SIGNED: u8 = 0x01;

/// Largest 48-bit signing timestamp: outgoing timestamps stop here rather
/// than wrap to 0 (in the year 2104).
pub const TIMESTAMP_MAX: u64 = (1 << 48) - 1;

/// Signing timestamps per second (10 µs units).
pub const TICKS_PER_S: u64 = 100_000;

/// How far ahead of the vehicle's clock an inbound timestamp may be: a frame
/// dated later is dropped and leaves its stream as it was, so one
/// future-dated frame cannot lock out the peers whose clocks are right.
pub const FUTURE_WINDOW_S: u64 = 60;

/// How far behind the vehicle's clock the first frame of a new stream may
/// be (the MAVLink 2 specification's one minute).
pub const NEW_STREAM_PAST_S: u64 = 60;

/// Most streams remembered per key: a new stream beyond them replaces the
/// one heard least recently (only validly signed frames make streams, so
/// only key holders fill it).
pub const MAX_STREAMS: usize = 4096;

/// A stream as MAVLink 2 signing names it: (signature link ID, source
/// system, source component).
type StreamKey = (u8, u32, u8);

/// A key and the replay state of every stream heard under it, shared by the
/// vehicle's two links: a frame accepted on one link is a replay on the
/// other too (a stream is named by its link ID, system and component, not
/// by the socket it came in on).
struct Keyed {
    key: SigningKey,
    streams: Mutex<HashMap<StreamKey, u64>>,
}

impl Keyed {
    fn new(key: SigningKey) -> Self {
        Self {
            key,
            streams: Mutex::new(HashMap::new()),
        }
    }

    /// Checks one signed frame against the key and the replay state, with
    /// the vehicle's clock at `now`; a valid frame moves its stream on.
    fn verify(&self, v2: &MAVLinkV2MessageRaw, now: u64) -> bool {
        let ts = v2.signature_timestamp();
        if ts > now.saturating_add(FUTURE_WINDOW_S * TICKS_PER_S) {
            return false;
        }
        let stream = (v2.signature_link_id(), v2.system_id(), v2.component_id());
        let mut streams = self.streams.lock().unwrap_or_else(|e| e.into_inner());
        match streams.get(&stream) {
            Some(last) if ts <= *last => return false,
            Some(_) => {}
            None if ts.saturating_add(NEW_STREAM_PAST_S * TICKS_PER_S) < now => return false,
            None => {}
        }
        let mut sig = [0u8; mavlink::consts::v2::SIGNATURE_VALUE_SIZE];
        v2.calculate_signature(&self.key.0, &mut sig);
        if sig != v2.signature_value() {
            return false;
        }
        if streams.len() >= MAX_STREAMS && !streams.contains_key(&stream) {
            let oldest = streams.iter().min_by_key(|(_, t)| **t).map(|(k, _)| *k);
            if let Some(k) = oldest {
                streams.remove(&k);
            }
        }
        streams.insert(stream, ts);
        true
    }
}

/// The wall clock as a signing timestamp: 10 µs units since
/// 2015-01-01 00:00 UTC.
fn wall_timestamp() -> u64 {
    let us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros());
    let t = us.saturating_sub(1_420_070_400_000_000) / 10;
    u64::try_from(t).unwrap_or(u64::MAX).min(TIMESTAMP_MAX)
}

/// One vehicle's signing state, shared by its links and their receive tasks.
pub struct VehicleSigning {
    /// `None` for a link not yet given to a vehicle
    /// ([`VehicleSigning::unassigned`]).
    sysid: Option<SystemId>,
    require: bool,
    /// True once a key is set: lets unsigned fleets skip the lock.
    active: AtomicBool,
    keyed: RwLock<Option<Arc<Keyed>>>,
    /// The last outgoing timestamp, of both links and every key the vehicle
    /// had: outgoing timestamps only go up. Inbound timestamps never move it.
    sent: AtomicU64,
    /// The wall clock (a fixed one in tests).
    clock: fn() -> u64,
}

impl std::fmt::Debug for VehicleSigning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VehicleSigning")
            .field("sysid", &self.sysid)
            .field("mode", &self.mode())
            .finish()
    }
}

/// What a SETUP_SIGNING did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupOutcome {
    /// The new key is in use (or signing was turned off by a zero key).
    Applied,
    /// Not for this vehicle, or not allowed by the policy: ignored.
    Refused,
}

impl VehicleSigning {
    /// The signing state of vehicle `sysid` under `policy`.
    pub fn new(sysid: SystemId, policy: SigningPolicy) -> Arc<Self> {
        Self::with_clock(sysid, policy, wall_timestamp)
    }

    /// As [`VehicleSigning::new`] with `clock` for the wall clock (a signing
    /// timestamp).
    pub fn with_clock(sysid: SystemId, policy: SigningPolicy, clock: fn() -> u64) -> Arc<Self> {
        Self::build(Some(sysid), policy, clock)
    }

    /// The unsigned state of a link not yet given to a vehicle: it answers
    /// only a SETUP_SIGNING aimed at system 0.
    pub fn unassigned() -> Arc<Self> {
        Self::build(None, SigningPolicy::default(), wall_timestamp)
    }

    fn build(sysid: Option<SystemId>, policy: SigningPolicy, clock: fn() -> u64) -> Arc<Self> {
        let keyed = policy.key.map(|k| Arc::new(Keyed::new(k)));
        Arc::new(Self {
            sysid,
            require: policy.require && policy.key.is_some(),
            active: AtomicBool::new(keyed.is_some()),
            keyed: RwLock::new(keyed),
            sent: AtomicU64::new(0),
            clock,
        })
    }

    fn current(&self) -> Option<Arc<Keyed>> {
        if !self.active.load(Ordering::Acquire) {
            return None;
        }
        // A poisoned lock only means a panic elsewhere; the key is intact.
        self.keyed.read().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// The vehicle's clock: the wall clock, or the last outgoing timestamp
    /// when that is later.
    fn now(&self) -> u64 {
        (self.clock)().max(self.sent.load(Ordering::Acquire))
    }

    /// The next outgoing timestamp: the wall clock, but always above the
    /// previous one, and never past [`TIMESTAMP_MAX`] (no wrap to 0).
    fn next_timestamp(&self) -> u64 {
        let wall = (self.clock)().min(TIMESTAMP_MAX);
        let mut prev = self.sent.load(Ordering::Acquire);
        loop {
            let next = wall.max(prev.saturating_add(1)).min(TIMESTAMP_MAX);
            match self
                .sent
                .compare_exchange_weak(prev, next, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return next,
                Err(p) => prev = p,
            }
        }
    }

    /// The mode now.
    pub fn mode(&self) -> SigningMode {
        match (self.current().is_some(), self.require) {
            (false, _) => SigningMode::Off,
            (true, false) => SigningMode::Optional,
            (true, true) => SigningMode::Required,
        }
    }

    /// A checker for one datagram on `link` (either: both share the replay
    /// state): takes the key and the clock once, then checks every frame.
    pub fn checker(&self, link: LinkIndex) -> Checker {
        let keyed = self.current();
        let now = if keyed.is_some() { self.now() } else { 0 };
        let _ = link;
        Checker {
            keyed,
            require: self.require,
            now,
        }
    }

    /// Handles a SETUP_SIGNING that arrived on a link from `from`, `signed`
    /// telling whether it carried a valid signature. The policy:
    ///
    /// - it must target this vehicle (`target_system` is its system ID);
    /// - with a key set, only a validly signed SETUP_SIGNING may change it;
    /// - with no key yet, a peer on the loopback interface may set one (a
    ///   local GCS provisioning the vehicle), a remote peer may not;
    /// - an all-zero key turns signing off, unless the scenario requires
    ///   signing (then it is refused);
    /// - the key in use again keeps the replay state (old frames stay
    ///   replays); a new key starts it anew;
    /// - `initial_timestamp` is not used: outgoing timestamps follow the
    ///   wall clock and never go backwards.
    pub fn setup(&self, s: &SETUP_SIGNING_DATA, from: SocketAddr, signed: bool) -> SetupOutcome {
        if s.target_system != self.sysid.map_or(0, SystemId::get) {
            return SetupOutcome::Refused;
        }
        let current = self.current();
        let allowed = if current.is_some() {
            signed
        } else {
            from.ip().is_loopback()
        };
        let key = SigningKey(s.secret_key);
        if !allowed || (key.is_zero() && self.require) {
            return SetupOutcome::Refused;
        }
        if key.is_zero() {
            self.set(None);
        } else if current.is_none_or(|k| k.key != key) {
            // A run-time key keeps the scenario's `require`; without a
            // scenario key it is optional (unsigned peers still work).
            self.set(Some(Keyed::new(key)));
        }
        SetupOutcome::Applied
    }

    fn set(&self, keyed: Option<Keyed>) {
        let on = keyed.is_some();
        *self.keyed.write().unwrap_or_else(|e| e.into_inner()) = keyed.map(Arc::new);
        self.active.store(on, Ordering::Release);
    }

    /// True when outgoing frames are signed now (a key is set and
    /// signing is on).
    pub fn signs_outgoing(&self) -> bool {
        self.current().is_some()
    }

    /// Appends `msg` as one MAVLink 2 frame to `buf`, signed when a key is
    /// set.
    pub fn encode_append(
        &self,
        link: LinkIndex,
        buf: &mut Vec<u8>,
        header: MavHeader,
        msg: &MavMessage,
    ) {
        // Writing into a Vec cannot fail. Unsigned links take the plain
        // encoder (the common case, on every frame of every vehicle).
        match self.current() {
            Some(keyed) => {
                let mut raw = MAVLinkV2MessageRaw::new();
                raw.serialize_message_for_signing(header, msg);
                self.sign(&keyed, link, &mut raw);
                buf.extend_from_slice(raw.raw_bytes());
            }
            None => crate::link::codec::append_v2(buf, header, msg),
        }
    }

    /// Fills in the signature of `raw` (whose signed flag is set): the
    /// link's ID, the next timestamp and the 6 signature bytes.
    fn sign(&self, keyed: &Keyed, link: LinkIndex, raw: &mut MAVLinkV2MessageRaw) {
        // The MAVLink link ID in outgoing signatures is the link's index.
        *raw.signature_link_id_mut() = link.byte();
        let ts = self.next_timestamp().to_le_bytes();
        raw.signature_timestamp_bytes_mut()
            .copy_from_slice(&ts[..mavlink::consts::v2::SIGNATURE_TIMESTAMP_SIZE]);
        let mut sig = [0u8; mavlink::consts::v2::SIGNATURE_VALUE_SIZE];
        raw.calculate_signature(&keyed.key.0, &mut sig);
        raw.signature_value_mut().copy_from_slice(&sig);
    }

    /// Signs the unsigned MAVLink 2 frame in `frame` (of a message whose
    /// CRC_EXTRA is `extra_crc`) in place when a key is set: the signed flag
    /// is set, the CRC recomputed and the 13 signature bytes appended.
    pub fn sign_raw(&self, link: LinkIndex, frame: &mut Vec<u8>, extra_crc: u8) {
        let Some(keyed) = self.current() else {
            return;
        };
        if frame.len() < 12
            || frame[0] != 0xFD
            || frame.len() + mavlink::consts::v2::SIGNATURE_SIZE > mavlink::consts::MAX_FRAME_SIZE
        {
            return;
        }
        frame[2] |= IFLAG_SIGNED;
        crate::link::codec::reseal(frame, extra_crc);
        let mut bytes = [0u8; mavlink::consts::MAX_FRAME_SIZE];
        bytes[..frame.len()].copy_from_slice(frame);
        let mut raw = MAVLinkV2MessageRaw::from_bytes_unparsed(bytes);
        self.sign(&keyed, link, &mut raw);
        frame.clear();
        frame.extend_from_slice(raw.raw_bytes());
    }
}

/// Checks the frames of one datagram against the key as it was when the
/// datagram arrived.
pub struct Checker {
    keyed: Option<Arc<Keyed>>,
    require: bool,
    /// The vehicle's clock when the datagram arrived.
    now: u64,
}

impl Checker {
    /// The verdict on one frame.
    pub fn check(&self, raw: &MAVLinkMessageRaw) -> Verdict {
        let Some(keyed) = &self.keyed else {
            return Verdict::Accept { signed: false };
        };
        match raw {
            MAVLinkMessageRaw::V2(v2) if v2.incompatibility_flags() & IFLAG_SIGNED != 0 => {
                if keyed.verify(v2, self.now) {
                    Verdict::Accept { signed: true }
                } else {
                    Verdict::BadSignature
                }
            }
            _ if self.require => Verdict::Unsigned,
            _ => Verdict::Accept { signed: false },
        }
    }
}
