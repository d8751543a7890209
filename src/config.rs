//! Loading TOML configuration with errors that name the file, the key path
//! and what was expected.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::params::{self, check::ParamError};

/// A configuration error: which file, which key, what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file was read but a key is missing, unknown, of the wrong type or
    /// out of range.
    #[error("{}: {}{message}", .file.display(), key_prefix(.key))]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The key path, dotted (`airframe.mass_kg`, `fleet[1].count`), or
        /// `(document)` for a syntax error.
        key: String,
        /// What was expected.
        message: String,
    },
}

/// `key: `, or nothing for an error about a whole command-line flag (an
/// empty key: `--runs: expected 1 to 100000 runs, got 0`).
fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}

impl ConfigError {
    /// An invalid-value error.
    pub fn invalid(file: &Path, key: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            file: file.to_path_buf(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// A [`ParamError`] found in `file`.
    pub fn from_param(file: &Path, e: ParamError) -> Self {
        Self::invalid(file, e.key, e.message)
    }

    /// The error with the line of its key in `text` (the text of `file`)
    /// appended, `(line N)`, when the error is about a key of `file` and
    /// names no line yet (nor a line of another file it quotes). A key missing from the text gets the line of the
    /// nearest table that holds it.
    #[must_use]
    pub fn with_line(self, file: &Path, text: &str) -> Self {
        match self {
            Self::Invalid {
                file: f,
                key,
                mut message,
            } if f == file && !message.contains("line ") => {
                if let Some(line) = key_line(text, &key) {
                    message.push_str(&format!(" (line {line})"));
                }
                Self::Invalid {
                    file: f,
                    key,
                    message,
                }
            }
            other => other,
        }
    }

    /// The key path, when the error has one.
    pub fn key(&self) -> Option<&str> {
        match self {
            Self::Invalid { key, .. } => Some(key),
            Self::Read { .. } => None,
        }
    }
}

/// Largest configuration file read (scenario, params, mission), bytes: 16 MiB.
pub const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Reads a configuration file to a string: only a regular file (not a
/// device, FIFO, socket or folder, so `/dev/zero` or a pipe cannot make a
/// load read for ever) of at most [`MAX_FILE_BYTES`].
///
/// # Errors
/// [`ConfigError::Read`] naming the file: the I/O error, a file that is not a
/// regular file, one larger than [`MAX_FILE_BYTES`], or one that is not UTF-8.
pub fn read_file(file: &Path) -> Result<String, ConfigError> {
    let bytes = read_bytes(file, MAX_FILE_BYTES)?;
    String::from_utf8(bytes).map_err(|e| ConfigError::Read {
        file: file.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text: {e}"),
        ),
    })
}

/// Largest height-map file read (an SRTM 1" tile is 25.9 MB), bytes:
/// 64 MiB.
pub const MAX_TERRAIN_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// Reads a data file (a height map) of at most `max_bytes`, only from a
/// regular file, as [`read_file`] does.
///
/// # Errors
/// [`ConfigError::Read`] naming the file, as [`read_file`].
pub fn read_bytes(file: &Path, max_bytes: u64) -> Result<Vec<u8>, ConfigError> {
    use std::io::Read;
    let fail = |source: std::io::Error| ConfigError::Read {
        file: file.to_path_buf(),
        source,
    };
    let refuse = |kind: std::io::ErrorKind, why: String| fail(std::io::Error::new(kind, why));
    let not_regular = || {
        refuse(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a device, FIFO, socket or folder); \
             configuration is read only from regular files"
                .into(),
        )
    };
    let too_large = |len: u64| {
        refuse(
            std::io::ErrorKind::InvalidData,
            format!(
                "{len} bytes or more: larger than the {max_bytes}-byte limit ({} MiB)",
                max_bytes >> 20
            ),
        )
    };
    // Checked before opening, because opening a FIFO blocks until a writer
    // comes; and again on the open file, in case it was swapped in between.
    let meta = std::fs::metadata(file).map_err(fail)?;
    if !meta.is_file() {
        return Err(not_regular());
    }
    if meta.len() > max_bytes {
        return Err(too_large(meta.len()));
    }
    let f = std::fs::File::open(file).map_err(fail)?;
    let meta = f.metadata().map_err(fail)?;
    if !meta.is_file() {
        return Err(not_regular());
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    f.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(fail)?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Deserialises TOML `text` (that came from `file`) into `T`, tracking the
/// key path of any error.
///
/// # Errors
/// [`ConfigError::Invalid`] with the dotted key path and the message.
pub fn parse_toml<T: DeserializeOwned>(file: &Path, text: &str) -> Result<T, ConfigError> {
    let de = toml::Deserializer::parse(text).map_err(|e| syntax_error(file, text, &e))?;
    // No key of any file takes a non-finite number (TOML allows them).
    if let Ok(doc) = toml::from_str::<toml::Value>(text)
        && let Some((key, value)) = params::check::first_non_finite(&doc)
    {
        return Err(ConfigError::invalid(
            file,
            key,
            params::check::not_finite_message(value),
        ));
    }
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let key = if path.is_empty() || path == "." {
            "(document)".to_string()
        } else {
            path
        };
        let mut message = plain_words(inner.message());
        if let Some(span) = inner.span() {
            message.push_str(&format!(" (line {})", line_of(text, span.start)));
        }
        ConfigError::invalid(file, key, message)
    })
}

/// Deserialises a TOML value (an inline table, say) found at `key` in `file`.
///
/// # Errors
/// [`ConfigError::Invalid`] with `key` prefixed to the inner key path.
pub fn from_value<T: DeserializeOwned>(
    file: &Path,
    key: &str,
    value: toml::Value,
) -> Result<T, ConfigError> {
    if let Some((inner, v)) = params::check::first_non_finite(&value) {
        let at = match (key.is_empty(), inner.is_empty()) {
            (true, _) => inner,
            (false, true) => key.to_string(),
            (false, false) => format!("{key}.{inner}"),
        };
        return Err(ConfigError::invalid(
            file,
            at,
            params::check::not_finite_message(v),
        ));
    }
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let key = match (key.is_empty(), path.is_empty() || path == ".") {
            (_, true) if key.is_empty() => "(document)".to_string(),
            (_, true) => key.to_string(),
            (true, false) => path,
            (false, false) => format!("{key}.{path}"),
        };
        ConfigError::invalid(file, key, plain_words(e.into_inner().message()))
    })
}

