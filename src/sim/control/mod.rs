//! Commands to a running [`crate::sim::Runner`] for what MAVLink has no
//! message for: list, spawn, remove and teleport vehicles; pause, resume,
//! step and speed; reset. The runner owns the world: these go to it over an
//! `mpsc` channel, each with a `oneshot` for its answer.
//!
//! Split by direction: the requests and their checks in `requests`, the
//! answers (vehicle and link state, world events) in `state`; here the
//! channel: [`Control`], [`ControlHandle`] and [`ControlError`].

mod requests;
mod state;

pub use requests::{
    BatteryRequest, FaultRequest, LinkRequest, SPAWN_QUEUE_MAX, SPAWNS_PER_TICK, SpawnRequest,
    TeleportRequest, YAW_MAX_DEG, check_pose,
};
pub use state::{
    BatteryState, ClockState, EVENT_LOG_CAP, EVENTS_PER_PAGE, EventsPage, FaultInfo,
    LinkChannelsState, LinkImpairmentState, LinkOutages, VehicleInfo, VehicleState, WorldEvent,
};

use crate::link::ids::SystemId;
use tokio::sync::{mpsc, oneshot};

use crate::math::Real;
use crate::vehicle::faults::FaultEntry;

/// The answer to one command.
pub type Reply<T> = oneshot::Sender<Result<T, ControlError>>;

/// Why a command failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ControlError {
    /// The request is malformed or out of range (HTTP 400).
    #[error("{0}")]
    BadRequest(String),
    /// Not allowed: a params path outside the folders a spawn may read
    /// (HTTP 403).
    #[error("{0}")]
    Forbidden(String),
    /// No such vehicle (HTTP 404).
    #[error("{0}")]
    NotFound(String),
    /// Not possible in the current state (HTTP 409).
    #[error("{0}")]
    Conflict(String),
    /// The runner has stopped (HTTP 503).
    #[error("the simulation is not running")]
    Stopped,
}

/// Which vehicle: its system ID within a MAVLink network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VehicleRef {
    /// MAVLink network (0 unless the fleet has more than 254 vehicles).
    pub network: usize,
    /// MAVLink system ID.
    pub sysid: SystemId,
}

/// Control commands answered at most between two ticks (or two idle
/// passes while paused): the others wait in the channel, so requests
/// cannot keep the runner from ticking.
pub const CONTROLS_PER_PASS: usize = 8;

/// One command to the runner.
#[derive(Debug)]
pub enum Control {
    /// Every vehicle with its state.
    Vehicles(Reply<Vec<VehicleState>>),
    /// Add a vehicle.
    Spawn(SpawnRequest, Reply<VehicleInfo>),
    /// Remove a vehicle (its sockets close).
    Remove(VehicleRef, Reply<VehicleInfo>),
    /// Move a vehicle.
    Teleport(VehicleRef, TeleportRequest, Reply<VehicleState>),
    /// A vehicle's active faults.
    Faults(VehicleRef, Reply<Vec<FaultInfo>>),
    /// Inject (or clear) a fault; answered with the active faults.
    InjectFault(VehicleRef, FaultEntry, Reply<Vec<FaultInfo>>),
    /// Set a vehicle's battery state of charge.
    Battery(VehicleRef, BatteryRequest, Reply<VehicleState>),
    /// Stop the clock (MAVLink is still answered).
    Pause(Reply<ClockState>),
    /// Restart the clock.
    Resume(Reply<ClockState>),
    /// While paused, run exactly this many simulated seconds (rounded to
    /// whole physics ticks) as fast as possible; answered when done.
    Step(Real, Reply<ClockState>),
    /// Change the speed factor.
    Speed(Real, Reply<ClockState>),
    /// Back to the scenario's initial fleet and state at time 0.
    Reset(Reply<ClockState>),
    /// The clock.
    Clock(Reply<ClockState>),
    /// The world events logged after sequence number `since` (collisions,
    /// crashes, stops at a shore, fence breaches).
    Events(u64, Reply<EventsPage>),
    /// A vehicle's link impairment.
    GetLink(VehicleRef, Reply<LinkImpairmentState>),
    /// Replace a vehicle's link impairment (and set or clear its cut).
    PutLink(VehicleRef, Box<LinkRequest>, Reply<LinkImpairmentState>),
    /// A live-view frame: a few numbers per vehicle, and the fleet's
    /// identities when the asker's fleet generation (`Some(g)`) is not the
    /// current one (`crate::view` encodes it).
    ViewFrame(Option<u64>, Reply<crate::sim::view::ViewFrame>),
    /// The world's static geometry for the map.
    ViewWorld(Reply<crate::sim::view::ViewWorld>),
    /// Every vehicle's uploaded mission and fence, for those that have one.
    ViewPlans(Reply<Vec<crate::sim::view::ViewPlan>>),
}

/// The sending side, for the HTTP endpoint or an embedding program.
#[derive(Debug, Clone)]
pub struct ControlHandle {
    tx: mpsc::Sender<Control>,
}

impl ControlHandle {
    /// A handle over `tx`.
    pub fn new(tx: mpsc::Sender<Control>) -> Self {
        Self { tx }
    }

    /// Sends a command built around its reply channel and waits for the
    /// answer.
    ///
    /// # Errors
    /// The command's own error, or [`ControlError::Stopped`].
    pub async fn call<T>(&self, make: impl FnOnce(Reply<T>) -> Control) -> Result<T, ControlError> {
        let (tx, rx) = oneshot::channel();
        self.tx
            .send(make(tx))
            .await
            .map_err(|_| ControlError::Stopped)?;
        rx.await.map_err(|_| ControlError::Stopped)?
    }
}
