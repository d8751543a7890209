//! What every kind's params file holds beside its own sections: the
//! airframe's name, its battery pack and its navigation sensors, as one
//! struct ([`CommonParams`]) that every kind's params carry as `common`.
//!
//! The file stays flat (`name`, `[battery]` and `[sensors]` beside the
//! kind's own tables): `kind_params!` writes each kind's params struct
//! together with a private mirror of the file's layout that serde reads
//! and writes (`#[serde(from, into)]`), so unknown keys, missing keys and
//! their messages are those of one flat struct of the kind's name.

use crate::params::battery::BatteryParams;
use crate::params::sensors::SensorNoiseParams;

/// The parts of an airframe's params every kind has.
#[derive(Debug, Clone, PartialEq)]
pub struct CommonParams {
    /// A short name for the airframe (`x500`, `aerosonde`).
    pub name: String,
    /// The battery pack (`[battery]`; every key optional, the kind's
    /// default pack otherwise). Not part of the generated parameters.
    pub battery: BatteryParams,
    /// Navigation-sensor noise and timing (`[sensors]`; absent: exact).
    pub sensors: SensorNoiseParams,
}

/// A kind's params struct: `kind`, then `common` ([`CommonParams`]), then
/// the kind's own fields as given; read from and written to the flat file
/// layout (`kind`, `name`, the kind's own tables, `[battery]` over the
/// default pack the two named functions give, `[sensors]`).
///
/// ```ignore
/// kind_params! {
///     /// A ground rover.
///     pub struct RoverParams, file "file::RoverParams",
///         battery "crate::params::battery::default_rover" "crate::params::battery::de_rover",
///     {
///         /// Chassis and drive.
///         pub chassis: Chassis,
///     }
/// }
/// ```
macro_rules! kind_params {
    (
        $(#[$meta:meta])*
        pub struct $name:ident, file $file:tt, battery $default:tt $de:tt, {
            $( $(#[$fmeta:meta])* pub $field:ident: $ty:ty, )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
        #[serde(from = $file, into = $file)]
        pub struct $name {
            /// The kind, as the file spells it (`kind = "rover"`).
            pub kind: String,
            /// Name, battery and sensors.
            pub common: $crate::params::common::CommonParams,
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        /// The file's flat layout, which serde reads and writes.
        mod file {
            #[allow(unused_imports)]
            use super::*;

            #[derive(serde::Deserialize, serde::Serialize)]
            #[serde(deny_unknown_fields)]
            pub(super) struct $name {
                pub(super) kind: String,
                pub(super) name: String,
                $( $(#[$fmeta])* pub(super) $field: $ty, )*
                #[serde(default = $default, deserialize_with = $de, skip_serializing)]
                pub(super) battery: $crate::params::battery::BatteryParams,
                #[serde(
                    default,
                    skip_serializing_if = "crate::params::sensors::SensorNoiseParams::is_off"
                )]
                pub(super) sensors: $crate::params::sensors::SensorNoiseParams,
            }
        }

        impl From<file::$name> for $name {
            fn from(f: file::$name) -> Self {
                Self {
                    kind: f.kind,
                    common: $crate::params::common::CommonParams {
                        name: f.name,
                        battery: f.battery,
                        sensors: f.sensors,
                    },
                    $( $field: f.$field, )*
                }
            }
        }

        impl From<$name> for file::$name {
            fn from(p: $name) -> Self {
                Self {
                    kind: p.kind,
                    name: p.common.name,
                    $( $field: p.$field, )*
                    battery: p.common.battery,
                    sensors: p.common.sensors,
                }
            }
        }
    };
}

pub(crate) use kind_params;
