//! report.html: the same blocks as the PDF, figures as inline SVG, no external resources.

use crate::document::{Align, Block};
use crate::figures::Figure;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The whole page as one string.
pub fn write(title: &str, blocks: &[Block], figures: &[Figure]) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    h.push_str(&format!("<title>{}</title>\n", esc(title)));
    h.push_str(
        "<style>\nbody{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;color:#111;line-height:1.4}\n\
         table{border-collapse:collapse;margin:0.5rem 0 0.3rem;font-size:0.85rem}\n\
         th{background:#e8ecf2;text-align:left}\nth,td{padding:0.15rem 0.5rem}\ntd.r,th.r{text-align:right}\n\
         tr:last-child td{border-bottom:1px solid #999}\n.note{color:#555;font-size:0.8rem}\n\
         figure{margin:1.5rem 0}\nfigure svg{max-width:100%;height:auto}\nfigcaption{color:#444;font-size:0.85rem}\n\
         .hash{font-family:monospace;font-size:0.75rem}\n</style>\n</head>\n<body>\n",
    );
    for b in blocks {
        match b {
            Block::Title(t) => h.push_str(&format!("<h1>{}</h1>\n", esc(t))),
            Block::Heading(t) => h.push_str(&format!("<h2>{}</h2>\n", esc(t))),
            Block::Para(t) => h.push_str(&format!("<p>{}</p>\n", esc(t))),
            Block::Note(t) => h.push_str(&format!("<p class=\"note\">{}</p>\n", esc(t))),
            Block::PageBreak | Block::SoftBreak => {}
            Block::Table(t) => {
                let class = |j: usize| match t.align.get(j) {
                    Some(Align::Right) => " class=\"r\"",
                    _ => "",
                };
                h.push_str("<table>\n<thead><tr>");
                for (j, c) in t.header.iter().enumerate() {
                    h.push_str(&format!("<th{}>{}</th>", class(j), esc(c)));
                }
                h.push_str("</tr></thead>\n<tbody>\n");
                for r in &t.rows {
                    h.push_str("<tr>");
                    for (j, c) in r.iter().enumerate() {
                        let cls = if t.header.get(j).is_some_and(|x| x == "SHA-256") {
                            " class=\"hash\""
                        } else {
                            class(j)
                        };
                        h.push_str(&format!("<td{cls}>{}</td>", esc(c)));
                    }
                    h.push_str("</tr>\n");
                }
                h.push_str("</tbody>\n</table>\n");
            }
            Block::Figure(i) => {
                if let Some(f) = figures.get(*i) {
                    h.push_str(&format!("<figure id=\"{}\">\n", esc(&f.id)));
                    h.push_str(&f.svg);
                    h.push_str(&format!(
                        "\n<figcaption>{}</figcaption>\n</figure>\n",
                        esc(&f.caption)
                    ));
                }
            }
        }
    }
    h.push_str("</body>\n</html>\n");
    h
}
