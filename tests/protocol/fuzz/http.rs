//! The control endpoint's request bodies with hostile numbers: refused,
//! or finite and in range.

use super::*;

/// The HTTP bodies' requests with hostile numbers: refused, or every number
/// finite and in its documented range.
#[test]
fn http_bodies_with_hostile_numbers_are_refused_or_finite() {
    use mavswarm::sim::control::{BatteryRequest, FaultRequest, SpawnRequest, TeleportRequest};
    let mut rng = ChaCha8Rng::seed_from_u64(0x4854);
    let nasty = [
        "1e400",
        "-1e400",
        "1e308",
        "-1e308",
        "0",
        "-0.0",
        "1e-320",
        "NaN",
        "Infinity",
        "-1",
        "4294967296",
        "1e30",
        "0.5",
        "360.0",
        "361",
        "\"1\"",
        "null",
        "[]",
        "{}",
    ];
    let pick = |rng: &mut ChaCha8Rng| nasty[rng.random_range(0..nasty.len())];
    let (mut refused, mut accepted) = (0u64, 0u64);
    for _ in 0..20_000 {
        let (a, b, c, y) = (
            pick(&mut rng),
            pick(&mut rng),
            pick(&mut rng),
            pick(&mut rng),
        );
        let body = match rng.random_range(0..4) {
            0 => format!("{{\"position_ned_m\": [{a}, {b}, {c}], \"yaw_deg\": {y}}}"),
            1 => format!(
                "{{\"params\": \"quad\", \"position_ned_m\": [{a}, {b}, {c}], \"yaw_deg\": {y}}}"
            ),
            2 => format!("{{\"soc\": {a}}}"),
            _ => format!(
                "{{\"unit\": \"gps\", \"type\": \"wrong\", \"instance\": 0, \"value\": {a}}}"
            ),
        };
        let ok = match body.as_bytes()[2] {
            b'p' if body.starts_with("{\"position") => {
                serde_json::from_str::<TeleportRequest>(&body)
                    .ok()
                    .and_then(|t| {
                        t.validate().ok().map(|()| {
                            assert!(t.position_ned_m.iter().all(|x| x.is_finite()), "{body}");
                            assert!(
                                t.yaw_deg.is_none_or(|y| y.is_finite() && y.abs() <= 360.0),
                                "{body}"
                            );
                        })
                    })
            }
            b'p' => serde_json::from_str::<SpawnRequest>(&body)
                .ok()
                .and_then(|t| {
                    t.validate().ok().map(|()| {
                        let p = t.position_ned_m.unwrap_or_default();
                        assert!(p.iter().all(|x| x.is_finite()), "{body}");
                    })
                }),
            b's' => serde_json::from_str::<BatteryRequest>(&body)
                .ok()
                .and_then(|t| {
                    t.validate()
                        .ok()
                        .map(|()| assert!((0.0..=1.0).contains(&t.soc), "{body}"))
                }),
            _ => serde_json::from_str::<FaultRequest>(&body)
                .ok()
                .and_then(|f| {
                    f.entry()
                        .ok()
                        .map(|_| assert!(f.value.is_finite(), "{body}"))
                }),
        };
        if ok.is_some() {
            accepted += 1;
        } else {
            refused += 1;
        }
    }
    report(&format!(
        "fuzz (HTTP bodies): {} bodies: {refused} refused, {accepted} accepted with every number finite and in range",
        refused + accepted
    ));
    assert!(refused > 0 && accepted > 0);
}
