//! Tests of the link impairment model: the channel's verdicts, the
//! generator streams, outages and the cut, and the scenario plan.

use super::*;

fn ch(cfg: ChannelConfig) -> Channel {
    Channel::new(cfg, 42, channel_stream(0, LinkIndex::API, true))
}

const N: usize = 200_000;

#[test]
fn independent_loss_rate_is_within_tolerance() {
    let mut c = ch(ChannelConfig {
        loss: 0.2,
        ..Default::default()
    });
    let lost = (0..N)
        .filter(|k| c.offer(*k as f64 * 0.01, 100, false) == Verdict::Lost)
        .count();
    let rate = lost as f64 / N as f64;
    // σ of the estimate: sqrt(0.2 · 0.8 / N) ≈ 0.0009.
    assert!((rate - 0.2).abs() < 0.005, "loss rate {rate}");
}

/// Lengths of the runs of consecutive losses.
fn bursts(c: &mut Channel, n: usize) -> (usize, Vec<usize>) {
    let (mut lost, mut runs, mut run) = (0, Vec::new(), 0);
    for k in 0..n {
        if c.offer(k as f64 * 0.01, 100, false) == Verdict::Lost {
            lost += 1;
            run += 1;
        } else if run > 0 {
            runs.push(run);
            run = 0;
        }
    }
    (lost, runs)
}

#[test]
fn gilbert_elliott_bursts_last_one_over_p_bad_good() {
    let ge = GilbertElliott {
        p_good_bad: 0.02,
        p_bad_good: 0.25,
        loss_good: 0.0,
        loss_bad: 1.0,
    };
    let mut c = ch(ChannelConfig {
        burst: Some(ge),
        ..Default::default()
    });
    let (lost, runs) = bursts(&mut c, N);
    let mean = runs.iter().sum::<usize>() as f64 / runs.len() as f64;
    assert!((mean - 4.0).abs() < 0.4, "mean burst {mean} (expected 4)");
    let rate = lost as f64 / N as f64;
    let expected = 0.02 / 0.27;
    assert!((rate - expected).abs() < 0.1 * expected, "loss {rate}");
    println!(
        "GE p_gb 0.02 p_bg 0.25: mean burst {mean:.3} (1/p_bg = 4), loss {rate:.4} (expected {expected:.4})"
    );
}

#[test]
fn the_lte_preset_loses_half_a_percent_in_bursts_of_five() {
    let mut c = ch(Preset::Lte.channel());
    let (lost, runs) = bursts(&mut c, 1_000_000);
    let mean = runs.iter().sum::<usize>() as f64 / runs.len() as f64;
    let rate = lost as f64 / 1e6;
    assert!((mean - 5.0).abs() < 0.5, "mean burst {mean}");
    assert!((rate - 0.005).abs() < 0.001, "loss {rate}");
    println!("LTE preset: mean burst {mean:.3}, loss {rate:.5}");
}

#[test]
fn latency_has_the_configured_mean_and_jitter() {
    let mut c = ch(ChannelConfig {
        latency_ms: 200.0,
        jitter_ms: 20.0,
        ..Default::default()
    });
    // One datagram a second: order keeping never holds one back.
    let d: Vec<f64> = (0..20_000)
        .map(|k| {
            let t = k as f64;
            match c.offer(t, 100, false) {
                Verdict::Deliver(at) => (at - t) * 1e3,
                v => panic!("{v:?}"),
            }
        })
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    assert!((mean - 200.0).abs() < 1.0, "mean {mean} ms");
    assert!((sd - 20.0).abs() < 1.0, "σ {sd} ms");
    assert!(d.iter().all(|x| *x >= 0.0));
}

#[test]
fn order_is_kept_under_jitter() {
    let mut c = ch(ChannelConfig {
        latency_ms: 50.0,
        jitter_ms: 40.0,
        ..Default::default()
    });
    let mut last = f64::NEG_INFINITY;
    for k in 0..10_000 {
        if let Verdict::Deliver(at) = c.offer(k as f64 * 0.001, 50, false) {
            assert!(at >= last);
            last = at;
        }
    }
}

