//! Benchmark of one controller step, both layers, adaptive term on (issue target on this
//! machine: <= 10 us). Run: `cargo bench -p aerial-arm-control`.

use std::hint::black_box;

use aerial_arm_control::{CaseStudy, Controller, ControllerConfig, Measurement, Preset};
use aerial_arm_model::{Q0, Vector11};
use criterion::{Criterion, criterion_group, criterion_main};

fn step(c: &mut Criterion) {
    let traj = CaseStudy::default();
    let mut xi = Vector11::zeros();
    xi.fixed_rows_mut::<5>(6).copy_from_slice(&Q0);
    xi[0] = 0.9;
    xi[2] = 0.13;
    let y = Measurement::exact(&xi, &Vector11::zeros());
    let mut g = c.benchmark_group("controller");
    for (name, preset) in [
        ("step_default", Preset::Default),
        ("step_paper", Preset::Paper),
    ] {
        let mut ctrl = Controller::new(ControllerConfig::preset(preset)).unwrap();
        // Prime filters and the CLIK so the measured step is a steady-state one.
        let r = traj.at(10.0);
        for _ in 0..10 {
            ctrl.step(&traj.at(0.0), &y).unwrap();
        }
        g.bench_function(name, |b| {
            b.iter(|| ctrl.step(black_box(&r), black_box(&y)).unwrap())
        });
    }
    let mut ctrl = Controller::new(ControllerConfig::preset(Preset::Default)).unwrap();
    ctrl.step(&traj.at(0.0), &y).unwrap();
    g.bench_function("reference", |b| b.iter(|| traj.at(black_box(27.3))));
    // Construction afresh: what a restore of the controller FMU's state paid while the glue built
    // its model afresh; it now builds like the instance's own (`Controller::new_like`).
    for (name, preset) in [
        ("new_default", Preset::Default),
        ("new_paper", Preset::Paper),
    ] {
        let config = ControllerConfig::preset(preset);
        g.bench_function(name, |b| {
            b.iter(|| Controller::new(black_box(config.clone())).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
