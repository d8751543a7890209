//! Tests of the wind: the steady wind and its schedule, the gusts, the
//! turbulence and the checks of the `[env]` keys.

use super::*;
use crate::env::turbulence::TurbulencePreset;

fn turbulent(preset: TurbulencePreset) -> WindConfig {
    WindConfig {
        turbulence: Some(TurbulenceConfig {
            preset: Some(preset),
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// The pooled standard deviation, m/s, and the integral of the pooled
/// normalised autocorrelation up to its first zero crossing, s, of
/// records `xs` sampled every `dt_s`.
fn std_and_integral_time(xs: &[Vec<Real>], dt_s: Real) -> (Real, Real) {
    let ds: Vec<Vec<Real>> = xs
        .iter()
        .map(|x| {
            let mean = x.iter().sum::<Real>() / x.len() as Real;
            x.iter().map(|v| v - mean).collect()
        })
        .collect();
    let total: usize = ds.iter().map(Vec::len).sum();
    let cov = |k: usize| {
        ds.iter()
            .map(|d| {
                d[..d.len() - k]
                    .iter()
                    .zip(&d[k..])
                    .map(|(a, b)| a * b)
                    .sum::<Real>()
            })
            .sum::<Real>()
            / total as Real
    };
    let var = cov(0);
    let mut integral = 0.0;
    let mut prev = 1.0;
    for k in 1..ds[0].len() / 2 {
        let r = cov(k) / var;
        if r <= 0.0 {
            // Up to the crossing, linearly.
            integral += 0.5 * prev * dt_s * prev / (prev - r);
            break;
        }
        integral += 0.5 * (prev + r) * dt_s;
        prev = r;
    }
    (var.sqrt(), integral)
}

/// ∫₀^{2L} (1 − ξ/(2L)) e^{−ξ/L} dξ / L: the Dryden v/w autocorrelation
/// integrated to its zero at ξ = 2L (to infinity it would be 1/2).
fn vw_integral_to_zero() -> Real {
    0.5 + 0.5 * (-2.0 as Real).exp()
}

#[test]
fn dryden_turbulence_has_the_sigma_and_length_of_the_standard() {
    let cfg = turbulent(TurbulencePreset::Moderate);
    let (dt, v, h) = (0.01, 20.0, 50.0);
    let scales = cfg.turbulence.as_ref().unwrap().scales(h);
    let seed = 11;
    let mut series = [Vec::new(), Vec::new(), Vec::new()];
    // 8 agents × 5000 s at 100 Hz (40 000 s, 4000 times T_u = L_u/V);
    // the autocorrelation from every 10th sample.
    for agent in 0..8 {
        let mut g = Gusts::new(seed, agent);
        let mut rec = [Vec::new(), Vec::new(), Vec::new()];
        for k in 0..500_000 {
            let x = g.step_at(&cfg, Real::from(k) * dt, dt, h, v);
            if k % 10 == 0 {
                for (i, r) in rec.iter_mut().enumerate() {
                    r.push(x[i]);
                }
            }
        }
        for (s, r) in series.iter_mut().zip(rec) {
            s.push(r);
        }
    }
    let expect_time = [
        scales.length_m[0] / v,
        scales.length_m[1] / v * vw_integral_to_zero(),
        scales.length_m[2] / v * vw_integral_to_zero(),
    ];
    for (i, rec) in series.iter().enumerate() {
        let (std, time) = std_and_integral_time(rec, 10.0 * dt);
        let s_ratio = std / scales.sigma_mps[i];
        let l_ratio = time / expect_time[i];
        eprintln!("axis {i}: σ ratio {s_ratio:.3}, L ratio {l_ratio:.3}");
        assert!((s_ratio - 1.0).abs() < 0.1, "axis {i}: σ ratio {s_ratio}");
        assert!((l_ratio - 1.0).abs() < 0.2, "axis {i}: L ratio {l_ratio}");
    }
}

#[test]
fn gusts_have_the_configured_spread_and_repeat_with_the_seed() {
    let cfg = WindConfig {
        wind_ned_mps: [1.0, 0.0, 0.0],
        gust_std_mps: 2.0,
        gust_tau_s: 0.5,
        ..Default::default()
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

#[test]
fn step_at_with_only_the_old_keys_is_step_to_the_bit() {
    let cfg = WindConfig {
        wind_ned_mps: [1.5, -0.25, 0.1],
        gust_std_mps: 1.2,
        gust_tau_s: 0.7,
        ..Default::default()
    };
    let mut old = Gusts::new(5, 2);
    let mut new = Gusts::new(5, 2);
    for k in 0..10_000 {
        let a = old.step(&cfg, 0.004);
        let b = new.step_at(&cfg, Real::from(k) * 0.004, 0.004, 30.0, 12.0);
        assert_eq!(a.map(Real::to_bits), b.map(Real::to_bits), "step {k}");
    }
    // The same draws: the two generators are at the same place.
    assert_eq!(old.rng, new.rng);
    // Steady only: no draws at all, the mean itself.
    let steady = WindConfig {
        gust_std_mps: 0.0,
        ..cfg
    };
    let before = new.rng.clone();
    assert_eq!(
        new.step_at(&steady, 1.0, 0.01, 0.0, 0.0),
        Vector3::new(1.5, -0.25, 0.1)
    );
    assert_eq!(new.rng, before);
}

#[test]
fn turbulence_repeats_with_the_seed_and_differs_between_seeds_and_agents() {
    let cfg = turbulent(TurbulencePreset::Light);
    let run = |seed, index| {
        let mut g = Gusts::new(seed, index);
        (0..500)
            .map(|k| g.step_at(&cfg, Real::from(k) * 0.01, 0.01, 20.0, 15.0))
            .collect::<Vec<_>>()
    };
    let a = run(3, 1);
    assert_eq!(a, run(3, 1));
    assert_ne!(a, run(4, 1));
    assert_ne!(a, run(3, 2));
    assert!(
        a.iter()
            .all(|w| w.iter().all(|x| x.is_finite() && *x != 0.0))
    );
}

#[test]
fn turbulence_leaves_the_first_order_gusts_as_they_were() {
    let old = WindConfig {
        gust_std_mps: 1.0,
        ..Default::default()
    };
    let both = WindConfig {
        turbulence: turbulent(TurbulencePreset::Severe).turbulence,
        ..old.clone()
    };
    let (mut a, mut b) = (Gusts::new(9, 0), Gusts::new(9, 0));
    for k in 0..100 {
        let t = Real::from(k) * 0.01;
        a.step_at(&old, t, 0.01, 10.0, 5.0);
        b.step_at(&both, t, 0.01, 10.0, 5.0);
        assert_eq!(a.gust_ned_mps, b.gust_ned_mps);
    }
}

#[test]
fn turbulence_u_is_along_the_mean_wind() {
    // Wind from the south-west (blowing north-east), σ_u ≫ σ_v.
    let cfg = WindConfig {
        wind_speed_mps: 10.0,
        wind_from_deg: 225.0,
        turbulence: Some(TurbulenceConfig {
            sigma_mps: Some([3.0, 0.3, 0.5]),
            length_m: Some([20.0, 20.0, 20.0]),
            ..Default::default()
        }),
        ..Default::default()
    };
    let steady = cfg.initial_ned_mps();
    assert!((steady - Vector3::new(7.0711, 7.0711, 0.0)).norm() < 1e-3);
    let mut g = Gusts::new(1, 0);
    let (mut along, mut across, mut down) = (0.0, 0.0, 0.0);
    let n = 100_000;
    let axis = steady / steady.norm();
    for k in 0..n {
        let d = g.step_at(&cfg, Real::from(k) * 0.05, 0.05, 100.0, 0.0) - steady;
        along += d.dot(&axis).powi(2);
        across += (d.x * -axis.y + d.y * axis.x).powi(2);
        down += d.z * d.z;
    }
    let std = |s: Real| (s / Real::from(n)).sqrt();
    assert!((std(along) - 3.0).abs() < 0.15, "along {}", std(along));
    assert!((std(across) - 0.3).abs() < 0.015, "across {}", std(across));
    assert!((std(down) - 0.5).abs() < 0.025, "down {}", std(down));
}

#[test]
fn the_polar_wind_blows_from_where_it_says() {
    let east = polar_ned_mps(5.0, 90.0, 1.0);
    assert!((east - Vector3::new(0.0, -5.0, 1.0)).norm() < 1e-12);
    let north = polar_ned_mps(5.0, 0.0, 0.0);
    assert!((north - Vector3::new(-5.0, 0.0, 0.0)).norm() < 1e-12);
    let cfg = WindConfig {
        wind_ned_mps: [1.0, 0.0, 0.0],
        wind_speed_mps: 5.0,
        wind_from_deg: 360.0,
        ..Default::default()
    };
    assert!((cfg.steady_ned_mps(0.0) - Vector3::new(-4.0, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn a_schedule_change_reaches_63_percent_after_tau() {
    let cfg = WindConfig {
        wind_ned_mps: [2.0, 0.0, 0.0],
        schedule: vec![
            WindChange {
                t_s: 10.0,
                speed_mps: 12.0,
                from_deg: 180.0, // towards north: +12 m/s north
                down_mps: 0.0,
                tau_s: 4.0,
            },
            WindChange {
                t_s: 100.0,
                speed_mps: 3.0,
                from_deg: 270.0, // towards east
                down_mps: -1.0,
                tau_s: 0.0,
            },
        ],
        ..Default::default()
    };
    let mut g = Gusts::new(0, 0);
    let dt = 0.004;
    let mut at_tau = None;
    for k in 0..30_000 {
        let t = Real::from(k) * dt;
        let w = g.step_at(&cfg, t, dt, 10.0, 0.0);
        // The cached schedule is the stateless one.
        assert_eq!(w, cfg.steady_ned_mps(t), "t {t}");
        if t < 10.0 {
            assert_eq!(w, Vector3::new(2.0, 0.0, 0.0));
        }
        if k == 3500 {
            at_tau = Some(w);
        }
        if t >= 100.0 {
            assert!(
                (w - Vector3::new(0.0, 3.0, -1.0)).norm() < 1e-12,
                "t {t}: {w}"
            );
        }
    }
    // t = 14 s = 10 s + τ: 1 − 1/e of the way from 2 to 12.
    let frac = (at_tau.unwrap().x - 2.0) / 10.0;
    assert!((frac - 0.632).abs() < 0.001, "{frac}");
    // Time going back restarts the schedule.
    assert_eq!(
        g.step_at(&cfg, 5.0, dt, 10.0, 0.0),
        Vector3::new(2.0, 0.0, 0.0)
    );
    assert_eq!(g.steady_ned_mps(&cfg, 14.0), at_tau.unwrap());
}

#[test]
fn a_one_cosine_gust_peaks_at_its_amplitude_mid_way() {
    let gust = DiscreteGust {
        t_s: 3.0,
        duration_s: 2.0,
        amplitude_ned_mps: [4.0, -2.0, 1.0],
    };
    assert_eq!(gust.at(2.999), Vector3::zeros());
    assert_eq!(gust.at(5.001), Vector3::zeros());
    assert!(gust.at(3.0).norm() < 1e-12);
    assert!((gust.at(4.0) - Vector3::new(4.0, -2.0, 1.0)).norm() < 1e-12);
    assert!((gust.at(3.5) - Vector3::new(2.0, -1.0, 0.5)).norm() < 1e-12);
    let cfg = WindConfig {
        wind_ned_mps: [0.0, 1.0, 0.0],
        gusts: vec![gust, gust],
        ..Default::default()
    };
    let mut g = Gusts::new(0, 0);
    let peak = (0..1500)
        .map(|k| g.step_at(&cfg, Real::from(k) * 0.004, 0.004, 0.0, 0.0).x)
        .fold(0.0, Real::max);
    assert!((peak - 8.0).abs() < 1e-9, "two gusts add: {peak}");
    assert!((g.step_at(&cfg, 4.0, 0.004, 0.0, 0.0) - Vector3::new(8.0, -3.0, 2.0)).norm() < 1e-12);
}

#[test]
fn calm_is_only_no_wind_at_all() {
    assert!(WindConfig::default().is_calm());
    let not = [
        WindConfig {
            wind_ned_mps: [0.0, 0.0, 0.1],
            ..Default::default()
        },
        WindConfig {
            wind_speed_mps: 1.0,
            ..Default::default()
        },
        WindConfig {
            gust_std_mps: 0.1,
            ..Default::default()
        },
        turbulent(TurbulencePreset::Light),
        WindConfig {
            gusts: vec![DiscreteGust {
                t_s: 1.0,
                duration_s: 1.0,
                amplitude_ned_mps: [1.0, 0.0, 0.0],
            }],
            ..Default::default()
        },
    ];
    assert!(not.iter().all(|c| !c.is_calm()));
    let zero_sigma = WindConfig {
        turbulence: Some(TurbulenceConfig {
            sigma_mps: Some([0.0; 3]),
            ..Default::default()
        }),
        ..Default::default()
    };
    assert!(zero_sigma.is_calm());
}

#[test]
fn check_names_the_key_that_is_out_of_range() {
    let key = failing_key;
    let change = |t_s| WindChange {
        t_s,
        speed_mps: 1.0,
        from_deg: 0.0,
        down_mps: 0.0,
        tau_s: 0.0,
    };
    assert_eq!(WindConfig::default().check(&Checker::new("env")), Ok(()));
    assert_eq!(
        key(WindConfig {
            wind_ned_mps: [0.0, 101.0, 0.0],
            ..Default::default()
        }),
        "env.wind_ned_mps[1]"
    );
    assert_eq!(
        key(WindConfig {
            wind_from_deg: 361.0,
            ..Default::default()
        }),
        "env.wind_from_deg"
    );
    assert_eq!(
        key(WindConfig {
            wind_speed_mps: -1.0,
            ..Default::default()
        }),
        "env.wind_speed_mps"
    );
    assert_eq!(
        key(WindConfig {
            gust_tau_s: 0.0,
            ..Default::default()
        }),
        "env.gust_tau_s"
    );
    assert_eq!(
        key(WindConfig {
            schedule: vec![change(1.0), change(2.0), change(3.0), change(2.5)],
            ..Default::default()
        }),
        "env.schedule[3].t_s"
    );
    let mut bad = change(1.0);
    bad.tau_s = Real::NAN;
    assert_eq!(
        key(WindConfig {
            schedule: vec![bad],
            ..Default::default()
        }),
        "env.schedule[0].tau_s"
    );
    assert_eq!(
        key(WindConfig {
            schedule: vec![change(0.0); MAX_SCHEDULE + 1],
            ..Default::default()
        }),
        "env.schedule"
    );
}

/// The key of the first failure of `cfg` under `env`.
fn failing_key(cfg: WindConfig) -> String {
    cfg.check(&Checker::new("env")).unwrap_err().key
}

#[test]
fn check_names_the_turbulence_key_that_is_out_of_range() {
    let key = failing_key;
    let turb = |t: TurbulenceConfig| WindConfig {
        turbulence: Some(t),
        ..Default::default()
    };
    assert_eq!(key(turb(TurbulenceConfig::default())), "env.turbulence");
    assert_eq!(
        key(turb(TurbulenceConfig {
            preset: Some(TurbulencePreset::Light),
            w20_mps: Some(5.0),
            ..Default::default()
        })),
        "env.turbulence"
    );
    assert_eq!(
        key(turb(TurbulenceConfig {
            sigma_mps: Some([1.0, 51.0, 1.0]),
            ..Default::default()
        })),
        "env.turbulence.sigma_mps[1]"
    );
    assert_eq!(
        key(turb(TurbulenceConfig {
            w20_mps: Some(10.0),
            length_m: Some([100.0, 100.0, 0.5]),
            ..Default::default()
        })),
        "env.turbulence.length_m[2]"
    );
}

#[test]
fn check_names_the_gust_key_that_is_out_of_range() {
    let key = failing_key;
    let gust = DiscreteGust {
        t_s: 1.0,
        duration_s: 1.0,
        amplitude_ned_mps: [1.0, 0.0, 0.0],
    };
    assert_eq!(
        key(WindConfig {
            gusts: vec![
                gust,
                DiscreteGust {
                    duration_s: 0.0,
                    ..gust
                }
            ],
            ..Default::default()
        }),
        "env.gusts[1].duration_s"
    );
    assert_eq!(
        key(WindConfig {
            gusts: vec![DiscreteGust {
                amplitude_ned_mps: [0.0, 0.0, -100.5],
                ..gust
            }],
            ..Default::default()
        }),
        "env.gusts[0].amplitude_ned_mps[2]"
    );
    assert_eq!(
        key(WindConfig {
            gusts: vec![gust; MAX_GUSTS + 1],
            ..Default::default()
        }),
        "env.gusts"
    );
}