/// A serde message in plain words: Rust's type names (`expected u32`,
/// `expected f64`, `struct HomeSection`) as what a TOML file holds.
pub fn plain_words(message: &str) -> String {
    const WORDS: &[(&str, &str)] = &[
        ("expected u8", "expected a whole number from 0 to 255"),
        ("expected u16", "expected a whole number from 0 to 65535"),
        ("expected u32", "expected a whole number ≥ 0"),
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected usize", "expected a whole number ≥ 0"),
        ("expected i8", "expected a whole number"),
        ("expected i16", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("expected i64", "expected a whole number"),
        ("expected isize", "expected a whole number"),
        ("expected f32", "expected a number"),
        ("expected f64", "expected a number"),
        ("expected a sequence", "expected an array"),
        ("expected a map", "expected a table"),
    ];
    let mut out = message.to_string();
    for (rust, plain) in WORDS {
        // Whole words only: `expected u8` but not `expected u8x`.
        let mut from = 0;
        while let Some(i) = out[from..].find(rust).map(|i| i + from) {
            let end = i + rust.len();
            if out[end..].starts_with(|c: char| c.is_alphanumeric() || c == '_') {
                from = end;
                continue;
            }
            out.replace_range(i..end, plain);
            from = i + plain.len();
        }
    }
    // `expected struct HomeSection`, `expected enum Flavor`: the Rust type.
    for what in ["struct ", "enum "] {
        let needle = format!("expected {what}");
        while let Some(i) = out.find(&needle) {
            let name_end = out[i + needle.len()..]
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .map_or(out.len(), |k| i + needle.len() + k);
            let plain = if what == "struct " {
                "expected a table"
            } else {
                "expected one of the listed values"
            };
            out.replace_range(i..name_end, plain);
        }
    }
    out
}

/// The 1-based line of `key` (a dotted path with `[i]` indices, as in
/// [`ConfigError::Invalid`]) in TOML `text`: of its value, or of the
/// nearest enclosing value that is present.
pub fn key_line(text: &str, key: &str) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    if key.is_empty() || key.starts_with('(') {
        return None;
    }
    let doc = DeTable::parse(text).ok()?;
    let span = doc.span();
    let root = toml::Spanned::new(span, DeValue::Table(doc.into_inner()));
    let mut cur = &root;
    let mut found = None;
    for seg in key_segments(key) {
        let next = match seg {
            Segment::Key(k) => cur.get_ref().get(k),
            Segment::Index(i) => cur.get_ref().get(i),
        };
        match next {
            Some(v) => {
                found = Some(v.span().start);
                cur = v;
            }
            None => break,
        }
    }
    found.map(|o| line_of(text, o))
}

enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

/// `fleet[1].inline.airframe.mass_kg` as keys and indices.
fn key_segments(key: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = part.split_once('[').map_or((part, ""), |(n, r)| (n, r));
        if !name.is_empty() {
            out.push(Segment::Key(name));
        }
        while let Some((idx, after)) = rest.split_once(']') {
            match idx.parse() {
                Ok(i) => out.push(Segment::Index(i)),
                Err(_) => return out,
            }
            rest = after.strip_prefix('[').unwrap_or(after);
        }
    }
    out
}

fn syntax_error(file: &Path, text: &str, e: &toml::de::Error) -> ConfigError {
    let mut message = format!("invalid TOML: {}", e.message());
    if let Some(span) = e.span() {
        message.push_str(&format!(" (line {})", line_of(text, span.start)));
    }
    ConfigError::invalid(file, "(document)", message)
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Collects range checks on values that parsed, naming the file and the
/// key of the first failure: [`params::check::Checker`] with a file.
pub struct Checker<'a> {
    file: &'a Path,
    inner: params::check::Checker,
}

impl<'a> Checker<'a> {
    /// A checker for keys under `prefix` (empty for the top level).
    pub fn new(file: &'a Path, prefix: impl Into<String>) -> Self {
        Self {
            file,
            inner: params::check::Checker::new(prefix),
        }
    }

    fn at<T>(&self, r: Result<T, ParamError>) -> Result<T, ConfigError> {
        r.map_err(|e| ConfigError::from_param(self.file, e))
    }

    /// Fails unless `value` is finite and > 0.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the key.
    pub fn positive(&self, key: &str, value: f64) -> Result<(), ConfigError> {
        self.at(self.inner.positive(key, value))
    }

    /// Fails unless `value` is finite and ≥ 0.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the key.
    pub fn non_negative(&self, key: &str, value: f64) -> Result<(), ConfigError> {
        self.at(self.inner.non_negative(key, value))
    }

    /// Fails unless `value` is finite and within `[lo, hi]`.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the key.
    pub fn within(&self, key: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
        self.at(self.inner.within(key, value, lo, hi))
    }

    /// Fails unless `value` is finite.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the key.
    pub fn finite(&self, key: &str, value: f64) -> Result<(), ConfigError> {
        self.at(self.inner.finite(key, value))
    }

    /// An error at `key` under this checker's prefix.
    pub fn fail(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError::from_param(self.file, self.inner.fail(key, message))
    }
}
