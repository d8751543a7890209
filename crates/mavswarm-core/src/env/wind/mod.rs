//! Wind: a steady mean (optionally changing on a schedule), MIL-F-8785C
//! Dryden turbulence ([`crate::env::turbulence`]), discrete 1-cosine gusts,
//! and the older first-order Gauss–Markov gusts, per agent, driven by
//! seeded generators that the world owns.
//!
//! # The `[env]` keys ([`WindConfig`], checked by [`WindConfig::check`])
//!
//! | key | range | meaning |
//! |---|---|---|
//! | `wind_ned_mps` | each −100 … 100 m/s | steady wind, NED, blowing *towards* |
//! | `wind_speed_mps` | 0 … 100 m/s | steady horizontal wind speed, added to `wind_ned_mps` |
//! | `wind_from_deg` | 0 … 360 ° | where that wind blows *from*, degrees true (meteorological) |
//! | `wind_down_mps` | −100 … 100 m/s | steady vertical wind, positive down, added to `wind_ned_mps` |
//! | `gust_std_mps` | 0 … 50 m/s | σ of the first-order gusts per NED axis |
//! | `gust_tau_s` | > 0 … 3600 s | their correlation time |
//! | `schedule[i].t_s` | 0 … 10⁷ s, non-decreasing | when the steady wind starts to change |
//! | `schedule[i].speed_mps` | 0 … 100 m/s | the new horizontal speed |
//! | `schedule[i].from_deg` | 0 … 360 ° | the new direction it blows from |
//! | `schedule[i].down_mps` | −100 … 100 m/s | the new vertical wind, positive down (default 0) |
//! | `schedule[i].tau_s` | 0 … 10⁷ s | first-order time constant of the change (default 0: a step) |
//! | `turbulence.preset` | `light`, `moderate`, `severe` | W20 = 15 / 30 / 45 kt |
//! | `turbulence.w20_mps` | 0 … 100 m/s | the wind at 20 ft instead of a preset |
//! | `turbulence.sigma_mps` | each 0 … 50 m/s | σ of u, v, w at every height instead |
//! | `turbulence.length_m` | each 1 … 10000 m | L of u, v, w at every height (optional) |
//! | `gusts[i].t_s` | 0 … 10⁷ s | start of a 1-cosine gust |
//! | `gusts[i].duration_s` | > 0 … 10⁷ s | its length |
//! | `gusts[i].amplitude_ned_mps` | each −100 … 100 m/s | its peak, NED |
//!
//! At most [`MAX_SCHEDULE`] schedule entries and [`MAX_GUSTS`] gusts.
//! Exactly one of `turbulence.preset`, `turbulence.w20_mps` and
//! `turbulence.sigma_mps` must be given when `[env.turbulence]` is.
//!
//! # The steady wind
//!
//! Before the first schedule entry it is `wind_ned_mps` plus the polar
//! wind (`wind_speed_mps` from `wind_from_deg`, `wind_down_mps` down);
//! both are zero by default, so either form alone means what it says.
//! At `schedule[i].t_s` the steady wind (whatever it is then, mid-change
//! or not) moves towards the entry's polar wind, which *replaces* all of
//! the above, as a first-order lag in NED with time constant `tau_s`
//! (0: at once): s(t) = target + (s(tᵢ) − target) e^{−(t − tᵢ)/τ}.
//!
//! # What a vehicle feels ([`Gusts::step_at`])
//!
//! steady + first-order gusts + Dryden turbulence + the 1-cosine gusts.
//! Turbulence u is along the steady horizontal wind (north when it is
//! calm, below [`CALM_MPS`]), v to its right, w down. The speed through
//! the frozen field is max(airspeed, |steady|, 1 m/s).

use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

use crate::env::turbulence::{Dryden, TurbulenceConfig};
use crate::math::{Real, Vector3};
use crate::params::check::{Checker, ParamError};
use crate::stream::LazyStream;

