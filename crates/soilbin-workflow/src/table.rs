//! The printer for every table a command prints: named columns (with their unit in the name),
//! left- or right-aligned, numbers to stated significant digits, absent values as `-`. `fit`,
//! `report` and `discover` print their statistics through [`stats_columns`] and [`stats_cells`],
//! so the same statistic has the same name everywhere.

use soilbin_model::fit_record::StatsRecord;

/// Alignment of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

/// A text table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    columns: Vec<(String, Align)>,
    rows: Vec<Vec<String>>,
    /// Spaces before every line.
    pub indent: usize,
}

impl Table {
    /// A table with these columns (name, alignment).
    pub fn new(columns: &[(&str, Align)]) -> Table {
        Table {
            columns: columns.iter().map(|(n, a)| (n.to_string(), *a)).collect(),
            rows: Vec::new(),
            indent: 2,
        }
    }

    /// Append a row (missing cells are empty, extra cells are dropped).
    pub fn row(&mut self, mut cells: Vec<String>) {
        cells.resize(self.columns.len(), String::new());
        self.rows.push(cells);
    }

    /// Rows so far.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table as text: a header line and one line per row, columns two spaces apart, lines
    /// without trailing spaces, each ending in a newline.
    pub fn render(&self) -> String {
        let mut width: Vec<usize> = self.columns.iter().map(|c| c.0.chars().count()).collect();
        for r in &self.rows {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.chars().count());
            }
        }
        let mut out = String::new();
        let header: Vec<String> = self.columns.iter().map(|c| c.0.clone()).collect();
        for cells in std::iter::once(&header).chain(&self.rows) {
            let mut line = " ".repeat(self.indent);
            for (i, c) in cells.iter().enumerate() {
                let w = width[i];
                let pad = w.saturating_sub(c.chars().count());
                match self.columns[i].1 {
                    Align::Left => {
                        line.push_str(c);
                        line.push_str(&" ".repeat(pad));
                    }
                    Align::Right => {
                        line.push_str(&" ".repeat(pad));
                        line.push_str(c);
                    }
                }
                line.push_str("  ");
            }
            out.push_str(line.trim_end());
            out.push('\n');
        }
        out
    }
}

/// `v` to `digits` significant digits, without an exponent for magnitudes from 1e-4 to 1e7
/// (e.g. `sig(0.0123456, 3)` = `0.0123`, `sig(820000.0, 3)` = `820000`), `-` when not finite.
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "-".to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..7).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let places = digits as i32 - 1 - mag;
    if places < 0 {
        // Digits left of the point beyond `digits` are zeros (837202 to 3 digits is 837000).
        let q = 10f64.powi(-places);
        return format!("{:.0}", (v / q).round() * q);
    }
    let decimals = places as usize;
    let rounded = format!("{v:.decimals$}");
    // Rounding can carry into a new digit (9.996 → 10.00): one decimal fewer then.
    match rounded.parse::<f64>() {
        Ok(x) if decimals > 0 && x.abs() >= 10f64.powi(mag + 1) => {
            format!("{v:.*}", decimals - 1)
        }
        _ => rounded,
    }
}

/// [`sig`] without trailing zeros after the point (`70.0` → `70`, `0.250` → `0.25`), for
/// numbers in sentences.
pub fn short(v: f64, digits: usize) -> String {
    let s = sig(v, digits);
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A value to the precision its standard error supports: the se to two significant digits
/// fixes the last digit shown (837202.478 with se 12 345 → `837000`; 0.41237 with se 0.0213
/// → `0.412`); without a usable se, four significant digits. Never fewer than two digits nor
/// more than six.
pub fn sig_se(v: f64, se: Option<f64>) -> String {
    let digits = match se {
        Some(se) if se.is_finite() && se > 0.0 && v != 0.0 && v.is_finite() => {
            let mag = |x: f64| x.abs().log10().floor() as i32;
            (mag(v) - mag(se) + 2).clamp(2, 6) as usize
        }
        _ => 4,
    };
    sig(v, digits)
}

/// An optional number to `digits` significant digits, `-` when absent.
pub fn sig_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| sig(v, digits))
}

