//! A channel's configuration ([`ChannelConfig`]: loss, latency, jitter,
//! bandwidth, queue, burst loss) with its ranges, the presets, and the
//! impairment as a scenario or the control API writes it
//! ([`ImpairmentSpec`]), resolved into every link's channels.

use super::{
    DEFAULT_QUEUE_BYTES, MAX_BANDWIDTH_BYTES_PER_S, MAX_JITTER_MS, MAX_LATENCY_MS, MAX_QUEUE_BYTES,
    MIN_BANDWIDTH_BYTES_PER_S,
};
use crate::link::ids::LinkIndex;
use serde::{Deserialize, Serialize};

/// A Gilbert–Elliott burst-loss chain. The mean burst (run of the bad
/// state) is `1 / p_bad_good` datagrams; the share of time in the bad
/// state `p_good_bad / (p_good_bad + p_bad_good)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GilbertElliott {
    /// Probability of moving good → bad before a datagram, 0 … 1.
    pub p_good_bad: f64,
    /// Probability of moving bad → good before a datagram, 0 … 1.
    pub p_bad_good: f64,
    /// Loss probability in the good state, 0 … 1 (default 0).
    #[serde(default)]
    pub loss_good: f64,
    /// Loss probability in the bad state, 0 … 1 (default 1).
    #[serde(default = "one")]
    pub loss_bad: f64,
}

pub(super) fn one() -> f64 {
    1.0
}

/// How one direction of one link is impaired. The default is a perfect
/// channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelConfig {
    /// Independent loss probability, 0 … 1 (ignored with `burst`).
    pub loss: f64,
    /// Burst loss instead of `loss`.
    pub burst: Option<GilbertElliott>,
    /// Latency, 0 … [`MAX_LATENCY_MS`] ms.
    pub latency_ms: f64,
    /// Jitter, the σ of the Gaussian added to the latency, 0 …
    /// [`MAX_JITTER_MS`] ms.
    pub jitter_ms: f64,
    /// Bandwidth, bytes/s: 0 (unlimited) or [`MIN_BANDWIDTH_BYTES_PER_S`] …
    /// [`MAX_BANDWIDTH_BYTES_PER_S`].
    pub bandwidth_bytes_per_s: f64,
    /// Bytes waiting for the bandwidth at most, 0 … [`MAX_QUEUE_BYTES`]
    /// (default [`DEFAULT_QUEUE_BYTES`]).
    pub queue_bytes: f64,
}

impl Default for ChannelConfig {
    fn default() -> Self {
        Self {
            loss: 0.0,
            burst: None,
            latency_ms: 0.0,
            jitter_ms: 0.0,
            bandwidth_bytes_per_s: 0.0,
            queue_bytes: DEFAULT_QUEUE_BYTES,
        }
    }
}

/// A value out of its range: the key (relative, `loss`, `burst.p_bad_good`)
/// and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: expected {expected}, got {got}")]
pub struct RangeError {
    /// The key, relative to the channel's table.
    pub key: String,
    /// The range.
    pub expected: String,
    /// The value given.
    pub got: String,
}

pub(super) fn within(key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), RangeError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(RangeError {
            key: key.into(),
            expected: format!("a number in {lo} … {hi}{unit}"),
            got: v.to_string(),
        })
    }
}

impl ChannelConfig {
    /// True when the channel changes nothing.
    pub fn is_perfect(&self) -> bool {
        self.loss == 0.0
            && self
                .burst
                .is_none_or(|b| b.loss_good == 0.0 && (b.loss_bad == 0.0 || b.p_good_bad == 0.0))
            && self.latency_ms == 0.0
            && self.jitter_ms == 0.0
            && self.bandwidth_bytes_per_s == 0.0
    }

