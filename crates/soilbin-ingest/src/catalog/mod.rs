//! The catalog: ingested batches as hive-partitioned Parquet, committed whole.
//!
//! Layout of a catalog folder:
//!
//! ```text
//! CATALOG/
//!   manifest.json                                  source of truth (schemas/catalog-manifest.schema.json)
//!   .lock                                          writers hold it exclusively, soilbin readers shared
//!   trials/batch=<name>/part-<id>.parquet          one row per run
//!   samples/batch=<name>/part-<id>.parquet         normalized samples of every logged run
//!   plate/batch=<name>/part-<id>.parquet           plate test points
//!   shear/batch=<name>/part-<id>.parquet           shear test points
//!   .staging/<id>/                                 only while a writer commits (or after a crash)
//! ```
//!
//! `<name>` is the batch name percent-encoded (bytes outside `A-Z a-z 0-9 - . _ ~` become
//! `%XX`). The `batch` column is the hive partition key and is not stored in the files.
//!
//! A commit, under the exclusive lock: write the four files into `.staging/<id>/` and fsync
//! them; move each into its partition folder (new, never-used file names) and fsync the
//! folders; write the new manifest into staging, fsync, rename it over `manifest.json` and
//! fsync the root; then delete the files the manifest no longer lists and the staging folder.
//! A crash before the manifest rename leaves the old manifest, which lists only old files; a
//! crash after it leaves the new one. The next writer removes what no manifest lists.

mod error;
mod export;
mod folders;
mod load;
pub mod manifest;
mod query;
mod status;
pub mod tables;
mod time;

#[cfg(test)]
mod tests;

pub use error::{CatalogError, FileChange};
pub use export::{TableFormat, write_table};
pub use folders::{check_batch_outside_catalogs, check_catalog_outside_batches, check_folders};
pub use load::CatalogData;
pub use manifest::{
    BatchCounts, BatchEntry, BatchTables, CATALOG_VERSION, Manifest, ManifestFile, TablePart,
    manifest_schema,
};
pub use query::{CatalogReader, TrialsFilter};
pub use status::{BatchStatus, LineEndingChange, LineEndings, batch_status, status_in};

use crate::IngestedBatch;
use crate::duplicates::{DuplicateData, DuplicateFile};
use polars_core::prelude::{ArrayRef, CompatLevel, DataFrame};
use polars_io::parquet::write::{ParquetCompression, ParquetWriter};
use std::collections::{BTreeMap, BTreeSet};
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The tables of a catalog, in the order of [`tables::batch_frame`].
pub const TABLES: [&str; 4] = ["trials", "samples", "plate", "shear"];
/// File name of the manifest at the catalog root.
pub const MANIFEST_FILE: &str = "manifest.json";
/// File name of the writers' lock at the catalog root.
pub const LOCK_FILE: &str = ".lock";
/// Folder of in-progress commits at the catalog root.
pub const STAGING_DIR: &str = ".staging";

/// Compression of the catalog's Parquet files (fast to write and read; every reader knows it).
const COMPRESSION: ParquetCompression = ParquetCompression::Snappy;

/// Environment variable of a test hook: when it names a commit step (`staged`, `parts`,
/// `manifest`), the process aborts right after that step, as a crash or `kill -9` would.
pub const CRASH_HOOK_ENV: &str = "SOILBIN_CATALOG_CRASH_AT";

fn crash_point(step: &str) {
    if std::env::var_os(CRASH_HOOK_ENV).is_some_and(|v| v == step) {
        std::process::abort();
    }
}

// An I/O failure injected at a step, in unit tests only: steps that can fail without a crash
// (a folder sync after the commit rename, say) are tested through it.
#[cfg(test)]
thread_local! {
    pub(crate) static FAIL_AT: std::cell::Cell<Option<&'static str>> =
        const { std::cell::Cell::new(None) };
}

fn fail_point(step: &'static str, path: &Path) -> Result<(), CatalogError> {
    #[cfg(test)]
    if FAIL_AT.with(|f| f.get()) == Some(step) {
        return Err(CatalogError::io("sync", path)(std::io::Error::other(
            "injected failure",
        )));
    }
    let _ = (step, path);
    Ok(())
}

/// How to ingest.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IngestSettings {
    /// Replace a batch of the same name whose raw files differ (otherwise refused).
    pub replace: bool,
    /// Accept a batch whose data files repeat (same SHA-256) a file of another batch of the
    /// catalog or another file of the same batch (otherwise [`CatalogError::Duplicate`]).
    pub allow_duplicate: bool,
}

/// A trial id of a new batch that another batch of the catalog already holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrialIdElsewhere {
    /// The trial id.
    pub trial_id: String,
    /// The file of the new batch it comes from.
    pub file: String,
    /// The batches of the catalog that hold it already, in name order.
    pub batches: Vec<String>,
}

