//! The one way soilbin replaces a file: a temporary file beside it, written, flushed and
//! fsynced, renamed over the target, then the folder fsynced. A reader sees the old file or the
//! new one, never a part; after a crash the new file is either wholly there or not at all.
//! A long output is synced ahead as it is written ([`soilbin_ingest::SyncAhead`]), so that the
//! final fsync waits for its tail only while the rest went to disk beside the command's own
//! work.
//!
//! Every command that writes a file goes through [`write_atomic`] (libraries write to an
//! `impl Write`); errors name the file the user asked for, never the temporary name.
//! [`check_output`] checks a path before anything is written, so that a command with several
//! outputs refuses a bad one before writing the others.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What a writer closure may fail with (an I/O, CSV or encoding error).
pub type WriteError = Box<dyn std::error::Error + Send + Sync>;

/// Why an output cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The path is refused before anything is written (`flag` names the option; `why` starts
    /// with its separator, `": ..."` or `" is ..."`).
    #[error("{flag} {}{why}", path.display())]
    Refused {
        /// The option, e.g. `--out`.
        flag: String,
        /// The path given.
        path: PathBuf,
        /// Why, with what was expected.
        why: String,
    },
    /// Writing failed; the old file (if any) is unchanged.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file the user asked for.
        path: PathBuf,
        /// What failed.
        source: WriteError,
    },
    /// The path cannot be resolved.
    #[error("{flag} {}: {source}", path.display())]
    Resolve {
        /// The option.
        flag: String,
        /// The path given.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

fn refused(flag: &str, path: &Path, why: String) -> OutputError {
    OutputError::Refused {
        flag: flag.to_string(),
        path: path.to_path_buf(),
        why,
    }
}

/// The folder `path` is written into (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// An I/O error without the path some libraries put into its text (tempfile appends
/// ` at path "<temporary file>"`): the OS error's own words.
fn plain(e: &std::io::Error) -> std::io::Error {
    if let Some(code) = e.raw_os_error() {
        return std::io::Error::from_raw_os_error(code);
    }
    let text = e
        .get_ref()
        .map_or_else(|| e.to_string(), ToString::to_string);
    let text = text.find(" at path ").map_or(text.as_str(), |i| &text[..i]);
    std::io::Error::new(e.kind(), text.to_string())
}

/// Refuses an output path that cannot be written: its folder missing or not a folder, or the
/// path itself a folder. `flag` names the option in the message (e.g. `--truth`).
pub fn check_output(flag: &str, path: &Path) -> Result<(), OutputError> {
    let dir = folder_of(path);
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(refused(
                flag,
                path,
                format!(": {} is a file, not a folder", dir.display()),
            ));
        }
        Err(_) => {
            return Err(refused(
                flag,
                path,
                format!(
                    ": the folder {} does not exist: expected an existing folder",
                    dir.display()
                ),
            ));
        }
    }
    if path.is_dir() {
        return Err(refused(
            flag,
            path,
            ": it is a folder: expected a file name".into(),
        ));
    }
    Ok(())
}

/// Checks an output folder before the slow part: an existing folder whose `fixed` outputs can
/// be written, or a path that can be created (its deepest existing ancestor a folder).
pub fn check_output_folder(flag: &str, out: &Path, fixed: &[&str]) -> Result<(), OutputError> {
    if out.is_dir() {
        for name in fixed {
            check_output(flag, &out.join(name))?;
        }
        return Ok(());
    }
    if out.exists() {
        return Err(refused(
            flag,
            out,
            ": it is a file: expected a folder (created if missing)".into(),
        ));
    }
    let existing = out
        .ancestors()
        .skip(1)
        .map(|a| {
            if a.as_os_str().is_empty() {
                Path::new(".")
            } else {
                a
            }
        })
        .find(|a| a.exists())
        .unwrap_or(Path::new("."));
    if !existing.is_dir() {
        return Err(refused(
            flag,
            out,
            format!(": {} is a file, not a folder", existing.display()),
        ));
    }
    Ok(())
}

/// Refuses an output path inside a folder the command reads (e.g. `--out` inside
/// `--catalog`): writing there could replace the folder's own files (its manifest) and leave it
/// unreadable. Compares [`resolved`] paths, so links, `.` and `..` do not get around it.
pub fn refuse_inside(
    out_flag: &str,
    out: &Path,
    folder_flag: &str,
    folder: &Path,
) -> Result<(), OutputError> {
    let o = resolved(out).map_err(|source| OutputError::Resolve {
        flag: out_flag.into(),
        path: out.into(),
        source,
    })?;
    let f = resolved(folder).map_err(|source| OutputError::Resolve {
        flag: folder_flag.into(),
        path: folder.into(),
        source,
    })?;
    if o.starts_with(&f) {
        return Err(refused(
            out_flag,
            out,
            format!(
                " is inside the {folder_flag} folder {}: expected a path outside it (writing there would change what the command reads)",
                folder.display()
            ),
        ));
    }
    Ok(())
}

