//! A signing key (32 bytes, from hex in a scenario), the policy a
//! scenario sets, the mode a link is in, and a frame's verdict.

/// Bytes of a signing key.
pub const KEY_LEN: usize = 32;

/// A 32-byte MAVLink 2 signing key. Its `Debug` form does not show it.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct SigningKey(pub(super) [u8; KEY_LEN]);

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
