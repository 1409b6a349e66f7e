//! The figures of the sensitivity sweeps.

use super::paper::PAPER_KINDS;
use crate::figure::{Figure, PALETTE, Panel, Series};
use supertwist_lab::metrics::Metric;
use supertwist_lab::sensitivity::Sensitivity;

const SENSITIVITY_METRICS: [(Metric, &str); 3] = [
    (Metric::Mse, "MSE (rad^2)"),
    (Metric::ChatteringAmplitude, "chattering amplitude (N m)"),
    (Metric::ControlEffort, "control effort (N^2 m^2 s)"),
];

pub(crate) fn sensitivity_figures(s: &Sensitivity) -> Vec<Figure> {
    s.sweeps
        .iter()
        .map(|sweep| {
            let cats: Vec<String> = sweep.settings.iter().map(|s| s.label.clone()).collect();
            let mut panels = vec![];
            for j in [1usize, 2] {
                for (key, unit) in SENSITIVITY_METRICS {
                    let series = PAPER_KINDS
                        .iter()
                        .enumerate()
                        .map(|(i, (kind, label))| {
                            let pts = sweep
                                .settings
                                .iter()
                                .enumerate()
                                .filter_map(|(x, st)| {
                                    st.runs
                                        .iter()
                                        .find(|r| r.joint == j && r.controller == *kind)
                                        .and_then(|r| r.metrics.as_ref())
                                        .map(|m| m.value(key))
                                        .filter(|v| *v > 0.0)
                                        .map(|v| (x as f64, v))
                                })
                                .collect();
                            Series {
                                markers: true,
                                width: 2,
                                ..Series::line(*label, pts, PALETTE[i])
                            }
                        })
                        .collect();
                    panels.push(Panel {
                        title: format!("joint {j}: {}", key.name().replace('_', " ")),
                        x_label: sweep.title.to_lowercase(),
                        y_label: unit.into(),
                        series,
                        log_y: true,
                        categories: Some(cats.clone()),
                        ..Panel::default()
                    });
                }
            }
            Figure {
                name: format!("sensitivity_{}", sweep.key),
                caption: format!("{}: {} Missing points diverged.", sweep.title, sweep.why),
                panels,
                columns: 3,
                panel_size: (560, 400),
            }
        })
        .collect()
}
