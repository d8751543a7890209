//! The battery of a vehicle: a LiPo pack of `cells` in series with an
//! internal resistance, drained by the power its propulsion and avionics
//! draw.
//!
//! Model, per step of `dt`:
//!
//! ```text
//! P      = P_shaft / η + P_avionics        electrical load, W
//! E_oc   = n · ocv(soc)                    open-circuit voltage, V
//! V · I  = P,  V = E_oc − I R              so I = (E_oc − √(E_oc² − 4 R P)) / 2R
//! soc   −= I dt / (3600 C)                 C: capacity, Ah
//! ```
//!
//! so the terminal voltage falls under load by `I R` and recovers at rest.
//! A load beyond what the pack can deliver (P > E_oc² / 4R) is capped at
//! that maximum (I = E_oc / 2R). `ocv` is a piecewise-linear LiPo cell
//! curve ([`OCV_CELL_V`]: 4.20 V full, 3.84 V at half, a knee below 10 %,
//! 3.27 V empty). An empty pack keeps powering the vehicle (no brown-out
//! is modelled); the failsafes act long before.
//!
//! The state of charge is the truth; what the autopilot sees is the
//! [`Battery::reading`], which a fault ([`BatteryFault`]) can falsify.

use crate::math::Real;
use crate::params::battery::BatteryParams;

/// Open-circuit voltage of one LiPo cell at state of charge 0, 0.05, …,
/// 1.0, V (a typical resting-voltage table of hobby LiPo packs).
pub const OCV_CELL_V: [Real; 21] = [
    3.27, 3.61, 3.69, 3.71, 3.73, 3.75, 3.77, 3.79, 3.80, 3.82, 3.84, 3.85, 3.87, 3.91, 3.95, 3.98,
    4.02, 4.08, 4.11, 4.15, 4.20,
];

/// The fixed cell voltage reported when the pack does not drain
/// (`drain = false`), V: earlier versions' constant 16.2 V on 4 cells.
pub const FIXED_CELL_V: Real = 4.05;

/// Time constant of the current average the time remaining is estimated
/// from, s.
pub const CURRENT_AVERAGE_TAU_S: Real = 10.0;

/// How often the pack's state is advanced, Hz: every physics tick only adds
/// its shaft energy ([`Battery::accumulate`]), and the pack steps with the
/// mean power of the interval (the energy drawn is the same; voltage and
/// current are those of the interval's mean load). Faster than any
/// battery telemetry or failsafe needs.
pub const BATTERY_RATE_HZ: Real = 50.0;

/// The open-circuit voltage of one cell at state of charge `soc` (clamped
/// to 0..1), V.
pub fn ocv_cell_v(soc: Real) -> Real {
    let n = (OCV_CELL_V.len() - 1) as Real;
    let x = soc.clamp(0.0, 1.0) * n;
    // x >= 0: truncation is the floor (without a libm call).
    let i = (x as usize).min(OCV_CELL_V.len() - 2);
    let f = x - i as Real;
    OCV_CELL_V[i] + f * (OCV_CELL_V[i + 1] - OCV_CELL_V[i])
}

/// A battery monitor fault (for MAV_CMD_INJECT_FAILURE, unit battery).
/// The pack itself is unaffected; only what the autopilot reads changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BatteryFault {
    /// The monitor reads nothing (PX4's simulated battery failure): 0 V,
    /// 0 A, 0 % remaining, so the autopilot sees an empty battery and its
    /// emergency level.
    Off,
    /// The monitor reports this state of charge (0..1) and its resting
    /// voltage whatever the truth (a wrong or garbage gauge).
    Wrong {
        /// The state of charge reported, 0..1.
        reported_soc: Real,
    },
}

/// What the battery monitor reports (the autopilot acts on this).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryReading {
    /// Terminal voltage, V.
    pub voltage_v: Real,
    /// Voltage of each cell, V.
    pub cell_v: Real,
    /// Number of cells.
    pub cells: u32,
    /// Current drawn, A.
    pub current_a: Real,
    /// Charge consumed since the start, mAh.
    pub consumed_mah: Real,
    /// Energy consumed since the start, J.
    pub energy_j: Real,
    /// Remaining fraction, 0..1.
    pub remaining: Real,
    /// Remaining charge, mAh.
    pub remaining_mah: Real,
    /// Resting (open-circuit) voltage, V (what ArduPilot's resting
    /// estimate compares with BATT_LOW_VOLT).
    pub resting_v: Real,
    /// Time remaining at the recent average current, s (None while the
    /// current is negligible).
    pub time_remaining_s: Option<Real>,
    /// True when a fault falsifies the reading.
    pub faulty: bool,
}

