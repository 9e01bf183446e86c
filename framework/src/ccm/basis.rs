//! Scalar basis functions `φ_k(x)` of the dual metric `W(x) = Σ_k φ_k(x) W_k` (theory.md §4.3,
//! §4.4, §4.5), with their analytic gradients.
//!
//! A basis depends on a few *coordinates* `z = (x_{i_1}, …, x_{i_p})` of the state:
//!
//! * [`Basis::Constant`]: the single function `1`;
//! * [`Basis::Polynomial`]: every monomial `z^e = Π_j z_j^{e_j}` with `|e| ≤ degree`, ordered by
//!   total degree, then lexicographically with the first coordinate's exponent descending
//!   (`1, z₁, z₂, z₁², z₁z₂, z₂², …`); `∂z^e/∂z_j = e_j z^{e − 1_j}`;
//! * [`Basis::CarTrig`]: the car's basis of theory.md §4.4 in `(θ, v)`,
//!   `{1, sin θ, cos θ, 1/v, sin θ/v, cos θ/v, 1/v², v}`, which contains the analytic car
//!   metric exactly.
//!
//! Evaluation writes into caller buffers ([`Basis::eval`]) and does not allocate.

use serde::{Deserialize, Serialize};

/// A basis of scalar functions of chosen state coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Basis {
    /// The single function `1`: a constant metric.
    Constant,
    /// Monomials of `coordinates` up to total degree `degree`.
    Polynomial {
        /// State indices the monomials are built from.
        coordinates: Vec<usize>,
        /// Highest total degree.
        degree: u32,
    },
    /// `{1, sin θ, cos θ, 1/v, sin θ/v, cos θ/v, 1/v², v}` with `θ = x[heading]`,
    /// `v = x[speed]` (theory.md §4.4); `2π`-periodic in the heading.
    CarTrig {
        /// Index of the heading angle `θ`.
        heading: usize,
        /// Index of the speed `v` (must stay positive).
        speed: usize,
    },
}

/// The most functions a basis may have: far beyond any metric an SDP of this size can
/// synthesise (the shipped ones have 3 to 15), and small enough that its tables are cheap.
pub const MAX_BASIS_FUNCTIONS: usize = 10_000;

impl Basis {
    /// Why the basis is too large to use, if it is: more than `MAX_BASIS_FUNCTIONS` (10 000)
    /// functions (a polynomial's `C(p + d, d)` counted with checked arithmetic, so a degree
    /// of 10⁹ from a file is refused at once instead of looping), or no coordinate.
    pub fn check_size(&self) -> Result<(), String> {
        let Basis::Polynomial {
            coordinates,
            degree,
        } = self
        else {
            return Ok(());
        };
        if coordinates.is_empty() && *degree > 0 {
            return Err(
                "a polynomial basis of positive degree needs at least one coordinate".into(),
            );
        }
        let p = coordinates.len() as u128;
        let mut count: u128 = 1;
        for i in 1..=u128::from(*degree) {
            count = count * (p + i) / i;
            if count > MAX_BASIS_FUNCTIONS as u128 {
                return Err(format!(
                    "a polynomial basis of degree {degree} in {p} coordinates has more than {MAX_BASIS_FUNCTIONS} functions"
                ));
            }
        }
        Ok(())
    }

    /// The state coordinates the functions depend on, in the order of the gradient entries.
    pub fn coordinates(&self) -> Vec<usize> {
        match self {
            Basis::Constant => Vec::new(),
            Basis::Polynomial { coordinates, .. } => coordinates.clone(),
            Basis::CarTrig { heading, speed } => vec![*heading, *speed],
        }
    }

    /// Whether the functions are periodic in coordinate `j` (an index into
    /// [`Basis::coordinates`]): such a coordinate is never clamped to the metric's box.
    pub fn is_periodic(&self, j: usize) -> bool {
        matches!(self, Basis::CarTrig { .. }) && j == 0
    }

    /// The exponent table of a polynomial basis (`len × coordinates`, row-major), empty for the
    /// other bases.
    pub fn exponents(&self) -> Vec<u32> {
        let Basis::Polynomial {
            coordinates,
            degree,
        } = self
        else {
            return Vec::new();
        };
        let p = coordinates.len();
        let mut table = Vec::new();
        for total in 0..=*degree {
            let mut e = vec![0u32; p];
            push_compositions(total, 0, &mut e, &mut table);
        }
        table
    }

