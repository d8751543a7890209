//! Kind policies: every fact the kind-independent logic (agent, world,
//! link, view) asks of a kind, each one an exhaustive `match` over
//! [`VehicleKind`], so that a new kind fails to build at every place it
//! must be decided (`docs/adding_a_vehicle_kind.md`). No code outside the
//! kind's registration compares a kind with `==` or ends a match over
//! kinds in `_ =>`.

use crate::vehicle::{FailsafeAction, FlightMode, VehicleKind};

/// What the world does when a vehicle of a kind meets water
/// ([`VehicleKind::water_rule`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaterRule {
    /// It floats: stopped where it would run aground on the shore.
    StaysOnWater,
    /// It drives: stopped at the water's edge.
    StaysOnLand,
    /// It flies: touching the water surface is a crash.
    CrashesIntoWater,
}

impl VehicleKind {
    /// True for the kinds that can orbit a point (MAV_CMD_DO_ORBIT, the
    /// Orbit mode): multirotors and planes.
    pub fn orbits(self) -> bool {
        match self {
            Self::Multirotor | Self::FixedWing => true,
            Self::Rover | Self::Boat => false,
        }
    }

    /// True for the kinds that can follow a target (the Follow mode).
    pub fn follows(self) -> bool {
        match self {
            Self::Multirotor => true,
            Self::FixedWing | Self::Rover | Self::Boat => false,
        }
    }

    /// True for the kinds that can take a moving base deck (a base to land
    /// on, `set_base`).
    pub fn lands_on_base(self) -> bool {
        match self {
            Self::Multirotor => true,
            Self::FixedWing | Self::Rover | Self::Boat => false,
        }
    }

    /// True for the kinds that can carry a base deck for another vehicle
    /// to land on (a scenario's mobile base).
    pub fn carries_deck(self) -> bool {
        match self {
            Self::Rover | Self::Boat => true,
            Self::Multirotor | Self::FixedWing => false,
        }
    }

    /// True for the kinds the autopilots fly as a copter: ArduCopter's
    /// mode rules, its gain and limit names, the descent params.
    pub fn flies_as_copter(self) -> bool {
        match self {
            Self::Multirotor => true,
            Self::FixedWing | Self::Rover | Self::Boat => false,
        }
    }

    /// The mode the position-loss failsafe enters for `action`: a
    /// multirotor does the action (landing when it is no mode), the others
    /// hold.
    pub fn position_loss_mode(self, action: FailsafeAction) -> FlightMode {
        match self {
            Self::Multirotor => action.mode().unwrap_or(FlightMode::Land),
            Self::FixedWing | Self::Rover | Self::Boat => FlightMode::Hold,
        }
    }

    /// The mode a vehicle on the ground starts in when configured to start
    /// in `mode`: a multirotor has no Manual mode of its own and starts in
    /// Stabilized instead.
    pub fn start_mode(self, mode: FlightMode) -> FlightMode {
        match self {
            Self::Multirotor if mode == FlightMode::Manual => FlightMode::Stabilized,
            Self::Multirotor | Self::FixedWing | Self::Rover | Self::Boat => mode,
        }
    }

    /// True for the kinds that hold a point by circling it at their
    /// loiter radius (planes).
    pub fn circles_to_hold(self) -> bool {
        match self {
            Self::FixedWing => true,
            Self::Multirotor | Self::Rover | Self::Boat => false,
        }
    }

    /// What meeting water does to a vehicle of this kind.
    pub fn water_rule(self) -> WaterRule {
        match self {
            Self::Boat => WaterRule::StaysOnWater,
            Self::Rover => WaterRule::StaysOnLand,
            Self::Multirotor | Self::FixedWing => WaterRule::CrashesIntoWater,
        }
    }

    /// True for the kinds that crash driving into a slope steeper than a
    /// wall (rovers; aircraft have their own ground-impact rule, boats
    /// stay on water).
    pub fn crashes_into_walls(self) -> bool {
        match self {
            Self::Rover => true,
            Self::Multirotor | Self::FixedWing | Self::Boat => false,
        }
    }

    /// The kind's name in the view's page (`multirotor`, `plane`, `rover`,
    /// `boat`).
    pub fn view_name(self) -> &'static str {
        self.policy().view_name
    }
}
