//! Autopilot flavors: how modes are numbered and announced.
//!
//! Split by subject: the mode numbers here, the failsafe and fence
//! parameter codes in `failsafe`, the STATUSTEXTs a flavor announces in
//! `texts`.

mod failsafe;
#[cfg(test)]
mod tests;
mod texts;

use serde::Deserialize;

use crate::link::dialect::MavAutopilot;
use crate::vehicle::{FlightMode, VehicleKind};

/// Which autopilot a vehicle pretends to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Flavor {
    /// PX4: packed main/sub custom modes, NaN for unused params.
    #[default]
    Px4,
    /// ArduPilot: mode numbers per vehicle kind.
    Ardupilot,
}

/// PX4 main modes.
mod px4 {
    pub const MANUAL: u8 = 1;
    pub const ALTCTL: u8 = 2;
    pub const POSCTL: u8 = 3;
    pub const AUTO: u8 = 4;
    pub const OFFBOARD: u8 = 6;
    pub const STABILIZED: u8 = 7;
    pub const AUTO_READY: u8 = 1;
    pub const AUTO_TAKEOFF: u8 = 2;
    pub const AUTO_LOITER: u8 = 3;
    pub const AUTO_MISSION: u8 = 4;
    pub const AUTO_RTL: u8 = 5;
    pub const AUTO_LAND: u8 = 6;
    pub const AUTO_FOLLOW_TARGET: u8 = 8;
    pub const POSCTL_ORBIT: u8 = 1;
}

/// ArduCopter mode numbers.
mod copter {
    pub const STABILIZE: u32 = 0;
    pub const ALT_HOLD: u32 = 2;
    pub const AUTO: u32 = 3;
    pub const GUIDED: u32 = 4;
    pub const LOITER: u32 = 5;
    pub const RTL: u32 = 6;
    pub const CIRCLE: u32 = 7;
    pub const LAND: u32 = 9;
    pub const FOLLOW: u32 = 23;
    pub const POSHOLD: u32 = 16;
    pub const BRAKE: u32 = 17;
}

/// ArduPilot Rover mode numbers (also used by boats, FRAME_CLASS 2).
mod rover {
    pub const MANUAL: u32 = 0;
    pub const ACRO: u32 = 1;
    pub const STEERING: u32 = 3;
    pub const HOLD: u32 = 4;
    pub const LOITER: u32 = 5;
    pub const FOLLOW: u32 = 6;
    pub const AUTO: u32 = 10;
    pub const RTL: u32 = 11;
    pub const SMART_RTL: u32 = 12;
    pub const GUIDED: u32 = 15;
}

/// ArduPlane mode numbers.
mod plane {
    pub const MANUAL: u32 = 0;
    pub const CIRCLE: u32 = 1;
    pub const STABILIZE: u32 = 2;
    pub const FBWA: u32 = 5;
    pub const FBWB: u32 = 6;
    pub const CRUISE: u32 = 7;
    pub const AUTO: u32 = 10;
    pub const RTL: u32 = 11;
    pub const LOITER: u32 = 12;
    pub const TAKEOFF: u32 = 13;
    pub const GUIDED: u32 = 15;
}

impl Flavor {
    /// HEARTBEAT.autopilot.
    pub fn autopilot(self) -> MavAutopilot {
        match self {
            Self::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            Self::Ardupilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        }
    }

