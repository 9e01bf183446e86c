//! The box and the starts of the hyperparameter fit (theory.md §2.5), in log space
//! `θ = (log σ_f, log ℓ₁, …, log ℓ_d, log σ)` (the last entry only when the noise is fitted).
//!
//! **Box.** The interval hull of two boxes, intersected with the kernel's valid range
//! [`HYPERPARAMETER_RANGE`](crate::kernel::HYPERPARAMETER_RANGE):
//!
//! * scikit-learn's default box (absolute, `GaussianProcessRegressor` with
//!   `ConstantKernel * RBF + WhiteKernel`): `σ_f² ∈ [10⁻⁵, 10⁵]`, `ℓ_i ∈ [10⁻⁵, 10⁵]`,
//!   `σ² ∈ [10⁻⁵, 10⁵]` — so the fit is never more constrained than scikit-learn's;
//! * a box scaled to the data, so that targets of any scale can be modelled:
//!   `σ_f ∈ [10⁻³ s, 10³ r]`, `ℓ_i ∈ [10⁻³, 10³]·range_i`, `σ ∈ [10⁻⁵ s, 10 r]`, with `s`
//!   the standard deviation and `r` the root mean square of the targets (the GP has zero
//!   mean, so `r` is the scale it must reach). A zero scale or range drops that part.
//!
//! Targets whose scaled box leaves the valid range (`10³ r > 10³⁰`) are refused as bad input.
//!
//! **Starts.** First a data-driven one: `σ_f = s` (`r` when `s = 0`), `ℓ_i` the standard
//! deviation of input `i` (1 when it is constant), `σ = 0.1 σ_f`; then the given
//! hyperparameters (the kernel's and `noise_std`); then random starts spread over the box by
//! Latin hypercube sampling in log space (each coordinate's range cut into as many equal
//! strata as there are random starts, one start per stratum, strata paired at random).
//! Every start is projected into the box.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::kernel::HYPERPARAMETER_RANGE;

/// Where a start of the fit came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartOrigin {
    /// Scaled to the data (see the module doc).
    Data,
    /// The given hyperparameters.
    Given,
    /// Latin hypercube sample of the box.
    Random,
}

/// The log-space box of a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitBox {
    /// Lower ends of `θ`.
    pub lower: Vec<f64>,
    /// Upper ends of `θ`.
    pub upper: Vec<f64>,
}

/// Population standard deviation and root mean square of `v`, without overflow for any
/// finite input (scaled by `max |v|`).
fn spread(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let scale = v.clone().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return (0.0, scale);
    }
    let n = v.clone().count() as f64;
    let mean = v.clone().map(|x| x / scale).sum::<f64>() / n;
    let var = v.clone().map(|x| (x / scale - mean).powi(2)).sum::<f64>() / n;
    let ms = v.map(|x| (x / scale).powi(2)).sum::<f64>() / n;
    (scale * var.sqrt(), scale * ms.sqrt())
}

/// `[a, b] ∪ [c, d]`'s hull, in logs, clipped to the valid range.
fn hull(absolute: (f64, f64), scaled: Option<(f64, f64)>) -> (f64, f64) {
    let (mut lo, mut hi) = absolute;
    if let Some((a, b)) = scaled {
        lo = lo.min(a);
        hi = hi.max(b);
    }
    let [vlo, vhi] = HYPERPARAMETER_RANGE;
    (lo.max(vlo).ln(), hi.min(vhi).ln())
}

impl FitBox {
    /// The box for `inputs` (`d × N`) and `targets`; `fit_noise` adds the `log σ` entry.
    pub fn for_data(
        inputs: &DMatrix<f64>,
        targets: &DVector<f64>,
        fit_noise: bool,
    ) -> Result<Self> {
        let (s, r) = spread(targets.iter().copied());
        let limit = HYPERPARAMETER_RANGE[1] * 1e-3;
        if r.is_nan() || r > limit {
            return Err(Error::setting(
                "targets",
                format!(
                    "their root mean square {r:e} is beyond {limit:e}: the fit's box for σ_f (up to 10³ times it) would leave the kernel's range [{:e}, {:e}]; rescale the targets",
                    HYPERPARAMETER_RANGE[0], HYPERPARAMETER_RANGE[1]
                ),
            ));
        }
        let lo_scale = if s > 0.0 { s } else { r };
        let scaled = |a: f64, b: f64| (lo_scale > 0.0).then_some((a * lo_scale, b * r));
        let sk = (1e-5f64.sqrt(), 1e5f64.sqrt());
        let mut bounds = vec![hull(sk, scaled(1e-3, 1e3))];
        for row in inputs.row_iter() {
            let range = row.max() - row.min();
            let rel = (range > 0.0 && range.is_finite()).then_some((1e-3 * range, 1e3 * range));
            bounds.push(hull((1e-5, 1e5), rel));
        }
        if fit_noise {
            bounds.push(hull(sk, scaled(1e-5, 10.0)));
        }
        Ok(Self {
            lower: bounds.iter().map(|b| b.0).collect(),
            upper: bounds.iter().map(|b| b.1).collect(),
        })
    }

