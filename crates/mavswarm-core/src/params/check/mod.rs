//! Range checks on parsed params, with errors that name the key: the
//! rules of a schema ([`Rule`], run in table order by [`run`]) and the
//! [`Checker`] that words their refusals. The non-finite check every
//! source of numbers goes through ([`first_non_finite`], [`finite`]) is in
//! its own file, `non_finite.rs`.
//!
//! The core knows keys, not files: the loader at the edge
//! (`mavswarm::airframe`) adds the file name when it reports a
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

/// One rule of a params schema: the key a failure names and what is
/// expected there. A schema's rules are tables (`&[Rule<P>]`) that
/// [`run`] walks in order, reporting the first failure: reading a table
/// tells every rule of the schema, and its order is the order in which
/// failures are reported.
pub struct Rule<P: 'static> {
    /// The table the key is in (`airframe`, `control`), under the prefix
    /// [`run`] is given; empty for keys at the prefix itself.
    pub section: &'static str,
    /// The key the failure names, within `section` (`mass_kg`,
    /// `drag_frd_n_per_mps[2]`, `elevator.tau_s`).
    pub key: &'static str,
    /// What is expected.
    pub test: Test<P>,
}

/// What a [`Rule`] expects of the params `P`.
pub enum Test<P: 'static> {
    /// A finite number > 0 ([`Checker::positive`]).
    Positive(fn(&P) -> f64),
    /// A finite number ≥ 0 ([`Checker::non_negative`]).
    NonNegative(fn(&P) -> f64),
    /// A finite number ([`Checker::finite`]).
    Finite(fn(&P) -> f64),
    /// A finite number in `[lo, hi]` ([`Checker::within`]).
    Within(f64, f64, fn(&P) -> f64),
    /// Fails, saying `expected`, when the predicate is true (the
    /// condition written as the refusal, so that a NaN compares as it
    /// reads).
    FailsIf {
        /// The message of a failure: what was expected.
        expected: &'static str,
        /// True when the params fail.
        fails: fn(&P) -> bool,
    },
    /// A rule whose message is formatted from the values: `check`
    /// returns the message of a failure.
    Check {
        /// What is expected, in a few words (for readers of the table; the
        /// message comes from `check`).
        expected: &'static str,
        /// `Ok`, or the message naming the values.
        check: fn(&P) -> Result<(), String>,
    },
}

impl<P: 'static> Rule<P> {
    /// `section.key` must be a finite number > 0.
    pub const fn positive(section: &'static str, key: &'static str, value: fn(&P) -> f64) -> Self {
        Self::new(section, key, Test::Positive(value))
    }

    /// `section.key` must be a finite number ≥ 0.
    pub const fn non_negative(
        section: &'static str,
        key: &'static str,
        value: fn(&P) -> f64,
    ) -> Self {
        Self::new(section, key, Test::NonNegative(value))
    }

    /// `section.key` must be a finite number.
    pub const fn finite(section: &'static str, key: &'static str, value: fn(&P) -> f64) -> Self {
        Self::new(section, key, Test::Finite(value))
    }

    /// `section.key` must be a finite number in `[lo, hi]`.
    pub const fn within(
        section: &'static str,
        key: &'static str,
        lo: f64,
        hi: f64,
        value: fn(&P) -> f64,
    ) -> Self {
        Self::new(section, key, Test::Within(lo, hi, value))
    }

    /// A failure at `section.key` saying `expected` when `fails` is true.
    pub const fn fails_if(
        section: &'static str,
        key: &'static str,
        expected: &'static str,
        fails: fn(&P) -> bool,
    ) -> Self {
        Self::new(section, key, Test::FailsIf { expected, fails })
    }

    /// `check` must pass; otherwise the failure at `section.key` carries
    /// the message it returns. `expected` says in a few words what it
    /// checks.
    pub const fn check(
        section: &'static str,
        key: &'static str,
        expected: &'static str,
        check: fn(&P) -> Result<(), String>,
    ) -> Self {
        Self::new(section, key, Test::Check { expected, check })
    }

    const fn new(section: &'static str, key: &'static str, test: Test<P>) -> Self {
        Self { section, key, test }
    }

    /// What the rule expects, in words (`a positive number`, or the
    /// rule's own `expected`).
    pub fn expected(&self) -> String {
        match self.test {
            Test::Positive(_) => "a positive number".into(),
            Test::NonNegative(_) => "a number ≥ 0".into(),
            Test::Finite(_) => "a finite number".into(),
            Test::Within(lo, hi, _) => format!("a number in [{lo}, {hi}]"),
            Test::FailsIf { expected, .. } | Test::Check { expected, .. } => expected.into(),
        }
    }

    /// Applies the rule to `params`, naming the key under `prefix`.
    ///
    /// # Errors
    /// [`ParamError`] at `prefix.section.key`.
    pub fn apply(&self, prefix: &str, params: &P) -> Result<(), ParamError> {
        let c = if self.section.is_empty() {
            Checker::new(prefix)
        } else {
            Checker::section(prefix, self.section)
        };
        match self.test {
            Test::Positive(value) => c.positive(self.key, value(params)),
            Test::NonNegative(value) => c.non_negative(self.key, value(params)),
            Test::Finite(value) => c.finite(self.key, value(params)),
            Test::Within(lo, hi, value) => c.within(self.key, value(params), lo, hi),
            Test::FailsIf { expected, fails } => {
                if fails(params) {
                    Err(c.fail(self.key, expected))
                } else {
                    Ok(())
                }
            }
            Test::Check { check, .. } => check(params).map_err(|m| c.fail(self.key, m)),
        }
    }
}

/// Applies each rule of `rules` in order to `params`, keys under `prefix`.
///
/// # Errors
/// The first failure, naming its key.
pub fn run<P>(prefix: &str, params: &P, rules: &[Rule<P>]) -> Result<(), ParamError> {
    rules.iter().try_for_each(|r| r.apply(prefix, params))
}

/// `Ok` when `value` is finite and > 0, else the message of
/// [`Checker::positive`] (for [`Test::Check`] rules).
///
/// # Errors
/// The message.
pub fn expect_positive(value: f64) -> Result<(), String> {
    Checker::new("").positive("", value).map_err(|e| e.message)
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

mod non_finite;

pub use non_finite::{NOT_FINITE, finite, first_non_finite, not_finite_message};

#[cfg(test)]
mod tests;
