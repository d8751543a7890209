//! `mavswarm params AIRFRAME`: an airframe's MAVLink parameters as a
//! Markdown table (name, params-file key, type, value, range, unit).

use std::io::Write;
use std::process::ExitCode;

use mavswarm::params::VehicleParams;
use mavswarm::params::ranges::{number, range_of};
use mavswarm::params::table::{Leaf, LeafKind, MULTIROTOR, leaves};

/// One row: parameter name, params-file key, MAVLink type, value.
type Row = (String, String, &'static str, f64);

/// The MAVLink type a leaf is served as.
fn type_of(l: &Leaf) -> &'static str {
    if l.kind == LeafKind::Real {
        "REAL32"
    } else {
        "INT32"
    }
}

/// The rows of the airframe's own parameters.
fn airframe_rows(p: &VehicleParams) -> Vec<Row> {
    match p {
        VehicleParams::Multirotor(m) => MULTIROTOR
            .iter()
            .map(|s| (s.name.to_string(), s.key.to_string(), "REAL32", (s.get)(m)))
            .collect(),
        other => {
            let l = match other {
                VehicleParams::FixedWing(x) => leaves(x.as_ref()),
                VehicleParams::Rover(x) => leaves(x.as_ref()),
                VehicleParams::Boat(x) => leaves(x.as_ref()),
                VehicleParams::Multirotor(_) => unreachable!("handled above"),
            };
            l.into_iter()
                .map(|l| {
                    let t = type_of(&l);
                    (l.name, l.key, t, l.value)
                })
                .collect()
        }
    }
}

/// The `[battery]` table: in the params file, not served as airframe
/// parameters (the flavors' BAT1_* / BATT_* parameters show the pack).
fn battery_rows(p: &VehicleParams) -> Vec<Row> {
    #[derive(serde::Serialize)]
    struct Battery<'a> {
        battery: &'a mavswarm::params::battery::BatteryParams,
    }
    leaves(&Battery {
        battery: p.battery(),
    })
    .into_iter()
    .map(|l| {
        let t = type_of(&l);
        ("(file only)".to_string(), l.key, t, l.value)
    })
    .collect()
}

/// `mavswarm params AIRFRAME`: prints the table.
pub fn run(airframe: &str) -> anyhow::Result<ExitCode> {
    let p = match mavswarm::airframe::load(airframe, std::path::Path::new(".")) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("mavswarm: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let mut rows = airframe_rows(&p);
    rows.extend(battery_rows(&p));
    let kind = p.kind();
    let mut out = std::io::stdout().lock();
    // A closed pipe (`| head`) just ends the listing.
    let _ = writeln!(
        out,
        "| parameter | params file key | type | value | min | max | unit |"
    )
    .and_then(|()| writeln!(out, "| --- | --- | --- | --- | --- | --- | --- |"))
    .and_then(|()| {
        rows.iter().try_for_each(|(n, k, t, v)| {
            let (lo, hi, unit) = range_of(kind, k)
                .map_or(("?".to_string(), "?".to_string(), "?"), |r| {
                    (number(r.min), number(r.max), r.unit)
                });
            writeln!(out, "| {n} | {k} | {t} | {v} | {lo} | {hi} | {unit} |")
        })
    });
    Ok(ExitCode::SUCCESS)
}
