//! Airframe params files: one TOML per airframe, units in the key names,
//! unknown keys rejected, every value range-checked by the core
//! ([`crate::params`]). Built-in airframes are compiled in by name.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::config::{ConfigError, from_value, parse_toml, read_file};
use crate::params::{VehicleKind, VehicleParams};

/// The built-in params files, by name.
pub const BUILTIN: &[(&str, &str)] = &[
    ("quad", include_str!("../params/quad.toml")),
    ("hexa", include_str!("../params/hexa.toml")),
    ("rover", include_str!("../params/rover.toml")),
    ("rover_skid", include_str!("../params/rover_skid.toml")),
    ("boat", include_str!("../params/boat.toml")),
    ("plane", include_str!("../params/plane.toml")),
];

#[derive(Deserialize)]
struct KindOnly {
    kind: Option<String>,
}

/// Where a params set came from, for error messages.
#[derive(Debug, Clone)]
pub struct Source {
    /// The file (or `<built-in NAME>`).
    pub file: PathBuf,
    /// The key prefix inside that file (empty for a whole params file).
    pub prefix: String,
}

/// Parses a params document given as a TOML value (a whole file, or an
/// inline table in a scenario).
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn from_toml_value(src: &Source, value: toml::Value) -> Result<VehicleParams, ConfigError> {
    let key = |k: &str| {
        if src.prefix.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", src.prefix)
        }
    };
    let kind: KindOnly = from_value(&src.file, &src.prefix, value.clone())?;
    let quoted: Vec<String> = VehicleKind::ALL
        .iter()
        .map(|k| format!("\"{}\"", k.name()))
        .collect();
    let Some(name) = kind.kind else {
        let (last, rest) = quoted.split_last().expect("at least one kind");
        return Err(ConfigError::invalid(
            &src.file,
            key("kind"),
            format!("missing key: expected {} or {last}", rest.join(", ")),
        ));
    };
    let Some(kind) = VehicleKind::ALL.into_iter().find(|k| k.name() == name) else {
        return Err(ConfigError::invalid(
            &src.file,
            key("kind"),
            format!("expected one of {}, got \"{name}\"", quoted.join(", ")),
        ));
    };
    let (file, prefix) = (&src.file, src.prefix.as_str());
    let params = match kind {
        VehicleKind::Multirotor => VehicleParams::Multirotor(from_value(file, prefix, value)?),
        VehicleKind::FixedWing => VehicleParams::FixedWing(from_value(file, prefix, value)?),
        VehicleKind::Rover => VehicleParams::Rover(from_value(file, prefix, value)?),
        VehicleKind::Boat => VehicleParams::Boat(from_value(file, prefix, value)?),
    };
    params
        .validate(prefix)
        .map_err(|e| ConfigError::from_param(file, e))?;
    Ok(params)
}

/// Loads params by built-in name (`quad`) or by path (relative paths are
/// taken from `base_dir`). A file that exists wins over a built-in name.
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn load(name_or_path: &str, base_dir: &Path) -> Result<VehicleParams, ConfigError> {
    let path = base_dir.join(name_or_path);
    let (file, text) = if path.is_file() {
        let text = read_file(&path)?;
        (path, text)
    } else if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
        (
            PathBuf::from(format!("<built-in {name_or_path}>")),
            (*text).to_string(),
        )
    } else {
        let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
        return Err(ConfigError::Read {
            file: path,
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "no such params file, and not a built-in airframe (built-ins: {})",
                    names.join(", ")
                ),
            ),
        });
    };
    let value: toml::Value = parse_toml(&file, &text)?;
    from_toml_value(
        &Source {
            file: file.clone(),
            prefix: String::new(),
        },
        value,
    )
    .map_err(|e| e.with_line(&file, &text))
}
