//! The content of each kind of result, as [`crate::document::Block`]s and
//! [`crate::figure::Figure`]s built from the engine's results alone.

pub mod compare;
pub mod paper;
pub mod run;
pub mod sensitivity;
pub mod study;
pub mod tune;
pub mod verify;

use crate::document::{Block, html, markdown};
use crate::figure::{self, Figure};
use std::path::Path;
use supertwist_lab::LabError;

/// A page of `blocks` in `dir`: `figs` rendered into `dir/figures` (SVG and PNG), the
/// Markdown as `markdown_name` and a self-contained `report.html`.
pub fn write_page(
    dir: &Path,
    markdown_name: &str,
    blocks: &[Block],
    figs: &[Figure],
) -> Result<(), LabError> {
    let fdir = dir.join("figures");
    std::fs::create_dir_all(&fdir).map_err(LabError::io(&fdir))?;
    for f in figs {
        figure::render(f, &fdir)?;
    }
    write_documents(dir, markdown_name, blocks)
}

/// `markdown_name` and `report.html` of `blocks`, the figures read from `dir/figures`.
pub(crate) fn write_documents(
    dir: &Path,
    markdown_name: &str,
    blocks: &[Block],
) -> Result<(), LabError> {
    let fdir = dir.join("figures");
    let md = dir.join(markdown_name);
    std::fs::write(&md, markdown(blocks)).map_err(LabError::io(&md))?;
    let page = html(blocks, &|name| {
        std::fs::read_to_string(fdir.join(format!("{name}.svg"))).ok()
    });
    let h = dir.join("report.html");
    std::fs::write(&h, page).map_err(LabError::io(&h))
}