    /// HEARTBEAT.custom_mode of a mode.
    pub fn custom_mode(self, kind: VehicleKind, mode: FlightMode) -> u32 {
        match self {
            Self::Px4 => {
                let (main, sub) = match mode {
                    FlightMode::Manual => (px4::MANUAL, 0),
                    FlightMode::Stabilized => (px4::STABILIZED, 0),
                    FlightMode::AltHold => (px4::ALTCTL, 0),
                    FlightMode::PosHold => (px4::POSCTL, 0),
                    FlightMode::Guided => (px4::OFFBOARD, 0),
                    FlightMode::Mission => (px4::AUTO, px4::AUTO_MISSION),
                    FlightMode::Takeoff => (px4::AUTO, px4::AUTO_TAKEOFF),
                    FlightMode::Land => (px4::AUTO, px4::AUTO_LAND),
                    FlightMode::ReturnToLaunch => (px4::AUTO, px4::AUTO_RTL),
                    FlightMode::Hold => (px4::AUTO, px4::AUTO_LOITER),
                    FlightMode::Orbit => (px4::POSCTL, px4::POSCTL_ORBIT),
                    FlightMode::Follow => (px4::AUTO, px4::AUTO_FOLLOW_TARGET),
                };
                (u32::from(main) << 16) | (u32::from(sub) << 24)
            }
            Self::Ardupilot => match kind {
                VehicleKind::Multirotor => match mode {
                    FlightMode::Manual | FlightMode::Stabilized => copter::STABILIZE,
                    FlightMode::AltHold => copter::ALT_HOLD,
                    FlightMode::PosHold => copter::LOITER,
                    FlightMode::Guided | FlightMode::Takeoff => copter::GUIDED,
                    FlightMode::Mission => copter::AUTO,
                    FlightMode::Land => copter::LAND,
                    FlightMode::ReturnToLaunch => copter::RTL,
                    FlightMode::Hold => copter::BRAKE,
                    FlightMode::Orbit => copter::CIRCLE,
                    FlightMode::Follow => copter::FOLLOW,
                },
                VehicleKind::Rover | VehicleKind::Boat => match mode {
                    FlightMode::Manual => rover::MANUAL,
                    FlightMode::Stabilized => rover::ACRO,
                    FlightMode::AltHold => rover::STEERING,
                    FlightMode::PosHold => rover::LOITER,
                    FlightMode::Guided | FlightMode::Takeoff => rover::GUIDED,
                    FlightMode::Mission => rover::AUTO,
                    FlightMode::ReturnToLaunch => rover::RTL,
                    // Never entered by ground vehicles.
                    FlightMode::Hold | FlightMode::Land | FlightMode::Orbit => rover::HOLD,
                    FlightMode::Follow => rover::FOLLOW,
                },
                // ArduPlane has no LAND mode: landing is part of AUTO.
                VehicleKind::FixedWing => match mode {
                    FlightMode::Manual => plane::MANUAL,
                    FlightMode::Stabilized => plane::STABILIZE,
                    FlightMode::AltHold => plane::FBWB,
                    FlightMode::PosHold => plane::CRUISE,
                    FlightMode::Guided => plane::GUIDED,
                    FlightMode::Mission | FlightMode::Land => plane::AUTO,
                    FlightMode::Takeoff => plane::TAKEOFF,
                    FlightMode::ReturnToLaunch => plane::RTL,
                    FlightMode::Hold | FlightMode::Orbit => plane::LOITER,
                    FlightMode::Follow => plane::GUIDED,
                },
            },
        }
    }

    /// The mode a DO_SET_MODE asks for (PX4: p2 main, p3 sub; ArduPilot: p2
    /// mode number), or None for a mode this flavor does not know.
    pub fn decode_set_mode(self, kind: VehicleKind, p2: f32, p3: f32) -> Option<FlightMode> {
        if !p2.is_finite() || p2 < 0.0 {
            return None;
        }
        match self {
            Self::Px4 => {
                let main = p2 as u32;
                let sub = if p3.is_finite() && p3 >= 0.0 {
                    p3 as u32
                } else {
                    0
                };
                Self::decode_px4(main, sub)
            }
            Self::Ardupilot => Self::decode_ardupilot_exact(kind, p2 as u32),
        }
    }

    /// The mode of a packed custom_mode word (SET_MODE), or None.
    pub fn decode_custom_mode(self, kind: VehicleKind, custom_mode: u32) -> Option<FlightMode> {
        match self {
            Self::Px4 => Self::decode_px4((custom_mode >> 16) & 0xff, custom_mode >> 24),
            Self::Ardupilot => Self::decode_ardupilot_exact(kind, custom_mode),
        }
    }

    fn decode_px4(main: u32, sub: u32) -> Option<FlightMode> {
        let main = u8::try_from(main).ok()?;
        let sub = u8::try_from(sub).ok()?;
        Some(match (main, sub) {
            (px4::MANUAL, _) => FlightMode::Manual,
            (px4::ALTCTL, _) => FlightMode::AltHold,
            (px4::POSCTL, px4::POSCTL_ORBIT) => FlightMode::Orbit,
            (px4::POSCTL, _) => FlightMode::PosHold,
            (px4::OFFBOARD, _) => FlightMode::Guided,
            (px4::STABILIZED, _) => FlightMode::Stabilized,
            (px4::AUTO, px4::AUTO_TAKEOFF) => FlightMode::Takeoff,
            (px4::AUTO, px4::AUTO_LOITER | px4::AUTO_READY) => FlightMode::Hold,
            (px4::AUTO, px4::AUTO_MISSION) => FlightMode::Mission,
            (px4::AUTO, px4::AUTO_RTL) => FlightMode::ReturnToLaunch,
            (px4::AUTO, px4::AUTO_LAND) => FlightMode::Land,
            (px4::AUTO, px4::AUTO_FOLLOW_TARGET) => FlightMode::Follow,
            _ => return None,
        })
    }

