//! The agent's battery as the edge sees it: power, charge, reading,
//! level, and the faults and charge a test or a script sets.

use super::*;

impl Agent {
    /// Shaft power the propulsion draws, W.
    #[inline]
    pub fn power_w(&self) -> Real {
        self.body.power_w()
    }

    /// The battery (the truth: state of charge, voltage, current).
    #[inline]
    pub fn battery(&self) -> &crate::vehicle::battery::Battery {
        &self.core.battery
    }

    /// What the battery monitor reports (what the autopilot acts on, and
    /// what telemetry shows; a fault can falsify it).
    #[inline]
    pub fn battery_reading(&self) -> crate::vehicle::battery::BatteryReading {
        self.core.battery.reading()
    }

    /// The battery level of the reading under the failsafe thresholds.
    pub fn battery_level(&self) -> crate::vehicle::battery::BatteryLevel {
        self.core
            .config
            .battery_failsafe
            .level(&self.core.battery.reading())
    }

    /// Sets the battery's state of charge, 0..1 (the control endpoint's
    /// `PUT /vehicles/{id}/battery`). A level above those announced
    /// re-arms their warnings and actions.
    ///
    /// # Errors
    /// The value, when it is not within 0..1 (nothing changes).
    pub fn set_battery_soc(&mut self, soc: Real) -> Result<(), Real> {
        if !(0.0..=1.0).contains(&soc) {
            return Err(soc);
        }
        self.core.battery.set_soc(soc);
        self.step_battery();
        Ok(())
    }

    /// Sets or clears a battery monitor fault (the hook for
    /// MAV_CMD_INJECT_FAILURE, unit battery: OFF is
    /// [`BatteryFault::Off`](crate::vehicle::battery::BatteryFault::Off), WRONG or GARBAGE
    /// [`BatteryFault::Wrong`](crate::vehicle::battery::BatteryFault::Wrong), OK `None`). The
    /// autopilot acts on the falsified reading from the next step: Off
    /// reads empty, so the emergency level (and its action) follows.
    #[inline]
    pub fn set_battery_fault(&mut self, fault: Option<crate::vehicle::battery::BatteryFault>) {
        self.core.battery.set_fault(fault);
    }
}
