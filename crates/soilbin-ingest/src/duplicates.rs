//! The same data twice: raw files whose SHA-256 another file already has, within one batch or
//! in another batch of a catalog, and log-like files a batch folder holds but batch.toml does
//! not list.
//!
//! Every data file counts (trial logs, summary tables, plate and shear tests): a plate test
//! listed twice weighs twice in the soil parameters as a run does in a fit. batch.toml itself
//! does not: it names the batch, so a copy under a new name always differs there.

use crate::RawFile;
use crate::batch_toml::MANIFEST;
use std::fmt;
use std::path::Path;

/// Where the data of a [`DuplicateFile`] already are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Repeats {
    /// An earlier file of the same batch.
    InBatch { file: String },
    /// A file of another batch of the catalog.
    InCatalog { batch: String, file: String },
}

/// A raw file whose content (SHA-256) another file already has.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DuplicateFile {
    /// The file, relative to its batch folder.
    pub file: String,
    /// Its SHA-256, lowercase hex (all 64 digits).
    pub sha256: String,
    /// The file it repeats.
    pub repeats: Repeats,
}

impl fmt::Display for DuplicateFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let short = self.sha256.get(..12).unwrap_or(&self.sha256);
        write!(f, "{} (sha256 {short}…) repeats ", self.file)?;
        match &self.repeats {
            Repeats::InBatch { file } => write!(f, "{file} of the same batch"),
            Repeats::InCatalog { batch, file } => write!(f, "{file} of batch {batch:?}"),
        }
    }
}

/// A batch refused because it holds data already there (see [`DuplicateFile`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "batch {batch:?} repeats data already ingested: {}",
    describe(duplicates)
)]
pub struct DuplicateData {
    /// The refused batch's name.
    pub batch: String,
    /// Every repeated file, in the batch's file order.
    pub duplicates: Vec<DuplicateFile>,
}

/// How many duplicates a message names one by one (the error value holds them all).
const NAMED: usize = 3;

/// The duplicates for a message: the first few by name, then how many more.
pub fn describe(d: &[DuplicateFile]) -> String {
    let mut s = d
        .iter()
        .take(NAMED)
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ");
    if d.len() > NAMED {
        s.push_str(&format!(" (and {} more files)", d.len() - NAMED));
    }
    s
}

/// Whether `path` (relative to a batch folder) is a data file, not batch.toml.
fn is_data(path: &str) -> bool {
    path != MANIFEST
}

/// Files of one batch whose content an earlier file of the same batch has (batch.toml left out),
/// in file order; each names the first file with that content.
pub fn within_batch(files: &[RawFile]) -> Vec<DuplicateFile> {
    let mut first: std::collections::HashMap<&str, &str> = std::collections::HashMap::new();
    let mut out = Vec::new();
    for f in files.iter().filter(|f| is_data(&f.path)) {
        match first.get(f.sha256.as_str()) {
            Some(orig) => out.push(DuplicateFile {
                file: f.path.clone(),
                sha256: f.sha256.clone(),
                repeats: Repeats::InBatch {
                    file: (*orig).to_string(),
                },
            }),
            None => {
                first.insert(&f.sha256, &f.path);
            }
        }
    }
    out
}

/// Files of a batch whose content a file of one of `others` (batch name, its files) has
/// (batch.toml left out on both sides), in file order; each names the first such batch and file.
pub fn across_batches<'a>(
    files: &[RawFile],
    others: impl IntoIterator<Item = (&'a str, &'a [crate::RawFile])> + Clone,
) -> Vec<DuplicateFile> {
    let mut out = Vec::new();
    for f in files.iter().filter(|f| is_data(&f.path)) {
        let hit = others.clone().into_iter().find_map(|(batch, theirs)| {
            theirs
                .iter()
                .find(|g| is_data(&g.path) && g.sha256 == f.sha256)
                .map(|g| (batch, g))
        });
        if let Some((batch, g)) = hit {
            out.push(DuplicateFile {
                file: f.path.clone(),
                sha256: f.sha256.clone(),
                repeats: Repeats::InCatalog {
                    batch: batch.to_string(),
                    file: g.path.clone(),
                },
            });
        }
    }
    out
}

