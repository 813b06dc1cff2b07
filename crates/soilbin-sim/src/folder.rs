//! A batch folder on disk: written aside, made durable, then moved into place, so that an
//! interrupted `simulate` never leaves a folder that reads as a delivered batch.

use crate::{BatchFile, SimError};
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The file without which a folder is no batch: written last, moved into place last.
const MANIFEST: &str = "batch.toml";

// An I/O failure injected at the n-th step of a kind (`write`, `move`), in unit tests only, so
// that an interruption midway can be tested without killing the test process.
#[cfg(test)]
thread_local! {
    pub(crate) static FAIL_AT: std::cell::Cell<Option<(&'static str, usize)>> =
        const { std::cell::Cell::new(None) };
}

fn fail_point(step: &'static str, n: usize) -> std::io::Result<()> {
    #[cfg(test)]
    if FAIL_AT.with(|f| f.get()) == Some((step, n)) {
        return Err(std::io::Error::other("injected failure"));
    }
    let _ = (step, n);
    Ok(())
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + use<> {
    let path = path.to_path_buf();
    move |source| SimError::Io { path, source }
}

fn sync_dir(dir: &Path) -> Result<(), SimError> {
    File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))
}

/// Writes `files` as the batch folder `dir`, which must not exist or be empty.
///
/// 1. The files go into a fresh hidden folder beside `dir` (`.<name>.partial-…`), batch.toml
///    last, each synced to disk; then every folder of that tree is synced.
/// 2. A `dir` that does not exist is then that folder, renamed into place (one atomic step), and
///    the parent folder is synced. An existing empty `dir` (`.`, a link to a folder, a mount
///    point) cannot be replaced without changing what the name points to, so the entries are
///    moved into it, batch.toml last, with `dir` synced before batch.toml appears and after; if a
///    move fails, the entries already moved are removed again, leaving `dir` empty.
///
/// An interruption before the last step leaves no `dir` (or an empty one, or one without
/// batch.toml), and at most a hidden partial folder that has no batch.toml either.
pub(crate) fn write_batch_folder(files: &[BatchFile], dir: &Path) -> Result<(), SimError> {
    let existing = dir.exists();
    if existing {
        let mut entries = fs::read_dir(dir).map_err(io(dir))?;
        if entries.next().is_some() {
            return Err(SimError::OutputNotEmpty(dir.to_path_buf()));
        }
    }
    // The folder itself (links and `.` resolved) and the one it sits in.
    let target = if existing {
        fs::canonicalize(dir).map_err(io(dir))?
    } else {
        std::path::absolute(dir).map_err(io(dir))?
    };
    let parent = target.parent().unwrap_or(Path::new("/")).to_path_buf();
    fs::create_dir_all(&parent).map_err(io(&parent))?;
    let name = target
        .file_name()
        .map_or_else(|| "batch".into(), |n| n.to_string_lossy().into_owned());
    // A fresh name: never a leftover of an interrupted run. Removed on drop unless kept.
    let staging = tempfile::Builder::new()
        .prefix(&format!(".{name}.partial-"))
        .tempdir_in(&parent)
        .map_err(io(&parent))?;

    // 1. Every file, batch.toml last, synced; then every folder, deepest first.
    let mut ordered: Vec<&BatchFile> = files.iter().collect();
    ordered.sort_by_key(|f| f.path == MANIFEST);
    let mut folders: Vec<PathBuf> = vec![staging.path().to_path_buf()];
    for (n, f) in ordered.iter().enumerate() {
        let path = (f.path.split('/')).fold(staging.path().to_path_buf(), |p, part| p.join(part));
        if let Some(folder) = path.parent() {
            fs::create_dir_all(folder).map_err(io(folder))?;
            for a in folder.ancestors().take_while(|a| *a != staging.path()) {
                if !folders.iter().any(|d| d == a) {
                    folders.push(a.to_path_buf());
                }
            }
        }
        fail_point("write", n)
            .and_then(|()| File::create(&path))
            .and_then(|mut file| {
                file.write_all(&f.contents)?;
                file.sync_all()
            })
            .map_err(io(&path))?;
    }
    folders.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
    for d in &folders {
        sync_dir(d)?;
    }

    // 2. Into place.
    if existing {
        move_entries(staging.path(), &target)
    } else {
        let kept = staging.keep();
        if let Err(e) = fail_point("move", 0).and_then(|()| fs::rename(&kept, &target)) {
            let _ = fs::remove_dir_all(&kept);
            return Err(io(&target)(e));
        }
        sync_dir(&parent)
    }
}

