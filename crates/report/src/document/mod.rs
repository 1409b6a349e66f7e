//! The document model of every page: headings, paragraphs, lists, tables and figures, each
//! rendered to Markdown ([`markdown`]) and to one self-contained HTML file ([`html`]).

mod html;
mod markdown;

pub use html::html;
pub use markdown::markdown;

/// A piece of the report, rendered to both Markdown and HTML.
#[derive(Clone, Debug)]
pub enum Block {
    /// Heading of a level (1–3).
    Heading(u8, String),
    /// A paragraph.
    Para(String),
    /// A bullet list.
    List(Vec<String>),
    /// A table: header and rows.
    Table(Vec<String>, Vec<Vec<String>>),
    /// A figure by name, with caption.
    Figure(String, String),
}
