//! Shaping of caller-provided output buffers.
//!
//! The [`cl1::ControlAffineSystem`] and [`cl1::Uncertainty`] methods write into buffers the
//! caller owns, which may arrive empty or of another shape. These helpers give a buffer the
//! required shape and zero it, allocating only when the shape is wrong, so that a control
//! step with correctly sized buffers does not allocate.

use nalgebra::{DMatrix, DVector};

/// Makes `out` a zero `rows × cols` matrix.
pub(crate) fn zeroed_matrix(out: &mut DMatrix<f64>, rows: usize, cols: usize) {
    if out.shape() == (rows, cols) {
        out.fill(0.0);
    } else {
        *out = DMatrix::zeros(rows, cols);
    }
}

/// Makes `out` a zero vector of length `len`.
pub(crate) fn zeroed_vector(out: &mut DVector<f64>, len: usize) {
    if out.len() == len {
        out.fill(0.0);
    } else {
        *out = DVector::zeros(len);
    }
}

/// Makes `lo` and `hi` zero `n × n` matrices and writes the interval `ranges[k].1` into entry
/// `ranges[k].0` of both (an enclosure of a Jacobian with its structural zeros).
pub(crate) fn write_ranges(
    lo: &mut DMatrix<f64>,
    hi: &mut DMatrix<f64>,
    n: usize,
    ranges: &[((usize, usize), cl1::numerics::Interval)],
) {
    zeroed_matrix(lo, n, n);
    zeroed_matrix(hi, n, n);
    for &((i, j), r) in ranges {
        lo[(i, j)] = r.lo;
        hi[(i, j)] = r.hi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrong_shapes_are_replaced_and_right_shapes_are_zeroed_in_place() {
        let mut m = DMatrix::from_element(3, 1, 7.0);
        zeroed_matrix(&mut m, 2, 4);
        assert_eq!(m, DMatrix::zeros(2, 4));
        let mut m = DMatrix::from_element(2, 4, 7.0);
        let before = m.as_ptr();
        zeroed_matrix(&mut m, 2, 4);
        assert_eq!(m, DMatrix::zeros(2, 4));
        assert_eq!(
            m.as_ptr(),
            before,
            "a right-sized buffer must not be reallocated"
        );

        let mut v = DVector::from_element(0, 1.0);
        zeroed_vector(&mut v, 6);
        assert_eq!(v, DVector::zeros(6));
        let mut v = DVector::from_element(6, 1.0);
        zeroed_vector(&mut v, 6);
        assert_eq!(v, DVector::zeros(6));
    }
}