/// Moves the entries of `from` into the empty folder `to`, batch.toml last (`to` synced before
/// it appears and after); on a failure the entries already moved are removed again.
fn move_entries(from: &Path, to: &Path) -> Result<(), SimError> {
    let mut entries: Vec<PathBuf> = fs::read_dir(from)
        .map_err(io(from))?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .map_err(io(from))?;
    entries.sort_by_key(|p| p.file_name().is_some_and(|n| n == MANIFEST));
    let mut moved: Vec<PathBuf> = Vec::with_capacity(entries.len());
    let mut result = Ok(());
    for (n, entry) in entries.iter().enumerate() {
        let dest = to.join(entry.file_name().unwrap_or_default());
        let is_manifest = entry.file_name().is_some_and(|f| f == MANIFEST);
        // Everything else is durable in `to` before batch.toml makes it a batch.
        let step = if is_manifest { sync_dir(to) } else { Ok(()) }.and_then(|()| {
            fail_point("move", n)
                .and_then(|()| fs::rename(entry, &dest))
                .map_err(io(&dest))
        });
        if let Err(e) = step {
            result = Err(e);
            break;
        }
        moved.push(dest);
    }
    if result.is_err() {
        for m in moved.iter().rev() {
            let _ = fs::remove_dir_all(m).or_else(|_| fs::remove_file(m));
        }
        return result;
    }
    sync_dir(to)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    fn files() -> Vec<BatchFile> {
        [
            ("batch.toml", "batch = \"b\"\n"),
            ("run-0001.csv", "time_s\n"),
            ("plate/natural-b30.csv", "sinkage_m,pressure_Pa\n"),
            ("shear/natural-s1000.csv", "shear_disp_m,shear_stress_Pa\n"),
        ]
        .into_iter()
        .map(|(p, c)| BatchFile {
            path: p.into(),
            contents: c.as_bytes().to_vec(),
        })
        .collect()
    }

    /// Every entry under `dir`, relative, sorted (folders end in `/`).
    fn tree(dir: &Path) -> Vec<String> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                if p.is_dir() {
                    out.push(format!("{rel}/"));
                    stack.push(p);
                } else {
                    out.push(rel);
                }
            }
        }
        out.sort();
        out
    }

    fn failing_at<T>(step: &'static str, n: usize, f: impl FnOnce() -> T) -> T {
        FAIL_AT.with(|c| c.set(Some((step, n))));
        let out = f();
        FAIL_AT.with(|c| c.set(None));
        out
    }

    #[test]
    fn batch_toml_is_written_last_and_the_tree_arrives_whole() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("b");
        write_batch_folder(&files(), &out).unwrap();
        for f in files() {
            assert_eq!(
                fs::read(out.join(&f.path)).unwrap(),
                f.contents,
                "{}",
                f.path
            );
        }
        assert_eq!(tree(tmp.path()), tree_of_batch("b/"));
        // Interrupted while writing: after any file, batch.toml included (the last one), no
        // batch folder and no partial folder are left.
        for n in 0..files().len() {
            let out = tmp.path().join(format!("w{n}"));
            let err = failing_at("write", n, || write_batch_folder(&files(), &out)).unwrap_err();
            assert!(err.to_string().contains("injected failure"), "{err}");
            // The error names the file being written: batch.toml is the last one.
            let last = n + 1 == files().len();
            assert_eq!(err.to_string().contains("batch.toml"), last, "{err}");
            assert!(!out.exists(), "write {n}");
        }
        // Interrupted at the rename: nothing either.
        let out = tmp.path().join("r");
        failing_at("move", 0, || write_batch_folder(&files(), &out)).unwrap_err();
        assert!(!out.exists());
        assert_eq!(tree(tmp.path()), tree_of_batch("b/"), "nothing left beside");
    }

    fn tree_of_batch(prefix: &str) -> Vec<String> {
        let mut v: Vec<String> = [
            "",
            "batch.toml",
            "plate/",
            "plate/natural-b30.csv",
            "run-0001.csv",
            "shear/",
            "shear/natural-s1000.csv",
        ]
        .iter()
        .map(|p| format!("{prefix}{p}"))
        .collect();
        v.sort();
        v
    }

    #[test]
    fn into_an_existing_empty_folder_entries_move_batch_toml_last_or_not_at_all() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("b");
        fs::create_dir(&out).unwrap();
        // Four entries at the top (batch.toml, run-0001.csv, plate/, shear/), batch.toml moved
        // last: a failure at any move leaves the folder as it was, empty, and nothing beside.
        for n in 0..4 {
            let err = failing_at("move", n, || write_batch_folder(&files(), &out)).unwrap_err();
            assert!(err.to_string().contains("injected failure"), "{err}");
            assert_eq!(err.to_string().contains("batch.toml"), n == 3, "{err}");
            assert!(tree(&out).is_empty(), "move {n}: {:?}", tree(&out));
            assert_eq!(tree(tmp.path()), ["b/"], "move {n}");
        }
        write_batch_folder(&files(), &out).unwrap();
        assert_eq!(tree(tmp.path()), tree_of_batch("b/"));
        // And now it is not empty: refused, unchanged.
        let err = write_batch_folder(&files(), &out).unwrap_err();
        assert!(matches!(err, SimError::OutputNotEmpty(_)), "{err}");
        assert_eq!(tree(tmp.path()), tree_of_batch("b/"));
    }
}