/// A fraction as a percentage with one decimal (`0.123` → `12.3%`), `-` when absent.
pub fn pct(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{:.1}%", 100.0 * v),
        _ => "-".to_string(),
    }
}

/// The columns of a fit's statistics, in print order: the one list `fit`, `report` and
/// `discover` use (lmfit's report: points, free parameters, status, iterations, reduced χ²,
/// R², AICc, BIC).
pub fn stats_columns() -> Vec<(&'static str, Align)> {
    vec![
        ("problem", Align::Left),
        ("points", Align::Right),
        ("parameters", Align::Right),
        ("status", Align::Left),
        ("iterations", Align::Right),
        ("reduced_chi2", Align::Right),
        ("R2", Align::Right),
        ("AICc", Align::Right),
        ("BIC", Align::Right),
    ]
}

/// One row of [`stats_columns`].
pub fn stats_cells(problem: &str, s: &StatsRecord) -> Vec<String> {
    vec![
        problem.to_string(),
        s.points.to_string(),
        s.parameters.to_string(),
        s.status.to_string(),
        s.iterations.to_string(),
        sig_opt(s.reduced_chi2, 4),
        s.r2.map_or_else(|| "-".to_string(), |v| format!("{v:.4}")),
        s.aicc
            .map_or_else(|| "-".to_string(), |v| format!("{v:.1}")),
        s.bic.map_or_else(|| "-".to_string(), |v| format!("{v:.1}")),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_shown_to_the_precision_of_their_standard_error() {
        assert_eq!(sig_se(837202.478092, Some(12345.0)), "837000");
        assert_eq!(sig_se(0.41237, Some(0.0213)), "0.412");
        assert_eq!(sig_se(0.41237, None), "0.4124");
        assert_eq!(
            sig_se(35.123456, Some(1e-9)),
            "35.1235",
            "at most six digits"
        );
        assert_eq!(sig_se(0.41237, Some(40.0)), "0.41", "at least two digits");
        assert_eq!(
            sig_se(0.41237, Some(0.0)),
            "0.4124",
            "a zero se is no precision"
        );
    }

    #[test]
    fn short_numbers_drop_trailing_zeros_only_after_a_point() {
        assert_eq!(short(70.0, 3), "70");
        assert_eq!(short(700.0, 3), "700");
        assert_eq!(short(0.25, 3), "0.25");
        assert_eq!(short(0.0123456, 3), "0.0123");
        assert_eq!(short(1.0e-6, 3), "1.00e-6");
        assert_eq!(short(-35.04, 3), "-35");
    }

    #[test]
    fn significant_digits_round_and_switch_to_exponents_far_from_one() {
        assert_eq!(sig(0.0123456, 3), "0.0123");
        assert_eq!(sig(820_000.0, 3), "820000");
        assert_eq!(
            sig(837_202.478092, 3),
            "837000",
            "zeros beyond the digits asked"
        );
        assert_eq!(sig(13_396.0, 2), "13000");
        assert_eq!(sig(99_960.0, 3), "100000", "rounding may carry");
        assert_eq!(sig(1.23456, 4), "1.235");
        assert_eq!(sig(-2.5e-6, 2), "-2.5e-6");
        assert_eq!(sig(3.2e9, 3), "3.20e9");
        assert_eq!(sig(9.996, 3), "10.0");
        assert_eq!(sig(f64::NAN, 3), "-");
        assert_eq!(sig(0.0, 3), "0");
        assert_eq!(pct(Some(0.1234)), "12.3%");
        assert_eq!(pct(None), "-");
    }

    #[test]
    fn columns_align_and_lines_have_no_trailing_space() {
        let mut t = Table::new(&[("file", Align::Left), ("runs", Align::Right)]);
        t.row(vec!["a-long-name.txt".into(), "1".into()]);
        t.row(vec!["b.csv".into(), "12".into()]);
        let text = t.render();
        assert_eq!(
            text,
            "  file             runs\n  a-long-name.txt     1\n  b.csv              12\n"
        );
        assert!(text.lines().all(|l| !l.ends_with(' ')));
    }
}
