//! MAVLink 2 message signing for a vehicle's links (see `docs/signing.md`).
//!
//! A vehicle has one [`VehicleSigning`], shared by its two links and their
//! receive tasks. It holds the key (from the scenario's `[link.signing]`
//! table, or set at run time by SETUP_SIGNING) and one rust-mavlink
//! [`SigningData`] per link, which keeps that link's outgoing timestamp and
//! the replay state of every stream heard on it.
//!
//! Signing timestamps come from the wall clock (rust-mavlink reads
//! `SystemTime::now()`, as the MAVLink specification asks: 10 µs units
//! since 2015-01-01). That is the link layer only: the simulation never sees
//! them, and batch mode has no links, so determinism is unaffected.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, RwLock};

use mavlink::{MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, SigningConfig, SigningData};

use crate::link::dialect::{MavMessage, SETUP_SIGNING_DATA};

/// The MAVLink 2 incompatibility flag of a signed frame.
const IFLAG_SIGNED: u8 = 0x01;

/// Bytes of a signing key.
pub const KEY_LEN: usize = 32;

/// A 32-byte MAVLink 2 signing key. Its `Debug` form does not show it.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct SigningKey([u8; KEY_LEN]);

impl std::fmt::Debug for SigningKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SigningKey(..)")
    }
}

impl SigningKey {
    /// A key from its 32 bytes.
    pub fn new(bytes: [u8; KEY_LEN]) -> Self {
        Self(bytes)
    }

    /// Parses 64 hexadecimal digits (surrounding white space ignored).
    ///
    /// # Errors
    /// A message saying what was expected.
    pub fn from_hex(text: &str) -> Result<Self, String> {
        let t = text.trim();
        if t.len() != 2 * KEY_LEN || !t.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(format!(
                "expected {} hexadecimal digits (a 32-byte key), got {} characters",
                2 * KEY_LEN,
                t.len()
            ));
        }
        let mut key = [0u8; KEY_LEN];
        for (i, k) in key.iter_mut().enumerate() {
            *k = u8::from_str_radix(&t[2 * i..2 * i + 2], 16)
                .map_err(|e| format!("not hexadecimal: {e}"))?;
        }
        Ok(Self(key))
    }

    /// The key's bytes.
    pub fn bytes(&self) -> &[u8; KEY_LEN] {
        &self.0
    }

    /// True for the all-zero key, which SETUP_SIGNING uses to turn signing
    /// off.
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|b| *b == 0)
    }
}

/// The scenario's signing settings for every vehicle (`[link.signing]`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SigningPolicy {
    /// The fleet key; `None` leaves the links unsigned until a
    /// SETUP_SIGNING sets one.
    pub key: Option<SigningKey>,
    /// Drop unsigned frames (MAVLink 1 included). Only with a key.
    pub require: bool,
}

/// How a link treats signatures now.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SigningMode {
    /// No key: nothing is signed or checked.
    Off,
    /// A key: outgoing frames are signed, signed inbound frames are
    /// checked, unsigned ones accepted.
    Optional,
    /// A key: outgoing frames are signed, only validly signed inbound frames
    /// are accepted.
    Required,
}

/// What the signature check says about one inbound frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Accepted; `signed` when it carried a valid signature.
    Accept {
        /// The frame had a valid signature.
        signed: bool,
    },
    /// Unsigned (or MAVLink 1) while signing is required: dropped.
    Unsigned,
    /// A signature that does not match the key, or a replayed or stale
    /// timestamp: dropped.
    BadSignature,
}

/// The key with one [`SigningData`] per link.
struct Keyed {
    links: [SigningData; 2],
}

impl Keyed {
    fn new(key: SigningKey, require: bool) -> Self {
        // The MAVLink link ID in outgoing signatures is the link's index.
        let data = |link_id: u8| {
            SigningData::from_config(SigningConfig::new(key.0, link_id, true, !require))
        };
        Self {
            links: [data(0), data(1)],
        }
    }
}

