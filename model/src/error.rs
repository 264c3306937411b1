//! The one error type of the model crate.

use thiserror::Error;

/// What can go wrong when the model is built or evaluated. Every variant carries the context a
/// caller needs to report the problem; no model function returns NaN or panics on bad input.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter is out of its physical domain.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Parameter name as in [`crate::Params`].
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A vector holds NaN or an infinity: an argument (`xi`, `u`, ...) or a state the plant
    /// integrates or restores (the message names which; it is not always an input).
    #[error("non-finite value: {quantity}[{index}] = {value}")]
    NonFinite {
        /// Which vector (`xi`, `xi_dot`, `u`, `floating state`, ...).
        quantity: &'static str,
        /// Index of the first offending element.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Pitch at +-pi/2: the ZYX Euler angles are singular there (T(phi) of eq. (8) loses rank
    /// and so does the mass matrix in the coordinates `xi`).
    #[error(
        "pitch theta = {theta} rad is at the ZYX Euler singularity (|cos theta| = {cos_theta:e} <= {limit:e})"
    )]
    EulerSingularity {
        /// The pitch angle (rad).
        theta: f64,
        /// `|cos(theta)|`.
        cos_theta: f64,
        /// The threshold below which the configuration is rejected.
        limit: f64,
    },
    /// The mass matrix could not be factorised (numerically not positive definite).
    #[error("the mass matrix is not numerically positive definite at this configuration")]
    SingularMassMatrix,
}