/// The most `schedule` entries a scenario may list.
pub const MAX_SCHEDULE: usize = 1000;
/// The most discrete `gusts` a scenario may list.
pub const MAX_GUSTS: usize = 1000;
/// The latest time a schedule entry or gust may start, s.
pub const MAX_T_S: Real = 1.0e7;
/// The largest wind speed (and each NED component), m/s.
pub const MAX_WIND_MPS: Real = 100.0;
/// The largest `gust_tau_s`, s (as the scenario has always allowed).
pub const MAX_GUST_TAU_S: Real = 3600.0;
/// The largest σ (`gust_std_mps`, `turbulence.sigma_mps`), m/s.
pub const MAX_SIGMA_MPS: Real = 50.0;
/// The range of `turbulence.length_m`, m.
pub const LENGTH_RANGE_M: (Real, Real) = (1.0, 10_000.0);
/// Below this horizontal steady speed (m/s) the turbulence axes are
/// north/east/down.
pub const CALM_MPS: Real = 0.01;
/// The stream the turbulence of agent `i` draws from is `i | TURB_STREAM`,
/// apart from every agent's gust stream `i`.
const TURB_STREAM: u64 = 1 << 63;

/// The wind of a scenario (`[env]` table); the keys and their ranges are
/// in the [module docs](self).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindConfig {
    /// Steady wind, NED, m/s (the direction it blows *towards*).
    pub wind_ned_mps: [Real; 3],
    /// Steady horizontal wind speed, m/s, added to `wind_ned_mps`.
    pub wind_speed_mps: Real,
    /// Where the `wind_speed_mps` wind blows *from*, degrees true.
    pub wind_from_deg: Real,
    /// Steady vertical wind, m/s, positive down, added to `wind_ned_mps`.
    pub wind_down_mps: Real,
    /// Standard deviation of the first-order gusts per axis, m/s (0: none).
    pub gust_std_mps: Real,
    /// Correlation time of the first-order gusts, s.
    pub gust_tau_s: Real,
    /// Changes of the steady wind, in time order.
    pub schedule: Vec<WindChange>,
    /// Dryden turbulence (none when absent).
    pub turbulence: Option<TurbulenceConfig>,
    /// Discrete 1-cosine gusts.
    pub gusts: Vec<DiscreteGust>,
}

impl Default for WindConfig {
    fn default() -> Self {
        Self {
            wind_ned_mps: [0.0; 3],
            wind_speed_mps: 0.0,
            wind_from_deg: 0.0,
            wind_down_mps: 0.0,
            gust_std_mps: 0.0,
            gust_tau_s: 2.0,
            schedule: Vec::new(),
            turbulence: None,
            gusts: Vec::new(),
        }
    }
}

/// One change of the steady wind (`[[env.schedule]]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindChange {
    /// When the change starts, s of simulated time.
    pub t_s: Real,
    /// The new horizontal speed, m/s.
    pub speed_mps: Real,
    /// Where the new wind blows from, degrees true.
    pub from_deg: Real,
    /// The new vertical wind, m/s, positive down.
    #[serde(default)]
    pub down_mps: Real,
    /// Time constant of the first-order move to the new wind, s (0: a step).
    #[serde(default)]
    pub tau_s: Real,
}

/// A discrete 1-cosine gust (`[[env.gusts]]`):
/// v(t) = A/2 (1 − cos(2π (t − t₀)/d)) for t₀ ≤ t ≤ t₀ + d, else 0.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscreteGust {
    /// Start t₀, s of simulated time.
    pub t_s: Real,
    /// Length d, s.
    pub duration_s: Real,
    /// Peak A (reached at t₀ + d/2), NED, m/s.
    pub amplitude_ned_mps: [Real; 3],
}

impl DiscreteGust {
    /// This gust's wind at time `t_s`, NED, m/s.
    pub fn at(&self, t_s: Real) -> Vector3 {
        let x = (t_s - self.t_s) / self.duration_s;
        if (0.0..=1.0).contains(&x) {
            let k = 0.5 * (1.0 - (2.0 * std::f64::consts::PI * x).cos());
            Vector3::from(self.amplitude_ned_mps) * k
        } else {
            Vector3::zeros()
        }
    }
}

/// The NED wind (m/s) of `speed_mps` blowing from `from_deg` (degrees
/// true) with `down_mps` down.
pub fn polar_ned_mps(speed_mps: Real, from_deg: Real, down_mps: Real) -> Vector3 {
    let (s, c) = from_deg.to_radians().sin_cos();
    Vector3::new(-speed_mps * c, -speed_mps * s, down_mps)
}

