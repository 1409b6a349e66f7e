//! The metrics of SPEC §5, computed from the true signals of one run.

use serde::{Deserialize, Serialize};
use supertwist_core::Real;

/// What the metrics are computed from: one value per logged sample, all true (not measured)
/// quantities except `u`, which is the torque as applied.
#[derive(Clone, Copy, Debug)]
pub struct Signals<'a, T = f64> {
    /// Sample time (s).
    pub ts: f64,
    /// `e_k = r_k - theta_k` (rad).
    pub e: &'a [T],
    /// `zeta_k = r_dot_k - theta_dot_k + k e_k` (rad/s).
    pub zeta: &'a [T],
    /// Applied torque (N·m).
    pub u: &'a [T],
    /// True motor rate (rad/s).
    pub theta_dot: &'a [T],
    /// `r_k - phi_k` (rad).
    pub link_error: &'a [T],
    /// Time since the start of the sample's reference segment (s).
    pub since_segment: &'a [f64],
    /// Reference segment index of each sample.
    pub segment: &'a [u64],
}

/// SPEC §5, in its order. Units: rad, s, N·m, J.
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

impl Metrics {
    /// Every key, in order, with its value.
    pub fn entries(&self) -> [(&'static str, f64); 16] {
        [
            ("ise", self.ise),
            ("mse", self.mse),
            ("iae", self.iae),
            ("itae", self.itae),
            ("control_effort", self.control_effort),
            ("mechanical_work", self.mechanical_work),
            ("link_ise", self.link_ise),
            ("rms_u", self.rms_u),
            ("max_abs_u", self.max_abs_u),
            ("control_variation", self.control_variation),
            ("chattering_amplitude", self.chattering_amplitude),
            ("chattering_rms", self.chattering_rms),
            ("switching_rate", self.switching_rate),
            ("steady_state_error_deg", self.steady_state_error_deg),
            (
                "max_steady_state_error_deg",
                self.max_steady_state_error_deg,
            ),
            ("sliding_sup", self.sliding_sup),
        ]
    }

    /// The metric keys, in order.
    pub const KEYS: [&'static str; 16] = [
        "ise",
        "mse",
        "iae",
        "itae",
        "control_effort",
        "mechanical_work",
        "link_ise",
        "rms_u",
        "max_abs_u",
        "control_variation",
        "chattering_amplitude",
        "chattering_rms",
        "switching_rate",
        "steady_state_error_deg",
        "max_steady_state_error_deg",
        "sliding_sup",
    ];

    /// The value of `key`.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.entries()
            .into_iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v)
    }

    /// The metrics of `values`, in the order of [`Metrics::KEYS`].
    pub fn from_values(v: [f64; 16]) -> Metrics {
        Metrics {
            ise: v[0],
            mse: v[1],
            iae: v[2],
            itae: v[3],
            control_effort: v[4],
            mechanical_work: v[5],
            link_ise: v[6],
            rms_u: v[7],
            max_abs_u: v[8],
            control_variation: v[9],
            chattering_amplitude: v[10],
            chattering_rms: v[11],
            switching_rate: v[12],
            steady_state_error_deg: v[13],
            max_steady_state_error_deg: v[14],
            sliding_sup: v[15],
        }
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
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// [`percentile`] of values in any order, by selection in O(n) instead of a sort; reorders
/// `values`. The same order statistics, so the same result.
pub fn percentile_of(values: &mut [f64], p: f64) -> f64 {
    let pos = p / 100.0 * (values.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let (_, at_lo, above) = values.select_nth_unstable_by(lo, f64::total_cmp);
    let at_lo = *at_lo;
    let at_hi = if hi == lo {
        at_lo
    } else {
        above
            .iter()
            .copied()
            .min_by(f64::total_cmp)
            .unwrap_or(at_lo)
    };
    at_lo + (at_hi - at_lo) * (pos - lo as f64)
}

/// Half-width `m` of the chattering filter's centered moving average: `round(0.01 / Ts)`.
pub fn smoothing_half_width(ts: f64) -> usize {
    (0.01 / ts).round() as usize
}

/// For each `k` of `window`, the mean of `u[k-m ..= k+m]` (cut to the signal), its terms
/// added in index order as `Iterator::sum` adds them. Built offset by offset over the whole
/// window, so that each pass is a plain vectorizable loop; the sums are the same.
/// Writes them into `sums`.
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

/// Computes every metric. The signals must be non-empty and of one length.
pub fn compute(s: &Signals) -> Metrics {
    compute_lanes(s)[0]
}

/// The metrics of every lane of `s`: of one run for `f64` signals, of a batch's runs for
/// [`supertwist_sim::LaneValues`] ones, each lane's computed as [`compute`] computes one
/// run's, to the bit. The signals must be non-empty and of one length.
pub fn compute_lanes<T: Real>(s: &Signals<T>) -> Vec<Metrics> {
    let n = s.e.len();
    debug_assert!(n > 0);
    let ts = s.ts;
    let duration = n as f64 * ts;
    let c = T::splat;
    // As `Iterator::sum`: from -0.0, in index order.
    fn sum<T: Real>(n: usize, f: impl Fn(usize) -> T) -> T {
        (0..n).fold(T::splat(-0.0), |acc, k| acc + f(k))
    }
    let ise = sum(n, |k| s.e[k] * s.e[k]);
    let iae = sum(n, |k| s.e[k].abs());
    let itae = sum(n, |k| c(s.since_segment[k]) * s.e[k].abs());
    let control_effort = sum(n, |k| s.u[k] * s.u[k]);
    let mechanical_work = sum(n, |k| (s.u[k] * s.theta_dot[k]).abs());
    let link_ise = sum(n, |k| s.link_error[k] * s.link_error[k]);
    let max_abs_u = s.u.iter().fold(c(0.0), |m, u| m.max(u.abs()));
    let variation =
        s.u.windows(2)
            .fold(c(-0.0), |acc, w| acc + (w[1] - w[0]).abs());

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
        for k in w.clone() {
            abs_e = abs_e + s.e[k].abs();
            max_e = max_e.max(s.e[k].abs());
            max_zeta = max_zeta.max(s.zeta[k].abs());
            if k > w.start {
                reversals = reversals + (s.zeta[k - 1].sign() * s.zeta[k].sign()).lt_flag(c(0.0));
            }
        }
        window_samples += w.len();
    }
    let squares = high_pass.iter().fold(c(-0.0), |acc, x| acc + *x * *x);
    let window_time = window_samples as f64 * ts;
    let mut lane = Vec::with_capacity(high_pass.len());
    (0..T::LANES)
        .map(|i| {
            lane.clear();
            lane.extend(high_pass.iter().map(|h| h.lane(i)));
            let top = percentile_of(&mut lane, 99.0);
            let chattering_amplitude = (top - percentile_of(&mut lane, 1.0)) / 2.0;
            let control_effort = control_effort.lane(i) * ts;
            let ise = ise.lane(i) * ts;
            Metrics {
                ise,
                mse: ise / duration,
                iae: iae.lane(i) * ts,
                itae: itae.lane(i) * ts,
                control_effort,
                mechanical_work: mechanical_work.lane(i) * ts,
                link_ise: link_ise.lane(i) * ts,
                rms_u: (control_effort / duration).sqrt(),
                max_abs_u: max_abs_u.lane(i),
                control_variation: variation.lane(i) / duration,
                chattering_amplitude,
                chattering_rms: (squares.lane(i) / high_pass.len() as f64).sqrt(),
                switching_rate: reversals.lane(i) / window_time,
                steady_state_error_deg: (abs_e.lane(i) / window_samples as f64).to_degrees(),
                max_steady_state_error_deg: max_e.lane(i).to_degrees(),
                sliding_sup: max_zeta.lane(i),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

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
                ts: self.ts,
                e: &self.e,
                zeta: &self.zeta,
                u: &self.u,
                theta_dot: &self.theta_dot,
                link_error: &self.link_error,
                since_segment: &self.since,
                segment: &self.segment,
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

    #[test]
    fn windows_are_second_halves_of_segments() {
        let seg = [0, 0, 0, 0, 0, 1, 1, 1, 2];
        assert_eq!(steady_state_windows(&seg), vec![2..5, 6..8, 8..9]);
    }

    #[test]
    fn percentile_interpolates_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(percentile(&v, 50.0), 3.0);
        for p in [0.0, 1.0, 33.3, 50.0, 99.0, 100.0] {
            let mut shuffled = [v[3], v[0], v[4], v[2], v[1]];
            assert_eq!(
                percentile_of(&mut shuffled, p),
                percentile(&v, p),
                "p = {p}"
            );
        }
        close(percentile(&v, 99.0), 4.0 + 6.0 * 0.96, 1e-12);
        close(percentile(&v, 1.0), 1.04, 1e-12);
    }
}
