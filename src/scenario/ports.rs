//! The port plan: which UDP ports every vehicle binds and streams to, for
//! any fleet size, without two uses of one port.
//!
//! # The rule
//!
//! Each vehicle `i` (0-based) of a fleet of `n` has four port roles, each
//! with a PX4 SITL preferred port:
//!
//! | role | preferred port | what listens there |
//! | --- | --- | --- |
//! | GCS remote of network `k` | 14550 + 10·k | QGroundControl, MAVProxy |
//! | GCS local | 18570 + i | the vehicle (answers whoever sends to it) |
//! | API local | 14580 + i | the vehicle (pymavlink `udpout:`) |
//! | API remote | 14540 + i | MAVSDK (`udpin://0.0.0.0:14540+i`) |
//!
//! Roles are placed in that order of priority. A role set in the scenario's
//! `[link]` table is fixed: its ports are `base + i` (GCS remote:
//! `port + 10·k`) and any overlap with another use is rejected with an error
//! naming both uses. A role set to 0 takes no ports of the plan: each
//! vehicle's local socket binds port 0, so the OS picks a free port (the
//! runner prints and lists the ports bound), and a remote port 0 means no
//! fixed remote: the link answers only the peers that send to it. A role left at its default keeps its preferred port for
//! every vehicle up to the first one whose preferred port is already taken
//! (or beyond 65535); that vehicle and every later one move to the role's
//! block: the first range of ports `start + i` with `start` a multiple of
//! 1000 from 20000 on that is entirely free. With the defaults this keeps
//! the first ten vehicles exactly on PX4's ports (vehicle 10's API remote
//! would be 14550, the GCS port), and an 11-vehicle fleet streams the API
//! link of vehicle 10 to 20010.
//!
//! # Networks
//!
//! MAVLink system IDs stop at 255 (and 255 is by custom the GCS's), so a
//! fleet of more than 255 − first_sysid + 1 vehicles (with the default
//! first_sysid 1: more than 255) is split into MAVLink networks of 254
//! vehicles: vehicle `i` is in network `k = i / 254` with system ID
//! `1 + i % 254`, and each network streams to its own GCS port. A fleet that
//! fits in one network keeps `first_sysid + i`.

use std::collections::BTreeMap;

use crate::link::ids::SystemId;

/// Vehicles per MAVLink network when a fleet needs more than one.
pub const NETWORK_SIZE: usize = 254;

/// Where moved ports are placed: ranges starting at multiples of this, from
/// [`BLOCK_FLOOR`] on.
pub const BLOCK_STEP: u32 = 1000;

/// The lowest port a moved range may start at.
pub const BLOCK_FLOOR: u32 = 20_000;

/// The PX4 SITL defaults.
pub const PX4_GCS_REMOTE: u16 = 14550;
/// PX4 SITL's first GCS local port.
pub const PX4_GCS_LOCAL: u16 = 18570;
/// PX4 SITL's first API local port.
pub const PX4_API_LOCAL: u16 = 14580;
/// PX4 SITL's first API remote port.
pub const PX4_API_REMOTE: u16 = 14540;

/// Spacing of the GCS ports of successive networks.
pub const NETWORK_GCS_STRIDE: u32 = 10;

/// A port role, for plans and error messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The GCS port of network `k`.
    GcsRemote(usize),
    /// Vehicle `i`'s GCS-link socket.
    GcsLocal(usize),
    /// Vehicle `i`'s API-link socket.
    ApiLocal(usize),
    /// Vehicle `i`'s API-link target.
    ApiRemote(usize),
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::GcsRemote(k) => write!(f, "the GCS port of network {k} (link.gcs_remote)"),
            Self::GcsLocal(i) => write!(f, "vehicle {i}'s GCS local port (link.gcs_local_port)"),
            Self::ApiLocal(i) => write!(f, "vehicle {i}'s API local port (link.api_local_port)"),
            Self::ApiRemote(i) => {
                write!(f, "vehicle {i}'s API remote port (link.api_remote_port)")
            }
        }
    }
}

/// Errors of the port plan.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PortError {
    /// Two uses of one port.
    #[error(
        "port {port} would be both {first} and {second}; change the [link] ports so they do not overlap"
    )]
    Overlap {
        /// The port.
        port: u16,
        /// The use placed first.
        first: Role,
        /// The use that collided with it.
        second: Role,
    },
    /// A fixed range runs past 65535.
    #[error("{role} would be port {port}, outside 1..=65535")]
    OutOfRange {
        /// The role.
        role: Role,
        /// The port it would need.
        port: u32,
    },
    /// No free block is left.
    #[error("no free range of {len} ports is left above {BLOCK_FLOOR} for {role}")]
    NoBlock {
        /// The first role that needed it.
        role: Role,
        /// Ports needed.
        len: usize,
    },
}

