//! Every params-file value as a named parameter (at most 16 characters, the
//! length ground stations show), readable and settable while running with
//! immediate effect. The mapping is documented in `docs/parameters.md`.
//!
//! The params structs are walked through serde's data model
//! ([`serde_content::Value`] as the neutral tree; no file format is
//! involved): struct fields and map keys are taken in key order, so names
//! and their order are stable.

use serde_content::{Data, Number, Value};

use crate::math::Real;
use crate::params::MultirotorParams;

/// One named parameter over a params struct `T`.
pub struct ParamSpec<T> {
    /// The name, at most 16 characters.
    pub name: &'static str,
    /// The params-file key path it reads and writes (its range is under
    /// this key in [`crate::params::ranges`]).
    pub key: &'static str,
    /// True for integer parameters.
    pub int: bool,
    /// Reads the value.
    pub get: fn(&T) -> Real,
    /// Writes the value (validation happens afterwards, on the whole set).
    pub set: fn(&mut T, Real),
}

macro_rules! real {
    ($name:literal, $($path:tt)+) => {
        ParamSpec {
            name: $name,
            key: stringify!($($path)+),
            int: false,
            get: |p| p.$($path)+,
            set: |p, v| p.$($path)+ = v,
        }
    };
}

/// The multirotor's parameters: airframe, rotors and autopilot gains.
pub const MULTIROTOR: &[ParamSpec<MultirotorParams>] = &[
    real!("MASS_KG", airframe.mass_kg),
    real!("INERTIA_XX", airframe.inertia_kg_m2[0][0]),
    real!("INERTIA_YY", airframe.inertia_kg_m2[1][1]),
    real!("INERTIA_ZZ", airframe.inertia_kg_m2[2][2]),
    ParamSpec {
        name: "INERTIA_XY",
        key: "airframe.inertia_kg_m2[0][1]",
        int: false,
        get: |p| p.airframe.inertia_kg_m2[0][1],
        set: |p, v| {
            p.airframe.inertia_kg_m2[0][1] = v;
            p.airframe.inertia_kg_m2[1][0] = v;
        },
    },
    ParamSpec {
        name: "INERTIA_XZ",
        key: "airframe.inertia_kg_m2[0][2]",
        int: false,
        get: |p| p.airframe.inertia_kg_m2[0][2],
        set: |p, v| {
            p.airframe.inertia_kg_m2[0][2] = v;
            p.airframe.inertia_kg_m2[2][0] = v;
        },
    },
    ParamSpec {
        name: "INERTIA_YZ",
        key: "airframe.inertia_kg_m2[1][2]",
        int: false,
        get: |p| p.airframe.inertia_kg_m2[1][2],
        set: |p, v| {
            p.airframe.inertia_kg_m2[1][2] = v;
            p.airframe.inertia_kg_m2[2][1] = v;
        },
    },
    real!("DRAG_X", airframe.drag_frd_n_per_mps[0]),
    real!("DRAG_Y", airframe.drag_frd_n_per_mps[1]),
    real!("DRAG_Z", airframe.drag_frd_n_per_mps[2]),
    ParamSpec {
        name: "ROT_ARM_M",
        key: "rotors.arm_length_m",
        int: false,
        get: |p| p.rotors.arm_length_m.unwrap_or(0.0),
        set: |p, v| p.rotors.arm_length_m = Some(v),
    },
    real!("ROT_KT", rotors.thrust_coeff_n_per_radps2),
    real!("ROT_KQ", rotors.torque_coeff_nm_per_radps2),
    real!("ROT_SPD_MIN", rotors.speed_min_radps),
    real!("ROT_SPD_MAX", rotors.speed_max_radps),
    real!("ROT_TAU_UP", rotors.tau_up_s),
    real!("ROT_TAU_DN", rotors.tau_down_s),
    real!("MC_RATE_HZ", control.rate_hz),
    real!("MC_POS_RATE_HZ", control.pos_rate_hz),
    real!("MC_POS_P", control.pos_p),
    real!("MC_VXY_P", control.vel_xy_p),
    real!("MC_VXY_I", control.vel_xy_i),
    real!("MC_VXY_D", control.vel_xy_d),
    real!("MC_VZ_P", control.vel_z_p),
    real!("MC_VZ_I", control.vel_z_i),
    real!("MC_VZ_D", control.vel_z_d),
    real!("MC_ATT_RP_P", control.att_rp_p),
    real!("MC_ATT_Y_P", control.att_yaw_p),
    real!("MC_RATE_RP_P", control.rate_rp_p),
    real!("MC_RATE_RP_I", control.rate_rp_i),
    real!("MC_RATE_RP_D", control.rate_rp_d),
    real!("MC_RATE_Y_P", control.rate_yaw_p),
    real!("MC_RATE_Y_I", control.rate_yaw_i),
    real!("MC_TILT_MAX", control.tilt_max_deg),
    real!("MC_SPD_XY_MAX", control.speed_xy_max_mps),
    real!("MC_SPD_UP_MAX", control.speed_up_max_mps),
    real!("MC_SPD_DN_MAX", control.speed_down_max_mps),
    real!("MC_ACC_XY_MAX", control.accel_xy_max_mps2),
    real!("MC_RATE_RP_MAX", control.rate_rp_max_degps),
    real!("MC_RATE_Y_MAX", control.rate_yaw_max_degps),
    real!("MC_LAND_SPD", control.land_speed_mps),
    real!("MC_TKO_SPD", control.takeoff_speed_mps),
];

