//! The metrics of docs/spec.md §5, computed from the true signals of one run.

use serde::{Deserialize, Serialize};
use supertwist_core::Real;

/// A whole run's signals, for [`compute`]: one value per logged sample, all true (not
/// measured) quantities except `u`, which is the torque as applied.
#[derive(Clone, Copy, Debug)]
pub struct Signals<'a> {
    /// `ts`, `e`, `zeta`, `u` and the segments.
    pub logged: Logged<'a>,
    /// True motor rate (rad/s).
    pub theta_dot: &'a [f64],
    /// `r_k - phi_k` (rad).
    pub link_error: &'a [f64],
    /// Time since the start of the sample's reference segment (s).
    pub since_segment: &'a [f64],
}

/// docs/spec.md §5, in its order. Units: rad, s, N·m, J.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// `Σ e² Ts` (rad²·s).
    pub ise: f64,
    /// `ise / duration` (rad²).
    pub mse: f64,
    /// `Σ |e| Ts` (rad·s).
    pub iae: f64,
    /// `Σ τ |e| Ts`, `τ` since the segment's start (rad·s²).
    pub itae: f64,
    /// `Σ u² Ts` (N²m²s).
    pub control_effort: f64,
    /// `Σ |u theta_dot| Ts` (J).
    pub mechanical_work: f64,
    /// `Σ (r - phi)² Ts` (rad²·s).
    pub link_ise: f64,
    /// `sqrt(control_effort / duration)` (N·m).
    pub rms_u: f64,
    /// `max |u|` (N·m).
    pub max_abs_u: f64,
    /// `Σ_{k≥1} |u_k - u_{k-1}| / duration` (N·m/s).
    pub control_variation: f64,
    /// `(P99 - P1)/2` of the high-pass torque in the steady-state windows (N·m).
    pub chattering_amplitude: f64,
    /// RMS of the high-pass torque in the windows (N·m).
    pub chattering_rms: f64,
    /// Sign reversals of `zeta` per second in the windows (1/s).
    pub switching_rate: f64,
    /// Mean `|e|` in the windows (degrees).
    pub steady_state_error_deg: f64,
    /// Max `|e|` in the windows (degrees).
    pub max_steady_state_error_deg: f64,
    /// Max `|zeta|` in the windows (rad/s).
    pub sliding_sup: f64,
}

/// One of the metrics of docs/spec.md §5: the one list of their names, from which
/// [`Metrics::KEYS`], [`Metrics::entries`] and every selection of metrics are derived.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Metric {
    /// `Σ e² Ts` (rad²·s).
    Ise,
    /// `ise / duration` (rad²).
    Mse,
    /// `Σ |e| Ts` (rad·s).
    Iae,
    /// `Σ τ |e| Ts`, `τ` since the segment's start (rad·s²).
    Itae,
    /// `Σ u² Ts` (N²m²s).
    ControlEffort,
    /// `Σ |u theta_dot| Ts` (J).
    MechanicalWork,
    /// `Σ (r - phi)² Ts` (rad²·s).
    LinkIse,
    /// `sqrt(control_effort / duration)` (N·m).
    RmsU,
    /// `max |u|` (N·m).
    MaxAbsU,
    /// `Σ_{k≥1} |u_k - u_{k-1}| / duration` (N·m/s).
    ControlVariation,
    /// `(P99 - P1)/2` of the high-pass torque in the steady-state windows (N·m).
    ChatteringAmplitude,
    /// RMS of the high-pass torque in the windows (N·m).
    ChatteringRms,
    /// Sign reversals of `zeta` per second in the windows (1/s).
    SwitchingRate,
    /// Mean `|e|` in the windows (degrees).
    SteadyStateErrorDeg,
    /// Max `|e|` in the windows (degrees).
    MaxSteadyStateErrorDeg,
    /// Max `|zeta|` in the windows (rad/s).
    SlidingSup,
}

impl Metric {
    /// Every metric, in docs/spec.md §5's order.
    pub const ALL: [Metric; 16] = [
        Metric::Ise,
        Metric::Mse,
        Metric::Iae,
        Metric::Itae,
        Metric::ControlEffort,
        Metric::MechanicalWork,
        Metric::LinkIse,
        Metric::RmsU,
        Metric::MaxAbsU,
        Metric::ControlVariation,
        Metric::ChatteringAmplitude,
        Metric::ChatteringRms,
        Metric::SwitchingRate,
        Metric::SteadyStateErrorDeg,
        Metric::MaxSteadyStateErrorDeg,
        Metric::SlidingSup,
    ];