/// One segment of the steady wind: from `start` at `t0_s` towards
/// `target` with time constant `tau_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    t0_s: Real,
    start: Vector3,
    target: Vector3,
    tau_s: Real,
}

impl Segment {
    fn at(&self, t_s: Real) -> Vector3 {
        if self.tau_s <= 0.0 {
            return self.target;
        }
        let e = (-(t_s - self.t0_s).max(0.0) / self.tau_s).exp();
        self.target + (self.start - self.target) * e
    }

    fn after(&self, c: &WindChange) -> Self {
        Self {
            t0_s: c.t_s,
            start: self.at(c.t_s),
            target: polar_ned_mps(c.speed_mps, c.from_deg, c.down_mps),
            tau_s: c.tau_s,
        }
    }
}

impl WindConfig {
    /// The steady wind before any schedule entry, NED, m/s.
    pub fn initial_ned_mps(&self) -> Vector3 {
        let mean = Vector3::from(self.wind_ned_mps);
        if self.wind_speed_mps == 0.0 && self.wind_down_mps == 0.0 {
            mean
        } else {
            mean + polar_ned_mps(self.wind_speed_mps, self.wind_from_deg, self.wind_down_mps)
        }
    }

    fn first_segment(&self) -> Segment {
        let w = self.initial_ned_mps();
        Segment {
            t0_s: Real::NEG_INFINITY,
            start: w,
            target: w,
            tau_s: 0.0,
        }
    }

    /// The steady wind at `t_s` (with the schedule), NED, m/s. Costs one
    /// pass over the schedule; [`Gusts::step_at`] keeps its place instead.
    pub fn steady_ned_mps(&self, t_s: Real) -> Vector3 {
        let mut seg = self.first_segment();
        for c in self.schedule.iter().take_while(|c| c.t_s <= t_s) {
            seg = seg.after(c);
        }
        seg.at(t_s)
    }

    /// The Dryden turbulence when it is on (given and not calm): the one
    /// part of the wind that reads a vehicle's height and airspeed.
    pub fn active_turbulence(&self) -> Option<&TurbulenceConfig> {
        self.turbulence.as_ref().filter(|t| !t.is_calm())
    }

    /// True when there is no wind at all at any time: no steady wind, no
    /// schedule, no gusts, no turbulence; the world may skip the wind then.
    pub fn is_calm(&self) -> bool {
        self.wind_ned_mps == [0.0; 3]
            && self.wind_speed_mps == 0.0
            && self.wind_down_mps == 0.0
            && self.gust_std_mps <= 0.0
            && self.schedule.is_empty()
            && self.gusts.is_empty()
            && self.active_turbulence().is_none()
    }

    /// Range checks on every key (see the [module docs](self)), naming the
    /// first failure under `c`'s prefix (`env.schedule[3].t_s`).
    ///
    /// # Errors
    /// [`ParamError`] naming the key.
    pub fn check(&self, c: &Checker) -> Result<(), ParamError> {
        for (i, w) in self.wind_ned_mps.iter().enumerate() {
            c.within(
                &format!("wind_ned_mps[{i}]"),
                *w,
                -MAX_WIND_MPS,
                MAX_WIND_MPS,
            )?;
        }
        c.within("wind_speed_mps", self.wind_speed_mps, 0.0, MAX_WIND_MPS)?;
        c.within("wind_from_deg", self.wind_from_deg, 0.0, 360.0)?;
        c.within(
            "wind_down_mps",
            self.wind_down_mps,
            -MAX_WIND_MPS,
            MAX_WIND_MPS,
        )?;
        c.within("gust_std_mps", self.gust_std_mps, 0.0, MAX_SIGMA_MPS)?;
        c.positive("gust_tau_s", self.gust_tau_s)?;
        c.within("gust_tau_s", self.gust_tau_s, 0.0, MAX_GUST_TAU_S)?;
        self.check_schedule(c)?;
        if let Some(t) = &self.turbulence {
            check_turbulence(t, c)?;
        }
        self.check_gusts(c)
    }

