//! Benchmarks of the AerialArmPlant FMU through its exported C functions, in-process (issue
//! targets on this machine: fmi2DoStep with a 4 ms step <= 40 us; fmi2GetReal of 20 reals
//! <= 1 us). Run: `cargo bench -p aerial-arm-fmu-plant`.
#![allow(unsafe_code)]

use std::hint::black_box;

use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::{self as testkit, Kit, Status};
use aerial_arm_fmus::Plant;
use criterion::{Criterion, criterion_group, criterion_main};

fn kit() -> Kit {
    Kit::new(testkit::api!(aerial_arm_plant), Plant::described())
}

/// Restores the initial state this often, so that long benchmark runs stay near the case
/// study's hover (the restore is not timed).
const RESTORE_EVERY: u64 = 2_000;

fn plant(c: &mut Criterion) {
    let k = kit();
    let h = k.step_size();
    let mut g = c.benchmark_group("plant");
    // fmi2DoStep of 4 ms (4 RK4 steps of 1 ms), noise on, hover inputs.
    let i = k.initialized();
    let mut s0 = i.get_state();
    g.bench_function("fmi2DoStep_4ms", |b| {
        b.iter_custom(|iters| {
            i.timed_steps(s0, h, iters, RESTORE_EVERY, |t| {
                // SAFETY: a live instance.
                let r = unsafe { (k.api.do_step)(i.c(), black_box(t), h, 1) };
                debug_assert_eq!(r, 0);
            })
        })
    });
    // fmi2GetReal of 20 outputs (p_b, phi_b, dphi_b, q, true_p_b[1..3], true_phi_b[1..3]).
    let vrs: Vec<u32> = k
        .declaration()
        .variables
        .iter()
        .filter(|v| v.causality == testkit::Causality::Output)
        .take(20)
        .map(|v| v.value_reference)
        .collect();
    assert_eq!(vrs.len(), 20);
    let mut out = [0.0f64; 20];
    // After a step the outputs are recomputed on the first read; later reads are the copy.
    assert_eq!(i.step(i.time(), h), Status::Ok);
    g.bench_function("fmi2GetReal_20", |b| {
        b.iter(|| {
            // SAFETY: arrays of 20 elements.
            unsafe { (k.api.get_real)(i.c(), black_box(vrs.as_ptr()), 20, out.as_mut_ptr()) }
        })
    });
    // A master's cycle: fmi2SetReal of the 9 commands, fmi2DoStep, fmi2GetReal of the 14
    // measurements.
    let u: Vec<u32> = k
        .vars(testkit::Causality::Input, testkit::BaseType::Real)
        .iter()
        .map(|v| v.value_reference)
        .collect();
    let u0: Vec<f64> = u.iter().map(|&vr| i.get_reals_vr(&[vr]).1[0]).collect();
    let mut m = [0.0f64; 14];
    g.bench_function("cycle_set9_doStep_get14", |b| {
        b.iter_custom(|iters| {
            i.timed_steps(s0, h, iters, RESTORE_EVERY, |t| {
                // SAFETY: arrays of the given lengths.
                unsafe {
                    (k.api.set_real)(i.c(), u.as_ptr(), u.len(), black_box(u0.as_ptr()));
                    (k.api.do_step)(i.c(), t, h, 1);
                    (k.api.get_real)(i.c(), vrs.as_ptr(), 14, m.as_mut_ptr());
                }
            })
        })
    });
    g.finish();
    assert_eq!(i.free_state(&mut s0), Status::Ok);
}

criterion_group!(benches, plant);
criterion_main!(benches);