    /// Checks every value against its range.
    ///
    /// # Errors
    /// The first value out of range, naming its key.
    pub fn check(&self) -> Result<(), RangeError> {
        within("loss", self.loss, 0.0, 1.0, "")?;
        if let Some(b) = &self.burst {
            within("burst.p_good_bad", b.p_good_bad, 0.0, 1.0, "")?;
            within("burst.p_bad_good", b.p_bad_good, 0.0, 1.0, "")?;
            within("burst.loss_good", b.loss_good, 0.0, 1.0, "")?;
            within("burst.loss_bad", b.loss_bad, 0.0, 1.0, "")?;
        }
        within("latency_ms", self.latency_ms, 0.0, MAX_LATENCY_MS, " ms")?;
        within("jitter_ms", self.jitter_ms, 0.0, MAX_JITTER_MS, " ms")?;
        let bw = self.bandwidth_bytes_per_s;
        if bw != 0.0 {
            within(
                "bandwidth_bytes_per_s",
                bw,
                MIN_BANDWIDTH_BYTES_PER_S,
                MAX_BANDWIDTH_BYTES_PER_S,
                " bytes/s (or 0: unlimited)",
            )?;
        }
        within(
            "queue_bytes",
            self.queue_bytes,
            0.0,
            MAX_QUEUE_BYTES,
            " bytes",
        )?;
        Ok(())
    }
}

/// A telemetry radio preset (README "Link impairment" gives the sources).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// A perfect link.
    None,
    /// A SiK 433/915 MHz radio at 57600 baud.
    Sik,
    /// Wi-Fi.
    Wifi,
    /// LTE (cellular).
    Lte,
}

impl Preset {
    /// The channel of this preset (the same both ways).
    pub fn channel(self) -> ChannelConfig {
        let d = ChannelConfig::default();
        match self {
            Self::None => d,
            // 57600 baud 8N1 = 5760 bytes/s on the serial side; 30–100 ms.
            Self::Sik => ChannelConfig {
                loss: 0.01,
                latency_ms: 50.0,
                jitter_ms: 15.0,
                bandwidth_bytes_per_s: 5_760.0,
                queue_bytes: 4_096.0,
                ..d
            },
            Self::Wifi => ChannelConfig {
                loss: 0.01,
                latency_ms: 2.0,
                jitter_ms: 1.0,
                bandwidth_bytes_per_s: 2.5e6,
                queue_bytes: 262_144.0,
                ..d
            },
            // 0.5 % of datagrams lost, in bursts of 5 on average.
            Self::Lte => ChannelConfig {
                burst: Some(GilbertElliott {
                    p_good_bad: 0.001_005,
                    p_bad_good: 0.2,
                    loss_good: 0.0,
                    loss_bad: 1.0,
                }),
                latency_ms: 50.0,
                jitter_ms: 20.0,
                bandwidth_bytes_per_s: 1.25e6,
                queue_bytes: 262_144.0,
                ..d
            },
        }
    }
}

/// Which of a vehicle's links a setting or an outage applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkChoice {
    /// Both (default).
    #[default]
    Both,
    /// The GCS link (0) only.
    Gcs,
    /// The API link (1) only.
    Api,
}

impl LinkChoice {
    /// True when it includes link `index`.
    pub fn includes(self, index: LinkIndex) -> bool {
        match self {
            Self::Both => true,
            Self::Gcs => index == LinkIndex::GCS,
            Self::Api => index == LinkIndex::API,
        }
    }
}

/// Overrides of a channel's values (every key optional).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelOverride {
    /// See [`ChannelConfig::loss`]; replaces a burst model.
    pub loss: Option<f64>,
    /// See [`ChannelConfig::burst`]; replaces `loss`.
    pub burst: Option<GilbertElliott>,
    /// See [`ChannelConfig::latency_ms`].
    pub latency_ms: Option<f64>,
    /// See [`ChannelConfig::jitter_ms`].
    pub jitter_ms: Option<f64>,
    /// See [`ChannelConfig::bandwidth_bytes_per_s`].
    pub bandwidth_bytes_per_s: Option<f64>,
    /// See [`ChannelConfig::queue_bytes`].
    pub queue_bytes: Option<f64>,
}

