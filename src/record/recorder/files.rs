//! The recording's files opened safely: `O_NOFOLLOW | O_NONBLOCK`, a
//! regular file or a refusal ([`open_new`]), no FIFO, device or symbolic
//! link among the recording's names ([`refuse_special_files`]), and whole
//! files replaced through a `.tmp` and a rename ([`replace`]).

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use super::writer::Failure;
use crate::record::{EVENTS_FILE, RecordError, SUMMARY_FILE, VEHICLES_FILE};

/// Creates the recording file `path` ([`open_new`]), its error naming it.
pub(super) fn create(path: &Path) -> Result<File, RecordError> {
    open_new(path).map_err(|source| RecordError::Create {
        path: path.to_path_buf(),
        source,
    })
}

/// True for a name the recording writes: `events.jsonl`, `summary.json`,
/// `vehicles.csv`, `vehicle-N.tlog`, `truth-N.csv`, and their `.tmp`
/// files.
fn is_recording_name(name: &str) -> bool {
    let name = name.strip_suffix(".tmp").unwrap_or(name);
    let numbered = |prefix: &str, suffix: &str| {
        name.strip_prefix(prefix)
            .and_then(|r| r.strip_suffix(suffix))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    };
    name == EVENTS_FILE
        || name == SUMMARY_FILE
        || name == VEHICLES_FILE
        || numbered("vehicle-", ".tlog")
        || numbered("truth-", ".csv")
}

/// What a directory entry is, when it is not a regular file.
fn special_kind(t: std::fs::FileType) -> Option<&'static str> {
    #[cfg(unix)]
    use std::os::unix::fs::FileTypeExt;
    if t.is_file() {
        return None;
    }
    if t.is_symlink() {
        return Some("a symbolic link");
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() || t.is_block_device() {
            return Some("a device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// Refuses, before the run starts, a recording folder where a file the
/// recording would write is already something other than a regular file
/// (a FIFO would block the open or the writes for ever, a device or a
/// symbolic link would send the recording elsewhere).
pub(super) fn refuse_special_files(dir: &Path) -> Result<(), RecordError> {
    let entries = std::fs::read_dir(dir).map_err(|source| RecordError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if !is_recording_name(name) {
            continue;
        }
        if let Ok(t) = entry.file_type()
            && let Some(kind) = special_kind(t)
        {
            return Err(RecordError::Create {
                path: entry.path(),
                source: std::io::Error::other(format!(
                    "it is {kind}, not a regular file: remove it or record into another folder"
                )),
            });
        }
    }
    Ok(())
}

/// Opens `path` for writing, created or truncated, without following a
/// symbolic link and without blocking (`O_NOFOLLOW | O_NONBLOCK`: a FIFO
/// without a reader fails at once instead of waiting for one), and
/// refuses it unless it is a regular file.
///
/// # Errors
/// The open error, or one saying what the path is instead.
pub fn open_new(path: &Path) -> std::io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(|e| {
        if e.raw_os_error() == Some(libc_eloop()) {
            std::io::Error::other("it is a symbolic link, not a regular file")
        } else if e.raw_os_error() == Some(libc_enxio()) {
            std::io::Error::other("it is a FIFO (named pipe), not a regular file")
        } else {
            e
        }
    })?;
    let meta = file.metadata()?;
    if let Some(kind) = special_kind(meta.file_type()) {
        return Err(std::io::Error::other(format!(
            "it is {kind}, not a regular file"
        )));
    }
    // Only now, with a regular file: truncate (a FIFO or device is never
    // truncated or written).
    file.set_len(0)?;
    Ok(file)
}

#[cfg(unix)]
fn libc_eloop() -> i32 {
    libc::ELOOP
}
#[cfg(unix)]
fn libc_enxio() -> i32 {
    libc::ENXIO
}
#[cfg(not(unix))]
fn libc_eloop() -> i32 {
    -1
}
#[cfg(not(unix))]
fn libc_enxio() -> i32 {
    -1
}

/// Writes `bytes` to `path` through `path.tmp` and a rename.
pub(super) fn replace(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    open_new(&tmp)
        .and_then(|mut f| f.write_all(bytes))
        .map_err(|e| (tmp.clone(), e))?;
    std::fs::rename(&tmp, path).map_err(|e| (path.to_path_buf(), e))
}
