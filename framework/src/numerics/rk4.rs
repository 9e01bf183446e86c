//! The classical fourth-order Runge–Kutta step with a preallocated workspace.
//!
//! `x⁺ = x + h/6 (k₁ + 2k₂ + 2k₃ + k₄)` with `k₁ = F(x)`, `k₂ = F(x + h/2 k₁)`,
//! `k₃ = F(x + h/2 k₂)`, `k₄ = F(x + h k₃)`; local error `O(h⁵)`, global `O(h⁴)`.
//! Used by the simulator (the plant, theory.md §9 "Sampling time and simulation") and by the
//! planners' discretisation (theory.md §8.1), so both integrate the same way.

use nalgebra::DVector;

/// RK4 integrator state: four stage vectors and a scratch vector, reused every step so that
/// a step does not allocate.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: DVector<f64>,
    k2: DVector<f64>,
    k3: DVector<f64>,
    k4: DVector<f64>,
    tmp: DVector<f64>,
}

impl Rk4 {
    /// A workspace for states of dimension `n`.
    pub fn new(n: usize) -> Self {
        Self {
            k1: DVector::zeros(n),
            k2: DVector::zeros(n),
            k3: DVector::zeros(n),
            k4: DVector::zeros(n),
            tmp: DVector::zeros(n),
        }
    }

    /// Advances `x` by one step `h` of `ẋ = F(x)`, where `deriv(x, out)` writes `F(x)`.
    pub fn step(
        &mut self,
        x: &mut DVector<f64>,
        h: f64,
        mut deriv: impl FnMut(&DVector<f64>, &mut DVector<f64>),
    ) {
        self.step_in_time(x, h, |_, x, out| deriv(x, out));
    }

    /// Advances `x` by one step `h` of the non-autonomous `ẋ = F(s, x)`, `s ∈ [0, h]` the time
    /// since the step began: `deriv(s, x, out)` is called at `s = 0, h/2, h/2, h`.
    pub fn step_in_time(
        &mut self,
        x: &mut DVector<f64>,
        h: f64,
        mut deriv: impl FnMut(f64, &DVector<f64>, &mut DVector<f64>),
    ) {
        deriv(0.0, x, &mut self.k1);
        self.tmp.copy_from(x);
        self.tmp.axpy(0.5 * h, &self.k1, 1.0);
        deriv(0.5 * h, &self.tmp, &mut self.k2);
        self.tmp.copy_from(x);
        self.tmp.axpy(0.5 * h, &self.k2, 1.0);
        deriv(0.5 * h, &self.tmp, &mut self.k3);
        self.tmp.copy_from(x);
        self.tmp.axpy(h, &self.k3, 1.0);
        deriv(h, &self.tmp, &mut self.k4);
        x.axpy(h / 6.0, &self.k1, 1.0);
        x.axpy(h / 3.0, &self.k2, 1.0);
        x.axpy(h / 3.0, &self.k3, 1.0);
        x.axpy(h / 6.0, &self.k4, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Global error of RK4 on the harmonic oscillator falls 16× when the step halves.
    #[test]
    fn global_error_is_fourth_order() {
        let exact = |t: f64| (t.cos(), -t.sin());
        let err = |steps: usize| {
            let h = 2.0 / steps as f64;
            let mut x = DVector::from_vec(vec![1.0, 0.0]);
            let mut rk = Rk4::new(2);
            for _ in 0..steps {
                rk.step(&mut x, h, |x, d| {
                    d[0] = x[1];
                    d[1] = -x[0];
                });
            }
            let (a, b) = exact(2.0);
            ((x[0] - a).powi(2) + (x[1] - b).powi(2)).sqrt()
        };
        let ratio = err(20) / err(40);
        assert!(
            (ratio - 16.0).abs() < 1.0,
            "error ratio {ratio}, expected ≈ 16"
        );
    }
}
