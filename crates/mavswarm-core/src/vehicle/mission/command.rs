//! Mission items as the vehicle understands them: a typed command with SI
//! units, positions either global (latitude and longitude in degrees, an
//! altitude in metres with its reference) or local NED metres.
//!
//! The protocol numbering (commands, frames, fixed-point degrees) belongs to
//! the edge that decodes items (`link::mission_items`); an item may carry
//! an opaque [`Attachment`] from that edge so that a list can be given back
//! exactly as it arrived.

use std::any::Any;
use std::fmt;
use std::sync::Arc;

use crate::math::{Real, Vector3};

/// What an altitude is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AltitudeRef {
    /// Above mean sea level.
    Msl,
    /// Above home.
    Home,
    /// Above the terrain below the point (flown as above home: the ground
    /// is flat).
    Terrain,
}

/// Where an item is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionTarget {
    /// A global position.
    Global {
        /// Latitude and longitude, degrees; `None`: where the vehicle is
        /// when the item starts.
        lat_lon_deg: Option<(Real, Real)>,
        /// Altitude, m, above `alt_ref`; `None`: unset (the vehicle's
        /// altitude; a takeoff uses its default altitude).
        alt_m: Option<Real>,
        /// What `alt_m` is measured from.
        alt_ref: AltitudeRef,
    },
    /// A position in the world's local NED frame, m.
    Local {
        /// North, east, down from the world origin, m.
        pos_ned_m: Vector3,
    },
}

/// How many times a jump is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JumpRepeat {
    /// Every time it is met.
    Forever,
    /// This many times, then it is passed.
    Times(u32),
}

/// What an item asks of the vehicle, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionCommand {
    /// Fly to `target`, hold there, go on.
    Waypoint {
        /// Where.
        target: MissionTarget,
        /// Time to hold at the target, s (0: none).
        hold_s: Real,
        /// Horizontal acceptance radius, m (`None`: the kind's default).
        acceptance_m: Option<Real>,
        /// Heading to hold, degrees clockwise from north (`None`: towards
        /// the target).
        yaw_deg: Option<Real>,
    },
    /// Fly to `target` and hold there until the current item changes.
    LoiterUnlimited {
        /// Where.
        target: MissionTarget,
    },
    /// Fly to `target` and circle it.
    LoiterTurns {
        /// The centre.
        target: MissionTarget,
        /// Number of turns (> 0).
        turns: Real,
        /// Radius, m (≥ 0; at least the kind's acceptance radius is used).
        radius_m: Real,
        /// True for clockwise seen from above.
        clockwise: bool,
    },
    /// Fly to `target` and hold there for a time.
    LoiterTime {
        /// Where.
        target: MissionTarget,
        /// Time to hold, s (≥ 0).
        time_s: Real,
    },
    /// Return to launch (ends the mission).
    ReturnToLaunch,
    /// Fly to `target` horizontally and land there (ends the mission).
    Land {
        /// Where (its altitude is not used).
        target: MissionTarget,
    },
    /// Climb to `target`'s altitude (unset: the default takeoff altitude)
    /// above its position (unset: where the vehicle is).
    Takeoff {
        /// Where.
        target: MissionTarget,
    },
    /// Wait where the vehicle holds.
    Delay {
        /// Time to wait, s (≥ 0).
        delay_s: Real,
    },
    /// Go on at another item.
    DoJump {
        /// The item to go on at (`None` or out of range: passed).
        target_seq: Option<u16>,
        /// How many times.
        repeat: JumpRepeat,
    },
    /// Change the cruise speed.
    DoChangeSpeed {
        /// The new speed, m/s (`None`: no change).
        speed_mps: Option<Real>,
    },
    /// Move home horizontally.
    DoSetHome {
        /// True: home becomes where the vehicle is.
        use_current: bool,
        /// Otherwise the new home (`None`: no change).
        target: Option<MissionTarget>,
    },
    /// A vertex of a fence polygon (stored, not flown).
    FenceVertex {
        /// The vertex (altitude unused).
        target: MissionTarget,
        /// True for an inclusion polygon.
        inclusion: bool,
        /// Vertices in the polygon, as given.
        vertex_count: Real,
    },
    /// A fence circle (stored, not flown).
    FenceCircle {
        /// The centre (altitude unused).
        target: MissionTarget,
        /// True for an inclusion circle.
        inclusion: bool,
        /// Radius, m, as given.
        radius_m: Real,
    },
    /// The fence's return point (stored; the fence actions return home).
    FenceReturnPoint {
        /// Where.
        target: MissionTarget,
    },
    /// A rally point (stored, not flown).
    RallyPoint {
        /// Where.
        target: MissionTarget,
    },
    /// A command the vehicle stores and passes when flying.
    Unsupported {
        /// True for navigation commands (a jump loop over one of them is
        /// a loop that flies).
        navigation: bool,
    },
}

impl MissionCommand {
    /// True for navigation items (a jump back over at least one of them
    /// makes a loop that flies).
    pub fn is_navigation(&self) -> bool {
        match self {
            Self::Waypoint { .. }
            | Self::LoiterUnlimited { .. }
            | Self::LoiterTurns { .. }
            | Self::LoiterTime { .. }
            | Self::ReturnToLaunch
            | Self::Land { .. }
            | Self::Takeoff { .. }
            | Self::Delay { .. } => true,
            Self::Unsupported { navigation } => *navigation,
            Self::DoJump { .. }
            | Self::DoChangeSpeed { .. }
            | Self::DoSetHome { .. }
            | Self::FenceVertex { .. }
            | Self::FenceCircle { .. }
            | Self::FenceReturnPoint { .. }
            | Self::RallyPoint { .. } => false,
        }
    }