    /// Number of functions `K`: for a polynomial basis of degree `d` in `p` coordinates the
    /// monomials of total degree `≤ d`, `K = C(p + d, d)` (computed without the exponent
    /// table: the geodesic asks for it at every solve and must not allocate).
    pub fn len(&self) -> usize {
        match self {
            Basis::Constant => 1,
            Basis::Polynomial {
                coordinates,
                degree,
            } => {
                let (p, d) = (coordinates.len(), *degree as usize);
                // C(p + d, d) = Π_{i=1..d} (p + i)/i, exact in integers at every step.
                (1..=d).fold(1, |c, i| c * (p + i) / i)
            }
            Basis::CarTrig { .. } => 8,
        }
    }

    /// Always false: every basis holds at least the constant function.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Human-readable names of the functions (`x3^2*x4`, `sin(x2)/x3`, …), for the JSON file.
    pub fn labels(&self) -> Vec<String> {
        match self {
            Basis::Constant => vec!["1".into()],
            Basis::Polynomial { coordinates, .. } => {
                let p = coordinates.len();
                if p == 0 {
                    return vec!["1".into()];
                }
                self.exponents()
                    .chunks(p)
                    .map(|e| {
                        let factors: Vec<String> = e
                            .iter()
                            .zip(coordinates)
                            .filter(|(e, _)| **e > 0)
                            .map(|(&e, &i)| {
                                if e == 1 {
                                    format!("x{i}")
                                } else {
                                    format!("x{i}^{e}")
                                }
                            })
                            .collect();
                        if factors.is_empty() {
                            "1".into()
                        } else {
                            factors.join("*")
                        }
                    })
                    .collect()
            }
            Basis::CarTrig {
                heading: h,
                speed: v,
            } => vec![
                "1".into(),
                format!("sin(x{h})"),
                format!("cos(x{h})"),
                format!("1/x{v}"),
                format!("sin(x{h})/x{v}"),
                format!("cos(x{h})/x{v}"),
                format!("1/x{v}^2"),
                format!("x{v}"),
            ],
        }
    }

    /// Whether function `k` depends on coordinate `j` (an index into [`Basis::coordinates`]).
    pub fn depends_on(&self, k: usize, j: usize) -> bool {
        match self {
            Basis::Constant => false,
            Basis::Polynomial { coordinates, .. } => {
                let p = coordinates.len();
                p > 0 && self.exponents()[k * p + j] > 0
            }
            Basis::CarTrig { .. } => match j {
                0 => matches!(k, 1 | 2 | 4 | 5),
                _ => matches!(k, 3..=7),
            },
        }
    }

    /// Writes `φ_k(z)` into `phi[k]` and `∂φ_k/∂z_j` into `dphi[k·p + j]`, where `z` holds the
    /// coordinate values, `exponents` is [`Basis::exponents`] and `powers` is scratch of length
    /// `p·(degree + 1)` (polynomials only).
    pub fn eval(
        &self,
        z: &[f64],
        exponents: &[u32],
        powers: &mut [f64],
        phi: &mut [f64],
        dphi: &mut [f64],
    ) {
        match self {
            Basis::Constant => phi[0] = 1.0,
            Basis::Polynomial { degree, .. } => {
                let p = z.len();
                if p == 0 {
                    phi[0] = 1.0;
                    return;
                }
                let d = *degree as usize + 1;
                for j in 0..p {
                    powers[j * d] = 1.0;
                    for e in 1..d {
                        powers[j * d + e] = powers[j * d + e - 1] * z[j];
                    }
                }
                for (k, e) in exponents.chunks(p).enumerate() {
                    let mut value = 1.0;
                    for j in 0..p {
                        value *= powers[j * d + e[j] as usize];
                    }
                    phi[k] = value;
                    for j in 0..p {
                        let mut g = 0.0;
                        if e[j] > 0 {
                            g = e[j] as f64 * powers[j * d + e[j] as usize - 1];
                            for l in (0..p).filter(|&l| l != j) {
                                g *= powers[l * d + e[l] as usize];
                            }
                        }
                        dphi[k * p + j] = g;
                    }
                }
            }
            Basis::CarTrig { .. } => {
                let (s, c) = z[0].sin_cos();
                let v = z[1];
                let r = 1.0 / v;
                let values = [1.0, s, c, r, s * r, c * r, r * r, v];
                let d_theta = [0.0, c, -s, 0.0, c * r, -s * r, 0.0, 0.0];
                let r2 = r * r;
                let d_v = [0.0, 0.0, 0.0, -r2, -s * r2, -c * r2, -2.0 * r2 * r, 1.0];
                for k in 0..8 {
                    phi[k] = values[k];
                    dphi[2 * k] = d_theta[k];
                    dphi[2 * k + 1] = d_v[k];
                }
            }
        }
    }

