//! The page of a controller run against a plant (`supertwist control`): how it ran, the
//! link, and for a timed run the lateness table and histogram.

use crate::document::Block;
use std::path::Path;
use supertwist_lab::LabError;
use supertwist_lab::rig::Controlled;

/// `report.md` and `report.html` of a control run, with its lateness figure if timed.
pub fn write(dir: &Path, c: &Controlled, mode: &str, plant: &str) -> Result<(), LabError> {
    let r = &c.result;
    let mut blocks = vec![
        Block::Heading(
            1,
            format!(
                "{}, joint {}, against the plant at {plant}",
                r.label, r.joint
            ),
        ),
        Block::Para(format!(
            "Mode: {mode}. Samples: {}. {}",
            r.outcome.samples,
            match (&c.stopped, r.outcome.diverged) {
                (Some(why), _) =>
                    format!("Stopped before its end, so this result is partial: {why}."),
                (None, Some(t)) => format!("The run diverged at t = {t} s."),
                (None, None) => "The run is complete.".to_string(),
            }
        )),
    ];
    let l = &c.link;
    blocks.push(Block::Heading(2, "The link".into()));
    blocks.push(Block::Table(
        vec![
            "requests sent".into(),
            "retries".into(),
            "stale answers".into(),
            "corrupt".into(),
            "foreign".into(),
        ],
        vec![vec![
            l.sent.to_string(),
            l.retries.to_string(),
            l.stale.to_string(),
            l.corrupt.to_string(),
            l.foreign.to_string(),
        ]],
    ));
    let mut figs = vec![];
    if let Some(t) = &c.timing {
        let s = &t.summary;
        blocks.push(Block::Heading(2, "Lateness of the deadlines".into()));
        let us = |x: f64| format!("{x:.0} µs");
        blocks.push(Block::Table(
            vec![
                "deadlines".into(),
                "missed".into(),
                "median".into(),
                "P90".into(),
                "P99".into(),
                "P99.9".into(),
                "max".into(),
                "round trip median".into(),
                "round trip P99".into(),
                "SCHED_FIFO".into(),
            ],
            vec![vec![
                s.deadlines.to_string(),
                s.misses.to_string(),
                us(s.p50_us),
                us(s.p90_us),
                us(s.p99_us),
                us(s.p999_us),
                us(s.max_us),
                us(s.round_trip_p50_us),
                us(s.round_trip_p99_us),
                if s.realtime { "yes" } else { "no" }.into(),
            ]],
        ));
        let fig = super::lateness_figure(t);
        blocks.push(Block::Figure(fig.name.clone(), fig.caption.clone()));
        figs.push(fig);
    }
    super::write_page(dir, "report.md", &blocks, &figs)
}
