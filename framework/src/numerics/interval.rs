//! Closed intervals `[lo, hi]` with the few operations the systems' closed-form bounds need
//! (sum, product, scaling, `sin`, `cos`): each result contains every value the operation takes
//! on its argument intervals, so a formula evaluated on intervals encloses the formula's range
//! over the box. Rounding is covered by widening every result by a relative 10⁻¹² (plus
//! 10⁻³⁰⁰ absolute), far above the few ulps of error of one operation.
//!
//! Hand-written rather than a crate: these five operations are all that is needed, and the
//! interval crates on crates.io either need a C library (MPFR) or nightly features.

use std::ops::{Add, Mul, Neg, Sub};

/// A closed interval `[lo, hi]`, `lo ≤ hi`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

const WIDEN: f64 = 1e-12;

fn widen(lo: f64, hi: f64) -> Interval {
    let pad = |v: f64| WIDEN * v.abs() + 1e-300;
    Interval {
        lo: lo - pad(lo),
        hi: hi + pad(hi),
    }
}

impl Interval {
    /// `[lo, hi]` (the ends are swapped if given in the wrong order).
    pub fn new(lo: f64, hi: f64) -> Self {
        if lo <= hi {
            Self { lo, hi }
        } else {
            Self { lo: hi, hi: lo }
        }
    }

    /// The single point `v`.
    pub fn point(v: f64) -> Self {
        Self { lo: v, hi: v }
    }

    /// `max |x|` over the interval.
    pub fn abs_max(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// The range of `sin` over the interval.
    pub fn sin(self) -> Self {
        // sin = cos(· − π/2).
        (self - Interval::point(std::f64::consts::FRAC_PI_2)).cos()
    }

    /// The range of `cos` over the interval.
    pub fn cos(self) -> Self {
        use std::f64::consts::{PI, TAU};
        if !(self.lo.is_finite() && self.hi.is_finite()) || self.hi - self.lo >= TAU {
            return Interval::new(-1.0, 1.0);
        }
        let (a, b) = (self.lo.cos(), self.hi.cos());
        let (mut lo, mut hi) = (a.min(b), a.max(b));
        // Maxima at 2kπ, minima at (2k + 1)π inside the interval.
        let first_max = (self.lo / TAU).ceil() * TAU;
        if first_max <= self.hi {
            hi = 1.0;
        }
        let first_min = ((self.lo - PI) / TAU).ceil() * TAU + PI;
        if first_min <= self.hi {
            lo = -1.0;
        }
        let w = widen(lo, hi);
        Interval::new(w.lo.max(-1.0), w.hi.min(1.0))
    }

    /// `s · self` for a scalar `s`.
    pub fn scale(self, s: f64) -> Self {
        let (a, b) = (s * self.lo, s * self.hi);
        widen(a.min(b), a.max(b))
    }
}

impl Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        widen(self.lo + o.lo, self.hi + o.hi)
    }
}

impl Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        widen(self.lo - o.hi, self.hi - o.lo)
    }
}

impl Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        widen(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn enclosures_contain_every_sampled_value() {
        let mut rng = StdRng::seed_from_u64(1);
        for _ in 0..2000 {
            let a = rng.random_range(-8.0..8.0);
            let b = a + rng.random_range(0.0..4.0);
            let c = rng.random_range(-3.0..3.0);
            let d = c + rng.random_range(0.0..2.0);
            let (x, y) = (Interval::new(a, b), Interval::new(c, d));
            let (s, cs, p, q) = (x.sin(), x.cos(), x * y, x - y);
            for _ in 0..20 {
                let u = rng.random_range(a..=b);
                let v = rng.random_range(c..=d);
                assert!(s.lo <= u.sin() && u.sin() <= s.hi, "sin {x:?} {u}");
                assert!(cs.lo <= u.cos() && u.cos() <= cs.hi, "cos {x:?} {u}");
                assert!(p.lo <= u * v && u * v <= p.hi);
                assert!(q.lo <= u - v && u - v <= q.hi);
            }
        }
    }

    #[test]
    fn cos_is_tight_away_from_its_extrema() {
        let r = Interval::new(0.2, 0.5).cos();
        assert!((r.lo - 0.5f64.cos()).abs() < 1e-9 && (r.hi - 0.2f64.cos()).abs() < 1e-9);
        let r = Interval::new(-0.1, 0.1).cos();
        assert_eq!(r.hi, 1.0);
        let r = Interval::new(3.0, 3.3).cos();
        assert_eq!(r.lo, -1.0);
    }
}
