//! The spectrum of the one-period map: the eigenvalues of its Jacobian from nalgebra's real
//! Schur form after a diagonal balancing, as [`Mode`]s, and the eigenvector components that
//! dominate a mode (module docs of [`super`], "The numbers").

use nalgebra::{Complex, DMatrix, SVD, Schur};
use serde::Serialize;

/// One eigenvalue of the one-period map.
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// Real part of `lambda`.
    pub re: f64,
    /// Imaginary part of `lambda`.
    pub im: f64,
    /// `|lambda|`.
    pub modulus: f64,
    /// Continuous rate `ln|lambda| / h` (1/s); `-inf` (JSON `null`) for `lambda = 0`.
    pub rate: f64,
    /// `|arg(lambda)| / (2 pi h)` (Hz).
    pub frequency: f64,
    /// Within `marginal_tolerance` of the unit circle.
    pub marginal: bool,
    /// Marginal by structure (an equilibrium direction), excluded from the verdict.
    pub structural: bool,
    /// The largest components of the (unit) eigenvector, `(state, |v_i|)`, filled for the
    /// reported modes only.
    pub dominant: Vec<(String, f64)>,
}

/// The eigenvalues of `jac` as modes of a map of period `h` (s), largest `|lambda|` first;
/// `marginal` within `marginal_tolerance` of the unit circle, none structural yet.
pub(super) fn modes(
    jac: &DMatrix<f64>,
    h: f64,
    marginal_tolerance: f64,
) -> Result<Vec<Mode>, String> {
    let mut balanced = jac.clone();
    balance(&mut balanced);
    let schur = Schur::try_new(balanced, f64::EPSILON, 1_000_000)
        .ok_or("the Schur decomposition did not converge")?;
    let ev = schur.complex_eigenvalues();
    let mut modes: Vec<Mode> = ev
        .iter()
        .map(|l| {
            let modulus = l.norm();
            Mode {
                re: l.re,
                im: l.im,
                modulus,
                rate: modulus.ln() / h,
                frequency: l.im.atan2(l.re).abs() / (2.0 * std::f64::consts::PI * h),
                marginal: (modulus - 1.0).abs() <= marginal_tolerance,
                structural: false,
                dominant: vec![],
            }
        })
        .collect();
    modes.sort_by(|a, b| b.modulus.total_cmp(&a.modulus));
    Ok(modes)
}

/// Fills [`Mode::dominant`] (three components) for the reported modes: the `slowest` largest
/// that are not structural, and the structural ones.
pub(super) fn fill_dominant(
    jac: &DMatrix<f64>,
    modes: &mut [Mode],
    labels: &[String],
    slowest: usize,
) {
    let n = modes.len();
    let report: Vec<usize> = (0..n)
        .filter(|&k| !modes[k].structural)
        .take(slowest)
        .chain((0..n).filter(|&k| modes[k].structural))
        .collect();
    for k in report {
        let l = Complex::new(modes[k].re, modes[k].im);
        if let Some(mags) = eigenvector_magnitudes(jac, l) {
            modes[k].dominant = dominant(&mags, labels, 3);
        }
    }
}

/// Diagonal similarity balancing by powers of two (Parlett and Reinsch 1969, as in EISPACK's
/// `balanc`): leaves the eigenvalues unchanged (exactly, in floating point) and makes row and
/// column norms comparable, which the unbalanced QR iteration needs for accuracy.
fn balance(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    let radix = 2.0f64;
    let sqrdx = radix * radix;
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / radix;
            while c < g {
                f *= radix;
                c *= sqrdx;
            }
            g = r * radix;
            while c > g {
                f /= radix;
                c /= sqrdx;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                let inv = 1.0 / f;
                for j in 0..n {
                    a[(i, j)] *= inv;
                }
                for j in 0..n {
                    a[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// The largest components of a vector of magnitudes, with their labels.
pub(super) fn dominant(magnitudes: &[f64], labels: &[String], count: usize) -> Vec<(String, f64)> {
    let norm = magnitudes.iter().map(|m| m * m).sum::<f64>().sqrt();
    let mut idx: Vec<usize> = (0..magnitudes.len()).collect();
    idx.sort_by(|&a, &b| magnitudes[b].total_cmp(&magnitudes[a]));
    idx.into_iter()
        .take(count)
        .map(|i| {
            (
                labels[i].clone(),
                if norm > 0.0 {
                    magnitudes[i] / norm
                } else {
                    0.0
                },
            )
        })
        .collect()
}

/// The right singular vector of `J - lambda I` with the smallest singular value: the
/// eigenvector's magnitudes.
fn eigenvector_magnitudes(j: &DMatrix<f64>, lambda: Complex<f64>) -> Option<Vec<f64>> {
    let n = j.nrows();
    let a = DMatrix::<Complex<f64>>::from_fn(n, n, |r, c| {
        let v = Complex::new(j[(r, c)], 0.0);
        if r == c { v - lambda } else { v }
    });
    let svd = SVD::try_new(a, false, true, f64::EPSILON, 100_000)?;
    let v_t = svd.v_t?;
    // Sorted descending: the last row of V^H is the (conjugated) null vector.
    Some(v_t.row(n - 1).iter().map(|z| z.norm()).collect())
}
