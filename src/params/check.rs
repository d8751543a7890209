//! Range checks on parsed params, with errors that name the key.
//!
//! The core knows keys, not files: the loader at the edge
//! ([`crate::airframe`]) adds the file name when it reports a
//! [`ParamError`].

/// A params value out of its range: which key, what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ParamError {
    /// The key path, dotted (`airframe.mass_kg`, `rotors[2].position_m`).
    pub key: String,
    /// What was expected, and what was found.
    pub message: String,
}

impl ParamError {
    /// An error at `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// Range checks on values that parsed, naming the key of the first
/// failure under a key prefix.
#[derive(Debug, Clone)]
pub struct Checker {
    prefix: String,
}

impl Checker {
    /// A checker for keys under `prefix` (empty for the top level).
    pub fn new(prefix: impl Into<String>) -> Self {
        Self {
            prefix: prefix.into(),
        }
    }

    /// A checker for the table `section` under `prefix` (`prefix.section`,
    /// or `section` when `prefix` is empty).
    pub fn section(prefix: &str, section: &str) -> Self {
        Self::new(join(prefix, section))
    }

    /// [`Checker::positive`] for each `(key, value)`.
    ///
    /// # Errors
    /// The first failure, naming its key.
    pub fn all_positive(&self, values: &[(&str, f64)]) -> Result<(), ParamError> {
        values.iter().try_for_each(|(k, v)| self.positive(k, *v))
    }

    /// [`Checker::non_negative`] for each `(key, value)`.
    ///
    /// # Errors
    /// The first failure, naming its key.
    pub fn all_non_negative(&self, values: &[(&str, f64)]) -> Result<(), ParamError> {
        values
            .iter()
            .try_for_each(|(k, v)| self.non_negative(k, *v))
    }

    /// Fails unless `value` is finite and > 0.
    ///
    /// # Errors
    /// [`ParamError`] naming the key.
    pub fn positive(&self, key: &str, value: f64) -> Result<(), ParamError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(self.fail(key, format!("expected a positive number, got {value}")))
        }
    }

    /// Fails unless `value` is finite and ≥ 0.
    ///
    /// # Errors
    /// [`ParamError`] naming the key.
    pub fn non_negative(&self, key: &str, value: f64) -> Result<(), ParamError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(self.fail(key, format!("expected a number ≥ 0, got {value}")))
        }
    }

    /// Fails unless `value` is finite and within `[lo, hi]`.
    ///
    /// # Errors
    /// [`ParamError`] naming the key.
    pub fn within(&self, key: &str, value: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
        if value.is_finite() && value >= lo && value <= hi {
            Ok(())
        } else {
            Err(self.fail(
                key,
                format!("expected a number in [{lo}, {hi}], got {value}"),
            ))
        }
    }

    /// Fails unless `value` is finite.
    ///
    /// # Errors
    /// [`ParamError`] naming the key.
    pub fn finite(&self, key: &str, value: f64) -> Result<(), ParamError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(self.fail(key, format!("expected a finite number, got {value}")))
        }
    }

    /// An error at `key` under this checker's prefix.
    pub fn fail(&self, key: &str, message: impl Into<String>) -> ParamError {
        ParamError::new(join(&self.prefix, key), message)
    }
}

/// `prefix.key`, or `key` when `prefix` is empty.
pub fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// The message of a non-finite refusal.
pub const NOT_FINITE: &str = "expected a finite number";

/// The key path (`battery.capacity_mah`, `rotors[2].position_m[0]`) and
/// value of the first number in `value` that is not finite (TOML writes
/// them `nan`, `inf`, `-inf`; `1e400` reads as `inf`).
///
/// The one check every source of numbers goes through: every TOML file
/// and inline table before it is deserialised
/// ([`crate::config::parse_toml`], [`crate::config::from_value`]), and
/// every params value before its range check
/// ([`crate::params::ranges::check`], through [`finite`]).
pub fn first_non_finite(value: &toml::Value) -> Option<(String, f64)> {
    fn walk(v: &toml::Value, path: &mut String) -> Option<(String, f64)> {
        match v {
            toml::Value::Float(f) if !f.is_finite() => Some((path.clone(), *f)),
            toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
                let len = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
                let found = walk(v, path);
                path.truncate(len);
                found
            }),
            toml::Value::Array(a) => a.iter().enumerate().find_map(|(i, v)| {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                let found = walk(v, path);
                path.truncate(len);
                found
            }),
            _ => None,
        }
    }
    walk(value, &mut String::new())
}

/// The refusal of a non-finite `value` at `key`.
pub fn not_finite_message(value: f64) -> String {
    let spelled = if value.is_nan() {
        "nan".to_string()
    } else if value > 0.0 {
        "inf".to_string()
    } else {
        "-inf".to_string()
    };
    format!("{NOT_FINITE}, got {spelled}")
}

/// Fails when any number in `params` (anything serialisable: a params
/// struct, a scenario table) is not finite, naming its key under `prefix`.
///
/// # Errors
/// [`ParamError`] naming the key.
pub fn finite<T: serde::Serialize + ?Sized>(params: &T, prefix: &str) -> Result<(), ParamError> {
    // A value TOML cannot hold (a bare number, a map with other keys) has
    // nothing to walk: its numbers are checked where they are read.
    let Ok(v) = toml::Value::try_from(params) else {
        return Ok(());
    };
    match first_non_finite(&v) {
        Some((key, value)) => Err(ParamError::new(
            if key.is_empty() {
                prefix.to_string()
            } else {
                join(prefix, &key)
            },
            not_finite_message(value),
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_non_finite_number_is_named_by_its_path() {
        let v: toml::Value = toml::from_str(
            "a = 1.0\n[battery]\ncells = 4\nx = [1.0, [2.0, -inf]]\ncapacity_mah = nan\n",
        )
        .unwrap();
        let (key, value) = first_non_finite(&v).unwrap();
        assert!(
            key == "battery.capacity_mah" || key == "battery.x[1][1]",
            "{key}"
        );
        assert!(!value.is_finite());
        let big: toml::Value = toml::from_str("[sensors]\ngps_latency_s = 1e400\n").unwrap();
        assert_eq!(
            first_non_finite(&big).map(|(k, _)| k).as_deref(),
            Some("sensors.gps_latency_s")
        );
        let fine: toml::Value = toml::from_str("a = 1.0\nb = [1, 2]\nc = \"nan\"\n").unwrap();
        assert_eq!(first_non_finite(&fine), None);
        #[derive(serde::Serialize)]
        struct S {
            soc: f64,
        }
        let e = finite(&S { soc: f64::NAN }, "battery").unwrap_err();
        assert_eq!(e.key, "battery.soc");
        assert_eq!(e.message, "expected a finite number, got nan");
        assert!(finite(&S { soc: 0.5 }, "battery").is_ok());
    }
}
