//! The error figures of the paper's Figs. 4-5, defined once for the in-process loop and the FMU
//! co-simulation: the error norms at one instant ([`ErrorNorms`]), the window "after the
//! transient" ([`after_transient`]) and the max and RMS of each norm over a window
//! ([`ErrorStats`]).
//!
//! Errors are measured on the true (noise-free) state: `e_p = p_e,d - p_e`, `e_o` the vector
//! part of the quaternion error (docs/SPEC.md §2), vehicle position `||p_r - p_b||`, orientation
//! `||phi_r - phi_b||` (yaw difference wrapped to `(-pi, pi]`) and joints `||q_r - q||` against
//! the controller's references.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use aerial_arm_control::wrap_angle;
use aerial_arm_model::{Vector11, index};

/// `e_O` between desired and actual orientation (docs/SPEC.md §2), sign-aligned.
pub fn orientation_error(qd: &UnitQuaternion<f64>, qe: &UnitQuaternion<f64>) -> Vector3<f64> {
    aerial_arm_control::orientation_error(qd, qe).0
}

/// The error norms of Figs. 4-5 at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ErrorNorms {
    /// `||e_p|| = ||p_e,d - p_e||` (m), Fig. 4(a).
    pub e_p: f64,
    /// `||e_o||`, the quaternion error's vector part (docs/SPEC.md §2, ~ rad / 2), Fig. 4(b).
    pub e_o: f64,
    /// `||p_r - p_b||` (m), Fig. 5(a).
    pub vehicle_position: f64,
    /// `||phi_r - phi_b||` with the yaw difference wrapped (rad), Fig. 5(b).
    pub vehicle_orientation: f64,
    /// `||q_r - q||` (rad), Fig. 5(c).
    pub joints: f64,
}

impl ErrorNorms {
    /// The norms from the desired end-effector pose `(p_ed, q_ed)` (m), the true one
    /// `(p_e, q_e)` (m), the controller's references `xi_r` and the true state `xi` (both in
    /// the layout of `xi`: `p_b` (m), `[psi, theta, phi]` (rad), `q` (rad)).
    pub fn new(
        p_ed: &Vector3<f64>,
        q_ed: &UnitQuaternion<f64>,
        p_e: &Vector3<f64>,
        q_e: &UnitQuaternion<f64>,
        xi_r: &Vector11,
        xi: &Vector11,
    ) -> Self {
        let p_err = xi_r.fixed_rows::<3>(0) - xi.fixed_rows::<3>(0);
        let o_err = Vector3::new(
            wrap_angle(xi_r[index::PSI] - xi[index::PSI]),
            xi_r[index::THETA] - xi[index::THETA],
            xi_r[index::PHI] - xi[index::PHI],
        );
        let q_err = xi_r.fixed_rows::<5>(6) - xi.fixed_rows::<5>(6);
        ErrorNorms {
            e_p: (p_ed - p_e).norm(),
            e_o: orientation_error(q_ed, q_e).norm(),
            vehicle_position: p_err.norm(),
            vehicle_orientation: o_err.norm(),
            joints: q_err.norm(),
        }
    }
}

/// Tolerance of the window "after the transient" (s). Time advances by repeated addition of
/// the step (`t_{k+1} = t_k + h`), so the sample meant to open the window may fall a few
/// round-off errors before its nominal time; it still belongs to the window.
pub const WINDOW_TOLERANCE: f64 = 1e-12;

/// Whether a sample at `time` (s) belongs to the window after the transient that ends at
/// `end` (s): `time >= end` up to [`WINDOW_TOLERANCE`].
pub fn after_transient(time: f64, end: f64) -> bool {
    time >= end - WINDOW_TOLERANCE
}

/// Max and RMS of one error signal.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stat {
    /// Maximum.
    pub max: f64,
    /// Root mean square.
    pub rms: f64,
}

impl Stat {
    /// Max and RMS of a series; NaN for an empty one (no sample, no figure: a window with
    /// nothing in it must not read as a perfect run).
    pub fn of(values: impl Iterator<Item = f64>) -> Stat {
        let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
        for v in values {
            max = max.max(v);
            sum += v * v;
            n += 1;
        }
        if n == 0 {
            return Stat {
                max: f64::NAN,
                rms: f64::NAN,
            };
        }
        Stat {
            max,
            rms: (sum / n as f64).sqrt(),
        }
    }
}

/// The figures of Figs. 4-5 over a run: max and RMS of each error norm.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ErrorStats {
    /// `||e_p||` (m).
    pub e_p: Stat,
    /// `||e_o||`.
    pub e_o: Stat,
    /// Vehicle position (m).
    pub vehicle_position: Stat,
    /// Vehicle orientation (rad).
    pub vehicle_orientation: Stat,
    /// Joints (rad).
    pub joints: Stat,
    /// Samples the figures are taken over (0: every figure is NaN).
    #[serde(default)]
    pub samples: usize,
}

impl ErrorStats {
    /// The figures over a series of norms.
    pub fn of(norms: impl Iterator<Item = ErrorNorms> + Clone) -> Self {
        ErrorStats {
            e_p: Stat::of(norms.clone().map(|n| n.e_p)),
            e_o: Stat::of(norms.clone().map(|n| n.e_o)),
            vehicle_position: Stat::of(norms.clone().map(|n| n.vehicle_position)),
            vehicle_orientation: Stat::of(norms.clone().map(|n| n.vehicle_orientation)),
            joints: Stat::of(norms.clone().map(|n| n.joints)),
            samples: norms.count(),
        }
    }

    /// The figures over the samples `(time (s), norms)` after the transient that ends at
    /// `end` (s) ([`after_transient`]).
    pub fn after(end: f64, samples: impl Iterator<Item = (f64, ErrorNorms)> + Clone) -> Self {
        ErrorStats::of(
            samples
                .filter(move |(t, _)| after_transient(*t, end))
                .map(|(_, n)| n),
        )
    }
}