/// Refuses an output that is one of the inputs (it would be overwritten).
pub fn refuse_same(
    out_flag: &str,
    out: &Path,
    input_flag: &str,
    input: &Path,
) -> Result<(), OutputError> {
    let resolve = |flag: &str, p: &Path| {
        resolved(p).map_err(|source| OutputError::Resolve {
            flag: flag.into(),
            path: p.into(),
            source,
        })
    };
    if resolve(out_flag, out)? == resolve(input_flag, input)? {
        return Err(refused(
            out_flag,
            out,
            format!(
                " is the {input_flag} file: expected another file (the input would be overwritten)"
            ),
        ));
    }
    Ok(())
}

/// Writes `path` atomically with what `write` produces (see the module documentation).
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> Result<(), WriteError>,
) -> Result<(), OutputError> {
    let dir = folder_of(path);
    let fail = |e: &std::io::Error| OutputError::Write {
        path: path.to_path_buf(),
        source: Box::new(plain(e)),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // A temporary file is private (0600); an output is an ordinary file (0666 less the umask).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir).map_err(|e| fail(&e))?;
    {
        let mut w = soilbin_ingest::SyncAhead::new(tmp.as_file(), SYNC_AHEAD_BYTES);
        write(&mut w).map_err(|source| OutputError::Write {
            path: path.to_path_buf(),
            source,
        })?;
        w.finish().map_err(|e| fail(&e))?;
    }
    tmp.persist(path).map_err(|e| fail(&e.error))?;
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| fail(&e))?;
    Ok(())
}

/// Bytes written between two syncs ahead.
const SYNC_AHEAD_BYTES: usize = 512 * 1024;

/// [`write_atomic`] of bytes.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, |w| Ok(w.write_all(bytes)?))
}

/// `path` as the file system will resolve it, whether or not it exists yet: its deepest existing
/// ancestor canonicalized (links and `..` resolved; a dangling link followed by hand), the rest
/// appended with `.` and `..` applied (they name no link, since nothing there exists).
pub fn resolved(path: &Path) -> std::io::Result<PathBuf> {
    resolved_within(path, 0)
}

fn resolved_within(path: &Path, depth: u32) -> std::io::Result<PathBuf> {
    let abs = std::path::absolute(path)?;
    let mut base = abs.as_path();
    let mut rest = Vec::new();
    // symlink_metadata: a dangling link exists as a link.
    while base.symlink_metadata().is_err() {
        match (base.parent(), base.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                base = parent;
            }
            // A path ending in `..`: step up without a name.
            (Some(parent), None) => {
                rest.push("..".into());
                base = parent;
            }
            (None, _) => break,
        }
    }
    let mut out = match std::fs::canonicalize(base) {
        Ok(p) => p,
        Err(_) if base.is_symlink() && depth < 40 => {
            let to = std::fs::read_link(base)?;
            let to = base.parent().map_or(to.clone(), |p| p.join(&to));
            resolved_within(&to, depth + 1)?
        }
        Err(e) => return Err(e),
    };
    for part in rest.iter().rev() {
        if part == ".." {
            out.pop();
        } else if part != "." {
            out.push(part);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn replaces_whole_and_names_the_target_not_the_temporary_file() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("x.csv");
        std::fs::write(&out, "old").unwrap();
        write_atomic(&out, |w: &mut dyn Write| Ok(w.write_all(b"new")?)).unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "new");
        // A failing writer leaves the old file and no temporary file.
        std::fs::write(&out, "old").unwrap();
        let e = write_atomic(&out, |_| Err("the data ran out".into())).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("cannot write {}: the data ran out", out.display())
        );
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
        let names: Vec<_> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, [std::ffi::OsString::from("x.csv")]);
        // A folder that does not exist: the message names the file asked for only.
        let missing = d.path().join("no/such/x.csv");
        let e = write_atomic(&missing, |_| Ok(())).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "cannot write {}: No such file or directory (os error 2)",
                missing.display()
            )
        );
        // The temporary file would be `.x.csv.<random>.tmp`.
        assert!(!e.contains(".x.csv."), "{e}");
        let e = check_output("--truth", &missing).unwrap_err().to_string();
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn refuses_an_output_inside_the_folder_it_reads_and_an_output_that_is_an_input() {
        let d = tempfile::tempdir().unwrap();
        let cat = d.path().join("cat");
        std::fs::create_dir(&cat).unwrap();
        let inside = cat.join("sub/../manifest.json");
        let e = refuse_inside("--out", &inside, "--catalog", &cat)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is inside the --catalog folder"), "{e}");
        assert!(refuse_inside("--out", &d.path().join("x.json"), "--catalog", &cat).is_ok());
        let input = d.path().join("points.csv");
        std::fs::write(&input, "x").unwrap();
        let same = d.path().join("./points.csv");
        let e = refuse_same("--out", &same, "--points", &input)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is the --points file"), "{e}");
    }
}
