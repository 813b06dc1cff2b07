#![allow(clippy::unwrap_used)]

use crate::*;

/// Every table fills each of its slots from exactly one column.
#[test]
fn every_table_fills_each_slot_once() {
    for fmt in every_table() {
        for s in 0..fmt.slots {
            let n = fmt.columns.iter().filter(|c| c.slot == s).count();
            assert_eq!(n, 1, "{:?} slot {s}", fmt.format);
        }
        assert_eq!(fmt.columns.len(), fmt.slots, "{:?}", fmt.format);
    }
}

/// The units in the table are the ones the column names carry: `时间(ms)` is in ms, `time_s` in
/// s; and a factor to SI matches its unit.
#[test]
fn column_names_carry_their_units() {
    for c in JLU_DAQ_V1.columns {
        assert!(c.name.ends_with(&format!("({})", c.unit)), "{}", c.name);
    }
    for c in GENERIC_V1
        .columns
        .iter()
        .chain(PLATE_V1.columns)
        .chain(SHEAR_V1.columns)
    {
        assert!(c.name.ends_with(&format!("_{}", c.unit)), "{}", c.name);
        assert_eq!(c.scale, Scale::One, "{} is SI", c.name);
    }
    for c in JLU_DAQ_V1.columns {
        let expected = match c.unit {
            "ms" | "mm" => Scale::Milli,
            "°" => Scale::Degree,
            _ => Scale::One,
        };
        assert_eq!(c.scale, expected, "{}", c.name);
    }
    assert_eq!(
        CANONICAL_LOG_COLUMNS,
        [
            "time_s",
            "carriage_x_m",
            "sinkage_m",
            "wheel_angle_rad",
            "torque_Nm",
            "drawbar_N"
        ]
    );
}

#[test]
fn format_names_come_from_the_tables() {
    let names: Vec<&str> = SourceFormat::run_logs().map(SourceFormat::as_str).collect();
    assert_eq!(names, ["jlu-daq-v1", "generic-v1"]);
    assert_eq!(log_format("jlu-daq-v1"), Some(&JLU_DAQ_V1));
    assert_eq!(log_format("generic-v1"), Some(&GENERIC_V1));
    assert_eq!(log_format("summary-v1"), None);
    assert_eq!(log_format("generic-v2"), None);
    for f in SourceFormat::ALL {
        assert_eq!(SourceFormat::from_name(f.as_str()), Some(f));
        assert_eq!(f.table().format, Some(f));
    }
    assert_eq!(SourceFormat::from_name("jlu-daq-v2"), None);
    assert_eq!(
        names_in_words(SourceFormat::ALL),
        "jlu-daq-v1, generic-v1 or summary-v1"
    );
    assert_eq!(
        names_in_words(SourceFormat::of_kind(FileKind::Summary)),
        "summary-v1"
    );
}

/// The registry holds every table once (tables are compared by value: a `const` has no one
/// address), and a table's kind is what its columns are: a run log
/// fills the canonical log slots with time increasing, the others do not.
#[test]
fn the_registry_holds_every_table_once_with_its_kind() {
    let tables: Vec<&LogFormat> = every_table().collect();
    let expected = [
        (&JLU_DAQ_V1, FileKind::RunLog),
        (&GENERIC_V1, FileKind::RunLog),
        (&SUMMARY_V1, FileKind::Summary),
        (&PLATE_V1, FileKind::PlateTest),
        (&SHEAR_V1, FileKind::ShearTest),
    ];
    assert_eq!(tables.len(), expected.len());
    for (table, kind) in expected {
        assert_eq!(
            tables.iter().filter(|t| **t == table).count(),
            1,
            "{:?}",
            table.format
        );
        assert_eq!(table.kind, kind, "{:?}", table.format);
        let log_slots = table.slots == slot::LOG_COUNT && table.increasing == Some(slot::TIME);
        assert_eq!(kind == FileKind::RunLog, log_slots, "{:?}", table.format);
        // A format batch.toml names is a registry format, and the other way round.
        assert_eq!(
            table.format.is_some(),
            SourceFormat::ALL.iter().any(|f| f.table() == table),
            "{kind:?}"
        );
    }
    for f in SourceFormat::ALL {
        assert_eq!(f.is_run_log(), f.kind() == FileKind::RunLog, "{f}");
    }
}

#[test]
fn dates_are_real_calendar_dates() {
    for ok in [
        "2011-05-14",
        "2011-02-28",
        "2012-02-29",
        "2000-02-29",
        "2011-12-31",
        "0001-01-01",
    ] {
        assert!(is_calendar_date(ok), "{ok}");
    }
    for bad in [
        "2011-02-31",
        "2011-02-29",
        "1900-02-29",
        "2011-04-31",
        "2011-13-01",
        "2011-00-10",
        "2011-01-00",
        "2011-1-01",
        "2011/01/01",
        "14.05.2011",
        "+011-01-01",
        "2011-05-14 ",
        "２０１１-05-14",
        "",
    ] {
        assert!(!is_calendar_date(bad), "{bad:?}");
    }
}