    /// The `schedule` entries: at most [`MAX_SCHEDULE`], times that do
    /// not decrease, each key in range.
    fn check_schedule(&self, c: &Checker) -> Result<(), ParamError> {
        if self.schedule.len() > MAX_SCHEDULE {
            return Err(c.fail(
                "schedule",
                format!(
                    "at most {MAX_SCHEDULE} entries, got {}",
                    self.schedule.len()
                ),
            ));
        }
        let mut last = 0.0;
        for (i, s) in self.schedule.iter().enumerate() {
            let k = |f: &str| format!("schedule[{i}].{f}");
            c.within(&k("t_s"), s.t_s, 0.0, MAX_T_S)?;
            if s.t_s < last {
                return Err(c.fail(
                    &k("t_s"),
                    format!("times must not decrease: {} after {last}", s.t_s),
                ));
            }
            last = s.t_s;
            c.within(&k("speed_mps"), s.speed_mps, 0.0, MAX_WIND_MPS)?;
            c.within(&k("from_deg"), s.from_deg, 0.0, 360.0)?;
            c.within(&k("down_mps"), s.down_mps, -MAX_WIND_MPS, MAX_WIND_MPS)?;
            c.within(&k("tau_s"), s.tau_s, 0.0, MAX_T_S)?;
        }
        Ok(())
    }

    /// The `gusts`: at most [`MAX_GUSTS`], each key in range.
    fn check_gusts(&self, c: &Checker) -> Result<(), ParamError> {
        if self.gusts.len() > MAX_GUSTS {
            return Err(c.fail(
                "gusts",
                format!("at most {MAX_GUSTS} gusts, got {}", self.gusts.len()),
            ));
        }
        for (i, g) in self.gusts.iter().enumerate() {
            let k = |f: &str| format!("gusts[{i}].{f}");
            c.within(&k("t_s"), g.t_s, 0.0, MAX_T_S)?;
            c.positive(&k("duration_s"), g.duration_s)?;
            c.within(&k("duration_s"), g.duration_s, 0.0, MAX_T_S)?;
            for (j, a) in g.amplitude_ned_mps.iter().enumerate() {
                c.within(
                    &k(&format!("amplitude_ned_mps[{j}]")),
                    *a,
                    -MAX_WIND_MPS,
                    MAX_WIND_MPS,
                )?;
            }
        }
        Ok(())
    }
}

/// The `[env.turbulence]` keys: exactly one of `preset`, `w20_mps` and
/// `sigma_mps`, each in range, and the lengths in range.
fn check_turbulence(t: &TurbulenceConfig, c: &Checker) -> Result<(), ParamError> {
    let given = [
        t.preset.is_some(),
        t.w20_mps.is_some(),
        t.sigma_mps.is_some(),
    ];
    if given.iter().filter(|g| **g).count() != 1 {
        return Err(c.fail(
            "turbulence",
            "give exactly one of preset, w20_mps and sigma_mps",
        ));
    }
    if let Some(w) = t.w20_mps {
        c.within("turbulence.w20_mps", w, 0.0, MAX_WIND_MPS)?;
    }
    for (i, s) in t.sigma_mps.iter().flatten().enumerate() {
        c.within(
            &format!("turbulence.sigma_mps[{i}]"),
            *s,
            0.0,
            MAX_SIGMA_MPS,
        )?;
    }
    let (lo, hi) = LENGTH_RANGE_M;
    for (i, l) in t.length_m.iter().flatten().enumerate() {
        c.within(&format!("turbulence.length_m[{i}]"), *l, lo, hi)?;
    }
    Ok(())
}

/// The wind state of one agent with its own random streams: the
/// first-order gusts, the Dryden filters and the place in the schedule.
#[derive(Debug, Clone)]
pub struct Gusts {
    rng: LazyStream,
    gust_ned_mps: Vector3,
    turb_rng: LazyStream,
    dryden: Dryden,
    /// The current schedule segment and how many entries it has passed.
    seg: Option<(Segment, usize)>,
    /// The first-order filter's coefficients `(a, b)` and the bits of the
    /// step, time constant and standard deviation they were computed for:
    /// the same numbers every tick, so the `exp` and `sqrt` run once.
    first_order_k: Option<([u64; 3], Real, Real)>,
}

impl Gusts {
    /// The gusts of agent `index` in a world seeded with `seed`: every agent
    /// has its own streams, so results do not depend on stepping order.
    pub fn new(seed: u64, index: usize) -> Self {
        Self {
            rng: LazyStream::new(seed, index as u64),
            gust_ned_mps: Vector3::zeros(),
            turb_rng: LazyStream::new(seed, index as u64 | TURB_STREAM),
            dryden: Dryden::new(),
            seg: None,
            first_order_k: None,
        }
    }