/// The type of a generated parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeafKind {
    /// A real number.
    Real,
    /// A whole number.
    Int,
    /// A flag (0 or 1).
    Bool,
}

/// One numeric value of a params file, as a parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    /// The parameter name (at most 16 characters).
    pub name: String,
    /// The params-file key path (`aero.c_l_alpha`, `airframe.inertia_kg_m2[0][1]`).
    pub key: String,
    /// Its type.
    pub kind: LeafKind,
    /// Its value.
    pub value: Real,
}

/// A number's kind and value (`None` past f64's integers).
fn number(n: &Number) -> (LeafKind, Real) {
    match *n {
        Number::F32(x) => (LeafKind::Real, Real::from(x)),
        Number::F64(x) => (LeafKind::Real, x),
        Number::I8(x) => (LeafKind::Int, Real::from(x)),
        Number::U8(x) => (LeafKind::Int, Real::from(x)),
        Number::I16(x) => (LeafKind::Int, Real::from(x)),
        Number::U16(x) => (LeafKind::Int, Real::from(x)),
        Number::I32(x) => (LeafKind::Int, Real::from(x)),
        Number::U32(x) => (LeafKind::Int, Real::from(x)),
        Number::I64(x) => (LeafKind::Int, x as Real),
        Number::U64(x) => (LeafKind::Int, x as Real),
        Number::I128(x) => (LeafKind::Int, x as Real),
        Number::U128(x) => (LeafKind::Int, x as Real),
        // A number type added to serde's model later: a real.
        _ => (LeafKind::Real, Real::NAN),
    }
}

/// `path.key`, or `key` at the top.
fn child(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// The named children of a struct or a map with string keys, in key order.
fn named<'v>(v: &'v Value<'_>) -> Vec<(&'v str, &'v Value<'v>)> {
    let mut out: Vec<(&str, &Value)> = match v {
        Value::Struct(s) => match &s.data {
            Data::Struct { fields } => fields.iter().map(|(k, x)| (k.as_ref(), x)).collect(),
            _ => Vec::new(),
        },
        Value::Map(m) => m
            .iter()
            .filter_map(|(k, x)| match k {
                Value::String(k) => Some((k.as_ref(), x)),
                _ => None,
            })
            .collect(),
        _ => Vec::new(),
    };
    out.sort_by(|a, b| a.0.cmp(b.0));
    out
}

