//! The ticks between two runs of a loop slower than the physics (an
//! autopilot at its own rate, a sensor update).

use crate::math::Real;

/// `1 / (rate_hz · dt_s)` rounded, at least 1: the physics ticks between
/// two runs of a loop at `rate_hz` with a physics step of `dt_s`.
pub fn ticks_per_run(rate_hz: Real, dt_s: Real) -> u64 {
    ((1.0 / (rate_hz * dt_s)).round() as u64).max(1)
}

/// [`ticks_per_run`] remembered for the rate and step it was computed
/// for: a vehicle asks every tick, and the division and the rounding (a
/// library call on baseline x86-64) run again only when either changes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TicksPerRun(Option<(Real, Real, u64)>);

impl TicksPerRun {
    /// The ticks between two runs at `rate_hz` with steps of `dt_s`.
    #[inline]
    pub fn get(&mut self, rate_hz: Real, dt_s: Real) -> u64 {
        match self.0 {
            Some((r, dt, every))
                if r.to_bits() == rate_hz.to_bits() && dt.to_bits() == dt_s.to_bits() =>
            {
                every
            }
            _ => {
                let every = ticks_per_run(rate_hz, dt_s);
                self.0 = Some((rate_hz, dt_s, every));
                every
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn remembered_ticks_follow_the_rate_and_the_step() {
        let mut t = TicksPerRun::default();
        assert_eq!(t.get(50.0, 1.0 / 250.0), 5);
        assert_eq!(t.get(50.0, 1.0 / 250.0), 5);
        assert_eq!(t.get(25.0, 1.0 / 250.0), 10);
        assert_eq!(t.get(25.0, 1.0 / 1000.0), 40);
        // Faster than the physics: every tick.
        assert_eq!(t.get(2000.0, 1.0 / 250.0), 1);
        assert_eq!(ticks_per_run(50.0, 1.0 / 250.0), 5);
    }
}
