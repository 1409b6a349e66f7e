use crate::error::{SimError, finite, non_negative, positive};
use core::f64::consts::PI;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use std::borrow::Cow;
use std::sync::Arc;

/// One term `a sin(2π f t + p)` of a multisine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tone {
    /// Amplitude `a` (N·m).
    pub amplitude: f64,
    /// Frequency `f` (Hz).
    pub frequency: f64,
    /// Phase `p` (rad).
    pub phase: f64,
}

/// Disturbance torque `L(t)` on the motor side (docs/spec.md §2), in N·m.
#[derive(Clone, Debug, PartialEq)]
pub enum Disturbance {
    /// `L = 0`.
    None,
    /// `L(t) = Σ a_i sin(2π f_i t + p_i)`, evaluated at every integrator stage.
    Multisine(Vec<Tone>),
    /// Stationary first-order low-pass Gaussian process, drawn once per sample and held:
    /// `d_k = α d_{k-1} + sqrt(1-α²) std w_k`, `α = exp(-2π cutoff Ts)`, `d_0 = std w_0`.
    Random {
        /// Standard deviation (N·m).
        std: f64,
        /// Corner frequency (Hz).
        cutoff_hz: f64,
        /// Seed of the generator (PCG-64) that draws `w_k`.
        seed: u64,
    },
    /// A torque given sample by sample, `L(t) = values[k]` over `[t_k, t_k+1)`: for one, a
    /// [`Disturbance::Random`] drawn once ([`Disturbance::recorded`]) and shared by the runs
    /// that meet it. It must hold a value for every sample.
    Recorded(Arc<[f64]>),
}

impl Disturbance {
    /// Checks every value, for a run of `samples` samples.
    pub fn validate(&self, ts: f64, samples: usize) -> Result<(), SimError> {
        match self {
            Disturbance::Recorded(values) => {
                if values.len() < samples {
                    return Err(SimError::invalid(
                        "disturbance",
                        format!("holds {} values for {samples} samples", values.len()),
                    ));
                }
            }
            Disturbance::None => {}
            Disturbance::Multisine(tones) => {
                for t in tones {
                    finite("amplitude", t.amplitude)?;
                    non_negative("frequency_hz", t.frequency)?;
                    finite("phase", t.phase)?;
                }
            }
            Disturbance::Random { std, cutoff_hz, .. } => {
                non_negative("std", *std)?;
                positive("cutoff_hz", *cutoff_hz)?;
                if *cutoff_hz >= 0.5 / ts {
                    return Err(SimError::invalid(
                        "cutoff_hz",
                        format!("must lie below the Nyquist frequency {} Hz", 0.5 / ts),
                    ));
                }
            }
        }
        Ok(())
    }

    /// This disturbance's values at the first `samples` sample times, drawn once: a
    /// [`Disturbance::Recorded`] that plays out as this one does. Only a random disturbance
    /// is recorded; any other is returned as it is.
    pub fn recorded(&self, ts: f64, samples: usize) -> Disturbance {
        if !matches!(self, Disturbance::Random { .. }) {
            return self.clone();
        }
        let mut signal = self.signal(ts);
        let values = (0..samples)
            .map(|k| {
                signal.begin_sample(k);
                signal.at_sample()
            })
            .collect();
        Disturbance::Recorded(values)
    }

    /// The signal of one run.
    pub fn signal(&self, ts: f64) -> DisturbanceSignal<'_> {
        DisturbanceSignal::of(Cow::Borrowed(self), ts)
    }

    /// The signal of one run, owning its disturbance: for a loop that lives on, stepped a
    /// sample at a time (an FMU's).
    pub fn into_signal(self, ts: f64) -> DisturbanceSignal<'static> {
        DisturbanceSignal::of(Cow::Owned(self), ts)
    }
}

impl<'a> DisturbanceSignal<'a> {
    fn of(source: Cow<'a, Disturbance>, ts: f64) -> Self {
        let random = match *source {
            Disturbance::Random {
                std,
                cutoff_hz,
                seed,
            } => Some({
                let alpha = (-2.0 * PI * cutoff_hz * ts).exp();
                RandomState {
                    alpha,
                    innovation: (1.0 - alpha * alpha).sqrt() * std,
                    std,
                    rng: Pcg64::seed_from_u64(seed),
                    held: 0.0,
                }
            }),
            _ => None,
        };
        let tones = match &*source {
            Disturbance::Multisine(t) => t.len(),
            _ => 0,
        };
        DisturbanceSignal {
            source,
            random,
            ts,
            k: 0,
            phases: vec![(0.0, 1.0); tones],
        }
    }
}

#[derive(Clone, Debug)]
struct RandomState {
    alpha: f64,
    /// `sqrt(1 - alpha²) std`.
    innovation: f64,
    std: f64,
    rng: Pcg64,
    held: f64,
}

/// A disturbance being played out over one run.
#[derive(Clone, Debug)]
pub struct DisturbanceSignal<'a> {
    source: Cow<'a, Disturbance>,
    random: Option<RandomState>,
    ts: f64,
    /// The current sample.
    k: usize,
    /// `(sin θ_i, cos θ_i)` of every tone at the current sample, `θ_i = 2π f_i t_k + p_i`.
    phases: Vec<(f64, f64)>,
}

