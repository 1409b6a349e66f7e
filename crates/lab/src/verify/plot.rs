//! What a check measured, as curves: the evidence a verification report draws. It says what
//! each curve is (a measurement, a prediction of theory, a band), never how it looks; the
//! report layer chooses colours, strokes and sizes.

/// What a curve is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The `n`-th measured quantity of its plot.
    Measured(usize),
    /// What theory predicts (a slope, a bound).
    Theory,
    /// A band or threshold the measurement is held against.
    Band,
}

/// One named curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub name: String,
    /// `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// What it is.
    pub role: Role,
    /// One of the curves the plot is about (drawn heavier than the context).
    pub emphasis: bool,
    /// Each point is a measurement of its own (a marker at every point).
    pub markers: bool,
}

impl Curve {
    /// A curve through `points`.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>, role: Role) -> Self {
        Curve {
            name: name.into(),
            points,
            role,
            emphasis: false,
            markers: false,
        }
    }

    /// Emphasized.
    pub fn emphasized(self) -> Self {
        Curve {
            emphasis: true,
            ..self
        }
    }

    /// Emphasized, with a marker at every point.
    pub fn points(self) -> Self {
        Curve {
            markers: true,
            ..self.emphasized()
        }
    }
}

/// One set of axes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlotPanel {
    /// Above the axes.
    pub title: String,
    /// With unit.
    pub x_label: String,
    /// With unit.
    pub y_label: String,
    /// The curves.
    pub curves: Vec<Curve>,
    /// Fixed x range, else the data's.
    pub x_range: Option<(f64, f64)>,
    /// Logarithmic x.
    pub log_x: bool,
    /// Logarithmic y.
    pub log_y: bool,
    /// Categorical x: labels at x = 0, 1, …
    pub categories: Option<Vec<String>>,
}

/// A check's plot: panels, side by side when `columns` is 2.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// File stem of the figure.
    pub name: String,
    /// Caption.
    pub caption: String,
    /// The panels, row by row.
    pub panels: Vec<PlotPanel>,
    /// Panels per row.
    pub columns: usize,
}

impl Plot {
    /// A one-panel plot.
    pub fn single(name: impl Into<String>, caption: impl Into<String>, panel: PlotPanel) -> Self {
        Plot {
            name: name.into(),
            caption: caption.into(),
            panels: vec![panel],
            columns: 1,
        }
    }
}
