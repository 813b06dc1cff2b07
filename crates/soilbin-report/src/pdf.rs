//! The PDF: A4 pages laid out from the document blocks; headings, paragraphs and tables as real
//! text in DejaVu Sans, figures as vector graphics through krilla-svg. The SVGs are parsed with
//! a font database that holds only the bundled DejaVu fonts and maps the generic `sans-serif`
//! (what plotters writes) to DejaVu Sans; without that mapping the labels silently vanish.

use std::collections::HashMap;
use std::sync::Arc;

use krilla::Document;
use krilla::color::rgb;
use krilla::geom::{PathBuilder, Point, Rect, Size, Transform};
use krilla::metadata::Metadata;
use krilla::num::NormalizedF32;
use krilla::page::PageSettings;
use krilla::paint::{Fill, Stroke};
use krilla::text::{Font, TextDirection};
use krilla_svg::{SurfaceExt, SvgSettings};

use crate::ReportError;
use crate::document::{Align, Block, Table};
use crate::figures::Figure;

const PAGE_W: f32 = 595.28;
const PAGE_H: f32 = 841.89;
const MARGIN: f32 = 48.0;
const BOTTOM: f32 = PAGE_H - 56.0;
const CONTENT_W: f32 = PAGE_W - 2.0 * MARGIN;
/// Padding on each side of a table cell, pt.
const CELL_PAD: f32 = 3.0;

/// The usvg options every figure is parsed with: DejaVu only, sans-serif = DejaVu Sans.
pub fn svg_options() -> usvg::Options<'static> {
    let mut db = usvg::fontdb::Database::new();
    db.load_font_data(dejavu::sans::regular().to_vec());
    db.load_font_data(dejavu::sans::bold().to_vec());
    db.load_font_data(dejavu::sans::oblique().to_vec());
    db.load_font_data(dejavu::sans::bold_oblique().to_vec());
    db.set_sans_serif_family("DejaVu Sans");
    usvg::Options {
        fontdb: Arc::new(db),
        font_family: "DejaVu Sans".into(),
        ..Default::default()
    }
}

/// Parse a figure's SVG with the report's fonts.
pub fn parse_figure(f: &Figure, opts: &usvg::Options) -> Result<usvg::Tree, ReportError> {
    usvg::Tree::from_str(&f.svg, opts).map_err(|e| ReportError::Svg {
        figure: f.id.clone(),
        message: e.to_string(),
    })
}

/// Text widths from per-character advances measured once by laying text out with usvg (the
/// same DejaVu fonts as the PDF). Kerning is ignored; the tables leave padding for it.
struct Measure {
    opts: usvg::Options<'static>,
    /// Advance per 100 pt of each (character, bold).
    cache: HashMap<(char, bool), f32>,
}

impl Measure {
    fn right_edge(&self, text: &str, bold: bool) -> Option<f32> {
        let esc = text
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;");
        let svg = format!(
            "<svg xmlns='http://www.w3.org/2000/svg' width='100000' height='200'>\
             <text x='0' y='150' font-family='DejaVu Sans' font-size='100'{}>{esc}</text></svg>",
            if bold { " font-weight='bold'" } else { "" }
        );
        usvg::Tree::from_str(&svg, &self.opts)
            .ok()
            .map(|t| t.root().abs_bounding_box().right())
            .filter(|w| w.is_finite() && *w > 0.0)
    }

    /// Advance of `c` at 100 pt: right edge of "|c|" minus that of "||" (inside the bars, so
    /// SVG whitespace handling keeps a space).
    fn advance(&mut self, c: char, bold: bool) -> f32 {
        if let Some(w) = self.cache.get(&(c, bold)) {
            return *w;
        }
        let bar = self.right_edge("||", bold);
        let with = self.right_edge(&format!("|{c}|"), bold);
        // Fall back to a generous estimate if the layout fails (it does not with DejaVu).
        let w = match (with, bar) {
            (Some(a), Some(b)) if a >= b => a - b,
            _ => 62.0,
        };
        self.cache.insert((c, bold), w);
        w
    }

    /// Width in pt of `text` at `size` pt.
    fn width(&mut self, text: &str, size: f32, bold: bool) -> f32 {
        text.chars().map(|c| self.advance(c, bold)).sum::<f32>() * size / 100.0
    }
}

