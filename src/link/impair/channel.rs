//! One direction of one link ([`Channel`]): its configuration, its seeded
//! generator and its queue, judging each datagram offered to it
//! ([`Verdict`]) in the order the module docs of [`crate::link::impair`]
//! give.

use super::ChannelConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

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
