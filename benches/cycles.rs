//! Limit cycles of the stance model: one orbit (collocation from a settled simulation,
//! Floquet multipliers) and a branch of 50 orbits continued from the Hopf point at kv = 20.

use criterion::{criterion_group, criterion_main, Criterion};
use reflex_stance::analysis::cycles::stance::{analyse_orbit, settle, stance_branch, stance_continuation_options, CycleParameter, OrbitOptions, SettleOptions};
use reflex_stance::analysis::cycles::PeriodicOrbit;
use reflex_stance::model::{Params, N_STATES};
use std::hint::black_box;

fn one_orbit(c: &mut Criterion) {
    let params = Params { kp: 300.0, kv: 20.0, a_min: 1e-3, ..Params::default() };
    let settled = settle(&params, &SettleOptions::default(), 2000).expect("oscillates");
    let options = OrbitOptions::default();
    let guess = PeriodicOrbit::from_samples(N_STATES, &settled.samples, settled.period, options.intervals, options.degree);
    let mut group = c.benchmark_group("cycles");
    group.sample_size(10);
    group.bench_function("orbit_collocation_and_floquet_kp300_kv20_L100_m4", |b| b.iter(|| analyse_orbit(black_box(&params), &guess, &options).expect("converges")));
    group.bench_function("orbit_settle_20s_simulation_kp300_kv20", |b| b.iter(|| settle(black_box(&params), &SettleOptions::default(), 2000).expect("oscillates")));
    let branch_params = Params { kv: 20.0, a_min: 1e-3, ..Params::default() };
    group.bench_function("branch_50_orbits_kv20_from_hopf_L40_m4", |b| {
        b.iter(|| {
            let mut opts = stance_continuation_options(CycleParameter::Kp, 151.4, 400.0, 50);
            opts.max_step = 4.0;
            let (_, branch) = stance_branch(black_box(&branch_params), CycleParameter::Kp, 20.0, 400.0, Some(opts)).expect("branch");
            assert_eq!(branch.points.len(), 50);
        })
    });
    group.finish();
}

criterion_group!(benches, one_orbit);
criterion_main!(benches);
