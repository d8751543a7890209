//! Link impairment: a pure, seeded model of an imperfect radio link, applied
//! at the edge (outbound datagrams in [`crate::link::udp::UdpLink::flush`],
//! inbound messages before the runner handles them).
//!
//! Each vehicle link (GCS 0, API 1) has two [`Channel`]s, one per
//! direction: `up` (to the vehicle) and `down` (from the vehicle). A
//! channel judges each datagram offered to it, in this order:
//!
//! 1. **Outage**: while a scheduled outage or the cut
//!    ([`LinkImpairment::set_cut`]) holds, every datagram is dropped.
//! 2. **Bandwidth**: with `bandwidth_bytes_per_s` > 0 the datagram waits
//!    for the ones before it to be sent at that rate (its queueing delay is
//!    the bytes ahead of it over the rate, plus its own bytes over the rate).
//!    When the bytes not yet sent would exceed `queue_bytes`, the datagram
//!    is dropped (drop tail).
//! 3. **Loss**: lost with probability `loss` (independent, Bernoulli), or
//!    per a Gilbert–Elliott two-state chain ([`GilbertElliott`]): before
//!    each datagram the chain moves good → bad with `p_good_bad` and bad →
//!    good with `p_bad_good`; the datagram is then lost with `loss_good` or
//!    `loss_bad`. A lost datagram has used its air time.
//! 4. **Latency**: delivered `latency_ms` plus Gaussian jitter of σ =
//!    `jitter_ms` (clipped at zero) after it was sent. Order is kept: a
//!    datagram is never delivered before the one offered before it (as on
//!    a serial radio; MAVLink over UDP may reorder, this model does not).
//!
//! Every datagram draws exactly three numbers from the channel's generator,
//! whatever happens to it, so the same sequence of datagrams meets the
//! same fate for the same seed. The generator is a ChaCha8 seeded from the
//! scenario seed with a stream of its own per vehicle, link and direction
//! ([`channel_stream`]).
//!
//! Time is the simulated clock, in seconds: with `--speed 4` a 200 ms
//! latency lasts 50 ms of wall time, a bandwidth is bytes per simulated
//! second, and while the clock is paused delayed datagrams wait.

use crate::link::ids::LinkIndex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Largest latency, ms.
pub const MAX_LATENCY_MS: f64 = 60_000.0;
/// Largest jitter (σ), ms.
pub const MAX_JITTER_MS: f64 = 10_000.0;
/// Smallest non-zero bandwidth, bytes/s (0 is unlimited).
pub const MIN_BANDWIDTH_BYTES_PER_S: f64 = 10.0;
/// Largest bandwidth, bytes/s.
pub const MAX_BANDWIDTH_BYTES_PER_S: f64 = 1.0e9;
/// Largest bandwidth queue, bytes.
pub const MAX_QUEUE_BYTES: f64 = 1.0e8;
/// The bandwidth queue when none is given, bytes.
pub const DEFAULT_QUEUE_BYTES: f64 = 16_384.0;
/// Datagrams (outbound) or messages (inbound) a link holds for later
/// delivery at most; beyond it they are dropped and counted as queue drops.
pub const MAX_DELAYED: usize = 4_096;

/// A stream tag that keeps the link generators apart from the world's
/// other ChaCha8 streams of the same seed.
const LINK_STREAM: u64 = 1 << 61;

/// The ChaCha8 stream of a vehicle's link (`link` GCS or API) in one
/// direction (`up` to the vehicle).
pub fn channel_stream(vehicle: u32, link: LinkIndex, up: bool) -> u64 {
    LINK_STREAM | (u64::from(vehicle) << 2) | (u64::from(link.byte()) << 1) | u64::from(up)
}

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