/// Extensions of log-like files: what a batch folder's data files are.
const LOG_EXTENSIONS: [&str; 2] = ["csv", "txt"];

/// Log-like files (`.csv`, `.txt`, any case) in the batch folder `dir` and its subfolders (such
/// as `plate/` and `shear/`) that `files` does not list, as paths relative to `dir` with `/`
/// separators, sorted. Hidden files and folders are skipped; folders that cannot be read are
/// skipped too (this is a warning, not a refusal).
pub fn unlisted_logs(dir: &Path, files: &[RawFile]) -> Vec<String> {
    fn walk(dir: &Path, rel: &str, depth: usize, out: &mut Vec<String>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let path = if rel.is_empty() {
                name.clone()
            } else {
                format!("{rel}/{name}")
            };
            let Ok(ft) = e.file_type() else { continue };
            if ft.is_dir() {
                if depth < 8 {
                    walk(&e.path(), &path, depth + 1, out);
                }
            } else if Path::new(&name)
                .extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| LOG_EXTENSIONS.iter().any(|l| x.eq_ignore_ascii_case(l)))
            {
                out.push(path);
            }
        }
    }
    let mut found = Vec::new();
    walk(dir, "", 0, &mut found);
    let listed: std::collections::HashSet<String> = files
        .iter()
        .map(|f| f.path.trim_start_matches("./").to_string())
        .collect();
    found.retain(|p| !listed.contains(p));
    found.sort();
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(path: &str, sha: &str) -> RawFile {
        RawFile {
            path: path.to_string(),
            size_bytes: 1,
            sha256: sha.repeat(64 / sha.len()),
        }
    }

    #[test]
    fn within_batch_names_the_first_copy_and_skips_batch_toml() {
        let files = [
            raw("batch.toml", "a"),
            raw("r1.csv", "b"),
            raw("r2.csv", "c"),
            raw("r3.csv", "b"),
            raw("plate/p.csv", "c"),
        ];
        let d = within_batch(&files);
        assert_eq!(d.len(), 2);
        assert_eq!(d[0].file, "r3.csv");
        assert_eq!(d[0].sha256, "b".repeat(64));
        assert_eq!(
            d[0].repeats,
            Repeats::InBatch {
                file: "r1.csv".into()
            }
        );
        assert_eq!(
            d[1].repeats,
            Repeats::InBatch {
                file: "r2.csv".into()
            }
        );
        assert!(within_batch(&[raw("batch.toml", "a"), raw("x.csv", "a")]).is_empty());
    }

    #[test]
    fn across_batches_names_the_batch_and_file() {
        let old = [raw("batch.toml", "a"), raw("run-1.csv", "b")];
        let new = [
            raw("batch.toml", "a"),
            raw("copy.csv", "b"),
            raw("new.csv", "d"),
        ];
        let d = across_batches(&new, [("orig", &old[..])]);
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].file, "copy.csv");
        assert_eq!(
            d[0].repeats,
            Repeats::InCatalog {
                batch: "orig".into(),
                file: "run-1.csv".into()
            }
        );
        let msg = DuplicateData {
            batch: "copy".into(),
            duplicates: d,
        }
        .to_string();
        assert_eq!(
            msg,
            "batch \"copy\" repeats data already ingested: copy.csv (sha256 bbbbbbbbbbbb…) repeats run-1.csv of batch \"orig\""
        );
    }

    #[test]
    fn unlisted_logs_lists_csv_and_txt_in_subfolders_not_the_listed_ones() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path();
        std::fs::create_dir_all(p.join("plate")).unwrap();
        std::fs::create_dir_all(p.join(".hidden")).unwrap();
        for f in [
            "batch.toml",
            "run-1.csv",
            "run-2.CSV",
            "notes.txt",
            "readme.md",
            "plate/a.csv",
            "plate/b.csv",
            ".hidden/x.csv",
        ] {
            std::fs::write(p.join(f), "x").unwrap();
        }
        let listed = [
            raw("batch.toml", "a"),
            raw("run-1.csv", "b"),
            raw("plate/a.csv", "c"),
        ];
        assert_eq!(
            unlisted_logs(p, &listed),
            ["notes.txt", "plate/b.csv", "run-2.CSV"]
        );
        assert!(unlisted_logs(&p.join("missing"), &listed).is_empty());
    }
}
