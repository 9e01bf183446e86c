//! The runtime tube monitor (seed Thm 4; theory.md §6, §9.7): at every control sample `t` (the
//! time since tracking started, a run's `t = 0`) it records `e = x − x_d(t)` (angles wrapped)
//! against
//!
//! * the uniform tubes: `‖e‖ ≤ ρ`, `‖P e‖ ≤ ρ_position` over the position coordinates `P`
//!   and `|e_i| ≤ ρ_i` per coordinate (theory.md §6.3, §6.5);
//! * the decaying tubes: `‖e‖ ≤ ρ(t) = min(δ̂(ω, t), ρ)`, `‖P e‖ ≤ ρ_position(t) = κ_P ρ(t)`
//!   and `|e_i| ≤ ρ_i(t) = κ_i ρ(t)` (theory.md §6.3 "Sampled decaying tubes", §6.5), with
//!   `κ_P = ρ_position/ρ` and `κ_i = ρ_i/ρ` unless given;
//!
//! the Riemannian energy when the controller reports one, the collisions with the world
//! (clearance of the vehicle's disc), and ends the run at the first collision. A sample
//! counts as a violation of a tube when the error exceeds its radius (`e > r`, so a zero
//! error in a zero tube is inside).

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::{Monitor, Verdict};
use crate::numerics::wrap_angle;
use crate::trajectory::Trajectory;
use crate::world::World;

/// A moment the state left a tube.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TubeViolation {
    /// Time (s).
    pub time: f64,
    /// `‖x − x_d‖` then.
    pub error: f64,
    /// The radius it exceeded.
    pub radius: f64,
}

/// What the monitor saw over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TubeRecord {
    /// Sample times.
    pub times: Vec<f64>,
    /// `‖x − x_d‖` per sample.
    pub errors: Vec<f64>,
    /// `‖P(x − x_d)‖` per sample.
    #[serde(default)]
    pub position_errors: Vec<f64>,
    /// The decaying bound `ρ(t) = min(δ̂(ω, t), ρ)` per sample.
    pub ultimate_bound: Vec<f64>,
    /// Samples with `‖x − x_d‖ > ρ`.
    pub rho_violations: Vec<TubeViolation>,
    /// Samples with `‖x − x_d‖ > ρ(t)` (the decaying bound on the full state).
    pub uub_violations: Vec<TubeViolation>,
    /// `max ‖x − x_d‖`.
    pub max_error: f64,
    /// The first collision time, if any (the run ends there).
    pub collision_time: Option<f64>,
    /// `min_t` clearance of the vehicle's disc (m; `∞` without a world).
    pub min_clearance: f64,
    /// `max ‖P(x − x_d)‖` over the position coordinates.
    pub max_position_error: f64,
    /// The position tube `ρ_position` watched (`ρ` unless set).
    pub rho_position: f64,
    /// Samples with `‖P(x − x_d)‖ > ρ_position`.
    pub position_violations: usize,
    /// Per coordinate, `max |x_i − x_d,i| / ρ_i` (empty when no margins are watched).
    pub max_coordinate_ratio: Vec<f64>,
    /// Samples with some `|x_i − x_d,i| > ρ_i`.
    pub coordinate_violations: usize,
    /// `κ_P` of the decaying position tube `ρ_position(t) = κ_P ρ(t)`.
    #[serde(default)]
    pub position_factor: f64,
    /// `κ_i` of the decaying coordinate tubes `ρ_i(t) = κ_i ρ(t)` (empty: none watched).
    #[serde(default)]
    pub coordinate_factors: Vec<f64>,
    /// Samples with `‖P(x − x_d)‖ > ρ_position(t)`.
    #[serde(default)]
    pub decaying_position_violations: usize,
    /// Samples with some `|x_i − x_d,i| > ρ_i(t)`.
    #[serde(default)]
    pub decaying_coordinate_violations: usize,
    /// Samples outside at least one decaying tube (`ρ(t)`, `ρ_position(t)` or a `ρ_i(t)`).
    #[serde(default)]
    pub outside_a_decaying_tube: usize,
    /// `max_t ‖x − x_d‖ / ρ(t)`.
    #[serde(default)]
    pub max_error_over_decaying: f64,
    /// `max_t ‖P(x − x_d)‖ / ρ_position(t)`.
    #[serde(default)]
    pub max_position_error_over_decaying: f64,
    /// `max_{t, i} |x_i − x_d,i| / ρ_i(t)` (0 when no coordinate tube is watched).
    #[serde(default)]
    pub max_coordinate_error_over_decaying: f64,
}

