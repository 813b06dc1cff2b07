//! The tables: one constant per format, as FORMATS.md describes it.

use crate::{
    ColumnSpec, FileKind, HeaderKeySpec, LogFormat, MetaField, MetaKind, Scale, SoilState,
    SourceFormat,
};

/// Slots of the canonical SI table of a trial log.
pub mod slot {
    /// time_s
    pub const TIME: usize = 0;
    /// carriage_x_m
    pub const CARRIAGE_X: usize = 1;
    /// sinkage_m
    pub const SINKAGE: usize = 2;
    /// wheel_angle_rad
    pub const WHEEL_ANGLE: usize = 3;
    /// torque_Nm
    pub const TORQUE: usize = 4;
    /// drawbar_N
    pub const DRAWBAR: usize = 5;
    /// Number of canonical log columns.
    pub const LOG_COUNT: usize = 6;
}

/// Slots of a summary-v1 row (FORMATS.md column order).
pub mod summary_slot {
    pub const TRIAL_ID: usize = 0;
    pub const WHEEL: usize = 1;
    pub const SOIL_STATE: usize = 2;
    pub const LOAD: usize = 3;
    pub const SLIP: usize = 4;
    pub const SPEED: usize = 5;
    pub const SINKAGE: usize = 6;
    pub const TORQUE: usize = 7;
    pub const DRAWBAR: usize = 8;
    /// Number of summary-v1 columns.
    pub const COUNT: usize = 9;
}

const fn key(key: &'static str, field: MetaField, kind: MetaKind, required: bool) -> HeaderKeySpec {
    HeaderKeySpec {
        key,
        field,
        kind,
        required,
    }
}

/// `jlu-daq-v1`: Chinese header keys and column names, mm / ° / ms, optional BOM.
pub const JLU_DAQ_V1: LogFormat = LogFormat {
    format: Some(SourceFormat::JluDaqV1),
    kind: FileKind::RunLog,
    extension: "txt",
    bom: true,
    header_prefix: Some("#"),
    title: Some("轻载荷月壤—车轮土槽测试系统 数据文件"),
    header_separators: &[':', '：'],
    header_keys: &[
        key("试验编号", MetaField::TrialId, MetaKind::Text, true),
        key("日期", MetaField::Date, MetaKind::Text, false),
        key("车轮编号", MetaField::Wheel, MetaKind::Text, true),
        key("月壤", MetaField::Simulant, MetaKind::Text, false),
        key("整备状态", MetaField::SoilState, MetaKind::SoilState, true),
        key(
            "垂直载荷(N)",
            MetaField::LoadN,
            MetaKind::Number(Scale::One),
            true,
        ),
        key(
            "设定滑转率(%)",
            MetaField::SlipSet,
            MetaKind::Number(Scale::Percent),
            true,
        ),
        key(
            "设定速度(mm/s)",
            MetaField::SpeedSetMmS,
            MetaKind::Number(Scale::One),
            true,
        ),
        key(
            "采样频率(Hz)",
            MetaField::SampleRateHz,
            MetaKind::Number(Scale::One),
            false,
        ),
    ],
    soil_states: &[("自然", SoilState::Natural), ("松软", SoilState::Loose)],
    columns: &[
        ColumnSpec::number("时间(ms)", slot::TIME, "ms", Scale::Milli, 0),
        ColumnSpec::number("水平位移(mm)", slot::CARRIAGE_X, "mm", Scale::Milli, 3),
        ColumnSpec::number("垂直位移(mm)", slot::SINKAGE, "mm", Scale::Milli, 3),
        ColumnSpec::number("轮转角(°)", slot::WHEEL_ANGLE, "°", Scale::Degree, 2),
        ColumnSpec::number("驱动扭矩(N·m)", slot::TORQUE, "N·m", Scale::One, 4),
        ColumnSpec::number("挂钩牵引力(N)", slot::DRAWBAR, "N", Scale::One, 3),
    ],
    slots: slot::LOG_COUNT,
    increasing: Some(slot::TIME),
    drop_empty_rows: true,
};

