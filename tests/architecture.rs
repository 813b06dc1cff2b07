//! ARCHITECTURE.md's invariants, enforced: the dependency rules between the workspace's crates
//! (read from `cargo metadata`), no file-system access in the physics, the formats and the
//! report crates, and no printing outside the binary.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The soilbin crates each soilbin crate depends on (normal dependencies, not dev or build).
fn soilbin_dependencies() -> BTreeMap<String, BTreeSet<String>> {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root())
        .output()
        .expect("run cargo metadata");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).expect("metadata is JSON");
    let mut map = BTreeMap::new();
    for p in meta["packages"].as_array().expect("packages") {
        let name = p["name"].as_str().expect("name").to_string();
        let deps: BTreeSet<String> = p["dependencies"]
            .as_array()
            .expect("dependencies")
            .iter()
            .filter(|d| d["kind"].is_null())
            .map(|d| d["name"].as_str().expect("dependency name").to_string())
            .collect();
        map.insert(name, deps);
    }
    map
}

/// The dependency table of ARCHITECTURE.md: which other soilbin crates each may use, and which
/// outside crates it must not.
#[test]
fn crates_depend_only_as_the_architecture_allows() {
    let allowed: [(&str, &[&str]); 9] = [
        ("soilbin-model", &[]),
        ("soilbin-formats", &["soilbin-model"]),
        ("soilbin-ingest", &["soilbin-model", "soilbin-formats"]),
        ("soilbin-sim", &["soilbin-model", "soilbin-formats"]),
        ("soilbin-fit", &["soilbin-model"]),
        ("soilbin-discover", &["soilbin-model", "soilbin-fit"]),
        ("soilbin-report", &[]),
        (
            "soilbin-workflow",
            &[
                "soilbin-model",
                "soilbin-formats",
                "soilbin-ingest",
                "soilbin-sim",
                "soilbin-fit",
                "soilbin-discover",
                "soilbin-report",
            ],
        ),
        (
            "soilbin-cli",
            &[
                "soilbin-model",
                "soilbin-formats",
                "soilbin-ingest",
                "soilbin-sim",
                "soilbin-fit",
                "soilbin-discover",
                "soilbin-report",
                "soilbin-workflow",
            ],
        ),
    ];
    let deps = soilbin_dependencies();
    let ours: BTreeSet<&str> = deps
        .keys()
        .map(String::as_str)
        .filter(|n| n.starts_with("soilbin-"))
        .collect();
    let listed: BTreeSet<&str> = allowed.iter().map(|(n, _)| *n).collect();
    assert_eq!(ours, listed, "every crate of the workspace is in the table");
    for (name, may) in allowed {
        let used: BTreeSet<&str> = deps[name]
            .iter()
            .map(String::as_str)
            .filter(|d| d.starts_with("soilbin-"))
            .collect();
        let may: BTreeSet<&str> = may.iter().copied().collect();
        let extra: Vec<&&str> = used.difference(&may).collect();
        assert!(
            extra.is_empty(),
            "{name} depends on {extra:?}, which the table forbids"
        );
    }
    // Only the binary prints or uses anyhow; only the catalog uses polars; the fit is the only
    // crate that solves QPs.
    for (name, d) in &deps {
        if name != "soilbin-cli" {
            assert!(!d.contains("anyhow"), "{name} uses anyhow");
        }
        if name != "soilbin-ingest" {
            assert!(
                !d.iter().any(|x| x.starts_with("polars")),
                "{name} uses polars"
            );
        }
        if name != "soilbin-fit" {
            assert!(!d.contains("clarabel"), "{name} uses clarabel");
        }
    }
}

/// The library source of a crate: `src/**/*.rs`, each file cut at its first `#[cfg(test)]`,
/// files that are test modules (`tests.rs`, `*_tests.rs`, `sample.rs`) left out.
fn library_source(krate: &str) -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).expect("read src") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(&root().join("crates").join(krate).join("src"), &mut files);
    files.sort();
    files
        .into_iter()
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name != "tests.rs" && !name.ends_with("_tests.rs") && name != "sample.rs"
        })
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("read source");
            let lib = text
                .find("#[cfg(test)]")
                .map_or(text.as_str(), |i| &text[..i])
                .to_string();
            (p, lib)
        })
        .collect()
}

#[test]
fn the_physics_the_formats_and_the_report_do_no_file_io() {
    for krate in ["soilbin-model", "soilbin-formats", "soilbin-report"] {
        for (path, text) in library_source(krate) {
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                assert!(
                    !code.contains("std::fs") && !code.contains("File::"),
                    "{}:{}: file I/O in {krate}: {line}",
                    path.display(),
                    i + 1
                );
            }
        }
    }
}

#[test]
fn only_the_binary_prints() {
    for krate in [
        "soilbin-model",
        "soilbin-formats",
        "soilbin-ingest",
        "soilbin-sim",
        "soilbin-fit",
        "soilbin-discover",
        "soilbin-report",
        "soilbin-workflow",
    ] {
        for (path, text) in library_source(krate) {
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for m in ["println!", "eprintln!", "print!(", "eprint!(", "dbg!("] {
                    assert!(
                        !code.contains(m),
                        "{}:{}: {krate} prints ({m}): {line}",
                        path.display(),
                        i + 1
                    );
                }
            }
        }
    }
}
