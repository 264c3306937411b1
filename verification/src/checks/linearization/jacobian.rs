//! The Jacobian of the one-period map by central differences (module docs of [`super`], "The
//! numbers").

use nalgebra::{DMatrix, DVector};

use super::map::OnePeriodMap;

/// `dF/dx` at `x` by central differences, coordinate `i` moved by
/// `fd_step * max(1, |x_i|)`: column `i` is `(F(x + d e_i) - F(x - d e_i)) / (2 d)`.
pub(super) fn jacobian(
    map: &mut OnePeriodMap,
    x: &DVector<f64>,
    fd_step: f64,
) -> Result<DMatrix<f64>, String> {
    let n = x.len();
    let mut jac = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        let d = fd_step * x[i].abs().max(1.0);
        let mut xp = x.clone();
        xp[i] += d;
        let mut xm = x.clone();
        xm[i] -= d;
        let fp = map.apply(&xp)?;
        let fm = map.apply(&xm)?;
        jac.set_column(i, &((fp - fm) / (2.0 * d)));
    }
    Ok(jac)
}