#[test]
fn bandwidth_delays_are_bytes_over_rate_and_the_queue_drops_its_tail() {
    let mut c = ch(ChannelConfig {
        bandwidth_bytes_per_s: 1000.0,
        queue_bytes: 1000.0,
        ..Default::default()
    });
    // Ten 100-byte datagrams at once: the k-th is sent after
    // (k + 1) · 100 bytes / 1000 bytes/s.
    for k in 0..10 {
        let Verdict::Deliver(at) = c.offer(0.0, 100, false) else {
            panic!("datagram {k} dropped");
        };
        assert!((at - 0.1 * (k + 1) as f64).abs() < 1e-9, "{k}: {at}");
    }
    // 1000 bytes not yet sent: the next one overflows the queue.
    assert_eq!(c.offer(0.0, 100, false), Verdict::QueueFull);
    // Half a second later 500 bytes are left: room for five more.
    for k in 0..5 {
        let Verdict::Deliver(at) = c.offer(0.5, 100, false) else {
            panic!("{k}");
        };
        assert!((at - (1.1 + 0.1 * k as f64)).abs() < 1e-9, "{k}: {at}");
    }
    assert_eq!(c.offer(0.5, 100, false), Verdict::QueueFull);
    // An idle link sends at once (plus the datagram's own time).
    assert_eq!(c.offer(10.0, 250, false), Verdict::Deliver(10.25));
}

#[test]
fn an_outage_drops_everything_and_the_cut_too() {
    let mut l = LinkImpairment::new(
        [ChannelConfig::default(); 2],
        vec![Outage {
            start_s: 10.0,
            duration_s: 5.0,
        }],
        7,
        3,
        LinkIndex::GCS,
    );
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        let v = l.down.offer(t, 80, l.blocked(t));
        if (10.0..15.0).contains(&t) {
            assert_eq!(v, Verdict::Outage, "{t}");
        } else {
            assert_eq!(v, Verdict::Deliver(t), "{t}");
        }
    }
    l.set_cut(true);
    assert!(l.blocked(100.0));
    assert_eq!(l.up.offer(100.0, 80, l.blocked(100.0)), Verdict::Outage);
    l.set_cut(false);
    assert_eq!(
        l.up.offer(100.0, 80, l.blocked(100.0)),
        Verdict::Deliver(100.0)
    );
}

#[test]
fn the_same_seed_drops_the_same_datagrams_and_streams_differ() {
    let cfg = ChannelConfig {
        loss: 0.3,
        latency_ms: 20.0,
        jitter_ms: 5.0,
        ..Default::default()
    };
    let run = |seed, stream| {
        let mut c = Channel::new(cfg, seed, stream);
        (0..5000)
            .map(|k| c.offer(k as f64 * 0.02, 60, false))
            .collect::<Vec<_>>()
    };
    let a = run(5, channel_stream(2, LinkIndex::GCS, false));
    assert_eq!(a, run(5, channel_stream(2, LinkIndex::GCS, false)));
    assert_ne!(a, run(6, channel_stream(2, LinkIndex::GCS, false)));
    assert_ne!(a, run(5, channel_stream(2, LinkIndex::GCS, true)));
    assert_ne!(a, run(5, channel_stream(2, LinkIndex::API, false)));
    assert_ne!(a, run(5, channel_stream(3, LinkIndex::GCS, false)));
}

#[test]
fn specs_resolve_presets_overrides_and_directions_and_check_ranges() {
    let s: ImpairmentSpec = toml::from_str(
        "preset = \"sik\"\nlinks = \"api\"\nloss = 0.2\nup = { latency_ms = 300 }\n",
    )
    .unwrap();
    let c = s.resolve().unwrap();
    assert!(c[0][0].is_perfect() && c[0][1].is_perfect(), "GCS perfect");
    assert_eq!(c[1][0].loss, 0.2);
    assert_eq!(c[1][0].latency_ms, 300.0);
    assert_eq!(c[1][1].latency_ms, 50.0);
    assert_eq!(c[1][1].bandwidth_bytes_per_s, 5760.0);
    for (text, key) in [
        ("loss = 1.5", "loss"),
        ("latency_ms = -1", "latency_ms"),
        ("jitter_ms = 1e9", "jitter_ms"),
        ("bandwidth_bytes_per_s = 5", "bandwidth_bytes_per_s"),
        ("queue_bytes = -3", "queue_bytes"),
        ("down = { loss = 2 }", "down.loss"),
        (
            "burst = { p_good_bad = 0.1, p_bad_good = 7 }",
            "burst.p_bad_good",
        ),
        (
            "loss = 0.1\nburst = { p_good_bad = 0.1, p_bad_good = 0.5 }",
            "burst",
        ),
    ] {
        let s: ImpairmentSpec = toml::from_str(text).unwrap();
        let e = s.resolve().expect_err(text);
        assert_eq!(e.key, key, "{text}: {e}");
    }
    let s: ImpairmentSpec = toml::from_str("loss = nan").unwrap();
    assert_eq!(s.resolve().unwrap_err().key, "loss");
}