impl DisturbanceSignal<'_> {
    /// The recorded values, if the disturbance is [`Disturbance::Recorded`].
    pub fn recorded(&self) -> Option<&[f64]> {
        match &*self.source {
            Disturbance::Recorded(values) => Some(values),
            _ => None,
        }
    }

    /// Called once at the start of sample `k`: draws the held random value, or evaluates
    /// every tone's phase at `t_k`.
    #[inline(always)]
    pub fn begin_sample(&mut self, k: usize) {
        self.k = k;
        if let Disturbance::Multisine(tones) = &*self.source {
            let t = k as f64 * self.ts;
            for (ph, tone) in self.phases.iter_mut().zip(tones) {
                // The project's `sin_cos_of` (within 2 ulp, the same bits everywhere), not
                // the platform's, which saves and restores the rounding mode at every call.
                *ph = supertwist_core::sin_cos_of(2.0 * PI * tone.frequency * t + tone.phase);
            }
        }
        if let Some(r) = &mut self.random {
            let w: f64 = StandardNormal.sample(&mut r.rng);
            r.held = if k == 0 {
                r.std * w
            } else {
                r.alpha * r.held + r.innovation * w
            };
        }
    }

    /// [`Self::begin_sample`] for a signal of the same kind as `like`'s, and the same tones
    /// if multisine (as runs that share lanes have), which has begun sample `k`: its phases
    /// are taken from `like` (the same numbers, computed once), its own random draw made.
    #[inline(always)]
    pub(crate) fn begin_sample_like(&mut self, k: usize, like: &DisturbanceSignal) {
        match (&*self.source, &*like.source) {
            (Disturbance::Multisine(mine), Disturbance::Multisine(theirs)) => {
                debug_assert!(mine == theirs && like.k == k && self.ts == like.ts);
                self.k = k;
                self.phases.copy_from_slice(&like.phases);
            }
            _ => self.begin_sample(k),
        }
    }

    /// `L(t)` (N·m) at a time inside the current sample.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match &*self.source {
            Disturbance::None => 0.0,
            Disturbance::Multisine(tones) => tones
                .iter()
                .map(|x| x.amplitude * (2.0 * PI * x.frequency * t + x.phase).sin())
                .sum(),
            Disturbance::Random { .. } => self.random.as_ref().map_or(0.0, |r| r.held),
            Disturbance::Recorded(values) => values[self.k],
        }
    }

    /// `L(t_k)` at the current sample (after [`Self::begin_sample`]).
    #[inline]
    pub fn at_sample(&self) -> f64 {
        match &*self.source {
            Disturbance::None => 0.0,
            Disturbance::Multisine(tones) => tones
                .iter()
                .zip(&self.phases)
                .map(|(t, ph)| t.amplitude * ph.0)
                .sum(),
            Disturbance::Random { .. } => self.random.as_ref().map_or(0.0, |r| r.held),
            Disturbance::Recorded(values) => values[self.k],
        }
    }

    /// The tones and their `(sin θ, cos θ)` at the current sample (empty unless multisine).
    #[inline]
    pub fn tones(&self) -> (&[Tone], &[(f64, f64)]) {
        match &*self.source {
            Disturbance::Multisine(t) => (t, &self.phases),
            _ => (&[], &[]),
        }
    }

    /// Whether `L` is constant over a sample (so integrators need not re-evaluate it).
    pub fn is_held(&self) -> bool {
        !matches!(*self.source, Disturbance::Multisine(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorded_disturbance_plays_out_as_the_random_one() {
        let random = Disturbance::Random {
            std: 0.1,
            cutoff_hz: 2.0,
            seed: 3,
        };
        let ts = 1e-3;
        let recorded = random.recorded(ts, 1000);
        assert!(recorded.validate(ts, 1000).is_ok());
        assert!(
            recorded.validate(ts, 1001).is_err(),
            "too short for 1001 samples"
        );
        let (mut a, mut b) = (random.signal(ts), recorded.signal(ts));
        for k in 0..1000 {
            a.begin_sample(k);
            b.begin_sample(k);
            assert_eq!(
                a.at_sample().to_bits(),
                b.at_sample().to_bits(),
                "sample {k}"
            );
            assert_eq!(
                a.at(k as f64 * ts + 0.4 * ts),
                b.at(k as f64 * ts + 0.4 * ts)
            );
            assert!(b.is_held());
        }
        assert_eq!(b.recorded().map(<[f64]>::len), Some(1000));
        let tones = Disturbance::Multisine(vec![]);
        assert_eq!(
            tones.recorded(ts, 10),
            tones,
            "only a random disturbance is recorded"
        );
    }

    #[test]
    fn random_disturbance_has_the_stated_std_and_correlation() {
        let d = Disturbance::Random {
            std: 0.5,
            cutoff_hz: 2.0,
            seed: 7,
        };
        let ts = 1e-3;
        let mut s = d.signal(ts);
        let n = 400_000;
        let mut xs = Vec::with_capacity(n);
        for k in 0..n {
            s.begin_sample(k);
            xs.push(s.at(k as f64 * ts));
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((var.sqrt() - 0.5).abs() < 0.05, "std {}", var.sqrt());
        // Lag-1 correlation is alpha.
        let c1 = xs
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / (n - 1) as f64;
        let alpha = (-2.0 * PI * 2.0 * ts).exp();
        assert!(
            (c1 / var - alpha).abs() < 1e-3,
            "lag-1 {} want {alpha}",
            c1 / var
        );
        // Same seed, same sequence.
        let mut again = d.signal(ts);
        again.begin_sample(0);
        assert_eq!(again.at(0.0), xs[0]);
    }
}