/// `error / radius`: `∞` for a positive error in a zero tube, 0 for none, so that `> 1` is
/// exactly `error > radius` for a non-negative radius.
pub fn excess_ratio(error: f64, radius: f64) -> f64 {
    if radius > 0.0 {
        error / radius
    } else if error > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// `part / whole` for the factor `κ` of a tube `part = κ · whole` (1 for a zero `whole`).
fn factor(part: f64, whole: f64) -> f64 {
    if whole > 0.0 { part / whole } else { 1.0 }
}

/// A [`Monitor`] of the tube around a reference trajectory.
pub struct TubeMonitor<'a> {
    reference: &'a Trajectory,
    world: Option<&'a World>,
    position: [usize; 2],
    vehicle_radius: f64,
    rho: f64,
    uub: Box<dyn Fn(f64) -> f64 + 'a>,
    angles: Vec<usize>,
    margins: Vec<f64>,
    x_d: DVector<f64>,
    record: TubeRecord,
}

impl<'a> TubeMonitor<'a> {
    /// Watches `reference` with radius `rho` and the decaying bound `uub(t)` (capped at `ρ`);
    /// with a `world`, a vehicle disc of `vehicle_radius` at the state's `position`
    /// coordinates that touches an obstacle ends the run. Until
    /// [`TubeMonitor::with_directions`], `ρ_position = ρ` and the decaying position tube is
    /// `ρ(t)` (`κ_P = 1`, which `‖P e‖ ≤ ‖e‖` makes valid), with no coordinate tubes.
    pub fn new(
        reference: &'a Trajectory,
        rho: f64,
        uub: impl Fn(f64) -> f64 + 'a,
        world: Option<&'a World>,
        position: [usize; 2],
        vehicle_radius: f64,
        angle_coordinates: &[usize],
    ) -> Self {
        Self {
            x_d: DVector::zeros(reference.state_dim()),
            reference,
            world,
            position,
            vehicle_radius,
            rho,
            uub: Box::new(uub),
            angles: angle_coordinates.to_vec(),
            margins: Vec::new(),
            record: TubeRecord {
                times: vec![],
                errors: vec![],
                position_errors: vec![],
                ultimate_bound: vec![],
                rho_violations: vec![],
                uub_violations: vec![],
                max_error: 0.0,
                collision_time: None,
                min_clearance: f64::INFINITY,
                max_position_error: 0.0,
                rho_position: rho,
                position_violations: 0,
                max_coordinate_ratio: Vec::new(),
                coordinate_violations: 0,
                position_factor: 1.0,
                coordinate_factors: Vec::new(),
                decaying_position_violations: 0,
                decaying_coordinate_violations: 0,
                outside_a_decaying_tube: 0,
                max_error_over_decaying: 0.0,
                max_position_error_over_decaying: 0.0,
                max_coordinate_error_over_decaying: 0.0,
            },
        }
    }

    /// Also watches the per-direction tubes: `‖P(x − x_d)‖ ≤ rho_position` over the position
    /// coordinates and `|x_i − x_d,i| ≤ margins[i]` per coordinate (angles wrapped), and their
    /// decaying parts with the same factors, `κ_P = rho_position/ρ`, `κ_i = margins[i]/ρ`
    /// (theory.md §6.5: `ρ_position = κ_P ρ`, `ρ_i = κ_i ρ`).
    #[must_use = "a builder returns the changed value"]
    pub fn with_directions(mut self, rho_position: f64, margins: &[f64]) -> Self {
        self.record.rho_position = rho_position;
        self.record.max_coordinate_ratio = vec![0.0; margins.len()];
        self.margins = margins.to_vec();
        self.record.position_factor = factor(rho_position, self.rho);
        self.record.coordinate_factors = margins.iter().map(|&m| factor(m, self.rho)).collect();
        self
    }

    /// Sets the factors of the decaying tubes, `ρ_position(t) = position_factor · ρ(t)` and
    /// `ρ_i(t) = coordinate_factors[i] · ρ(t)` (the certificate's `κ_P`, `κ_i`), instead of
    /// the ratios [`TubeMonitor::with_directions`] takes.
    #[must_use = "a builder returns the changed value"]
    pub fn with_decaying_factors(
        mut self,
        position_factor: f64,
        coordinate_factors: &[f64],
    ) -> Self {
        self.record.position_factor = position_factor;
        self.record.coordinate_factors = coordinate_factors.to_vec();
        self
    }

