//! `supertwist._native`: the lab and the controllers for Python. The package `supertwist`
//! (`python/supertwist/__init__.py`) wraps it in the API users see; this module keeps to what
//! needs Rust: opening scenarios, running the workflows with the interpreter released,
//! handing results over as NumPy arrays, and controllers and estimators that step one sample.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;
use supertwist_lab::metrics::Metric;
use supertwist_lab::run::RunResult;
use supertwist_lab::scenario::Scenario;
use supertwist_lab::sim::core::{Measured, Sample, VelocityEstimator};
use supertwist_lab::sim::{Refused, Stepped};
use supertwist_lab::study::StudyRow;
use supertwist_lab::verify::Effort;
use supertwist_lab::workflow::{self, Progress, RunOptions, StudyOptions, TuneOptions};
use supertwist_lab::{LabError, Source};

create_exception!(
    _native,
    ScenarioError,
    PyValueError,
    "A scenario or an argument that cannot run: the message is the command line's one line \
     (the file, the key path, what is allowed)."
);

create_exception!(
    _native,
    RefusedSample,
    PyValueError,
    "A sample a controller or an estimator refused: an input that is not a finite number, or \
     an update that diverges. Nothing changed: the state is as before the call."
);

/// A lab error as Python expects it: bad input a `ScenarioError` (a `ValueError`), a file
/// that cannot be read or written an `OSError`.
fn to_py(e: LabError) -> PyErr {
    if e.is_usage() {
        ScenarioError::new_err(e.to_string())
    } else {
        PyOSError::new_err(e.to_string())
    }
}

/// The scenario `scenario` names: a file, a built-in name, or (`toml` true) the text of one,
/// with `sets` applied.
fn source(scenario: &str, toml: bool, sets: Vec<String>) -> PyResult<Source> {
    if toml {
        Source::from_text(scenario.to_string(), "<dict>".into(), "dict".into(), &sets)
            .map_err(to_py)
    } else {
        Source::open(std::path::Path::new(scenario), &sets).map_err(to_py)
    }
}

/// A scenario given as JSON (a Python dict, dumped) as TOML text.
#[pyfunction]
fn dict_to_toml(json: &str) -> PyResult<String> {
    let value: toml::Value = serde_json::from_str(json).map_err(|e| {
        ScenarioError::new_err(format!(
            "<dict>: not a scenario: {e} (TOML has no None: leave the key out)"
        ))
    })?;
    toml::to_string(&value)
        .map_err(|e| ScenarioError::new_err(format!("<dict>: not a scenario: {e}")))
}

/// Runs `work` on its own thread while this one waits with the interpreter released,
/// printing a progress bar of `total` steps to stderr if `show`, and checking for Ctrl-C
/// every 50 ms: then `stop` turns true, the work ends at its next safe point, and
/// `KeyboardInterrupt` is raised.
fn supervise<T: Send>(
    py: Python<'_>,
    (total, show): (usize, bool),
    work: impl FnOnce(Progress) -> T + Send,
) -> PyResult<T> {
    let done = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let tick = || {
        done.fetch_add(1, Ordering::Relaxed);
    };
    let halt = || stop.load(Ordering::Relaxed);
    let mut interrupted = None;
    let finished = (Mutex::new(false), Condvar::new());
    let out = std::thread::scope(|s| {
        let worker = s.spawn(|| {
            // Says the work ended however it ends, a panic included, so the wait below
            // always returns.
            struct Ended<'a>(&'a (Mutex<bool>, Condvar));
            impl Drop for Ended<'_> {
                fn drop(&mut self) {
                    *self.0.0.lock().unwrap_or_else(|e| e.into_inner()) = true;
                    self.0.1.notify_all();
                }
            }
            let _ended = Ended(&finished);
            work(Progress {
                done: &tick,
                stop: &halt,
            })
        });
        // Wake when the work ends, or every 50 ms for the bar and for Ctrl-C.
        let ended = || {
            let flag = finished.0.lock().unwrap_or_else(|e| e.into_inner());
            let (flag, _) = finished
                .1
                .wait_timeout_while(flag, Duration::from_millis(50), |f| !*f)
                .unwrap_or_else(|e| e.into_inner());
            *flag
        };
        while !py.detach(ended) {
            if show {
                bar(done.load(Ordering::Relaxed), total);
            }
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.store(true, Ordering::Relaxed);
                interrupted = Some(e);
            }
        }
        py.detach(|| worker.join())
    });
    if show {
        bar(done.load(Ordering::Relaxed), total);
        eprintln!();
    }
    let out = out.map_err(|_| PyOSError::new_err("the work panicked"))?;
    match interrupted {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

fn bar(done: usize, total: usize) {
    let total = total.max(1);
    let width = 30;
    let filled = (done.min(total) * width) / total;
    eprint!(
        "\r[{}{}] {done}/{total}",
        "#".repeat(filled),
        " ".repeat(width - filled)
    );
}

/// The metrics of a run as a dict, `None` if it has none (it diverged).
fn metrics_dict<'py>(
    py: Python<'py>,
    m: Option<&supertwist_lab::Metrics>,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(m) = m else { return Ok(None) };
    let d = PyDict::new(py);
    for (k, v) in m.entries() {
        d.set_item(k, v)?;
    }
    Ok(Some(d))
}