/// The first port of each role; `None` means "not set in the scenario":
/// start at PX4's port and move when needed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PortBases {
    /// GCS port of network 0.
    pub gcs_remote: Option<u16>,
    /// GCS local port of vehicle 0.
    pub gcs_local: Option<u16>,
    /// API local port of vehicle 0.
    pub api_local: Option<u16>,
    /// API remote port of vehicle 0.
    pub api_remote: Option<u16>,
    /// `run --port-base N`: every role left at its default starts at its
    /// PX4 port moved by `N − 14540` (API remote `N + i`, GCS remote
    /// `N + 10`, API local `N + 40 + i`, GCS local `N + 4030 + i`), and
    /// the blocks of moved ranges start at `20000 + N − 14540`. `None`:
    /// PX4's ports (the same as `Some(14540)`).
    pub port_base: Option<u16>,
}

/// The range of `run --port-base`: 1024 (the first port that is not a
/// system port) to 61 000 (so that GCS local `N + 4030` stays below
/// 65 536 for the first vehicles; later ones move to a block).
pub const PORT_BASE_RANGE: (u16, u16) = (1024, 61_000);

impl PortBases {
    /// How far `port_base` moves the default ports (0 without it).
    fn shift(&self) -> i64 {
        self.port_base
            .map_or(0, |b| i64::from(b) - i64::from(PX4_API_REMOTE))
    }

    /// A default port moved by [`PortBases::port_base`] (0 when it would
    /// leave 1..=65535, which makes the role move to a block).
    fn moved(&self, px4: u16) -> u16 {
        u16::try_from(i64::from(px4) + self.shift()).unwrap_or(0)
    }
}

/// The ports of one vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VehiclePorts {
    /// MAVLink network (0 unless the fleet has more than one).
    pub network: usize,
    /// GCS port of its network.
    pub gcs_remote: u16,
    /// GCS-link socket.
    pub gcs_local: u16,
    /// API-link socket.
    pub api_local: u16,
    /// API-link target.
    pub api_remote: u16,
}

/// Ports taken, with what took them.
#[derive(Debug, Clone, Default)]
pub struct PortMap {
    used: BTreeMap<u16, Role>,
}

impl PortMap {
    /// What uses `port`, if anything.
    pub fn owner(&self, port: u16) -> Option<Role> {
        self.used.get(&port).copied()
    }

    /// Takes `port` for `role`.
    ///
    /// # Errors
    /// [`PortError::Overlap`] when it is taken.
    pub fn take(&mut self, port: u16, role: Role) -> Result<(), PortError> {
        if let Some(&first) = self.used.get(&port) {
            return Err(PortError::Overlap {
                port,
                first,
                second: role,
            });
        }
        self.used.insert(port, role);
        Ok(())
    }

    /// Frees `port`.
    pub fn release(&mut self, port: u16) {
        self.used.remove(&port);
    }

    fn range_free(&self, start: u32, len: usize) -> bool {
        let end = start as usize + len;
        end <= 65_536
            && self
                .used
                .range(start as u16..)
                .next()
                .is_none_or(|(&p, _)| p as usize >= end)
    }

    /// The first free range of `len` ports starting at a multiple of
    /// [`BLOCK_STEP`] from [`BLOCK_FLOOR`] on.
    pub fn find_block(&self, len: usize) -> Option<u32> {
        self.find_block_from(BLOCK_FLOOR, len)
    }

    /// The first free range of `len` ports starting at `floor` plus a
    /// multiple of [`BLOCK_STEP`].
    fn find_block_from(&self, floor: u32, len: usize) -> Option<u32> {
        (floor..65_536)
            .step_by(BLOCK_STEP as usize)
            .find(|&s| self.range_free(s, len))
    }

    /// A free port for `role`: `preferred` when free, otherwise the first
    /// free port from [`BLOCK_FLOOR`] on (used for vehicles spawned while
    /// running). With `os_picks` (the role's scenario port is 0) it takes
    /// nothing and returns 0.
    pub fn take_near(
        &mut self,
        preferred: u32,
        role: Role,
        os_picks: bool,
    ) -> Result<u16, PortError> {
        if os_picks {
            return Ok(0);
        }
        let p = if preferred < 65_536 && preferred > 0 && self.owner(preferred as u16).is_none() {
            preferred as u16
        } else {
            (BLOCK_FLOOR..65_536)
                .map(|p| p as u16)
                .find(|p| self.owner(*p).is_none())
                .ok_or(PortError::NoBlock { role, len: 1 })?
        };
        self.take(p, role)?;
        Ok(p)
    }
}

