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

/// Defaults that an autopilot flavour gives one vehicle kind's params, by
/// params-file key (`control.pos_p`): they replace a built-in airframe's
/// values and fill the keys a user's params file or inline table leaves
/// out, so whatever the user writes wins.
#[derive(Debug, Clone, Copy)]
pub struct ParamDefaults {
    /// The kind they apply to (other kinds are left alone).
    pub kind: VehicleKind,
    /// The table of the params file the keys are in (`control`).
    pub table: &'static str,
    /// The keys and their values, in the file's units.
    pub values: &'static [(&'static str, f64)],
}

impl ParamDefaults {
    /// Writes the defaults into a params document: over the document's own
    /// values when `replace` (a built-in airframe), else only where the
    /// document has no value. A document of another kind, or one whose
    /// table is not a table (refused later by the parser), is left alone.
    pub fn apply(&self, doc: &mut toml::Value, replace: bool) {
        let Some(root) = doc.as_table_mut() else {
            return;
        };
        if root.get("kind").and_then(toml::Value::as_str) != Some(self.kind.name()) {
            return;
        }
        let table = root
            .entry(self.table)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let Some(table) = table.as_table_mut() else {
            return;
        };
        for &(k, v) in self.values {
            if replace || !table.contains_key(k) {
                table.insert(k.to_string(), toml::Value::Float(v));
            }
        }
    }
}

/// Parses an inline params table as [`from_toml_value`] does, with a
/// flavour's defaults filling the keys it leaves out.
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn from_toml_value_with(
    src: &Source,
    mut value: toml::Value,
    defaults: Option<&ParamDefaults>,
) -> Result<VehicleParams, ConfigError> {
    if let Some(d) = defaults {
        d.apply(&mut value, false);
    }
    from_toml_value(src, value)
}

/// Loads params by built-in name (`quad`) or by path (relative paths are
/// taken from `base_dir`). A file that exists wins over a built-in name.
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn load(name_or_path: &str, base_dir: &Path) -> Result<VehicleParams, ConfigError> {
    load_with(name_or_path, base_dir, None)
}

/// Loads params as [`load`] does, with a flavour's defaults: they replace
/// a built-in airframe's values and fill only the keys a params file
/// leaves out (the file's own values win).
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn load_with(
    name_or_path: &str,
    base_dir: &Path,
    defaults: Option<&ParamDefaults>,
) -> Result<VehicleParams, ConfigError> {
    let path = base_dir.join(name_or_path);
    let (file, text, builtin) = if path.is_file() {
        let text = read_file(&path)?;
        (path, text, false)
    } else if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
        (
            PathBuf::from(format!("<built-in {name_or_path}>")),
            (*text).to_string(),
            true,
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
    let mut value: toml::Value = parse_toml(&file, &text)?;
    if let Some(d) = defaults {
        d.apply(&mut value, builtin);
    }
    from_toml_value(
        &Source {
            file: file.clone(),
            prefix: String::new(),
        },
        value,
    )
    .map_err(|e| e.with_line(&file, &text))
}
