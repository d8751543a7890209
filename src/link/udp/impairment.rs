//! Link impairment on a link: its [`LinkImpairment`] applied to outbound
//! datagrams and inbound messages, the cut, and the datagrams and messages
//! held back until the links' clock (simulated time) reaches them.

use std::sync::atomic::Ordering;

use super::{Inbound, MAX_BATCH, UdpLink};
use crate::link::impair::{LinkImpairment, MAX_DELAYED, Verdict};

impl UdpLink {
    /// Impairs the link (or, with `None` or a perfect impairment, makes it
    /// perfect again; datagrams already held back still go out when due).
    pub fn set_impairment(&mut self, impair: Option<LinkImpairment>) {
        self.impair = impair.filter(|i| !i.is_perfect()).map(Box::new);
    }

    /// The impairment, if any.
    pub fn impairment(&self) -> Option<&LinkImpairment> {
        self.impair.as_deref()
    }

    /// Cuts the link (or restores it): every datagram both ways dropped
    /// until called with `false` ([`LinkImpairment::set_cut`]). A perfect
    /// link gets a perfect impairment to hold the cut.
    pub fn set_cut(&mut self, cut: bool, make: impl FnOnce() -> LinkImpairment) {
        match &mut self.impair {
            Some(i) => {
                i.set_cut(cut);
                if i.is_perfect() {
                    self.impair = None;
                }
            }
            None if cut => {
                let mut i = make();
                i.set_cut(true);
                self.impair = Some(Box::new(i));
            }
            None => {}
        }
    }

    /// True while the link is impaired or still holds delayed traffic.
    pub fn has_impairment_work(&self) -> bool {
        self.impair.is_some() || !self.delayed_out.is_empty() || !self.delayed_in.is_empty()
    }

    /// Sets the link clock (simulated time, s). When it goes back (a
    /// reset), everything held back is released at once.
    pub fn set_time(&mut self, now_s: f64) {
        if now_s < self.now_s {
            for d in &mut self.delayed_out {
                d.0 = now_s;
            }
            for d in &mut self.delayed_in {
                d.0 = now_s;
            }
            if let Some(i) = &mut self.impair {
                i.restart();
            }
        }
        self.now_s = now_s;
    }

    /// Moves the held-back datagrams due by the link clock into the batch,
    /// in order, ahead of the open datagram.
    pub(super) fn release_due(&mut self) {
        while self.delayed_out.front().is_some_and(|d| d.0 <= self.now_s) {
            if let Some((_, bytes)) = self.delayed_out.pop_front() {
                let at = self.open_start();
                self.out.splice(at..at, bytes.iter().copied());
                self.ends.push(at + bytes.len());
                if self.ends.len() >= MAX_BATCH {
                    self.transmit();
                }
            }
        }
    }

    /// Passes an inbound message through the impairment's `up` channel:
    /// `Some` to handle it now, `None` when it was dropped or held back
    /// (counted; held ones come from [`UdpLink::next_due_inbound`]). The
    /// messages of one datagram share the fate of its first.
    pub fn impair_inbound(&mut self, m: Inbound) -> Option<Inbound> {
        let Some(imp) = self.impair.as_deref_mut() else {
            if self.delayed_in.is_empty() {
                return Some(m);
            }
            let at = self.delayed_in.back().map_or(self.now_s, |d| d.0);
            self.delayed_in.push_back((at, m));
            return None;
        };
        if m.datagram_bytes > 0 {
            let blocked = imp.blocked(self.now_s);
            self.in_verdict = imp.up.offer(self.now_s, m.datagram_bytes as usize, blocked);
        }
        let c = &self.counters;
        match self.in_verdict {
            Verdict::Deliver(at) if at <= self.now_s && self.delayed_in.is_empty() => Some(m),
            Verdict::Deliver(at) => {
                if self.delayed_in.len() >= MAX_DELAYED {
                    c.rx_impair_queue_full.fetch_add(1, Ordering::Relaxed);
                } else {
                    c.rx_impair_delayed.fetch_add(1, Ordering::Relaxed);
                    self.delayed_in.push_back((at, m));
                }
                None
            }
            Verdict::Lost | Verdict::Outage => {
                c.rx_impair_dropped.fetch_add(1, Ordering::Relaxed);
                None
            }
            Verdict::QueueFull => {
                c.rx_impair_queue_full.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    /// The next inbound message held back that is due by the link clock.
    pub fn next_due_inbound(&mut self) -> Option<Inbound> {
        if self.delayed_in.front().is_some_and(|d| d.0 <= self.now_s) {
            self.delayed_in.pop_front().map(|d| d.1)
        } else {
            None
        }
    }
}