/// One run's result: its joint, controller, outcome, metrics, diagnostics and, if kept,
/// every logged signal as an array.
fn run_dict<'py>(py: Python<'py>, r: RunResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("joint", r.joint)?;
    d.set_item("joint_name", &r.joint_name)?;
    d.set_item("controller", r.controller.name())?;
    d.set_item("label", &r.label)?;
    d.set_item("samples", r.outcome.samples)?;
    d.set_item("diverged", r.outcome.diverged)?;
    d.set_item("metrics", metrics_dict(py, r.metrics.as_ref())?)?;
    let diagnostics = match &r.diagnostics {
        Some(diag) => Some(json_to_py(py, &serde_json::to_value(diag).expect("plain"))?),
        None => None,
    };
    d.set_item("diagnostics", diagnostics)?;
    if let Some(rows) = r.trajectory {
        let signals = PyDict::new(py);
        let values: Vec<[f64; 15]> = rows.iter().map(supertwist_lab::Row::values).collect();
        for (i, name) in supertwist_lab::run::CSV_COLUMNS.iter().enumerate() {
            let column: Vec<f64> = values.iter().map(|v| v[i]).collect();
            signals.set_item(name, column.into_pyarray(py))?;
        }
        d.set_item("signals", signals)?;
    }
    if let Some(net) = r.network {
        // The adapting network, one in ten samples: `t`, then `w_j`, `b_j`, `c1_j`, `c2_j`.
        let names = supertwist_lab::run::NetworkLog::header(net.neurons);
        let width = names.len();
        let logged = PyDict::new(py);
        for (i, name) in names.iter().enumerate() {
            let column: Vec<f64> = net.data.iter().skip(i).step_by(width).copied().collect();
            logged.set_item(name, column.into_pyarray(py))?;
        }
        d.set_item("network", logged)?;
    }
    Ok(d)
}

/// A JSON value as the Python value `json.loads` would give.
fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any(),
            None => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// `supertwist.run`: see the package.
#[pyfunction]
#[pyo3(signature = (scenario, toml, sets, trajectories, sensitivity, threads, progress, out, force, precision))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    scenario: &str,
    toml: bool,
    sets: Vec<String>,
    trajectories: bool,
    sensitivity: bool,
    threads: usize,
    progress: bool,
    out: Option<std::path::PathBuf>,
    force: bool,
    precision: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    use supertwist_lab::PrecisionChoice;
    use supertwist_lab::results::folder::{Destination, Kind, Origin};
    let precision = match precision {
        None => None,
        Some("f64") => Some(PrecisionChoice::F64),
        Some("f32") => Some(PrecisionChoice::F32),
        Some("both") => Some(PrecisionChoice::Both),
        Some(other) => {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "precision must be \"f64\", \"f32\" or \"both\", got {other:?}"
            )));
        }
    };
    let src = source(scenario, toml, sets)?
        .with_precision(precision)
        .map_err(to_py)?;
    let plan = workflow::plan_run(
        &src,
        RunOptions {
            trajectories,
            sensitivity,
            threads,
        },
    )
    .map_err(to_py)?;
    // The folder is claimed before anything runs, as the command line claims it: a folder
    // supertwist did not write, or a result of another kind, is refused and left alone.
    let kind = if trajectories {
        Kind::Run
    } else {
        Kind::Metrics
    };
    let dest = match &out {
        Some(path) => Some(Destination::claim(path, Origin::of(kind, &src), force).map_err(to_py)?),
        None => None,
    };
    let total = plan.runs();
    let outcome = supervise(py, (total, progress), |p| plan.execute(p))?;
    if let Some(dest) = dest {
        let (spec, results) = (&src.spec, &outcome.results);
        let sens = outcome.sensitivity.as_ref();
        py.detach(|| {
            supertwist_report::folders::run(dest, spec, results, sens, trajectories, threads)
        })
        .map_err(to_py)?;
    }
    let d = PyDict::new(py);
    d.set_item("name", &src.spec.name)?;
    d.set_item("origin", &src.origin)?;
    d.set_item("scenario", scenario_text(&src.spec))?;
    d.set_item(
        "table",
        supertwist_report::terminal::metrics_table(&outcome.results),
    )?;
    let sens = match &outcome.sensitivity {
        Some(s) => Some(json_to_py(py, &serde_json::to_value(s).expect("plain"))?),
        None => None,
    };
    d.set_item("sensitivity", sens)?;
    let runs = PyList::empty(py);
    for r in outcome.results {
        runs.append(run_dict(py, r)?)?;
    }
    d.set_item("runs", runs)?;
    Ok(d)
}

