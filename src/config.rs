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
    #[error("{file}: {key}: {message}")]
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
        let mut message = inner.message().to_string();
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
        ConfigError::invalid(file, key, e.into_inner().message().to_string())
    })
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
