//! The decaying tubes per direction (theory.md §6.3 "Sampled decaying tubes", §6.5): the
//! decaying bound `ρ(t) = min(δ̂(ω, t), ρ)` with `δ̂(t) = a e^{−λt} + b`, and its parts
//! `ρ_position(t) = κ_P ρ(t)` and `ρ_i(t) = κ_i ρ(t)`, `t` the time since the controller
//! started tracking (a run's `t = 0`), as the closed form's coefficients and as samples.
//!
//! **Reading the samples.** Interpolate linearly between samples and hold the last sample's
//! value after it. That never falls below the closed form:
//!
//! * `a ≥ 0` (`ω > λ`), so `δ̂` is convex and decreasing. On `[t*, ∞)`, `t*` the time `δ̂`
//!   reaches the cap `ρ`, `ρ(t) = δ̂(t)`, and the chord between two samples at or after `t*`
//!   whose values are `≥ δ̂` there lies above the convex `δ̂` between them.
//! * Before `t*`, `ρ(t) = ρ`. The grid holds a sample at `t_k ≥ t*` (`t*` rounded up), and
//!   every sample at or before `t_k` records `ρ`: an interval inside `[0, t_k]` has the chord
//!   `ρ ≥ ρ(t)`, so no interval straddles the kink with a chord below `ρ`.
//! * After the last sample `δ̂` keeps decreasing, so the held value covers a run of any length.
//! * Every value off the cap is rounded outward by the relative [`ROUNDING_MARGIN`], so the
//!   comparison survives floating point (the interpolation and the closed form are each
//!   evaluated to a few units in the last place).
//!
//! The factors `κ ≥ 0` scale every sample, the chord and the curve alike, so the same holds
//! per direction. The step is at most `T/100`, and shorter where the bound decays fast: on
//! `[t_j, t_j + h]` the chord exceeds `δ̂` by at most `(λh)² a e^{−λt_j}/8` (`δ̂'' ≤ aλ²
//! e^{−λt_j}` there), which the grid keeps below `tol · δ̂(t_j)` ([`CHORD_TOLERANCE`]) unless
//! that needs more than [`MAX_INTERVALS`] intervals; the bound actually reached is recorded
//! ([`DecayingTube::chord_excess_bound`]). It is about tightness only: the reading above is
//! conservative on any grid with the kink's sample.

use serde::{Deserialize, Serialize};

use super::certificate::TubeCertificate;
use super::directions::TubeDirections;
use crate::plan::TubeProfile;

/// The relative margin by which every sampled value off the cap is rounded up.
pub const ROUNDING_MARGIN: f64 = 1e-12;
/// The chord may exceed `δ̂` by this share of `δ̂` at the interval's start (tightness).
pub const CHORD_TOLERANCE: f64 = 1e-3;
/// The fewest intervals over the horizon (the step is at most `T/100`).
pub const MIN_INTERVALS: usize = 100;
/// The most intervals the tolerance may ask for (the step is at least `T/4000`).
pub const MAX_INTERVALS: usize = 4000;
/// The closed form, as the recorded [`DecayingTube::closed_form`] names it.
pub const CLOSED_FORM: &str = "min(transient * exp(-rate * t) + floor, cap)";
/// How to read the samples, as the recorded [`DecayingTube::interpolation`] names it.
pub const INTERPOLATION: &str = "linear between samples, the last sample held after it";

/// `ρ(t) = min(a e^{−λt} + b, ρ)` and the terms `a` and `b` are made of (theory.md §6.3):
/// `a = √(ᾱ/α̲) r₀ + Δ_ΘBΔ_h̃/(√α̲(ω − λ))`, `b = Δ_ΘBΔ_ḣ̃/(√α̲λω) + ρ_a`; for the nominal tube
/// of mode `ccm`, `a = ρ = √(ᾱ/α̲) r₀` and `b = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DecayingCoefficients {
    /// `a`: what decays.
    pub transient: f64,
    /// `b`: the floor `δ̂` decays to.
    pub floor: f64,
    /// `λ` (1/s).
    pub rate: f64,
    /// The cap `ρ`.
    pub cap: f64,
    /// `√(ᾱ/α̲) r₀`, the initial error's share of `a`.
    pub initial_error_term: f64,
    /// `Δ_ΘBΔ_h̃F/√α̲` (`F = 1/(ω − λ)`, or `F_T` at period `T`, theory.md §6.8), the filter's
    /// share of `a` (0: nominal).
    pub filter_transient_term: f64,
    /// `Δ_ΘBΔ_ḣ̃L/(√α̲λ)` (`L = 1/ω`, or `T/(e^{ωT} − 1)`), the filter's share of `b` (0:
    /// nominal).
    pub filter_floor_term: f64,
    /// `ρ_a`, the adaptation's share of `b` (0: nominal).
    pub rho_a: f64,
}