fn scenario_text(s: &Scenario) -> String {
    toml::to_string(s).expect("a scenario serializes")
}

/// A study's rows as columns: arrays of numbers, lists of names, metrics masked where a run
/// diverged.
fn rows_dict<'py>(py: Python<'py>, rows: &[StudyRow]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&StudyRow) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    d.set_item(
        "run",
        rows.iter()
            .map(|r| r.run)
            .collect::<Vec<u64>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "joint",
        rows.iter()
            .map(|r| r.joint as u64)
            .collect::<Vec<u64>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "controller",
        rows.iter().map(|r| r.controller.name()).collect::<Vec<_>>(),
    )?;
    d.set_item(
        "label",
        rows.iter().map(|r| r.label.clone()).collect::<Vec<_>>(),
    )?;
    let variation: Vec<f64> = rows.iter().flat_map(|r| r.variation).collect();
    let variation: Bound<'py, PyArray2<f64>> =
        PyArray1::from_vec(py, variation).reshape([rows.len(), 5])?;
    d.set_item("variation", variation)?;
    d.set_item(
        "diverged",
        rows.iter()
            .map(|r| r.diverged_time.is_some())
            .collect::<Vec<bool>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "diverged_time",
        col(&|r| r.diverged_time.unwrap_or(0.0)).into_pyarray(py),
    )?;
    let metrics = PyDict::new(py);
    for m in Metric::ALL {
        metrics.set_item(
            m.name(),
            col(&|r| r.metrics.map_or(0.0, |x| x.value(m))).into_pyarray(py),
        )?;
    }
    d.set_item("metrics", metrics)?;
    Ok(d)
}

/// `supertwist.study`: see the package.
#[pyfunction]
#[pyo3(signature = (scenario, toml, sets, runs, seed, vertices, threads, progress))]
#[allow(clippy::too_many_arguments)]
fn study<'py>(
    py: Python<'py>,
    scenario: &str,
    toml: bool,
    sets: Vec<String>,
    runs: Option<u64>,
    seed: Option<u64>,
    vertices: bool,
    threads: usize,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let src = source(scenario, toml, sets)?;
    let plan = workflow::plan_study(
        &src,
        StudyOptions {
            runs,
            seed,
            vertices,
            shard: None,
            lanes: true,
            threads,
        },
        None,
    )
    .map_err(to_py)?;
    let total = plan.todo();
    let outcome = supervise(py, (total, progress), |p| plan.execute(p))?.map_err(to_py)?;
    let summary = supertwist_lab::study::summarize(outcome.meta.clone(), &outcome.rows);
    let d = PyDict::new(py);
    d.set_item("rows", rows_dict(py, &outcome.rows)?)?;
    d.set_item(
        "summary",
        json_to_py(py, &serde_json::to_value(&summary).expect("plain"))?,
    )?;
    d.set_item(
        "meta",
        json_to_py(py, &serde_json::to_value(&outcome.meta).expect("plain"))?,
    )?;
    d.set_item("complete", outcome.complete())?;
    Ok(d)
}

/// `supertwist.tune`: see the package.
#[pyfunction]
#[pyo3(signature = (scenario, toml, sets, budget, seed, threads, progress))]
#[allow(clippy::too_many_arguments)]
fn tune<'py>(
    py: Python<'py>,
    scenario: &str,
    toml: bool,
    sets: Vec<String>,
    budget: Option<u64>,
    seed: Option<u64>,
    threads: usize,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let src = source(scenario, toml, sets)?;
    let plan = workflow::plan_tune(
        &src,
        TuneOptions {
            budget,
            seed,
            threads,
        },
        None,
    )
    .map_err(to_py)?;
    let total = plan.evaluations();
    let result = supervise(py, (total, progress), |p| plan.execute(p))?.map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item(
        "result",
        json_to_py(py, &serde_json::to_value(&result).expect("plain"))?,
    )?;
    Ok(d)
}