    /// Its name in `metrics.json`, the CSVs and scenario files.
    pub const fn name(self) -> &'static str {
        match self {
            Metric::Ise => "ise",
            Metric::Mse => "mse",
            Metric::Iae => "iae",
            Metric::Itae => "itae",
            Metric::ControlEffort => "control_effort",
            Metric::MechanicalWork => "mechanical_work",
            Metric::LinkIse => "link_ise",
            Metric::RmsU => "rms_u",
            Metric::MaxAbsU => "max_abs_u",
            Metric::ControlVariation => "control_variation",
            Metric::ChatteringAmplitude => "chattering_amplitude",
            Metric::ChatteringRms => "chattering_rms",
            Metric::SwitchingRate => "switching_rate",
            Metric::SteadyStateErrorDeg => "steady_state_error_deg",
            Metric::MaxSteadyStateErrorDeg => "max_steady_state_error_deg",
            Metric::SlidingSup => "sliding_sup",
        }
    }

    /// The metric named `name`.
    pub fn from_name(name: &str) -> Option<Metric> {
        Metric::ALL.into_iter().find(|m| m.name() == name)
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Metrics {
    /// The metric keys, in order.
    pub const KEYS: [&'static str; 16] = {
        let mut keys = [""; 16];
        let mut i = 0;
        while i < 16 {
            keys[i] = Metric::ALL[i].name();
            i += 1;
        }
        keys
    };

    /// The value of `metric`.
    pub fn value(&self, metric: Metric) -> f64 {
        match metric {
            Metric::Ise => self.ise,
            Metric::Mse => self.mse,
            Metric::Iae => self.iae,
            Metric::Itae => self.itae,
            Metric::ControlEffort => self.control_effort,
            Metric::MechanicalWork => self.mechanical_work,
            Metric::LinkIse => self.link_ise,
            Metric::RmsU => self.rms_u,
            Metric::MaxAbsU => self.max_abs_u,
            Metric::ControlVariation => self.control_variation,
            Metric::ChatteringAmplitude => self.chattering_amplitude,
            Metric::ChatteringRms => self.chattering_rms,
            Metric::SwitchingRate => self.switching_rate,
            Metric::SteadyStateErrorDeg => self.steady_state_error_deg,
            Metric::MaxSteadyStateErrorDeg => self.max_steady_state_error_deg,
            Metric::SlidingSup => self.sliding_sup,
        }
    }

    fn value_mut(&mut self, metric: Metric) -> &mut f64 {
        match metric {
            Metric::Ise => &mut self.ise,
            Metric::Mse => &mut self.mse,
            Metric::Iae => &mut self.iae,
            Metric::Itae => &mut self.itae,
            Metric::ControlEffort => &mut self.control_effort,
            Metric::MechanicalWork => &mut self.mechanical_work,
            Metric::LinkIse => &mut self.link_ise,
            Metric::RmsU => &mut self.rms_u,
            Metric::MaxAbsU => &mut self.max_abs_u,
            Metric::ControlVariation => &mut self.control_variation,
            Metric::ChatteringAmplitude => &mut self.chattering_amplitude,
            Metric::ChatteringRms => &mut self.chattering_rms,
            Metric::SwitchingRate => &mut self.switching_rate,
            Metric::SteadyStateErrorDeg => &mut self.steady_state_error_deg,
            Metric::MaxSteadyStateErrorDeg => &mut self.max_steady_state_error_deg,
            Metric::SlidingSup => &mut self.sliding_sup,
        }
    }

    /// Every key, in order, with its value.
    pub fn entries(&self) -> [(&'static str, f64); 16] {
        Metric::ALL.map(|m| (m.name(), self.value(m)))
    }

    /// The value of the metric named `key`.
    pub fn get(&self, key: &str) -> Option<f64> {
        Metric::from_name(key).map(|m| self.value(m))
    }

    /// The metrics of `values`, in the order of [`Metric::ALL`].
    pub fn from_values(values: [f64; 16]) -> Metrics {
        let mut m = Metrics::default();
        for (metric, v) in Metric::ALL.into_iter().zip(values) {
            *m.value_mut(metric) = v;
        }
        m
    }

    /// The mean of each metric over `runs`; `None` if there are none.
    pub fn mean(runs: &[Metrics]) -> Option<Metrics> {
        if runs.is_empty() {
            return None;
        }
        let mut sum = [0.0; 16];
        for m in runs {
            for (s, (_, v)) in sum.iter_mut().zip(m.entries()) {
                *s += v;
            }
        }
        Some(Metrics::from_values(sum.map(|s| s / runs.len() as f64)))
    }

    /// All values finite.
    pub fn is_finite(&self) -> bool {
        self.entries().iter().all(|(_, v)| v.is_finite())
    }
}

/// The steady-state windows: the second half of every reference segment, as sample ranges.
/// A segment of `n` samples starting at `a` gives `a + floor(n/2) .. a + n`.
pub fn steady_state_windows(segment: &[u64]) -> Vec<core::ops::Range<usize>> {
    let mut windows = Vec::new();
    let mut start = 0;
    for k in 1..=segment.len() {
        if k == segment.len() || segment[k] != segment[start] {
            let n = k - start;
            windows.push(start + n / 2..k);
            start = k;
        }
    }
    windows
}

/// Percentile `p` (0–100) by linear interpolation between order statistics (numpy's
/// default). `sorted` must be sorted and non-empty.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    let (lo, hi, w) = percentile_position(sorted.len(), p);
    sorted[lo] + (sorted[hi] - sorted[lo]) * w
}

/// Where percentile `p` of `n` values falls: the indices of the order statistics it
/// interpolates between, and the weight of the upper one.
fn percentile_position(n: usize, p: f64) -> (usize, usize, f64) {
    let pos = p / 100.0 * (n - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    (lo, hi, pos - lo as f64)
}

/// The bits of an `f64` as an integer in [`f64::total_cmp`]'s order (the transform
/// `total_cmp` makes); its own inverse.
#[inline(always)]
fn total_order_key(bits: i64) -> i64 {
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

/// The `k` smallest keys offered, in a max-heap of `k` whose top is kept at hand: a key below
/// it replaces it, so keys in no particular order cost about one comparison each when `k` is
/// small.
struct Smallest {
    k: usize,
    heap: std::collections::BinaryHeap<i64>,
    top: i64,
}

impl Smallest {
    fn new(k: usize) -> Self {
        Smallest {
            k,
            heap: std::collections::BinaryHeap::with_capacity(k),
            top: i64::MAX,
        }
    }

    #[inline(always)]
    fn offer(&mut self, key: i64) {
        if self.heap.len() < self.k {
            self.heap.push(key);
            if self.heap.len() == self.k {
                self.top = self.heap.peek().copied().unwrap_or(i64::MAX);
            }
        } else if key < self.top {
            if let Some(mut top) = self.heap.peek_mut() {
                *top = key;
            }
            self.top = self.heap.peek().copied().unwrap_or(i64::MAX);
        }
    }

    /// The `k` kept, largest first.
    fn descending(self) -> Vec<i64> {
        let mut kept = self.heap.into_sorted_vec();
        kept.reverse();
        kept
    }
}

/// The two tails of one run's values that [`percentile`] at `p_lo <= 50` and at `p_hi >= 50`
/// reads (under [`f64::total_cmp`]), kept as values are offered in any order.
struct Tails {
    /// Order statistics `lo_1` and `hi_1` of the low percentile, `lo_2` and `hi_2` of the high
    /// one, and their weights.
    low_at: (usize, usize, f64),
    high_at: (usize, usize, f64),
    /// The `hi_1 + 1` smallest keys, and the `n - lo_2` largest as the smallest of `!key`.
    low: Smallest,
    high: Smallest,
    /// A value above `below` and under `above` (compared as floats) enters neither tail: the
    /// largest key kept in the low tail and the smallest in the high one, NaN while a tail
    /// is not full (so that every value is offered then).
    below: f64,
    above: f64,
}

/// The value of a key in [`f64::total_cmp`]'s order.
#[inline(always)]
fn value_of(key: i64) -> f64 {
    f64::from_bits(total_order_key(key) as u64)
}

impl Tails {
    fn new(n: usize, p_lo: f64, p_hi: f64) -> Self {
        let low_at = percentile_position(n, p_lo);
        let high_at = percentile_position(n, p_hi);
        let mut tails = Tails {
            low_at,
            high_at,
            low: Smallest::new(low_at.1 + 1),
            high: Smallest::new(n - high_at.0),
            below: 0.0,
            above: 0.0,
        };
        tails.update_bounds();
        tails
    }

    fn update_bounds(&mut self) {
        self.below = value_of(self.low.top);
        self.above = value_of(!self.high.top);
    }

    /// Whether `v` certainly enters neither tail: strictly between the kept keys' values, so
    /// above the low tail's largest and under the high tail's smallest in `total_cmp` too
    /// (a NaN or a value equal to a bound is offered).
    #[inline(always)]
    fn passes_by(&self, v: f64) -> bool {
        v > self.below && v < self.above
    }

    #[inline(always)]
    fn offer(&mut self, v: f64) {
        let key = total_order_key(v.to_bits() as i64);
        self.low.offer(key);
        self.high.offer(!key);
        self.update_bounds();
    }

    /// The low and the high percentile.
    fn percentiles(self) -> (f64, f64) {
        let interpolate =
            |lo: i64, hi: i64, w: f64| value_of(lo) + (value_of(hi) - value_of(lo)) * w;
        let (lo_1, hi_1, w_1) = self.low_at;
        let (lo_2, hi_2, w_2) = self.high_at;
        // The low one: order statistics `lo_1` and `hi_1`, the last two of the `hi_1 + 1`
        // smallest.
        let low = self.low.descending();
        // `high` ascends: statistics `lo_2`, `lo_2 + 1`, ….
        let high: Vec<i64> = self.high.descending().into_iter().map(|k| !k).collect();
        let bottom = interpolate(low[hi_1 - lo_1], low[0], w_1);
        let top = interpolate(high[0], high[hi_2 - lo_2], w_2);
        (bottom, top)
    }
}

/// [`percentile`] at `p_lo <= 50` and at `p_hi >= 50` of each `wanted` lane of `values`, in
/// any order (`None` for the lanes not wanted): the same order statistics (under
/// [`f64::total_cmp`]), so the same results, from the two tails alone (for the chattering
/// amplitude's P1 and P99, the 1 % at each end), in one pass. A sample goes by at the cost of
/// two comparisons a lane when it enters no tail, as almost every sample does once the tails
/// are full.
fn tail_percentiles<T: Real, const N: usize>(
    values: &[T],
    p_lo: f64,
    p_hi: f64,
    wanted: [bool; N],
) -> [Option<(f64, f64)>; N] {
    let mut tails: [Option<Tails>; N] =
        core::array::from_fn(|i| wanted[i].then(|| Tails::new(values.len(), p_lo, p_hi)));
    // The lanes not wanted take every value as going by.
    let mut below = [f64::NEG_INFINITY; N];
    let mut above = [f64::INFINITY; N];
    for (i, t) in tails.iter().enumerate() {
        if let Some(t) = t {
            (below[i], above[i]) = (t.below, t.above);
        }
    }
    for x in values {
        if (0..N).all(|i| {
            let v = x.lane(i);
            v > below[i] && v < above[i]
        }) {
            continue;
        }
        for (i, t) in tails.iter_mut().enumerate() {
            if let Some(t) = t
                && !t.passes_by(x.lane(i))
            {
                t.offer(x.lane(i));
                (below[i], above[i]) = (t.below, t.above);
            }
        }
    }
    tails.map(|t| t.map(Tails::percentiles))
}

/// Half-width `m` of the chattering filter's centered moving average: `round(0.01 / Ts)`.
pub fn smoothing_half_width(ts: f64) -> usize {
    (0.01 / ts).round() as usize
}

/// For each `k` of `window`, the mean of `u[k-m ..= k+m]` (cut to the signal), its terms
/// added in index order as `Iterator::sum` adds them. Built offset by offset over the whole
/// window, so that each pass is a plain vectorizable loop; the sums are the same.
/// Writes them into `sums`.
#[inline(always)]
fn centered_means<T: Real>(u: &[T], window: core::ops::Range<usize>, m: usize, sums: &mut Vec<T>) {
    let n = u.len();
    let (a, b) = (window.start, window.end);
    sums.clear();
    sums.resize(b - a, T::splat(-0.0));
    for j in 0..=2 * m {
        // Term u[k + j - m] for every k of the window that has it.
        let k0 = a.max(m.saturating_sub(j));
        let k1 = b.min((n + m).saturating_sub(j));
        if k0 >= k1 {
            continue;
        }
        let from = k0 + j - m;
        for (acc, x) in sums[k0 - a..k1 - a]
            .iter_mut()
            .zip(&u[from..from + (k1 - k0)])
        {
            *acc = *acc + *x;
        }
    }
    for (k, acc) in (a..b).zip(sums.iter_mut()) {
        let (lo, hi) = (k.saturating_sub(m), (k + m).min(n - 1));
        *acc = *acc / T::splat((hi - lo + 1) as f64);
    }
}

/// Computes every metric from a whole run's signals, non-empty and of one length: the run's
/// sums taken in sample by sample, then [`compute_from`], as the simulator's recorders do.
pub fn compute(s: &Signals) -> Metrics {
    let l = &s.logged;
    let n = l.e.len();
    let (u, theta_dot, link_error) = (&l.u[..n], &s.theta_dot[..n], &s.link_error[..n]);
    let since = &s.since_segment[..n];
    let mut sums = RunSums::new();
    for k in 0..n {
        sums.add(l.e[k], u[k], theta_dot[k], link_error[k], since[k]);
    }
    let [m] = compute_from(&sums, l, [true]);
    m.expect("the one lane is wanted")
}

/// What the metrics need beyond a run's [`RunSums`]: the signals the steady-state windows
/// are computed from (the whole run's, as logged), in `T` (`f64` for one run, lanes for a
/// batch).
#[derive(Clone, Copy, Debug)]
pub struct Logged<'a, T = f64> {
    /// Sample time (s).
    pub ts: f64,
    /// `e_k = r_k - theta_k` (rad).
    pub e: &'a [T],
    /// `zeta_k = r_dot_k - theta_dot_k + k e_k` (rad/s).
    pub zeta: &'a [T],
    /// Applied torque (N·m).
    pub u: &'a [T],
    /// Reference segment index of each sample.
    pub segment: &'a [u64],
}

/// The sums of docs/spec.md §5 over a whole run, taken in sample by sample as it goes, each as
/// `Iterator::sum` adds (from -0.0, in index order): the same bits as from the logged signals,
/// with no log of `theta_dot` and `r - phi`, nor of the time into the segment. Independent
/// chains, so they overlap in the pipeline.
#[derive(Clone, Copy, Debug)]
pub struct RunSums<T> {
    ise: T,
    iae: T,
    itae: T,
    effort: T,
    work: T,
    link_ise: T,
    variation: T,
    max_abs_u: T,
    /// The last sample's `u`, once there is one.
    last_u: Option<T>,
}

impl<T: Real> Default for RunSums<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> RunSums<T> {
    /// No samples yet.
    pub fn new() -> Self {
        let zero = T::splat(-0.0);
        RunSums {
            ise: zero,
            iae: zero,
            itae: zero,
            effort: zero,
            work: zero,
            link_ise: zero,
            variation: zero,
            max_abs_u: T::splat(0.0),
            last_u: None,
        }
    }

    /// Takes in one sample: `e`, the applied `u`, the true `theta_dot`, `r - phi` and the
    /// time since the segment's start.
    #[inline(always)]
    pub fn add(&mut self, e: T, u: T, theta_dot: T, link_error: T, since: f64) {
        self.ise = self.ise + e * e;
        self.iae = self.iae + e.abs();
        self.itae = self.itae + T::splat(since) * e.abs();
        self.effort = self.effort + u * u;
        self.work = self.work + (u * theta_dot).abs();
        self.link_ise = self.link_ise + link_error * link_error;
        self.max_abs_u = self.max_abs_u.max(u.abs());
        if let Some(last) = self.last_u {
            self.variation = self.variation + (u - last).abs();
        }
        self.last_u = Some(u);
    }
}

/// The metrics of the `wanted` lanes (`None` for the others) from a run's [`RunSums`] and its
/// [`Logged`] signals, of one length, the samples the sums took in: each lane's as [`compute`]
/// gives them from its run's whole signals, to the bit. Compiled for each instruction set
/// and run on the best the processor has, as the simulator's loops are: a batch's four-lane
/// values are then whole vectors, not pairs.
pub fn compute_from<T: Real, const N: usize>(
    sums: &RunSums<T>,
    logged: &Logged<T>,
    wanted: [bool; N],
) -> [Option<Metrics>; N] {
    pulp::Arch::new().dispatch(Finish {
        sums,
        logged,
        wanted,
    })
}

/// [`compute_from`] as an operation for [`pulp::Arch::dispatch`].
struct Finish<'s, 'a, T, const N: usize> {
    sums: &'s RunSums<T>,
    logged: &'s Logged<'a, T>,
    wanted: [bool; N],
}

impl<T: Real, const N: usize> pulp::WithSimd for Finish<'_, '_, T, N> {
    type Output = [Option<Metrics>; N];

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        finish(self.sums, self.logged, self.wanted)
    }
}

/// The metrics from the run's sums and the windows' signals.
#[inline(always)]
fn finish<T: Real, const N: usize>(
    sums: &RunSums<T>,
    s: &Logged<T>,
    wanted: [bool; N],
) -> [Option<Metrics>; N] {
    assert_eq!(N, T::LANES, "one flag per lane");
    let n = s.e.len();
    debug_assert!(n > 0);
    let ts = s.ts;
    let duration = n as f64 * ts;
    let c = T::splat;
    let RunSums {
        ise,
        iae,
        itae,
        effort,
        work,
        link_ise,
        variation,
        max_abs_u,
        ..
    } = *sums;

    let windows = steady_state_windows(s.segment);
    let m = smoothing_half_width(ts);
    let mut high_pass = Vec::with_capacity(n / 2 + windows.len());
    let mut local_mean = Vec::with_capacity(n / 2 + 1);
    let (mut abs_e, mut max_e, mut max_zeta, mut reversals, mut window_samples) =
        (c(0.0), c(0.0), c(0.0), c(0.0), 0usize);
    for w in &windows {
        let first = high_pass.len();
        high_pass.extend(w.clone().map(|k| s.u[k]));
        centered_means(s.u, w.clone(), m, &mut local_mean);
        for (h, mean) in high_pass[first..].iter_mut().zip(&local_mean) {
            *h = *h - *mean;
        }
        let mut last_sign: Option<T> = None;
        for (e, zeta) in s.e[w.clone()].iter().zip(&s.zeta[w.clone()]) {
            let e = e.abs();
            abs_e = abs_e + e;
            max_e = max_e.max(e);
            max_zeta = max_zeta.max(zeta.abs());
            let sign = zeta.sign();
            if let Some(last) = last_sign {
                reversals = reversals + (last * sign).lt_flag(c(0.0));
            }
            last_sign = Some(sign);
        }
        window_samples += w.len();
    }
    let squares = high_pass.iter().fold(c(-0.0), |acc, x| acc + *x * *x);
    let window_time = window_samples as f64 * ts;
    let tails = tail_percentiles(&high_pass, 1.0, 99.0, wanted);
    core::array::from_fn(|i| {
        if !wanted[i] {
            return None;
        }
        let (bottom, top) = tails[i].expect("a wanted lane's tails");
        let control_effort = effort.lane(i) * ts;
        let ise = ise.lane(i) * ts;
        Some(Metrics {
            ise,
            mse: ise / duration,
            iae: iae.lane(i) * ts,
            itae: itae.lane(i) * ts,
            control_effort,
            mechanical_work: work.lane(i) * ts,
            link_ise: link_ise.lane(i) * ts,
            rms_u: (control_effort / duration).sqrt(),
            max_abs_u: max_abs_u.lane(i),
            control_variation: variation.lane(i) / duration,
            chattering_amplitude: (top - bottom) / 2.0,
            chattering_rms: (squares.lane(i) / high_pass.len() as f64).sqrt(),
            switching_rate: reversals.lane(i) / window_time,
            steady_state_error_deg: (abs_e.lane(i) / window_samples as f64).to_degrees(),
            max_steady_state_error_deg: max_e.lane(i).to_degrees(),
            sliding_sup: max_zeta.lane(i),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// `Metric::ALL` names every field of `Metrics` once, in the order serde writes them
    /// (which is `metrics.json`'s), and each name reads back the field it names.
    #[test]
    fn the_metric_list_matches_the_struct() {
        let values: [f64; 16] = std::array::from_fn(|i| i as f64 + 0.5);
        let m = Metrics::from_values(values);
        let json = serde_json::to_value(m).unwrap();
        let fields: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(fields, Metrics::KEYS);
        for (i, metric) in Metric::ALL.into_iter().enumerate() {
            assert_eq!(json[metric.name()], values[i], "{metric}");
            assert_eq!(m.get(metric.name()), Some(values[i]));
            assert_eq!(Metric::from_name(metric.name()), Some(metric));
        }
        assert_eq!(m.get("no_such_metric"), None);
    }

    struct Owned {
        ts: f64,
        e: Vec<f64>,
        zeta: Vec<f64>,
        u: Vec<f64>,
        theta_dot: Vec<f64>,
        link_error: Vec<f64>,
        since: Vec<f64>,
        segment: Vec<u64>,
    }

    impl Owned {
        /// `n` samples in segments of `per_segment`, everything zero.
        fn zeros(n: usize, per_segment: usize, ts: f64) -> Self {
            Owned {
                ts,
                e: vec![0.0; n],
                zeta: vec![0.0; n],
                u: vec![0.0; n],
                theta_dot: vec![0.0; n],
                link_error: vec![0.0; n],
                since: (0..n).map(|k| (k % per_segment) as f64 * ts).collect(),
                segment: (0..n).map(|k| (k / per_segment) as u64).collect(),
            }
        }
        fn metrics(&self) -> Metrics {
            compute(&Signals {
                logged: Logged {
                    ts: self.ts,
                    e: &self.e,
                    zeta: &self.zeta,
                    u: &self.u,
                    segment: &self.segment,
                },
                theta_dot: &self.theta_dot,
                link_error: &self.link_error,
                since_segment: &self.since,
            })
        }
    }

    fn close(have: f64, want: f64, rel: f64) {
        assert!(
            (have - want).abs() <= rel * want.abs().max(1e-300),
            "have {have} want {want}"
        );
    }

    #[test]
    fn constant_error_gives_known_integrals() {
        let ts = 1e-3;
        let mut s = Owned::zeros(4000, 1000, ts);
        s.e.fill(0.02);
        let m = s.metrics();
        close(m.ise, 0.02 * 0.02 * 4.0, 1e-12);
        close(m.mse, 0.0004, 1e-12);
        close(m.iae, 0.02 * 4.0, 1e-12);
        // Each 1 s segment: Σ τ |e| Ts = 0.02 * Ts² * Σ_{i<1000} i = 0.02 * 1e-6 * 499500.
        close(m.itae, 4.0 * 0.02 * 1e-6 * 499_500.0, 1e-12);
        close(m.steady_state_error_deg, 0.02f64.to_degrees(), 1e-12);
        close(m.max_steady_state_error_deg, 0.02f64.to_degrees(), 1e-12);
    }

    #[test]
    fn chattering_amplitude_of_a_sine_on_a_ramp() {
        // 0.3 sin(2π 100 t) on a slow ramp: the 21-sample average removes the ramp exactly
        // and passes almost none of a 10-sample-period sine; P99-P1 over two gives its amplitude
        // times the filter's gain at 100 Hz.
        let ts = 1e-3;
        let n = 10_000;
        let mut s = Owned::zeros(n, 5000, ts);
        for k in 0..n {
            let t = k as f64 * ts;
            s.u[k] = 0.5 * t + 0.3 * (2.0 * PI * 100.0 * t + 0.1).sin();
        }
        let m = s.metrics();
        // 21-point mean of a sine with period 10 samples: gain sin(21 π/10)/(21 sin(π/10)).
        let g = (21.0 * PI / 10.0).sin() / (21.0 * (PI / 10.0).sin());
        let amplitude = 0.3 * (1.0 - g);
        // The sine is sampled at ten phases; P99/P1 of those land within 3 % of the peaks.
        close(m.chattering_amplitude, amplitude, 0.03);
        close(m.chattering_rms, amplitude / 2f64.sqrt(), 0.01);
    }

    #[test]
    fn total_variation_effort_and_switching_of_a_square_torque() {
        let ts = 1e-3;
        let n = 2000;
        let mut s = Owned::zeros(n, 1000, ts);
        for k in 0..n {
            s.u[k] = if k % 2 == 0 { 1.0 } else { -1.0 };
            s.zeta[k] = s.u[k] * 0.01;
            s.theta_dot[k] = 2.0;
        }
        let m = s.metrics();
        close(m.control_variation, 2.0 * (n - 1) as f64 / 2.0, 1e-12);
        close(m.control_effort, 2.0, 1e-12);
        close(m.rms_u, 1.0, 1e-12);
        close(m.max_abs_u, 1.0, 0.0);
        close(m.mechanical_work, 4.0, 1e-12);
        // Windows: 500..1000 and 1500..2000, 499 reversals each, 0.5 s each.
        close(m.switching_rate, 998.0 / 1.0, 1e-12);
        close(m.sliding_sup, 0.01, 1e-12);
    }

    #[test]
    fn centered_means_are_the_plain_sums() {
        let u: Vec<f64> = (0..500)
            .map(|k| ((k * 7919) % 113) as f64 * 0.37 - 20.0)
            .collect();
        for (window, m) in [
            (0..500, 10),
            (0..3, 10),
            (480..500, 10),
            (100..300, 0),
            (7..9, 30),
        ] {
            let mut have = vec![];
            centered_means(&u, window.clone(), m, &mut have);
            for (k, h) in window.zip(have) {
                let (lo, hi) = (k.saturating_sub(m), (k + m).min(u.len() - 1));
                let want = u[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64;
                assert_eq!(h.to_bits(), want.to_bits(), "k {k} m {m}");
            }
        }
    }

    /// Four runs in lanes, their sums taken in sample by sample: each lane's metrics are
    /// those of its run alone from the whole signals, to the bit.
    #[test]
    fn lanes_and_streamed_sums_give_the_metrics_of_one_run() {
        use supertwist_core::Lanes;
        let ts = 1e-3;
        let runs: Vec<Owned> = (0..4)
            .map(|lane| {
                let mut s = Owned::zeros(3000, 700, ts);
                for k in 0..3000 {
                    let t = k as f64 * ts + lane as f64;
                    s.e[k] = 0.01 * (7.0 * t).sin() * (-t).exp();
                    s.zeta[k] = (31.0 * t).cos() - 0.2;
                    s.u[k] = (3.0 * t).sin() + 0.1 * (k % 3) as f64 * (lane as f64 - 1.5);
                    s.theta_dot[k] = (5.0 * t).cos();
                    s.link_error[k] = 0.02 * (2.0 * t).sin();
                }
                s
            })
            .collect();
        let lanes = |f: fn(&Owned) -> &Vec<f64>| -> Vec<Lanes<4>> {
            (0..3000)
                .map(|k| Lanes(core::array::from_fn(|i| f(&runs[i])[k])))
                .collect()
        };
        let (e, zeta, u) = (lanes(|s| &s.e), lanes(|s| &s.zeta), lanes(|s| &s.u));
        let mut sums = RunSums::new();
        for k in 0..3000 {
            let (theta_dot, link_error) = (
                Lanes(core::array::from_fn(|i| runs[i].theta_dot[k])),
                Lanes(core::array::from_fn(|i| runs[i].link_error[k])),
            );
            sums.add(e[k], u[k], theta_dot, link_error, runs[0].since[k]);
        }
        let logged = Logged {
            ts,
            e: &e,
            zeta: &zeta,
            u: &u,
            segment: &runs[0].segment,
        };
        let streamed = compute_from(&sums, &logged, [true, false, true, true]);
        assert_eq!(streamed[1], None, "a lane not wanted");
        for (i, run) in runs.iter().enumerate() {
            let alone = run.metrics();
            assert!(alone.chattering_amplitude > 0.0 && alone.switching_rate > 0.0);
            if let Some(m) = streamed[i] {
                for ((key, have), (_, want)) in m.entries().into_iter().zip(alone.entries()) {
                    assert_eq!(have.to_bits(), want.to_bits(), "lane {i} {key}");
                }
            }
        }
    }

    #[test]
    fn windows_are_second_halves_of_segments() {
        let seg = [0, 0, 0, 0, 0, 1, 1, 1, 2];
        assert_eq!(steady_state_windows(&seg), vec![2..5, 6..8, 8..9]);
    }

    #[test]
    fn percentile_interpolates_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(percentile(&v, 50.0), 3.0);
        close(percentile(&v, 99.0), 4.0 + 6.0 * 0.96, 1e-12);
        close(percentile(&v, 1.0), 1.04, 1e-12);
    }

    /// The percentiles from the tails alone are those of the sorted values, to the bit, for
    /// every size, with ties, signed zeros and values in any order, alone and in lanes.
    #[test]
    fn tail_percentiles_are_the_sorted_ones() {
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for n in (1..60).chain([99, 100, 101, 199, 1000, 10_001]) {
            let values: Vec<f64> = (0..n)
                .map(|_| match next() % 8 {
                    0 => 0.0,
                    1 => -0.0,
                    2 => 1.5,
                    _ => (next() % 2001) as f64 / 100.0 - 10.0,
                })
                .collect();
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            for (lo, hi) in [
                (1.0, 99.0),
                (0.0, 100.0),
                (25.0, 75.0),
                (50.0, 50.0),
                (3.3, 96.1),
            ] {
                let [Some((bottom, top))] = tail_percentiles(&values, lo, hi, [true]) else {
                    panic!("the one lane is wanted");
                };
                assert_eq!(
                    bottom.to_bits(),
                    percentile(&sorted, lo).to_bits(),
                    "n {n} p {lo}"
                );
                assert_eq!(
                    top.to_bits(),
                    percentile(&sorted, hi).to_bits(),
                    "n {n} p {hi}"
                );
            }
            // In lanes: the values, reversed, negated and rotated, each lane its own.
            let lanes: Vec<supertwist_core::Lanes<4>> = (0..n)
                .map(|k| {
                    supertwist_core::Lanes([
                        values[k],
                        values[n - 1 - k],
                        -values[k],
                        values[(k + n / 3) % n],
                    ])
                })
                .collect();
            let have = tail_percentiles(&lanes, 1.0, 99.0, [true, false, true, true]);
            assert!(have[1].is_none());
            for i in [0, 2, 3] {
                let mut sorted: Vec<f64> = lanes.iter().map(|l| l.0[i]).collect();
                sorted.sort_by(f64::total_cmp);
                let (bottom, top) = have[i].unwrap();
                assert_eq!(
                    bottom.to_bits(),
                    percentile(&sorted, 1.0).to_bits(),
                    "n {n} lane {i}"
                );
                assert_eq!(
                    top.to_bits(),
                    percentile(&sorted, 99.0).to_bits(),
                    "n {n} lane {i}"
                );
            }
        }
    }
}