    /// `θ` projected into the box.
    pub fn project(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .zip(self.lower.iter().zip(&self.upper))
            .map(|(t, (l, u))| t.max(*l).min(*u))
            .collect()
    }

    /// `count` Latin hypercube samples of the box (seeded).
    pub fn latin_hypercube(&self, count: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = StdRng::seed_from_u64(seed);
        let dims = self.lower.len();
        let strata: Vec<Vec<usize>> = (0..dims)
            .map(|_| {
                let mut p: Vec<usize> = (0..count).collect();
                p.shuffle(&mut rng);
                p
            })
            .collect();
        (0..count)
            .map(|k| {
                (0..dims)
                    .map(|i| {
                        let u = (strata[i][k] as f64 + rng.random_range(0.0..1.0)) / count as f64;
                        self.lower[i] + u * (self.upper[i] - self.lower[i])
                    })
                    .collect()
            })
            .collect()
    }
}

/// The data-driven start (see the module doc), before projection.
pub fn data_start(inputs: &DMatrix<f64>, targets: &DVector<f64>, fit_noise: bool) -> Vec<f64> {
    let (s, r) = spread(targets.iter().copied());
    let sf = if s > 0.0 {
        s
    } else if r > 0.0 {
        r
    } else {
        1.0
    };
    let mut theta = vec![sf.ln()];
    for row in inputs.row_iter() {
        let (sd, _) = spread(row.iter().copied());
        theta.push(if sd > 0.0 && sd.is_finite() {
            sd.ln()
        } else {
            0.0
        });
    }
    if fit_noise {
        theta.push((0.1 * sf).ln());
    }
    theta
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The box holds scikit-learn's default box and the data-scaled one, for tiny and huge
    /// targets alike; targets whose box would overflow are refused.
    #[test]
    fn the_box_contains_scikit_learns_and_scales_with_the_data() {
        let x = DMatrix::from_fn(2, 20, |i, k| if i == 0 { k as f64 } else { 3.0 });
        for scale in [1e-6, 1.0, 1e6] {
            let y = DVector::from_fn(20, |k, _| scale * (k as f64 * 0.3).sin());
            let b = FitBox::for_data(&x, &y, true).unwrap();
            let (sk_lo, sk_hi) = (0.5 * 1e-5f64.ln(), 0.5 * 1e5f64.ln());
            assert!(b.lower[0] <= sk_lo && b.upper[0] >= sk_hi);
            assert!(b.lower[3] <= sk_lo && b.upper[3] >= sk_hi);
            assert!(b.lower[1] <= 1e-5f64.ln() && b.upper[1] >= 19e3f64.ln() - 1e-9);
            // The constant input keeps scikit-learn's box only.
            assert!((b.lower[2] - 1e-5f64.ln()).abs() < 1e-12);
            assert!(b.upper[0] >= (1e3 * scale * 0.5).ln());
        }
        let y = DVector::from_fn(20, |k, _| 1e155 * k as f64);
        let e = FitBox::for_data(&x, &y, true).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains("rescale"), "{e}");
    }

    /// Latin hypercube starts: one per stratum along every coordinate, all inside the box.
    #[test]
    fn latin_hypercube_fills_every_stratum() {
        let b = FitBox {
            lower: vec![-1.0, 0.0, 2.0],
            upper: vec![1.0, 10.0, 3.0],
        };
        let starts = b.latin_hypercube(7, 3);
        for i in 0..3 {
            let mut hit = [false; 7];
            for s in &starts {
                let u = (s[i] - b.lower[i]) / (b.upper[i] - b.lower[i]);
                assert!((0.0..1.0).contains(&u));
                hit[(u * 7.0) as usize] = true;
            }
            assert!(hit.iter().all(|h| *h), "coordinate {i}: {hit:?}");
        }
    }
}
