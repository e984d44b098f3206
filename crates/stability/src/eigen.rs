//! Eigenvalues (only) of a small dense real matrix: balancing, reduction to upper Hessenberg
//! form by stabilised elementary similarity transformations, and the Francis double-shift
//! QR iteration (EISPACK `balanc`/`elmhes`/`hqr`, as in Press et al., Numerical Recipes,
//! Sect. 11.5-11.6).
//!
//! Why not nalgebra's `Schur`: for the 30-50 square generator matrices of `roots.rs` it
//! is several times slower than this, which is what makes a stability report fit in a
//! fraction of a millisecond (crates/analysis/benches/analysis.rs; the figures: BENCHMARKS.md,
//! 'Figures behind code comments' and 'Analysis: roots, Hopf curves, figures').
//! faer was tried and not faster at this size. Tests compare the two on random matrices.

use super::linear_dde::C64;
use super::AnalysisError;
use nalgebra::DMatrix;

/// Row-major `n x n` storage with 1-based indexing (the algorithms are transcribed from
/// their 1-based form; this keeps the translation checkable line by line).
struct Square {
    n: usize,
    data: Vec<f64>,
}

impl Square {
    #[inline(always)]
    fn at(&self, i: usize, j: usize) -> f64 {
        self.data[(i - 1) * self.n + (j - 1)]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[(i - 1) * self.n + (j - 1)] = v;
    }
    #[inline(always)]
    fn add(&mut self, i: usize, j: usize, v: f64) {
        self.data[(i - 1) * self.n + (j - 1)] += v;
    }
}

const MAX_ITERATIONS_PER_EIGENVALUE: usize = 60;

fn elmhes(a: &mut Square) {
    let n = a.n;
    for m in 2..n {
        let mut x: f64 = 0.0;
        let mut i = m;
        for j in m..=n {
            if a.at(j, m - 1).abs() > x.abs() {
                x = a.at(j, m - 1);
                i = j;
            }
        }
        if i != m {
            for j in (m - 1)..=n {
                let t = a.at(i, j);
                a.set(i, j, a.at(m, j));
                a.set(m, j, t);
            }
            for j in 1..=n {
                let t = a.at(j, i);
                a.set(j, i, a.at(j, m));
                a.set(j, m, t);
            }
        }
        if x != 0.0 {
            for i in (m + 1)..=n {
                let mut y = a.at(i, m - 1);
                if y != 0.0 {
                    y /= x;
                    a.set(i, m - 1, y);
                    for j in m..=n {
                        let v = y * a.at(m, j);
                        a.add(i, j, -v);
                    }
                    for j in 1..=n {
                        let v = y * a.at(j, i);
                        a.add(j, m, v);
                    }
                }
            }
        }
    }
    // The multipliers left below the subdiagonal are not part of the Hessenberg matrix.
    for i in 3..=n {
        for j in 1..(i - 1) {
            a.set(i, j, 0.0);
        }
    }
}

fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 { a.abs() } else { -a.abs() }
}