    /// The position the item flies to or marks, if any.
    pub fn target(&self) -> Option<&MissionTarget> {
        match self {
            Self::Waypoint { target, .. }
            | Self::LoiterUnlimited { target }
            | Self::LoiterTurns { target, .. }
            | Self::LoiterTime { target, .. }
            | Self::Land { target }
            | Self::Takeoff { target }
            | Self::FenceVertex { target, .. }
            | Self::FenceCircle { target, .. }
            | Self::FenceReturnPoint { target }
            | Self::RallyPoint { target } => Some(target),
            Self::DoSetHome { target, .. } => target.as_ref(),
            Self::ReturnToLaunch
            | Self::Delay { .. }
            | Self::DoJump { .. }
            | Self::DoChangeSpeed { .. }
            | Self::Unsupported { .. } => None,
        }
    }

    /// True when the item may leave its altitude unset (land goes to the
    /// ground, takeoff uses the default altitude, set-home keeps home's).
    fn alt_optional(&self) -> bool {
        matches!(
            self,
            Self::Land { .. } | Self::Takeoff { .. } | Self::DoSetHome { .. }
        )
    }
}

/// Data the edge that decoded an item keeps with it, opaque to the
/// vehicle: the link keeps the wire item so that a list downloads exactly
/// as it was uploaded. Compared by identity.
#[derive(Clone, Default)]
pub struct Attachment(Option<Arc<dyn Any + Send + Sync>>);

impl Attachment {
    /// Attaches `value`.
    pub fn new<T: Any + Send + Sync>(value: T) -> Self {
        Self(Some(Arc::new(value)))
    }

    /// The attached value when it is a `T`.
    pub fn get<T: Any>(&self) -> Option<&T> {
        self.0.as_deref().and_then(|v| v.downcast_ref::<T>())
    }
}

impl fmt::Debug for Attachment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(if self.0.is_some() {
            "Attachment(..)"
        } else {
            "Attachment(none)"
        })
    }
}

impl PartialEq for Attachment {
    fn eq(&self, other: &Self) -> bool {
        match (&self.0, &other.0) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        }
    }
}

/// One stored item of a mission, fence or rally list.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionItem {
    /// Index in its list, from 0 (renumbered when the list is stored).
    pub seq: u16,
    /// What the item asks.
    pub command: MissionCommand,
    /// Go on to the next item when this one is done (otherwise hold until
    /// the current item changes).
    pub autocontinue: bool,
    /// What the decoding edge keeps with the item.
    pub attachment: Attachment,
}

impl MissionItem {
    /// An item with autocontinue set and no attachment.
    pub fn new(seq: u16, command: MissionCommand) -> Self {
        Self {
            seq,
            command,
            autocontinue: true,
            attachment: Attachment::default(),
        }
    }

    /// Checks what the vehicle relies on: latitude and longitude in range,
    /// an altitude that is set (unless the command may leave it unset),
    /// finite and inside the world bound, a finite local position.
    ///
    /// # Errors
    /// The [`ItemError`] naming the offending field.
    pub fn validate(&self) -> Result<(), ItemError> {
        let Some(target) = self.command.target() else {
            return Ok(());
        };
        match *target {
            MissionTarget::Global {
                lat_lon_deg, alt_m, ..
            } => {
                if let Some((lat, lon)) = lat_lon_deg {
                    if !(lat.is_finite() && lat.abs() <= 90.0) {
                        return Err(ItemError::Latitude);
                    }
                    if !(lon.is_finite() && lon.abs() <= 180.0) {
                        return Err(ItemError::Longitude);
                    }
                }
                match alt_m {
                    None if self.command.alt_optional() => Ok(()),
                    Some(a) if crate::env::bounds::check_alt(a).is_ok() => Ok(()),
                    _ => Err(ItemError::Altitude),
                }
            }
            MissionTarget::Local { pos_ned_m } => {
                if crate::env::bounds::check_ned(&pos_ned_m).is_ok() {
                    Ok(())
                } else {
                    Err(ItemError::Position)
                }
            }
        }
    }
}

/// Why an item or a request about the list was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ItemError {
    /// The latitude is not finite or outside ±90°.
    #[error("latitude out of range")]
    Latitude,
    /// The longitude is not finite or outside ±180°.
    #[error("longitude out of range")]
    Longitude,
    /// The altitude is unset, not finite or outside the world bound.
    #[error("altitude unset or outside the world")]
    Altitude,
    /// The local position is not finite or outside the world bound.
    #[error("local position outside the world")]
    Position,
    /// No item has this index.
    #[error("no item {0}")]
    NoSuchItem(u16),
    /// A fence item that does not make a zone: a polygon whose vertex
    /// count is not a whole number ≥ 3 or disagrees with the vertices
    /// that follow, a circle radius that is not positive, or a position
    /// that is unset.
    #[error("fence item does not make a zone")]
    FenceGeometry,
}
