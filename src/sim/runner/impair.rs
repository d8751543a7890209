//! Link impairment in the runner: each link's impairment set from the
//! scenario's plan, changed through the control endpoint, and the cut.
//! The links apply it themselves ([`UdpLink::flush`],
//! [`UdpLink::impair_inbound`]); the runner keeps their clock (simulated
//! time) and releases what they hold back when it is due.

use super::Runner;
use crate::link::ids::LinkIndex;
use crate::link::impair::{ImpairmentPlan, ImpairmentSpec, LinkImpairment};
use crate::link::udp::UdpLink;
use crate::sim::control::{ControlError, LinkImpairmentState, LinkRequest, VehicleRef};

/// Sets the scenario's impairment on `links` of the vehicle with stable ID
/// `id` (scenario index `index`, `None` when spawned).
pub(super) fn apply_plan(
    plan: &ImpairmentPlan,
    seed: u64,
    index: Option<usize>,
    id: u32,
    links: &mut [UdpLink; 2],
) {
    for (l, link) in LinkIndex::ALL.into_iter().zip(links.iter_mut()) {
        link.set_impairment(Some(plan.link(index, id, l, seed)));
    }
}

impl Runner {
    /// Cuts vehicle `id`'s links (both, both ways: a total outage from
    /// now) or restores them, for MAV_CMD_INJECT_FAILURE with
    /// FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL (FAILURE_TYPE_OFF cuts,
    /// FAILURE_TYPE_OK restores); the data-link failsafe then fires after
    /// its timeout. `id` is the vehicle's stable ID ([`crate::link::udp::Inbound::vehicle`]).
    /// Returns false for an unknown vehicle.
    pub fn set_link_cut(&mut self, id: u32, cut: bool) -> bool {
        let Some(&i) = self.index_of.get(&id) else {
            return false;
        };
        self.cut_slot(i, cut);
        true
    }

    pub(super) fn cut_slot(&mut self, i: usize, cut: bool) {
        let (seed, id) = (self.scenario.seed, self.slots[i].id);
        for (l, link) in LinkIndex::ALL
            .into_iter()
            .zip(self.slots[i].links.iter_mut())
        {
            link.set_cut(cut, || {
                LinkImpairment::new(Default::default(), Vec::new(), seed, id, l)
            });
        }
    }

    /// The links' clock: simulated time.
    pub(super) fn set_link_time(&mut self, t_s: f64) {
        for l in self.slots.iter_mut().flat_map(|s| s.links.iter_mut()) {
            l.set_time(t_s);
        }
    }

    pub(super) fn link_state(&self, i: usize) -> LinkImpairmentState {
        let links = &self.slots[i].links;
        let ch = |l: &UdpLink| {
            l.impairment().map_or([Default::default(); 2], |imp| {
                [*imp.up.config(), *imp.down.config()]
            })
        };
        LinkImpairmentState {
            sysid: self.slots[i].endpoint.sysid,
            gcs: ch(&links[0]).into(),
            api: ch(&links[1]).into(),
            cut: links
                .iter()
                .any(|l| l.impairment().is_some_and(LinkImpairment::cut)),
            outages: [0, 1]
                .map(|l| {
                    links[l]
                        .impairment()
                        .map_or(Vec::new(), |i| i.outages.clone())
                })
                .into(),
        }
    }

    pub(super) fn get_link(&self, r: VehicleRef) -> Result<LinkImpairmentState, ControlError> {
        Ok(self.link_state(self.find(r)?))
    }

    /// Replaces a vehicle's impairment with `req` (preset and values;
    /// the scheduled outages stay, the generators and datagrams in flight
    /// too; a request without values keeps them), and sets or clears the
    /// cut.
    pub(super) fn put_link(
        &mut self,
        r: VehicleRef,
        req: LinkRequest,
    ) -> Result<LinkImpairmentState, ControlError> {
        let i = self.find(r)?;
        let channels = req.spec.as_ref().map(resolve).transpose()?;
        let (seed, id) = (self.scenario.seed, self.slots[i].id);
        for (l, link) in LinkIndex::ALL
            .into_iter()
            .zip(self.slots[i].links.iter_mut())
        {
            let mut imp = match link.impairment() {
                Some(imp) => imp.clone(),
                None => LinkImpairment::new(Default::default(), Vec::new(), seed, id, l),
            };
            if let Some(c) = &channels {
                imp.up.set_config(c[l.get()][0]);
                imp.down.set_config(c[l.get()][1]);
            }
            if let Some(cut) = req.cut {
                imp.set_cut(cut);
            }
            link.set_impairment(Some(imp));
        }
        Ok(self.link_state(i))
    }
}

fn resolve(spec: &ImpairmentSpec) -> Result<crate::link::impair::VehicleChannels, ControlError> {
    spec.resolve()
        .map_err(|e| ControlError::BadRequest(e.to_string()))
}
