//! Markdown, with figures as `figures/NAME.png`.

use super::Block;
use std::fmt::Write as _;

/// Markdown, with figures as `figures/NAME.png`.
pub fn markdown(blocks: &[Block]) -> String {
    let mut out = String::new();
    for b in blocks {
        match b {
            Block::Heading(l, t) => {
                let _ = writeln!(out, "{} {t}\n", "#".repeat(*l as usize));
            }
            Block::Para(t) => {
                let _ = writeln!(out, "{t}\n");
            }
            Block::List(items) => {
                for i in items {
                    let _ = writeln!(out, "- {i}");
                }
                out.push('\n');
            }
            Block::Table(h, rows) => {
                let cell = |s: &str| s.replace('|', "\\|");
                let h: Vec<String> = h.iter().map(|c| cell(c)).collect();
                let _ = writeln!(out, "| {} |", h.join(" | "));
                let _ = writeln!(out, "|{}|", vec!["---"; h.len()].join("|"));
                for r in rows {
                    let r: Vec<String> = r.iter().map(|c| cell(c)).collect();
                    let _ = writeln!(out, "| {} |", r.join(" | "));
                }
                out.push('\n');
            }
            Block::Figure(name, caption) => {
                let _ = writeln!(
                    out,
                    "![{name}](figures/{name}.png)\n\n*{caption}* ([SVG](figures/{name}.svg))\n"
                );
            }
        }
    }
    out
}
