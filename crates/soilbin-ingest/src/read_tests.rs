//! Tests of the reading half: the example batches, every refusal with its message, synthetic
//! runs with known truth (accuracy), the fuzz corpus, and a release-build timing.

use crate::formats::{self, GENERIC_V1, JLU_DAQ_V1};
use crate::{IngestError, RunSamples, SourceFormat, read_batch, steady};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn datasets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets")
}

fn count_empty_cell_lines(path: &Path) -> u64 {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('\u{feff}'))
        .filter(|l| l.split(',').any(|c| c.trim().is_empty()))
        .count() as u64
}

#[test]
fn example_natural_batch_reads_fully_with_plausible_values() {
    let dir = datasets().join("2011-05-natural");
    let b = read_batch(&dir).unwrap();
    assert_eq!(b.name, "2011-05-natural");
    assert_eq!(b.soil, "JLU-2a");
    assert_eq!(b.trials.len(), 48);
    assert_eq!(b.samples.len(), 48);
    assert_eq!(b.plate_tests.len(), 2);
    assert_eq!(b.shear_tests.len(), 4);
    // batch.toml + 2 plate + 4 shear + 48 logs.
    assert_eq!(b.files.len(), 55);
    assert_eq!(b.files[0].path, "batch.toml");
    assert_eq!(
        b.files[0].sha256,
        "68124bc70e70f7abe5654a441b92eb7e51617b08e9cde922b22b6497116a3bca"
    );
    let f = b
        .files
        .iter()
        .find(|f| f.path == "N-LC-060-10-15-r1.txt")
        .unwrap();
    assert_eq!(f.size_bytes, 109_860);
    assert_eq!(
        f.sha256,
        "996743eb325ed3c0a1bd35ede3e4f1315b9363f83b050130e87977d4bd64e41f"
    );
    let jlu = b
        .trials
        .iter()
        .filter(|t| t.format == SourceFormat::JluDaqV1)
        .count();
    assert_eq!(jlu, 24);
    for (t, s) in b.trials.iter().zip(&b.samples) {
        assert_eq!(t.trial_id, s.trial_id);
        let slip = t.slip.unwrap();
        let set = t.slip_set.unwrap();
        assert!(
            (slip - set).abs() < 0.05,
            "{}: slip {slip} vs set {set}",
            t.trial_id
        );
        let z = t.sinkage_m.unwrap();
        let z0 = t.static_sinkage_m.unwrap();
        assert!((0.002..0.1).contains(&z), "{}: sinkage {z}", t.trial_id);
        assert!(z0 > 0.0 && z0 < z, "{}: static {z0} vs {z}", t.trial_id);
        let v = t.speed_m_s.unwrap() * 1e3;
        let vset = t.speed_set_m_s.unwrap() * 1e3;
        assert!(
            (v - vset).abs() < 0.02 * vset,
            "{}: {v} vs {vset}",
            t.trial_id
        );
        assert!(t.torque_nm.unwrap() > 0.3, "{}", t.trial_id);
        assert_eq!(
            t.dropped_rows,
            count_empty_cell_lines(&dir.join(&t.file)),
            "{}",
            t.file
        );
        assert!(t.spikes_removed > 0, "{} has spikes", t.file);
        assert_eq!(t.samples as usize, s.time_s.len());
        assert!(s.spike.iter().filter(|&&x| x).count() as u64 <= t.spikes_removed);
        let (a, e) = (t.steady_start_s.unwrap(), t.steady_end_s.unwrap());
        assert!(a > 2.0 && e > a + 2.0, "{}: window {a}..{e}", t.trial_id);
        assert_eq!(t.lug_count > 0, t.lug_amplitude_torque_nm.is_some());
        let rr = t.rolling_resistance_n.unwrap();
        assert!((rr - (t.torque_nm.unwrap() / t.radius_m - t.drawbar_n.unwrap())).abs() < 1e-12);
        // SI: time in s, the derived slip settles near the measured slip.
        assert!(s.time_s.last().unwrap() > &10.0);
        assert!(s.slip[0].is_nan(), "no wheel speed in the pre-roll");
    }
    // A jlu header's metadata made it through: percent → ratio, 自然 → natural.
    let t = b
        .trials
        .iter()
        .find(|t| t.trial_id == "N-LC-060-10-15-r1")
        .unwrap();
    assert_eq!(t.slip_set, Some(0.1));
    assert_eq!(t.load_n, 60.0);
    assert_eq!(t.date.as_deref(), Some("2011-05-14"));
    assert_eq!(t.soil_state, soilbin_model::SoilState::Natural);
    // Measured from the data: ω = 0.110694 rad/s at 15 mm/s and r = 0.15 m → s = 0.0966.
    assert!((t.slip.unwrap() - 0.0966).abs() < 0.001, "{:?}", t.slip);
    assert!(
        (t.sinkage_m.unwrap() - 0.02138).abs() < 3e-4,
        "{:?}",
        t.sinkage_m
    );
    assert!((t.static_sinkage_m.unwrap() - 0.01497).abs() < 1e-4);
    assert_eq!(b.plate_tests[0].plate_width_m, 0.03);
    assert!(b.plate_tests[0].sinkage_m.len() > 5);
    assert_eq!(b.shear_tests[3].normal_stress_pa, 8000.0);
}

#[test]
fn example_loose_batch_reads_fully() {
    let b = read_batch(&datasets().join("2011-06-loose")).unwrap();
    assert_eq!(b.trials.len(), 12);
    assert_eq!(b.files.len(), 1 + 2 + 4 + 12);
    for t in &b.trials {
        assert_eq!(t.soil_state, soilbin_model::SoilState::Loose);
        assert!(
            (t.slip.unwrap() - t.slip_set.unwrap()).abs() < 0.05,
            "{}",
            t.trial_id
        );
        assert!(t.sinkage_m.unwrap() > 0.005, "{}", t.trial_id);
    }
}

// ---------------------------------------------------------------- refusals

const GOOD_LOG: &str = "time_s,carriage_x_m,sinkage_m,wheel_angle_rad,torque_Nm,drawbar_N\n";

fn generic_rows(n: usize) -> String {
    let mut s = String::from(GOOD_LOG);
    for i in 0..n {
        let t = i as f64 * 0.01;
        let m = (t - 0.5).max(0.0);
        let _ = writeln!(
            s,
            "{t:.3},{:.6},{:.6},{:.5},{:.4},{:.3}",
            0.02 * m,
            0.01 + 0.001 * (i % 3) as f64,
            0.02 * m / 0.15 / 0.8,
            1.0 + 0.01 * (i % 5) as f64,
            0.5 - 0.02 * (i % 4) as f64
        );
    }
    s
}

const MANIFEST: &str = r#"batch = "t"
soil = "JLU-2a"

[[wheel]]
id = "SC"
shape = "cylinder"
radius_m = 0.15
width_m = 0.11

[[trial]]
file = "run.csv"
format = "generic-v1"
id = "A"
wheel = "SC"
soil_state = "natural"
load_N = 30.0
slip_set = 0.2
speed_set_mm_s = 20.0
"#;

fn batch_with(manifest: &str, files: &[(&str, &[u8])]) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("batch.toml"), manifest).unwrap();
    for (name, content) in files {
        let p = d.path().join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, content).unwrap();
    }
    d
}

fn refuse(manifest: &str, files: &[(&str, &[u8])]) -> String {
    let d = batch_with(manifest, files);
    match read_batch(d.path()) {
        Ok(_) => panic!("expected a refusal"),
        Err(e) => e.to_string(),
    }
}

fn log_with_line(line_no: usize, replacement: &str) -> String {
    // line_no is 1-based, counting the header row as line 1.
    generic_rows(300)
        .lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == line_no { replacement } else { l })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn a_good_synthetic_batch_is_accepted() {
    let log = generic_rows(300);
    let d = batch_with(MANIFEST, &[("run.csv", log.as_bytes())]);
    let b = read_batch(d.path()).unwrap();
    assert_eq!(b.trials.len(), 1);
    let t = &b.trials[0];
    assert!((t.slip.unwrap() - 0.2).abs() < 1e-3, "{:?}", t.slip);
    assert!((t.speed_m_s.unwrap() - 0.020).abs() < 1e-5);
}

