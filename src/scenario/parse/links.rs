//! `[link]` planned for the fleet: the first system ID, the MAVLink
//! networks, every vehicle's ports and the signing policies.

use std::net::{IpAddr, Ipv4Addr};
use std::path::Path;

use crate::config::{Checker, ConfigError};
use crate::link::signing::SigningPolicy;
use crate::scenario::ports;
use crate::scenario::sections::LinkSection;

/// The links of `n` vehicles planned from `[link]`: system IDs, ports,
/// networks and signing.
pub(in crate::scenario) struct LinkLayout {
    pub(in crate::scenario) first_sysid: u8,
    pub(in crate::scenario) plan: Vec<ports::VehiclePorts>,
    pub(in crate::scenario) port_map: ports::PortMap,
    pub(in crate::scenario) signing: SigningPolicy,
    pub(in crate::scenario) vehicle_signing: Vec<SigningPolicy>,
    pub(in crate::scenario) gcs_ip: IpAddr,
    pub(in crate::scenario) network_gcs_ports: Vec<u16>,
}

/// `[link]`: the first system ID (the fleet must fit), the port plan and
/// the signing policies of `n` vehicles.
pub(in crate::scenario) fn plan_links(
    file: &Path,
    base: &Path,
    link: &LinkSection,
    n: usize,
    port_base: Option<u16>,
) -> Result<LinkLayout, ConfigError> {
    let lc = Checker::new(file, "link");
    if let Some(b) = port_base {
        check_port_base(&lc, link, b)?;
    }
    let first_sysid = check_first_sysid(&lc, link, n)?;
    let (plan, port_map, networks) = plan_ports(&lc, link, n, first_sysid, port_base)?;
    let (signing, vehicle_signing) = match &link.signing {
        Some(sec) => sec.policies(file, base, n)?,
        None => (SigningPolicy::default(), vec![SigningPolicy::default(); n]),
    };
    let gcs_ip = link
        .gcs_remote
        .map_or(IpAddr::V4(Ipv4Addr::LOCALHOST), |a| a.ip());
    let mut network_gcs_ports = vec![0u16; networks];
    for p in &plan {
        network_gcs_ports[p.network] = p.gcs_remote;
    }
    Ok(LinkLayout {
        first_sysid,
        plan,
        port_map,
        signing,
        vehicle_signing,
        gcs_ip,
        network_gcs_ports,
    })
}

/// `--port-base`: inside [`ports::PORT_BASE_RANGE`], and only for a
/// scenario that sets none of the `[link]` ports.
fn check_port_base(lc: &Checker<'_>, link: &LinkSection, b: u16) -> Result<(), ConfigError> {
    let (lo, hi) = ports::PORT_BASE_RANGE;
    if !(lo..=hi).contains(&b) {
        return Err(ConfigError::invalid(
            Path::new("--port-base"),
            b.to_string(),
            format!("expected a port in {lo}..={hi} (default 14540, PX4's)"),
        ));
    }
    let set = [
        ("gcs_local_port", link.gcs_local_port.is_some()),
        ("gcs_remote", link.gcs_remote.is_some()),
        ("api_local_port", link.api_local_port.is_some()),
        ("api_remote_port", link.api_remote_port.is_some()),
    ];
    if let Some((key, _)) = set.iter().find(|(_, s)| *s) {
        return Err(lc.fail(
            key,
            "the scenario sets its own ports, so --port-base cannot move them: \
             drop --port-base or the [link] ports",
        ));
    }
    Ok(())
}

/// `[link] first_sysid`: a system ID from which the `n` vehicles fit.
fn check_first_sysid(lc: &Checker<'_>, link: &LinkSection, n: usize) -> Result<u8, ConfigError> {
    let first_sysid = u8::try_from(link.first_sysid)
        .ok()
        .filter(|s| *s > 0)
        .ok_or_else(|| lc.fail("first_sysid", "expected a system ID in 1..=255"))?;
    if ports::network_of(n - 1, n, first_sysid).is_none() {
        return Err(lc.fail(
            "first_sysid",
            format!(
                "{n} vehicles from system ID {first_sysid} do not fit in 1..=255; \
                 leave first_sysid at 1 to split the fleet into MAVLink networks of {} vehicles",
                ports::NETWORK_SIZE
            ),
        ));
    }
    Ok(first_sysid)
}

/// Every vehicle's ports from the `[link]` ports (or `--port-base`), the
/// port map, and the number of MAVLink networks; a clash names the key
/// of the port that clashes.
fn plan_ports(
    lc: &Checker<'_>,
    link: &LinkSection,
    n: usize,
    first_sysid: u8,
    port_base: Option<u16>,
) -> Result<(Vec<ports::VehiclePorts>, ports::PortMap, usize), ConfigError> {
    // 0: the OS picks the local ports (a remote 0: no fixed remote).
    let port16 = |v: Option<u32>, key: &str| -> Result<Option<u16>, ConfigError> {
        v.map(|p| {
            u16::try_from(p).map_err(|_| {
                lc.fail(
                    key,
                    format!("port {p} is outside 0..=65535 (0: the OS picks)"),
                )
            })
        })
        .transpose()
    };
    let bases = ports::PortBases {
        gcs_remote: link.gcs_remote.map(|a| a.port()),
        gcs_local: port16(link.gcs_local_port, "gcs_local_port")?,
        api_local: port16(link.api_local_port, "api_local_port")?,
        api_remote: port16(link.api_remote_port, "api_remote_port")?,
        port_base,
    };
    let networks = ports::network_count(n, first_sysid);
    let net = |i: usize| ports::network_of(i, n, first_sysid).map_or(0, |x| x.0);
    let (plan, port_map) = ports::plan(n, networks, net, bases).map_err(|e| {
        let key = match &e {
            ports::PortError::Overlap { second, .. }
            | ports::PortError::OutOfRange { role: second, .. }
            | ports::PortError::NoBlock { role: second, .. } => match second {
                ports::Role::GcsRemote(_) => "gcs_remote",
                ports::Role::GcsLocal(_) => "gcs_local_port",
                ports::Role::ApiLocal(_) => "api_local_port",
                ports::Role::ApiRemote(_) => "api_remote_port",
            },
        };
        lc.fail(key, e.to_string())
    })?;
    Ok((plan, port_map, networks))
}
