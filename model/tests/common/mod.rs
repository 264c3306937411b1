//! Shared proptest strategies and helpers for the model's tests: bounded states away from the
//! Euler singularity, random physical parameter sets, and the reference files' arrays as
//! matrices.
#![allow(dead_code)]

use aerial_arm_model::{Matrix11, Params, Vector11};
use proptest::prelude::*;

/// Pitch and roll are kept within +-1.2 rad (69 deg): far enough from the Euler singularity at
/// +-pi/2 that finite differences are meaningful, wide enough to exercise every trig branch.
pub const MAX_TILT: f64 = 1.2;

/// A configuration `xi = [p_b, phi_b, q]` (m, rad).
pub fn xi() -> impl Strategy<Value = Vector11> {
    (
        prop::array::uniform3(-10.0..10.0f64),
        -std::f64::consts::PI..std::f64::consts::PI,
        prop::array::uniform2(-MAX_TILT..MAX_TILT),
        prop::array::uniform5(-std::f64::consts::PI..std::f64::consts::PI),
    )
        .prop_map(|(p, psi, tilt, q)| {
            Vector11::from_column_slice(&[
                p[0], p[1], p[2], psi, tilt[0], tilt[1], q[0], q[1], q[2], q[3], q[4],
            ])
        })
}

/// A velocity, acceleration or force vector with every element in `[-bound, bound]`.
pub fn vec11(bound: f64) -> impl Strategy<Value = Vector11> {
    prop::array::uniform11(-bound..bound).prop_map(|a| Vector11::from_column_slice(&a))
}

/// A physical parameter set: the docs/SPEC.md §1 defaults with every mass, inertia and length scaled by
/// an independent factor, so the identities are tested for more than one system.
pub fn params() -> impl Strategy<Value = Params> {
    (
        0.5..2.0f64,
        prop::array::uniform3(0.5..2.0f64),
        prop::array::uniform5(0.3..3.0f64),
        prop::array::uniform5(0.5..2.0f64),
        prop::array::uniform5(0.5..1.5f64),
    )
        .prop_map(|(mb, ib, ml, il, len)| {
            let mut p = Params::default();
            p.vehicle_mass *= mb;
            // Principal moments as I_x = b + c, I_y = a + c, I_z = a + b with a, b, c > 0 (the
            // second moments of the mass distribution): every such triple is a rigid body's.
            // The defaults (0.029, 0.029, 0.055) are a = b = 0.0275, c = 0.0015.
            let (a, b, c) = (0.0275 * ib[0], 0.0275 * ib[1], 0.0015 * ib[2]);
            p.vehicle_inertia = [[b + c, 0.0, 0.0], [0.0, a + c, 0.0], [0.0, 0.0, a + b]];
            for (k, l) in p.links.iter_mut().enumerate() {
                l.mass *= ml[k];
                for r in 0..3 {
                    l.inertia[r][r] *= il[k];
                }
                l.dh.a *= len[k];
                l.dh.d *= len[k];
                for c in l.com.iter_mut() {
                    *c *= len[k];
                }
            }
            p
        })
}

/// Frobenius norm.
pub fn fro(m: &Matrix11) -> f64 {
    m.norm()
}

/// A JSON array of `len` numbers as a vector.
pub fn vector(v: &[f64], len: usize) -> nalgebra::DVector<f64> {
    assert_eq!(v.len(), len, "expected {len} elements");
    nalgebra::DVector::from_column_slice(v)
}

/// A row-major nested array as a `rows` x `cols` matrix.
pub fn matrix(data: &[Vec<f64>], rows: usize, cols: usize) -> nalgebra::DMatrix<f64> {
    assert_eq!(data.len(), rows, "expected {rows} rows");
    assert!(
        data.iter().all(|r| r.len() == cols),
        "expected {cols} columns"
    );
    nalgebra::DMatrix::from_fn(rows, cols, |i, j| data[i][j])
}

/// A nalgebra fixed-size matrix (or vector) as a dynamic one.
pub fn dynamic<const R: usize, const C: usize>(
    m: &nalgebra::SMatrix<f64, R, C>,
) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_column_slice(R, C, m.as_slice())
}
