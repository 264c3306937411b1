//! First-order filters of the measured signals (paper §5): "linear velocities, joint velocities
//! and angular accelerations for roll and pitch have been obtained via a first-order filter with
//! a time constant of 0.03 s". Discretised by backward Euler at the controller period `h`, which
//! is unconditionally stable for any `h > 0`.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// A filtered differentiator `y = s / (tau s + 1) x` per element, backward Euler:
/// `y_k = (tau y_{k-1} + (x_k - x_{k-1})) / (tau + h)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FilteredDerivative<const N: usize> {
    /// Time constant `tau` (s).
    pub time_constant: f64,
    previous: Option<SVector<f64, N>>,
    output: SVector<f64, N>,
}

impl<const N: usize> FilteredDerivative<N> {
    /// A filter with time constant `tau` (s), output zero until it has seen two samples.
    pub fn new(time_constant: f64) -> Self {
        FilteredDerivative {
            time_constant,
            previous: None,
            output: SVector::zeros(),
        }
    }

    /// Feeds sample `x` taken `h` seconds after the previous one; returns the filtered rate
    /// (units of `x` per second).
    pub fn update(&mut self, x: &SVector<f64, N>, h: f64) -> SVector<f64, N> {
        if let Some(prev) = self.previous {
            self.output =
                (self.output * self.time_constant + (x - prev)) / (self.time_constant + h);
        }
        self.previous = Some(*x);
        self.output
    }

    /// The last output.
    pub fn output(&self) -> SVector<f64, N> {
        self.output
    }

    /// Whether the filter's state is finite.
    pub fn is_finite(&self) -> bool {
        self.time_constant.is_finite()
            && self.output.iter().all(|v| v.is_finite())
            && self
                .previous
                .is_none_or(|p| p.iter().all(|v| v.is_finite()))
    }

    /// Restarts the filter at `x` with rate `rate`.
    pub fn reset_to(&mut self, x: &SVector<f64, N>, rate: &SVector<f64, N>) {
        self.previous = Some(*x);
        self.output = *rate;
    }

    /// The previous sample `x_{k-1}` of the recursion `y_k = (tau y_{k-1} + (x_k - x_{k-1})) /
    /// (tau + h)`; `None` before the first sample. With [`FilteredDerivative::output`] it is the
    /// filter's whole dynamic state (read, e.g., to linearise the closed loop; written back with
    /// [`FilteredDerivative::reset_to`]).
    pub fn previous(&self) -> Option<SVector<f64, N>> {
        self.previous
    }
}

/// A first-order low-pass `y = 1 / (tau s + 1) x` per element, backward Euler:
/// `y_k = (tau y_{k-1} + h x_k) / (tau + h)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LowPass<const N: usize> {
    /// Time constant `tau` (s).
    pub time_constant: f64,
    output: Option<SVector<f64, N>>,
}

impl<const N: usize> LowPass<N> {
    /// A filter with time constant `tau` (s); its first output is its first input.
    pub fn new(time_constant: f64) -> Self {
        LowPass {
            time_constant,
            output: None,
        }
    }

    /// Whether the filter's state is finite.
    pub fn is_finite(&self) -> bool {
        self.time_constant.is_finite()
            && self.output.is_none_or(|p| p.iter().all(|v| v.is_finite()))
    }

    /// Feeds sample `x`, `h` seconds after the previous; returns the filtered value.
    pub fn update(&mut self, x: &SVector<f64, N>, h: f64) -> SVector<f64, N> {
        let y = match self.output {
            Some(y) => (y * self.time_constant + x * h) / (self.time_constant + h),
            None => *x,
        };
        self.output = Some(y);
        y
    }

    /// The last output `y_{k-1}` of the recursion `y_k = (tau y_{k-1} + h x_k) / (tau + h)`,
    /// the filter's whole dynamic state; `None` before the first sample.
    pub fn output(&self) -> Option<SVector<f64, N>> {
        self.output
    }

    /// Overwrites the last output with `y` (the next update filters from it), e.g. to restore or
    /// perturb the filter's state.
    pub fn reset_to(&mut self, y: &SVector<f64, N>) {
        self.output = Some(*y);
    }
}
