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
//!
//! Split by layer: `config` (a channel's configuration, its presets and
//! how a scenario or `PUT /vehicles/{id}/link` writes it), `channel` (one
//! direction's model) and, here, a vehicle link's impairment and a
//! scenario's plan.

mod channel;
mod config;
#[cfg(test)]
mod tests;

pub use channel::{Channel, Verdict};
pub use config::{
    ChannelConfig, ChannelOverride, GilbertElliott, ImpairmentSpec, LinkChoice, Preset, RangeError,
    VehicleChannels,
};

use crate::link::ids::LinkIndex;
use serde::Serialize;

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
