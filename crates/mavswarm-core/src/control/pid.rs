//! A discrete SISO PID with anti-windup and output limits.

use crate::math::Real;

/// Gains and limits of a [`Pid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Proportional gain.
    pub kp: Real,
    /// Integral gain, per second.
    pub ki: Real,
    /// Derivative gain, seconds (acts on the measurement, not the error, so
    /// setpoint steps do not kick).
    pub kd: Real,
    /// The integral term never exceeds this magnitude (anti-windup).
    pub i_limit: Real,
    /// The output is clamped to ±this.
    pub out_limit: Real,
}

/// A discrete PID controller with conditional integration: the integrator
/// stops when the output saturates in the direction of the error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    /// Gains and limits.
    pub gains: PidGains,
    integral: Real,
    last_meas: Option<Real>,
}

impl Pid {
    /// A controller with zero state.
    pub fn new(gains: PidGains) -> Self {
        Self {
            gains,
            integral: 0.0,
            last_meas: None,
        }
    }

    /// Clears the integrator and the derivative memory.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.last_meas = None;
    }

    /// The current integral term.
    pub fn integral(&self) -> Real {
        self.integral
    }

    /// One update over `dt_s` with the given setpoint and measurement, plus
    /// a feed-forward term added before the output clamp.
    #[inline(always)]
    pub fn update(&mut self, setpoint: Real, meas: Real, feedforward: Real, dt_s: Real) -> Real {
        let g = self.gains;
        let err = setpoint - meas;
        let d = match self.last_meas {
            Some(prev) if dt_s > 0.0 && g.kd != 0.0 => -(meas - prev) / dt_s,
            _ => 0.0,
        };
        self.last_meas = Some(meas);
        let unsat = g.kp * err + self.integral + g.kd * d + feedforward;
        let out = unsat.clamp(-g.out_limit, g.out_limit);
        let saturated_same_way = (unsat != out) && (err * unsat > 0.0);
        if !saturated_same_way {
            self.integral = (self.integral + g.ki * err * dt_s).clamp(-g.i_limit, g.i_limit);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrator_is_bounded_when_output_saturates() {
        let mut pid = Pid::new(PidGains {
            kp: 1.0,
            ki: 10.0,
            kd: 0.0,
            i_limit: 100.0,
            out_limit: 1.0,
        });
        for _ in 0..10_000 {
            pid.update(100.0, 0.0, 0.0, 0.01);
        }
        assert!(pid.integral() < 1.0 + 1e-9, "{}", pid.integral());
    }
}