/// `generic-v1`: plain CSV in SI, metadata in batch.toml.
pub const GENERIC_V1: LogFormat = LogFormat {
    format: Some(SourceFormat::GenericV1),
    kind: FileKind::RunLog,
    extension: "csv",
    bom: false,
    header_prefix: None,
    title: None,
    header_separators: &[],
    header_keys: &[],
    soil_states: &[],
    columns: &[
        ColumnSpec::number("time_s", slot::TIME, "s", Scale::One, 3),
        ColumnSpec::number("carriage_x_m", slot::CARRIAGE_X, "m", Scale::One, 6),
        ColumnSpec::number("sinkage_m", slot::SINKAGE, "m", Scale::One, 6),
        ColumnSpec::number("wheel_angle_rad", slot::WHEEL_ANGLE, "rad", Scale::One, 5),
        ColumnSpec::number("torque_Nm", slot::TORQUE, "Nm", Scale::One, 4),
        ColumnSpec::number("drawbar_N", slot::DRAWBAR, "N", Scale::One, 3),
    ],
    slots: slot::LOG_COUNT,
    increasing: Some(slot::TIME),
    drop_empty_rows: true,
};

/// Canonical names of the log slots: the generic-v1 column names.
pub const CANONICAL_LOG_COLUMNS: [&str; slot::LOG_COUNT] = {
    let mut names = [""; slot::LOG_COUNT];
    let mut i = 0;
    while i < GENERIC_V1.columns.len() {
        names[GENERIC_V1.columns[i].slot] = GENERIC_V1.columns[i].name;
        i += 1;
    }
    names
};

/// `summary-v1`: one row per run, steady values only; numeric cells may be empty. Numbers are
/// delivered in the file's units (speed in mm/s): the reader converts at its edge, so that its
/// refusals quote the value as written.
pub const SUMMARY_V1: LogFormat = LogFormat {
    format: Some(SourceFormat::SummaryV1),
    kind: FileKind::Summary,
    extension: "csv",
    bom: false,
    header_prefix: None,
    title: None,
    header_separators: &[],
    header_keys: &[],
    soil_states: &[],
    columns: &[
        ColumnSpec::text("trial_id", summary_slot::TRIAL_ID),
        ColumnSpec::text("wheel", summary_slot::WHEEL),
        ColumnSpec::text("soil_state", summary_slot::SOIL_STATE),
        ColumnSpec::number_or_empty("load_N", summary_slot::LOAD, "N", Scale::One),
        ColumnSpec::number_or_empty("slip", summary_slot::SLIP, "", Scale::One),
        ColumnSpec::number_or_empty("speed_mm_s", summary_slot::SPEED, "mm/s", Scale::One),
        ColumnSpec::number_or_empty("sinkage_m", summary_slot::SINKAGE, "m", Scale::One),
        ColumnSpec::number_or_empty("torque_Nm", summary_slot::TORQUE, "Nm", Scale::One),
        ColumnSpec::number_or_empty("drawbar_N", summary_slot::DRAWBAR, "N", Scale::One),
    ],
    slots: summary_slot::COUNT,
    increasing: None,
    drop_empty_rows: false,
};

/// Plate test `plate/*.csv`: `sinkage_m,pressure_Pa` (slots 0, 1).
pub const PLATE_V1: LogFormat = LogFormat {
    format: None,
    kind: FileKind::PlateTest,
    extension: "csv",
    bom: false,
    header_prefix: None,
    title: None,
    header_separators: &[],
    header_keys: &[],
    soil_states: &[],
    columns: &[
        ColumnSpec::number("sinkage_m", 0, "m", Scale::One, 6),
        ColumnSpec::number("pressure_Pa", 1, "Pa", Scale::One, 2),
    ],
    slots: 2,
    increasing: None,
    drop_empty_rows: false,
};

/// Shear test `shear/*.csv`: `shear_disp_m,shear_stress_Pa` (slots 0, 1).
pub const SHEAR_V1: LogFormat = LogFormat {
    format: None,
    kind: FileKind::ShearTest,
    extension: "csv",
    bom: false,
    header_prefix: None,
    title: None,
    header_separators: &[],
    header_keys: &[],
    soil_states: &[],
    columns: &[
        ColumnSpec::number("shear_disp_m", 0, "m", Scale::One, 6),
        ColumnSpec::number("shear_stress_Pa", 1, "Pa", Scale::One, 2),
    ],
    slots: 2,
    increasing: None,
    drop_empty_rows: false,
};

/// The run-log format of a batch.toml format name (`None` for summary-v1 and unknown names).
pub fn log_format(name: &str) -> Option<&'static LogFormat> {
    SourceFormat::from_name(name)
        .filter(|f| f.is_run_log())
        .map(SourceFormat::table)
}
