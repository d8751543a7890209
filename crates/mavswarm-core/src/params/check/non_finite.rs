//! The non-finite check: the key path of the first number that is not
//! finite in anything serialisable (a params struct, a TOML document),
//! found by a serde serializer that writes nothing.

use super::{ParamError, join};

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
