//! A link's counters: what it sent, received and dropped, shared with its
//! receive task, and their snapshot for the control API.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::link::signing::SigningMode;

/// Counters shared between a link's receive task and its owner.
#[derive(Debug, Default)]
pub struct LinkCounters {
    /// Datagrams received (dropped ones included).
    pub rx_datagrams: AtomicU64,
    /// Messages decoded and passed on.
    pub rx_messages: AtomicU64,
    /// Datagrams that held no valid frame, plus frames that did not decode.
    pub rx_malformed: AtomicU64,
    /// Unsigned (or MAVLink 1) frames dropped because signing is required.
    pub rx_unsigned: AtomicU64,
    /// Signed frames dropped: wrong key, replayed or stale timestamp.
    pub rx_bad_signature: AtomicU64,
    /// Datagrams dropped undecoded because the link was over its inbound
    /// budget ([`INBOUND_RATE_FPS`](super::INBOUND_RATE_FPS), [`INBOUND_BURST`](super::INBOUND_BURST)).
    pub rx_over_budget: AtomicU64,
    /// Decoded messages dropped because the runner's inbound queue was
    /// full.
    pub rx_dropped: AtomicU64,
    /// Messages dropped because the vehicle's link is cut (an injected
    /// MAVLink signal failure).
    pub rx_cut: AtomicU64,
    /// SETUP_SIGNING messages that changed the key.
    pub rx_signing_setups: AtomicU64,
    /// SETUP_SIGNING messages refused (see
    /// [`crate::link::signing::VehicleSigning::setup`]).
    pub rx_signing_refused: AtomicU64,
    /// Receive errors (an ICMP port-unreachable from an earlier send, and
    /// the like); the link keeps listening.
    pub rx_errors: AtomicU64,
    /// Datagrams sent (each may hold several frames).
    pub tx_datagrams: AtomicU64,
    /// Frames queued for sending (added at each flush, not frame by
    /// frame: the send path touches no shared counter per frame).
    pub tx_frames: AtomicU64,
    /// Send errors (nobody listening, buffer full…).
    pub tx_errors: AtomicU64,
    /// Outbound datagrams dropped by the link impairment (loss, outage,
    /// cut; [`crate::link::impair`]).
    pub tx_impair_dropped: AtomicU64,
    /// Outbound datagrams dropped on a full impairment queue (bandwidth
    /// queue or [`crate::link::impair::MAX_DELAYED`]).
    pub tx_impair_queue_full: AtomicU64,
    /// Outbound datagrams held back for later delivery (latency or
    /// bandwidth).
    pub tx_impair_delayed: AtomicU64,
    /// Inbound messages dropped by the link impairment (loss, outage, cut).
    pub rx_impair_dropped: AtomicU64,
    /// Inbound messages dropped on a full impairment queue.
    pub rx_impair_queue_full: AtomicU64,
    /// Inbound messages held back for later delivery.
    pub rx_impair_delayed: AtomicU64,
}

/// The counters and state of one link at one moment (for `GET /vehicles`).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct LinkSnapshot {
    /// Datagrams received (dropped ones included).
    pub rx_datagrams: u64,
    /// Messages decoded and passed on.
    pub rx_messages: u64,
    /// Malformed datagrams and frames.
    pub rx_malformed: u64,
    /// Unsigned frames dropped (signing required).
    pub rx_unsigned: u64,
    /// Frames with a bad signature dropped.
    pub rx_bad_signature: u64,
    /// Datagrams dropped over the inbound budget.
    pub rx_over_budget: u64,
    /// Messages dropped on a full inbound queue.
    pub rx_dropped: u64,
    /// Messages dropped while the link was cut by a fault.
    pub rx_cut: u64,
    /// SETUP_SIGNING messages applied.
    pub rx_signing_setups: u64,
    /// SETUP_SIGNING messages refused.
    pub rx_signing_refused: u64,
    /// Receive errors.
    pub rx_errors: u64,
    /// Datagrams sent.
    pub tx_datagrams: u64,
    /// Frames sent.
    pub tx_frames: u64,
    /// Send errors.
    pub tx_errors: u64,
    /// Outbound datagrams dropped by the impairment (loss, outage, cut).
    pub tx_impair_dropped: u64,
    /// Outbound datagrams dropped on a full impairment queue.
    pub tx_impair_queue_full: u64,
    /// Outbound datagrams delayed so far.
    pub tx_impair_delayed: u64,
    /// Outbound datagrams waiting now for their delivery time.
    pub tx_impair_waiting: usize,
    /// Inbound messages dropped by the impairment (loss, outage, cut).
    pub rx_impair_dropped: u64,
    /// Inbound messages dropped on a full impairment queue.
    pub rx_impair_queue_full: u64,
    /// Inbound messages delayed so far.
    pub rx_impair_delayed: u64,
    /// Inbound messages waiting now for their delivery time.
    pub rx_impair_waiting: usize,
    /// True while the link is impaired (anything but perfect).
    pub impaired: bool,
    /// Peers answered now besides the remote (at most [`MAX_PEERS`](super::MAX_PEERS)).
    pub peers: usize,
    /// `off`, `optional` or `required`.
    pub signing: Option<SigningMode>,
}

impl LinkCounters {
    /// The counters now (`peers` and `signing` left for the link to fill).
    pub fn snapshot(&self) -> LinkSnapshot {
        let l = |c: &AtomicU64| c.load(Ordering::Relaxed);
        LinkSnapshot {
            rx_datagrams: l(&self.rx_datagrams),
            rx_messages: l(&self.rx_messages),
            rx_malformed: l(&self.rx_malformed),
            rx_unsigned: l(&self.rx_unsigned),
            rx_bad_signature: l(&self.rx_bad_signature),
            rx_over_budget: l(&self.rx_over_budget),
            rx_dropped: l(&self.rx_dropped),
            rx_cut: l(&self.rx_cut),
            rx_signing_setups: l(&self.rx_signing_setups),
            rx_signing_refused: l(&self.rx_signing_refused),
            rx_errors: l(&self.rx_errors),
            tx_datagrams: l(&self.tx_datagrams),
            tx_frames: l(&self.tx_frames),
            tx_errors: l(&self.tx_errors),
            tx_impair_dropped: l(&self.tx_impair_dropped),
            tx_impair_queue_full: l(&self.tx_impair_queue_full),
            tx_impair_delayed: l(&self.tx_impair_delayed),
            tx_impair_waiting: 0,
            rx_impair_dropped: l(&self.rx_impair_dropped),
            rx_impair_queue_full: l(&self.rx_impair_queue_full),
            rx_impair_delayed: l(&self.rx_impair_delayed),
            rx_impair_waiting: 0,
            impaired: false,
            peers: 0,
            signing: None,
        }
    }
}
