//! Modes marginal by structure (module docs of [`super`], "Marginal by structure"): the
//! candidate equilibrium directions near `lambda = 1`, tested on the nonlinear map.

use nalgebra::{Complex, DMatrix, DVector, SVD};
use serde::Serialize;

use super::LinearizationOptions;
use super::map::OnePeriodMap;
use super::spectrum::{Mode, dominant};

/// A candidate equilibrium direction near `lambda = 1`.
#[derive(Debug, Clone, Serialize)]
pub struct EquilibriumDirection {
    /// Singular value of `J - I` for this direction (0 for an exact eigenvector).
    pub singular_value: f64,
    /// `||F(x* + eps v) - (x* + eps v)|| / eps` at `eps = equilibrium_step`.
    pub residual_ratio: f64,
    /// The same at `eps / 10`: an equilibrium direction's ratio shrinks with `eps` (the
    /// residual is of second order), a mode's does not.
    pub residual_ratio_fine: f64,
    /// Whether it passed the test.
    pub equilibrium: bool,
    /// The largest components of `v`.
    pub dominant: Vec<(String, f64)>,
}

/// The distance of a mode's eigenvalue from 1.
fn distance_from_one(m: &Mode) -> f64 {
    Complex::new(m.re - 1.0, m.im).norm()
}

/// Tests the directions of the cluster of eigenvalues within `marginal_tolerance` of 1 (the
/// right singular vectors of `J - I` with the smallest singular values, as many as the cluster)
/// on the nonlinear map at `x_star`, and marks as structural the eigenvalues closest to 1, as
/// many as directions passed. Returns the directions tested.
pub(super) fn mark_structural(
    map: &mut OnePeriodMap,
    jac: &DMatrix<f64>,
    x_star: &DVector<f64>,
    modes: &mut [Mode],
    labels: &[String],
    options: &LinearizationOptions,
) -> Result<Vec<EquilibriumDirection>, String> {
    let n = modes.len();
    let near_one: Vec<usize> = (0..n)
        .filter(|&k| distance_from_one(&modes[k]) <= options.marginal_tolerance)
        .collect();
    let mut equilibrium_directions = Vec::new();
    if near_one.is_empty() {
        return Ok(equilibrium_directions);
    }
    let a = jac - DMatrix::<f64>::identity(n, n);
    let svd = SVD::try_new(a, false, true, f64::EPSILON, 1_000_000)
        .ok_or("the SVD of J - I did not converge")?;
    let v_t = svd.v_t.ok_or("no singular vectors")?;
    let m = near_one.len();
    for r in (n - m..n).rev() {
        let v = v_t.row(r).transpose();
        let eps = options.equilibrium_step;
        let mut ratio = |eps: f64| -> Result<f64, String> {
            let x = x_star + &v * eps;
            Ok((map.apply(&x)? - &x).norm() / eps)
        };
        let (coarse, fine) = (ratio(eps)?, ratio(eps / 10.0)?);
        // Second order: the ratio shrinks with eps (to the round-off floor).
        let second_order = fine <= 0.2 * coarse || fine <= options.marginal_tolerance;
        let mags: Vec<f64> = v.iter().map(|z| z.abs()).collect();
        equilibrium_directions.push(EquilibriumDirection {
            singular_value: svd.singular_values[r],
            residual_ratio: coarse,
            residual_ratio_fine: fine,
            equilibrium: coarse <= options.equilibrium_ratio && second_order,
            dominant: dominant(&mags, labels, 4),
        });
    }
    // The eigenvalues closest to 1 are structural, as many as directions passed.
    let passed = equilibrium_directions
        .iter()
        .filter(|d| d.equilibrium)
        .count();
    let mut by_distance = near_one;
    by_distance
        .sort_by(|&a, &b| distance_from_one(&modes[a]).total_cmp(&distance_from_one(&modes[b])));
    for &k in by_distance.iter().take(passed) {
        modes[k].structural = true;
    }
    Ok(equilibrium_directions)
}
