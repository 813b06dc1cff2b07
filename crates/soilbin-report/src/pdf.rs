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
    fn fit(&mut self, text: &str, size: f32, bold: bool, width: f32) -> String {
        if self.m.width(text, size, bold) <= width {
            return text.to_string();
        }
        let mut chars: Vec<char> = text.chars().collect();
        while !chars.is_empty() {
            chars.pop();
            let t: String = chars.iter().collect::<String>() + "…";
            if self.m.width(&t, size, bold) <= width {
                return t;
            }
        }
        String::new()
    }
    fn table(&mut self, t: &Table) {
        let total: f32 = t.widths.iter().sum::<f32>().max(1e-3);
        let cols: Vec<f32> = t.widths.iter().map(|w| w / total * CONTENT_W).collect();
        let lead = t.size * 1.45;
        let header = |l: &mut Layout| {
            l.need(lead * 2.0);
            let y = l.y;
            l.page().push(Item::Shade {
                x: MARGIN,
                y,
                w: CONTENT_W,
                h: lead,
            });
            l.row(&t.header, &cols, &t.align, t.size * 0.92, true);
            l.y += lead;
        };
        header(self);
        for (i, r) in t.rows.iter().enumerate() {
            if self.y + lead > BOTTOM {
                self.new_page();
                header(self);
            }
            self.row(r, &cols, &t.align, t.size, false);
            self.y += lead;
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
    fn row(&mut self, cells: &[String], cols: &[f32], align: &[Align], size: f32, bold: bool) {
        let mut x = MARGIN;
        let pad = 3.0;
        let y = self.y + size * 0.2;
        for (j, cell) in cells.iter().enumerate() {
            let w = cols.get(j).copied().unwrap_or(40.0);
            // Header cells shrink to fit (they are checked as text); body cells are cut with "…".
            let natural = self.m.width(cell, size, bold);
            let size = if bold && natural > w - 2.0 * pad {
                (size * (w - 2.0 * pad) / natural).max(size * 0.7)
            } else {
                size
            };
            let text = self.fit(cell, size, bold, w - 2.0 * pad);
            let tw = self.m.width(&text, size, bold);
            let tx = match align.get(j).copied().unwrap_or(Align::Left) {
                Align::Left => x + pad,
                Align::Right => x + w - pad - tw,
            };
            self.page().push(Item::Text {
                x: tx,
                y: y + size,
                size,
                bold,
                grey: false,
                text,
            });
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
