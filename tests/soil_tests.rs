//! End to end: plate and shear files in the wrong unit are refused at ingest, naming the file,
//! line, column and the probable unit, before a fit can turn them into nonsense far away.

#![allow(clippy::unwrap_used)] // a test crate: helpers outside #[test] fns unwrap too

use crate::common::*;

/// The second column of a two-column CSV divided by 1000 (Pa written as kPa).
fn to_kpa(text: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| match (i, l.split_once(',')) {
            (0, _) | (_, None) => format!("{l}\n"),
            (_, Some((a, b))) => format!("{a},{:.5}\n", b.parse::<f64>().unwrap() / 1e3),
        })
        .collect()
}

#[test]
fn shear_stress_and_plate_pressure_in_kpa_are_refused_with_the_unit() {
    let dir = tempfile::tempdir().unwrap();
    for (file, column) in [
        ("shear/natural-s4000.csv", "shear_stress_Pa"),
        ("plate/natural-b50.csv", "pressure_Pa"),
    ] {
        let bad = dir.path().join(file.replace('/', "-"));
        copy_dir(&natural(), &bad);
        let p = bad.join(file);
        std::fs::write(&p, to_kpa(&std::fs::read_to_string(&p).unwrap())).unwrap();
        let out = soilbin(&[&"ingest", &"--check", &bad]);
        assert!(!out.status.success());
        let e = text(&out.stderr);
        assert!(e.contains(&format!("{file}:")), "{e}");
        assert!(e.contains(&format!("(column {column})")), "{e}");
        assert!(e.contains(&format!("was {column} logged in kPa?")), "{e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    // The examples as they are pass.
    ok(&soilbin(&[&"ingest", &"--check", &natural()]));
    ok(&soilbin(&[&"ingest", &"--check", &loose()]));
}
