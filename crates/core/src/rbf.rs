use crate::error::{ConfigError, finite, positive, single};
use crate::math::exp_neg;
use crate::{Float, Real};

/// Below this activation a neuron counts as silent (docs/spec.md §5 `dead_fraction`).
pub const SILENT_ACTIVATION: f64 = 1e-6;

/// Storage for one value per neuron: `[f64; N]` on a board (the neuron count is then a const
/// generic), `Vec<f64>` where the count is chosen at run time; `[f32; N]` or `Vec<f32>` for a
/// controller that computes in `f32`. The storage's number type is the controller's.
pub trait Neurons: AsRef<[Self::Value]> + AsMut<[Self::Value]> + Clone {
    /// `f64` or `f32`.
    type Value: Float;
    /// The same storage holding `f32`: `[f32; N]` for `[f64; N]`, `Vec<f32>` for `Vec<f64>`.
    type Single: Neurons<Value = f32>;
    /// Each value rounded to the nearest `f32`.
    fn to_single(&self) -> Self::Single;
}

impl<T: Float, const N: usize> Neurons for [T; N] {
    type Value = T;
    type Single = [f32; N];
    fn to_single(&self) -> [f32; N] {
        self.map(|x| x.lane(0) as f32)
    }
}

#[cfg(feature = "alloc")]
impl<T: Float> Neurons for alloc::vec::Vec<T> {
    type Value = T;
    type Single = alloc::vec::Vec<f32>;
    fn to_single(&self) -> alloc::vec::Vec<f32> {
        self.iter().map(|x| x.lane(0) as f32).collect()
    }
}

/// A Gaussian RBF network with two inputs `x = [e, e_dot]` (paper 3.1, 3.2):
///
/// `phi_j = exp(-|x - c_j|² / (2 b_j²))`, `f_hat = Σ W_j phi_j`.
///
/// Inputs are raw: `e` in rad and `e_dot` in rad/s; centers share those units; widths `b_j`
/// are in the same (mixed) units, so a width of 5 is wide in `e` and moderate in `e_dot`.
/// The parameters are `f64`, or `f32` ([`Network::to_f32`]) for a single-precision controller.
///
/// ```
/// use supertwist_core::Network;
///
/// let net = Network::try_grid([0.1; 9], 5.0, 0.4).unwrap();
/// assert_eq!(net.centers[0][0], -0.4);
/// let f_hat = net.output([0.0, 0.0]);
/// assert!(f_hat > 0.0 && f_hat < 0.9);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Network<S> {
    /// Output weights `W_j`.
    pub weights: S,
    /// Widths `b_j` (> 0).
    pub widths: S,
    /// Centers: `centers[i][j]` is `c_ij`, input `i` (0: `e`, 1: `e_dot`) of neuron `j`.
    pub centers: [S; 2],
}

impl<S: Neurons<Value = f64>> Network<S> {
    /// A network from explicit parameters: equal lengths, at least one neuron, finite values,
    /// widths > 0.
    pub fn try_new(weights: S, widths: S, centers: [S; 2]) -> Result<Self, ConfigError> {
        let n = weights.as_ref().len();
        if n == 0 {
            return Err(ConfigError::NoNeurons);
        }
        if widths.as_ref().len() != n {
            return Err(ConfigError::LengthMismatch("widths"));
        }
        if centers.iter().any(|c| c.as_ref().len() != n) {
            return Err(ConfigError::LengthMismatch("centers"));
        }
        for &w in weights.as_ref() {
            finite("weights", w)?;
        }
        for &b in widths.as_ref() {
            positive("widths", b)?;
        }
        for c in &centers {
            for &c in c.as_ref() {
                finite("centers", c)?;
            }
        }
        Ok(Network {
            weights,
            widths,
            centers,
        })
    }

    /// The paper's layout (section 5): centers evenly spaced over `[-span, span]`, the same on
    /// both inputs (`c_1j = c_2j`), every width `width`, and the given initial weights.
    pub fn try_grid(weights: S, width: f64, span: f64) -> Result<Self, ConfigError> {
        let n = weights.as_ref().len();
        if n == 0 {
            return Err(ConfigError::NoNeurons);
        }
        finite("center span", span)?;
        let mut widths = weights.clone();
        widths.as_mut().fill(width);
        let mut grid = weights.clone();
        for (j, c) in grid.as_mut().iter_mut().enumerate() {
            *c = if n == 1 {
                0.0
            } else {
                span * (2.0 * j as f64 / (n - 1) as f64 - 1.0)
            };
        }
        Self::try_new(weights, widths, [grid.clone(), grid])
    }