/// One vehicle's signing state, shared by its links and their receive tasks.
pub struct VehicleSigning {
    sysid: u8,
    require: bool,
    /// True once a key is set: lets unsigned fleets skip the lock.
    active: AtomicBool,
    keyed: RwLock<Option<Arc<Keyed>>>,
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
    pub fn new(sysid: u8, policy: SigningPolicy) -> Arc<Self> {
        let keyed = policy.key.map(|k| Arc::new(Keyed::new(k, policy.require)));
        Arc::new(Self {
            sysid,
            require: policy.require && policy.key.is_some(),
            active: AtomicBool::new(keyed.is_some()),
            keyed: RwLock::new(keyed),
        })
    }

    fn current(&self) -> Option<Arc<Keyed>> {
        if !self.active.load(Ordering::Acquire) {
            return None;
        }
        // A poisoned lock only means a panic elsewhere; the key is intact.
        self.keyed.read().unwrap_or_else(|e| e.into_inner()).clone()
    }

    fn set(&self, keyed: Option<Keyed>) {
        let on = keyed.is_some();
        *self.keyed.write().unwrap_or_else(|e| e.into_inner()) = keyed.map(Arc::new);
        self.active.store(on, Ordering::Release);
    }

    /// The mode now.
    pub fn mode(&self) -> SigningMode {
        match (self.current().is_some(), self.require) {
            (false, _) => SigningMode::Off,
            (true, false) => SigningMode::Optional,
            (true, true) => SigningMode::Required,
        }
    }