fn flatten(v: &Value<'_>, path: &str, out: &mut Vec<(String, LeafKind, Real)>) {
    match v {
        Value::Number(n) => {
            let (kind, x) = number(n);
            out.push((path.to_string(), kind, x));
        }
        Value::Bool(b) => {
            out.push((path.to_string(), LeafKind::Bool, Real::from(u8::from(*b))));
        }
        Value::Seq(a) | Value::Tuple(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(x, &format!("{path}[{i}]"), out);
            }
        }
        Value::Option(Some(x)) => flatten(x, path, out),
        Value::Struct(s) => match &s.data {
            Data::NewType { value } => flatten(value, path, out),
            Data::Tuple { values } => {
                for (i, x) in values.iter().enumerate() {
                    flatten(x, &format!("{path}[{i}]"), out);
                }
            }
            Data::Struct { .. } => {
                for (k, x) in named(v) {
                    flatten(x, &child(path, k), out);
                }
            }
            Data::Unit => {}
        },
        Value::Map(_) => {
            for (k, x) in named(v) {
                flatten(x, &child(path, k), out);
            }
        }
        // An enum's data sits under its variant's name (as TOML writes a
        // variant with data); a unit variant is a name, not a number.
        Value::Enum(e) => match &e.data {
            Data::Unit => {}
            Data::NewType { value } => flatten(value, &child(path, &e.variant), out),
            Data::Tuple { values } => {
                let p = child(path, &e.variant);
                for (i, x) in values.iter().enumerate() {
                    flatten(x, &format!("{p}[{i}]"), out);
                }
            }
            Data::Struct { fields } => {
                let p = child(path, &e.variant);
                let mut fields: Vec<_> = fields.iter().collect();
                fields.sort_by(|a, b| a.0.cmp(&b.0));
                for (k, x) in fields {
                    flatten(x, &child(&p, k), out);
                }
            }
        },
        Value::Option(None) | Value::Unit | Value::Char(_) | Value::String(_) | Value::Bytes(_) => {
        }
    }
}

/// The child `name` of a struct or a string-keyed map.
fn field_mut<'v, 'a>(v: &'v mut Value<'a>, name: &str) -> Option<&'v mut Value<'a>> {
    match v {
        Value::Struct(s) => match &mut s.data {
            Data::Struct { fields } => fields.iter_mut().find(|(k, _)| k == name).map(|(_, x)| x),
            _ => None,
        },
        Value::Map(m) => m
            .iter_mut()
            .find(|(k, _)| matches!(k, Value::String(k) if k == name))
            .map(|(_, x)| x),
        Value::Option(Some(x)) => field_mut(x, name),
        _ => None,
    }
}

/// Item `i` of a sequence, tuple or tuple struct.
fn item_mut<'v, 'a>(v: &'v mut Value<'a>, i: usize) -> Option<&'v mut Value<'a>> {
    match v {
        Value::Seq(a) | Value::Tuple(a) => a.get_mut(i),
        Value::Struct(s) => match &mut s.data {
            Data::Tuple { values } => values.get_mut(i),
            _ => None,
        },
        Value::Option(Some(x)) => item_mut(x, i),
        _ => None,
    }
}

/// The leaf at `key` (a key path as [`leaves`] names it: `aero.c_l_alpha`,
/// `airframe.inertia_kg_m2[0][1]`) in `v`, through options and newtypes.
fn leaf_mut<'v, 'a>(v: &'v mut Value<'a>, key: &str) -> Option<&'v mut Value<'a>> {
    let mut cur = v;
    for part in key.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        cur = field_mut(cur, name)?;
        while let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']')?;
            let i: usize = r[..end].parse().ok()?;
            cur = item_mut(cur, i)?;
            rest = &r[end + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(inner_mut(cur))
}

/// The value inside options and newtypes.
fn inner_mut<'v, 'a>(v: &'v mut Value<'a>) -> &'v mut Value<'a> {
    let wrapped = match &*v {
        Value::Option(Some(_)) => true,
        Value::Struct(s) => matches!(s.data, Data::NewType { .. }),
        _ => false,
    };
    if !wrapped {
        return v;
    }
    match v {
        Value::Option(Some(x)) => inner_mut(x),
        Value::Struct(s) => match &mut s.data {
            Data::NewType { value } => inner_mut(value),
            _ => unreachable!("a newtype, as checked"),
        },
        _ => unreachable!("an option or a newtype, as checked"),
    }
}