    /// The same network in `f32`, each parameter rounded to the nearest `f32`; refused,
    /// naming the parameter, where one has no `f32` of its size.
    pub fn to_f32(&self) -> Result<Network<S::Single>, ConfigError> {
        let check = |name, values: &S| -> Result<S::Single, ConfigError> {
            for &x in values.as_ref() {
                single(name, x)?;
            }
            Ok(values.to_single())
        };
        Ok(Network {
            weights: check("weights", &self.weights)?,
            widths: check("widths", &self.widths)?,
            centers: [
                check("centers", &self.centers[0])?,
                check("centers", &self.centers[1])?,
            ],
        })
    }

    /// `|x - c_j|²`.
    #[inline(always)]
    pub fn distance2(&self, j: usize, x: [f64; 2]) -> f64 {
        let d0 = x[0] - self.centers[0].as_ref()[j];
        let d1 = x[1] - self.centers[1].as_ref()[j];
        d0 * d0 + d1 * d1
    }

    /// Activation `phi_j(x)` (paper 3.1).
    #[inline(always)]
    pub fn activation(&self, j: usize, x: [f64; 2]) -> f64 {
        let b = self.widths.as_ref()[j];
        exp_neg(-0.5 * self.distance2(j, x) * (1.0 / (b * b)))
    }

    /// Writes every `phi_j(x)` into `out` (which must hold `len()` values).
    pub fn activations_into(&self, x: [f64; 2], out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.len());
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.activation(j, x);
        }
    }

    /// `f_hat = Σ W_j phi_j(x)` (paper 3.2).
    pub fn output(&self, x: [f64; 2]) -> f64 {
        self.weights
            .as_ref()
            .iter()
            .enumerate()
            .map(|(j, w)| w * self.activation(j, x))
            .sum()
    }

    /// `∂phi_j/∂b_j = phi_j |x - c_j|² / b_j³`.
    pub fn dphi_dwidth(&self, j: usize, x: [f64; 2]) -> f64 {
        let b = self.widths.as_ref()[j];
        self.activation(j, x) * self.distance2(j, x) / (b * b * b)
    }

    /// `∂phi_j/∂c_ij = phi_j (x_i - c_ij) / b_j²`, for `i = 0, 1`.
    pub fn dphi_dcenter(&self, j: usize, x: [f64; 2]) -> [f64; 2] {
        let b = self.widths.as_ref()[j];
        let p = self.activation(j, x) / (b * b);
        [
            p * (x[0] - self.centers[0].as_ref()[j]),
            p * (x[1] - self.centers[1].as_ref()[j]),
        ]
    }

    /// Smallest width.
    pub fn min_width(&self) -> f64 {
        self.widths
            .as_ref()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }

    /// Largest `|c_ij|`.
    pub fn max_abs_center(&self) -> f64 {
        self.centers
            .iter()
            .flat_map(|c| c.as_ref().iter())
            .fold(0.0, |m: f64, c| m.max(c.abs()))
    }

    /// Euclidean norm of the weights, `|W|`.
    pub fn weight_norm(&self) -> f64 {
        crate::scalar::sqrt(self.weights.as_ref().iter().map(|w| w * w).sum())
    }
}

impl<S: Neurons> Network<S> {
    /// Number of neurons `J`.
    pub fn len(&self) -> usize {
        self.weights.as_ref().len()
    }

    /// Always false for a validated network.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every parameter finite and within `±limit` (the simulator's divergence test, at
    /// every sample). First whether the magnitudes add up to `limit` at most, in whole
    /// vectors where the number type has them: a rounded sum of non-negative terms is at
    /// least each of them, and a NaN makes it NaN. Only a network that this does not clear
    /// is tested value by value.
    #[inline(always)]
    pub fn is_bounded(&self, limit: f64) -> bool {
        let parts = [
            self.weights.as_ref(),
            self.widths.as_ref(),
            self.centers[0].as_ref(),
            self.centers[1].as_ref(),
        ];
        <S::Value as crate::lanes::kernels::Kernels>::abs_total(parts) <= limit
            || parts
                .iter()
                .all(|s| s.iter().all(|x| x.lane(0).abs() <= limit))
    }
}