/// One refusal of a generic-v1 batch: the good batch (`MANIFEST` with a 300-row `run.csv`)
/// edited, and where and what the refusal must say.
struct Refusal {
    /// What the edit is, for failure messages.
    what: &'static str,
    /// batch.toml as edited.
    manifest: String,
    /// The files besides batch.toml as edited (name, content).
    files: Vec<(&'static str, Vec<u8>)>,
    /// How the message starts: `file:line:column` (or the file alone where the refusal has no
    /// position in it).
    at: &'static str,
    /// A fragment the message holds: for most rows the whole rest of it.
    says: &'static str,
}

/// The good batch with batch.toml edited by `m` and run.csv replaced by `log`.
fn refusal(
    what: &'static str,
    m: impl Fn(&str) -> String,
    log: Option<String>,
    at: &'static str,
    says: &'static str,
) -> Refusal {
    Refusal {
        what,
        manifest: m(MANIFEST),
        files: log.map_or_else(Vec::new, |l| vec![("run.csv", l.into_bytes())]),
        at,
        says,
    }
}

/// The one check of every refusal row: refused, at that place, saying that.
fn check(r: &Refusal) {
    let files: Vec<(&str, &[u8])> = r.files.iter().map(|(n, c)| (*n, c.as_slice())).collect();
    let e = refuse(&r.manifest, &files);
    assert!(
        e.starts_with(r.at),
        "{}: expected the refusal at {}, got: {e}",
        r.what,
        r.at
    );
    assert!(
        e.contains(r.says),
        "{}: expected {:?} in: {e}",
        r.what,
        r.says
    );
}

#[test]
fn refusals_name_file_line_column_and_what_was_expected() {
    let same = |m: &str| m.to_string();
    let good = || Some(generic_rows(300));
    let edit = |from: &'static str, to: &'static str| move |m: &str| m.replace(from, to);
    let second_trial = |m: &str| {
        format!(
            "{m}\n[[trial]]\nfile = \"run2.csv\"\nformat = \"generic-v1\"\nid = \"A\"\nwheel = \"SC\"\nsoil_state = \"natural\"\nload_N = 30.0\nslip_set = 0.2\nspeed_set_mm_s = 20.0\n"
        )
    };
    let mut truncated = generic_rows(300);
    truncated.push_str("3.000,0.0500,0.01");
    let mut rows = vec![
        // The log: cells, rows, columns.
        refusal(
            "a non-numeric cell",
            same,
            Some(log_with_line(17, "0.150,0.000000,abc,0.00000,1.0000,0.500")),
            "run.csv:17:3",
            r#"(column sinkage_m): expected a number, found "abc""#,
        ),
        refusal(
            "a truncated last row",
            same,
            Some(truncated),
            "run.csv:302:4",
            "(column wheel_angle_rad): expected 6 cells, found only 3 (a truncated row)",
        ),
        refusal(
            "a missing column",
            same,
            Some(generic_rows(50).replacen(",drawbar_N", "", 1)),
            "run.csv:1:6",
            "(column drawbar_N): expected column \"drawbar_N\"",
        ),
        refusal(
            "an extra column",
            same,
            Some(generic_rows(50).replacen("drawbar_N", "drawbar_N,humidity", 1)),
            "run.csv:1:7",
            "(column humidity): expected one of the columns time_s,",
        ),
        refusal(
            "an extra cell",
            same,
            Some(log_with_line(5, "0.030,0,0.01,0,1.0,0.5,9.9")),
            "run.csv:5:7",
            "(column (none)): expected 6 cells (time_s,carriage_x_m,sinkage_m,wheel_angle_rad,torque_Nm,drawbar_N), found an extra cell \"9.9\"",
        ),
        refusal(
            "time not increasing",
            same,
            Some(log_with_line(
                10,
                "0.070,0.000000,0.010000,0.00000,1.0000,0.500",
            )),
            "run.csv:10:1",
            "(column time_s): expected a value greater than the previous row's (line 9, 0.070), found \"0.070\" (time not increasing)",
        ),
        refusal(
            "an empty file",
            same,
            Some(String::new()),
            "run.csv:1:",
            " empty file: expected a row of column names",
        ),
        refusal(
            "a column row without data",
            same,
            Some(GOOD_LOG.to_string()),
            "run.csv:2:",
            " empty file: expected data rows after the column row",
        ),
        // The entry's `file = …` is on line 11, its value at column 8.
        refusal(
            "a listed file that is missing",
            same,
            None,
            "run.csv: cannot read (",
            "); listed in batch.toml:11:8",
        ),
        // batch.toml: entries.
        refusal(
            "an unknown format",
            edit("generic-v1", "generic-v2"),
            Some(generic_rows(50)),
            "batch.toml:12:10",
            ": [[trial]] #1 (file = \"run.csv\"): unknown format \"generic-v2\": expected one of jlu-daq-v1, generic-v1",
        ),
        refusal(
            "an unknown wheel",
            edit("wheel = \"SC\"", "wheel = \"XX\""),
            good(),
            "batch.toml:14:9",
            ": [[trial]] #1 (file = \"run.csv\"): wheel \"XX\" is not a [[wheel]] of batch.toml: expected one of SC",
        ),
        refusal(
            "a duplicate trial id",
            second_trial,
            good(),
            "batch.toml:23:6",
            ": [[trial]] #2 (file = \"run2.csv\"): duplicate trial id \"A\": already used by run.csv; expected each trial id once",
        ),
        // batch.toml: values out of range.
        refusal(
            "slip_set = 1",
            edit("slip_set = 0.2", "slip_set = 1.0"),
            good(),
            "batch.toml:17:12",
            ": [[trial]] #1 (file = \"run.csv\"): slip_set = 1 is out of range: expected 0 <= slip_set < 1",
        ),
        refusal(
            "a negative load",
            edit("load_N = 30.0", "load_N = -5.0"),
            good(),
            "batch.toml:16:10",
            ": [[trial]] #1 (file = \"run.csv\"): load_N = -5 is out of range: expected load_N > 0",
        ),
        refusal(
            "a zero radius",
            edit("radius_m = 0.15", "radius_m = 0.0"),
            good(),
            "batch.toml:4:1",
            ": [[wheel]] #1 (id = \"SC\"): radius_m = 0 is out of range: expected 0 < radius_m <= 2",
        ),
        refusal(
            "a negative kphi",
            |m: &str| {
                format!(
                    "{m}\n[soil_parameters.natural]\nkc = 1400.0\nkphi = -1.0\nn = 1.0\nc = 170.0\nphi_deg = 35.0\nK = 0.018\n"
                )
            },
            good(),
            "batch.toml:20:1",
            ": [soil_parameters.natural]: kphi (N/m^(n+2)) = -1 is out of range: expected kphi > 0",
        ),
        refusal(
            "an unknown shape",
            edit("\"cylinder\"", "\"barrel\""),
            None,
            "batch.toml:6:9",
            ": unknown variant `barrel`, expected `cylinder` or `drum`",
        ),
        refusal(
            "a lug height on a smooth wheel",
            edit("width_m = 0.11", "width_m = 0.11\nlug_height_m = 0.01"),
            None,
            "batch.toml:4:1",
            ": [[wheel]] #1 (id = \"SC\"): lug_height_m = 0.01 is out of range: expected 0 on a smooth wheel (lug_count = 0)",
        ),
        refusal(
            "a drum without its edge radius",
            edit("shape = \"cylinder\"", "shape = \"drum\""),
            None,
            "batch.toml:4:1",
            ": [[wheel]] #1 (id = \"SC\"): missing `edge_radius_m`: expected the rim radius at the edges of a drum (0.5·radius_m <= edge_radius_m < radius_m)",
        ),
        refusal(
            "lugs without a lug height",
            edit("width_m = 0.11", "width_m = 0.11\nlug_count = 16"),
            None,
            "batch.toml:4:1",
            ": [[wheel]] #1 (id = \"SC\"): lug_height_m is 0 or missing on a wheel with lug_count = 16: expected the lug height (m, > 0)",
        ),
        // batch.toml: not TOML, or not the manifest's shape.
        refusal(
            "invalid TOML",
            edit("width_m = 0.11", "width_m = = 0.11"),
            None,
            "batch.toml:8:",
            "",
        ),
        refusal(
            "an unknown field",
            edit("width_m = 0.11", "width_m = 0.11\ncolour = \"red\""),
            None,
            "batch.toml:9:1",
            ": unknown field `colour`",
        ),
        // Values that are well formed but not real.
        refusal(
            "a date that is no calendar date",
            |m: &str| format!("{m}date = \"2011-13-45\"\n"),
            good(),
            "batch.toml:19:8",
            ": [[trial]] #1 (file = \"run.csv\"): date \"2011-13-45\" is not a calendar date: expected YYYY-MM-DD (e.g. 2011-05-14)",
        ),
    ];
    // The second trial of the duplicate-id row needs its own log.
    for r in &mut rows {
        if r.manifest.contains("run2.csv") {
            r.files.push(("run2.csv", generic_rows(300).into_bytes()));
        }
    }
    for r in &rows {
        check(r);
    }
}

/// A table exported the way a spreadsheet in another locale saves CSV: cells separated by
/// `sep`, and with `decimal_comma` the decimal points written as commas.
fn exported(text: &str, sep: &str, decimal_comma: bool) -> String {
    text.lines()
        .map(|l| {
            if l.starts_with('#') {
                return l.to_string();
            }
            let l = if decimal_comma {
                l.replace('.', "\u{1}")
            } else {
                l.to_string()
            };
            l.replace(',', sep).replace('\u{1}', ",")
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

const PLATE_MANIFEST: &str =
    "\n[[plate_test]]\nfile = \"plate/p.csv\"\nsoil_state = \"natural\"\nplate_width_m = 0.05\n";
const PLATE: &str = "sinkage_m,pressure_Pa\n0.000500,424.81\n0.001256,1087.93\n0.002100,1700.50\n";

#[test]
fn foreign_csv_dialects_and_nan_cells_are_refused_with_a_hint() {
    let same = |m: &str| m.to_string();
    let with_plate = |m: &str| format!("{m}{PLATE_MANIFEST}");
    let log = generic_rows(300);
    let summary =
        |m: &str| format!("{m}\n[[summary]]\nfile = \"ding.csv\"\nformat = \"summary-v1\"\n");
    let mut rows = vec![
        refusal(
            "a semicolon-separated log with decimal commas",
            same,
            Some(exported(&log, ";", true)),
            "run.csv:1:1",
            "(an extra or unknown column); the file looks like a semicolon-separated export with decimal commas: save it comma-separated with decimal points (0.123, not 0,123)",
        ),
        refusal(
            "a semicolon-separated log with decimal points",
            same,
            Some(exported(&log, ";", false)),
            "run.csv:1:1",
            "; the file looks like a semicolon-separated export: save it comma-separated",
        ),
        refusal(
            "a tab-separated log",
            same,
            Some(exported(&log, "\t", false)),
            "run.csv:1:1",
            "; the file looks like a tab-separated export: save it comma-separated",
        ),
        refusal(
            "a tab-separated log with decimal commas",
            same,
            Some(exported(&log, "\t", true)),
            "run.csv:1:1",
            "; the file looks like a tab-separated export with decimal commas",
        ),
        refusal(
            "NaN in a log",
            same,
            Some(log_with_line(17, "0.150,0.000000,NaN,0.00000,1.0000,0.500")),
            "run.csv:17:3",
            "(column sinkage_m): expected a number, found \"NaN\"; leave a dropped sample empty (a row with an empty cell is left out and counted as dropped)",
        ),
        refusal(
            "nan in a log",
            same,
            Some(log_with_line(20, "0.180,0.000000,0.01,0.00000,nan,0.500")),
            "run.csv:20:5",
            "(column torque_Nm): expected a number, found \"nan\"; leave a dropped sample empty",
        ),
        refusal(
            "NA in a log",
            same,
            Some(log_with_line(21, "0.190,0.000000,0.01,0.00000,1.0,NA")),
            "run.csv:21:6",
            "(column drawbar_N): expected a number, found \"NA\"; leave a dropped sample empty",
        ),
        refusal(
            "-nan in a log",
            same,
            Some(log_with_line(22, "0.200,-nan,0.01,0.00000,1.0,0.5")),
            "run.csv:22:2",
            "(column carriage_x_m): expected a number, found \"-nan\"; leave a dropped sample empty",
        ),
        // Words that are not a missing number get no hint (checked exactly below).
        refusal(
            "inf in a log",
            same,
            Some(log_with_line(23, "0.210,0.000000,inf,0.00000,1.0,0.5")),
            "run.csv:23:3",
            "(column sinkage_m): expected a number, found \"inf\"",
        ),
        Refusal {
            files: vec![("run.csv", log.clone().into_bytes()), ("plate/p.csv", exported(PLATE, ";", true).into_bytes())],
            ..refusal(
                "a semicolon-separated plate test",
                with_plate,
                None,
                "plate/p.csv:1:1",
                "; the file looks like a semicolon-separated export with decimal commas",
            )
        },
        Refusal {
            files: vec![("run.csv", log.clone().into_bytes()), ("plate/p.csv", PLATE.replace("1087.93", "NaN").into_bytes())],
            ..refusal(
                "NaN in a plate test",
                with_plate,
                None,
                "plate/p.csv:3:2",
                "(column pressure_Pa): expected a number, found \"NaN\"; delete the row of a dropped sample (a plate or shear test takes no empty cells)",
            )
        },
        Refusal {
            files: vec![
                ("run.csv", log.clone().into_bytes()),
                ("ding.csv", b"trial_id,wheel,soil_state,load_N,slip,speed_mm_s,sinkage_m,torque_Nm,drawbar_N\nD1,SC,natural,60,#N/A,20,0.012,1.5,3.0\n".to_vec()),
            ],
            ..refusal(
                "#N/A in a summary table",
                summary,
                None,
                "ding.csv:2:5",
                "(column slip): expected a number or an empty cell, found \"#N/A\"; leave a value that was not reported empty",
            )
        },
    ];
    // A jlu-daq-v1 log saved from a spreadsheet: its header lines pass, its column row not.
    rows.push(Refusal {
        what: "a semicolon-separated jlu-daq-v1 log",
        manifest: JLU_MANIFEST.to_string(),
        files: vec![(
            "j.txt",
            exported(&jlu_log("60", "自然"), ";", true).into_bytes(),
        )],
        at: "j.txt:11:1",
        says: "; the file looks like a semicolon-separated export with decimal commas",
    });
    for r in &rows {
        check(r);
    }
    // A comma-separated file's bad cell, or a word that is no missing number, has no hint.
    let e = refuse(
        MANIFEST,
        &[(
            "run.csv",
            log_with_line(23, "0.210,0.000000,inf,0.00000,1.0,0.5").as_bytes(),
        )],
    );
    assert_eq!(
        e,
        "run.csv:23:3 (column sinkage_m): expected a number, found \"inf\""
    );
}

fn jlu_log(load: &str, state: &str) -> String {
    let mut s = format!(
        "\u{feff}# 轻载荷月壤—车轮土槽测试系统 数据文件\r\n# 试验编号: J1\r\n# 日期: 2011-05-14\r\n# 车轮编号: SC\r\n# 月壤: JLU-2a\r\n# 整备状态: {state}\r\n# 垂直载荷(N): {load}\r\n# 设定滑转率(%): 20\r\n# 设定速度(mm/s): 20\r\n# 采样频率(Hz): 100\r\n时间(ms),水平位移(mm),垂直位移(mm),轮转角(°),驱动扭矩(N·m),挂钩牵引力(N)\r\n"
    );
    for i in 0..300 {
        let t = i as f64 * 10.0;
        let m = (t / 1000.0 - 0.5).max(0.0);
        let x = 20.0 * m;
        let a = (x / 150.0 / 0.8).to_degrees();
        let _ = write!(s, "{t:.0},{x:.3},12.000,{a:.2},1.0000,0.500\r\n");
    }
    s
}

const JLU_MANIFEST: &str = r#"batch = "t"
soil = "JLU-2a"

[[wheel]]
id = "SC"
shape = "cylinder"
radius_m = 0.15
width_m = 0.11

[[trial]]
file = "j.txt"
format = "jlu-daq-v1"
"#;

#[test]
fn reads_jlu_with_bom_and_crlf_and_refuses_disagreement() {
    let log = jlu_log("60", "自然");
    let d = batch_with(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    let b = read_batch(d.path()).unwrap();
    let t = &b.trials[0];
    assert_eq!(t.trial_id, "J1");
    assert_eq!(t.load_n, 60.0);
    assert!((t.slip.unwrap() - 0.2).abs() < 2e-3, "{:?}", t.slip);
    assert!((t.sinkage_m.unwrap() - 0.012).abs() < 1e-9);
    assert!((b.samples[0].time_s[1] - 0.01).abs() < 1e-12);

    let m = format!("{JLU_MANIFEST}load_N = 90.0\n");
    let e = refuse(&m, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:7:12: load_N disagrees: the file header says 60, batch.toml:13:10 says 90"
    );
    let m = format!("{JLU_MANIFEST}soil_state = \"loose\"\n");
    let e = refuse(&m, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:6:9: soil_state disagrees: the file header says 自然 (natural), batch.toml:13:14 says loose"
    );
    let bad = jlu_log("60", "潮湿");
    let e = refuse(JLU_MANIFEST, &[("j.txt", bad.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:6:9 (column 整备状态): expected one of 自然 (natural), 松软 (loose), found \"潮湿\""
    );
    let bad = jlu_log("sixty", "自然");
    let e = refuse(JLU_MANIFEST, &[("j.txt", bad.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:7:12 (column 垂直载荷(N)): expected a number, found \"sixty\""
    );
    let bad = log.replace("1.0000,0.500\r\n10,", "1.0000,0.500\r\n10,x");
    let e = refuse(JLU_MANIFEST, &[("j.txt", bad.as_bytes())]);
    assert!(
        e.starts_with("j.txt:13:2 (column 水平位移(mm)): expected a number, found \"x"),
        "{e}"
    );
}

#[test]
fn empty_cells_are_dropped_and_counted() {
    let mut log = String::from(GOOD_LOG);
    for (i, l) in generic_rows(300).lines().skip(1).enumerate() {
        if i % 50 == 7 {
            let cells: Vec<&str> = l.split(',').collect();
            let _ = writeln!(log, "{},,{}", cells[0], cells[2..].join(","));
        } else {
            let _ = writeln!(log, "{l}");
        }
    }
    let d = batch_with(MANIFEST, &[("run.csv", log.as_bytes())]);
    let b = read_batch(d.path()).unwrap();
    assert_eq!(b.trials[0].dropped_rows, 6);
    assert_eq!(b.trials[0].samples, 294);
    assert_eq!(b.samples[0].time_s.len(), 294);
}

// ---------------------------------------------------------------- synthetic truth

/// Deterministic pseudo-random numbers: the project's one generator
/// ([`soilbin_model::rng::Rng`]) with a uniform range.
struct Rng(soilbin_model::rng::Rng);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn uniform(&mut self) -> f64 {
        self.0.uniform()
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    fn normal(&mut self) -> f64 {
        self.0.normal_unpaired()
    }
}

/// Truth of one synthetic run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Truth {
    pub slip: f64,
    pub speed_mm_s: f64,
    pub sinkage_m: f64,
    pub torque_nm: f64,
    pub drawbar_n: f64,
    pub static_sinkage_m: f64,
    /// Amplitudes of the lug oscillation injected at steady state (sinkage m, torque N·m,
    /// drawbar N): sin(lug_count·θ + phase) times these; 0 on a smooth wheel.
    pub lug_amplitude: [f64; 3],
}

/// A synthetic run in `fmt` (jlu-daq-v1 or generic-v1), noise levels as in the examples:
/// σ 0.1 mm sinkage, 0.02 N·m torque, 0.3 N drawbar; ~0.3 % spikes of +4..7 N·m / +60..90 N;
/// ~1 % rows with an empty cell; exponential start transient over 40–70 mm of travel;
/// lug oscillation; a slow 1 % torque wander; 400 mm of travel.
pub(crate) fn synthetic_run(seed: u64, lugs: u32, jlu: bool) -> (String, Truth) {
    let mut r = Rng(soilbin_model::rng::Rng::new(seed));
    let radius = 0.15;
    let slip_set = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6][(seed % 7) as usize];
    let slip = (slip_set + r.range(-0.015, 0.015)).max(0.0);
    let speed = [15.0, 20.0, 25.0, 35.0, 40.0][(seed % 5) as usize] * 1e-3;
    let omega = speed / (radius * (1.0 - slip));
    let z0 = r.range(0.004, 0.02);
    let zss = z0 + r.range(0.003, 0.03);
    let tss = r.range(0.5, 6.0);
    let dpss = r.range(-4.0, 15.0);
    let length = r.range(0.04, 0.07);
    let pre = r.range(0.6, 1.5);
    let travel = 0.4;
    let fs = 100.0;
    let n = ((pre + travel / speed) * fs) as usize;
    let (az, at, ad) = if lugs > 0 {
        (
            r.range(0.1e-3, 0.4e-3),
            r.range(0.05, 0.2) * tss,
            r.range(0.1, 0.8),
        )
    } else {
        (0.0, 0.0, 0.0)
    };
    let phase = r.range(0.0, std::f64::consts::TAU);
    let wander_p = r.range(6.0, 12.0);
    let mut s = String::with_capacity(n * 48);
    if jlu {
        let _ = write!(
            s,
            "\u{feff}# 轻载荷月壤—车轮土槽测试系统 数据文件\n# 试验编号: S{seed}\n# 日期: 2011-05-14\n# 车轮编号: W\n# 月壤: JLU-2a\n# 整备状态: 自然\n# 垂直载荷(N): 60\n# 设定滑转率(%): {}\n# 设定速度(mm/s): {}\n# 采样频率(Hz): 100\n时间(ms),水平位移(mm),垂直位移(mm),轮转角(°),驱动扭矩(N·m),挂钩牵引力(N)\n",
            slip_set * 100.0,
            speed * 1e3
        );
    } else {
        s.push_str(GOOD_LOG);
    }
    for i in 0..n {
        let t = i as f64 / fs;
        let m = (t - pre).max(0.0);
        let x = speed * m;
        let th = omega * m;
        let f = 1.0 - (-x / length).exp();
        let lug = (f64::from(lugs) * th + phase).sin();
        let wander = 1.0 + 0.01 * (std::f64::consts::TAU * t / wander_p).sin();
        let mut z = z0 + (zss - z0) * f + az * f * lug + 1e-4 * r.normal();
        let mut tq = tss * f * wander + at * f * lug + 0.02 * r.normal();
        let mut dp = dpss * f + ad * f * lug + 0.3 * r.normal();
        if r.uniform() < 0.003 {
            tq += r.range(4.0, 7.0);
        }
        if r.uniform() < 0.003 {
            dp += r.range(60.0, 90.0);
        }
        if r.uniform() < 0.002 {
            z += r.range(0.005, 0.01);
        }
        let mut cells = if jlu {
            [
                format!("{:.0}", t * 1e3),
                format!("{:.3}", x * 1e3),
                format!("{:.3}", z * 1e3),
                format!("{:.2}", th.to_degrees()),
                format!("{tq:.4}"),
                format!("{dp:.3}"),
            ]
        } else {
            [
                format!("{t:.3}"),
                format!("{x:.6}"),
                format!("{z:.6}"),
                format!("{th:.5}"),
                format!("{tq:.4}"),
                format!("{dp:.3}"),
            ]
        };
        if i > 0 && r.uniform() < 0.01 {
            cells[1 + (r.next_u64() % 5) as usize].clear();
        }
        let _ = writeln!(s, "{}", cells.join(","));
    }
    let truth = Truth {
        slip,
        speed_mm_s: speed * 1e3,
        sinkage_m: zss,
        torque_nm: tss,
        drawbar_n: dpss,
        static_sinkage_m: z0,
        lug_amplitude: [az, at, ad],
    };
    (s, truth)
}

fn run_from(text: &str, jlu: bool) -> RunSamples {
    let fmt = if jlu { &JLU_DAQ_V1 } else { &GENERIC_V1 };
    let mut p = formats::parse_table("synthetic", text.as_bytes(), fmt).unwrap();
    formats::run_samples(String::new(), &mut p.slots)
}

#[test]
fn accuracy_on_synthetic_runs_with_known_truth() {
    let runs = 168u64;
    let mut ok = 0;
    let (mut worst_z, mut worst_t, mut worst_d, mut worst_s) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    let mut spikes = 0;
    for seed in 0..runs {
        let lugs = if seed % 2 == 0 { 16 } else { 0 };
        let jlu = seed % 3 == 0;
        let (text, truth) = synthetic_run(seed, lugs, jlu);
        let mut run = run_from(&text, jlu);
        let st = steady::extract(&mut run, 0.15, lugs).unwrap();
        spikes += st.spikes_removed;
        let ez = (st.sinkage_m - truth.sinkage_m).abs();
        let et = (st.torque_nm - truth.torque_nm).abs() / truth.torque_nm;
        let ed = (st.drawbar_n - truth.drawbar_n).abs();
        let es = (st.slip - truth.slip).abs();
        worst_z = worst_z.max(ez);
        worst_t = worst_t.max(et);
        worst_d = worst_d.max(ed);
        worst_s = worst_s.max(es);
        assert!((st.static_sinkage_m - truth.static_sinkage_m).abs() < 1e-4);
        assert!((st.speed_m_s * 1e3 - truth.speed_mm_s).abs() < 0.01 * truth.speed_mm_s);
        if ez <= 3e-4 && et <= 0.03 && ed <= 0.6 && es <= 0.01 {
            ok += 1;
        } else {
            eprintln!("seed {seed}: dz {ez:.2e} dT {et:.4} dDP {ed:.3} ds {es:.4}");
        }
        if lugs > 0 {
            assert!(st.lug_amplitude_torque_nm.unwrap() > 0.0);
        }
    }
    eprintln!(
        "synthetic accuracy: {ok}/{runs} within tolerance; worst |dz| {:.3} mm, |dT| {:.2} %, |dDP| {:.3} N, |ds| {:.4}; spikes removed {spikes}",
        worst_z * 1e3,
        worst_t * 100.0,
        worst_d,
        worst_s
    );
    assert!(ok as f64 >= 0.95 * runs as f64, "{ok}/{runs}");
}

#[test]
fn spike_filter_removes_isolated_spikes_and_keeps_ramps() {
    let mut x: Vec<f64> = (0..200).map(|i| f64::from(i) * 0.5).collect();
    let clean = x.clone();
    x[50] += 100.0;
    x[120] -= 80.0;
    let mut flags = vec![false; 200];
    let n = steady::despike(&mut x, &mut flags, &mut Vec::new());
    assert_eq!(n, 2);
    assert!(flags[50] && flags[120]);
    assert_eq!(x, clean);
}

/// The first-harmonic lug amplitudes come back as injected by the generator, per channel,
/// within 15 % plus three standard errors of the white noise alone over the window
/// (σ·√(2/N) for each harmonic component: σ = 0.1 mm, 0.02 N·m, 0.3 N), over lugged runs of
/// both formats whose steady window spans at least 2.5 lug periods (20 of 40 seeds, at least
/// 15 asserted); a smooth wheel has none.
#[test]
fn lug_amplitude_is_measured() {
    const NOISE: [f64; 3] = [1e-4, 0.02, 0.3];
    let mut worst = [0.0_f64; 3];
    let mut short = 0;
    for seed in 0..40u64 {
        let jlu = seed % 2 == 0;
        let (text, truth) = synthetic_run(seed, 16, jlu);
        let mut run = run_from(&text, jlu);
        let st = steady::extract(&mut run, 0.15, 16).unwrap();
        let got = [
            st.lug_amplitude_sinkage_m.unwrap(),
            st.lug_amplitude_torque_nm.unwrap(),
            st.lug_amplitude_drawbar_n.unwrap(),
        ];
        let n = st.window_samples as f64;
        let periods = (st.end_s - st.start_s) * st.wheel_speed_rad_s * 16.0 / std::f64::consts::TAU;
        if periods < 2.5 {
            // Detrending before the harmonic fit takes part of the sinusoid with the trend
            // when the window holds only a lug period or two (low slip, slow carriage): down
            // to 0.55 of the injected amplitude at one period; over 300 seeds, windows of 1.5
            // to 2.5 periods were off by up to 24 % (sinkage) and 18 % (torque), and one
            // drawbar pull by 78 %, while no window of 2.5 periods or more missed the
            // tolerance below. A known limit, not asserted here.
            short += 1;
            continue;
        }
        for q in 0..3 {
            let want = truth.lug_amplitude[q];
            assert!(want > 0.0, "the generator injects one in every channel");
            let noise = 3.0 * NOISE[q] * (2.0 / n).sqrt();
            let tol = 0.15 * want + noise;
            let err = (got[q] - want).abs();
            assert!(
                err <= tol,
                "seed {seed}, channel {q}: measured {} vs injected {want} (tol {tol}, N = {n}, {periods:.2} lug periods)",
                got[q]
            );
            worst[q] = worst[q].max(err / want);
        }
    }
    eprintln!("lug amplitude, worst relative error (z, T, DP): {worst:?}; {short} short windows");
    assert!(
        40 - short >= 15,
        "only {} of 40 runs with 2.5 lug periods or more in the window",
        40 - short
    );
    let (text0, truth0) = synthetic_run(5, 0, false);
    assert_eq!(truth0.lug_amplitude, [0.0; 3]);
    let mut run0 = run_from(&text0, false);
    let st0 = steady::extract(&mut run0, 0.15, 0).unwrap();
    assert_eq!(
        (
            st0.lug_amplitude_sinkage_m,
            st0.lug_amplitude_torque_nm,
            st0.lug_amplitude_drawbar_n
        ),
        (None, None, None)
    );
}

// ---------------------------------------------------------------- fuzz corpus

#[test]
fn fuzz_corpus_never_panics() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/log_parsers");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        panic!("fuzz corpus missing at {}", dir.display());
    };
    let mut n = 0;
    for e in entries {
        let data = std::fs::read(e.unwrap().path()).unwrap();
        crate::fuzz::fuzz_parsers(&data);
        n += 1;
    }
    assert!(n > 0, "empty corpus");
}

#[test]
#[ignore = "timing: run with --release -- --ignored --nocapture"]
fn timing_read_batch() {
    // A 168-run batch of synthetic logs (like the issue's benchmark), written to a temp folder.
    let d = tempfile::tempdir().unwrap();
    let mut manifest = String::from(
        "batch = \"bench\"\nsoil = \"JLU-2a\"\n\n[[wheel]]\nid = \"W\"\nshape = \"cylinder\"\nradius_m = 0.15\nwidth_m = 0.11\nlug_count = 16\nlug_height_m = 0.01\nlug_thickness_m = 0.003\n",
    );
    let mut bytes = 0;
    for seed in 0..168u64 {
        let jlu = seed % 2 == 0;
        let (text, _) = synthetic_run(seed, 16, jlu);
        let name = format!("run-{seed:04}.{}", if jlu { "txt" } else { "csv" });
        bytes += text.len();
        std::fs::write(d.path().join(&name), &text).unwrap();
        if jlu {
            let _ = write!(
                manifest,
                "\n[[trial]]\nfile = \"{name}\"\nformat = \"jlu-daq-v1\"\n"
            );
        } else {
            let slip_set = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6][(seed % 7) as usize];
            let _ = write!(
                manifest,
                "\n[[trial]]\nfile = \"{name}\"\nformat = \"generic-v1\"\nid = \"G{seed}\"\nwheel = \"W\"\nsoil_state = \"natural\"\nload_N = 60\nslip_set = {slip_set}\nspeed_set_mm_s = 20\n"
            );
        }
    }
    std::fs::write(d.path().join("batch.toml"), manifest).unwrap();
    let _ = read_batch(d.path()).unwrap();
    let reps = 5;
    let start = std::time::Instant::now();
    for _ in 0..reps {
        let b = read_batch(d.path()).unwrap();
        assert_eq!(b.trials.len(), 168);
    }
    let dt = start.elapsed().as_secs_f64() / f64::from(reps);
    eprintln!(
        "read_batch: 168 runs, {:.1} MB in {:.1} ms = {:.0} MB/s",
        bytes as f64 / 1e6,
        dt * 1e3,
        bytes as f64 / 1e6 / dt
    );
}

#[test]
fn error_file_accessor() {
    let e = IngestError::Run {
        file: "a.csv".into(),
        source: steady::SteadyError::NoMotion,
    };
    assert_eq!(e.file(), "a.csv");
}

#[test]
fn refuses_a_jlu_log_without_a_required_header_key() {
    let log = jlu_log("60", "自然").replace("# 车轮编号: SC\r\n", "");
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:10: expected header line `# 车轮编号: …` before the column row, found no such header line"
    );
}

#[test]
fn summary_tables_carry_what_they_give() {
    let m = format!("{MANIFEST}\n[[summary]]\nfile = \"ding.csv\"\nformat = \"summary-v1\"\n");
    let table = "trial_id,wheel,soil_state,load_N,slip,speed_mm_s,sinkage_m,torque_Nm,drawbar_N\nD1,SC,loose,60,0.2,,0.012,1.5,3.0\nD2,SC,natural,60,0.4,20,,,\n";
    let log = generic_rows(300);
    let d = batch_with(
        &m,
        &[("run.csv", log.as_bytes()), ("ding.csv", table.as_bytes())],
    );
    let b = read_batch(d.path()).unwrap();
    assert_eq!(b.trials.len(), 3);
    let d1 = &b.trials[1];
    assert_eq!(d1.format, SourceFormat::SummaryV1);
    assert_eq!(d1.speed_m_s, None);
    assert_eq!(d1.sinkage_m, Some(0.012));
    assert!((d1.rolling_resistance_n.unwrap() - (1.5 / 0.15 - 3.0)).abs() < 1e-12);
    assert!((d1.efficiency.unwrap() - 3.0 * 0.15 * 0.8 / 1.5).abs() < 1e-12);
    assert_eq!(b.trials[2].torque_nm, None);
    assert_eq!(b.files.len(), 3);
    let bad = table.replace("D2,SC,natural,60,0.4", "D2,XX,natural,60,0.4");
    let e = refuse(
        &m,
        &[("run.csv", log.as_bytes()), ("ding.csv", bad.as_bytes())],
    );
    assert_eq!(
        e,
        "ding.csv:3:2 (column wheel): expected a [[wheel]] id of batch.toml (SC), found \"XX\""
    );
    let bad = table.replace("D2,SC,natural,60,0.4", "D2,SC,natural,60,1.4");
    let e = refuse(
        &m,
        &[("run.csv", log.as_bytes()), ("ding.csv", bad.as_bytes())],
    );
    assert_eq!(
        e,
        "ding.csv:3:5 (column slip): expected 0 <= slip < 1, found 1.4"
    );
}

#[test]
#[ignore = "timing: run with --release -- --ignored --nocapture"]
fn timing_breakdown() {
    let texts: Vec<(String, bool)> = (0..168u64)
        .map(|s| (synthetic_run(s, 16, s % 2 == 0).0, s % 2 == 0))
        .collect();
    let bytes: usize = texts.iter().map(|t| t.0.len()).sum();
    let t0 = std::time::Instant::now();
    let mut runs: Vec<RunSamples> = texts.iter().map(|(t, j)| run_from(t, *j)).collect();
    let t1 = std::time::Instant::now();
    for r in &mut runs {
        steady::extract(r, 0.15, 16).unwrap();
    }
    let t2 = std::time::Instant::now();
    for (t, _) in &texts {
        use sha2::Digest;
        let _ = sha2::Sha256::digest(t.as_bytes());
    }
    let t3 = std::time::Instant::now();
    eprintln!(
        "one core, {:.1} MB: parse {:.1} ms, steady {:.1} ms, sha256 {:.1} ms",
        bytes as f64 / 1e6,
        (t1 - t0).as_secs_f64() * 1e3,
        (t2 - t1).as_secs_f64() * 1e3,
        (t3 - t2).as_secs_f64() * 1e3
    );
}

// ---------------------------------------------------------------- where refusals point

#[test]
fn out_of_range_header_values_name_the_log_line_and_column() {
    // A bad value in a jlu-daq-v1 header is blamed on the log, at the value, not on batch.toml.
    let log = jlu_log("-40", "自然");
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:7:12: header \"垂直载荷(N): -40\": load_N = -40 is out of range: expected load_N > 0"
    );
    let log = jlu_log("60", "自然").replace("# 设定滑转率(%): 20", "# 设定滑转率(%): 160");
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:8:13: header \"设定滑转率(%): 160\": slip_set = 1.6 is out of range: expected 0 <= slip_set < 1"
    );
    let log = jlu_log("60", "自然").replace("# 设定速度(mm/s): 20", "# 设定速度(mm/s): 0");
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:9:15: header \"设定速度(mm/s): 0\": speed_set_mm_s = 0 is out of range: expected speed_set_mm_s > 0"
    );
    let log = jlu_log("60", "自然").replace("# 采样频率(Hz): 100", "# 采样频率(Hz): -100");
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:10:13: header \"采样频率(Hz): -100\": sample_rate_Hz = -100 is out of range: expected sample_rate_Hz > 0"
    );
    // Given in both places (and agreeing), batch.toml's copy is the one named.
    let log = jlu_log("-40", "自然");
    let e = refuse(
        &format!("{JLU_MANIFEST}load_N = -40\n"),
        &[("j.txt", log.as_bytes())],
    );
    assert_eq!(
        e,
        "batch.toml:13:10: [[trial]] #1 (file = \"j.txt\"): load_N = -40 is out of range: expected load_N > 0"
    );
}

