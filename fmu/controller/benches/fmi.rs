//! Benchmarks of the AerialArmController FMU through its exported C functions, in-process
//! (issue targets on this machine: fmi2DoStep <= 15 us; fmi2SetReal of 20 reals <= 1 us).
//! Run: `cargo bench -p aerial-arm-fmu-controller`.
#![allow(unsafe_code)]

use std::hint::black_box;

use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::closed_loop::{command_names, measurement_names, reference_names};
use aerial_arm_fmu_testkit::{self as testkit, Kit, Status};
use aerial_arm_fmus::Controller;
use criterion::{Criterion, criterion_group, criterion_main};

fn kit() -> Kit {
    Kit::new(
        testkit::api!(aerial_arm_controller),
        Controller::described(),
    )
}

/// Restores the initial state this often (not timed), so that the controller state stays that
/// of the case study's start.
const RESTORE_EVERY: u64 = 2_000;

fn controller(c: &mut Criterion) {
    let k = kit();
    let h = k.step_size();
    let vrs = |names: Vec<String>| -> Vec<u32> {
        names.iter().map(|n| k.var(n).value_reference).collect()
    };
    let inputs: Vec<u32> = [vrs(reference_names()), vrs(measurement_names())].concat();
    let outputs = vrs(command_names());
    let i = k.initialized();
    let (st, x0) = i.get_reals_vr(&inputs);
    assert_eq!(st, Status::Ok);
    let mut s0 = i.get_state();
    let mut y = vec![0.0f64; outputs.len()];
    let mut g = c.benchmark_group("controller");
    // fmi2DoStep alone: the inputs unchanged, the outputs not read, so the step evaluates the
    // control law (both layers, adaptive term on) and commits it.
    g.bench_function("fmi2DoStep", |b| {
        b.iter_custom(|iters| {
            i.timed_steps(s0, h, iters, RESTORE_EVERY, |t| {
                // SAFETY: a live instance.
                let r = unsafe { (k.api.do_step)(i.c(), black_box(t), h, 1) };
                debug_assert_eq!(r, 0);
            })
        })
    });
    // A master's cycle: fmi2SetReal of the 33 inputs (reference and measurements),
    // fmi2GetReal of the 9 commands (evaluates the law), fmi2DoStep (commits).
    g.bench_function("cycle_set33_get9_doStep", |b| {
        b.iter_custom(|iters| {
            i.timed_steps(s0, h, iters, RESTORE_EVERY, |t| {
                // SAFETY: arrays of the given lengths.
                unsafe {
                    (k.api.set_real)(i.c(), inputs.as_ptr(), inputs.len(), black_box(x0.as_ptr()));
                    (k.api.get_real)(i.c(), outputs.as_ptr(), outputs.len(), y.as_mut_ptr());
                    (k.api.do_step)(i.c(), t, h, 1);
                }
            })
        })
    });
    // fmi2SetReal of 20 inputs (the 19 reference signals and p_b[1]).
    assert_eq!(i.set_state(s0), Status::Ok);
    g.bench_function("fmi2SetReal_20", |b| {
        b.iter(|| {
            // SAFETY: arrays of 20 elements.
            unsafe {
                (k.api.set_real)(
                    i.c(),
                    black_box(inputs.as_ptr()),
                    20,
                    black_box(x0.as_ptr()),
                )
            }
        })
    });
    g.finish();
    assert_eq!(i.free_state(&mut s0), Status::Ok);
}

criterion_group!(benches, controller);
criterion_main!(benches);
