//! How a batch stands against the catalog's committed batch of the same name: new, unchanged,
//! the same files in other line endings, or conflicting. [`super::CatalogWriter::ingest`] acts
//! on it; `ingest --check --catalog` reports it without writing.
//!
//! The manifest records each raw file's size and SHA-256 as delivered, not its content, so a
//! file that differs from the committed one is tested for line endings by hashing this copy
//! with its line endings converted (CRLF → LF, and LF → CRLF): when one of the two is the
//! committed file, the files differ only in line endings (a copy through git with `autocrlf`,
//! an editor on another system). A committed file with mixed line endings is not recognised
//! that way and stays a conflict.

use super::manifest::{BatchEntry, ManifestFile};
use super::{CatalogError, FileChange, diff_files};
use crate::IngestedBatch;
use std::fmt;
use std::path::Path;

/// The line endings a file uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineEndings {
    /// `\r\n` (Windows).
    Crlf,
    /// `\n`.
    Lf,
}

impl fmt::Display for LineEndings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LineEndings::Crlf => "CRLF",
            LineEndings::Lf => "LF",
        })
    }
}

/// A file of the batch that is the committed file with other line endings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LineEndingChange {
    /// Path relative to the batch folder.
    pub path: String,
    /// The line endings of the batch's copy.
    pub batch: LineEndings,
    /// The line endings of the committed copy.
    pub catalog: LineEndings,
}

/// How a batch stands against the catalog.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BatchStatus {
    /// No batch of that name in the catalog.
    New,
    /// The same raw files (paths, sizes, SHA-256): an ingest writes nothing.
    Unchanged {
        /// Number of raw files (batch.toml included).
        files: usize,
    },
    /// The same paths, and every file that differs is the committed file with other line
    /// endings: the same data; an ingest writes nothing unless `--replace`.
    LineEndingsOnly(Vec<LineEndingChange>),
    /// Other content: an ingest refuses it unless `--replace`.
    Conflicting {
        /// The files whose content differs (changed, added, removed).
        changes: Vec<FileChange>,
        /// The files that differ only in line endings besides.
        line_endings: Vec<LineEndingChange>,
    },
}

impl BatchStatus {
    /// One word for the status: `new`, `unchanged`, `line-endings-only`, `conflicting`.
    pub fn word(&self) -> &'static str {
        match self {
            BatchStatus::New => "new",
            BatchStatus::Unchanged { .. } => "unchanged",
            BatchStatus::LineEndingsOnly(_) => "line-endings-only",
            BatchStatus::Conflicting { .. } => "conflicting",
        }
    }

    /// What `soilbin ingest` (without `--replace`) does with the batch.
    pub fn ingest_does(&self) -> &'static str {
        match self {
            BatchStatus::New => "ingest adds it",
            BatchStatus::Unchanged { .. } => "ingest writes nothing",
            BatchStatus::LineEndingsOnly(_) => {
                "ingest writes nothing (--replace records this copy's hashes)"
            }
            BatchStatus::Conflicting { .. } => "ingest refuses it unless --replace",
        }
    }
}

/// After the batch name: `is new: not in the catalog`, `is unchanged: …`, `is already in the
/// catalog; its files differ only in line endings (CRLF here, LF in the catalog: run-0002.csv,
/// …)`, `is conflicting: already in the catalog with different content (run-0004.csv
/// changed)`.
impl fmt::Display for BatchStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BatchStatus::New => f.write_str("is new: not in the catalog"),
            BatchStatus::Unchanged { files } => write!(
                f,
                "is unchanged: already in the catalog with identical content ({files} files)"
            ),
            BatchStatus::LineEndingsOnly(changes) => write!(
                f,
                "is already in the catalog; its files differ only in line endings ({})",
                describe_line_endings(changes)
            ),
            BatchStatus::Conflicting {
                changes,
                line_endings,
            } => write!(
                f,
                "is conflicting: already in the catalog with different content ({})",
                describe_changes(changes, line_endings)
            ),
        }
    }
}

/// `run-0004.csv changed, extra.csv added` and, where files differ only in line endings too,
/// `; besides, 2 files differ only in line endings (CRLF here, LF in the catalog: …)`.
pub(crate) fn describe_changes(
    changes: &[FileChange],
    line_endings: &[LineEndingChange],
) -> String {
    let mut out = changes
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    if !line_endings.is_empty() {
        out.push_str(&format!(
            "; besides, {} differ{} only in line endings ({})",
            match line_endings.len() {
                1 => "1 file".to_string(),
                n => format!("{n} files"),
            },
            if line_endings.len() == 1 { "s" } else { "" },
            describe_line_endings(line_endings)
        ));
    }
    out
}

/// `CRLF here, LF in the catalog: a, b, c and 4 more` (and `; LF here, CRLF in the catalog: …`
/// where some go the other way).
fn describe_line_endings(changes: &[LineEndingChange]) -> String {
    let mut parts = Vec::new();
    for (here, there) in [
        (LineEndings::Crlf, LineEndings::Lf),
        (LineEndings::Lf, LineEndings::Crlf),
    ] {
        let paths: Vec<&str> = (changes.iter())
            .filter(|c| c.batch == here && c.catalog == there)
            .map(|c| c.path.as_str())
            .collect();
        if !paths.is_empty() {
            parts.push(format!(
                "{here} here, {there} in the catalog: {}",
                first_three(&paths)
            ));
        }
    }
    parts.join("; ")
}