/// `supertwist.compare`: see the package.
#[pyfunction]
#[pyo3(signature = (scenario, toml, sets, budget, seed, runs, threads, progress))]
#[allow(clippy::too_many_arguments)]
fn compare<'py>(
    py: Python<'py>,
    scenario: &str,
    toml: bool,
    sets: Vec<String>,
    budget: Option<u64>,
    seed: Option<u64>,
    runs: Option<u64>,
    threads: usize,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let src = source(scenario, toml, sets)?;
    let plan = workflow::plan_compare(
        &src,
        TuneOptions {
            budget,
            seed,
            threads,
        },
        runs,
    )
    .map_err(to_py)?;
    let total = plan.evaluations() + plan.study_runs() as usize;
    let outcome = supervise(py, (total, progress), |p| plan.execute(&src, p, p))?.map_err(to_py)?;
    let d = PyDict::new(py);
    let json = |v: serde_json::Value| json_to_py(py, &v);
    d.set_item(
        "tune",
        json(serde_json::to_value(&outcome.tune).expect("plain"))?,
    )?;
    d.set_item("tuned_scenario", &outcome.tuned_text)?;
    d.set_item("rows", rows_dict(py, &outcome.rows)?)?;
    d.set_item(
        "summary",
        json(serde_json::to_value(&outcome.summary).expect("plain"))?,
    )?;
    d.set_item(
        "comparison",
        json(serde_json::to_value(&outcome.comparison).expect("plain"))?,
    )?;
    Ok(d)
}

/// `supertwist.verify`: see the package.
#[pyfunction]
#[pyo3(signature = (quick, threads))]
fn verify<'py>(py: Python<'py>, quick: bool, threads: usize) -> PyResult<Bound<'py, PyList>> {
    let effort = if quick { Effort::Quick } else { Effort::Full };
    // The checks do not count their steps: no bar, but Ctrl-C still ends the wait.
    let checks =
        supervise(py, (0, false), |_| workflow::verify(effort, threads))?.map_err(to_py)?;
    let l = PyList::empty(py);
    for c in &checks {
        l.append(json_to_py(py, &serde_json::to_value(c).expect("plain"))?)?;
    }
    Ok(l)
}

/// One sample's input, in `step`'s argument order.
fn sample(r: f64, theta: f64, theta_dot: f64, phi: f64, r_dot: f64, r_ddot: f64) -> Sample {
    Sample {
        r,
        r_dot,
        r_ddot,
        y: Measured {
            theta,
            theta_dot,
            phi,
        },
    }
}

/// One controller of a scenario, stepped a sample at a time: the law and its state, with the
/// policy of [`Stepped`] for a sample it cannot use.
#[pyclass(module = "supertwist._native")]
struct Controller {
    stepped: Stepped,
}

/// A refused sample as Python sees it: `RefusedSample`, the state unchanged.
fn refused(r: Refused) -> PyErr {
    RefusedSample::new_err(r.to_string())
}

#[pymethods]
impl Controller {
    /// The first controller of the first joint of `scenario` (TOML text).
    #[new]
    fn new(scenario: &str) -> PyResult<Self> {
        let (law, ts) =
            supertwist_lab::run::build::first_controller(scenario, "<dict>").map_err(to_py)?;
        Ok(Controller {
            stepped: Stepped::new(law, ts),
        })
    }

    /// One sample: the torque `u` (N·m) for this sample's reference and measurements.
    /// `RefusedSample` for a non-finite input or an update that diverges, the state unchanged.
    #[pyo3(signature = (r, theta, theta_dot, phi, r_dot = 0.0, r_ddot = 0.0))]
    fn step(
        &mut self,
        r: f64,
        theta: f64,
        theta_dot: f64,
        phi: f64,
        r_dot: f64,
        r_ddot: f64,
    ) -> PyResult<f64> {
        let s = sample(r, theta, theta_dot, phi, r_dot, r_ddot);
        Ok(self.stepped.step(&s).map_err(refused)?.u)
    }

    /// The torque `step` would return for these inputs, without advancing the state (what a
    /// simulator that evaluates outputs more than once per sample calls).
    #[pyo3(signature = (r, theta, theta_dot, phi, r_dot = 0.0, r_ddot = 0.0))]
    fn peek(
        &mut self,
        r: f64,
        theta: f64,
        theta_dot: f64,
        phi: f64,
        r_dot: f64,
        r_ddot: f64,
    ) -> PyResult<f64> {
        let s = sample(r, theta, theta_dot, phi, r_dot, r_ddot);
        Ok(self.stepped.peek(&s).map_err(refused)?.u)
    }

