//! The paper's data model (theory.md §1.4):
//! `y_k = B†(x_k)(ẋ_k − f(x_k)) − u_k + κ_k`, `κ_k ~ N(0, σ²I_m)`, always with the *original*
//! `f` (the GP learns all of `h`). Data come from the simulated truth at states sampled
//! uniformly in a box (seeded; `ẋ_k = f + B(u_k + h)` with random admissible `u_k`), or from a
//! user's log of states, inputs and measured state derivatives.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::system::{ControlAffineSystem, Uncertainty};

/// States `x_k` (`n × N`) and targets `y_k` (`N × m`).
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// One column per sample.
    pub states: DMatrix<f64>,
    /// One row per sample.
    pub targets: DMatrix<f64>,
}

impl Dataset {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.states.ncols()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The first `n` samples (nested batches: the 25-point set is inside the 100-point one).
    pub fn first(&self, n: usize) -> Self {
        let n = n.min(self.len());
        Self {
            states: self.states.columns(0, n).into_owned(),
            targets: self.targets.rows(0, n).into_owned(),
        }
    }

    /// `y_k = B†(ẋ_k − f(x_k)) − u_k` for logged states (`n × N`), inputs (`m × N`) and state
    /// derivatives (`n × N`).
    pub fn from_log(
        system: &dyn ControlAffineSystem,
        states: DMatrix<f64>,
        inputs: &DMatrix<f64>,
        xdots: &DMatrix<f64>,
    ) -> Result<Self> {
        let (n, m, count) = (system.state_dim(), system.input_dim(), states.ncols());
        for (what, mat, rows) in [
            ("logged states", &states, n),
            ("logged inputs", inputs, m),
            ("logged state derivatives", xdots, n),
        ] {
            if mat.nrows() != rows || mat.ncols() != count {
                return Err(Error::Dimension {
                    what: format!("{what} of `{}`", system.name()),
                    expected: rows * count,
                    got: mat.nrows() * mat.ncols(),
                });
            }
        }
        let mut targets = DMatrix::zeros(count, m);
        let (mut f, mut pinv) = (DVector::zeros(n), DMatrix::zeros(m, n));
        for k in 0..count {
            let x = states.column(k).into_owned();
            system.f(&x, &mut f);
            system.b_pinv(&x, &mut pinv);
            let y = &pinv * (xdots.column(k) - &f) - inputs.column(k);
            targets.row_mut(k).copy_from(&y.transpose());
        }
        Ok(Self { states, targets })
    }

    /// `count` samples of the simulated truth: `x_k` uniform in `sampling_box` (coordinates
    /// with infinite bounds are held at 0), `u_k` uniform in the input bounds,
    /// `ẋ_k = f + B(u_k + h(x_k))`, and `y_k` with Gaussian noise of std `noise_std`.
    pub fn from_truth(
        system: &dyn ControlAffineSystem,
        truth: &dyn Uncertainty,
        sampling_box: &Bounds,
        count: usize,
        noise_std: f64,
        seed: u64,
    ) -> Result<Self> {
        let (n, m) = (system.state_dim(), system.input_dim());
        if sampling_box.dim() != n {
            return Err(Error::Dimension {
                what: "sampling box".into(),
                expected: n,
                got: sampling_box.dim(),
            });
        }
        if !(noise_std.is_finite() && noise_std >= 0.0) {
            return Err(Error::setting(
                "noise_std",
                format!("expected a non-negative standard deviation, got {noise_std}"),
            ));
        }
        let ub = system.input_bounds();
        let mut rng = StdRng::seed_from_u64(seed);
        let mut states = DMatrix::zeros(n, count);
        let mut inputs = DMatrix::zeros(m, count);
        let mut xdots = DMatrix::zeros(n, count);
        let (mut h, mut xdot, mut u) = (DVector::zeros(m), DVector::zeros(n), DVector::zeros(m));
        for k in 0..count {
            let mut x = DVector::zeros(n);
            sampling_box.sample_into(&mut rng, &mut x);
            ub.sample_into(&mut rng, &mut u);
            truth.h(&x, &mut h);
            let total = &u + &h;
            system.dynamics(&x, &total, &mut xdot);
            states.set_column(k, &x);
            inputs.set_column(k, &u);
            xdots.set_column(k, &xdot);
        }
        let mut data = Self::from_log(system, states, &inputs, &xdots)?;
        for v in data.targets.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut rng);
            *v += noise_std * z;
        }
        Ok(data)
    }
}
