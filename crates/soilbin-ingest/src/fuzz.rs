//! The fuzz harness of the reading half (used by `fuzz/fuzz_targets/log_parsers.rs` and by the
//! corpus test): it sits above the parsers and the extraction it drives, so none of them has to
//! know about it.

use crate::formats::{self, GENERIC_V1, JLU_DAQ_V1, PLATE_V1, parse_summary, slot};
use crate::{batch, steady};

/// Run every parser over arbitrary bytes: the log formats, a plate test, a summary table and
/// batch.toml, then steady-state extraction of every log that parses (smooth and lugged).
/// Refusals are expected; a panic is a bug.
pub fn fuzz_parsers(data: &[u8]) {
    for fmt in [&JLU_DAQ_V1, &GENERIC_V1, &PLATE_V1] {
        if let Ok(mut p) = formats::parse_table("fuzz", data, fmt)
            && fmt.slots == slot::LOG_COUNT
        {
            let mut run = formats::run_samples(String::new(), &mut p.slots);
            let _ = steady::extract(&mut run, 0.15, 16);
            let _ = steady::extract(&mut run, 0.15, 0);
        }
    }
    let _ = parse_summary("fuzz", data);
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = batch::parse_manifest("batch.toml", text);
    }
}
