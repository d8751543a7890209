//! The MAVLink parameter protocol of one vehicle: the airframe parameters of
//! the agent plus the autopilot parameters clients themselves read, per
//! flavor. Integers travel bytewise in the float under PX4 and C-cast under
//! ArduPilot; the PARAM_VALUE echo carries the stored name, type and value.
//!
//! Serving is O(1) per value: the airframe values are cached here (and
//! refreshed in one pass after a successful set), names are found by a
//! binary search of a name index, and the names, types and ranges are one
//! table shared by every vehicle of the same airframe and flavor (a
//! vehicle keeps only its values). A PARAM_REQUEST_LIST is not answered in one burst: as PX4
//! does, the list is streamed, [`LIST_RATE_HZ`] values per second of
//! simulated time per reply link, from [`ParamServer::tick`] (called every
//! physics tick). A request while a list is still streaming on that link
//! does not queue another list: the cursor carries on and sends one full
//! round from where it is. A paused simulation streams nothing.
//!
//! A PARAM_SET with a value out of the parameter's range (see
//! `docs/parameters.md`), one that would break the model, or one that is
//! not finite is refused: the PARAM_VALUE echo carries the value still in
//! force, and the requester also gets PARAM_ERROR
//! `MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE` (both flavors).

use std::sync::{Arc, Mutex, PoisonError, Weak};

use mavlink::MavHeader;

use crate::link::dialect::*;
use crate::link::endpoint::LinkSel;
use crate::link::flavor::Flavor;
use crate::link::ids::SystemId;
use crate::link::ids::reply_target;
use crate::math::Real;
use crate::vehicle::Agent;

mod slots;
mod table;

pub use table::local_range;
use table::*;

/// One parameter's name, wire type and range.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    name: String,
    kind: MavParamType,
    /// Valid range of a local parameter, in its wire units (airframe
    /// parameters are checked by the params validation).
    range: Option<(Real, Real)>,
}

/// The part of a parameter table that does not change: every vehicle whose
/// entries are the same (one airframe under one flavor) shares one, so a
/// fleet of thousands holds a few tables instead of a few kilobytes each.
#[derive(Debug, PartialEq)]
struct Table {
    entries: Vec<Entry>,
    /// Entry indices sorted by name (a binary search finds one).
    index: Vec<u16>,
}

/// The tables in use ([`Table::shared`]).
static TABLES: Mutex<Vec<Weak<Table>>> = Mutex::new(Vec::new());

impl Table {
    /// The table of `entries`, indexed by name.
    fn new(mut entries: Vec<Entry>) -> Self {
        entries.shrink_to_fit();
        let mut index: Vec<u16> = (0..entries.len() as u16).collect();
        index.sort_by(|&a, &b| {
            entries[usize::from(a)]
                .name
                .cmp(&entries[usize::from(b)].name)
        });
        Self { entries, index }
    }

    /// The table in use that equals this one, or this one, now in use.
    fn shared(self) -> Arc<Self> {
        let mut tables = TABLES.lock().unwrap_or_else(PoisonError::into_inner);
        tables.retain(|t| t.strong_count() > 0);
        if let Some(t) = tables
            .iter()
            .filter_map(Weak::upgrade)
            .find(|t| **t == self)
        {
            return t;
        }
        let t = Arc::new(self);
        tables.push(Arc::downgrade(&t));
        t
    }
}

/// PARAM_VALUE messages per second of simulated time that a streamed
/// parameter list sends on one link (PX4 spreads its list over a few
/// seconds too).
pub const LIST_RATE_HZ: Real = 400.0;

/// At most this many PARAM_VALUE of one list per tick (a long tick, at a
/// low physics rate, does not burst).
pub const LIST_BURST: usize = 8;

/// A parameter list being streamed to one link.
#[derive(Debug, Clone, Copy)]
struct ListCursor {
    link: LinkSel,
    /// The index sent next.
    next: usize,
    /// Values still to send in this round.
    remaining: usize,
    /// Values that may go out now (fractional credit of the rate).
    credit: Real,
}

