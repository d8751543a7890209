//! Range checks on parsed params, with errors that name the key.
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

/// The message of a non-finite refusal.
pub const NOT_FINITE: &str = "expected a finite number";

/// The key path (`battery.capacity_mah`, `rotors[2].position_m[0]`) and
/// value of the first number in `value` that is not finite, in anything
/// serialisable: a params struct, or a whole TOML document (TOML writes
/// them `nan`, `inf`, `-inf`).
///
/// The one check every source of numbers goes through: every TOML file
/// and inline table before it is deserialised (`config::parse_toml`,
/// `config::from_value`), and every params value before its range check
/// ([`crate::params::ranges::check`], through [`finite`]).
pub fn first_non_finite<T: serde::Serialize + ?Sized>(value: &T) -> Option<(String, f64)> {
    let mut w = walk::Walker {
        path: String::new(),
    };
    match value.serialize(&mut w) {
        Err(walk::Stop::Found(key, v)) => Some((key, v)),
        _ => None,
    }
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
    match first_non_finite(params) {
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

/// A serde serializer that writes nothing: it walks a value, keeping the
/// key path, and stops at the first non-finite float.
mod walk {
    use serde::ser::{self, Impossible, Serialize};

    #[derive(Debug)]
    pub(super) enum Stop {
        Found(String, f64),
        Other(String),
    }

    impl std::fmt::Display for Stop {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            match self {
                Self::Found(k, v) => write!(f, "{k}: {v}"),
                Self::Other(m) => f.write_str(m),
            }
        }
    }

    impl std::error::Error for Stop {}

    impl ser::Error for Stop {
        fn custom<T: std::fmt::Display>(msg: T) -> Self {
            Self::Other(msg.to_string())
        }
    }

    pub(super) struct Walker {
        pub(super) path: String,
    }

    type R = Result<(), Stop>;

    impl Walker {
        fn float(&self, v: f64) -> R {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Stop::Found(self.path.clone(), v))
            }
        }

        /// Walks `v` at `path` + `seg` (`.name` or `[i]`).
        fn at<T: Serialize + ?Sized>(&mut self, seg: &str, index: bool, v: &T) -> R {
            let len = self.path.len();
            if !index && !self.path.is_empty() {
                self.path.push('.');
            }
            self.path.push_str(seg);
            let r = v.serialize(&mut *self);
            self.path.truncate(len);
            r
        }
    }

    /// A compound value: its elements by index, or its fields by name.
    pub(super) struct Compound<'a> {
        w: &'a mut Walker,
        index: usize,
        key: String,
    }

    impl<'a> Compound<'a> {
        fn new(w: &'a mut Walker) -> Self {
            Self {
                w,
                index: 0,
                key: String::new(),
            }
        }

        fn element<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
            let seg = format!("[{}]", self.index);
            self.index += 1;
            self.w.at(&seg, true, v)
        }
    }

    impl<'a> ser::Serializer for &'a mut Walker {
        type Ok = ();
        type Error = Stop;
        type SerializeSeq = Compound<'a>;
        type SerializeTuple = Compound<'a>;
        type SerializeTupleStruct = Compound<'a>;
        type SerializeTupleVariant = Compound<'a>;
        type SerializeMap = Compound<'a>;
        type SerializeStruct = Compound<'a>;
        type SerializeStructVariant = Compound<'a>;

        fn serialize_bool(self, _: bool) -> R {
            Ok(())
        }
        fn serialize_i8(self, _: i8) -> R {
            Ok(())
        }
        fn serialize_i16(self, _: i16) -> R {
            Ok(())
        }
        fn serialize_i32(self, _: i32) -> R {
            Ok(())
        }
        fn serialize_i64(self, _: i64) -> R {
            Ok(())
        }
        fn serialize_u8(self, _: u8) -> R {
            Ok(())
        }
        fn serialize_u16(self, _: u16) -> R {
            Ok(())
        }
        fn serialize_u32(self, _: u32) -> R {
            Ok(())
        }
        fn serialize_u64(self, _: u64) -> R {
            Ok(())
        }
        fn serialize_f32(self, v: f32) -> R {
            self.float(f64::from(v))
        }
        fn serialize_f64(self, v: f64) -> R {
            self.float(v)
        }
        fn serialize_char(self, _: char) -> R {
            Ok(())
        }
        fn serialize_str(self, _: &str) -> R {
            Ok(())
        }
        fn serialize_bytes(self, _: &[u8]) -> R {
            Ok(())
        }
        fn serialize_none(self) -> R {
            Ok(())
        }
        fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> R {
            v.serialize(self)
        }
        fn serialize_unit(self) -> R {
            Ok(())
        }
        fn serialize_unit_struct(self, _: &'static str) -> R {
            Ok(())
        }
        fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> R {
            Ok(())
        }
        fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> R {
            v.serialize(self)
        }
        fn serialize_newtype_variant<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            v: &T,
        ) -> R {
            v.serialize(self)
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<Compound<'a>, Stop> {
            Ok(Compound::new(self))
        }
        fn serialize_tuple(self, _: usize) -> Result<Compound<'a>, Stop> {
            Ok(Compound::new(self))
        }
        fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Stop> {
            Ok(Compound::new(self))
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Compound<'a>, Stop> {
            Ok(Compound::new(self))
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Compound<'a>, Stop> {
            Ok(Compound::new(self))
        }
        fn serialize_struct(self, _: &'static str, _: usize) -> Result<Compound<'a>, Stop> {
            Ok(Compound::new(self))
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Compound<'a>, Stop> {
            Ok(Compound::new(self))
        }
    }

    impl ser::SerializeSeq for Compound<'_> {
        type Ok = ();
        type Error = Stop;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
            self.element(v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeTuple for Compound<'_> {
        type Ok = ();
        type Error = Stop;
        fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
            self.element(v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeTupleStruct for Compound<'_> {
        type Ok = ();
        type Error = Stop;
        fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
            self.element(v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeTupleVariant for Compound<'_> {
        type Ok = ();
        type Error = Stop;
        fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
            self.element(v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeMap for Compound<'_> {
        type Ok = ();
        type Error = Stop;
        fn serialize_key<T: Serialize + ?Sized>(&mut self, k: &T) -> R {
            self.key = k.serialize(KeyName).unwrap_or_else(|_| "?".into());
            Ok(())
        }
        fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
            let key = std::mem::take(&mut self.key);
            self.w.at(&key, false, v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeStruct for Compound<'_> {
        type Ok = ();
        type Error = Stop;
        fn serialize_field<T: Serialize + ?Sized>(&mut self, name: &'static str, v: &T) -> R {
            self.w.at(name, false, v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    impl ser::SerializeStructVariant for Compound<'_> {
        type Ok = ();
        type Error = Stop;
        fn serialize_field<T: Serialize + ?Sized>(&mut self, name: &'static str, v: &T) -> R {
            self.w.at(name, false, v)
        }
        fn end(self) -> R {
            Ok(())
        }
    }

    /// A map key as text (strings, numbers, booleans; anything else `?`).
    struct KeyName;

    type K = Result<String, Stop>;

    impl ser::Serializer for KeyName {
        type Ok = String;
        type Error = Stop;
        type SerializeSeq = Impossible<String, Stop>;
        type SerializeTuple = Impossible<String, Stop>;
        type SerializeTupleStruct = Impossible<String, Stop>;
        type SerializeTupleVariant = Impossible<String, Stop>;
        type SerializeMap = Impossible<String, Stop>;
        type SerializeStruct = Impossible<String, Stop>;
        type SerializeStructVariant = Impossible<String, Stop>;

        fn serialize_bool(self, v: bool) -> K {
            Ok(v.to_string())
        }
        fn serialize_i8(self, v: i8) -> K {
            Ok(v.to_string())
        }
        fn serialize_i16(self, v: i16) -> K {
            Ok(v.to_string())
        }
        fn serialize_i32(self, v: i32) -> K {
            Ok(v.to_string())
        }
        fn serialize_i64(self, v: i64) -> K {
            Ok(v.to_string())
        }
        fn serialize_u8(self, v: u8) -> K {
            Ok(v.to_string())
        }
        fn serialize_u16(self, v: u16) -> K {
            Ok(v.to_string())
        }
        fn serialize_u32(self, v: u32) -> K {
            Ok(v.to_string())
        }
        fn serialize_u64(self, v: u64) -> K {
            Ok(v.to_string())
        }
        fn serialize_f32(self, v: f32) -> K {
            Ok(v.to_string())
        }
        fn serialize_f64(self, v: f64) -> K {
            Ok(v.to_string())
        }
        fn serialize_char(self, v: char) -> K {
            Ok(v.to_string())
        }
        fn serialize_str(self, v: &str) -> K {
            Ok(v.to_string())
        }
        fn serialize_bytes(self, _: &[u8]) -> K {
            Ok("?".into())
        }
        fn serialize_none(self) -> K {
            Ok("?".into())
        }
        fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> K {
            v.serialize(self)
        }
        fn serialize_unit(self) -> K {
            Ok("?".into())
        }
        fn serialize_unit_struct(self, name: &'static str) -> K {
            Ok(name.into())
        }
        fn serialize_unit_variant(self, _: &'static str, _: u32, v: &'static str) -> K {
            Ok(v.into())
        }
        fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> K {
            v.serialize(self)
        }
        fn serialize_newtype_variant<T: Serialize + ?Sized>(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            v: &T,
        ) -> K {
            v.serialize(self)
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Stop> {
            Err(Stop::Other("key".into()))
        }
        fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Stop> {
            Err(Stop::Other("key".into()))
        }
        fn serialize_tuple_struct(
            self,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleStruct, Stop> {
            Err(Stop::Other("key".into()))
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleVariant, Stop> {
            Err(Stop::Other("key".into()))
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Stop> {
            Err(Stop::Other("key".into()))
        }
        fn serialize_struct(
            self,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStruct, Stop> {
            Err(Stop::Other("key".into()))
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStructVariant, Stop> {
            Err(Stop::Other("key".into()))
        }
    }
}

#[cfg(test)]
mod tests {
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
        use crate::params::{VehicleKind, boat, fixed_wing, multirotor, ranges, rover};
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
            (VehicleKind::Rover, keys(rover::GAIN_RULES, "control")),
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
}