#[test]
fn header_wheel_and_trial_id_refusals_name_the_log() {
    let log = jlu_log("60", "自然").replace("# 车轮编号: SC", "# 车轮编号: XX");
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:4:9: header \"车轮编号: XX\": wheel \"XX\" is not a [[wheel]] of batch.toml: expected one of SC"
    );
    let log = jlu_log("60", "自然");
    let m = format!("{JLU_MANIFEST}\n[[trial]]\nfile = \"j2.txt\"\nformat = \"jlu-daq-v1\"\n");
    let e = refuse(&m, &[("j.txt", log.as_bytes()), ("j2.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j2.txt:2:9: header \"试验编号: J1\": duplicate trial id \"J1\": already used by j.txt; expected each trial id once"
    );
    // A disagreement names both places; the simulant is compared with `soil`.
    let log = jlu_log("60", "自然").replace("# 月壤: JLU-2a", "# 月壤: JSC-1A");
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:5:7: soil disagrees: the file header says \"JSC-1A\", batch.toml:2:8 says soil = \"JLU-2a\""
    );
}

#[test]
fn batch_toml_refusals_name_line_and_column() {
    let log = generic_rows(300);
    let files: &[(&str, &[u8])] = &[("run.csv", log.as_bytes())];
    let e = refuse(
        &MANIFEST.replace("speed_set_mm_s = 20.0", "speed_set_mm_s = -20.0"),
        files,
    );
    assert_eq!(
        e,
        "batch.toml:18:18: [[trial]] #1 (file = \"run.csv\"): speed_set_mm_s = -20 is out of range: expected speed_set_mm_s > 0"
    );
    let e = refuse(
        &MANIFEST.replace(
            "speed_set_mm_s = 20.0",
            "speed_set_mm_s = 20.0\nsample_rate_Hz = 0",
        ),
        files,
    );
    assert_eq!(
        e,
        "batch.toml:19:18: [[trial]] #1 (file = \"run.csv\"): sample_rate_Hz = 0 is out of range: expected sample_rate_Hz > 0"
    );
    // TOML's nan is not a load either.
    let e = refuse(&MANIFEST.replace("load_N = 30.0", "load_N = nan"), files);
    assert_eq!(
        e,
        "batch.toml:16:10: [[trial]] #1 (file = \"run.csv\"): load_N = NaN is out of range: expected load_N > 0"
    );
    let e = refuse(
        &MANIFEST.replace("soil = \"JLU-2a\"", "soil = \"JLU-2a\"\ngravity_m_s2 = 0"),
        files,
    );
    assert_eq!(
        e,
        "batch.toml:3:16: gravity_m_s2: gravity_m_s2 = 0 is out of range: expected 0 < gravity_m_s2 < 100"
    );
    let e = refuse(
        &MANIFEST.replace("soil_state = \"natural\"", "soil_state = \"wet\""),
        files,
    );
    assert_eq!(
        e,
        "batch.toml:15:14: [[trial]] #1 (file = \"run.csv\"): unknown soil state `wet`: expected `natural` or `loose`"
    );
    // A missing field: the entry's table header.
    let e = refuse(&MANIFEST.replace("id = \"A\"\n", ""), files);
    assert_eq!(
        e,
        "batch.toml:10:1: [[trial]] #1 (file = \"run.csv\"): missing `id`: expected it in the entry (or in the file header)"
    );
    let e = refuse(&MANIFEST.replace("\"run.csv\"", "\"../run.csv\""), files);
    assert_eq!(
        e,
        "batch.toml:11:8: file = \"../run.csv\": expected a path inside the batch folder (relative, without `..`)"
    );
    let twice = format!("{MANIFEST}\n[[summary]]\nfile = \"run.csv\"\nformat = \"summary-v1\"\n");
    let e = refuse(&twice, files);
    assert_eq!(
        e,
        "batch.toml:21:8: [[summary]] (file = \"run.csv\"): the file is already listed by a [[trial]] entry: expected each file once"
    );
    let wheel2 = MANIFEST.replace(
        "\n[[trial]]",
        "\n[[wheel]]\nid = \"SC\"\nshape = \"drum\"\nradius_m = 0.15\nedge_radius_m = 0.1\nwidth_m = 0.11\n\n[[trial]]",
    );
    let e = refuse(&wheel2, files);
    assert_eq!(
        e,
        "batch.toml:10:1: [[wheel]] #2 (id = \"SC\"): duplicate wheel id: expected each id once"
    );
    let plate = format!(
        "{MANIFEST}\n[[plate_test]]\nfile = \"plate.csv\"\nsoil_state = \"natural\"\nplate_width_m = 5.0\n"
    );
    let e = refuse(&plate, files);
    assert_eq!(
        e,
        "batch.toml:23:17: [[plate_test]] #1 (file = \"plate.csv\"): plate_width_m = 5 is out of range: expected 0 < plate_width_m < 2"
    );
    let shear = format!(
        "{MANIFEST}\n[[shear_test]]\nfile = \"shear.csv\"\nsoil_state = \"natural\"\nnormal_stress_Pa = -2000\n"
    );
    let e = refuse(&shear, files);
    assert_eq!(
        e,
        "batch.toml:23:20: [[shear_test]] #1 (file = \"shear.csv\"): normal_stress_Pa = -2000 is out of range: expected normal_stress_Pa > 0"
    );
    let bad_state = format!(
        "{MANIFEST}\n[soil_parameters.wet]\nkc = 1400.0\nkphi = 820000.0\nn = 1.0\nc = 170.0\nphi_deg = 35.0\nK = 0.018\n"
    );
    let e = refuse(&bad_state, files);
    assert_eq!(
        e,
        "batch.toml:20:1: [soil_parameters.wet]: unknown soil state `wet`: expected `natural` or `loose`"
    );
    // A density in g/cm^3 (1.6) is named with its line and column, in kg/m^3's terms.
    let grams = format!("{MANIFEST}\n[soil_state.natural]\ndensity_kg_m3 = 1.6\n");
    let e = refuse(&grams, files);
    assert_eq!(
        e,
        "batch.toml:21:17: [soil_state.natural] density_kg_m3 = 1.6: expected a bulk density in kg/m^3 above 100 and at most 5000 (1.6 g/cm^3 is 1600 kg/m^3)"
    );
    let e = refuse(
        &format!("{MANIFEST}\n[soil_state.wet]\ndensity_kg_m3 = 1600.0\n"),
        files,
    );
    assert_eq!(
        e,
        "batch.toml:20:1: [soil_state.wet]: unknown soil state `wet`: expected `natural` or `loose`"
    );
    let e = refuse(
        &format!("{MANIFEST}\n[soil_state.natural]\ndensity = 1600.0\n"),
        files,
    );
    assert!(
        e.starts_with("batch.toml:21:1") && e.contains("unknown field `density`"),
        "{e}"
    );
    // deny_unknown_fields still holds inside a spanned [[trial]].
    let e = refuse(
        &MANIFEST.replace("slip_set = 0.2", "slip_set = 0.2\nslip = 0.2"),
        files,
    );
    assert!(
        e.starts_with("batch.toml:18:1: unknown field `slip`"),
        "{e}"
    );
}

