//! Independent verification of a plan (theory.md §8.3, §9 "Planner"), run on every plan before
//! it may be called solved.
//!
//! For each knot interval `[t_k, t_{k+1}]` the learned model is re-integrated from `x_d(t_k)`
//! under the held input `u_d(t_k)` with RK4 at `h/s` (`s` sub-steps). Then:
//!
//! * **dynamics**: the defect `‖x̃(t_{k+1}) − x_d(t_{k+1})‖` (angles wrapped) is at most the
//!   tolerance (multiple-shooting form: open-loop re-integration of an unstable model over the
//!   whole horizon would amplify round-off, not detect infeasibility);
//! * **obstacles**: the polyline through every sub-step position keeps the world's signed
//!   clearance `c(p) ≥ ρ(t) + r_vehicle`, checked by the world's sphere tracing between the
//!   sub-steps, with `ρ(t)` the largest tube radius over the interval;
//! * **bounds**: every knot and sub-step state lies in the (tightened) state bounds and the
//!   world rectangle, every input in the input bounds, up to a stated tolerance;
//! * **goal**: the last position lies in the goal region.

use nalgebra::{DMatrix, DVector, Point2};
use serde::{Deserialize, Serialize};

use super::problem::PlanningProblem;
use crate::numerics::Rk4;
use crate::trajectory::Trajectory;

/// Tolerances of the check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerifySettings {
    /// RK4 sub-steps per knot interval (theory.md §8.3: `h/10`).
    pub substeps: usize,
    /// Largest admissible one-interval defect (state units).
    pub defect_tolerance: f64,
    /// Largest admissible excess over a state or input bound.
    pub bound_tolerance: f64,
    /// Resolution of the sphere tracing between sub-steps (m).
    pub min_step: f64,
    /// Whether the last position must lie in the goal region (BIT* edges: no).
    pub require_goal: bool,
}

impl Default for VerifySettings {
    fn default() -> Self {
        Self {
            substeps: 10,
            defect_tolerance: 1e-3,
            bound_tolerance: 1e-3,
            min_step: 1e-3,
            require_goal: true,
        }
    }
}

/// Where and how a plan failed the check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum VerificationFailure {
    /// The tube touches an obstacle.
    Collision {
        /// Time of the first violating sample (s).
        time: f64,
        /// Its position.
        position: [f64; 2],
        /// Clearance there (m).
        clearance: f64,
        /// `ρ(t) + r_vehicle`.
        required: f64,
    },
    /// A state left its bounds (or the position the world rectangle).
    StateBound {
        /// Time (s).
        time: f64,
        /// The coordinate.
        coordinate: usize,
        /// Its value.
        value: f64,
    },
    /// An input left its bounds.
    InputBound {
        /// Time (s).
        time: f64,
        /// The input coordinate.
        coordinate: usize,
        /// Its value.
        value: f64,
    },
    /// The trajectory does not follow the learned model.
    Dynamics {
        /// Index of the interval's first knot.
        knot: usize,
        /// Its time (s).
        time: f64,
        /// `‖x̃(t_{k+1}) − x_d(t_{k+1})‖`.
        defect: f64,
    },
    /// The last position is outside the goal region.
    Goal {
        /// The last position.
        position: [f64; 2],
        /// Its distance to the goal centre (m).
        distance: f64,
    },
}

/// The result of [`verify`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// Whether every check passed.
    pub passed: bool,
    /// The smallest `c(p) − ρ(t)` over the samples (m); at least `r_vehicle` when clear.
    pub min_clearance_minus_rho: f64,
    /// The largest one-interval defect.
    pub max_defect: f64,
    /// The first failure of each kind, in time order of discovery.
    pub failures: Vec<VerificationFailure>,
}

