//! Criterion benches of the stability analysis: one stability report (what the FMU runs
//! after initialisation and on every gain change), rightmost roots for one point, one whole
//! Hopf curve, the Fig. 7 family, and the whole `figures` set.

use criterion::{criterion_group, criterion_main, Criterion};
use reflex_analysis::figures::{gain_chart, GainChartRequest};
use reflex_analysis::hopf::{hopf_branch_of, SweepOptions};
use reflex_analysis::{rightmost_roots, stability_report, ReflexLoop, RootOptions};
use reflex_model::Params;
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let params = Params { kp: 1000.0, kv: 10.0, ..Params::default() };
    c.bench_function("stability_report (equilibrium + Jacobians + rightmost root + kp_min + K)", |b| {
        b.iter(|| stability_report(black_box(&params)).unwrap())
    });
    let reflex_loop = ReflexLoop::new(&params).unwrap();
    let dde = reflex_loop.dde_at_params().unwrap();
    c.bench_function("rightmost_roots, 1 root, N = 12", |b| {
        b.iter(|| rightmost_roots(black_box(&dde), 1, &RootOptions::default()).unwrap())
    });
    c.bench_function("rightmost_roots, 6 roots, N = 24 (CLI)", |b| {
        b.iter(|| rightmost_roots(black_box(&dde), 6, &RootOptions { nodes: 24 }).unwrap())
    });
    c.bench_function("Hopf curve with BT, turning point, fold-Hopf (tau = 50 ms)", |b| {
        b.iter(|| hopf_branch_of(black_box(&reflex_loop), &SweepOptions::default()).unwrap())
    });
    let mut fig7 = GainChartRequest::new(Params::default());
    fig7.taus = vec![0.0, 0.05, 0.1, 0.15];
    fig7.regions = false;
    c.bench_function("Fig. 7 family (4 delays, curves + special points + SVG)", |b| {
        b.iter(|| gain_chart(black_box(&fig7)).unwrap().spec.to_svg().unwrap())
    });
    let mut fig4 = GainChartRequest::new(Params::default());
    fig4.regions = true;
    c.bench_function("Fig. 4 with regions I-IV shaded (40 x 28 classifications)", |b| {
        b.iter(|| gain_chart(black_box(&fig4)).unwrap())
    });
    let dir = std::env::temp_dir().join("reflex-stance-bench-figures");
    std::fs::create_dir_all(&dir).unwrap();
    let mut group = c.benchmark_group("figures");
    group.sample_size(10);
    group.bench_function("all figures (Figs. 3-14, SVG + CSV + JSON)", |b| {
        b.iter(|| reflex_analysis::figures::write_all(&dir).unwrap())
    });
    group.finish();
}

criterion_group!(analysis, benches);
criterion_main!(analysis);
