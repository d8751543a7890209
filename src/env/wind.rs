//! Wind: a steady mean plus gusts, a first-order Gauss–Markov process per
//! agent driven by a seeded generator that the world owns.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

use crate::math::{Real, Vector3};

/// The wind of a scenario (`[env]` table).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindConfig {
    /// Steady wind, NED, m/s (the direction it blows *towards*).
    pub wind_ned_mps: [Real; 3],
    /// Standard deviation of the gusts per axis, m/s (0: steady wind only).
    pub gust_std_mps: Real,
    /// Correlation time of the gusts, s.
    pub gust_tau_s: Real,
}

impl Default for WindConfig {
    fn default() -> Self {
        Self {
            wind_ned_mps: [0.0; 3],
            gust_std_mps: 0.0,
            gust_tau_s: 2.0,
        }
    }
}

/// The gust state of one agent with its own random stream.
#[derive(Debug, Clone)]
pub struct Gusts {
    rng: ChaCha8Rng,
    gust_ned_mps: Vector3,
}

impl Gusts {
    /// The gusts of agent `index` in a world seeded with `seed`: every agent
    /// has its own stream, so results do not depend on stepping order.
    pub fn new(seed: u64, index: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index as u64);
        Self {
            rng,
            gust_ned_mps: Vector3::zeros(),
        }
    }

    /// Advances the gusts by `dt_s` and returns the wind, NED, m/s.
    pub fn step(&mut self, cfg: &WindConfig, dt_s: Real) -> Vector3 {
        let mean = Vector3::from(cfg.wind_ned_mps);
        if cfg.gust_std_mps <= 0.0 {
            return mean;
        }
        let a = (-dt_s / cfg.gust_tau_s.max(1e-3)).exp();
        let b = cfg.gust_std_mps * (1.0 - a * a).sqrt();
        for i in 0..3 {
            let w: Real = StandardNormal.sample(&mut self.rng);
            self.gust_ned_mps[i] = a * self.gust_ned_mps[i] + b * w;
        }
        mean + self.gust_ned_mps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gusts_have_the_configured_spread_and_repeat_with_the_seed() {
        let cfg = WindConfig {
            wind_ned_mps: [1.0, 0.0, 0.0],
            gust_std_mps: 2.0,
            gust_tau_s: 0.5,
        };
        let mut g = Gusts::new(7, 3);
        let mut again = Gusts::new(7, 3);
        let mut other = Gusts::new(7, 4);
        let (mut sum, mut sum2, n) = (0.0, 0.0, 200_000);
        let mut differs = false;
        for _ in 0..n {
            let w = g.step(&cfg, 0.01);
            assert_eq!(w, again.step(&cfg, 0.01));
            differs |= w != other.step(&cfg, 0.01);
            sum += w.y;
            sum2 += w.y * w.y;
        }
        let mean = sum / f64::from(n);
        let std = (sum2 / f64::from(n) - mean * mean).sqrt();
        assert!((std - 2.0).abs() < 0.1, "std {std}");
        assert!(differs);
    }
}
