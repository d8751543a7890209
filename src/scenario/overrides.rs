//! `--set KEY=VALUE` and `--sweep KEY=FROM..TO:STEPS`: changes to a
//! scenario's TOML document by dotted key path (`sim.physics_rate_hz`,
//! `fleet[0].count`, `env.wind_ned_mps[0]`) before it is validated.

use std::path::Path;

use crate::config::ConfigError;

enum Seg {
    Key(String),
    Index(usize),
}

fn segments(key: &str) -> Option<Vec<Seg>> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() {
            return None;
        }
        out.push(Seg::Key(name.to_string()));
        while let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']')?;
            out.push(Seg::Index(r[..end].parse().ok()?));
            rest = &r[end + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    (!out.is_empty()).then_some(out)
}

/// Parses VALUE as a TOML value (`5`, `2.5`, `true`, `"px4"`, `[1, 2]`),
/// or takes it as a bare string.
pub fn parse_value(raw: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

/// Sets `key` to `value` in `doc`, creating tables on the way.
///
/// # Errors
/// A malformed key, or an index past the end of an array.
pub fn set(doc: &mut toml::Value, key: &str, value: toml::Value) -> Result<(), ConfigError> {
    let bad = |m: String| ConfigError::invalid(Path::new("--set"), key, m);
    let segs = segments(key).ok_or_else(|| {
        bad("expected a key path like sim.physics_rate_hz or fleet[0].count".into())
    })?;
    let mut cur = doc;
    for (i, seg) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        cur = match seg {
            Seg::Key(k) => {
                let t = cur
                    .as_table_mut()
                    .ok_or_else(|| bad(format!("`{k}` is not inside a table")))?;
                if last {
                    t.insert(k.clone(), value);
                    return Ok(());
                }
                t.entry(k.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            Seg::Index(n) => {
                let a = cur
                    .as_array_mut()
                    .ok_or_else(|| bad(format!("[{n}] indexes something that is not an array")))?;
                let len = a.len();
                let slot = a
                    .get_mut(*n)
                    .ok_or_else(|| bad(format!("index {n} is past the end (length {len})")))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
        };
    }
    Ok(())
}

/// Most values of one sweep (`STEPS` in `KEY=FROM..TO:STEPS`).
pub const MAX_SWEEP_STEPS: usize = 10_000;

/// A sweep: `KEY=FROM..TO:STEPS`, STEPS values from FROM to TO inclusive.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The key path.
    pub key: String,
    /// The values, as TOML (integers when FROM, TO and the step are whole).
    pub values: Vec<toml::Value>,
}

impl Sweep {
    /// Parses `KEY=FROM..TO:STEPS`.
    ///
    /// # Errors
    /// A malformed sweep, named.
    pub fn parse(arg: &str) -> Result<Self, ConfigError> {
        let bad = || {
            ConfigError::invalid(
                Path::new("--sweep"),
                arg,
                "expected KEY=FROM..TO:STEPS, for example env.gust_std_mps=0..2:5",
            )
        };
        let (key, range) = arg.split_once('=').ok_or_else(bad)?;
        let (span, steps) = range.rsplit_once(':').ok_or_else(bad)?;
        let (from, to) = span.split_once("..").ok_or_else(bad)?;
        let steps: usize = steps.parse().ok().filter(|&s| s >= 1).ok_or_else(bad)?;
        if steps > MAX_SWEEP_STEPS {
            return Err(ConfigError::invalid(
                Path::new("--sweep"),
                arg,
                format!("{steps} steps: expected 1 to {MAX_SWEEP_STEPS} steps per sweep"),
            ));
        }
        let (f, t): (f64, f64) = (
            from.parse().map_err(|_| bad())?,
            to.parse().map_err(|_| bad())?,
        );
        if !f.is_finite() || !t.is_finite() {
            return Err(bad());
        }
        let whole = from.parse::<i64>().is_ok()
            && to.parse::<i64>().is_ok()
            && (steps == 1 || ((t - f) / (steps - 1) as f64).fract() == 0.0);
        let values = (0..steps)
            .map(|i| {
                let v = if steps == 1 {
                    f
                } else {
                    f + (t - f) * i as f64 / (steps - 1) as f64
                };
                if whole {
                    toml::Value::Integer(v.round() as i64)
                } else {
                    toml::Value::Float(v)
                }
            })
            .collect();
        Ok(Self {
            key: key.to_string(),
            values,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_paths_and_sweeps() {
        let mut doc: toml::Value =
            toml::from_str("[sim]\nphysics_rate_hz = 250.0\n[[fleet]]\nparams = \"quad\"\n")
                .unwrap();
        set(&mut doc, "sim.physics_rate_hz", parse_value("500.0")).unwrap();
        set(&mut doc, "fleet[0].count", parse_value("3")).unwrap();
        set(&mut doc, "env.gust_std_mps", parse_value("1.5")).unwrap();
        set(&mut doc, "fleet[0].flavor", parse_value("ardupilot")).unwrap();
        assert_eq!(doc["sim"]["physics_rate_hz"].as_float(), Some(500.0));
        assert_eq!(doc["fleet"][0]["count"].as_integer(), Some(3));
        assert_eq!(doc["env"]["gust_std_mps"].as_float(), Some(1.5));
        assert_eq!(doc["fleet"][0]["flavor"].as_str(), Some("ardupilot"));
        assert!(set(&mut doc, "fleet[3].count", parse_value("1")).is_err());
        assert!(set(&mut doc, "a..b", parse_value("1")).is_err());
        let s = Sweep::parse("fleet[0].count=1..5:3").unwrap();
        assert_eq!(
            s.values,
            vec![
                toml::Value::Integer(1),
                toml::Value::Integer(3),
                toml::Value::Integer(5)
            ]
        );
        let s = Sweep::parse("env.gust_std_mps=0..1:5").unwrap();
        assert_eq!(s.values[1], toml::Value::Float(0.25));
        assert!(Sweep::parse("x=1..2").is_err());
    }
}