/// The network and system ID of vehicle `i` in a fleet of `n` starting at
/// `first_sysid` (see the module docs), or `None` when a custom
/// `first_sysid` makes the fleet overflow 255.
pub fn network_of(i: usize, n: usize, first_sysid: u8) -> Option<(usize, SystemId)> {
    // Checked conversions: an ID past 255 is `None`, never truncated.
    let id = SystemId::from_wide;
    if first_sysid as usize + n - 1 <= 255 {
        Some((0, id(first_sysid as usize + i)?))
    } else if first_sysid == 1 {
        Some((i / NETWORK_SIZE, id(1 + i % NETWORK_SIZE)?))
    } else {
        None
    }
}

/// Number of networks a fleet of `n` needs.
pub fn network_count(n: usize, first_sysid: u8) -> usize {
    if first_sysid as usize + n.max(1) - 1 <= 255 {
        1
    } else {
        n.div_ceil(NETWORK_SIZE)
    }
}

/// Port `i` of a role placed at `base` with `stride`, if in 1..=65535.
fn fixed_port(base: u16, i: usize, stride: u32, role: Role) -> Result<u16, PortError> {
    let p = u32::from(base) + stride * i as u32;
    u16::try_from(p)
        .ok()
        .filter(|p| *p > 0)
        .ok_or(PortError::OutOfRange { role, port: p })
}

/// One role's ports for indices 0..count: from `base` when set (each one
/// must be free), else from `default` while free, then the first free
/// block.
fn place_role(
    map: &mut PortMap,
    (count, floor): (usize, u32),
    base: Option<u16>,
    default: u16,
    stride: u32,
    role: fn(usize) -> Role,
) -> Result<Vec<u16>, PortError> {
    let mut out = Vec::with_capacity(count);
    match base {
        // Port 0: the OS picks (a local socket) or no fixed remote.
        Some(0) => out.resize(count, 0),
        Some(b) => {
            for i in 0..count {
                let p = fixed_port(b, i, stride, role(i))?;
                map.take(p, role(i))?;
                out.push(p);
            }
        }
        None => {
            let keep = (0..count)
                .take_while(|&i| {
                    let p = u32::from(default) + stride * i as u32;
                    default > 0 && p < 65_536 && map.owner(p as u16).is_none()
                })
                .count();
            for i in 0..keep {
                let p = (u32::from(default) + stride * i as u32) as u16;
                map.take(p, role(i))?;
                out.push(p);
            }
            if keep < count {
                let start = map
                    .find_block_from(floor, count)
                    .ok_or(PortError::NoBlock {
                        role: role(keep),
                        len: count,
                    })?;
                for i in keep..count {
                    let p = (start + i as u32) as u16;
                    map.take(p, role(i))?;
                    out.push(p);
                }
            }
        }
    }
    Ok(out)
}