    /// An ArduPilot mode number only when the HEARTBEAT would show that very
    /// number for the resulting mode: modes this emulator folds into another
    /// (copter POSHOLD into LOITER, plane CIRCLE into LOITER, rover
    /// SMART_RTL into RTL…) are refused rather than reported as a different
    /// mode than the one asked for.
    fn decode_ardupilot_exact(kind: VehicleKind, number: u32) -> Option<FlightMode> {
        Self::decode_ardupilot(kind, number)
            .filter(|&m| Self::Ardupilot.custom_mode(kind, m) == number)
            .or_else(|| Self::ardupilot_alias(kind, number))
    }

    /// ArduPilot mode numbers flown as another mode and shown as asked
    /// (the endpoint keeps the number while the mode lasts,
    /// [`Flavor::shown_as`]): copter POSHOLD is flown as LOITER's position
    /// control, plane FBWA as STABILIZE's stick-to-attitude.
    fn ardupilot_alias(kind: VehicleKind, number: u32) -> Option<FlightMode> {
        match kind {
            VehicleKind::Multirotor => (number == copter::POSHOLD).then_some(FlightMode::PosHold),
            VehicleKind::FixedWing => (number == plane::FBWA).then_some(FlightMode::Stabilized),
            VehicleKind::Rover | VehicleKind::Boat => None,
        }
    }

    /// The custom-mode number to show for `mode` entered by asking for
    /// `number` (SET_MODE or DO_SET_MODE), when it differs from the mode's
    /// own number: the aliases of [`Flavor::decode_custom_mode`].
    pub fn shown_as(self, kind: VehicleKind, mode: FlightMode, number: u32) -> Option<u32> {
        (self == Self::Ardupilot
            && Self::ardupilot_alias(kind, number) == Some(mode)
            && self.custom_mode(kind, mode) != number)
            .then_some(number)
    }

    fn decode_ardupilot(kind: VehicleKind, number: u32) -> Option<FlightMode> {
        match kind {
            VehicleKind::Multirotor => Some(match number {
                copter::STABILIZE => FlightMode::Stabilized,
                copter::ALT_HOLD => FlightMode::AltHold,
                copter::AUTO => FlightMode::Mission,
                copter::GUIDED => FlightMode::Guided,
                copter::LOITER | copter::POSHOLD => FlightMode::PosHold,
                copter::RTL => FlightMode::ReturnToLaunch,
                copter::LAND => FlightMode::Land,
                copter::BRAKE => FlightMode::Hold,
                copter::CIRCLE => FlightMode::Orbit,
                copter::FOLLOW => FlightMode::Follow,
                _ => return None,
            }),
            VehicleKind::Rover | VehicleKind::Boat => Some(match number {
                rover::MANUAL => FlightMode::Manual,
                rover::ACRO => FlightMode::Stabilized,
                rover::STEERING => FlightMode::AltHold,
                rover::HOLD => FlightMode::Hold,
                rover::LOITER | rover::FOLLOW => FlightMode::PosHold,
                rover::AUTO => FlightMode::Mission,
                rover::RTL | rover::SMART_RTL => FlightMode::ReturnToLaunch,
                rover::GUIDED => FlightMode::Guided,
                _ => return None,
            }),
            VehicleKind::FixedWing => Some(match number {
                plane::MANUAL => FlightMode::Manual,
                plane::STABILIZE | plane::FBWA => FlightMode::Stabilized,
                plane::FBWB => FlightMode::AltHold,
                plane::CRUISE => FlightMode::PosHold,
                plane::AUTO => FlightMode::Mission,
                plane::RTL => FlightMode::ReturnToLaunch,
                plane::LOITER | plane::CIRCLE => FlightMode::Hold,
                plane::TAKEOFF => FlightMode::Takeoff,
                plane::GUIDED => FlightMode::Guided,
                _ => return None,
            }),
        }
    }
}