#[test]
fn summary_entry_refusals_name_the_file_and_the_format_value() {
    let m = format!("{MANIFEST}\n[[summary]]\nfile = \"ding.csv\"\nformat = \"summary-v2\"\n");
    let e = refuse(&m, &[("run.csv", generic_rows(300).as_bytes())]);
    assert_eq!(
        e,
        "batch.toml:22:10: [[summary]] #1 (file = \"ding.csv\"): unknown format \"summary-v2\": expected summary-v1"
    );
}

#[test]
fn summary_table_refusals_name_the_real_column() {
    let m = format!("{MANIFEST}\n[[summary]]\nfile = \"ding.csv\"\nformat = \"summary-v1\"\n");
    let log = generic_rows(300);
    let refuse_table = |table: &str| {
        refuse(
            &m,
            &[("run.csv", log.as_bytes()), ("ding.csv", table.as_bytes())],
        )
    };
    // Columns in another order than FORMATS.md lists them.
    let head = "slip,load_N,trial_id,wheel,soil_state,speed_mm_s,sinkage_m,torque_Nm,drawbar_N\n";
    let good = "0.2,60,D1,SC,loose,20,0.012,1.5,3.0\n";
    let d = batch_with(
        &m,
        &[
            ("run.csv", log.as_bytes()),
            ("ding.csv", format!("{head}{good}").as_bytes()),
        ],
    );
    assert_eq!(read_batch(d.path()).unwrap().trials[1].slip, Some(0.2));
    let cases = [
        (
            "1.5,60,D2,SC,loose,20,0.012,1.5,3.0",
            "ding.csv:3:1 (column slip): expected 0 <= slip < 1, found 1.5",
        ),
        (
            "0.2,-60,D2,SC,loose,20,0.012,1.5,3.0",
            "ding.csv:3:2 (column load_N): expected load_N > 0, found -60",
        ),
        (
            "0.2,,D2,SC,loose,20,0.012,1.5,3.0",
            "ding.csv:3:2 (column load_N): expected a load, found an empty cell",
        ),
        (
            "0.2,60,D2,XX,loose,20,0.012,1.5,3.0",
            "ding.csv:3:4 (column wheel): expected a [[wheel]] id of batch.toml (SC), found \"XX\"",
        ),
        (
            "0.2,60,D2,SC,wet,20,0.012,1.5,3.0",
            "ding.csv:3:5 (column soil_state): expected natural or loose, found \"wet\"",
        ),
        (
            "0.2,60,D2,SC,loose,-20,0.012,1.5,3.0",
            "ding.csv:3:6 (column speed_mm_s): expected speed_mm_s > 0, found -20",
        ),
        (
            "0.2,60,D2,SC,loose,20,-0.012,1.5,3.0",
            "ding.csv:3:7 (column sinkage_m): expected 0 <= sinkage_m < 0.3 (the diameter of wheel \"SC\"), found -0.012",
        ),
        (
            // Millimetres where metres belong.
            "0.2,60,D2,SC,loose,20,12,1.5,3.0",
            "ding.csv:3:7 (column sinkage_m): expected 0 <= sinkage_m < 0.3 (the diameter of wheel \"SC\"), found 12",
        ),
        (
            "0.2,60,D2,SC,loose,20,inf,1.5,3.0",
            "ding.csv:3:7 (column sinkage_m): expected a number or an empty cell, found \"inf\"",
        ),
        (
            "0.2,60,D1,SC,loose,20,0.012,1.5,3.0",
            "ding.csv:3:3: column trial_id: duplicate trial id \"D1\": already used by ding.csv:2; expected each trial id once",
        ),
        (
            "0.2,60,A,SC,loose,20,0.012,1.5,3.0",
            "ding.csv:3:3: column trial_id: duplicate trial id \"A\": already used by run.csv; expected each trial id once",
        ),
    ];
    for (row, want) in cases {
        assert_eq!(refuse_table(&format!("{head}{good}{row}\n")), want, "{row}");
    }
}

