//! Angle wrapping into `(−π, π]`.

use std::f64::consts::PI;

use nalgebra::DVector;

/// `θ` wrapped into `(−π, π]`.
pub fn wrap_angle(theta: f64) -> f64 {
    let w = (theta + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid maps to [−π, π); move −π to +π so the interval is (−π, π].
    if w <= -PI { w + 2.0 * PI } else { w }
}

/// Wraps the listed coordinates of `x` in place.
pub fn wrap_angles(x: &mut DVector<f64>, angle_coordinates: &[usize]) {
    for &i in angle_coordinates {
        if i < x.len() {
            x[i] = wrap_angle(x[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_lands_in_the_half_open_interval_and_preserves_the_angle() {
        for k in -50..=50 {
            let theta = 0.37 * k as f64;
            let w = wrap_angle(theta);
            assert!(w > -PI && w <= PI, "{theta} -> {w}");
            assert!((w.sin() - theta.sin()).abs() < 1e-12 && (w.cos() - theta.cos()).abs() < 1e-12);
        }
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(PI), PI);
    }
}
