//! Every params-file value as a named parameter (at most 16 characters, the
//! length ground stations show), readable and settable while running with
//! immediate effect. The mapping is documented in `docs/parameters.md`.
//!
//! The params structs are walked through serde's data model
//! ([`serde_json::Value`] as the neutral tree; no file format is involved):
//! maps come out in key order, so names and their order are stable.

use serde_json::Value;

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
}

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

fn flatten(v: &Value, path: &str, out: &mut Vec<(String, LeafKind, Real)>) {
    match v {
        Value::Number(n) => {
            let kind = if n.is_f64() {
                LeafKind::Real
            } else {
                LeafKind::Int
            };
            if let Some(x) = n.as_f64() {
                out.push((path.to_string(), kind, x));
            }
        }
        Value::Bool(b) => {
            out.push((path.to_string(), LeafKind::Bool, Real::from(u8::from(*b))));
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(x, &format!("{path}[{i}]"), out);
            }
        }
        Value::Object(t) => {
            for (k, x) in t {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                flatten(x, &p, out);
            }
        }
        Value::String(_) | Value::Null => {}
    }
}

/// The value at `key` (a leaf key path as [`leaves`] names it:
/// `aero.c_l_alpha`, `airframe.inertia_kg_m2[0][1]`) in `v`.
fn leaf_mut<'v>(v: &'v mut Value, key: &str) -> Option<&'v mut Value> {
    let mut cur = v;
    for part in key.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        cur = cur.as_object_mut()?.get_mut(name)?;
        while let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']')?;
            let i: usize = r[..end].parse().ok()?;
            cur = cur.as_array_mut()?.get_mut(i)?;
            rest = &r[end + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(cur)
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
    let Ok(v) = serde_json::to_value(params) else {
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
    let mut v = serde_json::to_value(params).ok()?;
    let new = match kind {
        LeafKind::Real => Value::from(value),
        LeafKind::Int => Value::from(value.round() as i64),
        LeafKind::Bool => Value::Bool(value >= 0.5),
    };
    *leaf_mut(&mut v, key)? = new;
    serde_json::from_value(v).ok()
}