impl ChannelOverride {
    pub(super) fn apply(&self, c: &mut ChannelConfig) -> Result<(), RangeError> {
        if self.loss.is_some() && self.burst.is_some() {
            return Err(RangeError {
                key: "burst".into(),
                expected: "either loss or burst, not both".into(),
                got: "both".into(),
            });
        }
        if let Some(v) = self.loss {
            c.loss = v;
            c.burst = None;
        }
        if let Some(b) = self.burst {
            c.burst = Some(b);
            c.loss = 0.0;
        }
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut c.latency_ms, self.latency_ms);
        set(&mut c.jitter_ms, self.jitter_ms);
        set(&mut c.bandwidth_bytes_per_s, self.bandwidth_bytes_per_s);
        set(&mut c.queue_bytes, self.queue_bytes);
        Ok(())
    }
}

/// A link impairment as written in a scenario (`[link_impairment]`, a
/// `[[fleet]]`'s `link_impairment`) or sent to `PUT /vehicles/{id}/link`:
/// a preset, values over it for both directions, then values for one
/// direction (`up` to the vehicle, `down` from it), on the links chosen.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpairmentSpec {
    /// The starting point (default `none`: a perfect link).
    pub preset: Option<Preset>,
    /// `both` (default), `gcs` or `api`: the other link stays perfect.
    #[serde(default)]
    pub links: LinkChoice,
    /// See [`ChannelConfig::loss`].
    pub loss: Option<f64>,
    /// See [`ChannelConfig::burst`].
    pub burst: Option<GilbertElliott>,
    /// See [`ChannelConfig::latency_ms`].
    pub latency_ms: Option<f64>,
    /// See [`ChannelConfig::jitter_ms`].
    pub jitter_ms: Option<f64>,
    /// See [`ChannelConfig::bandwidth_bytes_per_s`].
    pub bandwidth_bytes_per_s: Option<f64>,
    /// See [`ChannelConfig::queue_bytes`].
    pub queue_bytes: Option<f64>,
    /// Values for the direction to the vehicle only.
    pub up: Option<ChannelOverride>,
    /// Values for the direction from the vehicle only.
    pub down: Option<ChannelOverride>,
}

/// A vehicle's resolved impairment: `[link][direction]`, direction 0 up
/// (to the vehicle), 1 down (from it).
pub type VehicleChannels = [[ChannelConfig; 2]; 2];

impl ImpairmentSpec {
    /// The channels of a vehicle, every value checked.
    ///
    /// # Errors
    /// The first value out of range, its key relative to the spec (`loss`,
    /// `up.latency_ms`).
    pub fn resolve(&self) -> Result<VehicleChannels, RangeError> {
        let mut base = self.preset.unwrap_or(Preset::None).channel();
        let top = ChannelOverride {
            loss: self.loss,
            burst: self.burst,
            latency_ms: self.latency_ms,
            jitter_ms: self.jitter_ms,
            bandwidth_bytes_per_s: self.bandwidth_bytes_per_s,
            queue_bytes: self.queue_bytes,
        };
        top.apply(&mut base)?;
        base.check()?;
        let mut dirs = [base; 2];
        for (k, (name, o)) in [("up", &self.up), ("down", &self.down)]
            .into_iter()
            .enumerate()
        {
            if let Some(o) = o {
                let prefix = |mut e: RangeError| {
                    e.key = format!("{name}.{}", e.key);
                    e
                };
                o.apply(&mut dirs[k]).map_err(prefix)?;
                dirs[k].check().map_err(prefix)?;
            }
        }
        let perfect = [ChannelConfig::default(); 2];
        Ok(LinkIndex::ALL.map(|l| {
            if self.links.includes(l) {
                dirs
            } else {
                perfect
            }
        }))
    }
}