#[test]
fn batch_names_follow_the_catalog_rule_with_their_position() {
    let log = generic_rows(300);
    let files: &[(&str, &[u8])] = &[("run.csv", log.as_bytes())];
    let e = refuse(
        &MANIFEST.replace("batch = \"t\"", r#"batch = "loose\tv2""#),
        files,
    );
    assert_eq!(
        e,
        "batch.toml:1:9: batch = \"loose\\tv2\" is not a valid batch name: it holds a control character; expected a name without control characters, at most 249 bytes once percent-encoded"
    );
    // A byte-order mark before batch.toml's first line is not a column of it.
    let with_bom = format!(
        "\u{feff}{}",
        MANIFEST.replace("batch = \"t\"", r#"batch = "loose\tv2""#)
    );
    let e = refuse(&with_bom, files);
    assert!(e.starts_with("batch.toml:1:9: batch = "), "{e}");
    let long = format!("batch = \"{}\"", "é".repeat(42));
    let e = refuse(&MANIFEST.replace("batch = \"t\"", &long), files);
    assert!(
        e.starts_with("batch.toml:1:9: batch = \"éééé")
            && e.contains("is not a valid batch name: it is too long for a folder name"),
        "{e}"
    );
    let e = refuse(&MANIFEST.replace("batch = \"t\"", "batch = \" \""), files);
    assert_eq!(e, "batch.toml:1:9: batch: expected a non-empty batch name");
    // The same rule as the catalog's partitions: `/`, `=` and spaces are percent-encoded, so
    // such names are fine.
    let d = batch_with(
        &MANIFEST.replace("batch = \"t\"", "batch = \"a/b=c d\""),
        files,
    );
    let b = read_batch(d.path()).unwrap();
    assert_eq!(
        crate::batch::partition_dir_name(&b.name).unwrap(),
        "batch=a%2Fb%3Dc%20d"
    );
}

// ---------------------------------------------------------------- plausibility

/// `generic_rows(300)` with column `col` (0-based) of every data row passed through `f`.
fn generic_with_column(col: usize, f: impl Fn(f64) -> f64) -> String {
    let rows = generic_rows(300);
    let mut out = String::new();
    for (i, line) in rows.lines().enumerate() {
        if i == 0 {
            out.push_str(line);
        } else {
            let cells: Vec<String> = line
                .split(',')
                .enumerate()
                .map(|(k, c)| {
                    if k == col {
                        format!("{}", f(c.parse::<f64>().unwrap()))
                    } else {
                        c.to_string()
                    }
                })
                .collect();
            out.push_str(&cells.join(","));
        }
        out.push('\n');
    }
    out
}

#[test]
fn channels_in_the_wrong_unit_are_refused_with_the_likely_unit() {
    let cases: [(usize, f64, &str); 4] = [
        (
            2,
            1e3,
            "run.csv:2:3 (column sinkage_m): sinkage 10 m exceeds the wheel diameter 0.3 m; was it logged in mm?",
        ),
        (
            4,
            1e3,
            "run.csv:2:5 (column torque_Nm): torque 1000 N·m exceeds 3 × load × radius = 13.5 N·m; was it logged in N·mm?",
        ),
        (
            5,
            1e3,
            "run.csv:2:6 (column drawbar_N): drawbar pull 500 N exceeds 3 × load = 90 N; was it logged in mN?",
        ),
        (
            0,
            1e3,
            "run.csv:301:1 (column time_s): carriage travel 0.0498 m in 2990 s is 0.0000167 m/s, 0.000833 times the commanded 0.02 m/s (expected within a factor of 10); was time_s logged in ms?",
        ),
    ];
    for (col, factor, want) in cases {
        let log = generic_with_column(col, |v| v * factor);
        let e = refuse(MANIFEST, &[("run.csv", log.as_bytes())]);
        assert_eq!(e, want);
    }
    // Travel in mm under carriage_x_m: the speed 1000 times too high.
    let log = generic_with_column(1, |v| v * 1e3);
    let e = refuse(MANIFEST, &[("run.csv", log.as_bytes())]);
    assert!(
        e.starts_with("run.csv:301:2 (column carriage_x_m): carriage travel 49.8 m in 2.99 s")
            && e.ends_with("; was carriage_x_m logged in mm?"),
        "{e}"
    );
    // Heave: sinkage far below zero.
    let log = generic_with_column(2, |v| v - 0.05);
    let e = refuse(MANIFEST, &[("run.csv", log.as_bytes())]);
    assert_eq!(
        e,
        "run.csv:2:3 (column sinkage_m): sinkage -0.04 m is more heave than -0.03 m (0.2 of the wheel radius)"
    );
}

#[test]
fn a_jlu_log_scaled_by_1000_is_refused_in_its_own_units() {
    // Every value channel ×1000 (a DAQ export with the wrong gain): 12 mm of sinkage becomes
    // 12000 "mm", 12 m.
    let mut log = String::new();
    for line in jlu_log("30", "自然").split("\r\n") {
        if line.starts_with(|c: char| c.is_ascii_digit()) {
            let cells: Vec<String> = line
                .split(',')
                .enumerate()
                .map(|(k, c)| {
                    if k >= 2 {
                        format!("{}", c.parse::<f64>().unwrap() * 1e3)
                    } else {
                        c.to_string()
                    }
                })
                .collect();
            log.push_str(&cells.join(","));
        } else {
            log.push_str(line);
        }
        log.push_str("\r\n");
    }
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.trim_end().as_bytes())]);
    assert_eq!(
        e,
        "j.txt:12:3 (column 垂直位移(mm)): sinkage 12 m exceeds the wheel diameter 0.3 m; was it logged in µm?"
    );
}

