use crate::signal::Signal;
use supertwist_core::{
    Controller, ModelController, ModelState, Output, RbfController, RbfState, Sample,
};

/// Any controller of supertwist-core, with the neuron count chosen at run time.
#[derive(Clone, Debug, PartialEq)]
pub enum Law {
    /// `sta` or `smc` (model-based or model-free).
    Model(ModelController),
    /// `rbf-sta` or `rbf-smc`.
    Rbf(RbfController<Vec<f64>>),
    /// `open-loop`: a given torque signal; `slope` is the `k` of the logged `zeta`.
    OpenLoop {
        /// The torque.
        signal: Signal,
        /// Slope `k` (1/s) of the sliding variable reported for metrics.
        slope: f64,
    },
}

/// The state of a [`Law`] during a run.
#[derive(Clone, Debug, PartialEq)]
pub enum LawState {
    /// Of a model-based law.
    Model(ModelState),
    /// Of an RBF law.
    Rbf(RbfState<Vec<f64>>),
    /// Of an open-loop signal: where its sample look-up stands.
    OpenLoop(usize),
}

impl Law {
    /// `"sta"`, `"smc"`, `"rbf-sta"` or `"rbf-smc"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Law::Model(c) if c.switching().is_super_twisting() => "sta",
            Law::Model(_) => "smc",
            Law::Rbf(c) if c.switching().is_super_twisting() => "rbf-sta",
            Law::Rbf(_) => "rbf-smc",
            Law::OpenLoop { .. } => "open-loop",
        }
    }

    /// The state at `t = 0`.
    pub fn initial_state(&self) -> LawState {
        match self {
            Law::Model(c) => LawState::Model(c.initial_state()),
            Law::Rbf(c) => LawState::Rbf(c.initial_state()),
            Law::OpenLoop { .. } => LawState::OpenLoop(0),
        }
    }

    /// One sample at time `t` (see [`Controller::update`]), compiled where it is called: an
    /// RBF law's fused multiply-adds want a loop compiled for the processor's best
    /// instructions, as [`crate::simulate`]'s is (see [`RbfController::update_inline`]).
    #[inline(always)]
    pub fn update(&self, state: &mut LawState, s: &Sample, t: f64) -> Output {
        match (self, state) {
            (Law::Model(c), LawState::Model(st)) => c.update(st, s),
            (Law::Rbf(c), LawState::Rbf(st)) => c.update_inline(st, s),
            (Law::OpenLoop { signal, slope }, LawState::OpenLoop(cursor)) => {
                let (e, e_dot) = s.errors();
                Output {
                    u: signal.at(t, cursor),
                    e,
                    e_dot,
                    zeta: e_dot + slope * e,
                    ..Output::default()
                }
            }
            _ => unreachable!("a law is only ever run with its own state"),
        }
    }

    /// [`Law::update`] for a caller outside a dispatched loop (a controller stepped one sample
    /// at a time from Python or C): an RBF law's update runs in the processor's best vector
    /// instructions, dispatched per call; the numbers are the same either way.
    pub fn update_dispatched(&self, state: &mut LawState, s: &Sample, t: f64) -> Output {
        match (self, state) {
            (Law::Rbf(c), LawState::Rbf(st)) => Controller::update(c, st, s),
            (law, state) => law.update(state, s, t),
        }
    }

    /// The sliding slope `k` (1/s).
    pub fn slope(&self) -> f64 {
        match self {
            Law::Model(c) => c.slope(),
            Law::Rbf(c) => c.slope(),
            Law::OpenLoop { slope, .. } => *slope,
        }
    }
}

impl LawState {
    /// Every value finite and within `±limit`.
    #[inline(always)]
    pub fn is_bounded(&self, limit: f64) -> bool {
        match self {
            LawState::Model(s) => s.v.abs() <= limit,
            LawState::Rbf(s) => s.is_bounded(limit),
            LawState::OpenLoop(_) => true,
        }
    }

    /// The network, for RBF laws.
    pub fn network(&self) -> Option<&supertwist_core::Network<Vec<f64>>> {
        match self {
            LawState::Rbf(s) => Some(&s.net),
            LawState::Model(_) | LawState::OpenLoop(_) => None,
        }
    }
}