    /// Reserves room for `samples` control samples, so that a run of at most that many does
    /// not allocate while it is watched.
    #[must_use = "a builder returns the changed value"]
    pub fn with_capacity(mut self, samples: usize) -> Self {
        let r = &mut self.record;
        for v in [
            &mut r.times,
            &mut r.errors,
            &mut r.position_errors,
            &mut r.ultimate_bound,
        ] {
            v.reserve(samples);
        }
        self
    }

    /// What was recorded.
    pub fn into_record(self) -> TubeRecord {
        self.record
    }

    /// Whether the vehicle's disc at `x` touches an obstacle (recording the clearance, and
    /// the time of a collision).
    fn collides(&mut self, t: f64, x: &DVector<f64>) -> bool {
        let Some(world) = self.world else {
            return false;
        };
        let p = nalgebra::Point2::new(x[self.position[0]], x[self.position[1]]);
        let clearance = world.clearance(&p) - self.vehicle_radius;
        let r = &mut self.record;
        r.min_clearance = r.min_clearance.min(clearance);
        if clearance < 0.0 {
            r.collision_time = Some(t);
        }
        clearance < 0.0
    }
}

impl Monitor for TubeMonitor<'_> {
    fn observe(&mut self, t: f64, x: &DVector<f64>, _u: &DVector<f64>) -> Verdict {
        self.reference.state_at(t, &mut self.x_d);
        let bound = (self.uub)(t).min(self.rho);
        let r = &mut self.record;
        let (mut e2, mut p2) = (0.0, 0.0);
        let (mut outside, mut outside_decaying) = (false, false);
        for i in 0..x.len() {
            let mut d = x[i] - self.x_d[i];
            if self.angles.contains(&i) {
                d = wrap_angle(d);
            }
            e2 += d * d;
            if self.position.contains(&i) {
                p2 += d * d;
            }
            if let Some(&margin) = self.margins.get(i) {
                let ratio = excess_ratio(d.abs(), margin);
                r.max_coordinate_ratio[i] = r.max_coordinate_ratio[i].max(ratio);
                outside |= ratio > 1.0;
            }
            if let Some(&k) = r.coordinate_factors.get(i) {
                let radius = k * bound;
                r.max_coordinate_error_over_decaying = r
                    .max_coordinate_error_over_decaying
                    .max(excess_ratio(d.abs(), radius));
                outside_decaying |= d.abs() > radius;
            }
        }
        let error = e2.sqrt();
        let position_error = p2.sqrt();
        r.max_position_error = r.max_position_error.max(position_error);
        if position_error > r.rho_position {
            r.position_violations += 1;
        }
        if outside {
            r.coordinate_violations += 1;
        }
        let position_bound = r.position_factor * bound;
        r.max_position_error_over_decaying = r
            .max_position_error_over_decaying
            .max(excess_ratio(position_error, position_bound));
        let outside_position = position_error > position_bound;
        r.decaying_position_violations += usize::from(outside_position);
        r.decaying_coordinate_violations += usize::from(outside_decaying);
        r.max_error_over_decaying = r.max_error_over_decaying.max(excess_ratio(error, bound));
        if error > bound || outside_position || outside_decaying {
            r.outside_a_decaying_tube += 1;
        }
        r.times.push(t);
        r.errors.push(error);
        r.position_errors.push(position_error);
        r.ultimate_bound.push(bound);
        r.max_error = r.max_error.max(error);
        if error > self.rho {
            r.rho_violations.push(TubeViolation {
                time: t,
                error,
                radius: self.rho,
            });
        }
        if error > bound {
            r.uub_violations.push(TubeViolation {
                time: t,
                error,
                radius: bound,
            });
        }
        if self.collides(t, x) {
            return Verdict::Stop;
        }
        Verdict::Continue
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Region, Shape};
    use nalgebra::DMatrix;

    #[test]
    fn records_errors_violations_and_stops_at_a_collision() {
        let reference = Trajectory::new(
            vec![0.0, 10.0],
            DMatrix::from_column_slice(2, 2, &[0.0, 0.0, 10.0, 0.0]),
            DMatrix::zeros(1, 2),
            vec![],
        )
        .unwrap();
        let world = World::new(
            Region {
                min: [-1.0, -5.0],
                max: [11.0, 5.0],
            },
            vec![Shape::Circle {
                center: [5.0, 1.0],
                radius: 0.5,
            }],
        )
        .unwrap();
        let mut m = TubeMonitor::new(
            &reference,
            0.4,
            |t| 0.4 * (-t).exp() + 0.1,
            Some(&world),
            [0, 1],
            0.1,
            &[],
        );
        // On the plan, then 0.3 off (inside ρ, outside the decayed UUB), then into the disc.
        assert_eq!(
            m.observe(0.0, &DVector::from_vec(vec![0.0, 0.0]), &DVector::zeros(1)),
            Verdict::Continue
        );
        assert_eq!(
            m.observe(3.0, &DVector::from_vec(vec![3.0, 0.3]), &DVector::zeros(1)),
            Verdict::Continue
        );
        assert_eq!(
            m.observe(4.0, &DVector::from_vec(vec![4.0, 0.5]), &DVector::zeros(1)),
            Verdict::Continue
        );
        assert_eq!(
            m.observe(5.0, &DVector::from_vec(vec![5.0, 0.45]), &DVector::zeros(1)),
            Verdict::Stop
        );
        let r = m.into_record();
        assert_eq!(r.times, [0.0, 3.0, 4.0, 5.0]);
        assert!((r.errors[1] - 0.3).abs() < 1e-12);
        assert_eq!(r.uub_violations.len(), 3);
        assert_eq!(r.rho_violations.len(), 2);
        assert_eq!(r.rho_violations[0].time, 4.0);
        assert_eq!(r.collision_time, Some(5.0));
        assert!((r.max_error - 0.5).abs() < 1e-12);
    }

    #[test]
    fn watches_the_position_tube_and_every_coordinate_margin() {
        let reference = Trajectory::new(
            vec![0.0, 10.0],
            DMatrix::zeros(3, 2),
            DMatrix::zeros(1, 2),
            vec![2],
        )
        .unwrap();
        let mut m = TubeMonitor::new(&reference, 1.0, |_| 1.0, None, [0, 1], 0.0, &[2])
            .with_directions(0.5, &[0.4, 0.4, 0.2]);
        let u = DVector::zeros(1);
        // Inside all: |e| = (0.3, 0.3, 0.1).
        m.observe(0.0, &DVector::from_vec(vec![0.3, 0.3, 0.1]), &u);
        // Position 0.3√2 ≈ 0.42 < 0.5, but the heading 0.25 > 0.2 (wrapped: 2π + 0.25).
        m.observe(
            1.0,
            &DVector::from_vec(vec![0.3, -0.3, std::f64::consts::TAU + 0.25]),
            &u,
        );
        // Position 0.6 > 0.5 while every coordinate but x is inside.
        m.observe(2.0, &DVector::from_vec(vec![0.6, 0.0, 0.0]), &u);
        let r = m.into_record();
        assert_eq!(r.position_violations, 1);
        assert_eq!(r.coordinate_violations, 2);
        assert!(r.rho_violations.is_empty());
        assert!((r.max_position_error - 0.6).abs() < 1e-12);
        assert!((r.max_coordinate_ratio[0] - 1.5).abs() < 1e-12);
        assert!((r.max_coordinate_ratio[2] - 1.25).abs() < 1e-9);
        assert!((r.max_coordinate_ratio[1] - 0.75).abs() < 1e-12);
    }

    /// `ρ(t) = min(0.9 e^{−t} + 0.1, 1)`, `ρ = 1`: the decaying bound of the tests below.
    fn decaying(t: f64) -> f64 {
        (0.9 * (-t).exp() + 0.1).min(1.0)
    }

    /// A straight plan `x_d(t) = (t, 0, 0)` with the heading (coordinate 2) an angle, watched
    /// with `ρ = 1`, `ρ_position = 0.5` and margins `(0.5, 0.5, 0.8)`: `κ_P = 0.5`, `κ = (0.5,
    /// 0.5, 0.8)`.
    fn straight_plan() -> Trajectory {
        Trajectory::new(
            vec![0.0, 10.0],
            DMatrix::from_column_slice(3, 2, &[0.0, 0.0, 0.0, 10.0, 0.0, 0.0]),
            DMatrix::zeros(1, 2),
            vec![2],
        )
        .unwrap()
    }

    fn watch(reference: &Trajectory, samples: &[(f64, [f64; 3])]) -> TubeRecord {
        let mut m = TubeMonitor::new(reference, 1.0, decaying, None, [0, 1], 0.0, &[2])
            .with_directions(0.5, &[0.5, 0.5, 0.8])
            .with_capacity(samples.len());
        let u = DVector::zeros(1);
        for &(t, e) in samples {
            let x = DVector::from_vec(vec![t + e[0], e[1], e[2]]);
            assert_eq!(m.observe(t, &x, &u), Verdict::Continue);
        }
        m.into_record()
    }

    #[test]
    fn flags_a_run_that_leaves_the_decaying_position_tube_but_not_rho() {
        let reference = straight_plan();
        // At t = 2, ρ(2) = 0.9e^{−2} + 0.1 ≈ 0.2218 and ρ_position(2) = 0.5 ρ(2) ≈ 0.1109:
        // e = (0.08, 0.08, 0) has ‖P e‖ = ‖e‖ ≈ 0.1131, inside ρ, ρ_position, ρ(2) and every
        // ρ_i(2) = 0.5 ρ(2) (|e_i| = 0.08), outside ρ_position(2) only.
        let r = watch(
            &reference,
            &[(0.0, [0.3, 0.0, 0.0]), (2.0, [0.08, 0.08, 0.0])],
        );
        let e = 0.08 * std::f64::consts::SQRT_2;
        assert!(e < decaying(2.0) && e > 0.5 * decaying(2.0) && 0.08 < 0.5 * decaying(2.0));
        assert!(r.rho_violations.is_empty() && r.uub_violations.is_empty());
        assert_eq!((r.position_violations, r.coordinate_violations), (0, 0));
        assert_eq!(r.decaying_position_violations, 1);
        assert_eq!(r.decaying_coordinate_violations, 0);
        assert_eq!(r.outside_a_decaying_tube, 1);
        assert!((r.position_errors[1] - e).abs() < 1e-15);
        let worst = e / (0.5 * decaying(2.0));
        assert!((r.max_position_error_over_decaying - worst).abs() < 1e-12 * worst);
        // ‖e‖/ρ(t): 0.3/ρ(0) = 0.3 at the start, 0.1131/0.2218 ≈ 0.51 at t = 2.
        let full = (0.3 / decaying(0.0)).max(e / decaying(2.0));
        assert!((r.max_error_over_decaying - full).abs() < 1e-12 * full);
        assert_eq!(r.ultimate_bound, [1.0, decaying(2.0)]);
    }

    #[test]
    fn counts_every_decaying_tube_apart_and_takes_given_factors() {
        let reference = straight_plan();
        let samples = [
            (0.0, [0.3, 0.0, 0.0]),
            // Only the heading: 0.09 > ρ_2(5) = 0.8 ρ(5) ≈ 0.0848 (wrapped from 2π + 0.09).
            (5.0, [0.0, 0.0, std::f64::consts::TAU + 0.09]),
            // Everything decaying: 0.12 > ρ(8) ≈ 0.1003; the uniform tubes still hold.
            (8.0, [0.12, 0.0, 0.0]),
        ];
        let r = watch(&reference, &samples);
        assert!(0.09 > 0.8 * decaying(5.0) && 0.09 < decaying(5.0));
        assert_eq!(r.uub_violations.len(), 1);
        assert_eq!(r.uub_violations[0].time, 8.0);
        assert_eq!(r.decaying_position_violations, 1);
        assert_eq!(r.decaying_coordinate_violations, 2);
        assert_eq!(r.outside_a_decaying_tube, 2);
        assert_eq!((r.position_violations, r.coordinate_violations), (0, 0));
        let worst = 0.12 / (0.5 * decaying(8.0));
        assert!((r.max_coordinate_error_over_decaying - worst).abs() < 1e-12 * worst);
        // Given factors instead of the ratios: with κ = 1 the heading's 0.09 < ρ(5) passes at
        // t = 5; at t = 8 the error leaves every tube, ρ(t) included, and counts once.
        let mut m = TubeMonitor::new(&reference, 1.0, decaying, None, [0, 1], 0.0, &[2])
            .with_directions(0.5, &[0.5, 0.5, 0.8])
            .with_decaying_factors(1.0, &[1.0, 1.0, 1.0]);
        let u = DVector::zeros(1);
        for &(t, e) in &samples {
            m.observe(t, &DVector::from_vec(vec![t + e[0], e[1], e[2]]), &u);
        }
        let r = m.into_record();
        assert_eq!(r.decaying_position_violations, 1);
        assert_eq!(r.decaying_coordinate_violations, 1);
        assert_eq!(r.outside_a_decaying_tube, 1);
    }
}