#[test]
fn spikes_alone_do_not_make_a_run_implausible() {
    // Five samples of 300 (under a tenth) far outside every limit: spikes, not a unit mistake.
    let mut log = generic_rows(300);
    for line_no in [40, 90, 150, 200, 260] {
        let rows: Vec<&str> = log.lines().collect();
        let cells: Vec<&str> = rows[line_no - 1].split(',').collect();
        let spiked = format!("{},{},5.0,{},900.0,800.0", cells[0], cells[1], cells[3]);
        log = log_with_line_in(&log, line_no, &spiked);
    }
    let d = batch_with(MANIFEST, &[("run.csv", log.as_bytes())]);
    let b = read_batch(d.path()).unwrap();
    assert!(
        b.trials[0].spikes_removed >= 5,
        "{}",
        b.trials[0].spikes_removed
    );
}

fn log_with_line_in(text: &str, line_no: usize, replacement: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == line_no { replacement } else { l })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[test]
fn summary_forces_are_held_to_the_same_limits() {
    let manifest = format!(
        "{}\n[[summary]]\nfile = \"s.csv\"\nformat = \"summary-v1\"\n",
        MANIFEST.split("[[trial]]").next().unwrap()
    );
    let head = "trial_id,wheel,soil_state,load_N,slip,speed_mm_s,sinkage_m,torque_Nm,drawbar_N\n";
    let e = refuse(
        &manifest,
        &[(
            "s.csv",
            format!("{head}S1,SC,loose,60,0.2,20,0.012,1500,3.0\n").as_bytes(),
        )],
    );
    assert_eq!(
        e,
        "s.csv:2:8 (column torque_Nm): expected |torque_Nm| <= 3 × load_N × radius = 27 N·m, found 1500; was it logged in N·mm?"
    );
    let e = refuse(
        &manifest,
        &[(
            "s.csv",
            format!("{head}S1,SC,loose,60,0.2,20,0.012,1.5,-3000\n").as_bytes(),
        )],
    );
    assert_eq!(
        e,
        "s.csv:2:9 (column drawbar_N): expected |drawbar_N| <= 3 × load_N = 180 N, found -3000; was it logged in mN?"
    );
}

