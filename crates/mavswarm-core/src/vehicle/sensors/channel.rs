//! One sensor's channel: the fault handling around its samples (off,
//! stuck, garbage, wrong, slow, delayed, intermittent), and the random
//! draws the sensors' noise is made of.

use std::collections::VecDeque;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::{FAULT_DELAY_S, FAULT_INTERMITTENT_S, FAULT_SLOW_FACTOR, SensorFaultMode};
use crate::math::{Real, Vector3};

/// One sensor's fault handling around its samples of type `T`.
#[derive(Debug, Clone)]
pub(super) struct Channel<T> {
    pub(super) mode: SensorFaultMode,
    /// What the sensor reports now.
    pub(super) out: Option<T>,
    /// The time of the latest good (Ok, Wrong, Slow, Delayed, on) sample, s.
    pub(super) last_good_s: Option<Real>,
    /// Samples waiting out a Delayed fault: (due time, sample).
    pub(super) delayed: VecDeque<(Real, T)>,
    /// Samples a Slow fault skips before the next.
    pub(super) slow_skip: u32,
    /// Intermittent: on now, and when it switches.
    pub(super) on: bool,
    pub(super) toggle_s: Real,
}

impl<T> Default for Channel<T> {
    fn default() -> Self {
        Self {
            mode: SensorFaultMode::Ok,
            out: None,
            last_good_s: None,
            delayed: VecDeque::new(),
            slow_skip: 0,
            on: true,
            toggle_s: Real::NEG_INFINITY,
        }
    }
}

impl<T: Copy> Channel<T> {
    pub(super) fn set_mode(&mut self, mode: SensorFaultMode) {
        if mode != self.mode {
            self.mode = mode;
            self.delayed.clear();
            self.slow_skip = 0;
            self.on = true;
            self.toggle_s = Real::NEG_INFINITY;
        }
    }

    /// Feeds a new sample taken at `t`; `garbage` draws a random one and
    /// `wrong` offsets one.
    pub(super) fn feed(
        &mut self,
        t: Real,
        sample: T,
        rng: &mut ChaCha8Rng,
        garbage: impl FnOnce(&mut ChaCha8Rng) -> T,
        wrong: impl FnOnce(T) -> T,
    ) {
        use SensorFaultMode as M;
        let good = |c: &mut Self, v: T| {
            c.out = Some(v);
            c.last_good_s = Some(t);
        };
        match self.mode {
            M::Ok => good(self, sample),
            M::Off => self.out = None,
            M::Stuck => {}
            M::Garbage => self.out = Some(garbage(rng)),
            M::Wrong => good(self, wrong(sample)),
            M::Slow => {
                if self.slow_skip == 0 {
                    good(self, sample);
                    self.slow_skip = FAULT_SLOW_FACTOR as u32 - 1;
                } else {
                    self.slow_skip -= 1;
                }
            }
            M::Delayed => {
                self.delayed.push_back((t + FAULT_DELAY_S, sample));
                while let Some(&(due, v)) = self.delayed.front() {
                    if due > t + 1e-9 {
                        break;
                    }
                    self.delayed.pop_front();
                    good(self, v);
                }
            }
            M::Intermittent => {
                if t >= self.toggle_s {
                    if self.toggle_s.is_finite() {
                        self.on = !self.on;
                    }
                    let (lo, hi) = FAULT_INTERMITTENT_S;
                    self.toggle_s = t + rng.random_range(lo..hi);
                }
                if self.on {
                    good(self, sample);
                } else {
                    self.out = None;
                }
            }
        }
    }

    /// True when the sensor is healthy as an autopilot sees it: data that
    /// keeps coming (not off, stuck, or in an off spell).
    pub(super) fn healthy(&self) -> bool {
        match self.mode {
            SensorFaultMode::Off | SensorFaultMode::Stuck => false,
            SensorFaultMode::Intermittent => self.on,
            _ => true,
        }
    }
}

/// A first-order Gauss–Markov process of stationary σ `sigma` and
/// correlation time `tau_s`, advanced by `dt_s`.
pub(super) fn gauss_markov(
    x: &mut Real,
    sigma: Real,
    tau_s: Real,
    dt_s: Real,
    rng: &mut ChaCha8Rng,
) {
    if sigma == 0.0 {
        *x = 0.0;
        return;
    }
    let phi = (-dt_s / tau_s).exp();
    *x = phi * *x + sigma * (1.0 - phi * phi).sqrt() * normal(rng);
}

pub(super) fn normal(rng: &mut ChaCha8Rng) -> Real {
    rng.sample(StandardNormal)
}

/// Three normal numbers scaled by `sigma` (none drawn when it is 0).
pub(super) fn normal3(rng: &mut ChaCha8Rng, sigma: Real) -> Vector3 {
    if sigma == 0.0 {
        return Vector3::zeros();
    }
    Vector3::new(normal(rng), normal(rng), normal(rng)) * sigma
}

pub(super) fn uniform3(rng: &mut ChaCha8Rng, half: Real) -> Vector3 {
    Vector3::new(
        rng.random_range(-half..half),
        rng.random_range(-half..half),
        rng.random_range(-half..half),
    )
}