enum Item {
    Text {
        x: f32,
        y: f32,
        size: f32,
        bold: bool,
        grey: bool,
        text: String,
    },
    Rule {
        x: f32,
        y: f32,
        w: f32,
    },
    Shade {
        x: f32,
        y: f32,
        w: f32,
        h: f32,
    },
    Svg {
        figure: usize,
        x: f32,
        y: f32,
        w: f32,
        h: f32,
    },
}

struct Layout {
    pages: Vec<Vec<Item>>,
    y: f32,
    m: Measure,
    /// Page (0-based) of each figure.
    figure_pages: Vec<usize>,
}

impl Layout {
    fn page(&mut self) -> &mut Vec<Item> {
        if self.pages.is_empty() {
            self.pages.push(Vec::new());
        }
        let n = self.pages.len() - 1;
        &mut self.pages[n]
    }
    fn new_page(&mut self) {
        self.pages.push(Vec::new());
        self.y = MARGIN;
    }
    /// Make room for `h` pt, starting a page if needed.
    fn need(&mut self, h: f32) {
        if self.pages.is_empty() || (self.y + h > BOTTOM && self.y > MARGIN + 1.0) {
            self.new_page();
        }
    }
    fn text(&mut self, x: f32, size: f32, bold: bool, grey: bool, text: String) {
        let y = self.y + size;
        self.page().push(Item::Text {
            x,
            y,
            size,
            bold,
            grey,
            text,
        });
    }
    fn wrap(&mut self, text: &str, size: f32, bold: bool, width: f32) -> Vec<String> {
        let mut lines = Vec::new();
        let mut line = String::new();
        for word in text.split_whitespace() {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if self.m.width(&candidate, size, bold) > width && !line.is_empty() {
                lines.push(std::mem::replace(&mut line, word.to_string()));
            } else {
                line = candidate;
            }
        }
        if !line.is_empty() {
            lines.push(line);
        }
        lines
    }
    fn paragraph(&mut self, text: &str, size: f32, bold: bool, grey: bool, after: f32) {
        let lead = size * 1.35;
        for l in self.wrap(text, size, bold, CONTENT_W) {
            self.need(lead);
            self.text(MARGIN, size, bold, grey, l);
            self.y += lead;
        }
        self.y += after;
    }
    /// A cell's text in lines no wider than `width`: broken at spaces (not at no-break spaces,
    /// which keep e.g. an interval "a … b" on one line); a word wider than the
    /// cell (which [`Layout::columns`] avoids) after a '.', '_', '/' or '-' where one fits,
    /// else between characters. Nothing is ever cut off.
    fn wrap_cell(&mut self, text: &str, size: f32, bold: bool, width: f32) -> Vec<String> {
        // Rounding slack: a column sized to a word must hold it.
        let width = width + 0.25;
        let mut words: Vec<String> = Vec::new();
        for word in text.split(' ').filter(|w| !w.is_empty()) {
            let mut rest: Vec<char> = word.chars().collect();
            while !rest.is_empty()
                && self.m.width(&rest.iter().collect::<String>(), size, bold) > width
            {
                // The longest prefix that fits, ending after a break character if one does.
                let mut fit = 0;
                let mut brk = None;
                for k in 1..=rest.len() {
                    if self
                        .m
                        .width(&rest[..k].iter().collect::<String>(), size, bold)
                        > width
                    {
                        break;
                    }
                    fit = k;
                    if matches!(rest[k - 1], '.' | '_' | '/' | '-') {
                        brk = Some(k);
                    }
                }
                let cut = brk.unwrap_or(fit).max(1);
                words.push(rest[..cut].iter().collect());
                rest.drain(..cut);
            }
            if !rest.is_empty() {
                words.push(rest.into_iter().collect());
            }
        }
        let mut lines = Vec::new();
        let mut line = String::new();
        for word in words {
            let candidate = if line.is_empty() {
                word.clone()
            } else {
                format!("{line} {word}")
            };
            if self.m.width(&candidate, size, bold) > width && !line.is_empty() {
                lines.push(std::mem::replace(&mut line, word));
            } else {
                line = candidate;
            }
        }
        if !line.is_empty() || lines.is_empty() {
            lines.push(line);
        }
        lines
    }
    /// Column widths in pt, as a browser lays out an automatic table: every cell on one line
    /// when the table fits (the room left shared by the relative widths); else each column at
    /// least its longest word (so that names and hashes are not broken) plus a share of the
    /// rest in proportion to what its cells would need on one line.
    fn columns(&mut self, t: &Table) -> Vec<f32> {
        let n = t.widths.len();
        let rel_total: f32 = t.widths.iter().sum::<f32>().max(1e-3);
        let mut min = vec![2.0 * CELL_PAD + 0.5; n];
        let mut pref = min.clone();
        for r in &t.rows {
            for (j, c) in r.iter().enumerate().take(n) {
                let whole = self.m.width(c, t.size, false) + 2.0 * CELL_PAD + 0.5;
                pref[j] = pref[j].max(whole);
                for w in c.split(' ') {
                    let w = self.m.width(w, t.size, false) + 2.0 * CELL_PAD + 0.5;
                    min[j] = min[j].max(w);
                }
            }
        }
        // A header fits on one line once shrunk to 70 % (headers are read as text: "Corrected
        // mean / worst" stays whole).
        for (j, h) in t.header.iter().enumerate().take(n) {
            let w = self.m.width(h, t.size * 0.92 * 0.7, true) + 2.0 * CELL_PAD + 0.5;
            min[j] = min[j].max(w);
        }
        for (p, m) in pref.iter_mut().zip(&min) {
            *p = p.max(*m);
        }
        let (sum_min, sum_pref) = (min.iter().sum::<f32>(), pref.iter().sum::<f32>());
        if sum_pref <= CONTENT_W {
            let spare = CONTENT_W - sum_pref;
            return pref
                .iter()
                .zip(&t.widths)
                .map(|(p, r)| p + spare * r / rel_total)
                .collect();
        }
        if sum_min > CONTENT_W {
            return min.iter().map(|m| m * CONTENT_W / sum_min).collect();
        }
        let spare = CONTENT_W - sum_min;
        let want = (sum_pref - sum_min).max(1e-3);
        min.iter()
            .zip(&pref)
            .map(|(m, p)| m + spare * (p - m) / want)
            .collect()
    }
    fn table(&mut self, t: &Table) {
        let cols = self.columns(t);
        let lead = t.size * 1.45;
        let header = |l: &mut Layout| {
            let lines = l.cells(&t.header, &cols, t.size * 0.92, true);
            let n = lines.iter().map(Vec::len).max().unwrap_or(1).max(1);
            l.need(lead * (n as f32 + 1.0));
            let y = l.y;
            l.page().push(Item::Shade {
                x: MARGIN,
                y,
                w: CONTENT_W,
                h: lead * n as f32,
            });
            for k in 0..n {
                l.row(&lines, k, &cols, &t.align, t.size * 0.92, true);
                l.y += lead;
            }
        };
        header(self);
        for (i, r) in t.rows.iter().enumerate() {
            let lines = self.cells(r, &cols, t.size, false);
            let n = lines.iter().map(Vec::len).max().unwrap_or(1).max(1);
            if self.y + lead * n as f32 > BOTTOM {
                self.new_page();
                header(self);
            }
            for k in 0..n {
                self.row(&lines, k, &cols, &t.align, t.size, false);
                self.y += lead;
            }
            if i + 1 == t.rows.len() {
                let y = self.y;
                self.page().push(Item::Rule {
                    x: MARGIN,
                    y,
                    w: CONTENT_W,
                });
            }
        }
        self.y += 6.0;
    }
    /// Each cell's lines. Header cells (bold) first shrink, to 70 % at most, then wrap.
    fn cells(
        &mut self,
        cells: &[String],
        cols: &[f32],
        size: f32,
        bold: bool,
    ) -> Vec<Vec<(String, f32)>> {
        cells
            .iter()
            .enumerate()
            .map(|(j, cell)| {
                let w = cols.get(j).copied().unwrap_or(40.0) - 2.0 * CELL_PAD;
                let natural = self.m.width(cell, size, bold);
                let size = if bold && natural > w {
                    (size * w / natural).max(size * 0.7)
                } else {
                    size
                };
                self.wrap_cell(cell, size, bold, w)
                    .into_iter()
                    .map(|l| (l, size))
                    .collect()
            })
            .collect()
    }
    /// Line `k` of every cell of a row.
    fn row(
        &mut self,
        lines: &[Vec<(String, f32)>],
        k: usize,
        cols: &[f32],
        align: &[Align],
        size: f32,
        bold: bool,
    ) {
        let mut x = MARGIN;
        let y = self.y + size * 0.2;
        for (j, cell) in lines.iter().enumerate() {
            let w = cols.get(j).copied().unwrap_or(40.0);
            if let Some((text, size)) = cell.get(k) {
                let tw = self.m.width(text, *size, bold);
                let tx = match align.get(j).copied().unwrap_or(Align::Left) {
                    Align::Left => x + CELL_PAD,
                    Align::Right => x + w - CELL_PAD - tw,
                };
                self.page().push(Item::Text {
                    x: tx,
                    y: y + size,
                    size: *size,
                    bold,
                    grey: false,
                    text: text.clone(),
                });
            }
            x += w;
        }
    }
}