/// A vehicle's battery: its pack and state.
#[derive(Debug, Clone, PartialEq)]
pub struct Battery {
    /// The pack.
    pub pack: BatteryParams,
    soc: Real,
    current_a: Real,
    voltage_v: Real,
    consumed_mah: Real,
    energy_j: Real,
    current_avg_a: Real,
    fault: Option<BatteryFault>,
    /// Shaft energy of the ticks since the last step, J.
    pending_shaft_j: Real,
    /// Time since the last step, s.
    pending_s: Real,
    /// True once the pack stepped (the first tick steps it at once, so the
    /// load's sag shows from the start).
    stepped: bool,
}

impl Battery {
    /// A pack at state of charge `soc` (clamped to 0..1), at rest.
    pub fn new(pack: BatteryParams, soc: Real) -> Self {
        let mut b = Self {
            pack,
            soc: if soc.is_finite() {
                soc.clamp(0.0, 1.0)
            } else {
                1.0
            },
            current_a: 0.0,
            voltage_v: 0.0,
            consumed_mah: 0.0,
            energy_j: 0.0,
            current_avg_a: 0.0,
            fault: None,
            pending_shaft_j: 0.0,
            pending_s: 0.0,
            stepped: false,
        };
        b.voltage_v = b.open_circuit_v();
        b
    }

    /// State of charge, 0..1 (the truth).
    pub fn soc(&self) -> Real {
        self.soc
    }

    /// Sets the state of charge (clamped to 0..1; a value that is not
    /// finite is ignored). Returns the value in force.
    pub fn set_soc(&mut self, soc: Real) -> Real {
        if soc.is_finite() {
            self.soc = soc.clamp(0.0, 1.0);
            self.voltage_v = self.open_circuit_v() - self.current_a * self.resistance_ohm();
        }
        self.soc
    }

    /// Terminal voltage under the present load, V (the truth).
    pub fn voltage_v(&self) -> Real {
        self.voltage_v
    }

    /// Current drawn, A (the truth).
    pub fn current_a(&self) -> Real {
        self.current_a
    }

    /// Electrical power drawn from the pack now, W: terminal voltage ×
    /// current (the truth).
    pub fn power_w(&self) -> Real {
        self.voltage_v * self.current_a
    }

    /// Charge drawn since the start (or the last reset), mAh (the truth;
    /// stays 0 when the pack does not drain).
    pub fn consumed_mah(&self) -> Real {
        self.consumed_mah
    }

    /// Energy drawn since the start, J (the truth; stays 0 when the pack
    /// does not drain).
    pub fn energy_j(&self) -> Real {
        self.energy_j
    }

    /// The fault in force, if any.
    pub fn fault(&self) -> Option<BatteryFault> {
        self.fault
    }

    /// Sets or clears a monitor fault. A `Wrong` state of charge outside
    /// 0..1 is clamped.
    pub fn set_fault(&mut self, fault: Option<BatteryFault>) {
        self.fault = fault.map(|f| match f {
            BatteryFault::Wrong { reported_soc } => BatteryFault::Wrong {
                reported_soc: if reported_soc.is_finite() {
                    reported_soc.clamp(0.0, 1.0)
                } else {
                    0.0
                },
            },
            f => f,
        });
    }

    fn resistance_ohm(&self) -> Real {
        if self.pack.drain {
            self.pack.internal_resistance_ohm
        } else {
            0.0
        }
    }

    /// Open-circuit voltage of the pack now, V.
    pub fn open_circuit_v(&self) -> Real {
        let cell = if self.pack.drain {
            ocv_cell_v(self.soc)
        } else {
            FIXED_CELL_V
        };
        Real::from(self.pack.cells) * cell
    }

    /// The electrical load of a shaft power, W: `shaft / η + avionics`.
    pub fn load_w(&self, shaft_power_w: Real) -> Real {
        let shaft = if shaft_power_w.is_finite() {
            shaft_power_w.max(0.0)
        } else {
            0.0
        };
        shaft / self.pack.propulsion_efficiency + self.pack.avionics_w
    }

    /// Draws the load of `shaft_power_w` for `dt_s`: current, voltage,
    /// and (when the pack drains) charge and energy.
    pub fn step(&mut self, shaft_power_w: Real, dt_s: Real) {
        let p = self.load_w(shaft_power_w);
        let e = self.open_circuit_v();
        let r = self.resistance_ohm();
        let i = if r <= 0.0 {
            p / e.max(1e-3)
        } else {
            let disc = e * e - 4.0 * r * p;
            if disc <= 0.0 {
                e / (2.0 * r)
            } else {
                (e - disc.sqrt()) / (2.0 * r)
            }
        };
        self.current_a = i;
        self.voltage_v = e - i * r;
        let dt = if dt_s.is_finite() { dt_s.max(0.0) } else { 0.0 };
        let k = (dt / CURRENT_AVERAGE_TAU_S).min(1.0);
        self.current_avg_a += k * (i - self.current_avg_a);
        if self.pack.drain {
            let ah = i * dt / 3600.0;
            self.soc = (self.soc - ah / (self.pack.capacity_mah / 1000.0)).max(0.0);
            self.consumed_mah += ah * 1000.0;
            self.energy_j += self.voltage_v * i * dt;
        }
    }

