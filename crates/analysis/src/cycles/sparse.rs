//! Sparse linear algebra for the collocation systems: a triplet list and faer's sparse LU
//! with partial pivoting. The Jacobians have ~`n (m + 1) (1 + delayed)` entries per row
//! (thousands of unknowns, about 1 % filled), where a dense LU is cubic.

use super::CycleError;
use faer::prelude::Solve;
use faer::sparse::{SparseColMat, Triplet};

/// A square sparse matrix under assembly; duplicate entries are summed.
#[derive(Clone, Debug, Default)]
pub struct SparseMatrix {
    pub size: usize,
    pub entries: Vec<(usize, usize, f64)>,
}

impl SparseMatrix {
    pub fn new(size: usize) -> Self {
        SparseMatrix { size, entries: Vec::new() }
    }
    #[inline]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        if value != 0.0 {
            self.entries.push((row, col, value));
        }
    }
    pub fn is_finite(&self) -> bool {
        self.entries.iter().all(|e| e.2.is_finite())
    }
    /// `y = A x`.
    pub fn mul(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.size];
        for &(r, c, v) in &self.entries {
            y[r] += v * x[c];
        }
        y
    }
    /// LU factors of the matrix.
    pub fn factor(&self) -> Result<SparseLu, CycleError> {
        let triplets: Vec<Triplet<usize, usize, f64>> = self.entries.iter().map(|&(r, c, v)| Triplet::new(r, c, v)).collect();
        let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(self.size, self.size, &triplets)
            .map_err(|e| CycleError::Numerical(format!("sparse matrix assembly: {e:?}")))?;
        let lu = matrix.sp_lu().map_err(|e| CycleError::Numerical(format!("sparse LU failed (singular Jacobian?): {e:?}")))?;
        Ok(SparseLu { lu, size: self.size })
    }
}

/// A factorised sparse matrix.
pub struct SparseLu {
    lu: faer::sparse::linalg::solvers::Lu<usize, f64>,
    size: usize,
}

impl SparseLu {
    /// Solves `A X = B` for the `size x k` column-major right-hand sides in `b`.
    pub fn solve_columns(&self, b: &[f64], columns: usize) -> Result<Vec<f64>, CycleError> {
        let rhs = faer::Mat::<f64>::from_fn(self.size, columns, |i, j| b[j * self.size + i]);
        let x = self.lu.solve(&rhs);
        let mut out = Vec::with_capacity(self.size * columns);
        for j in 0..columns {
            for i in 0..self.size {
                out.push(x[(i, j)]);
            }
        }
        if out.iter().any(|v| !v.is_finite()) {
            return Err(CycleError::Numerical("singular Jacobian: the linear solve gave non-finite values".into()));
        }
        Ok(out)
    }
    pub fn solve(&self, b: &[f64]) -> Result<Vec<f64>, CycleError> {
        self.solve_columns(b, 1)
    }
}

/// LU of a sparse matrix `S` plus a few dense rows: the matrix solved is
/// `M = S + sum_r e_r d_r^T`, by the Sherman-Morrison-Woodbury formula
/// `x = y - Z (I + D^T Z)^-1 D^T y` with `S y = b`, `S Z = [e_r]`. The collocation systems
/// have dense rows (the integral phase condition, the arclength condition); left in the
/// sparse factorisation they make the pivoting fill the LU (a step far slower:
/// BENCHMARKS.md, 'Figures behind code comments'), so `S` holds a sparse stand-in
/// for each (one entry of it) and the rest is put back here.
pub struct BorderedLu {
    lu: SparseLu,
    rows: Vec<usize>,
    differences: Vec<Vec<f64>>,
    z: Vec<Vec<f64>>,
    capacitance_inverse: nalgebra::DMatrix<f64>,
}

impl BorderedLu {
    /// `sparse` must already hold the stand-in rows; `dense_rows` are `(row, d_r)`.
    pub fn new(sparse: &SparseMatrix, dense_rows: Vec<(usize, Vec<f64>)>) -> Result<Self, CycleError> {
        let lu = sparse.factor()?;
        let size = sparse.size;
        let k = dense_rows.len();
        let mut z = Vec::with_capacity(k);
        for (row, _) in &dense_rows {
            let mut e = vec![0.0; size];
            e[*row] = 1.0;
            z.push(lu.solve(&e)?);
        }
        let capacitance = nalgebra::DMatrix::from_fn(k, k, |i, j| {
            let d: f64 = dense_rows[i].1.iter().zip(&z[j]).map(|(a, b)| a * b).sum();
            if i == j { 1.0 + d } else { d }
        });
        let capacitance_inverse = capacitance
            .try_inverse()
            .ok_or_else(|| CycleError::Numerical("singular bordered system (phase or arclength condition degenerate)".into()))?;
        let (rows, differences) = dense_rows.into_iter().unzip();
        Ok(BorderedLu { lu, rows, differences, z, capacitance_inverse })
    }

    pub fn solve(&self, b: &[f64]) -> Result<Vec<f64>, CycleError> {
        let mut y = self.lu.solve(b)?;
        let dy: Vec<f64> = self.differences.iter().map(|d| d.iter().zip(&y).map(|(a, b)| a * b).sum()).collect();
        let k = self.rows.len();
        for j in 0..k {
            let coefficient: f64 = (0..k).map(|i| self.capacitance_inverse[(j, i)] * dy[i]).sum();
            for (yi, zi) in y.iter_mut().zip(&self.z[j]) {
                *yi -= coefficient * zi;
            }
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(CycleError::Numerical("bordered solve gave non-finite values".into()));
        }
        Ok(y)
    }
}

/// Splits the dense row `row` of `matrix` (entries already added) into a one-entry stand-in
/// (its largest entry) kept in the matrix, and the dense remainder returned.
pub fn split_dense_row(matrix: &mut SparseMatrix, row: usize) -> (usize, Vec<f64>) {
    let mut dense = vec![0.0; matrix.size];
    matrix.entries.retain(|&(r, c, v)| {
        if r == row {
            dense[c] += v;
            false
        } else {
            true
        }
    });
    let (pivot, _) = dense.iter().enumerate().fold((0, 0.0_f64), |best, (i, v)| if v.abs() > best.1 { (i, v.abs()) } else { best });
    let value = dense[pivot];
    matrix.add(row, pivot, value);
    dense[pivot] = 0.0;
    (row, dense)
}
