//! Folder mix-ups refused before anything is written: a catalog inside a batch folder (the raw
//! data would get Parquet files and a manifest beside them) and a batch folder inside a catalog.

use super::error::CatalogError;
use super::{MANIFEST_FILE, read_manifest_opt};
use crate::batch_toml::MANIFEST;
use std::path::{Component, Path, PathBuf};

/// `path` made absolute with `..` and symbolic links resolved as far as it exists; the part
/// that does not exist yet is appended lexically (`..` pops).
pub(crate) fn resolve(path: &Path) -> PathBuf {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut existing = abs.as_path();
    let mut rest: Vec<Component<'_>> = Vec::new();
    let base = loop {
        if let Ok(c) = existing.canonicalize() {
            break c;
        }
        let Some(parent) = existing.parent() else {
            break PathBuf::new();
        };
        if let Some(last) = existing.components().next_back() {
            rest.push(last);
        }
        existing = parent;
    };
    let mut out = base;
    for c in rest.into_iter().rev() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// Refuses a catalog at `catalog` when it is, or would be, inside a batch folder: that folder
/// or one above it holds a batch.toml ([`CatalogError::CatalogInsideBatch`]). Reads only.
pub fn check_catalog_outside_batches(catalog: &Path) -> Result<(), CatalogError> {
    let resolved = resolve(catalog);
    for dir in resolved.ancestors() {
        if dir.join(MANIFEST).is_file() {
            return Err(CatalogError::CatalogInsideBatch {
                catalog: catalog.to_path_buf(),
                batch_dir: dir.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Refuses a batch folder `batch_dir` that is inside the catalog folder `catalog` (or is it),
/// or inside any soilbin catalog (a folder above it with a valid manifest.json)
/// ([`CatalogError::BatchInsideCatalog`]). Reads only.
pub fn check_batch_outside_catalogs(batch_dir: &Path, catalog: &Path) -> Result<(), CatalogError> {
    let batch = resolve(batch_dir);
    let cat = resolve(catalog);
    let refuse = |found: &Path| CatalogError::BatchInsideCatalog {
        batch_dir: batch_dir.to_path_buf(),
        catalog: found.to_path_buf(),
    };
    if batch.starts_with(&cat) {
        return Err(refuse(catalog));
    }
    for dir in batch.ancestors() {
        if dir.join(MANIFEST_FILE).is_file() && matches!(read_manifest_opt(dir), Ok(Some(_))) {
            return Err(refuse(dir));
        }
    }
    Ok(())
}

/// Both checks, for one batch folder and the catalog it goes into.
pub fn check_folders(batch_dir: &Path, catalog: &Path) -> Result<(), CatalogError> {
    check_catalog_outside_batches(catalog)?;
    check_batch_outside_catalogs(batch_dir, catalog)
}