/// The parameter table and protocol of one vehicle.
#[derive(Debug, Clone)]
pub struct ParamServer {
    flavor: Flavor,
    /// This vehicle's system ID.
    sysid: SystemId,
    /// The first system ID of the fleet (FOLL_SYSID maps to agent indices
    /// from it).
    pub first_sysid: SystemId,
    /// The names, types and ranges (shared).
    table: Arc<Table>,
    /// The airframe values (entries `0..airframe.len()`, whose slot is
    /// [`Slot::Airframe`]), cached.
    airframe: Vec<Real>,
    /// The slots of the other entries (`airframe.len()..`), this vehicle's.
    local: Box<[Slot]>,
    /// Lists being streamed, one per reply link.
    lists: Vec<ListCursor>,
    /// Simulated time of the last [`ParamServer::tick`].
    last_tick_s: Option<Real>,
}

impl ParamServer {
    /// The table of `agent` under `flavor`, with indices stable for the run:
    /// the airframe's parameters, then the flavor's autopilot parameters
    /// (the tables above), then a copter's aliases and descent profile.
    pub fn new(agent: &Agent, flavor: Flavor, sysid: SystemId) -> Self {
        let airframe_params = agent.airframe_params();
        let airframe: Vec<Real> = airframe_params.iter().map(|(_, _, v)| *v).collect();
        let mut entries: Vec<Entry> = airframe_params
            .into_iter()
            .map(|(name, int, _)| Entry {
                name,
                kind: if int { int_type(flavor, INT32) } else { REAL },
                range: None,
            })
            .collect();
        let mut local = Vec::new();
        let mut add = |entries: &mut Vec<Entry>, &(name, kind, slot): &LocalSpec| {
            entries.push(Entry {
                name: name.to_string(),
                kind,
                range: local_range(name),
            });
            local.push(seeded(slot, agent, flavor, sysid));
        };
        let (common, descent) = match flavor {
            Flavor::Px4 => (PX4_LOCAL, PX4_COPTER_DESCENT),
            Flavor::Ardupilot => (ARDUPILOT_LOCAL, ARDUPILOT_COPTER_DESCENT),
        };
        for spec in common {
            add(&mut entries, spec);
        }
        if agent.kind().flies_as_copter() {
            if flavor == Flavor::Ardupilot {
                // ArduCopter's names for the position controller's gains and
                // limits (the flavour's defaults: scenario::ARDUPILOT_MULTIROTOR_TUNING).
                for (name, of, k) in ARDUPILOT_MC_ALIASES {
                    if let Some(i) = entries.iter().position(|e| e.name == *of) {
                        add(
                            &mut entries,
                            &(*name, REAL, Slot::AirframeAlias(i as u16, *k)),
                        );
                    }
                }
            }
            for spec in descent {
                add(&mut entries, spec);
            }
        }
        Self {
            flavor,
            sysid,
            first_sysid: SystemId::MIN,
            table: Table::new(entries).shared(),
            airframe,
            local: local.into_boxed_slice(),
            lists: Vec::new(),
            last_tick_s: None,
        }
    }

    /// Where entry `i`'s value lives.
    fn slot(&self, i: usize) -> Slot {
        match i.checked_sub(self.airframe.len()) {
            None => Slot::Airframe,
            Some(k) => self.local[k],
        }
    }

    /// Number of parameters.
    pub fn count(&self) -> usize {
        self.table.entries.len()
    }

    /// The valid range `(min, max)` of parameter `name` in its wire units,
    /// when it is a local (autopilot) parameter; airframe parameters have
    /// theirs in [`crate::params::ranges`].
    pub fn local_range(&self, name: &str) -> Option<(Real, Real)> {
        self.find_name(name)
            .and_then(|i| self.table.entries[i].range)
    }

    /// True while a parameter list is still streaming on some link.
    pub fn listing(&self) -> bool {
        !self.lists.is_empty()
    }

    /// The float that carries `v` of `kind` on the wire under this flavor.
    pub fn encode(&self, kind: MavParamType, v: Real) -> f32 {
        if kind == MavParamType::MAV_PARAM_TYPE_REAL32 {
            return v as f32;
        }
        match self.flavor {
            Flavor::Px4 => f32::from_bits(v.round() as i32 as u32),
            Flavor::Ardupilot => v.round() as f32,
        }
    }

