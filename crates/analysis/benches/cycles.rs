//! Limit cycles of the stance model: one orbit (collocation from a settled simulation on the
//! adapted mesh, Floquet multipliers), at the cycle commands' start floor a_min = 1e-3 and at
//! the model default 1e-5 (with the homotopy in a_min), and a branch of 50 orbits continued
//! from the Hopf point at kv = 20 (mesh adapted to every orbit, multipliers of every orbit).

use criterion::{criterion_group, criterion_main, Criterion};
use reflex_analysis::cycles::stance::{analyse_orbit, settle, stance_branch, stance_continuation_options, CycleParameter, OrbitOptions, SettleOptions};
use reflex_analysis::cycles::PeriodicOrbit;
use reflex_model::{Params, N_STATES};
use std::hint::black_box;

fn one_orbit(c: &mut Criterion) {
    let mut group = c.benchmark_group("cycles");
    group.sample_size(10);
    for a_min in [1e-3, 1e-5] {
        let params = Params { kp: 300.0, kv: 20.0, a_min, ..Params::default() };
        let settled = settle(&params, &SettleOptions::default(), 2000).expect("oscillates");
        let options = OrbitOptions::default();
        let guess = PeriodicOrbit::from_samples(N_STATES, &settled.samples, settled.period, options.intervals, options.degree);
        group.bench_function(format!("orbit_adapted_and_floquet_kp300_kv20_L200_m4_amin{a_min:e}"), |b| b.iter(|| analyse_orbit(black_box(&params), &guess, &options).expect("converges")));
    }
    let params = Params { kp: 300.0, kv: 20.0, ..Params::default() };
    group.bench_function("orbit_settle_20s_simulation_kp300_kv20", |b| b.iter(|| settle(black_box(&params), &SettleOptions::default(), 2000).expect("oscillates")));
    let branch_params = Params { kv: 20.0, a_min: 1e-3, ..Params::default() };
    group.bench_function("branch_50_orbits_kv20_from_hopf_L150_m4_adapted", |b| {
        b.iter(|| {
            let opts = stance_continuation_options(CycleParameter::Kp, 151.4, 400.0, 50);
            let (_, branch) = stance_branch(black_box(&branch_params), CycleParameter::Kp, 20.0, 400.0, Some(opts)).expect("branch");
            assert_eq!(branch.points.len(), 50);
        })
    });
    group.finish();
}

criterion_group!(benches, one_orbit);
criterion_main!(benches);