impl DecayingCoefficients {
    /// The coefficients of a certificate's `δ̂(ω, t)`, capped at its `ρ`.
    pub fn of_certificate(c: &TubeCertificate) -> Self {
        let s = &c.solution;
        let k = &s.constants;
        let scale = k.theta_b / k.alpha_lower.sqrt();
        let r0 = s.initial_error;
        let initial_error_term = (k.alpha_upper * r0 * r0 / k.alpha_lower).sqrt();
        // The law's filter factors: 1/(ω − λ), 1/ω, or their sampled-data forms (§6.8).
        let (f, l) = super::conditions::filter_factors(k, &s.law, s.omega);
        let filter_transient_term = scale * k.h_tilde * f;
        let filter_floor_term = scale * s.derived.h_tilde_rate * l / k.lambda;
        Self {
            transient: initial_error_term + filter_transient_term,
            floor: filter_floor_term + s.rho_a,
            rate: k.lambda,
            cap: c.rho,
            initial_error_term,
            filter_transient_term,
            filter_floor_term,
            rho_a: s.rho_a,
        }
    }

    /// The nominal tube `ρ₀ e^{−λt}`, `ρ₀ = √(ᾱ/α̲) r₀` (what the metric promises without
    /// uncertainty), capped at `ρ₀`.
    pub fn nominal(rho0: f64, rate: f64) -> Self {
        Self {
            transient: rho0,
            floor: 0.0,
            rate,
            cap: rho0,
            initial_error_term: rho0,
            filter_transient_term: 0.0,
            filter_floor_term: 0.0,
            rho_a: 0.0,
        }
    }

    /// `δ̂(t) = a e^{−λt} + b`, uncapped.
    pub fn uncapped(&self, t: f64) -> f64 {
        self.transient * (-self.rate * t).exp() + self.floor
    }

    /// `ρ(t) = min(δ̂(t), ρ)`.
    pub fn value(&self, t: f64) -> f64 {
        self.uncapped(t).min(self.cap)
    }

    /// `t*`, when `δ̂` comes down to the cap: `None` when it starts at or below it (nothing is
    /// capped), `+∞` when it never does (everything is).
    pub fn cap_time(&self) -> Option<f64> {
        let (a, b, l, cap) = (self.transient, self.floor, self.rate, self.cap);
        if b >= cap || (l <= 0.0 && a + b > cap) {
            return Some(f64::INFINITY);
        }
        if a <= 0.0 || a + b <= cap {
            return None;
        }
        Some((a / (cap - b)).ln() / l)
    }
}

/// The decaying tubes of one mode, sampled over a horizon (see the module documentation for
/// how to read them): `full[j] = ρ(t_j)`, `position[j] = κ_P ρ(t_j)`, `coordinates[i][j] =
/// κ_i ρ(t_j)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecayingTube {
    /// Whether the tube is certified (false for the nominal tube of `ccm`, `ccm_own_plan`).
    pub certified: bool,
    /// [`CLOSED_FORM`].
    pub closed_form: String,
    /// The closed form's coefficients.
    pub coefficients: DecayingCoefficients,
    /// `κ_P`.
    pub position_factor: f64,
    /// `κ_i` per state coordinate.
    pub coordinate_factors: Vec<f64>,
    /// [`INTERPOLATION`].
    pub interpolation: String,
    /// The last sample's time `T` (s).
    pub horizon: f64,
    /// The last sample that records the cap (`null`: none, `δ̂(0) ≤ ρ`).
    pub capped_until: Option<f64>,
    /// The relative margin by which the values off the cap are rounded up.
    pub rounding_margin: f64,
    /// How far the samples, read linearly, may lie above the closed form up to the horizon
    /// ([`chord_excess_bound`]; tightness only).
    pub chord_excess_bound: f64,
    /// The sample times `t_j` (s), from 0 to `T`, increasing.
    pub t: Vec<f64>,
    /// `ρ(t_j)`, the bound on `‖x − x_d‖`.
    pub full: Vec<f64>,
    /// `κ_P ρ(t_j)`, the bound on `‖P(x − x_d)‖`.
    pub position: Vec<f64>,
    /// Per state coordinate `i`, `κ_i ρ(t_j)`, the bound on `|x_i − x_d,i|`.
    pub coordinates: Vec<Vec<f64>>,
}