impl std::fmt::Display for TrialIdElsewhere {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: trial {:?} is already in batch {}",
            self.file,
            self.trial_id,
            self.batches
                .iter()
                .map(|b| format!("{b:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// What an ingest did.
#[derive(Debug, Clone, PartialEq)]
pub enum IngestOutcome {
    /// A new batch, committed.
    Added(BatchEntry),
    /// A batch of the same name with other raw files, replaced.
    Replaced {
        entry: BatchEntry,
        changes: Vec<FileChange>,
    },
    /// Already in the catalog with identical raw files: nothing written (the existing entry).
    Unchanged(BatchEntry),
    /// Already in the catalog, and every file that differs is the committed file with other
    /// line endings: the same data, nothing written (the existing entry, the files).
    LineEndingsOnly {
        entry: BatchEntry,
        files: Vec<LineEndingChange>,
    },
}

impl IngestOutcome {
    /// The batch's manifest entry after the ingest.
    pub fn entry(&self) -> &BatchEntry {
        match self {
            IngestOutcome::Added(e) | IngestOutcome::Unchanged(e) => e,
            IngestOutcome::Replaced { entry, .. }
            | IngestOutcome::LineEndingsOnly { entry, .. } => entry,
        }
    }
}

/// A catalog open for writing: holds the exclusive lock until dropped.
#[derive(Debug)]
pub struct CatalogWriter {
    root: PathBuf,
    _lock: File,
    manifest: Manifest,
}

impl CatalogWriter {
    /// Opens (creating it if needed) the catalog at `root` for writing: waits for the
    /// exclusive lock, then removes what an interrupted commit left (staging, files no
    /// manifest lists). A catalog in a consistent state is not modified.
    pub fn open(root: &Path) -> Result<Self, CatalogError> {
        check_folder_path(root)?;
        check_catalog_outside_batches(root)?;
        fs::create_dir_all(root).map_err(CatalogError::io("create catalog folder", root))?;
        let lock_path = root.join(LOCK_FILE);
        let lock = fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(CatalogError::io("open lock file", &lock_path))?;
        lock.lock().map_err(CatalogError::io("lock", &lock_path))?;
        let manifest = read_manifest_opt(root)?.unwrap_or_default();
        let writer = CatalogWriter {
            root: root.to_path_buf(),
            _lock: lock,
            manifest,
        };
        writer.recover()?;
        Ok(writer)
    }

    /// The catalog's root folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The data files of `batch` whose SHA-256 another file already has: an earlier file of
    /// the same batch, or a file of another batch of the catalog (the batch of the same name,
    /// which an ingest would replace, does not count), in the batch's file order. batch.toml is
    /// left out (see [`crate::duplicates`]).
    pub fn duplicates(&self, batch: &IngestedBatch) -> Vec<DuplicateFile> {
        let others: Vec<(&str, Vec<crate::RawFile>)> = (self.manifest.batches.iter())
            .filter(|b| b.name != batch.name)
            .map(|b| {
                let files = b.files.iter().map(raw_file).collect();
                (b.name.as_str(), files)
            })
            .collect();
        let mut out = crate::duplicates::within_batch(&batch.files);
        let across = crate::duplicates::across_batches(
            &batch.files,
            others.iter().map(|(n, f)| (*n, f.as_slice())),
        );
        for d in across {
            if !out.iter().any(|o| o.file == d.file) {
                out.push(d);
            }
        }
        let order = |file: &str| batch.files.iter().position(|f| f.path == file);
        out.sort_by_key(|d| order(&d.file));
        out
    }

    /// The trial ids of `batch` that another batch of the catalog (not the one of the same
    /// name) already holds, in the batch's run order. Reads the trials parts of the other
    /// batches.
    pub fn trial_ids_elsewhere(
        &self,
        batch: &IngestedBatch,
    ) -> Result<Vec<TrialIdElsewhere>, CatalogError> {
        let mut held: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for b in self
            .manifest
            .batches
            .iter()
            .filter(|b| b.name != batch.name)
        {
            for id in load::trial_ids_of_part(&self.root, &b.tables.trials.path)? {
                let v = held.entry(id).or_default();
                if !v.contains(&b.name) {
                    v.push(b.name.clone());
                }
            }
        }
        Ok(batch
            .trials
            .iter()
            .filter_map(|t| {
                held.get(&t.trial_id).map(|batches| TrialIdElsewhere {
                    trial_id: t.trial_id.clone(),
                    file: t.file.clone(),
                    batches: batches.clone(),
                })
            })
            .collect())
    }

    /// The committed manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Commits `batch` whole, or finds it already there.
    ///
    /// - not in the catalog: written and committed ([`IngestOutcome::Added`]);
    /// - in it with the same raw files (paths, sizes, SHA-256): nothing is written, not even
    ///   the manifest ([`IngestOutcome::Unchanged`]);
    /// - in it with the same files in other line endings ([`batch_status`]): nothing is
    ///   written ([`IngestOutcome::LineEndingsOnly`]), unless `settings.replace`;
    /// - in it with other raw files: [`CatalogError::BatchChanged`] naming the files, the
    ///   catalog untouched, unless `settings.replace` ([`IngestOutcome::Replaced`]);
    /// - added or replacing, with a data file whose SHA-256 a file of another batch or another
    ///   file of the same batch has ([`CatalogWriter::duplicates`]): [`CatalogError::Duplicate`]
    ///   naming them, the catalog untouched, unless `settings.allow_duplicate`.
    ///
    /// A batch folder inside a catalog is [`CatalogError::BatchInsideCatalog`].
    pub fn ingest(
        &mut self,
        batch: &IngestedBatch,
        settings: &IngestSettings,
    ) -> Result<IngestOutcome, CatalogError> {
        let partition = partition_dir(&batch.name)?;
        let new_files: Vec<ManifestFile> = batch.files.iter().map(ManifestFile::from).collect();
        let old = self.manifest.batch(&batch.name).cloned();
        let changes = (old.as_ref()).map_or_else(Vec::new, |o| diff_files(&o.files, &new_files));
        if let Some(old) = &old {
            match batch_status(batch, Some(old)) {
                BatchStatus::Unchanged { .. } => return Ok(IngestOutcome::Unchanged(old.clone())),
                BatchStatus::LineEndingsOnly(files) if !settings.replace => {
                    return Ok(IngestOutcome::LineEndingsOnly {
                        entry: old.clone(),
                        files,
                    });
                }
                BatchStatus::Conflicting {
                    changes,
                    line_endings,
                } if !settings.replace => {
                    return Err(CatalogError::BatchChanged {
                        name: batch.name.clone(),
                        changes,
                        line_endings,
                    });
                }
                _ => {}
            }
        }
        check_batch_outside_catalogs(&batch.source_dir, &self.root)?;
        if !settings.allow_duplicate {
            let duplicates = self.duplicates(batch);
            if !duplicates.is_empty() {
                return Err(DuplicateData {
                    batch: batch.name.clone(),
                    duplicates,
                }
                .into());
            }
        }

        let entry = match self.commit(batch, &partition, new_files) {
            Ok(entry) => entry,
            Err(e) => {
                // Either not committed (the manifest is the old one) or committed but not yet
                // durable; `self.manifest` says which, so the clean-up keeps what is committed.
                // Best effort now; the next writer removes whatever is left in any case.
                let _ = self.recover();
                return Err(e);
            }
        };
        crash_point("manifest");

        // 4. Clean up: the replaced batch's files, then staging. The batch is committed
        // already, so a failure here is not an error of the ingest: the next writer removes
        // what no manifest lists.
        if let Some(old) = &old {
            for (_, part) in old.tables.parts() {
                let _ = fs::remove_file(self.root.join(&part.path));
            }
        }
        let _ = remove_staging(&self.root);

        Ok(match old {
            None => IngestOutcome::Added(entry),
            Some(_) => IngestOutcome::Replaced { entry, changes },
        })
    }

    /// Steps 1–3 of a commit: write aside, move in, replace the manifest.
    fn commit(
        &mut self,
        batch: &IngestedBatch,
        partition: &str,
        new_files: Vec<ManifestFile>,
    ) -> Result<BatchEntry, CatalogError> {
        let id = self.fresh_id(partition);
        let staging = self.root.join(STAGING_DIR).join(&id);

        // 1. Build every table and write it aside, durable: the four tables in parallel (the
        // samples take longest), each encoded once; the first error in table order wins.
        let stage =
            |i: usize| -> Result<(PathBuf, TablePart, File, crate::Unsynced), CatalogError> {
                let table = TABLES[i];
                let build = CatalogError::table("build", &staging);
                let dir = staging.join(table);
                fs::create_dir_all(&dir).map_err(CatalogError::io("create folder", &dir))?;
                let staged = dir.join(format!("part-{id}.parquet"));
                // The samples, most of a batch's bytes, are built one column of one row group
                // at a time, by the worker encoding it; the other tables whole, then cut.
                let (file, unsynced, size_bytes, rows) = if table == "samples" {
                    let runs = &batch.samples;
                    let empty = tables::samples_rows(runs, &[]).map_err(build)?;
                    let groups = tables::samples_groups(runs, ROW_GROUP_ROWS);
                    let column = |g: usize, c: usize| samples_part_column(runs, &groups[g], c);
                    write_parquet(&staged, empty.schema(), groups.len(), &column)?
                } else {
                    let mut df = tables::batch_frame(batch, i).map_err(build)?;
                    let groups =
                        table_groups(&mut df).map_err(CatalogError::table("write", &staged))?;
                    let column = |g: usize, c: usize| Ok(groups[g][c].clone());
                    write_parquet(&staged, df.schema(), groups.len(), &column)?
                };
                let part = TablePart {
                    path: format!("{table}/{partition}/part-{id}.parquet"),
                    rows,
                    size_bytes,
                };
                Ok((staged, part, file, unsynced))
            };
        let ((trials, samples), (plate, shear)) = rayon::join(
            || rayon::join(|| stage(0), || stage(1)),
            || rayon::join(|| stage(2), || stage(3)),
        );
        let staged = [trials?, samples?, plate?, shear?];
        // The parts made durable together, on threads of their own: a sync waits for the disk,
        // and on a pool thread it kept the samples' encoding off that core.
        let mut pending = Vec::with_capacity(staged.len());
        let parts = staged.map(|(path, part, file, rest)| {
            pending.push((path.clone(), file, rest));
            (path, part)
        });
        together(pending, |(path, file, rest)| {
            rest.sync(&file).map_err(CatalogError::io("sync", &path))
        })?;
        let mut staged_dirs: Vec<PathBuf> = TABLES.iter().map(|t| staging.join(t)).collect();
        staged_dirs.push(staging.clone());
        together(staged_dirs, |d| sync_dir(&d))?;
        crash_point("staged");

        // 2. Move the files into their partitions (names never used before: old files stay),
        // then sync every folder that changed, together.
        let mut changed: Vec<PathBuf> = Vec::new();
        for (staged, part) in &parts {
            let dest = self.root.join(&part.path);
            let dir = dest.parent().unwrap_or(&self.root).to_path_buf();
            let existed = dir.is_dir();
            fs::create_dir_all(&dir).map_err(CatalogError::io("create folder", &dir))?;
            fs::rename(staged, &dest).map_err(CatalogError::io("move into place", &dest))?;
            if !existed {
                if let Some(table_dir) = dir.parent() {
                    changed.push(table_dir.to_path_buf());
                }
                changed.push(self.root.clone());
            }
            changed.push(dir);
        }
        changed.sort();
        changed.dedup();
        together(changed, |d| sync_dir(&d))?;
        crash_point("parts");

        // 3. The new manifest, replaced atomically: this is the commit.
        let [trials, samples, plate, shear] = parts.map(|(_, p)| p);
        let tables = BatchTables {
            trials,
            samples,
            plate,
            shear,
        };
        let entry = new_entry(batch, new_files, tables);
        let mut manifest = self.manifest.clone();
        manifest.batches.retain(|b| b.name != batch.name);
        manifest.batches.push(entry.clone());
        manifest.batches.sort_by(|a, b| a.name.cmp(&b.name));
        self.commit_manifest(manifest, &staging, &batch.name)?;
        Ok(entry)
    }

    /// Step 3 of a commit: `manifest` written into `staging`, made durable and renamed over
    /// manifest.json (this rename is the commit), then the root folder synced. `what` names the
    /// committed change in a [`CatalogError::CommittedNotDurable`].
    fn commit_manifest(
        &mut self,
        manifest: Manifest,
        staging: &Path,
        what: &str,
    ) -> Result<(), CatalogError> {
        let staged_manifest = staging.join(MANIFEST_FILE);
        write_durable(&staged_manifest, &manifest_bytes(&manifest)?)?;
        let manifest_path = self.root.join(MANIFEST_FILE);
        fs::rename(&staged_manifest, &manifest_path)
            .map_err(CatalogError::io("replace", &manifest_path))?;
        // Committed: the manifest on disk is the new one, so this writer's view must be too
        // before anything else can fail. Were the folder sync below to fail, the caller's
        // clean-up then works from the new manifest and keeps the new parts; with the old one
        // it would delete files the committed manifest lists.
        self.manifest = manifest;
        fail_point("sync-after-commit", &self.root)
            .and_then(|()| sync_dir(&self.root))
            .map_err(|e| CatalogError::CommittedNotDurable {
                batch: what.to_string(),
                source: Box::new(e),
            })
    }

    /// Removes the batches `names` through the same commit as an ingest: the new manifest,
    /// which no longer lists them, replaces the old one first; only then are their parts
    /// deleted (a crash in between leaves files no manifest lists, which the next writer
    /// removes). A name the catalog does not hold is [`CatalogError::UnknownBatch`] and nothing
    /// is changed. Returns the removed entries, in name order.
    pub fn remove(&mut self, names: &[String]) -> Result<Vec<BatchEntry>, CatalogError> {
        if let Some(unknown) = names.iter().find(|n| self.manifest.batch(n).is_none()) {
            return Err(CatalogError::UnknownBatch {
                name: unknown.clone(),
                known: self
                    .manifest
                    .batches
                    .iter()
                    .map(|b| b.name.clone())
                    .collect(),
            });
        }
        let (removed, kept): (Vec<BatchEntry>, Vec<BatchEntry>) = (self.manifest.batches.iter())
            .cloned()
            .partition(|b| names.contains(&b.name));
        if removed.is_empty() {
            return Ok(removed);
        }
        let id = self.fresh_id("");
        let staging = self.root.join(STAGING_DIR).join(&id);
        fs::create_dir_all(&staging).map_err(CatalogError::io("create folder", &staging))?;
        let manifest = Manifest {
            batches: kept,
            ..self.manifest.clone()
        };
        let what = removed
            .iter()
            .map(|b| b.name.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        if let Err(e) = self.commit_manifest(manifest, &staging, &what) {
            let _ = self.recover();
            return Err(e);
        }
        crash_point("manifest");
        // The manifest no longer lists them: delete their parts, then their emptied folders.
        // A failure here leaves only unlisted files, which the next writer removes.
        for b in &removed {
            for (_, part) in b.tables.parts() {
                let path = self.root.join(&part.path);
                let _ = fs::remove_file(&path);
                if let Some(dir) = path.parent() {
                    let _ = remove_dir_if_empty(dir);
                    if let Some(table) = dir.parent() {
                        let _ = remove_dir_if_empty(table);
                    }
                }
            }
        }
        let _ = remove_staging(&self.root);
        Ok(removed)
    }

    /// A part id not used by any file of this partition, increasing with time.
    fn fresh_id(&self, partition: &str) -> String {
        let mut n = time::unix_nanos();
        loop {
            let id = format!("{n:016x}");
            let taken = TABLES.iter().any(|t| {
                self.root
                    .join(t)
                    .join(partition)
                    .join(format!("part-{id}.parquet"))
                    .exists()
            }) || self.root.join(STAGING_DIR).join(&id).exists();
            if !taken {
                return id;
            }
            n = n.wrapping_add(1);
        }
    }

    /// Removes what an interrupted commit left: the staging folder, part files the manifest
    /// does not list, and partition / table folders left empty by that.
    fn recover(&self) -> Result<(), CatalogError> {
        remove_staging(&self.root)?;
        let listed: BTreeSet<&str> = self
            .manifest
            .batches
            .iter()
            .flat_map(|b| b.tables.parts().map(|(_, p)| p.path.as_str()))
            .collect();
        for table in TABLES {
            let table_dir = self.root.join(table);
            let Some(partitions) = read_dir_opt(&table_dir)? else {
                continue;
            };
            for partition in partitions {
                let pname = partition.file_name().to_string_lossy().into_owned();
                let pdir = partition.path();
                if !pname.starts_with("batch=") || !pdir.is_dir() {
                    continue;
                }
                for file in read_dir_opt(&pdir)?.unwrap_or_default() {
                    let fname = file.file_name().to_string_lossy().into_owned();
                    let rel = format!("{table}/{pname}/{fname}");
                    let ours = fname.starts_with("part-") && fname.ends_with(".parquet");
                    if ours && !listed.contains(rel.as_str()) {
                        let p = file.path();
                        fs::remove_file(&p).map_err(CatalogError::io("remove leftover", p))?;
                    }
                }
                remove_dir_if_empty(&pdir)?;
            }
            remove_dir_if_empty(&table_dir)?;
        }
        Ok(())
    }
}

/// Refuses a catalog path that is a file, or that goes through one (`File exists`, `Not a
/// directory` say nothing about which).
pub(crate) fn check_folder_path(root: &Path) -> Result<(), CatalogError> {
    for p in root.ancestors() {
        if p.as_os_str().is_empty() {
            break;
        }
        if let Ok(m) = fs::metadata(p) {
            if m.is_dir() {
                return Ok(());
            }
            return Err(CatalogError::NotAFolder {
                path: root.to_path_buf(),
                file: p.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Opens the catalog at `root` for writing and ingests `batch` (see [`CatalogWriter::ingest`]).
/// The folders are checked first ([`check_folders`]), so a mix-up writes nothing, not even the
/// lock file.
pub fn ingest_batch(
    root: &Path,
    batch: &IngestedBatch,
    settings: &IngestSettings,
) -> Result<IngestOutcome, CatalogError> {
    check_folders(&batch.source_dir, root)?;
    CatalogWriter::open(root)?.ingest(batch, settings)
}

/// The hive partition folder name of a batch: `batch=<percent-encoded name>`.
///
/// The rule lives in [`crate::batch_name::partition_dir_name`], which `read_batch` applies
/// too, so a batch it accepts always has a partition, and the manifest check applies it again.
pub fn partition_dir(name: &str) -> Result<String, CatalogError> {
    crate::batch_name::partition_dir_name(name).map_err(|reason| CatalogError::InvalidBatchName {
        name: name.to_string(),
        reason,
    })
}

/// How the raw files of `new` differ from `old`, by path (empty: identical).
pub fn diff_files(old: &[ManifestFile], new: &[ManifestFile]) -> Vec<FileChange> {
    let o: BTreeMap<&str, &ManifestFile> = old.iter().map(|f| (f.path.as_str(), f)).collect();
    let n: BTreeMap<&str, &ManifestFile> = new.iter().map(|f| (f.path.as_str(), f)).collect();
    let mut changes = Vec::new();
    for (path, f) in &n {
        match o.get(path) {
            None => changes.push(FileChange::Added((*path).to_string())),
            Some(g) if g.size_bytes != f.size_bytes || g.sha256 != f.sha256 => {
                changes.push(FileChange::Changed((*path).to_string()));
            }
            Some(_) => {}
        }
    }
    for path in o.keys() {
        if !n.contains_key(path) {
            changes.push(FileChange::Removed((*path).to_string()));
        }
    }
    changes
}

fn raw_file(f: &ManifestFile) -> crate::RawFile {
    crate::RawFile {
        path: f.path.clone(),
        size_bytes: f.size_bytes,
        sha256: f.sha256.clone(),
    }
}

fn new_entry(batch: &IngestedBatch, files: Vec<ManifestFile>, tables: BatchTables) -> BatchEntry {
    let counts = BatchCounts {
        runs: batch.trials.len() as u64,
        samples: batch.samples.iter().map(|s| s.time_s.len() as u64).sum(),
        dropped_rows: batch.trials.iter().map(|t| t.dropped_rows).sum(),
        spikes_removed: batch.trials.iter().map(|t| t.spikes_removed).sum(),
        plate_tests: batch.plate_tests.len() as u64,
        shear_tests: batch.shear_tests.len() as u64,
    };
    BatchEntry {
        name: batch.name.clone(),
        soil: batch.soil.clone(),
        gravity_m_s2: batch.gravity_m_s2,
        soilbin_version: env!("CARGO_PKG_VERSION").to_string(),
        ingested_at: time::now_rfc3339(),
        source_dir: batch.source_dir.display().to_string(),
        files,
        tables,
        counts,
        soil_parameters: batch
            .soil_parameters
            .iter()
            .map(|(state, p)| (state.as_str().to_string(), *p))
            .collect(),
        density_kg_m3: batch
            .soil_densities
            .iter()
            .map(|(state, rho)| (state.as_str().to_string(), *rho))
            .collect(),
    }
}

fn manifest_bytes(m: &Manifest) -> Result<Vec<u8>, CatalogError> {
    let mut v = serde_json::to_vec_pretty(m).map_err(|source| CatalogError::ManifestSyntax {
        path: PathBuf::from(MANIFEST_FILE),
        source,
    })?;
    v.push(b'\n');
    Ok(v)
}

/// Reads `root/manifest.json`; `None` when there is none.
pub(crate) fn read_manifest_opt(root: &Path) -> Result<Option<Manifest>, CatalogError> {
    let path = root.join(MANIFEST_FILE);
    let bytes = match fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(CatalogError::io("read", path)(e)),
    };
    let m: Manifest =
        serde_json::from_slice(&bytes).map_err(|source| CatalogError::ManifestSyntax {
            path: path.clone(),
            source,
        })?;
    if m.catalog_version != CATALOG_VERSION {
        return Err(CatalogError::UnsupportedVersion {
            path,
            found: m.catalog_version,
            supported: CATALOG_VERSION,
        });
    }
    validate_manifest(&m).map_err(|reason| CatalogError::ManifestInvalid { path, reason })?;
    Ok(Some(m))
}

/// Reads the manifest of the catalog at `root` (no lock taken).
pub fn read_manifest(root: &Path) -> Result<Manifest, CatalogError> {
    check_folder_path(root)?;
    read_manifest_opt(root)?.ok_or_else(|| CatalogError::NotACatalog {
        path: root.to_path_buf(),
    })
}

fn validate_manifest(m: &Manifest) -> Result<(), String> {
    let mut names = BTreeSet::new();
    for b in &m.batches {
        if !names.insert(b.name.as_str()) {
            return Err(format!("batch {:?} is listed twice", b.name));
        }
        let partition = partition_dir(&b.name).map_err(|e| e.to_string())?;
        for (table, part) in b.tables.parts() {
            if !crate::batch_name::is_part_path(&part.path, table, &partition) {
                return Err(format!(
                    "batch {:?}: {table} file {:?} is not of the form {table}/{partition}/part-<id>.parquet",
                    b.name, part.path
                ));
            }
        }
    }
    Ok(())
}

/// Rows per row group, in every table (only the samples come near it). polars' default (512²)
/// made a batch's samples one row group, so the part could be written only once all of it was
/// encoded, and then waited 13-15 ms for its fsync; in row groups of 16,384 rows (1.3 MB of
/// samples) each is written as soon as it is encoded and goes to disk while the next one is
/// encoded ([`crate::SyncAhead`]).
const ROW_GROUP_ROWS: usize = 16_384;

/// Bytes of a part written between two syncs ahead.
const SYNC_AHEAD_BYTES: usize = 1 << 20;

/// Row groups `0..groups` (of `schema`) as a Parquet file at `path`, written but not yet
/// durable: the file, what is left of its syncs ahead ([`crate::Unsynced::sync`] makes it
/// durable), its size in bytes and its rows. `column(g, c)` is column `c` of row group `g`,
/// one array; a group of no rows is left out.
///
/// What `ParquetWriter::finish` writes (polars' statistics, pages, compression and footer), but
/// encoded on every core: each column of each row group is built, encoded and compressed
/// (polars-parquet's `array_to_columns` and `compress`, what polars-io's lazy pages call) by
/// whichever worker takes it next, while this thread writes the finished row groups in order
/// ([`crate::in_order`]). polars-io hands its file writer lazy pages, which it then encodes and
/// compresses one column after another on the writing thread; and encoding one row group at a
/// time on the pool left a core idle while each group waited for its slowest column and was
/// then written.
fn write_parquet(
    path: &Path,
    schema: &polars_core::prelude::Schema,
    groups: usize,
    column: &(dyn Fn(usize, usize) -> polars_core::prelude::PolarsResult<ArrayRef> + Sync),
) -> Result<(File, crate::Unsynced, u64, u64), CatalogError> {
    use polars_core::prelude::{PolarsResult, SchemaExt};
    use polars_parquet::write::{
        CompressedPage, Encoding, StatisticsOptions, Version, WriteOptions, array_to_columns,
        compress,
    };
    use std::ops::ControlFlow;
    let table = |e| CatalogError::table("write", path)(e);
    let file = File::create(path).map_err(CatalogError::io("create", path))?;
    let mut w = crate::SyncAhead::new(&file, SYNC_AHEAD_BYTES);
    let mut batched = ParquetWriter::new(&mut w)
        .with_compression(COMPRESSION)
        .batched(schema)
        .map_err(table)?;
    let fields = batched.parquet_schema().fields().to_vec();
    let arrow = schema.to_arrow(CompatLevel::newest());
    // polars tries a dictionary for every primitive column, estimating its cardinality first
    // (3 % of an ingest); a float column is written plain at once. The values read back are
    // the same either way, and on the example and simulated batches polars chose plain for
    // every float column anyway.
    let encodings: Vec<Vec<Encoding>> = arrow
        .iter_values()
        .zip(polars_io::parquet::write::get_encodings(&arrow).iter())
        .map(|(field, encoding)| match field.dtype {
            polars_core::prelude::ArrowDataType::Float64 => vec![Encoding::Plain],
            _ => encoding.clone(),
        })
        .collect();
    // ParquetWriter's own options: its default statistics, page size and version.
    let options = WriteOptions {
        statistics: StatisticsOptions::default(),
        version: Version::V1,
        compression: COMPRESSION.into(),
        data_page_size: None,
    };
    let width = fields.len();
    // Task `k`: column `k % width` of row group `k / width`, as its rows and its leaves' pages.
    // A column that cannot be built is the table's "build" error, one that cannot be encoded
    // its "write" error, as when polars-io did both.
    let encode = |k: usize| -> Result<(usize, Vec<Vec<CompressedPage>>), CatalogError> {
        let (g, c) = (k / width, k % width);
        let array = column(g, c).map_err(CatalogError::table("build", path))?;
        let rows = array.len();
        let leaves = array_to_columns(array, fields[c].clone(), options, &encodings[c])
            .and_then(|leaves| {
                leaves
                    .into_iter()
                    .map(|pages| {
                        pages
                            .map(|page| Ok(compress(page?, Vec::new(), options.compression)?))
                            .collect::<PolarsResult<Vec<CompressedPage>>>()
                    })
                    .collect::<PolarsResult<Vec<_>>>()
            })
            .map_err(table)?;
        Ok((rows, leaves))
    };
    let mut rows = 0u64;
    let mut group: Vec<Vec<CompressedPage>> = Vec::new();
    let mut failed: Option<CatalogError> = None;
    let sunk = crate::in_order(
        groups * width,
        crate::Workers::Threads(rayon::current_num_threads()),
        encode,
        |k, encoded| {
            let written = encoded.and_then(|(n, leaves)| {
                group.extend(leaves);
                if k % width + 1 < width {
                    return Ok(());
                }
                let pages = std::mem::take(&mut group);
                if n == 0 {
                    return Ok(());
                }
                batched.write_row_group(n as u64, &pages).map_err(table)?;
                rows += n as u64;
                Ok(())
            });
            match written {
                Ok(()) => ControlFlow::Continue(()),
                Err(e) => {
                    failed = Some(e);
                    ControlFlow::Break(())
                }
            }
        },
    );
    if let Some(e) = failed {
        return Err(e);
    }
    sunk.map_err(|e| CatalogError::io("encode", path)(std::io::Error::other(e)))?;
    batched.finish().map_err(table)?;
    drop(batched);
    let unsynced = w.written().map_err(CatalogError::io("write", path))?;
    let size = file
        .metadata()
        .map_err(CatalogError::io("stat", path))?
        .len();
    Ok((file, unsynced, size, rows))
}

/// The row groups of a table other than the samples, each as its columns' arrays: one group
/// for fewer rows than a row group, as polars' `chunk_df_for_writing` makes it (whose path for
/// that clears an empty string column, and the first empty string array makes polars zero its
/// 8 MiB of shared zeroes: 5-6 ms, most of it page faults, on one core); a larger table cut as
/// that function cuts it (near-equal groups).
fn table_groups(df: &mut DataFrame) -> polars_core::prelude::PolarsResult<Vec<Vec<ArrayRef>>> {
    if df.height() < ROW_GROUP_ROWS {
        let whole = df.columns().iter().map(|c| {
            let series = c.as_materialized_series().rechunk();
            series.to_arrow(0, CompatLevel::newest())
        });
        return Ok(vec![whole.collect()]);
    }
    let chunked = polars_core::frame::chunk_df_for_writing(df, ROW_GROUP_ROWS)?;
    Ok((chunked.iter_chunks(CompatLevel::newest(), false))
        .map(|group| group.into_arrays())
        .collect())
}

/// Column `c` of the samples part's row group of `segments`, as [`write_parquet`] takes it:
/// the trial ids as the dictionary polars-parquet would build from them
/// ([`tables::samples_trial_ids`]), the spike flags packed here ([`tables::samples_spikes`]),
/// the numbers as they are.
fn samples_part_column(
    runs: &[crate::RunSamples],
    segments: &[tables::Segment],
    c: usize,
) -> polars_core::prelude::PolarsResult<ArrayRef> {
    if c == 0
        && let Some(ids) = tables::samples_trial_ids(runs, segments)?
    {
        return Ok(ids.boxed());
    }
    if c + 1 == tables::SAMPLES_COLUMNS.len() {
        return Ok(tables::samples_spikes(runs, segments)?.boxed());
    }
    let column = tables::samples_column(runs, segments, c);
    Ok(column
        .as_materialized_series()
        .to_arrow(0, CompatLevel::newest()))
}

pub(crate) fn write_durable(path: &Path, bytes: &[u8]) -> Result<(), CatalogError> {
    let mut f = File::create(path).map_err(CatalogError::io("create", path))?;
    f.write_all(bytes)
        .map_err(CatalogError::io("write", path))?;
    f.sync_all().map_err(CatalogError::io("sync", path))
}

/// `work` on every item at once, each on a thread of its own (syncs: a file system commits
/// concurrent syncs together; on this machine's ext4 the folder syncs of a commit took
/// 0.05-0.5 ms each, one after another); the first error in `items`' order. A panic is the
/// caller's, as if `work` had run on its thread.
fn together<T: Send>(
    items: Vec<T>,
    work: impl Fn(T) -> Result<(), CatalogError> + Sync,
) -> Result<(), CatalogError> {
    let work = &work;
    std::thread::scope(|scope| {
        let running: Vec<_> = items
            .into_iter()
            .map(|item| scope.spawn(move || work(item)))
            .collect();
        running
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect::<Vec<_>>()
    })
    .into_iter()
    .collect()
}

fn sync_dir(dir: &Path) -> Result<(), CatalogError> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(CatalogError::io("sync folder", dir))
}

fn read_dir_opt(dir: &Path) -> Result<Option<Vec<fs::DirEntry>>, CatalogError> {
    match fs::read_dir(dir) {
        Ok(rd) => {
            let mut v = rd
                .collect::<Result<Vec<_>, _>>()
                .map_err(CatalogError::io("list", dir))?;
            v.sort_by_key(fs::DirEntry::file_name);
            Ok(Some(v))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(CatalogError::io("list", dir)(e)),
    }
}

fn remove_dir_if_empty(dir: &Path) -> Result<(), CatalogError> {
    if read_dir_opt(dir)?.is_some_and(|v| v.is_empty()) {
        fs::remove_dir(dir).map_err(CatalogError::io("remove folder", dir))?;
    }
    Ok(())
}

fn remove_staging(root: &Path) -> Result<(), CatalogError> {
    let staging = root.join(STAGING_DIR);
    match fs::remove_dir_all(&staging) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(CatalogError::io("remove", staging)(e)),
    }
}
