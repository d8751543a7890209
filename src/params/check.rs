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
