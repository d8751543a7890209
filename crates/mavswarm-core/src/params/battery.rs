//! The `[battery]` table of every params file: the pack a vehicle carries.
//!
//! ```toml
//! [battery]
//! capacity_mah = 5000.0          # rated capacity
//! cells = 4                      # cells in series (4S)
//! internal_resistance_ohm = 0.03 # whole pack, with wiring
//! avionics_w = 5.0               # base load: flight controller, radio, GPS
//! propulsion_efficiency = 0.75   # motors and ESCs: shaft power / electrical power
//! drain = true                   # false: always full, fixed voltage (no drain)
//! ```
//!
//! Every key is optional; a file without the table gets its kind's
//! default pack ([`BatteryParams::multirotor`] and friends). The table is
//! not served as airframe parameters (the flavors' BAT1_* / BATT_*
//! parameters show the pack); its ranges are [`crate::params::ranges::BATTERY`].

use serde::{Deserialize, Serialize};

use crate::math::Real;
use crate::params::VehicleKind;
use crate::params::check::ParamError;
use crate::params::ranges;

/// A vehicle's battery pack.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// Rated capacity, mAh.
    pub capacity_mah: Real,
    /// Cells in series (a LiPo cell: 4.2 V full, 3.7 V nominal).
    pub cells: u32,
    /// Internal resistance of the whole pack, wiring included, Ω (a
    /// healthy 5 Ah LiPo cell: 3–8 mΩ).
    pub internal_resistance_ohm: Real,
    /// Base electrical load while powered (flight controller, radio,
    /// receivers), W.
    pub avionics_w: Real,
    /// Shaft power over the electrical power the propulsion draws (motors
    /// and speed controllers), 0..1.
    pub propulsion_efficiency: Real,
    /// The pack drains when true; false keeps it at its state of charge
    /// with the fixed 4.05 V per cell of earlier versions (no sag).
    pub drain: bool,
}

impl BatteryParams {
    /// A multirotor's default: 4S 5000 mAh LiPo (x500 class).
    pub const fn multirotor() -> Self {
        Self {
            capacity_mah: 5000.0,
            cells: 4,
            internal_resistance_ohm: 0.03,
            avionics_w: 5.0,
            propulsion_efficiency: 0.75,
            drain: true,
        }
    }

    /// A fixed wing's default: 12S 10 000 mAh (the 44.4 V of the
    /// built-in plane's motor).
    pub const fn fixed_wing() -> Self {
        Self {
            capacity_mah: 10_000.0,
            cells: 12,
            internal_resistance_ohm: 0.06,
            avionics_w: 8.0,
            propulsion_efficiency: 0.8,
            drain: true,
        }
    }

    /// A rover's default: 2S 5000 mAh (1/10-scale car).
    pub const fn rover() -> Self {
        Self {
            capacity_mah: 5000.0,
            cells: 2,
            internal_resistance_ohm: 0.02,
            avionics_w: 3.0,
            propulsion_efficiency: 0.7,
            drain: true,
        }
    }

    /// A boat's default: 6S 40 000 mAh (an Otter-class twin-thruster USV,
    /// about 0.9 kWh).
    pub const fn boat() -> Self {
        Self {
            capacity_mah: 40_000.0,
            cells: 6,
            internal_resistance_ohm: 0.01,
            avionics_w: 5.0,
            propulsion_efficiency: 0.7,
            drain: true,
        }
    }

    /// Range checks (the [`ranges::BATTERY`] table), naming the key under
    /// `prefix.battery`.
    ///
    /// # Errors
    /// [`ParamError`] naming the key.
    pub fn validate(&self, kind: VehicleKind, prefix: &str) -> Result<(), ParamError> {
        #[derive(Serialize)]
        struct Wrap<'a> {
            battery: &'a BatteryParams,
        }
        ranges::check(kind, &Wrap { battery: self }, prefix)
    }
}

/// A `[battery]` table with every key optional, over a kind's default
/// pack (a table giving only `capacity_mah` keeps the kind's other values).
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialBattery {
    capacity_mah: Option<Real>,
    cells: Option<u32>,
    internal_resistance_ohm: Option<Real>,
    avionics_w: Option<Real>,
    propulsion_efficiency: Option<Real>,
    drain: Option<bool>,
}

impl PartialBattery {
    fn over(self, b: BatteryParams) -> BatteryParams {
        BatteryParams {
            capacity_mah: self.capacity_mah.unwrap_or(b.capacity_mah),
            cells: self.cells.unwrap_or(b.cells),
            internal_resistance_ohm: self
                .internal_resistance_ohm
                .unwrap_or(b.internal_resistance_ohm),
            avionics_w: self.avionics_w.unwrap_or(b.avionics_w),
            propulsion_efficiency: self
                .propulsion_efficiency
                .unwrap_or(b.propulsion_efficiency),
            drain: self.drain.unwrap_or(b.drain),
        }
    }
}

macro_rules! kind_serde {
    ($default:ident, $de:ident, $pack:ident, $what:literal) => {
        #[doc = concat!("Serde default of ", $what, "'s `[battery]`.")]
        pub fn $default() -> BatteryParams {
            BatteryParams::$pack()
        }

        #[doc = concat!("Reads ", $what, "'s `[battery]` over its default pack.")]
        ///
        /// # Errors
        /// The deserializer's, for an unknown key or a value of the wrong type.
        pub fn $de<'de, D: serde::Deserializer<'de>>(d: D) -> Result<BatteryParams, D::Error> {
            PartialBattery::deserialize(d).map(|p| p.over(BatteryParams::$pack()))
        }
    };
}

kind_serde!(
    default_multirotor,
    de_multirotor,
    multirotor,
    "a multirotor"
);
kind_serde!(
    default_fixed_wing,
    de_fixed_wing,
    fixed_wing,
    "a fixed wing"
);
kind_serde!(default_rover, de_rover, rover, "a rover");
kind_serde!(default_boat, de_boat, boat, "a boat");
