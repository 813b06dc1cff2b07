//! The fuzz harness of the reading half (used by `fuzz/fuzz_targets/log_parsers.rs` and by the
//! corpus test): it sits above the parsers and the extraction it drives, so none of them has to
//! know about it.

use crate::formats::{self, FileKind, every_table, parse_summary};
use crate::{batch, steady};

/// Run every parser over arbitrary bytes: every table of the formats registry (run logs, the
/// summary table, plate and shear tests) and batch.toml, then steady-state extraction of every
/// log that parses (smooth and lugged). Refusals are expected; a panic is a bug.
pub fn fuzz_parsers(data: &[u8]) {
    for fmt in every_table() {
        match fmt.kind {
            FileKind::Summary => {
                let _ = parse_summary("fuzz", data);
            }
            FileKind::RunLog => {
                if let Ok(mut p) = formats::parse_table("fuzz", data, fmt) {
                    let mut run = formats::run_samples(String::new(), &mut p.slots);
                    let _ = steady::extract(&mut run, 0.15, 16);
                    let _ = steady::extract(&mut run, 0.15, 0);
                }
            }
            FileKind::PlateTest | FileKind::ShearTest => {
                let _ = formats::parse_table("fuzz", data, fmt);
            }
        }
    }
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = batch::parse_manifest("batch.toml", text);
    }
}