fn one() -> f64 {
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

fn within(key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), RangeError> {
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

/// What happens to a datagram offered to a [`Channel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Delivered at this time, s (now or later).
    Deliver(f64),
    /// Lost (loss or burst).
    Lost,
    /// Dropped by an outage or the cut.
    Outage,
    /// Dropped at the tail of a full bandwidth queue.
    QueueFull,
}

/// One direction of one link: its configuration, generator and state.
#[derive(Debug, Clone)]
pub struct Channel {
    cfg: ChannelConfig,
    rng: ChaCha8Rng,
    bad: bool,
    /// When the last datagram accepted is fully sent, s.
    busy_until_s: f64,
    /// When the last datagram accepted is delivered, s (order is kept).
    last_due_s: f64,
}

impl Channel {
    /// A channel with `cfg`, its generator seeded with `seed` on `stream`.
    pub fn new(cfg: ChannelConfig, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self {
            cfg,
            rng,
            bad: false,
            busy_until_s: f64::NEG_INFINITY,
            last_due_s: f64::NEG_INFINITY,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ChannelConfig {
        &self.cfg
    }

    /// Changes the configuration, keeping the generator and the datagrams
    /// in flight.
    pub fn set_config(&mut self, cfg: ChannelConfig) {
        self.cfg = cfg;
    }

    /// Forgets the datagrams in flight (the clock went back).
    pub fn restart(&mut self) {
        self.busy_until_s = f64::NEG_INFINITY;
        self.last_due_s = f64::NEG_INFINITY;
    }

    /// Judges a datagram of `bytes` offered at `now_s`; `blocked` when an
    /// outage or the cut holds.
    pub fn offer(&mut self, now_s: f64, bytes: usize, blocked: bool) -> Verdict {
        let u_state: f64 = self.rng.random();
        let u_loss: f64 = self.rng.random();
        let z: f64 = StandardNormal.sample(&mut self.rng);
        let c = &self.cfg;
        if blocked {
            return Verdict::Outage;
        }
        let sent_s = if c.bandwidth_bytes_per_s > 0.0 {
            let rate = c.bandwidth_bytes_per_s;
            let backlog = (self.busy_until_s - now_s).max(0.0) * rate;
            // (A millibyte of slack for the rounding of the backlog.)
            if backlog + bytes as f64 > c.queue_bytes.max(0.0) + 1e-3 && backlog > 0.0 {
                return Verdict::QueueFull;
            }
            let done = self.busy_until_s.max(now_s) + bytes as f64 / rate;
            self.busy_until_s = done;
            done
        } else {
            now_s
        };
        let p_loss = match &c.burst {
            Some(ge) => {
                self.bad = if self.bad {
                    u_state >= ge.p_bad_good
                } else {
                    u_state < ge.p_good_bad
                };
                if self.bad { ge.loss_bad } else { ge.loss_good }
            }
            None => c.loss,
        };
        if u_loss < p_loss {
            return Verdict::Lost;
        }
        let delay_s = ((c.latency_ms + c.jitter_ms * z) * 1e-3).max(0.0);
        let due = (sent_s + delay_s).max(self.last_due_s);
        self.last_due_s = due;
        Verdict::Deliver(due)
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
    fn apply(&self, c: &mut ChannelConfig) -> Result<(), RangeError> {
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

/// A scheduled outage of one vehicle link: every datagram both ways is
/// dropped from `start_s` for `duration_s` (simulated time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outage {
    /// Start, simulated s.
    pub start_s: f64,
    /// Length, s.
    pub duration_s: f64,
}

impl Outage {
    fn holds(&self, t_s: f64) -> bool {
        t_s >= self.start_s && t_s < self.start_s + self.duration_s
    }
}

/// The impairment of one vehicle link, both directions.
#[derive(Debug, Clone)]
pub struct LinkImpairment {
    /// To the vehicle.
    pub up: Channel,
    /// From the vehicle.
    pub down: Channel,
    /// Scheduled outages.
    pub outages: Vec<Outage>,
    cut: bool,
}

impl LinkImpairment {
    /// Link `link` of vehicle `vehicle` (its stable index)
    /// with `channels` (`[up, down]`) in a scenario seeded with `seed`.
    pub fn new(
        channels: [ChannelConfig; 2],
        outages: Vec<Outage>,
        seed: u64,
        vehicle: u32,
        link: LinkIndex,
    ) -> Self {
        Self {
            up: Channel::new(channels[0], seed, channel_stream(vehicle, link, true)),
            down: Channel::new(channels[1], seed, channel_stream(vehicle, link, false)),
            outages,
            cut: false,
        }
    }

    /// Cuts the link (every datagram both ways dropped, as in an outage)
    /// until called with `false`. For MAV_CMD_INJECT_FAILURE with
    /// FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL: the data-link failsafe fires
    /// after its timeout.
    pub fn set_cut(&mut self, cut: bool) {
        self.cut = cut;
    }

    /// True while cut.
    pub fn cut(&self) -> bool {
        self.cut
    }

    /// True while cut or in an outage at `t_s`.
    pub fn blocked(&self, t_s: f64) -> bool {
        self.cut || self.outages.iter().any(|o| o.holds(t_s))
    }

    /// True when it changes nothing (perfect both ways, no outage, not
    /// cut).
    pub fn is_perfect(&self) -> bool {
        !self.cut
            && self.outages.is_empty()
            && self.up.config().is_perfect()
            && self.down.config().is_perfect()
    }

    /// Forgets the datagrams in flight (the clock went back).
    pub fn restart(&mut self) {
        self.up.restart();
        self.down.restart();
    }
}

/// An outage of the scenario: when, which vehicles, which links.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledOutage {
    /// When and how long.
    pub outage: Outage,
    /// 0-based indices of the scenario's vehicles (`None`: every vehicle,
    /// spawned ones too).
    pub vehicles: Option<Vec<usize>>,
    /// Which links.
    pub links: LinkChoice,
}

/// The impairment of a whole scenario: what every vehicle link starts
/// with.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImpairmentPlan {
    /// The scenario-wide `[link_impairment]` (vehicles spawned while
    /// running get it).
    pub default: VehicleChannels,
    /// Per scenario vehicle: the scenario-wide one or its `[[fleet]]`'s.
    pub vehicles: Vec<VehicleChannels>,
    /// Scheduled outages.
    pub outages: Vec<ScheduledOutage>,
}

impl ImpairmentPlan {
    /// The channels of scenario vehicle `index` (`None`: spawned).
    pub fn channels(&self, index: Option<usize>) -> VehicleChannels {
        index
            .and_then(|i| self.vehicles.get(i))
            .copied()
            .unwrap_or(self.default)
    }

    /// The outages of link `link` of scenario vehicle `index` (`None`:
    /// spawned, which gets the outages that name no vehicles).
    pub fn outages_of(&self, index: Option<usize>, link: LinkIndex) -> Vec<Outage> {
        self.outages
            .iter()
            .filter(|o| o.links.includes(link))
            .filter(|o| match (&o.vehicles, index) {
                (None, _) => true,
                (Some(v), Some(i)) => v.contains(&i),
                (Some(_), None) => false,
            })
            .map(|o| o.outage)
            .collect()
    }

    /// The impairment of link `link` of the vehicle with stable ID `id`
    /// (scenario index `index`, `None` when spawned) in a world seeded
    /// with `seed`.
    pub fn link(
        &self,
        index: Option<usize>,
        id: u32,
        link: LinkIndex,
        seed: u64,
    ) -> LinkImpairment {
        LinkImpairment::new(
            self.channels(index)[link.get()],
            self.outages_of(index, link),
            seed,
            id,
            link,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ch(cfg: ChannelConfig) -> Channel {
        Channel::new(cfg, 42, channel_stream(0, LinkIndex::API, true))
    }

    const N: usize = 200_000;

    #[test]
    fn independent_loss_rate_is_within_tolerance() {
        let mut c = ch(ChannelConfig {
            loss: 0.2,
            ..Default::default()
        });
        let lost = (0..N)
            .filter(|k| c.offer(*k as f64 * 0.01, 100, false) == Verdict::Lost)
            .count();
        let rate = lost as f64 / N as f64;
        // σ of the estimate: sqrt(0.2 · 0.8 / N) ≈ 0.0009.
        assert!((rate - 0.2).abs() < 0.005, "loss rate {rate}");
    }

    /// Lengths of the runs of consecutive losses.
    fn bursts(c: &mut Channel, n: usize) -> (usize, Vec<usize>) {
        let (mut lost, mut runs, mut run) = (0, Vec::new(), 0);
        for k in 0..n {
            if c.offer(k as f64 * 0.01, 100, false) == Verdict::Lost {
                lost += 1;
                run += 1;
            } else if run > 0 {
                runs.push(run);
                run = 0;
            }
        }
        (lost, runs)
    }

    #[test]
    fn gilbert_elliott_bursts_last_one_over_p_bad_good() {
        let ge = GilbertElliott {
            p_good_bad: 0.02,
            p_bad_good: 0.25,
            loss_good: 0.0,
            loss_bad: 1.0,
        };
        let mut c = ch(ChannelConfig {
            burst: Some(ge),
            ..Default::default()
        });
        let (lost, runs) = bursts(&mut c, N);
        let mean = runs.iter().sum::<usize>() as f64 / runs.len() as f64;
        assert!((mean - 4.0).abs() < 0.4, "mean burst {mean} (expected 4)");
        let rate = lost as f64 / N as f64;
        let expected = 0.02 / 0.27;
        assert!((rate - expected).abs() < 0.1 * expected, "loss {rate}");
        println!(
            "GE p_gb 0.02 p_bg 0.25: mean burst {mean:.3} (1/p_bg = 4), loss {rate:.4} (expected {expected:.4})"
        );
    }

    #[test]
    fn the_lte_preset_loses_half_a_percent_in_bursts_of_five() {
        let mut c = ch(Preset::Lte.channel());
        let (lost, runs) = bursts(&mut c, 1_000_000);
        let mean = runs.iter().sum::<usize>() as f64 / runs.len() as f64;
        let rate = lost as f64 / 1e6;
        assert!((mean - 5.0).abs() < 0.5, "mean burst {mean}");
        assert!((rate - 0.005).abs() < 0.001, "loss {rate}");
        println!("LTE preset: mean burst {mean:.3}, loss {rate:.5}");
    }

    #[test]
    fn latency_has_the_configured_mean_and_jitter() {
        let mut c = ch(ChannelConfig {
            latency_ms: 200.0,
            jitter_ms: 20.0,
            ..Default::default()
        });
        // One datagram a second: order keeping never holds one back.
        let d: Vec<f64> = (0..20_000)
            .map(|k| {
                let t = k as f64;
                match c.offer(t, 100, false) {
                    Verdict::Deliver(at) => (at - t) * 1e3,
                    v => panic!("{v:?}"),
                }
            })
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
        assert!((mean - 200.0).abs() < 1.0, "mean {mean} ms");
        assert!((sd - 20.0).abs() < 1.0, "σ {sd} ms");
        assert!(d.iter().all(|x| *x >= 0.0));
    }

    #[test]
    fn order_is_kept_under_jitter() {
        let mut c = ch(ChannelConfig {
            latency_ms: 50.0,
            jitter_ms: 40.0,
            ..Default::default()
        });
        let mut last = f64::NEG_INFINITY;
        for k in 0..10_000 {
            if let Verdict::Deliver(at) = c.offer(k as f64 * 0.001, 50, false) {
                assert!(at >= last);
                last = at;
            }
        }
    }

    #[test]
    fn bandwidth_delays_are_bytes_over_rate_and_the_queue_drops_its_tail() {
        let mut c = ch(ChannelConfig {
            bandwidth_bytes_per_s: 1000.0,
            queue_bytes: 1000.0,
            ..Default::default()
        });
        // Ten 100-byte datagrams at once: the k-th is sent after
        // (k + 1) · 100 bytes / 1000 bytes/s.
        for k in 0..10 {
            let Verdict::Deliver(at) = c.offer(0.0, 100, false) else {
                panic!("datagram {k} dropped");
            };
            assert!((at - 0.1 * (k + 1) as f64).abs() < 1e-9, "{k}: {at}");
        }
        // 1000 bytes not yet sent: the next one overflows the queue.
        assert_eq!(c.offer(0.0, 100, false), Verdict::QueueFull);
        // Half a second later 500 bytes are left: room for five more.
        for k in 0..5 {
            let Verdict::Deliver(at) = c.offer(0.5, 100, false) else {
                panic!("{k}");
            };
            assert!((at - (1.1 + 0.1 * k as f64)).abs() < 1e-9, "{k}: {at}");
        }
        assert_eq!(c.offer(0.5, 100, false), Verdict::QueueFull);
        // An idle link sends at once (plus the datagram's own time).
        assert_eq!(c.offer(10.0, 250, false), Verdict::Deliver(10.25));
    }

    #[test]
    fn an_outage_drops_everything_and_the_cut_too() {
        let mut l = LinkImpairment::new(
            [ChannelConfig::default(); 2],
            vec![Outage {
                start_s: 10.0,
                duration_s: 5.0,
            }],
            7,
            3,
            LinkIndex::GCS,
        );
        for k in 0..2000 {
            let t = k as f64 * 0.01;
            let v = l.down.offer(t, 80, l.blocked(t));
            if (10.0..15.0).contains(&t) {
                assert_eq!(v, Verdict::Outage, "{t}");
            } else {
                assert_eq!(v, Verdict::Deliver(t), "{t}");
            }
        }
        l.set_cut(true);
        assert!(l.blocked(100.0));
        assert_eq!(l.up.offer(100.0, 80, l.blocked(100.0)), Verdict::Outage);
        l.set_cut(false);
        assert_eq!(
            l.up.offer(100.0, 80, l.blocked(100.0)),
            Verdict::Deliver(100.0)
        );
    }

    #[test]
    fn the_same_seed_drops_the_same_datagrams_and_streams_differ() {
        let cfg = ChannelConfig {
            loss: 0.3,
            latency_ms: 20.0,
            jitter_ms: 5.0,
            ..Default::default()
        };
        let run = |seed, stream| {
            let mut c = Channel::new(cfg, seed, stream);
            (0..5000)
                .map(|k| c.offer(k as f64 * 0.02, 60, false))
                .collect::<Vec<_>>()
        };
        let a = run(5, channel_stream(2, LinkIndex::GCS, false));
        assert_eq!(a, run(5, channel_stream(2, LinkIndex::GCS, false)));
        assert_ne!(a, run(6, channel_stream(2, LinkIndex::GCS, false)));
        assert_ne!(a, run(5, channel_stream(2, LinkIndex::GCS, true)));
        assert_ne!(a, run(5, channel_stream(2, LinkIndex::API, false)));
        assert_ne!(a, run(5, channel_stream(3, LinkIndex::GCS, false)));
    }

    #[test]
    fn specs_resolve_presets_overrides_and_directions_and_check_ranges() {
        let s: ImpairmentSpec = toml::from_str(
            "preset = \"sik\"\nlinks = \"api\"\nloss = 0.2\nup = { latency_ms = 300 }\n",
        )
        .unwrap();
        let c = s.resolve().unwrap();
        assert!(c[0][0].is_perfect() && c[0][1].is_perfect(), "GCS perfect");
        assert_eq!(c[1][0].loss, 0.2);
        assert_eq!(c[1][0].latency_ms, 300.0);
        assert_eq!(c[1][1].latency_ms, 50.0);
        assert_eq!(c[1][1].bandwidth_bytes_per_s, 5760.0);
        for (text, key) in [
            ("loss = 1.5", "loss"),
            ("latency_ms = -1", "latency_ms"),
            ("jitter_ms = 1e9", "jitter_ms"),
            ("bandwidth_bytes_per_s = 5", "bandwidth_bytes_per_s"),
            ("queue_bytes = -3", "queue_bytes"),
            ("down = { loss = 2 }", "down.loss"),
            (
                "burst = { p_good_bad = 0.1, p_bad_good = 7 }",
                "burst.p_bad_good",
            ),
            (
                "loss = 0.1\nburst = { p_good_bad = 0.1, p_bad_good = 0.5 }",
                "burst",
            ),
        ] {
            let s: ImpairmentSpec = toml::from_str(text).unwrap();
            let e = s.resolve().expect_err(text);
            assert_eq!(e.key, key, "{text}: {e}");
        }
        let s: ImpairmentSpec = toml::from_str("loss = nan").unwrap();
        assert_eq!(s.resolve().unwrap_err().key, "loss");
    }
}
