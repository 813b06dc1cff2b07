//! The one rule for batch names: which names a catalog can hold, and the partition folder each
//! becomes. `read_batch` applies it to `batch` of batch.toml, the catalog writer to every batch
//! it commits, and the catalog reader to every name manifest.json lists, so a name accepted on
//! the way in is always read back.

/// The hive partition folder of a batch: `batch=<name percent-encoded>` (bytes outside
/// `A-Z a-z 0-9 - . _ ~` become `%XX`), or why the name cannot be one.
///
/// The rule: a name is any text that is not blank, holds no control character, and is at most
/// 249 bytes once percent-encoded (a folder name is at most 255 bytes). Every other character,
/// `/`, `\`, `..`, `%`, spaces and non-ASCII included, is allowed: percent-encoding leaves no
/// separator in the folder name, and the folder always starts with `batch=`, so it is never
/// `.`, `..` or a hidden or reserved name.
pub fn partition_dir_name(name: &str) -> Result<String, &'static str> {
    if name.is_empty() {
        return Err("it is empty");
    }
    if name.trim().is_empty() {
        return Err("it is blank");
    }
    if name.chars().any(char::is_control) {
        return Err("it holds a control character");
    }
    let mut out = String::from("batch=");
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~') {
            out.push(char::from(b));
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    if out.len() > 255 {
        return Err("it is too long for a folder name (at most 249 bytes once encoded)");
    }
    Ok(out)
}

/// Whether `path` is a part file of `table` in the partition folder `partition`:
/// `<table>/<partition>/part-<hex id>.parquet`, exactly.
#[cfg(feature = "catalog")]
pub(crate) fn is_part_path(path: &str, table: &str, partition: &str) -> bool {
    let mut it = path.split('/');
    let (Some(t), Some(p), Some(f), None) = (it.next(), it.next(), it.next(), it.next()) else {
        return false;
    };
    let id = f
        .strip_prefix("part-")
        .and_then(|f| f.strip_suffix(".parquet"));
    t == table
        && p == partition
        && id.is_some_and(|id| !id.is_empty() && id.bytes().all(|b| b.is_ascii_hexdigit()))
}