/// `value` as the number type of `like`, or None when it does not fit.
fn same_number(like: &Number, value: Real) -> Option<Number> {
    let i = value.round();
    macro_rules! int {
        ($v:ident, $t:ty) => {{
            let ok = i >= <$t>::MIN as Real && i <= <$t>::MAX as Real;
            ok.then(|| Number::$v(i as $t))
        }};
    }
    match like {
        Number::F32(_) => Some(Number::F32(value as f32)),
        Number::F64(_) => Some(Number::F64(value)),
        Number::I8(_) => int!(I8, i8),
        Number::U8(_) => int!(U8, u8),
        Number::I16(_) => int!(I16, i16),
        Number::U16(_) => int!(U16, u16),
        Number::I32(_) => int!(I32, i32),
        Number::U32(_) => int!(U32, u32),
        Number::I64(_) => int!(I64, i64),
        Number::U64(_) => int!(U64, u64),
        Number::I128(_) => int!(I128, i128),
        Number::U128(_) => int!(U128, u128),
        _ => None,
    }
}

/// Unit suffixes dropped from key names to make parameter names.
const UNITS: &[&str] = &[
    "_per_rad",
    "_per_s",
    "_n_per_mps",
    "_nm_per_radps2",
    "_n_per_radps2",
    "_kg_m2",
    "_mps2",
    "_radps",
    "_degps",
    "_mps",
    "_rad",
    "_deg",
    "_kg",
    "_hz",
    "_nm",
    "_m",
    "_s",
    "_n",
    "_w",
    "_v",
    "_a",
    "_ohm",
];

fn short(key: &str) -> String {
    let (body, idx): (String, String) = {
        let mut b = String::new();
        let mut i = String::new();
        let mut in_idx = false;
        for c in key.chars() {
            match c {
                '[' => in_idx = true,
                ']' => in_idx = false,
                _ if in_idx => i.push(c),
                _ => b.push(c),
            }
        }
        (b, i)
    };
    let mut parts: Vec<String> = body.split('.').map(str::to_string).collect();
    let leaf = parts.pop().unwrap_or_default();
    let mut leaf = leaf.as_str();
    for u in UNITS {
        if let Some(stripped) = leaf.strip_suffix(u)
            && !stripped.is_empty()
        {
            leaf = stripped;
            break;
        }
    }
    let section: String = parts
        .iter()
        .map(|p| p.chars().take(3).collect::<String>())
        .collect::<Vec<_>>()
        .join("_");
    let mut name = if section.is_empty() {
        leaf.to_string()
    } else {
        format!("{section}_{leaf}")
    };
    name.push_str(&idx);
    let mut name = name.to_uppercase();
    if name.len() > 16 {
        // Drop the vowels after the first letter of each word, then cut.
        let squeezed: String = name
            .split('_')
            .map(|w| {
                let mut cs = w.chars();
                let first = cs.next().map(String::from).unwrap_or_default();
                first + &cs.filter(|c| !"AEIOU".contains(*c)).collect::<String>()
            })
            .collect::<Vec<_>>()
            .join("_");
        name = squeezed.chars().take(16).collect();
    }
    name
}

/// Every numeric value of `params` as a parameter with a generated name
/// (section abbreviation + key without its unit, at most 16 characters,
/// made unique with a numeric suffix). The order and names are stable for a
/// given params schema.
pub fn leaves<T: serde::Serialize>(params: &T) -> Vec<Leaf> {
    let Ok(v) = serde_content::Serializer::new().serialize(params) else {
        return Vec::new();
    };
    let mut raw = Vec::new();
    flatten(&v, "", &mut raw);
    let mut seen = std::collections::HashSet::new();
    raw.into_iter()
        .map(|(key, kind, value)| {
            let base = short(&key);
            let mut name = base.clone();
            let mut n = 2;
            while !seen.insert(name.clone()) {
                let tag = n.to_string();
                name = format!("{}{tag}", &base[..base.len().min(16 - tag.len())]);
                n += 1;
            }
            Leaf {
                name,
                key,
                kind,
                value,
            }
        })
        .collect()
}