    /// Length of the `powers` scratch that [`Basis::eval`] needs.
    pub fn scratch_len(&self) -> usize {
        match self {
            Basis::Polynomial {
                coordinates,
                degree,
            } => coordinates.len() * (*degree as usize + 1),
            _ => 0,
        }
    }
}

/// Appends every exponent vector with entries from position `j` on summing to `remaining`
/// (first coordinate's exponent descending).
fn push_compositions(remaining: u32, j: usize, e: &mut Vec<u32>, table: &mut Vec<u32>) {
    let p = e.len();
    if j + 1 == p {
        e[j] = remaining;
        table.extend_from_slice(e);
        return;
    }
    for first in (0..=remaining).rev() {
        e[j] = first;
        push_compositions(remaining - first, j + 1, e, table);
    }
    e[j] = 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_basis_too_large_to_use_is_refused_by_counting_not_building() {
        let poly = |p: usize, degree: u32| Basis::Polynomial {
            coordinates: (0..p).collect(),
            degree,
        };
        assert!(poly(2, 4).check_size().is_ok());
        // C(4 + 20, 20) = 10 626 > 10 000; C(4 + 19, 19) = 8 855.
        assert!(poly(4, 19).check_size().is_ok());
        assert_eq!(poly(4, 19).len(), 8_855);
        assert!(poly(4, 20).check_size().is_err());
        assert!(poly(1, u32::MAX).check_size().is_err());
        assert!(poly(0, 3).check_size().is_err());
        assert!(
            Basis::CarTrig {
                heading: 2,
                speed: 3
            }
            .check_size()
            .is_ok()
        );
    }

    fn eval(basis: &Basis, z: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let exps = basis.exponents();
        let mut powers = vec![0.0; basis.scratch_len()];
        let mut phi = vec![0.0; basis.len()];
        let mut dphi = vec![0.0; basis.len() * z.len().max(1)];
        basis.eval(z, &exps, &mut powers, &mut phi, &mut dphi);
        (phi, dphi)
    }

    #[test]
    fn polynomial_basis_counts_and_orders_monomials() {
        let b = Basis::Polynomial {
            coordinates: vec![2, 3],
            degree: 4,
        };
        assert_eq!(b.len(), 15);
        let labels = b.labels();
        assert_eq!(&labels[..6], &["1", "x2", "x3", "x2^2", "x2*x3", "x3^2"]);
        let (phi, _) = eval(&b, &[2.0, 3.0]);
        assert_eq!(&phi[..6], &[1.0, 2.0, 3.0, 4.0, 6.0, 9.0]);
        assert!(b.depends_on(4, 0) && b.depends_on(4, 1) && !b.depends_on(1, 1));
    }

    /// `len()` is the closed form `C(p + d, d)`; the exponent table is the enumeration.
    #[test]
    fn polynomial_basis_length_is_the_size_of_its_exponent_table() {
        for p in 1..=5 {
            for degree in 0..=4 {
                let b = Basis::Polynomial {
                    coordinates: (0..p).collect(),
                    degree,
                };
                assert_eq!(b.len(), b.exponents().len() / p, "p = {p}, d = {degree}");
            }
        }
        let constant = Basis::Polynomial {
            coordinates: vec![],
            degree: 3,
        };
        assert_eq!(constant.len(), 1);
    }

    #[test]
    fn gradients_match_central_differences() {
        let bases = [
            Basis::Polynomial {
                coordinates: vec![0, 1, 2],
                degree: 3,
            },
            Basis::CarTrig {
                heading: 0,
                speed: 1,
            },
        ];
        for b in bases {
            let p = b.coordinates().len();
            let z: Vec<f64> = (0..p).map(|j| 0.7 + 0.3 * j as f64).collect();
            let (_, dphi) = eval(&b, &z);
            for j in 0..p {
                let h = 1e-6;
                let mut zp = z.clone();
                zp[j] += h;
                let mut zm = z.clone();
                zm[j] -= h;
                let (fp, _) = eval(&b, &zp);
                let (fm, _) = eval(&b, &zm);
                for k in 0..b.len() {
                    let fd = (fp[k] - fm[k]) / (2.0 * h);
                    assert!((fd - dphi[k * p + j]).abs() < 1e-7, "{b:?} k={k} j={j}");
                    assert_eq!(b.depends_on(k, j), dphi[k * p + j] != 0.0, "{b:?} {k} {j}");
                }
            }
        }
    }
}
