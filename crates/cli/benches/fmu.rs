//! Whole-FMU benchmarks through the C API of the packed FMU (run `cargo run --release -- pack`
//! first): a 60 s perturbed-stance experiment at 1 ms communication steps with a
//! pseudo-random ankle torque, at the reference gains and in the clonus region; and the cost
//! of one fmi2DoStep that does almost no work.

use criterion::{criterion_group, criterion_main, Criterion};
use reflex_cli::importer::LoadedFmu;
use reflex_cli::pack::default_fmu_path;
use std::time::Duration;

/// Piecewise-constant pseudo-random torque in [-amplitude, amplitude] N.m, a new value every
/// `hold` seconds (xorshift64, fixed seed: every run sees the same signal).
pub fn random_torque(steps: usize, step: f64, hold: f64, amplitude: f64) -> Vec<f64> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut value = 0.0;
    let per_hold = (hold / step).round().max(1.0) as usize;
    (0..steps)
        .map(|k| {
            if k % per_hold == 0 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                value = amplitude * ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0);
            }
            value
        })
        .collect()
}

fn experiment(fmu: &std::path::Path, gains: (f64, f64), torque: &[f64], step: f64) -> f64 {
    let mut instance = LoadedFmu::open(fmu, "bench").expect("packed FMU loads");
    instance.set_real("kp", gains.0).unwrap();
    instance.set_real("kv", gains.1).unwrap();
    instance.initialize(0.0, None).unwrap();
    let theta = [instance.value_reference("theta").unwrap()];
    let m_p = [instance.value_reference("M_p").unwrap()];
    let mut out = [0.0];
    let mut sway = 0.0f64;
    for (k, m) in torque.iter().enumerate() {
        // By value reference: set_real by name formats a message per call (importer cost).
        instance.set_reals(&m_p, &[*m]).unwrap();
        if instance.do_step(k as f64 * step, step).unwrap() != 0 {
            break;
        }
        instance.get_reals(&theta, &mut out).unwrap();
        sway = sway.max(out[0].abs());
    }
    sway
}

fn bench_fmu(c: &mut Criterion) {
    let fmu = default_fmu_path().unwrap();
    assert!(fmu.is_file(), "{} missing: run `cargo run --release -- pack` first", fmu.display());
    let step = 1e-3;
    let torque = random_torque(60_000, step, 0.05, 5.0);
    let mut group = c.benchmark_group("fmu_60s_1ms");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("reference kp=50 kv=10", |b| b.iter(|| experiment(&fmu, (50.0, 10.0), &torque, step)));
    let small = random_torque(60_000, step, 0.05, 0.5);
    group.bench_function("clonus kp=300 kv=20", |b| b.iter(|| experiment(&fmu, (300.0, 20.0), &small, step)));
    group.finish();

    let mut instance = LoadedFmu::open(&fmu, "tiny").unwrap();
    instance.initialize(0.0, None).unwrap();
    let mut t = 0.0;
    let h = 1e-6;
    let mut k = 0u64;
    c.bench_function("fmi2DoStep 1 us at rest", |b| {
        b.iter(|| {
            instance.do_step(t, h).unwrap();
            k += 1;
            t = k as f64 * h;
        })
    });
}

criterion_group!(benches, bench_fmu);
criterion_main!(benches);