/// `params` with the value at `key` replaced, or None when the key is
/// unknown or the result does not deserialise.
pub fn with_leaf<T: serde::Serialize + serde::de::DeserializeOwned>(
    params: &T,
    key: &str,
    kind: LeafKind,
    value: Real,
) -> Option<T> {
    let mut v = serde_content::Serializer::new().serialize(params).ok()?;
    let leaf = leaf_mut(&mut v, key)?;
    *leaf = match (kind, &*leaf) {
        (LeafKind::Bool, _) => Value::Bool(value >= 0.5),
        (LeafKind::Real, Value::Number(n)) if matches!(n, Number::F32(_) | Number::F64(_)) => {
            Value::Number(same_number(n, value)?)
        }
        (LeafKind::Int, Value::Number(n)) => Value::Number(same_number(n, value)?),
        (LeafKind::Real, _) => Value::Number(Number::F64(value)),
        (LeafKind::Int, _) => Value::Number(Number::I64(value.round() as i64)),
    };
    serde_content::Deserializer::new(v)
        .coerce_numbers()
        .deserialize()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_fit_mavlink_and_are_unique() {
        let mut seen = std::collections::HashSet::new();
        for p in MULTIROTOR {
            assert!(p.name.len() <= 16, "{}", p.name);
            assert!(seen.insert(p.name), "duplicate {}", p.name);
            assert!(!p.key.contains(' '), "{}: key {:?}", p.name, p.key);
        }
    }

    #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Shape {
        Round,
        Square,
    }

    #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Arm {
        length_m: f64,
    }

    #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Sample {
        zeta: f64,
        count: u32,
        on: bool,
        shape: Shape,
        name: String,
        pos_m: [f64; 3],
        gain: Option<f64>,
        none: Option<f64>,
        arms: Vec<Arm>,
    }

    fn sample() -> Sample {
        Sample {
            zeta: 0.5,
            count: 3,
            on: true,
            shape: Shape::Square,
            name: "x".into(),
            pos_m: [1.0, 2.0, 3.0],
            gain: Some(4.0),
            none: None,
            arms: vec![Arm { length_m: 0.25 }],
        }
    }

    #[test]
    fn leaves_are_every_number_and_flag_in_key_order() {
        let got: Vec<(String, LeafKind, Real)> = leaves(&sample())
            .into_iter()
            .map(|l| (l.key, l.kind, l.value))
            .collect();
        let want = [
            ("arms[0].length_m", LeafKind::Real, 0.25),
            ("count", LeafKind::Int, 3.0),
            ("gain", LeafKind::Real, 4.0),
            ("on", LeafKind::Bool, 1.0),
            ("pos_m[0]", LeafKind::Real, 1.0),
            ("pos_m[1]", LeafKind::Real, 2.0),
            ("pos_m[2]", LeafKind::Real, 3.0),
            ("zeta", LeafKind::Real, 0.5),
        ];
        let want: Vec<_> = want
            .iter()
            .map(|(k, t, v)| (k.to_string(), *t, *v))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn with_leaf_changes_one_value_and_keeps_the_rest() {
        let p = sample();
        let set = |key, kind, v| with_leaf(&p, key, kind, v).expect(key);
        assert_eq!(set("zeta", LeafKind::Real, 0.7).zeta, 0.7);
        assert_eq!(set("count", LeafKind::Int, 5.4).count, 5);
        assert!(!set("on", LeafKind::Bool, 0.0).on);
        assert_eq!(set("pos_m[1]", LeafKind::Real, 9.0).pos_m, [1.0, 9.0, 3.0]);
        assert_eq!(set("gain", LeafKind::Real, 2.0).gain, Some(2.0));
        assert_eq!(
            set("arms[0].length_m", LeafKind::Real, 0.3).arms[0].length_m,
            0.3
        );
        let q = set("zeta", LeafKind::Real, 0.7);
        assert_eq!(
            (q.shape, q.name, q.none),
            (Shape::Square, "x".to_string(), None)
        );
        // Unknown keys, a negative count and a name are refused.
        assert!(with_leaf(&p, "nope", LeafKind::Real, 1.0).is_none());
        assert!(with_leaf(&p, "pos_m[3]", LeafKind::Real, 1.0).is_none());
        assert!(with_leaf(&p, "count", LeafKind::Int, -1.0).is_none());
        assert!(with_leaf(&p, "name", LeafKind::Int, 1.0).is_none());
    }
}
