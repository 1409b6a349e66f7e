//! The content of each kind of result, as [`crate::document::Block`]s and
//! [`crate::figure::Figure`]s built from the engine's results alone.

pub mod compare;
pub mod control;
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

/// The lateness histogram of a timed control run: how late each wake-up was, with its
/// median, 99th percentile and largest value marked.
pub fn lateness_figure(timing: &supertwist_lab::rig::Timing) -> crate::figure::Figure {
    use crate::figure::{Figure, PALETTE, Panel, Series};
    let s = &timing.summary;
    let top = s.max_us.max(1.0);
    let bins = 60;
    let width = top / bins as f64;
    let mut counts = vec![0u64; bins];
    for l in &timing.lateness_us {
        let i = ((l / width) as usize).min(bins - 1);
        counts[i] += 1;
    }
    // Counts on a log scale: a bar of one deadline still shows.
    let mut steps = vec![];
    for (i, c) in counts.iter().enumerate() {
        let y = (*c as f64).max(0.5);
        steps.push((i as f64 * width, y));
        steps.push(((i + 1) as f64 * width, y));
    }
    let peak = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 2.0;
    let mark = |name: &str, x: f64, color| {
        let mut m = Series::line(
            format!("{name} {x:.0} µs"),
            vec![(x, 0.5), (x, peak)],
            color,
        );
        m.width = 2;
        m
    };
    let mut deadlines = Series::line(
        format!(
            "{} deadlines, {} missed{}",
            s.deadlines,
            s.misses,
            if s.realtime { ", SCHED_FIFO" } else { "" }
        ),
        steps,
        PALETTE[0],
    );
    deadlines.width = 2;
    Figure::single(
        "lateness",
        format!(
            "How late the control loop woke for each deadline (every {} ms): median {:.0} µs, \
             99th percentile {:.0} µs, largest {:.0} µs; {} of {} answers missed their deadline.",
            s.ts * 1e3,
            s.p50_us,
            s.p99_us,
            s.max_us,
            s.misses,
            s.deadlines
        ),
        Panel {
            title: "Wake-up lateness".into(),
            x_label: "lateness (µs)".into(),
            y_label: "deadlines".into(),
            series: vec![
                deadlines,
                mark("median", s.p50_us, PALETTE[1]),
                mark("P99", s.p99_us, PALETTE[2]),
                mark("max", s.max_us, PALETTE[3]),
            ],
            x_range: Some((0.0, top * 1.02)),
            y_range: Some((0.5, peak)),
            log_y: true,
            ..Panel::default()
        },
    )
}
