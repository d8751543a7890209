//! What the mission needs to know about a vehicle kind: its acceptance
//! radii and whether it can stop on a point. Kept apart so that a body
//! trait can take these over.

use crate::math::Real;
use crate::vehicle::VehicleKind;

/// Acceptance radius used when an item gives none (or ≤ 0), m, and the
/// vertical acceptance, m, per vehicle kind. A kind whose body circles
/// `hold_pos_ned_m` instead of stopping on it (a fixed wing orbits its
/// hold point) needs a default radius of at least its loiter radius, or it
/// never reaches a waypoint; the item's own radius is used only when larger.
pub(super) fn acceptance_m(kind: VehicleKind) -> (Real, Real) {
    match kind {
        VehicleKind::Multirotor => (1.0, 0.8),
        // A plane orbits its hold point at the loiter radius (100 m for the
        // Aerosonde): a waypoint is reached on the orbit.
        VehicleKind::FixedWing => (120.0, 10.0),
        // Altitude does not apply on the ground or the water.
        VehicleKind::Rover | VehicleKind::Boat => (2.0, Real::INFINITY),
    }
}

/// True for kinds that can stop on a point (the item's acceptance radius is
/// used as given); others use at least the kind's default.
pub(super) fn hovers(kind: VehicleKind) -> bool {
    match kind {
        VehicleKind::Multirotor | VehicleKind::Rover | VehicleKind::Boat => true,
        VehicleKind::FixedWing => false,
    }
}
