//! The verification page: a section per group of checks, each check's plot drawn as a figure.

use crate::document::Block;
use crate::figure::{Figure, INK, PALETTE, Panel, Series};
use std::path::Path;
use supertwist_lab::LabError;
use supertwist_lab::verify::plot::{Plot, Role};
use supertwist_lab::verify::{Check, Status};

/// The figures, `report.md` and `report.html` of the checks, into `dir`.
pub fn write(dir: &Path, checks: &[Check]) -> Result<(), LabError> {
    let figs: Vec<Figure> = checks
        .iter()
        .filter_map(|c| c.figure.as_ref())
        .map(figure)
        .collect();
    super::write_page(dir, "report.md", &document(checks), &figs)
}

/// A check's plot as a figure: measurements in the palette's colours, what theory predicts
/// in ink, bands in grey; emphasized curves twice as heavy.
pub fn figure(plot: &Plot) -> Figure {
    let panels = plot
        .panels
        .iter()
        .map(|p| Panel {
            title: p.title.clone(),
            x_label: p.x_label.clone(),
            y_label: p.y_label.clone(),
            series: p
                .curves
                .iter()
                .map(|c| Series {
                    width: if c.emphasis { 2 } else { 1 },
                    markers: c.markers,
                    ..Series::line(
                        c.name.clone(),
                        c.points.clone(),
                        match c.role {
                            Role::Measured(i) => PALETTE[i % PALETTE.len()],
                            Role::Theory => INK,
                            Role::Band => PALETTE[6],
                        },
                    )
                })
                .collect(),
            x_range: p.x_range,
            log_x: p.log_x,
            log_y: p.log_y,
            categories: p.categories.clone(),
            ..Panel::default()
        })
        .collect::<Vec<_>>();
    let panel_size = match (plot.columns, panels.len()) {
        (2, _) => (620, 440),
        (_, 1) => (1000, 480),
        _ => (1000, 420),
    };
    Figure {
        name: plot.name.clone(),
        caption: plot.caption.clone(),
        panels,
        columns: plot.columns,
        panel_size,
    }
}

const GROUPS: [(&str, &str); 6] = [
    (
        "Sliding accuracy",
        "Levant (1993, 2007): sampled at Ts, super-twisting keeps the sliding variable within O(Ts²), first-order SMC only within O(Ts). A double integrator (second-order, c = s = 0) disturbed by sin t, model-based laws, the plant integrated with 20 RK4 substeps.",
    ),
    (
        "Finite-time convergence of the STA",
        "For x1' = -k1 |x1|^½ sign x1 + x2, x2' = -k2 sign x1, Moreno and Osorio's V = xi^T P xi, xi = [|x1|^½ sign x1, x2], decreases along trajectories and bounds the convergence time by 2 sqrt(V(0))/gamma; the algorithm is homogeneous, so scaling (x1, x2) by (kappa², kappa) scales time by kappa. Measured on the sampled closed loop (the zeta subsystem of model-based STA on a double integrator).",
    ),
    (
        "The Levant differentiator",
        "Levant (1998, 2003): with sampling step tau the first-order differentiator's errors are O(tau²) for z0 and O(tau) for z1; with noise bounded by epsilon the derivative's error grows as epsilon^½.",
    ),
    (
        "The plant",
        "The corrected flexible joint oscillates freely at omega² = Ks (1/Jm + 1/Jl), conserves energy without damping and input, and RK4 converges to the matrix exponential with order 4.",
    ),
    (
        "Parameter drift of the adaptive laws",
        "The paper's laws have no leakage or projection beyond our width floor; over a long run with a random disturbance their parameters can drift. With leakage sigma > 0 the Euler weight law contracts, so |W| can never exceed max(|W(0)|, sqrt(J) sup|zeta| / (eta_w sigma)): checked over every sample.",
    ),
    (
        "The paper's convergence-time bound (4.23)",
        "T <= 4 V(0)^¼ / (lambda1 2^¾) after each jump, with V(0) = ½ zeta(0)², the part of V that is known; the parameter-error part N(0) only enlarges the bound.",
    ),
];

/// The verification report's blocks.
pub fn document(checks: &[Check]) -> Vec<Block> {
    let fails = checks.iter().filter(|c| c.status == Status::Fail).count();
    let passes = checks.iter().filter(|c| c.status == Status::Pass).count();
    let mut b = vec![
        Block::Heading(1, "supertwist verification".into()),
        Block::Para(format!(
            "The simulator held against what sliding-mode theory proves: {passes} checks pass, {fails} fail, {} are reported \
             without a prediction to fail. `supertwist verify` made this report; the integration tests run the same checks \
             on shorter runs.",
            checks.len() - passes - fails
        )),
    ];
    for (g, (title, text)) in GROUPS.iter().enumerate() {
        let group: Vec<&Check> = checks
            .iter()
            .filter(|c| c.group as usize == g + 1)
            .collect();
        b.push(Block::Heading(2, format!("{}. {title}", g + 1)));
        b.push(Block::Para(text.to_string()));
        b.push(Block::Table(
            ["check", "measured", "expected", "result", "note"]
                .map(String::from)
                .to_vec(),
            group
                .iter()
                .map(|c| {
                    vec![
                        c.name.clone(),
                        c.measured.clone(),
                        c.expected.clone(),
                        format!("{:?}", c.status).to_lowercase(),
                        c.detail.clone(),
                    ]
                })
                .collect(),
        ));
        for c in group {
            if let Some(f) = &c.figure {
                b.push(Block::Figure(f.name.clone(), f.caption.clone()));
            }
        }
    }
    b
}