/// `a, b, c and 4 more`.
fn first_three(paths: &[&str]) -> String {
    let shown = paths.iter().take(3).copied().collect::<Vec<_>>().join(", ");
    match paths.len() {
        0..=3 => shown,
        n => format!("{shown} and {} more", n - 3),
    }
}

/// How `batch` stands against `committed`, the catalog's batch of the same name (`None`: there
/// is none). A file that differs is read again from the batch folder to test its line
/// endings; one that cannot be read, or no longer has the hash `batch` recorded, is a change.
pub fn batch_status(batch: &IngestedBatch, committed: Option<&BatchEntry>) -> BatchStatus {
    let Some(old) = committed else {
        return BatchStatus::New;
    };
    let new: Vec<ManifestFile> = batch.files.iter().map(ManifestFile::from).collect();
    let changes = diff_files(&old.files, &new);
    if changes.is_empty() {
        return BatchStatus::Unchanged { files: new.len() };
    }
    let mut endings = Vec::new();
    let mut content = Vec::new();
    for c in changes {
        let ending = match &c {
            FileChange::Changed(path) => {
                let here = new.iter().find(|f| &f.path == path);
                let there = old.files.iter().find(|f| &f.path == path);
                here.zip(there)
                    .and_then(|(h, t)| line_endings_only(batch, h, t))
            }
            FileChange::Added(_) | FileChange::Removed(_) => None,
        };
        match ending {
            Some(e) => endings.push(e),
            None => content.push(c),
        }
    }
    // In the batch's file order (batch.toml first), as everything else names its files.
    endings.sort_by_key(|e| new.iter().position(|f| f.path == e.path));
    if content.is_empty() {
        BatchStatus::LineEndingsOnly(endings)
    } else {
        BatchStatus::Conflicting {
            changes: content,
            line_endings: endings,
        }
    }
}

/// How `batch` stands against the catalog at `root`, read without writing anything: a folder
/// that does not exist yet, or has no manifest.json, holds no batch (an ingest would create
/// the catalog there). The folder mix-ups an ingest refuses ([`super::check_folders`]) are
/// refused here too.
pub fn status_in(root: &Path, batch: &IngestedBatch) -> Result<BatchStatus, CatalogError> {
    super::check_folders(&batch.source_dir, root)?;
    let manifest = if root.exists() {
        super::check_folder_path(root)?;
        super::read_manifest_opt(root)?.unwrap_or_default()
    } else {
        super::Manifest::default()
    };
    Ok(batch_status(batch, manifest.batch(&batch.name)))
}

/// `Some` when the batch's file `here` (read again from the batch folder) is the committed
/// file `there` with its line endings converted.
fn line_endings_only(
    batch: &IngestedBatch,
    here: &ManifestFile,
    there: &ManifestFile,
) -> Option<LineEndingChange> {
    let bytes = std::fs::read(batch.source_dir.join(&here.path)).ok()?;
    if crate::batch::sha256_hex(&bytes) != here.sha256 {
        return None;
    }
    let is_committed = |b: &[u8]| {
        b.len() as u64 == there.size_bytes && crate::batch::sha256_hex(b) == there.sha256
    };
    let (batch_endings, catalog_endings) = if to_lf(&bytes).is_some_and(|b| is_committed(&b)) {
        (LineEndings::Crlf, LineEndings::Lf)
    } else if to_crlf(&bytes).is_some_and(|b| is_committed(&b)) {
        (LineEndings::Lf, LineEndings::Crlf)
    } else {
        return None;
    };
    Some(LineEndingChange {
        path: here.path.clone(),
        batch: batch_endings,
        catalog: catalog_endings,
    })
}

/// `bytes` with every `\r\n` as `\n`; `None` when there is none.
fn to_lf(bytes: &[u8]) -> Option<Vec<u8>> {
    if !bytes.windows(2).any(|w| w == b"\r\n") {
        return None;
    }
    let mut out = Vec::with_capacity(bytes.len());
    for (i, &b) in bytes.iter().enumerate() {
        if !(b == b'\r' && bytes.get(i + 1) == Some(&b'\n')) {
            out.push(b);
        }
    }
    Some(out)
}

/// `bytes` with every `\n` not preceded by `\r` as `\r\n`; `None` when there is none.
fn to_crlf(bytes: &[u8]) -> Option<Vec<u8>> {
    let lone = |i: usize| bytes[i] == b'\n' && (i == 0 || bytes[i - 1] != b'\r');
    if !(0..bytes.len()).any(lone) {
        return None;
    }
    let mut out = Vec::with_capacity(bytes.len() + bytes.len() / 32);
    for (i, &b) in bytes.iter().enumerate() {
        if lone(i) {
            out.push(b'\r');
        }
        out.push(b);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_touch_only_line_endings() {
        assert_eq!(to_lf(b"a\r\nb\r\n").as_deref(), Some(&b"a\nb\n"[..]));
        assert_eq!(to_lf(b"a\nb\n"), None);
        assert_eq!(to_lf(b"a\rb\r\nc").as_deref(), Some(&b"a\rb\nc"[..]));
        assert_eq!(to_crlf(b"a\nb\n").as_deref(), Some(&b"a\r\nb\r\n"[..]));
        assert_eq!(
            to_crlf(b"\na\r\nb\n").as_deref(),
            Some(&b"\r\na\r\nb\r\n"[..])
        );
        assert_eq!(to_crlf(b"a\r\nb"), None);
    }
}