impl DecayingTube {
    /// The tube of `coefficients` scaled by `directions` (`None`: `κ = 1`, `state_dim`
    /// coordinates), sampled over `[0, horizon]`.
    pub fn new(
        coefficients: DecayingCoefficients,
        directions: Option<&TubeDirections>,
        state_dim: usize,
        horizon: f64,
        certified: bool,
    ) -> Self {
        let (position_factor, coordinate_factors) = directions.map_or_else(
            || (1.0, vec![1.0; state_dim]),
            |d| (d.position_factor, d.coordinate_factors.clone()),
        );
        let t = sample_times(&coefficients, horizon);
        let (full, capped_until) = sample_values(&coefficients, &t);
        let position = full.iter().map(|v| position_factor * v).collect();
        let coordinates = coordinate_factors
            .iter()
            .map(|k| full.iter().map(|v| k * v).collect())
            .collect();
        Self {
            certified,
            closed_form: CLOSED_FORM.into(),
            coefficients,
            position_factor,
            coordinate_factors,
            interpolation: INTERPOLATION.into(),
            horizon: t.last().copied().unwrap_or(0.0),
            capped_until,
            rounding_margin: ROUNDING_MARGIN,
            chord_excess_bound: chord_excess_bound(&coefficients, &t, &full),
            t,
            full,
            position,
            coordinates,
        }
    }

    /// A certificate's tube (`directions`: the experiment's, when the certificate has none).
    pub fn of_certificate(c: &TubeCertificate, directions: &TubeDirections, horizon: f64) -> Self {
        let directions = c.directions.as_ref().unwrap_or(directions);
        Self::new(
            DecayingCoefficients::of_certificate(c),
            Some(directions),
            directions.coordinate_factors.len(),
            horizon,
            true,
        )
    }

    /// `ρ(t)` as the samples give it (linear between samples, held outside them).
    pub fn full_at(&self, t: f64) -> f64 {
        interpolate(&self.t, &self.full, t)
    }

    /// `ρ_position(t)` as the samples give it.
    pub fn position_at(&self, t: f64) -> f64 {
        interpolate(&self.t, &self.position, t)
    }

    /// `ρ_i(t)` as the samples give it (`None`: no coordinate `i`).
    pub fn coordinate_at(&self, i: usize, t: f64) -> Option<f64> {
        self.coordinates.get(i).map(|v| interpolate(&self.t, v, t))
    }

    /// The position tube as a planner takes it: `κ_P ρ` capping the samples `κ_P ρ(t_j)`
    /// (read the same way, linearly; held after the last).
    pub fn position_profile(&self) -> TubeProfile {
        TubeProfile::Decaying {
            rho: self.position_factor * self.coefficients.cap,
            samples: self
                .t
                .iter()
                .copied()
                .zip(self.position.iter().copied())
                .collect(),
        }
    }
}

/// The sample times over `[0, horizon]`: steps of at most `horizon / MIN_INTERVALS`, shorter
/// where `(λh)² a e^{−λt}/8 > CHORD_TOLERANCE · δ̂(t)` would follow (at least
/// `horizon / MAX_INTERVALS`), and a sample at `t*` rounded up when the cap binds until
/// `t* ∈ (0, horizon)`. A horizon that is not positive and finite gives `[0]`.
pub fn sample_times(c: &DecayingCoefficients, horizon: f64) -> Vec<f64> {
    if !(horizon.is_finite() && horizon > 0.0) {
        return vec![0.0];
    }
    let h_max = horizon / MIN_INTERVALS as f64;
    let h_min = horizon / MAX_INTERVALS as f64;
    let mut t = vec![0.0];
    let mut s = 0.0_f64;
    loop {
        let next = s + step(c, s, h_min, h_max);
        if next >= horizon - 1e-9 * h_max {
            t.push(horizon);
            break;
        }
        t.push(next);
        s = next;
    }
    if let Some(kink) = kink_sample(c)
        && kink < horizon
    {
        let k = t.partition_point(|&s| s < kink);
        // A grid time just after the kink serves as its sample; otherwise insert one.
        if t[k] - kink > 1e-6 * h_max {
            t.insert(k, kink);
        }
    }
    t
}