/// Plans the ports of `n` vehicles in `networks` networks (vehicle `i` in
/// `network(i)`), returning the plan and the map of used ports.
///
/// # Errors
/// [`PortError`] when fixed ports overlap or no room is left.
pub fn plan(
    n: usize,
    networks: usize,
    network: impl Fn(usize) -> usize,
    bases: PortBases,
) -> Result<(Vec<VehiclePorts>, PortMap), PortError> {
    let mut map = PortMap::default();
    let floor = u32::try_from(i64::from(BLOCK_FLOOR) + bases.shift().max(0)).unwrap_or(BLOCK_FLOOR);
    // Network 0's GCS port first (it is PX4's 14550), then the vehicles'
    // sockets, their API targets, and the other networks' GCS ports last.
    let gcs0 = place_role(
        &mut map,
        (1, floor),
        bases.gcs_remote,
        bases.moved(PX4_GCS_REMOTE),
        0,
        Role::GcsRemote,
    )?[0];
    let gcs_local = place_role(
        &mut map,
        (n, floor),
        bases.gcs_local,
        bases.moved(PX4_GCS_LOCAL),
        1,
        Role::GcsLocal,
    )?;
    let api_local = place_role(
        &mut map,
        (n, floor),
        bases.api_local,
        bases.moved(PX4_API_LOCAL),
        1,
        Role::ApiLocal,
    )?;
    let api_remote = place_role(
        &mut map,
        (n, floor),
        bases.api_remote,
        bases.moved(PX4_API_REMOTE),
        1,
        Role::ApiRemote,
    )?;
    let mut gcs = vec![gcs0];
    if networks > 1 {
        let first = u32::from(gcs0) + NETWORK_GCS_STRIDE;
        let more = place_role(
            &mut map,
            (networks - 1, floor),
            bases.gcs_remote.map(|b| {
                if b == 0 {
                    0
                } else {
                    u16::try_from(first).unwrap_or(0)
                }
            }),
            u16::try_from(first).unwrap_or(0),
            NETWORK_GCS_STRIDE,
            |k| Role::GcsRemote(k + 1),
        )?;
        gcs.extend(more);
    }
    let plan = (0..n)
        .map(|i| {
            let k = network(i);
            VehiclePorts {
                network: k,
                gcs_remote: gcs[k],
                gcs_local: gcs_local[i],
                api_local: api_local[i],
                api_remote: api_remote[i],
            }
        })
        .collect();
    Ok((plan, map))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_plan(n: usize) -> Vec<VehiclePorts> {
        let nets = network_count(n, 1);
        plan(
            n,
            nets,
            |i| network_of(i, n, 1).unwrap().0,
            PortBases::default(),
        )
        .unwrap()
        .0
    }

    #[test]
    fn first_ten_are_px4() {
        let p = default_plan(10);
        for (i, v) in p.iter().enumerate() {
            let i = i as u16;
            assert_eq!(
                (v.gcs_remote, v.gcs_local, v.api_local, v.api_remote),
                (14550, 18570 + i, 14580 + i, 14540 + i)
            );
        }
    }

    #[test]
    fn large_fleets_never_collide() {
        for n in [11, 255, 1000, 4000] {
            let p = default_plan(n);
            let mut all = std::collections::HashSet::new();
            let mut gcs = std::collections::HashSet::new();
            for v in &p {
                gcs.insert(v.gcs_remote);
                for port in [v.gcs_local, v.api_local, v.api_remote] {
                    assert!(all.insert(port), "n {n}: port {port} twice");
                }
            }
            for g in gcs {
                assert!(all.insert(g), "n {n}: GCS port {g} reused");
            }
            assert_eq!(p[9].api_remote, 14549);
        }
    }

    #[test]
    fn port_base_moves_every_default_port() {
        let bases = PortBases {
            port_base: Some(24_540),
            ..PortBases::default()
        };
        let (p, _) = plan(3, 1, |_| 0, bases).unwrap();
        for (i, v) in p.iter().enumerate() {
            let i = i as u16;
            assert_eq!(
                (v.gcs_remote, v.gcs_local, v.api_local, v.api_remote),
                (24_550, 28_570 + i, 24_580 + i, 24_540 + i)
            );
        }
        // A larger fleet: its moved ranges go to blocks above 30000, not
        // to the blocks the default fleet uses.
        let (p, _) = plan(40, 1, |_| 0, bases).unwrap();
        assert!(p[39].api_remote >= 30_000, "{:?}", p[39]);
    }

    #[test]
    fn port_zero_takes_no_ports() {
        let bases = PortBases {
            gcs_remote: Some(0),
            gcs_local: Some(0),
            api_local: Some(0),
            api_remote: Some(0),
            port_base: None,
        };
        let (p, map) = plan(300, 2, |i| i / NETWORK_SIZE, bases).unwrap();
        assert!(
            p.iter()
                .all(|v| (v.gcs_remote, v.gcs_local, v.api_local, v.api_remote) == (0, 0, 0, 0))
        );
        assert_eq!(map.owner(0), None);
        // Local ports 0 beside default remotes: the remotes keep PX4's.
        let bases = PortBases {
            gcs_local: Some(0),
            api_local: Some(0),
            ..PortBases::default()
        };
        let (p, _) = plan(3, 1, |_| 0, bases).unwrap();
        assert_eq!(
            (p[2].gcs_local, p[2].api_remote, p[2].gcs_remote),
            (0, 14542, 14550)
        );
        let mut map = PortMap::default();
        assert_eq!(map.take_near(20_000, Role::GcsLocal(3), true), Ok(0));
        assert_eq!(map.owner(0), None);
    }

    #[test]
    fn fixed_overlap_names_both_uses() {
        let bases = PortBases {
            gcs_local: Some(30_000),
            api_local: Some(30_005),
            ..PortBases::default()
        };
        let e = plan(10, 1, |_| 0, bases).unwrap_err();
        assert_eq!(
            e,
            PortError::Overlap {
                port: 30_005,
                first: Role::GcsLocal(5),
                second: Role::ApiLocal(0)
            }
        );
    }
}