// ---------------------------------------------------------------- unchecked values, messages

#[test]
fn dates_must_be_calendar_dates_in_headers_and_in_batch_toml() {
    let good = jlu_log("30", "自然");
    let bad = good.replace("# 日期: 2011-05-14", "# 日期: 2011-13-45");
    let e = refuse(JLU_MANIFEST, &[("j.txt", bad.as_bytes())]);
    assert_eq!(
        e,
        "j.txt:3:7: header \"日期: 2011-13-45\": date \"2011-13-45\" is not a calendar date: expected YYYY-MM-DD (e.g. 2011-05-14)"
    );
    let log = generic_rows(300);
    let files: &[(&str, &[u8])] = &[("run.csv", log.as_bytes())];
    for (date, ok) in [
        ("2011-02-29", false),
        ("2012-02-29", true),
        ("2000-02-29", true),
        ("1900-02-29", false),
        ("2011-04-31", false),
        ("2011-5-14", false),
        ("14/05/2011", false),
        ("2011-05-14", true),
    ] {
        let m = format!("{MANIFEST}date = \"{date}\"\n");
        let d = batch_with(&m, files);
        match read_batch(d.path()) {
            Ok(b) => {
                assert!(ok, "{date} accepted");
                assert_eq!(b.trials[0].date.as_deref(), Some(date));
            }
            Err(e) => {
                assert!(!ok, "{date} refused: {e}");
                assert_eq!(
                    e.to_string(),
                    format!(
                        "batch.toml:19:8: [[trial]] #1 (file = \"run.csv\"): date \"{date}\" is not a calendar date: expected YYYY-MM-DD (e.g. 2011-05-14)"
                    )
                );
            }
        }
    }
}

#[test]
fn a_utf16_file_is_named_as_such() {
    let text = jlu_log("30", "自然");
    let le: Vec<u8> = text.encode_utf16().flat_map(u16::to_le_bytes).collect();
    let mut with_bom = vec![0xFF, 0xFE];
    with_bom.extend(
        text.trim_start_matches('\u{feff}')
            .encode_utf16()
            .flat_map(u16::to_le_bytes),
    );
    for bytes in [le, with_bom] {
        let e = refuse(JLU_MANIFEST, &[("j.txt", &bytes)]);
        assert_eq!(
            e,
            "j.txt: not UTF-8 (looks like UTF-16LE): expected UTF-8 text; save the file as UTF-8"
        );
    }
    let log: Vec<u8> = generic_rows(50)
        .encode_utf16()
        .flat_map(u16::to_be_bytes)
        .collect();
    let e = refuse(MANIFEST, &[("run.csv", &log)]);
    assert!(
        e.starts_with("run.csv: not UTF-8 (looks like UTF-16BE)"),
        "{e}"
    );
}

#[test]
fn a_missing_batch_folder_is_not_a_missing_batch_toml() {
    let d = tempfile::tempdir().unwrap();
    let missing = d.path().join("no-such-batch");
    let e = read_batch(&missing).unwrap_err().to_string();
    assert_eq!(
        e,
        format!("batch folder {}: it does not exist", missing.display())
    );
    let file = d.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let e = read_batch(&file).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "batch folder {}: it is a file, not a folder",
            file.display()
        )
    );
    // A folder without batch.toml is still that.
    let e = read_batch(d.path()).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "batch folder {}: it has no batch.toml (a batch folder holds a batch.toml that lists its logs and tests)",
            d.path().display()
        )
    );
}

/// A run whose measured slip is below 0 (wheel angle behind the carriage: s = 1 − v/(rω) =
/// −0.01 at slip_set 0) is stored as measured, with a warning naming the trial; slips 0.005
/// and 0.2 give none.
#[test]
fn a_negative_measured_slip_is_stored_with_a_warning_naming_the_trial() {
    let rows = |one_minus_s: f64| {
        let mut s = String::from(GOOD_LOG);
        for i in 0..300 {
            let t = i as f64 * 0.01;
            let m = (t - 0.5).max(0.0);
            let _ = writeln!(
                s,
                "{t:.3},{:.6},{:.6},{:.5},{:.4},{:.3}",
                0.02 * m,
                0.01 + 0.001 * (i % 3) as f64,
                0.02 * m / 0.15 / one_minus_s,
                1.0 + 0.01 * (i % 5) as f64,
                0.5 - 0.02 * (i % 4) as f64
            );
        }
        s
    };
    let manifest = MANIFEST.replace("slip_set = 0.2", "slip_set = 0.0");
    let pushed = rows(1.01);
    let d = batch_with(&manifest, &[("run.csv", pushed.as_bytes())]);
    let b = read_batch(d.path()).unwrap();
    let slip = b.trials[0].slip.unwrap();
    assert!((slip + 0.01).abs() < 1e-3, "stored as measured: {slip}");
    let w: Vec<String> = b.warnings().iter().map(ToString::to_string).collect();
    assert_eq!(
        w,
        [
            "run.csv: trial \"A\": measured slip -0.0100 < 0: the wheel was pushed; fit, discover and report leave it out"
        ]
    );
    for one_minus_s in [0.995, 0.8] {
        let log = rows(one_minus_s);
        let d = batch_with(&manifest, &[("run.csv", log.as_bytes())]);
        let b = read_batch(d.path()).unwrap();
        assert!(b.trials[0].slip.unwrap() > 0.0);
        // (0.2 against the commanded 0 is a far-slip warning, not a pushed wheel.)
        let pushed =
            (b.warnings().iter()).any(|w| matches!(w, crate::IngestWarning::NegativeSlip { .. }));
        assert!(!pushed, "{:?}", b.warnings());
    }
}

#[test]
fn a_load_above_the_rated_100_n_is_accepted_with_a_warning_naming_the_trial() {
    let log = generic_rows(300);
    let files: &[(&str, &[u8])] = &[("run.csv", log.as_bytes())];
    let d = batch_with(&MANIFEST.replace("load_N = 30.0", "load_N = 120.0"), files);
    let b = read_batch(d.path()).unwrap();
    let w: Vec<String> = b.warnings().iter().map(ToString::to_string).collect();
    assert_eq!(
        w,
        [
            "run.csv: trial \"A\": load_N = 120 is above the rig's rated 100 N (accepted; check the load if this batch is from the light-load rig)"
        ]
    );
    let d = batch_with(&MANIFEST.replace("load_N = 30.0", "load_N = 100.0"), files);
    assert!(read_batch(d.path()).unwrap().warnings().is_empty());
}

/// The example natural batch copied, with `edit` applied to the text of `file` (and batch.toml
/// extended by `extra`); the refusal's text.
fn soil_test_refusal(file: &str, edit: impl Fn(&str) -> String, extra: &str) -> String {
    let d = copy_natural();
    let toml = d.path().join("batch.toml");
    let m = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, format!("{m}{extra}")).unwrap();
    let p = d.path().join(file);
    let text = std::fs::read_to_string(&p).unwrap_or_default();
    std::fs::write(&p, edit(&text)).unwrap();
    match read_batch(d.path()) {
        Ok(_) => panic!("expected a refusal of {file}"),
        Err(e) => e.to_string(),
    }
}

/// The example natural batch, copied into a fresh folder.
fn copy_natural() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    let src = datasets().join("2011-05-natural");
    for e in walk(&src) {
        let dst = d.path().join(e.strip_prefix(&src).unwrap());
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::copy(&e, &dst).unwrap();
    }
    d
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Scale the second column of a two-column CSV (after its header) by `f`.
fn scale_second(text: &str, f: f64) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return format!("{l}\n");
            }
            let (a, b) = l.split_once(',').unwrap();
            format!("{a},{:.6}\n", b.parse::<f64>().unwrap() * f)
        })
        .collect()
}

/// Scale the first column likewise.
fn scale_first(text: &str, f: f64) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return format!("{l}\n");
            }
            let (a, b) = l.split_once(',').unwrap();
            format!("{:.6},{b}\n", a.parse::<f64>().unwrap() * f)
        })
        .collect()
}

