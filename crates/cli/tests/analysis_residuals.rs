//! The residual reported with each characteristic root is measured: `roots` once printed
//! exactly 0.0 for every root, because the SVD sets singular values below
//! `eps * max|Delta_ij|` to 0. Here the residual of a converged root is small but positive,
//! a point that is no root shows a large one, and both agree with two computations that
//! share nothing with [`LinearDde::residual`]: `|det Delta|` over the product of the other
//! singular values, and the SVD of the real 12x12 form of `Delta`.

use nalgebra::DMatrix;
use reflex_analysis::{rightmost_roots, LinearDde, ReflexLoop, RootOptions, C64};
use reflex_model::Params;

fn reference_dde() -> LinearDde {
    ReflexLoop::new(&Params::default()).unwrap().dde_at_params().unwrap()
}

/// The denominator of the relative backward error (Frobenius norms of the terms).
fn scale(dde: &LinearDde, lambda: C64) -> f64 {
    lambda.norm() + dde.a0.norm() + dde.a1.norm() * (-lambda.re * dde.tau).exp()
}

/// sigma_min from the determinant: |det Delta| = prod sigma_i, with the n - 1 largest
/// singular values (well above rounding, so the SVD's are accurate) divided out. Valid
/// while sigma_min is far below sigma_(n-1).
fn residual_from_determinant(dde: &LinearDde, lambda: C64) -> f64 {
    let delta = dde.characteristic_matrix(lambda);
    let det = delta.clone().lu().determinant().norm();
    let mut sigma: Vec<f64> = delta.singular_values().iter().copied().collect();
    sigma.sort_by(|a, b| b.partial_cmp(a).unwrap());
    let others: f64 = sigma[..sigma.len() - 1].iter().product();
    det / others / scale(dde, lambda)
}

/// sigma_min from the real form [[Re, -Im], [Im, Re]] of Delta, whose singular values are
/// Delta's, each twice. Valid while sigma_min is well above eps * sigma_max.
fn residual_from_real_form(dde: &LinearDde, lambda: C64) -> f64 {
    let delta = dde.characteristic_matrix(lambda);
    let n = delta.nrows();
    let real = DMatrix::from_fn(2 * n, 2 * n, |i, j| {
        let z = delta[(i % n, j % n)];
        match (i < n, j < n) {
            (true, true) | (false, false) => z.re,
            (true, false) => -z.im,
            (false, true) => z.im,
        }
    });
    real.singular_values().min() / scale(dde, lambda)
}

fn rightmost(dde: &LinearDde) -> C64 {
    let roots = rightmost_roots(dde, 3, &RootOptions { nodes: 24 }).unwrap();
    C64::new(roots[0].re, roots[0].im)
}

#[test]
fn a_converged_root_has_a_small_positive_residual_and_a_perturbed_one_a_large_one() {
    let dde = reference_dde();
    let root = rightmost(&dde);
    let at_root = dde.residual(root);
    assert!(at_root > 0.0 && at_root < 1e-14, "residual {at_root:e} at the root {root}");
    // Off the root the residual grows in proportion to the distance (a simple root).
    let mut previous = at_root;
    for k in [10, 8, 6, 4] {
        let delta = 10f64.powi(-k) * root.norm();
        let off = dde.residual(root + C64::new(delta, delta));
        assert!(off > 1e3 * at_root && off > previous, "10^-{k}: {off:e} vs {previous:e} closer in");
        previous = off;
    }
    let (near, far) = (dde.residual(root + C64::from(1e-6)), dde.residual(root + C64::from(1e-5)));
    assert!((far / near - 10.0).abs() < 1e-3, "not linear in the distance: {near:e}, {far:e}");
    // A point that is no root at all.
    assert!(dde.residual(root + C64::new(1.0, 1.0)) > 1e-4);
}

#[test]
fn the_residual_matches_the_determinant_and_the_real_form_svd() {
    let dde = reference_dde();
    let root = rightmost(&dde);
    for k in [9, 7, 5, 3] {
        let lambda = root + C64::new(1.0, -0.5) * (10f64.powi(-k) * root.norm());
        let (ours, by_det) = (dde.residual(lambda), residual_from_determinant(&dde, lambda));
        assert!((ours / by_det - 1.0).abs() < 1e-6, "10^-{k}: {ours:e} vs |det| {by_det:e}");
        // The SVD's absolute error is ~eps sigma_max, i.e. ~eps relative to the terms.
        let by_real = residual_from_real_form(&dde, lambda);
        let allowed = 1e-6 + 100.0 * f64::EPSILON / ours;
        assert!((ours / by_real - 1.0).abs() < allowed, "10^-{k}: {ours:e} vs real form {by_real:e}");
    }
    // At the root all are rounding: none claims more than 1e-14 of the terms.
    let (ours, by_det) = (dde.residual(root), residual_from_determinant(&dde, root));
    assert!(ours < 1e-14 && by_det < 1e-14, "{ours:e}, {by_det:e}");
}

#[test]
fn the_cli_prints_measured_residuals() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_reflex-stance")).args(["roots", "--json"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let roots = json["roots"].as_array().unwrap();
    assert!(roots.len() >= 6);
    for r in roots {
        let residual = r["residual"].as_f64().unwrap();
        assert!(residual > 0.0 && residual < 1e-13, "{r}");
    }
}
