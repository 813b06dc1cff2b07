//! The build carries no HTTP client and no TLS stack. Cargo.lock lists every package any build
//! of the workspace may compile, on any platform and with any feature of its members, so a
//! crate missing from it cannot be built; this test reads it as text and refuses the network
//! and TLS crates polars' cloud support brings (ARCHITECTURE.md, "Catalog": through the `polars`
//! facade Cargo.lock lists them even when no feature builds them, so the catalog depends on
//! polars-core and polars-io for Parquet only).

#![allow(clippy::unwrap_used)] // a test crate

use std::path::Path;

/// Crates of an HTTP client or a TLS stack; a name matches itself and its family
/// (`hyper` also refuses `hyper-util`, `hyper-rustls`, ...).
const NETWORK_CRATES: [&str; 10] = [
    "reqwest",
    "hyper",
    "h2",
    "rustls",
    "ring",
    "quinn",
    "tower",
    "object_store",
    "native-tls",
    "openssl",
];

/// The package names of a Cargo.lock (`name = "..."` lines of its `[[package]]` tables).
fn package_names(lock: &str) -> Vec<&str> {
    lock.lines()
        .filter_map(|l| l.strip_prefix("name = \"")?.strip_suffix('"'))
        .collect()
}

/// Whether `name` is one of [`NETWORK_CRATES`] or of its family.
fn is_network_crate(name: &str) -> bool {
    NETWORK_CRATES.iter().any(|c| {
        name == *c
            || name
                .strip_prefix(c)
                .is_some_and(|rest| rest.starts_with('-'))
    })
}

#[test]
fn cargo_lock_names_no_http_client_or_tls_crate() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../Cargo.lock");
    let lock = std::fs::read_to_string(&path).unwrap();
    let names = package_names(&lock);
    // The lock was read and parsed: the catalog's Parquet crate and this binary are in it.
    assert!(
        names.contains(&"polars-io"),
        "{}: {names:?}",
        path.display()
    );
    assert!(
        names.contains(&"soilbin-cli"),
        "{}: {names:?}",
        path.display()
    );
    let found: Vec<&str> = (names.iter().copied())
        .filter(|n| is_network_crate(n))
        .collect();
    assert!(
        found.is_empty(),
        "{} names HTTP or TLS crates: {found:?} (a dependency that pulls polars' cloud support, e.g. the `polars` facade with `parquet`, `lazy`, `csv` or `json`; see ARCHITECTURE.md, \"Catalog\")",
        path.display()
    );
}

#[test]
fn the_name_filter_finds_a_network_crate_and_its_family() {
    let lock = "[[package]]\nname = \"hyper-util\"\nversion = \"0.1.0\"\n\n[[package]]\nname = \"ringbuf\"\n\n[[package]]\nname = \"h2\"\n";
    let names = package_names(lock);
    assert_eq!(names, ["hyper-util", "ringbuf", "h2"]);
    let hits: Vec<&str> = (names.into_iter())
        .filter(|n| is_network_crate(n))
        .collect();
    assert_eq!(hits, ["hyper-util", "h2"]);
}