    /// The value a wire float of `kind` carries under this flavor.
    pub fn decode(&self, kind: MavParamType, wire: f32) -> Real {
        if kind == MavParamType::MAV_PARAM_TYPE_REAL32 {
            return f64::from(wire);
        }
        match self.flavor {
            Flavor::Px4 => f64::from(wire.to_bits() as i32),
            Flavor::Ardupilot => f64::from(wire),
        }
    }

    fn param_value(&self, agent: &Agent, i: usize) -> MavMessage {
        let e = &self.table.entries[i];
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: self.encode(e.kind, self.value(agent, i)),
            param_count: self.table.entries.len() as u16,
            param_index: i as u16,
            param_id: e.name.as_str().into(),
            param_type: e.kind,
        })
    }

    fn find(&self, id: &mavlink::types::CharArray<16>) -> Option<usize> {
        self.find_name(id.to_str().ok()?)
    }

    /// The entry named `name`.
    fn find_name(&self, name: &str) -> Option<usize> {
        self.table
            .index
            .binary_search_by(|&i| self.table.entries[usize::from(i)].name.as_str().cmp(name))
            .ok()
            .map(|k| usize::from(self.table.index[k]))
    }

    fn error(
        id: &mavlink::types::CharArray<16>,
        index: i16,
        to: &MavHeader,
        error: MavParamError,
    ) -> MavMessage {
        MavMessage::PARAM_ERROR(PARAM_ERROR_DATA {
            param_index: index,
            target_system: reply_target(to).0,
            target_component: reply_target(to).1,
            param_id: *id,
            error,
        })
    }

    /// Starts (or, when one is streaming there, renews for one full round
    /// from where it is) the parameter list to `link`.
    fn request_list(&mut self, link: LinkSel) {
        let count = self.table.entries.len();
        match self.lists.iter_mut().find(|l| l.link == link) {
            Some(l) => l.remaining = count,
            None => self.lists.push(ListCursor {
                link,
                next: 0,
                remaining: count,
                credit: 1.0,
            }),
        }
    }

    /// Streams the pending parameter lists: at most [`LIST_RATE_HZ`] values
    /// per second of simulated time and [`LIST_BURST`] per call, per link.
    /// Call once per physics tick.
    pub fn tick(&mut self, agent: &Agent, out: &mut Vec<(LinkSel, MavMessage)>) {
        let now = agent.time_s();
        let dt = self.last_tick_s.map_or(0.0, |t| (now - t).max(0.0));
        self.last_tick_s = Some(now);
        if self.lists.is_empty() {
            return;
        }
        let count = self.table.entries.len();
        let mut lists = std::mem::take(&mut self.lists);
        for l in &mut lists {
            l.credit = (l.credit + dt * LIST_RATE_HZ).min(LIST_BURST as Real);
            while l.credit >= 1.0 && l.remaining > 0 && count > 0 {
                let i = l.next % count;
                out.push((l.link, self.param_value(agent, i)));
                l.next = (i + 1) % count;
                l.remaining -= 1;
                l.credit -= 1.0;
            }
        }
        lists.retain(|l| l.remaining > 0);
        self.lists = lists;
    }

    /// Handles a parameter message; returns false when `msg` is not one.
    pub fn handle(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        msg: &MavMessage,
        reply: LinkSel,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) -> bool {
        match msg {
            MavMessage::PARAM_REQUEST_LIST(_) => self.request_list(reply),
            MavMessage::PARAM_REQUEST_READ(r) => {
                let i = if r.param_index >= 0 {
                    Some(r.param_index as usize).filter(|&i| i < self.table.entries.len())
                } else {
                    self.find(&r.param_id)
                };
                match i {
                    Some(i) => out.push((reply, self.param_value(agent, i))),
                    None => out.push((
                        reply,
                        Self::error(
                            &r.param_id,
                            r.param_index,
                            header,
                            MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                        ),
                    )),
                }
            }
            MavMessage::PARAM_SET(s) => match self.find(&s.param_id) {
                Some(i) => {
                    // Decode with the stored type (a client may send the
                    // type it learned, or a generic one).
                    let kind = self.table.entries[i].kind;
                    let v = self.decode(
                        if s.param_type == kind {
                            kind
                        } else {
                            s.param_type
                        },
                        s.param_value,
                    );
                    let ok = self.set(agent, i, v);
                    // The echo carries what is now stored: the new value,
                    // or the old one when the value was refused.
                    out.push((LinkSel::Both, self.param_value(agent, i)));
                    if !ok {
                        out.push((
                            reply,
                            Self::error(
                                &s.param_id,
                                i as i16,
                                header,
                                MavParamError::MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE,
                            ),
                        ));
                    }
                }
                None => out.push((
                    reply,
                    Self::error(
                        &s.param_id,
                        -1,
                        header,
                        MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
                    ),
                )),
            },
            _ => return false,
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every built-in airframe's table under both flavors: index, name,
    /// wire type, value and range, one line each.
    fn tables() -> String {
        let mut out = String::new();
        for airframe in ["quad", "hexa", "plane", "rover", "rover_skid", "boat"] {
            let args = vec![format!("{airframe}:1")];
            let s = crate::scenario::Scenario::from_fleet_args(&args, std::path::Path::new("."))
                .expect("built-in fleet");
            let world = s.build_world();
            for flavor in [Flavor::Px4, Flavor::Ardupilot] {
                let p = ParamServer::new(
                    &world.agents[0],
                    flavor,
                    SystemId::new(7).expect("a system ID"),
                );
                out.push_str(&format!(
                    "# {airframe} {flavor:?}: {} parameters\n",
                    p.count()
                ));
                for (i, e) in p.table.entries.iter().enumerate() {
                    out.push_str(&format!(
                        "{i} {} {:?} {} {:?}\n",
                        e.name,
                        e.kind,
                        p.value(&world.agents[0], i),
                        e.range
                    ));
                }
            }
        }
        out
    }

    /// The parameter tables are users' interface (names, types, order,
    /// defaults): `tests/golden/param_tables.txt` holds them, updated with
    /// `MAVSWARM_UPDATE_GOLDEN=1` by a change that means to alter them.
    #[test]
    fn tables_match_the_golden_file() {
        let file =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/param_tables.txt");
        let got = tables();
        if std::env::var_os("MAVSWARM_UPDATE_GOLDEN").is_some() {
            std::fs::write(&file, &got).expect("write the golden file");
            return;
        }
        let want = std::fs::read_to_string(&file).expect("tests/golden/param_tables.txt");
        assert!(
            got == want,
            "the parameter tables differ from {}",
            file.display()
        );
    }

    /// Vehicles of one airframe under one flavor share one table, and
    /// each keeps its own values: the system ID, and a local parameter
    /// set on one of them.
    #[test]
    fn vehicles_share_the_table_and_keep_their_values() {
        let args = vec!["quad:2".to_string(), "plane:1".to_string()];
        let s = crate::scenario::Scenario::from_fleet_args(&args, std::path::Path::new("."))
            .expect("built-in fleet");
        let mut world = s.build_world();
        let id = |n| SystemId::new(n).expect("a system ID");
        let mut a = ParamServer::new(&world.agents[0], Flavor::Px4, id(7));
        let b = ParamServer::new(&world.agents[1], Flavor::Px4, id(8));
        let plane = ParamServer::new(&world.agents[2], Flavor::Px4, id(9));
        let ardupilot = ParamServer::new(&world.agents[0], Flavor::Ardupilot, id(7));
        assert!(Arc::ptr_eq(&a.table, &b.table));
        assert!(!Arc::ptr_eq(&a.table, &plane.table));
        assert!(!Arc::ptr_eq(&a.table, &ardupilot.table));
        let sys = a.find_name("MAV_SYS_ID").expect("MAV_SYS_ID");
        assert_eq!(a.value(&world.agents[0], sys), 7.0);
        assert_eq!(b.value(&world.agents[1], sys), 8.0);
        let vel = a.find_name("FLW_TGT_MAX_VEL").expect("FLW_TGT_MAX_VEL");
        assert!(a.set(&mut world.agents[0], vel, 3.5));
        assert_eq!(a.value(&world.agents[0], vel), 3.5);
        assert_eq!(b.value(&world.agents[1], vel), 5.0);
    }
}
