//! Wall time of the DDE integrator over 60 s of simulated time stepped at 1 ms communication
//! intervals (as an FMU importer would), for the scalar test problem `y' = -y(t - 1)` and a
//! 6-state stiff-ish linear DDE (eigenvalues from -3 to -1000, delay 50 ms like the stance
//! model, forced so it does not decay to zero). Run: `cargo bench --bench dde`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::SMatrix;
use reflex_dde::test_problems::NegativeFeedback;
use reflex_dde::{DdeSystem, Solver, SolverOptions};
use std::hint::black_box;

/// `x' = A x + B x(t - 0.05) + u(t)` with `A` upper bidiagonal (stiff diagonal) and a delayed
/// feedback loop in `B`.
struct StiffLinear {
    a: SMatrix<f64, 6, 6>,
    b: SMatrix<f64, 6, 6>,
}

impl StiffLinear {
    fn new() -> Self {
        let mut a = SMatrix::<f64, 6, 6>::zeros();
        for (i, d) in [-1000.0, -300.0, -100.0, -30.0, -10.0, -3.0].into_iter().enumerate() {
            a[(i, i)] = d;
            if i + 1 < 6 {
                a[(i, i + 1)] = 1.0;
            }
        }
        let mut b = SMatrix::<f64, 6, 6>::zeros();
        b[(5, 0)] = -2.0;
        b[(0, 5)] = 1.0;
        b[(2, 4)] = 0.5;
        StiffLinear { a, b }
    }
}

impl DdeSystem<6> for StiffLinear {
    fn delay(&self) -> f64 {
        0.05
    }
    fn rhs(&self, t: f64, x: &[f64; 6], xd: &[f64; 6]) -> [f64; 6] {
        let x = nalgebra::SVector::<f64, 6>::from(*x);
        let xd = nalgebra::SVector::<f64, 6>::from(*xd);
        let mut f = self.a * x + self.b * xd;
        f[0] += (3.0 * t).cos();
        f[5] += t.sin();
        f.into()
    }
    fn jacobian(&self, _t: f64, _x: &[f64; 6], _xd: &[f64; 6]) -> SMatrix<f64, 6, 6> {
        self.a
    }
}

const T_END: f64 = 60.0;
const H_COMM: f64 = 1e-3;

fn run<const N: usize, S: DdeSystem<N>>(system: &S, x0: [f64; N], max_delay: f64, h_comm: f64) -> Solver<N> {
    let options = SolverOptions { rtol: 1e-6, atol: 1e-9, ..SolverOptions::default() };
    let mut solver = Solver::new(0.0, x0, max_delay, options);
    let n = (T_END / h_comm).round() as usize;
    for k in 1..=n {
        solver.solve_to(system, k as f64 * h_comm).expect("integration succeeds");
    }
    solver
}

fn report<const N: usize>(name: &str, s: &Solver<N>) {
    let st = s.stats();
    eprintln!(
        "{name}: {} steps ({:.0}/s), {} rejected, {} rhs, {} Jacobians, {} LU",
        st.steps,
        st.steps as f64 / T_END,
        st.rejected_steps,
        st.rhs_evaluations,
        st.jacobian_evaluations,
        st.lu_decompositions
    );
}

fn benches(c: &mut Criterion) {
    let scalar = NegativeFeedback;
    let stiff = StiffLinear::new();
    report("scalar, 1 ms communication", &run(&scalar, [1.0], 1.0, H_COMM));
    report("scalar, free stepping", &run(&scalar, [1.0], 1.0, T_END));
    report("6-state stiff, 1 ms communication", &run(&stiff, [0.0; 6], 0.05, H_COMM));
    report("6-state stiff, free stepping", &run(&stiff, [0.0; 6], 0.05, T_END));

    let mut group = c.benchmark_group("dde_60s_1ms");
    group.sample_size(10);
    group.bench_function("scalar_y'=-y(t-1)", |b| b.iter(|| black_box(run(&scalar, [1.0], 1.0, H_COMM))));
    group.bench_function("stiff_linear_6", |b| b.iter(|| black_box(run(&stiff, [0.0; 6], 0.05, H_COMM))));
    group.finish();
}

criterion_group!(dde, benches);
criterion_main!(dde);
