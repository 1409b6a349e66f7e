//! CMA-ES (Hansen's covariance matrix adaptation evolution strategy) on the unit cube, with
//! IPOP restarts: the derivative-free optimizer of `supertwist tune`.
//!
//! The search runs in `[0, 1]^n`; the caller maps each coordinate to its parameter (linearly
//! or on a log scale). A sample outside the cube is evaluated at its projection onto the cube
//! (so an optimum on a bound is reached exactly) and ranked by that cost plus a penalty on
//! its squared distance to the cube, which keeps the distribution from drifting out
//! (Hansen's `BoundPenalty`, its weight set per generation from the spread of the costs).
//! The strategy parameters are the defaults of Hansen, "The CMA Evolution Strategy: A
//! Tutorial" (2016), Table 1.
//!
//! Deterministic: every random number comes from the generator the caller passes, and the
//! candidates of a generation are evaluated as one batch, so the caller may evaluate them in
//! parallel without changing any result.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal, Uniform};

/// One evaluated candidate.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// Where it was evaluated, in the unit cube.
    pub x: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// Generation (0: the start point).
    pub generation: usize,
    /// Restart it belongs to (0: the first run).
    pub restart: usize,
}

/// Settings.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Cost evaluations in all (the start point included).
    pub budget: usize,
    /// Candidates per generation of the first run (default `4 + floor(3 ln n)`).
    pub population: Option<usize>,
    /// Initial step size in the unit cube.
    pub initial_step: f64,
    /// A run restarts (with twice the population) when every axis of the search
    /// distribution is shorter than this.
    pub tol_x: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            budget: 200,
            population: None,
            initial_step: 0.3,
            tol_x: 1e-7,
        }
    }
}

/// The state of one CMA-ES run.
struct Strategy {
    n: usize,
    lambda: usize,
    weights: Vec<f64>,
    mueff: f64,
    cc: f64,
    cs: f64,
    c1: f64,
    cmu: f64,
    damps: f64,
    chi_n: f64,
    mean: DVector<f64>,
    sigma: f64,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    pc: DVector<f64>,
    ps: DVector<f64>,
    generation: usize,
}

impl Strategy {
    fn new(mean: DVector<f64>, sigma: f64, lambda: usize) -> Self {
        let n = mean.len();
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
            .collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Strategy {
            n,
            lambda,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
            mean,
            sigma,
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            pc: DVector::zeros(n),
            ps: DVector::zeros(n),
            generation: 0,
        }
    }

    /// `lambda` samples `m + sigma B D z`.
    fn ask(&self, rng: &mut impl Rng) -> Vec<DVector<f64>> {
        (0..self.lambda)
            .map(|_| {
                let z = DVector::from_fn(self.n, |_, _| StandardNormal.sample(rng));
                let y = &self.b * z.component_mul(&self.d);
                &self.mean + y * self.sigma
            })
            .collect()
    }

    /// Updates the distribution from the samples, best first.
    fn tell(&mut self, ranked: &[&DVector<f64>]) {
        let n = self.n as f64;
        let old = self.mean.clone();
        let mut mean = DVector::zeros(self.n);
        for (w, x) in self.weights.iter().zip(ranked) {
            mean += *x * *w;
        }
        let y_w = (&mean - &old) / self.sigma;
        // C^{-1/2} y_w = B D^{-1} B^T y_w.
        let inv_sqrt = &self.b * (self.b.transpose() * &y_w).component_div(&self.d);
        self.ps =
            &self.ps * (1.0 - self.cs) + inv_sqrt * (self.cs * (2.0 - self.cs) * self.mueff).sqrt();
        let g = (self.generation + 1) as i32;
        let ps_norm = self.ps.norm() / (1.0 - (1.0 - self.cs).powi(2 * g)).sqrt();
        let hsig = ps_norm / self.chi_n < 1.4 + 2.0 / (n + 1.0);
        let h = if hsig { 1.0 } else { 0.0 };
        self.pc = &self.pc * (1.0 - self.cc)
            + &y_w * (h * (self.cc * (2.0 - self.cc) * self.mueff).sqrt());
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (w, x) in self.weights.iter().zip(ranked) {
            let y = (*x - &old) / self.sigma;
            rank_mu += &y * y.transpose() * *w;
        }
        let c_old = self.c.clone();
        self.c = &c_old * (1.0 - self.c1 - self.cmu)
            + (&self.pc * self.pc.transpose() + &c_old * ((1.0 - h) * self.cc * (2.0 - self.cc)))
                * self.c1
            + rank_mu * self.cmu;
        // Exactly symmetric, so the eigenvectors are orthonormal.
        self.c = (&self.c + self.c.transpose()) * 0.5;
        self.sigma *= ((self.cs / self.damps) * (self.ps.norm() / self.chi_n - 1.0)).exp();
        // The cube is the whole space: a step longer than it explores nothing new.
        self.sigma = self.sigma.min(1.0);
        let eig = SymmetricEigen::new(self.c.clone());
        self.b = eig.eigenvectors;
        self.d = eig.eigenvalues.map(|v| v.max(1e-300).sqrt());
        self.mean = mean;
        self.generation += 1;
    }