/// The values `min(δ̂(t_j)(1 + ROUNDING_MARGIN), ρ)` at `times`, and `ρ` at every time up to
/// the first at or after `t*` rounded up; with that time (`None`: nothing capped).
pub fn sample_values(c: &DecayingCoefficients, times: &[f64]) -> (Vec<f64>, Option<f64>) {
    let capped_until = c.cap_time().map(|_| {
        let kink = kink_sample(c).unwrap_or(f64::INFINITY);
        times
            .iter()
            .copied()
            .find(|&t| t >= kink)
            .unwrap_or(f64::INFINITY)
    });
    let values = times
        .iter()
        .map(|&t| {
            if capped_until.is_some_and(|k| t <= k) {
                c.cap
            } else {
                (c.uncapped(t) * (1.0 + ROUNDING_MARGIN)).min(c.cap)
            }
        })
        .collect();
    let last = times.last().copied().unwrap_or(0.0);
    (values, capped_until.map(|k| k.min(last)))
}

/// How far the samples `values` at `times`, read linearly, may lie above `ρ(t)` up to the
/// last sample: per interval, `(λh)² a e^{−λt_j}/8` (the chord of `δ̂` over it, `δ̂'' ≤ aλ²
/// e^{−λt_j}` there) plus the larger excess of its two samples over `ρ(t)` there (the
/// rounding margin, or `ρ − δ̂(t_k)` at the kink); an interval capped at both ends lies at
/// most `ρ − ρ(t_{j+1})` above.
pub fn chord_excess_bound(c: &DecayingCoefficients, times: &[f64], values: &[f64]) -> f64 {
    times
        .windows(2)
        .zip(values.windows(2))
        .map(|(t, v)| {
            let over = |k: usize| (v[k] - c.value(t[k])).max(0.0);
            if v[0] >= c.cap && v[1] >= c.cap {
                return over(1);
            }
            let lh = c.rate * (t[1] - t[0]);
            lh * lh * c.transient * (-c.rate * t[0]).exp() / 8.0 + over(0).max(over(1))
        })
        .fold(0.0, f64::max)
}

/// The step at `s`: `h = √(8 tol δ̂(s)/(a e^{−λs}))/λ`, within `[h_min, h_max]`.
fn step(c: &DecayingCoefficients, s: f64, h_min: f64, h_max: f64) -> f64 {
    let transient = c.transient * (-c.rate * s).exp();
    if !(transient > 0.0 && c.rate > 0.0) {
        return h_max;
    }
    let h = (8.0 * CHORD_TOLERANCE * (transient + c.floor) / transient).sqrt() / c.rate;
    h.clamp(h_min, h_max)
}

/// `t*` rounded up (by `10⁻⁹ t* + 10⁻¹²` s, far above the rounding of `t*` and of `δ̂`
/// there), when the cap binds until `t* > 0`.
fn kink_sample(c: &DecayingCoefficients) -> Option<f64> {
    c.cap_time()
        .filter(|t| t.is_finite() && *t > 0.0)
        .map(|t| t * (1.0 + 1e-9) + 1e-12)
}

/// Linear interpolation of `values` at `times` (increasing), held outside them.
fn interpolate(times: &[f64], values: &[f64], t: f64) -> f64 {
    let k = times.partition_point(|&s| s <= t);
    match k {
        _ if values.is_empty() => f64::NAN,
        0 => values[0],
        k if k >= values.len() => values[values.len() - 1],
        k => {
            let (t0, t1, v0, v1) = (times[k - 1], times[k], values[k - 1], values[k]);
            v0 + (v1 - v0) * (t - t0) / (t1 - t0)
        }
    }
}