    /// Adds one physics tick of `dt_s` at `shaft_power_w`; once
    /// 1/[`BATTERY_RATE_HZ`] has passed, steps the pack with the mean shaft
    /// power of the interval ([`Battery::step`]) and returns true.
    pub fn accumulate(&mut self, shaft_power_w: Real, dt_s: Real) -> bool {
        let p = if shaft_power_w.is_finite() {
            shaft_power_w.max(0.0)
        } else {
            0.0
        };
        let dt = if dt_s.is_finite() { dt_s.max(0.0) } else { 0.0 };
        self.pending_shaft_j += p * dt;
        self.pending_s += dt;
        // Within a nanosecond: five ticks of 4 ms make 20 ms. The first
        // tick steps at once.
        if self.stepped && self.pending_s + 1e-9 < 1.0 / BATTERY_RATE_HZ {
            return false;
        }
        self.stepped = true;
        let (energy, span) = (self.pending_shaft_j, self.pending_s);
        self.pending_shaft_j = 0.0;
        self.pending_s = 0.0;
        self.step(if span > 0.0 { energy / span } else { p }, span);
        true
    }

    /// What the monitor reports now (with the fault, if any).
    pub fn reading(&self) -> BatteryReading {
        let cells = self.pack.cells;
        let n = Real::from(cells);
        let cap = self.pack.capacity_mah;
        let truth = |soc: Real, v: Real, i: Real| {
            let remaining_mah = soc * cap;
            BatteryReading {
                voltage_v: v,
                cell_v: v / n,
                cells,
                current_a: i,
                consumed_mah: self.consumed_mah,
                energy_j: self.energy_j,
                remaining: soc,
                remaining_mah,
                resting_v: if self.pack.drain {
                    n * ocv_cell_v(soc)
                } else {
                    n * FIXED_CELL_V
                },
                time_remaining_s: (self.current_avg_a > 0.05)
                    .then(|| remaining_mah / 1000.0 / self.current_avg_a * 3600.0),
                faulty: false,
            }
        };
        match self.fault {
            None => truth(self.soc, self.voltage_v, self.current_a),
            Some(BatteryFault::Off) => BatteryReading {
                voltage_v: 0.0,
                cell_v: 0.0,
                current_a: 0.0,
                remaining: 0.0,
                remaining_mah: 0.0,
                resting_v: 0.0,
                time_remaining_s: Some(0.0),
                faulty: true,
                ..truth(0.0, 0.0, 0.0)
            },
            Some(BatteryFault::Wrong { reported_soc }) => {
                let v = n * ocv_cell_v(reported_soc);
                BatteryReading {
                    faulty: true,
                    resting_v: v,
                    ..truth(reported_soc, v, self.current_a)
                }
            }
        }
    }
}

/// The battery levels, from healthy to empty (MAV_BATTERY_CHARGE_STATE
/// OK, LOW, CRITICAL, EMERGENCY).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub enum BatteryLevel {
    /// Above every threshold.
    #[default]
    Ok,
    /// At or below the low threshold.
    Low,
    /// At or below the critical threshold.
    Critical,
    /// At or below the emergency threshold.
    Emergency,
}

impl BatteryLevel {
    /// A lower-case name (`ok`, `low`, `critical`, `emergency`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Low => "low",
            Self::Critical => "critical",
            Self::Emergency => "emergency",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ocv_is_monotonic_and_spans_the_lipo_range() {
        assert!((ocv_cell_v(1.0) - 4.2).abs() < 1e-12);
        assert!((ocv_cell_v(0.0) - 3.27).abs() < 1e-12);
        assert!((ocv_cell_v(0.5) - 3.84).abs() < 1e-12);
        let mut last = 0.0;
        for k in 0..=1000 {
            let v = ocv_cell_v(k as Real / 1000.0);
            assert!(v >= last);
            last = v;
        }
    }

    #[test]
    fn power_balance_holds_and_voltage_sags() {
        let mut b = Battery::new(BatteryParams::multirotor(), 0.8);
        b.step(300.0, 0.01);
        let p = b.load_w(300.0);
        assert!((b.voltage_v() * b.current_a() - p).abs() < 1e-6);
        assert!(b.voltage_v() < b.open_circuit_v());
        b.step(0.0, 0.01);
        assert!(b.voltage_v() > b.open_circuit_v() - 0.1);
    }

    #[test]
    fn no_drain_keeps_the_old_fixed_figures() {
        let pack = BatteryParams {
            drain: false,
            ..BatteryParams::multirotor()
        };
        let mut b = Battery::new(pack, 1.0);
        for _ in 0..1000 {
            b.step(400.0, 0.1);
        }
        assert_eq!(b.soc(), 1.0);
        assert!((b.voltage_v() - 16.2).abs() < 1e-9);
    }
}