    /// Whether the distribution has shrunk below `tol` on every axis, or degenerated.
    fn converged(&self, tol: f64) -> bool {
        let longest = self.d.max() * self.sigma;
        let condition = self.d.max() / self.d.min();
        longest < tol || condition.is_nan() || condition >= 1e7 || !self.sigma.is_finite()
    }
}

/// Minimizes `cost` over the unit cube from `start`, within the budget. `cost` receives a
/// generation's candidates at once (already projected onto the cube) and returns their
/// costs in order; it may evaluate them in parallel. Returns every trial, in order of
/// evaluation; the first is `start` itself.
pub fn minimize(
    start: &[f64],
    settings: &Settings,
    rng: &mut impl Rng,
    cost: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>,
) -> Vec<Trial> {
    let n = start.len();
    let start: Vec<f64> = start.iter().map(|v| v.clamp(0.0, 1.0)).collect();
    let mut trials = Vec::with_capacity(settings.budget);
    if settings.budget == 0 {
        return trials;
    }
    let c0 = cost(std::slice::from_ref(&start));
    trials.push(Trial {
        x: start.clone(),
        cost: c0[0],
        generation: 0,
        restart: 0,
    });
    if n == 0 {
        return trials;
    }
    let base_lambda = settings
        .population
        .unwrap_or(4 + (3.0 * (n as f64).ln()).floor() as usize)
        .max(2);
    let mut restart = 0;
    let mut generation = 0;
    let mut strategy = Strategy::new(DVector::from_vec(start), settings.initial_step, base_lambda);
    while trials.len() < settings.budget {
        let left = settings.budget - trials.len();
        let samples = strategy.ask(rng);
        let projected: Vec<Vec<f64>> = samples
            .iter()
            .take(left)
            .map(|x| x.iter().map(|v| v.clamp(0.0, 1.0)).collect())
            .collect();
        let costs = cost(&projected);
        generation += 1;
        for (x, &c) in projected.iter().zip(&costs) {
            trials.push(Trial {
                x: x.clone(),
                cost: c,
                generation,
                restart,
            });
        }
        if projected.len() < samples.len() {
            break;
        }
        // Ranked by cost plus a penalty on the squared distance to the cube, weighted as in
        // Hansen's cma (`BoundPenalty`): twice the spread of the generation's costs per
        // unit of the distribution's mean variance. Without it, samples outside share their
        // projection's cost and the mean drifts out of the cube.
        let outside = |x: &DVector<f64>| {
            x.iter()
                .map(|v| (v - v.clamp(0.0, 1.0)).powi(2))
                .sum::<f64>()
        };
        let mut sorted = costs.clone();
        sorted.sort_by(f64::total_cmp);
        let spread =
            crate::metrics::percentile(&sorted, 75.0) - crate::metrics::percentile(&sorted, 25.0);
        let variance = strategy.sigma.powi(2) * strategy.c.trace() / n as f64;
        let gamma = if spread > 0.0 && spread.is_finite() {
            2.0 * spread / variance
        } else {
            1.0 / variance
        };
        let fitness: Vec<f64> = samples
            .iter()
            .zip(&costs)
            .map(|(x, c)| c + gamma * outside(x))
            .collect();
        let mut order: Vec<usize> = (0..samples.len()).collect();
        order.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]).then(a.cmp(&b)));
        let ranked: Vec<&DVector<f64>> = order.iter().map(|&i| &samples[i]).collect();
        strategy.tell(&ranked);
        if strategy.converged(settings.tol_x) {
            // IPOP: again from a random point, with twice the population.
            restart += 1;
            let lambda = base_lambda << restart.min(16);
            let u = Uniform::new(0.0, 1.0).expect("a valid range");
            let mean = DVector::from_fn(n, |_, _| u.sample(rng));
            strategy = Strategy::new(mean, settings.initial_step, lambda);
        }
    }
    trials
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeds::{Purpose, stream};

    fn run(
        f: &dyn Fn(&[f64]) -> f64,
        start: &[f64],
        budget: usize,
        seed: u64,
    ) -> (Vec<Trial>, Trial) {
        let mut rng = stream(seed, 0, 0, Purpose::Tune);
        let settings = Settings {
            budget,
            ..Settings::default()
        };
        let trials = minimize(start, &settings, &mut rng, &mut |xs| {
            xs.iter().map(|x| f(x)).collect()
        });
        let best = trials
            .iter()
            .min_by(|a, b| a.cost.total_cmp(&b.cost))
            .unwrap()
            .clone();
        (trials, best)
    }

    #[test]
    fn finds_the_interior_minimum_of_a_rotated_ellipsoid() {
        let target = [0.3, 0.7, 0.55, 0.2];
        let f = |x: &[f64]| {
            let d: Vec<f64> = x.iter().zip(target).map(|(a, b)| a - b).collect();
            // Rotated and ill-conditioned (1:100 axes).
            let s = d[0] + d[1];
            let t = d[0] - d[1];
            s * s + 100.0 * t * t + 10.0 * d[2] * d[2] + d[3] * d[3] + 0.1 * d[2] * d[3]
        };
        let (trials, best) = run(&f, &[0.5; 4], 1500, 3);
        assert_eq!(trials.len(), 1500);
        for (b, t) in best.x.iter().zip(target) {
            assert!((b - t).abs() < 1e-4, "{:?} vs {target:?}", best.x);
        }
    }

    #[test]
    fn reaches_an_optimum_on_a_bound_exactly() {
        // Decreasing in x0 (best at the upper bound), interior minimum in x1.
        let f = |x: &[f64]| -x[0] + (x[1] - 0.4).powi(2);
        let (_, best) = run(&f, &[0.2, 0.9], 300, 1);
        assert_eq!(best.x[0], 1.0);
        assert!((best.x[1] - 0.4).abs() < 1e-4);
    }

    #[test]
    fn counts_the_start_and_keeps_to_the_budget() {
        let f = |x: &[f64]| x[0] * x[0];
        for budget in [0, 1, 2, 7, 50] {
            let (trials, _) = run(&f, &[0.5], budget.max(1), 0);
            assert_eq!(trials.len(), budget.max(1));
            assert_eq!(trials[0].x, vec![0.5]);
            assert_eq!(trials[0].generation, 0);
        }
    }

    #[test]
    fn same_seed_same_trials_and_another_seed_others() {
        let f = |x: &[f64]| (x[0] - 0.1).powi(2) + (x[1] - 0.9).powi(2) + x[2];
        let (a, _) = run(&f, &[0.5; 3], 120, 9);
        let (b, _) = run(&f, &[0.5; 3], 120, 9);
        let (c, _) = run(&f, &[0.5; 3], 120, 10);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn restarts_once_converged_and_uses_the_whole_budget() {
        // A one-dimensional bowl converges long before 400 evaluations.
        let f = |x: &[f64]| (x[0] - 0.25).powi(2);
        let (trials, best) = run(&f, &[0.9], 400, 2);
        assert_eq!(trials.len(), 400);
        assert!(trials.last().unwrap().restart >= 1);
        assert!((best.x[0] - 0.25).abs() < 1e-6);
    }
}