#[test]
fn soil_tests_in_the_wrong_unit_are_refused_with_the_probable_unit() {
    // Shear stress in kPa: the peak over the normal stress is a thousandth of a friction angle.
    let e = soil_test_refusal("shear/natural-s2000.csv", |t| scale_second(t, 1e-3), "");
    assert!(
        e.starts_with("shear/natural-s2000.csv:") && e.contains("(column shear_stress_Pa)"),
        "{e}"
    );
    assert!(
        e.contains("at normal stress 2000 Pa") && e.contains("was shear_stress_Pa logged in kPa?"),
        "{e}"
    );
    // The normal stress in batch.toml in kPa instead: the stress is a thousand times it.
    let e = soil_test_refusal(
        "batch.toml",
        |t| t.replacen("normal_stress_Pa = 2000", "normal_stress_Pa = 2", 1),
        "",
    );
    assert!(
        e.contains("was normal_stress_Pa given in kPa in batch.toml?"),
        "{e}"
    );
    // Plate pressure in kPa.
    let e = soil_test_refusal("plate/natural-b30.csv", |t| scale_second(t, 1e-3), "");
    assert!(
        e.starts_with("plate/natural-b30.csv:") && e.contains("(column pressure_Pa)"),
        "{e}"
    );
    assert!(e.contains("was pressure_Pa logged in kPa?"), "{e}");
    // Plate sinkage in mm: at the deepest sample (the file's last line, column 1).
    let e = soil_test_refusal("plate/natural-b30.csv", |t| scale_first(t, 1e3), "");
    let last = std::fs::read_to_string(datasets().join("2011-05-natural/plate/natural-b30.csv"))
        .unwrap()
        .lines()
        .count();
    assert!(
        e.starts_with(&format!(
            "plate/natural-b30.csv:{last}:1 (column sinkage_m)"
        )),
        "{e}"
    );
    assert!(e.contains("was it logged in mm?"), "{e}");
    // Shear displacement in mm.
    let e = soil_test_refusal("shear/natural-s4000.csv", |t| scale_first(t, 1e3), "");
    assert!(
        e.contains("(column shear_disp_m)") && e.contains("was it logged in mm?"),
        "{e}"
    );
}

#[test]
fn a_plate_test_a_thousand_times_off_its_siblings_is_refused_and_a_soil_is_not() {
    use crate::plausible::{PlateLevel, check_plate_siblings};
    // Dense soil: 500 kPa at 20 mm, so the same test in kPa (500 "Pa") passes the absolute
    // range and only its siblings show it.
    let z: Vec<f64> = (1..=20).map(|i| 0.001 * f64::from(i)).collect();
    let test = |file: &str, k: f64| PlateLevel {
        file: file.into(),
        soil_state: soilbin_model::SoilState::Natural,
        sinkage_m: z.clone(),
        pressure_pa: z.iter().map(|z| k * z).collect(),
        lines: (2..=21).collect(),
        column: 2,
    };
    let stiff = 2.5e7;
    let e = check_plate_siblings(&[
        test("a.csv", stiff),
        test("b.csv", 1.2 * stiff),
        test("c.csv", stiff / 1e3),
    ])
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("c.csv:11:2 (column pressure_Pa)"), "{e}");
    assert!(e.contains("was pressure_Pa logged in kPa?"), "{e}");
    // Fifty times softer is a soil (a loose preparation), not a unit: accepted.
    assert!(
        check_plate_siblings(&[
            test("a.csv", stiff),
            test("b.csv", stiff),
            test("c.csv", stiff / 50.0)
        ])
        .is_ok()
    );
    // Two tests in kPa and one in Pa: the one in Pa stands out, and the message asks whether
    // the others are in kPa rather than blaming its unit.
    let e = check_plate_siblings(&[
        test("a.csv", stiff),
        test("b.csv", stiff / 1e3),
        test("c.csv", stiff / 1e3),
    ])
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("a.csv:") && e.contains("are the other tests' pressures in kPa?"),
        "{e}"
    );
    // Siblings that disagree among themselves judge nobody.
    assert!(
        check_plate_siblings(&[
            test("a.csv", stiff),
            test("b.csv", stiff / 100.0),
            test("c.csv", stiff / 1e5)
        ])
        .is_ok()
    );
}

#[test]
fn a_third_plate_test_in_the_same_unit_is_accepted() {
    // The sibling rule lets a real replicate through: the same width again, 20 % stiffer.
    let d = copy_natural();
    let src = datasets().join("2011-05-natural");
    let m = std::fs::read_to_string(d.path().join("batch.toml")).unwrap();
    std::fs::write(
        d.path().join("batch.toml"),
        format!("{m}\n[[plate_test]]\nfile = \"plate/natural-b50-r2.csv\"\nsoil_state = \"natural\"\nplate_width_m = 0.05\n"),
    )
    .unwrap();
    let b50 = std::fs::read_to_string(src.join("plate/natural-b50.csv")).unwrap();
    std::fs::write(
        d.path().join("plate/natural-b50-r2.csv"),
        scale_second(&b50, 1.2),
    )
    .unwrap();
    let b = read_batch(d.path()).unwrap();
    assert_eq!(b.plate_tests.len(), 3);
}

// ---------------------------------------------------------------- steady values (run_check)

/// The good generic log at a true slip `s` (slip_set 0.2 in `MANIFEST`), the angle written
/// by `angle` (radians → what the column holds), torque × `torque_sign`, drawbar pull `dp`.
fn generic_run(s: f64, angle: impl Fn(f64) -> f64, torque_sign: f64, dp: f64) -> String {
    let mut out = String::from(GOOD_LOG);
    for i in 0..300 {
        let t = i as f64 * 0.01;
        let m = (t - 0.5).max(0.0);
        let _ = writeln!(
            out,
            "{t:.3},{:.6},{:.6},{:.5},{:.4},{:.3}",
            0.02 * m,
            0.01 + 0.001 * (i % 3) as f64,
            angle(0.02 * m / 0.15 / (1.0 - s)),
            torque_sign * (1.0 + 0.01 * (i % 5) as f64),
            dp - 0.02 * (i % 4) as f64
        );
    }
    out
}

#[test]
fn steady_values_that_contradict_the_command_or_the_torque_are_refused() {
    let same = |m: &str| m.to_string();
    let rows = [
        refusal(
            "degrees under wheel_angle_rad",
            same,
            Some(generic_run(0.2, f64::to_degrees, 1.0, 0.5)),
            "run.csv:1:4",
            "(column wheel_angle_rad): measured slip 0.986 against the commanded 0.200 (expected within 0.15); with the wheel angle in degrees it would be 0.200: was wheel_angle_rad logged in degrees?",
        ),
        refusal(
            "carriage travel going backwards",
            same,
            Some(generic_with_column(1, |v| -v)),
            "run.csv:1:2",
            "(column carriage_x_m): measured slip 1.800 (commanded 0.200) is outside the physical range -1 <= slip <= 1: the carriage moved backwards while the wheel turned forward; was carriage travel logged with the opposite sign?",
        ),
        refusal(
            "a torque of the opposite sign",
            same,
            Some(generic_run(0.2, |a| a, -1.0, 0.5)),
            "run.csv:1:5",
            "(column torque_Nm): torque of a driven wheel below 0 over the steady window",
        ),
        // T/r ≈ 6.8 N at 30 N (0.23·W), DP −6.5 N: DP ≈ −T/r.
        refusal(
            "a drawbar pull of the opposite sign",
            same,
            Some(generic_run(0.2, |a| a, 1.0, -6.5)),
            "run.csv:1:6",
            "(column drawbar_N): drawbar pull -6.530 N against the run's torque 1.02",
        ),
    ];
    for r in &rows {
        check(r);
    }
    // The messages end with the hint.
    let e = refuse(
        MANIFEST,
        &[("run.csv", generic_run(0.2, |a| a, -1.0, 0.5).as_bytes())],
    );
    assert!(e.ends_with("torque logged with the opposite sign?"), "{e}");
    let e = refuse(
        MANIFEST,
        &[("run.csv", generic_run(0.2, |a| a, 1.0, -6.5).as_bytes())],
    );
    assert!(
        e.ends_with("drawbar pull logged with the opposite sign?"),
        "{e}"
    );
}

#[test]
fn a_jlu_log_in_radians_is_refused_naming_its_angle_column() {
    // jlu_log writes degrees; the same numbers in radians.
    let mut log = String::new();
    for line in jlu_log("30", "自然").split("\r\n") {
        if line.starts_with(|c: char| c.is_ascii_digit()) {
            let cells: Vec<String> = line
                .split(',')
                .enumerate()
                .map(|(k, c)| {
                    if k == 3 {
                        format!("{:.5}", c.parse::<f64>().unwrap().to_radians())
                    } else {
                        c.to_string()
                    }
                })
                .collect();
            log.push_str(&cells.join(","));
        } else {
            log.push_str(line);
        }
        log.push_str("\r\n");
    }
    let e = refuse(JLU_MANIFEST, &[("j.txt", log.trim_end().as_bytes())]);
    assert!(
        e.starts_with("j.txt:11:4 (column 轮转角(°)): measured slip -44.8")
            && e.ends_with(
                "with the wheel angle in radians it would be 0.200: was 轮转角(°) logged in radians?"
            ),
        "{e}"
    );
}

#[test]
fn a_slip_far_from_the_commanded_one_that_no_unit_explains_is_a_warning() {
    // Commanded 0.2, measured 0.5: rigs miss their set slip.
    let log = generic_run(0.5, |a| a, 1.0, 0.5);
    let d = batch_with(MANIFEST, &[("run.csv", log.as_bytes())]);
    let b = read_batch(d.path()).unwrap();
    assert!((b.trials[0].slip.unwrap() - 0.5).abs() < 1e-3);
    let w: Vec<String> = b.warnings().iter().map(ToString::to_string).collect();
    assert_eq!(
        w,
        [
            "run.csv: trial \"A\": measured slip 0.500 is 0.300 from the commanded 0.200 (more than 0.15; no wheel-angle unit explains it): stored as measured; check the rig's slip control"
        ]
    );
    // 0.3 measured against 0.2 commanded: within the tolerance, no warning.
    let log = generic_run(0.3, |a| a, 1.0, 0.5);
    let d = batch_with(MANIFEST, &[("run.csv", log.as_bytes())]);
    assert!(read_batch(d.path()).unwrap().warnings().is_empty());
}