#[test]
fn a_header_with_soil_states_names_every_state() {
    for fmt in every_table() {
        if fmt
            .header_keys
            .iter()
            .any(|k| k.kind == MetaKind::SoilState)
        {
            for s in SoilState::ALL {
                assert!(fmt.soil_state_word(s).is_some(), "{s}");
            }
        }
    }
}

#[test]
fn scales_write_what_they_read() {
    for scale in [Scale::One, Scale::Milli, Scale::Degree, Scale::Percent] {
        for v in [0.0, 1.0, -3.25, 0.15, 1234.5678] {
            let back = scale.read(scale.write(v));
            assert!(
                (back - v).abs() <= 1e-15 * v.abs().max(1.0),
                "{scale:?} {v}"
            );
        }
    }
    assert_eq!(Scale::Degree.write(std::f64::consts::PI), 180.0);
    assert_eq!(Scale::Milli.read(4.812), 4.812e-3);
}

#[test]
fn header_numbers_are_written_without_binary_noise() {
    assert_eq!(number_text(0.03 * 1000.0), "30");
    assert_eq!(number_text(Scale::Percent.write(0.05)), "5");
    assert_eq!(number_text(Scale::Percent.write(0.125)), "12.5");
    assert_eq!(number_text(Scale::Percent.write(0.07)), "7");
    assert_eq!(number_text(100.0), "100");
}

fn header_value(f: MetaField) -> FieldValue<'static> {
    match f {
        MetaField::TrialId => FieldValue::Text("N-LC-060-20-15-r1"),
        MetaField::Date => FieldValue::Text("2011-05-14"),
        MetaField::Wheel => FieldValue::Text("LC"),
        MetaField::Simulant => FieldValue::Text("JLU-2a"),
        MetaField::SoilState => FieldValue::SoilState(SoilState::Loose),
        MetaField::LoadN => FieldValue::Number(60.0),
        MetaField::SlipSet => FieldValue::Number(0.2),
        MetaField::SpeedSetMmS => FieldValue::Number(15.0),
        MetaField::SampleRateHz => FieldValue::Number(100.0),
    }
}

/// The writer writes what FORMATS.md shows, and the parser reads it back: the header values in
/// the manifest's units, the numbers in SI to within half the last written decimal.
#[test]
fn what_the_writer_writes_the_parser_reads_back() {
    let mut out = String::new();
    JLU_DAQ_V1.write_header(&mut out, header_value);
    JLU_DAQ_V1.write_column_row(&mut out);
    let rows = [
        [0.0, 0.0, 4.812e-3, 0.0, 0.0132, -0.021],
        [0.01, 0.0, 4.809e-3, 0.0, 0.0101, 0.013],
        [0.02, 1.5e-4, 4.9e-3, 0.0017, 0.02, 0.5],
    ];
    for (i, r) in rows.iter().enumerate() {
        let mut cells: Vec<Cell<'_>> = r.iter().map(|&v| Cell::Number(v)).collect();
        if i == 1 {
            cells[slot::TORQUE] = Cell::Empty;
        }
        JLU_DAQ_V1.write_row(&mut out, &cells);
    }
    assert!(out.starts_with(
        "# 轻载荷月壤—车轮土槽测试系统 数据文件\n# 试验编号: N-LC-060-20-15-r1\n# 日期: 2011-05-14\n# 车轮编号: LC\n# 月壤: JLU-2a\n# 整备状态: 松软\n# 垂直载荷(N): 60\n# 设定滑转率(%): 20\n# 设定速度(mm/s): 15\n# 采样频率(Hz): 100\n时间(ms),水平位移(mm),垂直位移(mm),轮转角(°),驱动扭矩(N·m),挂钩牵引力(N)\n0,0.000,4.812,0.00,0.0132,-0.021\n10,0.000,4.809,0.00,,0.013\n"
    ), "{out}");
    let p = parse_table("j.txt", out.as_bytes(), &JLU_DAQ_V1).unwrap();
    assert_eq!(p.dropped_rows, 1);
    assert_eq!(p.rows(), 2);
    assert_eq!(p.row_lines, vec![12, 14]);
    let h = |f| p.header_value(f).unwrap();
    assert_eq!(h(MetaField::TrialId).text, "N-LC-060-20-15-r1");
    assert_eq!(h(MetaField::SoilState).soil_state, Some(SoilState::Loose));
    assert!((h(MetaField::SlipSet).number.unwrap() - 0.2).abs() < 1e-15);
    assert_eq!(h(MetaField::SampleRateHz).number, Some(100.0));
    for (k, r) in [rows[0], rows[2]].iter().enumerate() {
        for c in JLU_DAQ_V1.columns {
            let half = c
                .scale
                .read(0.5 * 10f64.powi(-(c.decimals.unwrap() as i32)));
            let got = p.number(c.slot, k).unwrap();
            assert!(
                (got - r[c.slot]).abs() <= half * 1.000001,
                "{} {got}",
                c.name
            );
        }
    }

    // generic-v1: no header, SI.
    let mut g = String::new();
    GENERIC_V1.write_header(&mut g, header_value);
    GENERIC_V1.write_column_row(&mut g);
    GENERIC_V1.write_row(&mut g, &rows[2].map(Cell::Number));
    assert_eq!(
        g,
        "time_s,carriage_x_m,sinkage_m,wheel_angle_rad,torque_Nm,drawbar_N\n0.020,0.000150,0.004900,0.00170,0.0200,0.500\n"
    );
    let p = parse_table("g.csv", g.as_bytes(), &GENERIC_V1).unwrap();
    assert_eq!(p.slots[slot::SINKAGE], vec![0.0049]);
}