/// Checks `trajectory` against `problem` (see the module doc).
pub fn verify(
    problem: &PlanningProblem<'_>,
    trajectory: &Trajectory,
    settings: &VerifySettings,
) -> Verification {
    let system = problem.model.system();
    let (n, m) = (system.state_dim(), system.input_dim());
    let pos = system.position_coordinates();
    let angles = system.angle_coordinates();
    let r_v = problem.vehicle_radius;
    let (times, xs, us) = (trajectory.times(), trajectory.states(), trajectory.inputs());
    let mut out = Verification {
        passed: true,
        min_clearance_minus_rho: f64::INFINITY,
        max_defect: 0.0,
        failures: Vec::new(),
    };
    let push = |out: &mut Verification, f: VerificationFailure| {
        out.passed = false;
        if !out
            .failures
            .iter()
            .any(|g| std::mem::discriminant(g) == std::mem::discriminant(&f))
        {
            out.failures.push(f);
        }
    };
    let (mut rk4, mut b, mut nu) = (Rk4::new(n), DMatrix::zeros(n, m), DVector::zeros(m));
    let mut x = DVector::zeros(n);
    let mut u = DVector::zeros(m);
    let tol = settings.bound_tolerance;
    let region = problem.world.bounds();
    let check_state = |out: &mut Verification, t: f64, x: &DVector<f64>| {
        let sb = &problem.state_bounds;
        for i in 0..n {
            if !(x[i] >= sb.lower[i] - tol && x[i] <= sb.upper[i] + tol) {
                push(
                    out,
                    VerificationFailure::StateBound {
                        time: t,
                        coordinate: i,
                        value: x[i],
                    },
                );
            }
        }
        let req = problem.tube.radius_at(t) + r_v;
        for (axis, &i) in pos.iter().enumerate() {
            if !(x[i] >= region.min[axis] + req - tol && x[i] <= region.max[axis] - req + tol) {
                push(
                    out,
                    VerificationFailure::StateBound {
                        time: t,
                        coordinate: i,
                        value: x[i],
                    },
                );
            }
        }
    };
    let k_last = times.len() - 1;
    check_state(&mut out, times[0], &xs.column(0).into_owned());
    let substeps = settings.substeps.max(1);
    let mut points = Vec::with_capacity(substeps + 1);
    for k in 0..k_last {
        let (t0, t1) = (times[k], times[k + 1]);
        let dt = (t1 - t0) / substeps as f64;
        x.copy_from(&xs.column(k));
        u.copy_from(&us.column(k));
        let ub = &problem.input_bounds;
        for j in 0..m {
            if !(u[j] >= ub.lower[j] - tol && u[j] <= ub.upper[j] + tol) {
                push(
                    &mut out,
                    VerificationFailure::InputBound {
                        time: t0,
                        coordinate: j,
                        value: u[j],
                    },
                );
            }
        }
        points.clear();
        points.push(system.position(&x));
        let mut rho = problem.tube.radius_at(t0);
        for s in 1..=substeps {
            rk4.step(&mut x, dt, |x, d| {
                problem.model.dynamics(x, &u, &mut b, &mut nu, d)
            });
            let t = t0 + s as f64 * dt;
            rho = rho.max(problem.tube.radius_at(t));
            points.push(system.position(&x));
            if s < substeps {
                check_state(&mut out, t, &x);
            }
        }
        let mut defect: f64 = 0.0;
        for i in 0..n {
            let mut e = x[i] - xs[(i, k + 1)];
            if angles.contains(&i) {
                e = crate::numerics::wrap_angle(e);
            }
            defect += e * e;
        }
        let defect = defect.sqrt();
        if !defect.is_finite() || defect > settings.defect_tolerance {
            push(
                &mut out,
                VerificationFailure::Dynamics {
                    knot: k,
                    time: t0,
                    defect,
                },
            );
        }
        out.max_defect = out.max_defect.max(if defect.is_finite() {
            defect
        } else {
            f64::INFINITY
        });
        check_state(&mut out, t1, &xs.column(k + 1).into_owned());
        let required = rho + r_v;
        let check = problem
            .world
            .check_path(&points, required, settings.min_step);
        out.min_clearance_minus_rho = out.min_clearance_minus_rho.min(check.min_clearance - rho);
        if let Some((seg, p)) = check.first_violation {
            push(
                &mut out,
                VerificationFailure::Collision {
                    time: t0 + seg as f64 * dt,
                    position: p,
                    clearance: problem.world.clearance(&Point2::new(p[0], p[1])),
                    required,
                },
            );
        }
    }
    if k_last == 0 {
        let p = system.position(&xs.column(0).into_owned());
        let rho = problem.tube.radius_at(times[0]);
        let c = problem.world.clearance(&p);
        out.min_clearance_minus_rho = c - rho;
        if c < rho + r_v {
            push(
                &mut out,
                VerificationFailure::Collision {
                    time: times[0],
                    position: [p.x, p.y],
                    clearance: c,
                    required: rho + r_v,
                },
            );
        }
    }
    if settings.require_goal {
        let p = system.position(&xs.column(k_last).into_owned());
        if !problem.goal.contains(&p) {
            let distance = (p - problem.goal.position).norm();
            push(
                &mut out,
                VerificationFailure::Goal {
                    position: [p.x, p.y],
                    distance,
                },
            );
        }
    }
    out
}

impl Verification {
    /// The failures in one line each, for messages.
    pub fn describe(&self) -> String {
        self.failures
            .iter()
            .map(|f| match f {
                VerificationFailure::Collision { time, position, clearance, required } => format!(
                    "collision at t = {time:.3} s, p = ({:.3}, {:.3}): clearance {clearance:.4} m < {required:.4} m",
                    position[0], position[1]
                ),
                VerificationFailure::StateBound { time, coordinate, value } => {
                    format!("state x_{coordinate} = {value:.4} out of bounds at t = {time:.3} s")
                }
                VerificationFailure::InputBound { time, coordinate, value } => {
                    format!("input u_{coordinate} = {value:.4} out of bounds at t = {time:.3} s")
                }
                VerificationFailure::Dynamics { knot, time, defect } => format!(
                    "dynamics defect {defect:.2e} after knot {knot} (t = {time:.3} s)"
                ),
                VerificationFailure::Goal { position, distance } => format!(
                    "ends at ({:.3}, {:.3}), {distance:.3} m from the goal centre",
                    position[0], position[1]
                ),
            })
            .collect::<Vec<_>>()
            .join("; ")
    }
}