    /// Advances the first-order gusts by `dt_s` and returns `wind_ned_mps`
    /// plus them, NED, m/s: the wind as it was before the schedule,
    /// turbulence and discrete gusts (which this ignores; see
    /// [`Gusts::step_at`]).
    pub fn step(&mut self, cfg: &WindConfig, dt_s: Real) -> Vector3 {
        let mean = Vector3::from(cfg.wind_ned_mps);
        if cfg.gust_std_mps <= 0.0 {
            return mean;
        }
        mean + self.first_order(cfg, dt_s)
    }

    fn first_order(&mut self, cfg: &WindConfig, dt_s: Real) -> Vector3 {
        let key = [
            dt_s.to_bits(),
            cfg.gust_tau_s.to_bits(),
            cfg.gust_std_mps.to_bits(),
        ];
        let (a, b) = match self.first_order_k {
            Some((k, a, b)) if k == key => (a, b),
            _ => {
                let a = (-dt_s / cfg.gust_tau_s.max(1e-3)).exp();
                let b = cfg.gust_std_mps * (1.0 - a * a).sqrt();
                self.first_order_k = Some((key, a, b));
                (a, b)
            }
        };
        let rng = self.rng.rng();
        for i in 0..3 {
            let w: Real = StandardNormal.sample(rng);
            self.gust_ned_mps[i] = a * self.gust_ned_mps[i] + b * w;
        }
        self.gust_ned_mps
    }

    /// The steady wind at `t_s` (NED, m/s), keeping the place in the
    /// schedule between calls (equal to [`WindConfig::steady_ned_mps`];
    /// restarts from the top if time goes back). Call it with the same
    /// `cfg` every time: the place kept belongs to that schedule.
    pub fn steady_ned_mps(&mut self, cfg: &WindConfig, t_s: Real) -> Vector3 {
        if cfg.schedule.is_empty() {
            return cfg.initial_ned_mps();
        }
        let (mut seg, mut passed) = match self.seg {
            Some((s, n)) if s.t0_s <= t_s && n <= cfg.schedule.len() => (s, n),
            _ => (cfg.first_segment(), 0),
        };
        while let Some(c) = cfg.schedule.get(passed).filter(|c| c.t_s <= t_s) {
            seg = seg.after(c);
            passed += 1;
        }
        self.seg = Some((seg, passed));
        seg.at(t_s)
    }

    /// Advances the wind of this agent by `dt_s` to simulated time `t_s`
    /// and returns the wind at the vehicle, NED, m/s: the steady wind
    /// (with the schedule) + the first-order gusts + Dryden turbulence at
    /// `alt_agl_m` (m above ground) for a vehicle flying at
    /// `airspeed_mps` (m/s) + the 1-cosine gusts. Only the turbulence
    /// reads `alt_agl_m` and `airspeed_mps`.
    ///
    /// With no schedule, turbulence or discrete gusts this returns, and
    /// draws, exactly what [`Gusts::step`] does. The turbulence draws from
    /// its own stream, so adding it leaves the first-order gusts as they were.
    pub fn step_at(
        &mut self,
        cfg: &WindConfig,
        t_s: Real,
        dt_s: Real,
        alt_agl_m: Real,
        airspeed_mps: Real,
    ) -> Vector3 {
        let steady = self.steady_ned_mps(cfg, t_s);
        let mut w = steady;
        if cfg.gust_std_mps > 0.0 {
            w += self.first_order(cfg, dt_s);
        }
        if let Some(t) = cfg.active_turbulence() {
            let scales = t.scales(alt_agl_m);
            let speed = airspeed_mps.max(steady.norm());
            let uvw = self.dryden.step(&scales, dt_s, speed, self.turb_rng.rng());
            let horizontal = steady.x.hypot(steady.y);
            let (c, s) = if horizontal >= CALM_MPS {
                (steady.x / horizontal, steady.y / horizontal)
            } else {
                (1.0, 0.0)
            };
            w += Vector3::new(c * uvw.x - s * uvw.y, s * uvw.x + c * uvw.y, uvw.z);
        }
        for g in &cfg.gusts {
            w += g.at(t_s);
        }
        w
    }
}

#[cfg(test)]
mod tests;