/// Eigenvalues of the upper Hessenberg matrix `a` (destroyed).
#[allow(unused_assignments)] // the transcription keeps the scratch variables of the original
fn hqr(a: &mut Square) -> Result<Vec<C64>, AnalysisError> {
    let n = a.n;
    let mut wr = vec![0.0; n + 1];
    let mut wi = vec![0.0; n + 1];
    let mut anorm: f64 = 0.0;
    for i in 1..=n {
        for j in i.saturating_sub(1).max(1)..=n {
            anorm += a.at(i, j).abs();
        }
    }
    let mut nn = n;
    let mut t: f64 = 0.0;
    let (mut p, mut q, mut r): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut x, mut y, mut z): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut s, mut w): (f64, f64) = (0.0, 0.0);
    while nn >= 1 {
        let mut its = 0;
        loop {
            let mut l = nn;
            while l >= 2 {
                s = a.at(l - 1, l - 1).abs() + a.at(l, l).abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a.at(l, l - 1).abs() + s == s {
                    a.set(l, l - 1, 0.0);
                    break;
                }
                l -= 1;
            }
            x = a.at(nn, nn);
            if l == nn {
                wr[nn] = x + t;
                wi[nn] = 0.0;
                nn -= 1;
            } else {
                y = a.at(nn - 1, nn - 1);
                w = a.at(nn, nn - 1) * a.at(nn - 1, nn);
                if l == nn - 1 {
                    p = 0.5 * (y - x);
                    q = p * p + w;
                    z = q.abs().sqrt();
                    x += t;
                    if q >= 0.0 {
                        z = p + sign(z, p);
                        wr[nn - 1] = x + z;
                        wr[nn] = x + z;
                        if z != 0.0 {
                            wr[nn] = x - w / z;
                        }
                        wi[nn - 1] = 0.0;
                        wi[nn] = 0.0;
                    } else {
                        wr[nn - 1] = x + p;
                        wr[nn] = x + p;
                        wi[nn - 1] = -z;
                        wi[nn] = z;
                    }
                    nn -= 2;
                } else {
                    if its == MAX_ITERATIONS_PER_EIGENVALUE {
                        return Err(AnalysisError::Numerical(format!(
                            "QR iteration did not converge on the {n}x{n} generator matrix"
                        )));
                    }
                    if its == 10 || its == 20 || its == 40 {
                        // Exceptional shift.
                        t += x;
                        for i in 1..=nn {
                            a.add(i, i, -x);
                        }
                        s = a.at(nn, nn - 1).abs() + a.at(nn - 1, nn - 2).abs();
                        x = 0.75 * s;
                        y = x;
                        w = -0.4375 * s * s;
                    }
                    its += 1;
                    let mut m = nn - 2;
                    loop {
                        z = a.at(m, m);
                        r = x - z;
                        s = y - z;
                        p = (r * s - w) / a.at(m + 1, m) + a.at(m, m + 1);
                        q = a.at(m + 1, m + 1) - z - r - s;
                        r = a.at(m + 2, m + 1);
                        s = p.abs() + q.abs() + r.abs();
                        p /= s;
                        q /= s;
                        r /= s;
                        if m == l {
                            break;
                        }
                        let u = a.at(m, m - 1).abs() * (q.abs() + r.abs());
                        let v = p.abs() * (a.at(m - 1, m - 1).abs() + z.abs() + a.at(m + 1, m + 1).abs());
                        if u + v == v {
                            break;
                        }
                        m -= 1;
                    }
                    for i in (m + 2)..=nn {
                        a.set(i, i - 2, 0.0);
                        if i != m + 2 {
                            a.set(i, i - 3, 0.0);
                        }
                    }
                    let mut k = m;
                    while k < nn {
                        if k != m {
                            p = a.at(k, k - 1);
                            q = a.at(k + 1, k - 1);
                            r = 0.0;
                            if k != nn - 1 {
                                r = a.at(k + 2, k - 1);
                            }
                            x = p.abs() + q.abs() + r.abs();
                            if x != 0.0 {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        s = sign((p * p + q * q + r * r).sqrt(), p);
                        if s != 0.0 {
                            if k == m {
                                if l != m {
                                    a.set(k, k - 1, -a.at(k, k - 1));
                                }
                            } else {
                                a.set(k, k - 1, -s * x);
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            z = r / s;
                            q /= p;
                            r /= p;
                            for j in k..=nn {
                                p = a.at(k, j) + q * a.at(k + 1, j);
                                if k != nn - 1 {
                                    p += r * a.at(k + 2, j);
                                    a.add(k + 2, j, -p * z);
                                }
                                a.add(k + 1, j, -p * y);
                                a.add(k, j, -p * x);
                            }
                            let mmin = if nn < k + 3 { nn } else { k + 3 };
                            for i in l..=mmin {
                                p = x * a.at(i, k) + y * a.at(i, k + 1);
                                if k != nn - 1 {
                                    p += z * a.at(i, k + 2);
                                    a.add(i, k + 2, -p * r);
                                }
                                a.add(i, k + 1, -p * q);
                                a.add(i, k, -p);
                            }
                        }
                        k += 1;
                    }
                }
            }
            if nn < 2 || l + 1 >= nn {
                break;
            }
        }
    }
    Ok((1..=n).map(|i| C64::new(wr[i], wi[i])).collect())
}

/// All eigenvalues of the (already balanced or not) real square matrix `m`.
pub fn hessenberg_qr_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
    let n = m.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(AnalysisError::Numerical("matrix with non-finite entries".into()));
    }
    let mut a = Square { n, data: vec![0.0; n * n] };
    for i in 0..n {
        for j in 0..n {
            a.data[i * n + j] = m[(i, j)];
        }
    }
    if n == 1 {
        return Ok(vec![C64::from(a.data[0])]);
    }
    elmhes(&mut a);
    hqr(&mut a)
}
