//! The runtime tube monitor (seed Thm 4; theory.md §6): at every control sample it records
//! `‖x − x_d(t)‖` against the certified radius `ρ` and the decaying ultimate bound
//! `δ̂(ω, t)`, the Riemannian energy when the controller reports one, the collisions with the
//! world (clearance of the vehicle's disc), and ends the run at the first collision.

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
    /// The decaying bound `min(δ̂(ω, t), ρ)` per sample.
    pub ultimate_bound: Vec<f64>,
    /// Samples with `‖x − x_d‖ > ρ`.
    pub rho_violations: Vec<TubeViolation>,
    /// Samples with `‖x − x_d‖ > δ̂(ω, t)`.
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
    /// coordinates that touches an obstacle ends the run.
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
            },
        }
    }

    /// Also watches the per-direction tubes: `‖P(x − x_d)‖ ≤ rho_position` over the position
    /// coordinates and `|x_i − x_d,i| ≤ margins[i]` per coordinate (angles wrapped).
    #[must_use = "a builder returns the changed value"]
    pub fn with_directions(mut self, rho_position: f64, margins: &[f64]) -> Self {
        self.record.rho_position = rho_position;
        self.record.max_coordinate_ratio = vec![0.0; margins.len()];
        self.margins = margins.to_vec();
        self
    }

    /// What was recorded.
    pub fn into_record(self) -> TubeRecord {
        self.record
    }
}

impl Monitor for TubeMonitor<'_> {
    fn observe(&mut self, t: f64, x: &DVector<f64>, _u: &DVector<f64>) -> Verdict {
        self.reference.state_at(t, &mut self.x_d);
        let r = &mut self.record;
        let (mut e2, mut p2, mut outside) = (0.0, 0.0, false);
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
                let ratio = if margin > 0.0 {
                    d.abs() / margin
                } else if d == 0.0 {
                    0.0
                } else {
                    f64::INFINITY
                };
                r.max_coordinate_ratio[i] = r.max_coordinate_ratio[i].max(ratio);
                outside |= ratio > 1.0;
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
        let bound = (self.uub)(t).min(self.rho);
        r.times.push(t);
        r.errors.push(error);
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
        if let Some(world) = self.world {
            let p = nalgebra::Point2::new(x[self.position[0]], x[self.position[1]]);
            let clearance = world.clearance(&p) - self.vehicle_radius;
            r.min_clearance = r.min_clearance.min(clearance);
            if clearance < 0.0 {
                r.collision_time = Some(t);
                return Verdict::Stop;
            }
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
}
