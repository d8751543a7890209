//! MAVLink at the edge: the only code that touches sockets. It decodes
//! datagrams into messages, turns them into [`crate::vehicle::Command`]
//! values, answers them, and streams each agent's telemetry. Scaling to
//! degE7, mm and cdeg happens here and nowhere else.

pub mod codec;
pub mod endpoint;
pub mod flavor;
pub mod ids;
pub mod impair;
pub mod mission;
pub mod mission_items;
pub mod params;
pub mod setpoints;
pub mod signing;
pub mod udp;

pub use endpoint::{Endpoint, LinkSel};
pub use flavor::Flavor;

/// The MAVLink dialect in use.
pub use mavlink::dialects::ardupilotmega as dialect;

/// The component ID of every simulated autopilot (MAV_COMP_ID_AUTOPILOT1),
/// as a byte.
pub const AUTOPILOT_COMPID: u8 = ids::ComponentId::AUTOPILOT1.0;

/// Errors of the link layer.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A socket could not be bound.
    #[error("cannot bind UDP {addr}{hint}")]
    Bind {
        /// The address.
        addr: std::net::SocketAddr,
        /// Why.
        source: std::io::Error,
        /// A hint for the usual cause.
        hint: &'static str,
    },
    /// The runtime that receives on the links could not start.
    #[error("cannot start the MAVLink links' runtime: {0}")]
    Runtime(std::io::Error),
}
