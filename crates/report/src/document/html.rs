//! One self-contained HTML page.

use super::Block;
use std::fmt::Write as _;

/// Text with `&`, `<` and `>` as HTML entities.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The inline Markdown the documents use, as HTML: `code` spans, and **strong** spans
/// outside them (an unpaired marker is kept as it is).
fn inline(s: &str) -> String {
    let mut o = String::new();
    for (i, part) in escape(s).split('`').enumerate() {
        if i % 2 == 1 {
            let _ = write!(o, "<code>{part}</code>");
            continue;
        }
        let pieces: Vec<&str> = part.split("**").collect();
        let paired = pieces.len() % 2 == 1;
        for (j, piece) in pieces.iter().enumerate() {
            match (j % 2 == 1, paired) {
                (true, true) => {
                    let _ = write!(o, "<strong>{piece}</strong>");
                }
                (true, false) => {
                    o.push_str("**");
                    o.push_str(piece);
                }
                (false, _) => o.push_str(piece),
            }
        }
    }
    o
}

/// One self-contained HTML file: styles inline, every figure's SVG inline, no external
/// references of any kind.
pub fn html(blocks: &[Block], svg: &dyn Fn(&str) -> Option<String>) -> String {
    let mut out = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>supertwist report</title>\n<style>\n\
         body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#1a1a1a;line-height:1.45}\n\
         table{border-collapse:collapse;margin:1em 0;font-size:0.85em}\nth,td{border:1px solid #ccc;padding:0.25em 0.5em;text-align:left}\n\
         th{background:#f2f2f2}\nfigure{margin:1.5em 0}\nfigure svg{max-width:100%;height:auto}\nfigcaption{font-style:italic;font-size:0.9em}\n\
         code{background:#f4f4f4;padding:0 0.2em}\n</style>\n</head>\n<body>\n",
    );
    for b in blocks {
        match b {
            Block::Heading(l, t) => {
                let _ = writeln!(out, "<h{l}>{}</h{l}>", inline(t));
            }
            Block::Para(t) => {
                let _ = writeln!(out, "<p>{}</p>", inline(t));
            }
            Block::List(items) => {
                out.push_str("<ul>\n");
                for i in items {
                    let _ = writeln!(out, "<li>{}</li>", inline(i));
                }
                out.push_str("</ul>\n");
            }
            Block::Table(h, rows) => {
                out.push_str("<table>\n<tr>");
                for c in h {
                    let _ = write!(out, "<th>{}</th>", inline(c));
                }
                out.push_str("</tr>\n");
                for r in rows {
                    out.push_str("<tr>");
                    for c in r {
                        let _ = write!(out, "<td>{}</td>", inline(c));
                    }
                    out.push_str("</tr>\n");
                }
                out.push_str("</table>\n");
            }
            Block::Figure(name, caption) => {
                let body = svg(name).unwrap_or_default();
                // Inline SVG in HTML needs no namespace declaration, and without it the page
                // names no address at all.
                let body = body.find("<svg").map_or(String::new(), |i| {
                    body[i..].replace(" xmlns=\"http://www.w3.org/2000/svg\"", "")
                });
                let _ = writeln!(
                    out,
                    "<figure id=\"{name}\">\n{body}\n<figcaption>{}</figcaption>\n</figure>",
                    inline(caption)
                );
            }
        }
    }
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::inline;

    /// What the Markdown of a document means, the page shows: no `**` is printed.
    #[test]
    fn strong_and_code_spans_become_tags() {
        assert_eq!(
            inline("a **b** `c**d` <e>"),
            "a <strong>b</strong> <code>c**d</code> &lt;e&gt;"
        );
        assert_eq!(inline("odd ** one"), "odd ** one");
        assert_eq!(
            inline("**RBF-STA** tracks"),
            "<strong>RBF-STA</strong> tracks"
        );
    }
}