    /// A checker for one datagram on `link`: takes the key once, then
    /// checks every frame.
    pub fn checker(&self, link: usize) -> Checker {
        Checker {
            keyed: self.current(),
            link: link.min(1),
            require: self.require,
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
    /// - `initial_timestamp` is not used: outgoing timestamps follow the
    ///   wall clock and never go backwards.
    pub fn setup(&self, s: &SETUP_SIGNING_DATA, from: SocketAddr, signed: bool) -> SetupOutcome {
        if s.target_system != self.sysid {
            return SetupOutcome::Refused;
        }
        let allowed = if self.current().is_some() {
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
        } else {
            // A run-time key keeps the scenario's `require`; without a
            // scenario key it is optional (unsigned peers still work).
            self.set(Some(Keyed::new(key, self.require)));
        }
        SetupOutcome::Applied
    }

    /// Appends `msg` as one MAVLink 2 frame to `buf`, signed when a key is
    /// set.
    pub fn encode_append(
        &self,
        link: usize,
        buf: &mut Vec<u8>,
        header: MavHeader,
        msg: &MavMessage,
    ) {
        // Writing into a Vec cannot fail. Unsigned links take the plain
        // encoder (the common case, on every frame of every vehicle).
        match self.current() {
            Some(keyed) => {
                let _ =
                    mavlink::write_v2_msg_signed(buf, header, msg, Some(&keyed.links[link.min(1)]));
            }
            None => {
                let _ = mavlink::write_v2_msg(buf, header, msg);
            }
        }
    }

    /// Signs the unsigned MAVLink 2 frame in `frame` (of a message whose
    /// CRC_EXTRA is `extra_crc`) in place when a key is set: the signed flag
    /// is set, the CRC recomputed and the 13 signature bytes appended.
    pub fn sign_raw(&self, link: usize, frame: &mut Vec<u8>, extra_crc: u8) {
        let Some(keyed) = self.current() else {
            return;
        };
        if frame.len() < 12 || frame[0] != 0xFD || frame.len() > mavlink::consts::MAX_FRAME_SIZE {
            return;
        }
        frame[2] |= IFLAG_SIGNED;
        let end = frame.len() - 2;
        let crc = crate::link::codec::frame_crc(&frame[1..end], extra_crc);
        frame[end..].copy_from_slice(&crc.to_le_bytes());
        let mut bytes = [0u8; mavlink::consts::MAX_FRAME_SIZE];
        bytes[..frame.len()].copy_from_slice(frame);
        let mut raw = MAVLinkV2MessageRaw::from_bytes_unparsed(bytes);
        keyed.links[link.min(1)].sign_message(&mut raw);
        frame.clear();
        frame.extend_from_slice(raw.raw_bytes());
    }
}

/// Checks the frames of one datagram against the key as it was when the
/// datagram arrived.
pub struct Checker {
    keyed: Option<Arc<Keyed>>,
    link: usize,
    require: bool,
}

impl Checker {
    /// The verdict on one frame.
    pub fn check(&self, raw: &MAVLinkMessageRaw) -> Verdict {
        let Some(keyed) = &self.keyed else {
            return Verdict::Accept { signed: false };
        };
        match raw {
            MAVLinkMessageRaw::V2(v2) if v2.incompatibility_flags() & IFLAG_SIGNED != 0 => {
                if keyed.links[self.link].verify_signature(v2) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::HEARTBEAT_DATA;

    #[test]
    fn hex_keys() {
        let k = SigningKey::from_hex(&"0a".repeat(32)).unwrap();
        assert_eq!(k.bytes(), &[10u8; 32]);
        assert!(SigningKey::from_hex("abc").is_err());
        assert!(SigningKey::from_hex(&"zz".repeat(32)).is_err());
        assert!(SigningKey::new([0; 32]).is_zero());
        assert_eq!(format!("{k:?}"), "SigningKey(..)");
    }

    #[test]
    fn setup_policy() {
        let local: SocketAddr = "127.0.0.1:5000".parse().unwrap();
        let remote: SocketAddr = "192.0.2.1:5000".parse().unwrap();
        let v = VehicleSigning::new(3, SigningPolicy::default());
        let mut s = SETUP_SIGNING_DATA {
            target_system: 3,
            secret_key: [7; 32],
            ..SETUP_SIGNING_DATA::default()
        };
        assert_eq!(v.setup(&s, remote, false), SetupOutcome::Refused);
        s.target_system = 4;
        assert_eq!(v.setup(&s, local, false), SetupOutcome::Refused);
        s.target_system = 3;
        assert_eq!(v.setup(&s, local, false), SetupOutcome::Applied);
        assert_eq!(v.mode(), SigningMode::Optional);
        // Now only a signed one may change it.
        s.secret_key = [0; 32];
        assert_eq!(v.setup(&s, local, false), SetupOutcome::Refused);
        assert_eq!(v.setup(&s, local, true), SetupOutcome::Applied);
        assert_eq!(v.mode(), SigningMode::Off);
        let req = VehicleSigning::new(
            3,
            SigningPolicy {
                key: Some(SigningKey::new([1; 32])),
                require: true,
            },
        );
        assert_eq!(req.setup(&s, local, true), SetupOutcome::Refused);
        assert_eq!(req.mode(), SigningMode::Required);
    }

    #[test]
    fn signed_round_trip_and_wrong_key() {
        let policy = |b: u8| SigningPolicy {
            key: Some(SigningKey::new([b; 32])),
            require: true,
        };
        let a = VehicleSigning::new(1, policy(1));
        let b = VehicleSigning::new(1, policy(1));
        let wrong = VehicleSigning::new(1, policy(2));
        let mut buf = Vec::new();
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        a.encode_append(0, &mut buf, MavHeader::default(), &hb);
        assert_eq!(buf.len(), 34);
        let raw = mavlink::MavlinkReader::new(&buf[..])
            .read_any_raw_message::<MavMessage>()
            .unwrap();
        assert_eq!(wrong.checker(0).check(&raw), Verdict::BadSignature);
        assert_eq!(b.checker(0).check(&raw), Verdict::Accept { signed: true });
        // The same frame again is a replay.
        assert_eq!(b.checker(0).check(&raw), Verdict::BadSignature);
        let off = VehicleSigning::new(1, SigningPolicy::default());
        buf.clear();
        off.encode_append(0, &mut buf, MavHeader::default(), &hb);
        assert_eq!(buf.len(), 21);
        let raw = mavlink::MavlinkReader::new(&buf[..])
            .read_any_raw_message::<MavMessage>()
            .unwrap();
        assert_eq!(b.checker(0).check(&raw), Verdict::Unsigned);
        let optional = VehicleSigning::new(
            1,
            SigningPolicy {
                key: Some(SigningKey::new([1; 32])),
                require: false,
            },
        );
        assert_eq!(
            optional.checker(1).check(&raw),
            Verdict::Accept { signed: false }
        );
    }
}
