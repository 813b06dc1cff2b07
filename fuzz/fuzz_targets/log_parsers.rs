//! Fuzz the log parsers (jlu-daq-v1, generic-v1, plate/shear tables, summary-v1, batch.toml)
//! and steady-state extraction of whatever parses: none may panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    soilbin_ingest::fuzz::fuzz_parsers(data);
});