/// Width, height, caption lines and caption height of a figure on the page: the content
/// width, scaled down to fit one page with its caption.
fn figure_box(l: &mut Layout, tree: &usvg::Tree, f: &Figure) -> (f32, f32, Vec<String>, f32) {
    let mut w = CONTENT_W;
    let mut h = w * tree.size().height() / tree.size().width();
    let caption = l.wrap(&f.caption, 8.0, false, CONTENT_W);
    let cap_h = caption.len() as f32 * 8.0 * 1.35 + 10.0;
    let max_h = BOTTOM - MARGIN - cap_h;
    if h > max_h {
        w *= max_h / h;
        h = max_h;
    }
    (w, h, caption, cap_h)
}

/// Lay the blocks out and write the PDF. Returns the PDF and the 1-based page of each figure.
pub fn write(
    title: &str,
    blocks: &[Block],
    figures: &[Figure],
) -> Result<(Vec<u8>, Vec<usize>, usize), ReportError> {
    let opts = svg_options();
    let trees = figures
        .iter()
        .map(|f| parse_figure(f, &opts))
        .collect::<Result<Vec<_>, _>>()?;
    let mut l = Layout {
        pages: Vec::new(),
        y: MARGIN,
        m: Measure {
            opts: svg_options(),
            cache: HashMap::new(),
        },
        figure_pages: vec![0; figures.len()],
    };
    for (k, b) in blocks.iter().enumerate() {
        match b {
            Block::Title(t) => {
                l.need(40.0);
                l.paragraph(t, 18.0, true, false, 6.0);
            }
            Block::Heading(h) => {
                // Keep a heading with the figure that follows it, and with the paragraphs
                // between them that open its section.
                let mut paras = 0.0;
                let mut j = k + 1;
                while let Some(Block::Para(p)) = blocks.get(j) {
                    paras += l.wrap(p, 9.5, false, CONTENT_W).len() as f32 * 9.5 * 1.35 + 5.0;
                    j += 1;
                }
                let next = match blocks.get(j) {
                    Some(Block::Figure(j)) => match (trees.get(*j), figures.get(*j)) {
                        (Some(t), Some(f)) => {
                            paras + figure_box(&mut l, t, f).1 + figure_box(&mut l, t, f).3
                        }
                        _ => 0.0,
                    },
                    _ => 0.0,
                };
                l.need((40.0 + next).min(BOTTOM - MARGIN));
                l.y += 6.0;
                l.paragraph(h, 13.0, true, false, 4.0);
            }
            Block::Para(p) => l.paragraph(p, 9.5, false, false, 5.0),
            Block::Note(p) => l.paragraph(p, 7.5, false, true, 8.0),
            Block::Table(t) => l.table(t),
            Block::PageBreak => {
                if l.y > MARGIN + 1.0 {
                    l.new_page();
                }
            }
            Block::SoftBreak => {
                if l.y > MARGIN + 0.55 * (BOTTOM - MARGIN) {
                    l.new_page();
                }
            }
            Block::Figure(i) => {
                let (Some(tree), Some(f)) = (trees.get(*i), figures.get(*i)) else {
                    continue;
                };
                let (w, h, caption, cap_h) = figure_box(&mut l, tree, f);
                l.need(h + cap_h);
                let x = MARGIN + (CONTENT_W - w) / 2.0;
                let y = l.y;
                l.page().push(Item::Svg {
                    figure: *i,
                    x,
                    y,
                    w,
                    h,
                });
                l.figure_pages[*i] = l.pages.len();
                l.y += h + 3.0;
                for c in caption {
                    l.text(MARGIN, 8.0, false, true, c);
                    l.y += 8.0 * 1.35;
                }
                l.y += 10.0;
            }
        }
    }
    let total = l.pages.len();
    let regular = Font::new(dejavu::sans::regular().into(), 0).ok_or(ReportError::Font {
        font: "DejaVu Sans",
    })?;
    let bold = Font::new(dejavu::sans::bold().into(), 0).ok_or(ReportError::Font {
        font: "DejaVu Sans Bold",
    })?;
    let mut doc = Document::new();
    doc.set_metadata(
        Metadata::new()
            .title(title.to_string())
            .creator("soilbin".to_string()),
    );
    let black = Fill {
        paint: rgb::Color::new(0, 0, 0).into(),
        ..Default::default()
    };
    let grey = Fill {
        paint: rgb::Color::new(80, 80, 80).into(),
        ..Default::default()
    };
    let shade = Fill {
        paint: rgb::Color::new(232, 236, 242).into(),
        ..Default::default()
    };
    for (n, items) in l.pages.iter().enumerate() {
        let settings = PageSettings::from_wh(PAGE_W, PAGE_H).ok_or_else(|| ReportError::Size {
            what: format!("page {}", n + 1),
            width: PAGE_W,
            height: PAGE_H,
        })?;
        let mut page = doc.start_page_with(settings);
        let mut s = page.surface();
        for it in items {
            match it {
                Item::Shade { x, y, w, h } => {
                    let mut pb = PathBuilder::new();
                    if let Some(r) = Rect::from_xywh(*x, *y, *w, *h) {
                        pb.push_rect(r);
                    }
                    if let Some(p) = pb.finish() {
                        s.set_fill(Some(shade.clone()));
                        s.draw_path(&p);
                    }
                }
                Item::Rule { x, y, w } => {
                    let mut pb = PathBuilder::new();
                    pb.move_to(*x, *y);
                    pb.line_to(x + w, *y);
                    if let Some(p) = pb.finish() {
                        s.set_fill(None);
                        s.set_stroke(Some(Stroke {
                            paint: rgb::Color::new(150, 150, 150).into(),
                            width: 0.6,
                            opacity: NormalizedF32::ONE,
                            ..Default::default()
                        }));
                        s.draw_path(&p);
                        s.set_stroke(None);
                    }
                }
                Item::Text {
                    x,
                    y,
                    size,
                    bold: b,
                    grey: g,
                    text,
                } => {
                    s.set_fill(Some(if *g { grey.clone() } else { black.clone() }));
                    let font = if *b { bold.clone() } else { regular.clone() };
                    s.draw_text(
                        Point::from_xy(*x, *y),
                        font,
                        *size,
                        text,
                        false,
                        TextDirection::Auto,
                    );
                }
                Item::Svg { figure, x, y, w, h } => {
                    let Some(tree) = trees.get(*figure) else {
                        continue;
                    };
                    let size = Size::from_wh(*w, *h).ok_or_else(|| ReportError::Size {
                        what: format!("figure {}", figures[*figure].id),
                        width: *w,
                        height: *h,
                    })?;
                    s.push_transform(&Transform::from_translate(*x, *y));
                    s.draw_svg(tree, size, SvgSettings::default())
                        .ok_or_else(|| ReportError::Draw {
                            figure: figures[*figure].id.clone(),
                        })?;
                    s.pop();
                }
            }
        }
        s.set_fill(Some(grey.clone()));
        let footer = format!("{title} · page {} of {total}", n + 1);
        s.draw_text(
            Point::from_xy(MARGIN, PAGE_H - 30.0),
            regular.clone(),
            7.0,
            &footer,
            false,
            TextDirection::Auto,
        );
        s.finish();
        page.finish();
    }
    let pdf = doc.finish().map_err(|e| ReportError::Pdf {
        message: format!("{e:?}"),
    })?;
    Ok((pdf, l.figure_pages, total))
}
