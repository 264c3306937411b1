//! Benchmarks of the rigid-body model (issue targets on this machine, one core): M <= 1.5 us,
//! C xi' + g <= 1 us, forward dynamics <= 3 us. Run: `cargo bench -p aerial-arm-model`.
//! Each measurement includes the kinematics of the chain at the configuration, as a user calling
//! `Model::mass_matrix(&xi)` pays it.

use std::hint::black_box;

use aerial_arm_model::{Model, Params, Q0, Vector11};
use criterion::{Criterion, criterion_group, criterion_main};

fn state() -> (Vector11, Vector11, Vector11) {
    let mut xi = Vector11::zeros();
    xi.fixed_rows_mut::<5>(6).copy_from_slice(&Q0);
    xi[3] = 0.3;
    xi[4] = 0.1;
    xi[5] = -0.2;
    xi[2] = 2.0;
    let xi_dot =
        Vector11::from_fn(|i, _| 0.1 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 });
    let u = Vector11::from_fn(|i, _| if i == 2 { 22.6 } else { 0.01 * i as f64 });
    (xi, xi_dot, u)
}

fn dynamics(c: &mut Criterion) {
    let model = Model::new(Params::default()).unwrap();
    let (xi, xi_dot, u) = state();
    let d = Vector11::zeros();
    let mut g = c.benchmark_group("dynamics");
    g.bench_function("kinematics", |b| {
        b.iter(|| model.kinematics(black_box(&xi)).unwrap())
    });
    g.bench_function("mass_matrix", |b| {
        b.iter(|| model.mass_matrix(black_box(&xi)).unwrap())
    });
    g.bench_function("bias_forces", |b| {
        b.iter(|| {
            model
                .bias_forces(black_box(&xi), black_box(&xi_dot))
                .unwrap()
        })
    });
    g.bench_function("forward_dynamics", |b| {
        b.iter(|| {
            model
                .forward_dynamics(black_box(&xi), black_box(&xi_dot), black_box(&u), &d)
                .unwrap()
        })
    });
    g.bench_function("jacobian_and_derivative", |b| {
        b.iter(|| {
            let k = model.kinematics(black_box(&xi)).unwrap();
            (k.jacobian(), k.jacobian_dot(black_box(&xi_dot)).unwrap())
        })
    });
    g.bench_function("rk4_step", |b| {
        let x = aerial_arm_model::State { xi, xi_dot };
        b.iter(|| model.rk4_step(black_box(&x), &u, &d, 1e-3).unwrap())
    });
    g.finish();
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
