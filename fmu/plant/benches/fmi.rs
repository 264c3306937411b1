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

/// Restores the initial state this often (every 0.4 s of simulated time), so that long
/// benchmark runs stay near the case study's hover: the open-loop plant drifts into a tumble
/// within seconds, where the error-controlled integrator takes more steps (the restore is not
/// timed).
const RESTORE_EVERY: u64 = 100;

fn plant(c: &mut Criterion) {
    let k = kit();
    let h = k.step_size();
    let mut g = c.benchmark_group("plant");
    // fmi2DoStep of 4 ms at the default tolerance, noise on, hover inputs.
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

/// The plant's step without FMI, at the default tolerance (error-controlled DOPRI5) against the
/// fixed scheme it replaced (classical RK4 in 2 ms steps, here on the floating base: the same
/// number of right-hand-side evaluations as the Euler-angle plant), on the case study's closed
/// loop inputs near hover (noise off, hover inputs with a small oscillation).
fn integrators(c: &mut Criterion) {
    use aerial_arm_sim::{Plant as SimPlant, PlantConfig};
    let kit = kit();
    let mut g = c.benchmark_group("plant_step_4ms");
    for (name, fixed, tolerance) in [
        ("dopri5_tol_1e-8_default", 0.0, 1e-8),
        ("dopri5_tol_1e-6", 0.0, 1e-6),
        ("dopri5_tol_1e-10", 0.0, 1e-10),
        ("rk4_fixed_2ms", 2e-3, 1e-8),
    ] {
        let mut cfg = PlantConfig::default();
        cfg.noise.enabled = false;
        cfg.fixed_step = fixed;
        cfg.tolerance = tolerance;
        let start = SimPlant::new(cfg).unwrap();
        let i = kit.initialized();
        let f0 = nalgebra::Vector4::from_fn(|k, _| i.get_real(&format!("rotor_thrust[{}]", k + 1)));
        let t0 = nalgebra::SVector::<f64, 5>::from_fn(|k, _| {
            i.get_real(&format!("joint_torque[{}]", k + 1))
        });
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut p = start.clone();
                let mut total = std::time::Duration::ZERO;
                for n in 0..iters {
                    if n % RESTORE_EVERY == 0 {
                        p = start.clone();
                    }
                    let w = 0.05 * (n as f64 * 0.1).sin();
                    let f = f0 + nalgebra::Vector4::new(w, -w, w, -w);
                    let t = std::time::Instant::now();
                    p.step(black_box(&f), &t0, 0.004).unwrap();
                    total += t.elapsed();
                }
                total
            })
        });
        let mut p = start.clone();
        for n in 0..1000 {
            let w = 0.05 * (n as f64 * 0.1).sin();
            p.step(&(f0 + nalgebra::Vector4::new(w, -w, w, -w)), &t0, 0.004)
                .unwrap();
        }
        let s = p.integration_stats();
        eprintln!(
            "{name}: {:.2} accepted and {:.2} rejected steps, {:.1} evaluations per 4 ms step",
            s.accepted as f64 / 1000.0,
            s.rejected as f64 / 1000.0,
            s.evaluations as f64 / 1000.0
        );
    }
    g.finish();
}

criterion_group!(benches, plant, integrators);
criterion_main!(benches);
