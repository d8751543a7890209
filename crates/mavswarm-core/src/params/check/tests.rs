//! Tests of the params checks: rule tables, and the non-finite walk.

use super::*;

struct P {
    a: f64,
    b: f64,
}

const RULES: &[Rule<P>] = &[
    Rule::positive("s", "a", |p| p.a),
    Rule::fails_if("s", "b", "expected at most a", |p| p.b > p.a),
    Rule::check("", "b", "b below 10", |p| {
        if p.b >= 10.0 {
            return Err(format!("got {}", p.b));
        }
        Ok(())
    }),
    Rule::within("t", "x.b", 0.0, 5.0, |p| p.b),
];

#[test]
fn rules_report_the_first_failure_in_table_order_under_the_prefix() {
    let fail = |a, b| run("v", &P { a, b }, RULES).unwrap_err();
    let e = fail(-1.0, 20.0);
    assert_eq!(e.key, "v.s.a");
    assert_eq!(e.message, "expected a positive number, got -1");
    let e = fail(1.0, 2.0);
    assert_eq!(
        (e.key.as_str(), e.message.as_str()),
        ("v.s.b", "expected at most a")
    );
    let e = fail(20.0, 12.0);
    assert_eq!((e.key.as_str(), e.message.as_str()), ("v.b", "got 12"));
    let e = run("", &P { a: 20.0, b: 6.0 }, RULES).unwrap_err();
    assert_eq!(e.key, "t.x.b");
    assert_eq!(e.message, "expected a number in [0, 5], got 6");
    assert!(run("v", &P { a: 2.0, b: 1.0 }, RULES).is_ok());
    assert_eq!(RULES[0].expected(), "a positive number");
    assert_eq!(RULES[2].expected(), "b below 10");
    assert_eq!(RULES[3].expected(), "a number in [0, 5]");
}

/// Every rule of every kind names a key of its params file: a
/// documented range's key or the table of one (`inertia_kg_m2` for
/// `inertia_kg_m2[0][1]`), or the rotor layout.
#[test]
fn every_rule_names_a_key_of_its_kind() {
    use crate::params::{VehicleKind, boat, fixed_wing, ground, multirotor, ranges, rover};
    fn keys<P>(rules: &[Rule<P>], section: &str) -> Vec<String> {
        rules
            .iter()
            .map(|r| {
                [section, r.section, r.key]
                    .iter()
                    .filter(|s| !s.is_empty())
                    .copied()
                    .collect::<Vec<_>>()
                    .join(".")
            })
            .collect()
    }
    let named = |kind: VehicleKind, key: &str| {
        let pattern = |k: &str| k.split('[').next().map(str::to_string).unwrap_or_default();
        key == "rotors.layout"
            || ranges::tables(kind).iter().any(|t| {
                t.iter()
                    .any(|r| r.key == key || pattern(r.key) == pattern(key))
            })
    };
    let all = [
        (VehicleKind::Multirotor, keys(multirotor::KEY_RULES, "")),
        (
            VehicleKind::Multirotor,
            keys(multirotor::COMBINATION_RULES, ""),
        ),
        (VehicleKind::FixedWing, keys(fixed_wing::KEY_RULES, "")),
        (
            VehicleKind::FixedWing,
            keys(fixed_wing::COMBINATION_RULES, ""),
        ),
        (VehicleKind::Rover, keys(rover::CHASSIS_RULES, "")),
        (VehicleKind::Rover, keys(ground::GAIN_RULES, "control")),
        (VehicleKind::Boat, keys(boat::KEY_RULES, "")),
        (VehicleKind::Boat, keys(boat::COMBINATION_RULES, "")),
    ];
    for (kind, keys) in all {
        for key in keys {
            assert!(named(kind, &key), "{kind:?}: {key} is no params key");
        }
    }
}

#[test]
fn the_first_non_finite_number_is_named_by_its_path() {
    #[derive(serde::Serialize)]
    struct Battery {
        cells: u32,
        x: Vec<Vec<f64>>,
        capacity_mah: f64,
    }
    #[derive(serde::Serialize)]
    struct Doc {
        a: f64,
        battery: Battery,
        names: std::collections::BTreeMap<String, f32>,
        maybe: Option<f64>,
    }
    let mut doc = Doc {
        a: 1.0,
        battery: Battery {
            cells: 4,
            x: vec![vec![1.0], vec![2.0, f64::NEG_INFINITY]],
            capacity_mah: f64::NAN,
        },
        names: [("gps".to_string(), 1.0f32)].into_iter().collect(),
        maybe: None,
    };
    let (key, value) = first_non_finite(&doc).unwrap();
    assert_eq!(key, "battery.x[1][1]");
    assert!(!value.is_finite());
    doc.battery.x.clear();
    assert_eq!(
        first_non_finite(&doc).map(|(k, _)| k).as_deref(),
        Some("battery.capacity_mah")
    );
    doc.battery.capacity_mah = 5000.0;
    doc.names.insert("mag".into(), f32::INFINITY);
    assert_eq!(
        first_non_finite(&doc).map(|(k, _)| k).as_deref(),
        Some("names.mag")
    );
    doc.names.clear();
    doc.maybe = Some(f64::NAN);
    assert_eq!(
        first_non_finite(&doc).map(|(k, _)| k).as_deref(),
        Some("maybe")
    );
    doc.maybe = Some(1.0);
    assert_eq!(first_non_finite(&doc), None);
    #[derive(serde::Serialize)]
    struct S {
        soc: f64,
    }
    let e = finite(&S { soc: f64::NAN }, "battery").unwrap_err();
    assert_eq!(e.key, "battery.soc");
    assert_eq!(e.message, "expected a finite number, got nan");
    assert!(finite(&S { soc: 0.5 }, "battery").is_ok());
}
