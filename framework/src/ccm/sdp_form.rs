//! Clarabel's conic form, assembled row by row (theory.md §4.3, "Clarabel form").
//!
//! `min ½xᵀPx + qᵀx` s.t. `s = b − Ax ∈ K`. A matrix inequality `G₀ + Σ_v x_v G_v ⪰ 0` of
//! order p is one `PSDTriangleConeT(p)` with rows `b = svec(G₀)`, `A_{:,v} = −svec(G_v)`; a
//! matrix equality `Σ_v x_v G_v = 0` is a `ZeroConeT` with `A_{:,v} = svec(G_v)`. `svec`
//! stacks the upper triangle column by column, off-diagonal entries times `√2`. The cones
//! appear in the order of their rows.

use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT;
use nalgebra::DMatrix;

/// `svec` index of entry `(r, c)`, `r ≤ c`, of a symmetric matrix.
pub(super) fn svec_index(r: usize, c: usize) -> usize {
    c * (c + 1) / 2 + r
}

/// The constraint rows built so far: `A` as triplets, `b`, and the cones.
#[derive(Default)]
pub(super) struct SdpForm {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

impl SdpForm {
    /// The next free row.
    pub(super) fn row(&self) -> usize {
        self.b.len()
    }

    /// Sets `A[(row, col)] = v`.
    pub(super) fn push(&mut self, row: usize, col: usize, v: f64) {
        self.rows.push(row);
        self.cols.push(col);
        self.vals.push(v);
    }

    /// Adds `sign · svec(g)` to column `col` from row `row0` on.
    pub(super) fn push_svec(&mut self, g: &DMatrix<f64>, sign: f64, row0: usize, col: usize) {
        let p = g.nrows();
        for c in 0..p {
            for r in 0..=c {
                let v = if r == c {
                    g[(r, c)]
                } else {
                    std::f64::consts::SQRT_2 * g[(r, c)]
                };
                if v.abs() > 1e-14 {
                    self.push(row0 + svec_index(r, c), col, sign * v);
                }
            }
        }
    }

    /// Closes a block of nonnegative rows with right-hand sides `b`.
    pub(super) fn close_nonnegative(&mut self, b: &[f64]) {
        self.b.extend_from_slice(b);
        self.cones.push(SupportedConeT::NonnegativeConeT(b.len()));
    }

    /// Closes a PSD block of order `p` with `b = 0`.
    pub(super) fn close_psd(&mut self, p: usize) {
        self.b.extend(std::iter::repeat_n(0.0, p * (p + 1) / 2));
        self.cones.push(SupportedConeT::PSDTriangleConeT(p));
    }

    /// Closes an equality block of `rows` rows with `b = 0`.
    pub(super) fn close_zero(&mut self, rows: usize) {
        self.b.extend(std::iter::repeat_n(0.0, rows));
        self.cones.push(SupportedConeT::ZeroConeT(rows));
    }

    /// `(A, b, cones)` for `variables` columns.
    pub(super) fn finish(
        self,
        variables: usize,
    ) -> (CscMatrix<f64>, Vec<f64>, Vec<SupportedConeT<f64>>) {
        let a =
            CscMatrix::new_from_triplets(self.b.len(), variables, self.rows, self.cols, self.vals);
        (a, self.b, self.cones)
    }
}