    /// Back to the state at `t = 0`.
    fn reset(&mut self) {
        self.stepped.reset();
    }

    /// What the last `step` computed: `u`, `e`, `e_dot`, `zeta`, `f_hat`.
    #[getter]
    fn output<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let last = self.stepped.last();
        let d = PyDict::new(py);
        d.set_item("u", last.u)?;
        d.set_item("e", last.e)?;
        d.set_item("e_dot", last.e_dot)?;
        d.set_item("zeta", last.zeta)?;
        d.set_item("f_hat", last.f_hat)?;
        Ok(d)
    }

    /// The super-twisting integral `v` (0 for first-order laws).
    #[getter]
    fn v(&self) -> f64 {
        self.stepped.state().integral()
    }

    /// The network's weights, widths and centers (`None` without a network).
    #[getter]
    fn network<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(net) = self.stepped.state().network() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("weights", net.weights.clone().into_pyarray(py))?;
        d.set_item("widths", net.widths.clone().into_pyarray(py))?;
        let centers: Vec<f64> = net.centers.concat();
        let centers: Bound<'py, PyArray2<f64>> =
            PyArray1::from_vec(py, centers).reshape([2, net.weights.len()])?;
        d.set_item("centers", centers)?;
        Ok(Some(d))
    }

    /// The sample time (s).
    #[getter]
    fn ts(&self) -> f64 {
        self.stepped.ts()
    }

    /// The controller kind, as in scenario files.
    #[getter]
    fn kind(&self) -> &'static str {
        self.stepped.law().kind()
    }
}

/// A velocity estimator of the encoder model, stepped a sample at a time.
#[pyclass(module = "supertwist._native")]
struct Estimator {
    kind: EstimatorKind,
}

enum EstimatorKind {
    Filtered(
        supertwist_lab::sim::core::FilteredDifference,
        supertwist_lab::sim::core::FilteredDifferenceState,
    ),
    Levant(
        supertwist_lab::sim::core::Levant,
        supertwist_lab::sim::core::LevantState,
    ),
}

#[pymethods]
impl Estimator {
    /// `filtered-difference` with `parameter` its corner (Hz), or `levant` with `parameter`
    /// its Lipschitz constant (rad/s²), at sample time `ts` (s).
    #[new]
    fn new(kind: &str, parameter: f64, ts: f64) -> PyResult<Self> {
        use supertwist_lab::sim::core::{FilteredDifference, Levant};
        let err = |e: supertwist_lab::sim::core::ConfigError| ScenarioError::new_err(e.to_string());
        let kind = match kind {
            "filtered-difference" => {
                let f = FilteredDifference::try_new(parameter, ts).map_err(err)?;
                EstimatorKind::Filtered(f, f.initial_state())
            }
            "levant" => {
                let l = Levant::try_new(parameter, ts).map_err(err)?;
                EstimatorKind::Levant(l, l.initial_state())
            }
            other => {
                return Err(ScenarioError::new_err(format!(
                    "kind: must be 'filtered-difference' or 'levant', got '{other}'"
                )));
            }
        };
        Ok(Estimator { kind })
    }

    /// The rate estimate after the sample `y` (rad); `RefusedSample` for a `y` that is not
    /// finite, the state unchanged.
    fn update(&mut self, y: f64) -> PyResult<f64> {
        if !y.is_finite() {
            return Err(refused(Refused::NonFinite {
                input: "y",
                value: y,
            }));
        }
        Ok(match &mut self.kind {
            EstimatorKind::Filtered(f, s) => f.update(s, y),
            EstimatorKind::Levant(l, s) => l.update(s, y),
        })
    }

    /// Back to the state before the first sample.
    fn reset(&mut self) {
        match &mut self.kind {
            EstimatorKind::Filtered(f, s) => *s = f.initial_state(),
            EstimatorKind::Levant(l, s) => *s = l.initial_state(),
        }
    }
}

/// The built-in scenarios: `(name, description)`.
#[pyfunction]
fn scenarios() -> Vec<(String, String)> {
    supertwist_lab::BUILTINS
        .iter()
        .map(|b| {
            let s = supertwist_lab::builtin(b.name).expect("built-in scenarios parse");
            (b.name.to_string(), s.description)
        })
        .collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("RefusedSample", m.py().get_type::<RefusedSample>())?;
    m.add_function(wrap_pyfunction!(dict_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(study, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_class::<Controller>()?;
    m.add_class::<Estimator>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
