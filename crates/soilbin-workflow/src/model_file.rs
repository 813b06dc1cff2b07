//! Reading the JSON files soilbin writes and reads back: model files (MODEL.json, FIT.json,
//! discover's model.json) and discovery.json, through their Rust types, refusals naming the
//! file, line and column.

use crate::{Result, WorkflowError};
use soilbin_model::{ModelFile, ModelSet};
use std::path::Path;

/// Read a JSON file into `T`: invalid UTF-8 and JSON that does not have `T`'s shape are
/// refused with file:line:column.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|source| WorkflowError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        let column = 1 + good.iter().rev().take_while(|&&b| b != b'\n').count();
        WorkflowError::Content {
            path: path.to_path_buf(),
            line,
            column,
            what: "invalid UTF-8: expected a UTF-8 JSON file".into(),
        }
    })?;
    serde_json::from_str(&text).map_err(|e| WorkflowError::Content {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        what: format!("{}: expected {what}", strip_position(&e.to_string())),
    })
}

/// serde_json appends " at line L column C"; the position goes in front instead.
fn strip_position(msg: &str) -> &str {
    msg.rfind(" at line ").map_or(msg, |i| &msg[..i])
}

/// Read a model file as written (not yet built).
pub fn read_model_file(path: &Path) -> Result<ModelFile> {
    read_json(path, "a model file (`soilbin schema model`)")
}

/// Read and validate a model file (also a fit file or discover's model.json).
pub fn read_model(path: &Path) -> Result<(ModelFile, ModelSet)> {
    let file = read_model_file(path)?;
    let set = file.build().map_err(|e| WorkflowError::Invalid {
        path: path.to_path_buf(),
        what: e.to_string(),
    })?;
    Ok((file, set))
}

/// Read discovery.json (`soilbin schema discovery`).
pub fn read_discovery(path: &Path) -> Result<soilbin_discover::Discovery> {
    read_json(
        path,
        "a discovery file from `soilbin discover` (`soilbin schema discovery`)",
    )
}
