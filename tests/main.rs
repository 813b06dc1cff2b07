//! End-to-end tests of the `soilbin` binary, one module per command, on batches from `datasets/`
//! and from the simulator. They are one test binary on purpose: each test binary links the whole
//! CLI, polars included, so one per file would multiply link time and disk.
//!
//! Run one command's tests with a filter, e.g. `cargo test --test cli ingest::`.

mod architecture;
mod catalog_commands;
mod common;
mod discover;
mod fit;
mod ingest;
mod ingest_accuracy;
mod lockfile;
mod plan;
mod predict;
mod readme;
mod report;
mod schemas;
mod simulate;
mod soil_forms;
mod soil_tests;
mod trials;
