//! The control endpoint's request bodies with hostile numbers: refused,
//! or finite and in range.

use super::*;

/// Values for a body's numbers: beyond f64, extremes, subnormals, NaN
/// and infinities as text, out-of-range angles, and other JSON types.
const NASTY_JSON: [&str; 19] = [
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

/// The HTTP bodies' requests with hostile numbers: refused, or every number
/// finite and in its documented range.
#[test]
fn http_bodies_with_hostile_numbers_are_refused_or_finite() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x4854);
    let (mut refused, mut accepted) = (0u64, 0u64);
    for _ in 0..20_000 {
        let body = random_body(&mut rng);
        if accepted_in_range(&body).is_some() {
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

/// A teleport, spawn, battery or fault body with hostile numbers.
fn random_body(rng: &mut ChaCha8Rng) -> String {
    let pick = |rng: &mut ChaCha8Rng| NASTY_JSON[rng.random_range(0..NASTY_JSON.len())];
    let (a, b, c, y) = (pick(rng), pick(rng), pick(rng), pick(rng));
    match rng.random_range(0..4) {
        0 => format!("{{\"position_ned_m\": [{a}, {b}, {c}], \"yaw_deg\": {y}}}"),
        1 => format!(
            "{{\"params\": \"quad\", \"position_ned_m\": [{a}, {b}, {c}], \"yaw_deg\": {y}}}"
        ),
        2 => format!("{{\"soc\": {a}}}"),
        _ => format!("{{\"unit\": \"gps\", \"type\": \"wrong\", \"instance\": 0, \"value\": {a}}}"),
    }
}

/// Some when `body` is accepted, after checking that every number in it
/// is finite and in range; None when it is refused.
fn accepted_in_range(body: &str) -> Option<()> {
    use mavswarm::sim::control::{BatteryRequest, FaultRequest, SpawnRequest, TeleportRequest};
    match body.as_bytes()[2] {
        b'p' if body.starts_with("{\"position") => serde_json::from_str::<TeleportRequest>(body)
            .ok()
            .and_then(|t| {
                t.validate().ok().map(|()| {
                    assert!(t.position_ned_m.iter().all(|x| x.is_finite()), "{body}");
                    assert!(
                        t.yaw_deg.is_none_or(|y| y.is_finite() && y.abs() <= 360.0),
                        "{body}"
                    );
                })
            }),
        b'p' => serde_json::from_str::<SpawnRequest>(body)
            .ok()
            .and_then(|t| {
                t.validate().ok().map(|()| {
                    let p = t.position_ned_m.unwrap_or_default();
                    assert!(p.iter().all(|x| x.is_finite()), "{body}");
                })
            }),
        b's' => serde_json::from_str::<BatteryRequest>(body)
            .ok()
            .and_then(|t| {
                t.validate()
                    .ok()
                    .map(|()| assert!((0.0..=1.0).contains(&t.soc), "{body}"))
            }),
        _ => serde_json::from_str::<FaultRequest>(body)
            .ok()
            .and_then(|f| {
                f.entry()
                    .ok()
                    .map(|_| assert!(f.value.is_finite(), "{body}"))
            }),
    }
}
