//! Benchmarks of the FMU-state functions of the AerialArmClosedLoop FMU (the three FMUs in one)
//! and of its components, through the exported C functions in-process: what a master that rolls
//! back (fmi2GetFMUstate / fmi2SetFMUstate every step) or checkpoints to disk
//! (fmi2SerializeFMUstate / fmi2DeSerializeFMUstate) pays. Run:
//! `cargo bench -p aerial-arm-fmu-closed-loop`.
#![allow(unsafe_code)]

use aerial_arm_fmi2::Slave;
use aerial_arm_fmu_testkit::{self as testkit, Kit, Status};
use aerial_arm_fmus::{ClosedLoop, Controller, Plant};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

/// The state functions of one FMU's instance after 100 steps of its own step size.
fn states(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    k: &Kit,
) {
    let i = k.initialized();
    let h = k.step_size();
    let mut t = i.time();
    for _ in 0..100 {
        assert_eq!(i.step(t, h), Status::Ok, "{:?}", i.errors());
        t += h;
    }
    let mut s = i.get_state();
    g.bench_function(BenchmarkId::new("fmi2GetFMUstate", name), |b| {
        b.iter(|| assert_eq!(i.get_state_into(&mut s), Status::Ok))
    });
    g.bench_function(BenchmarkId::new("fmi2SetFMUstate", name), |b| {
        b.iter(|| assert_eq!(i.set_state(s), Status::Ok))
    });
    let bytes = i.serialize(s);
    g.bench_function(BenchmarkId::new("fmi2SerializeFMUstate", name), |b| {
        b.iter(|| i.serialize(s))
    });
    let mut d = std::ptr::null_mut();
    g.bench_function(BenchmarkId::new("fmi2DeSerializeFMUstate", name), |b| {
        b.iter(|| assert_eq!(i.deserialize_into(&bytes, &mut d), Status::Ok))
    });
    assert_eq!(i.free_state(&mut d), Status::Ok);
    assert_eq!(i.free_state(&mut s), Status::Ok);
}

fn state(c: &mut Criterion) {
    let mut g = c.benchmark_group("state");
    let closed = Kit::new(
        testkit::api!(aerial_arm_closed_loop),
        ClosedLoop::described(),
    );
    states(&mut g, "closed_loop", &closed);
    states(&mut g, "controller", &Kit::generic::<Controller>());
    states(&mut g, "plant", &Kit::generic::<Plant>());
    g.finish();
}

criterion_group!(benches, state);
criterion_main!(benches);