const SUMMARY: &str = "slip,load_N,trial_id,wheel,soil_state,speed_mm_s,sinkage_m,torque_Nm,drawbar_N\n0.2,60, D1 ,SC,loose,,0.012,1.5,3.0\n\n0.4,60,D2,SC,natural,20,,,\n";

/// summary-v1 goes through the same parser: text cells, empty numeric cells, the file's own
/// column order.
#[test]
fn summary_tables_are_read_by_the_same_parser() {
    let p = parse_table("ding.csv", SUMMARY.as_bytes(), &SUMMARY_V1).unwrap();
    assert_eq!(p.rows(), 2);
    assert_eq!(p.row_lines, vec![2, 4]);
    assert_eq!(p.text[summary_slot::TRIAL_ID], vec!["D1", "D2"]);
    assert_eq!(p.text[summary_slot::SOIL_STATE], vec!["loose", "natural"]);
    assert_eq!(p.number(summary_slot::SPEED, 0), None);
    assert_eq!(p.number(summary_slot::SPEED, 1), Some(20.0));
    assert_eq!(p.number(summary_slot::SLIP, 0), Some(0.2));
    assert_eq!(p.number(summary_slot::DRAWBAR, 1), None);
    // File columns of each slot: slip is the first column of this file.
    assert_eq!(p.columns[summary_slot::SLIP], 1);
    assert_eq!(p.columns[summary_slot::TRIAL_ID], 3);
    assert_eq!(p.dropped_rows, 0);
}

#[test]
fn summary_refusals_name_the_cell() {
    let head = SUMMARY.lines().next().unwrap();
    let refuse = |row: &str| {
        parse_table(
            "ding.csv",
            format!("{head}\n{row}\n").as_bytes(),
            &SUMMARY_V1,
        )
        .unwrap_err()
        .to_string()
    };
    assert_eq!(
        refuse("0.2,60,  ,SC,loose,20,0.012,1.5,3.0"),
        "ding.csv:2:3 (column trial_id): expected a value, found \"  \""
    );
    assert_eq!(
        refuse("0.2,60,D1,SC,loose,20,abc,1.5,3.0"),
        "ding.csv:2:7 (column sinkage_m): expected a number or an empty cell, found \"abc\""
    );
    assert_eq!(
        refuse("0.2,60,D1,SC,loose,20,0.012,1.5"),
        "ding.csv:2:9 (column drawbar_N): expected 9 cells, found only 8 (a truncated row)"
    );
    assert!(
        refuse("0.2,60,D1,SC,loose,20,0.012,1.5,3.0,7")
            .starts_with("ding.csv:2:10 (column (none)): expected 9 cells (slip,load_N,trial_id,"),
    );
    let mut bytes = format!("{head}\n0.2,60,D").into_bytes();
    bytes.extend_from_slice(b"\xff1,SC,loose,20,0.012,1.5,3.0\n");
    assert_eq!(
        parse_table("ding.csv", &bytes, &SUMMARY_V1)
            .unwrap_err()
            .to_string(),
        "ding.csv:2: expected UTF-8 text, found invalid bytes"
    );
    assert_eq!(
        parse_table("ding.csv", format!("{head}\n").as_bytes(), &SUMMARY_V1)
            .unwrap_err()
            .to_string(),
        "ding.csv:2: empty file: expected data rows after the column row"
    );
}
