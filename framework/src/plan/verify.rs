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
//!   clearance `c(p) ≥ max_{[t_k, t_{k+1}]} ρ + r_vehicle`, checked by the world's sphere
//!   tracing between the sub-steps: the largest tube radius anywhere on the interval (for a
//!   decaying tube, read as its samples are, the radius at `t_k`), so the time-varying
//!   inflation holds between the knots as well as at them;
//! * **bounds**: every knot and sub-step state at time `t` lies in the state bounds tightened
//!   by `ρ_i(t)` (constant `ρ_i` without a state tube) and the world rectangle shrunk by
//!   `ρ(t) + r_vehicle`, every input in the input bounds, up to a stated tolerance;
//! * **goal**: the last position lies in the goal region;
//! * **rest** (plans that must end at rest, theory.md §8.4): the last knot is an equilibrium of
//!   the learned model under the input held after the end,
//!   `‖f(x_K) + B(x_K)(u_K + ν(x_K))‖∞ ≤` the rest tolerance.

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
    /// Whether the last knot must be an equilibrium of the model under the input held after
    /// the end (a planner's `end_at_rest`; theory.md §8.4).
    #[serde(default)]
    pub require_rest: bool,
    /// Largest admissible `‖ẋ‖∞` at the last knot when `require_rest` (state units per s).
    #[serde(default = "default_rest_tolerance")]
    pub rest_tolerance: f64,
}

fn default_rest_tolerance() -> f64 {
    1e-3
}

impl Default for VerifySettings {
    fn default() -> Self {
        Self {
            substeps: 10,
            defect_tolerance: 1e-3,
            bound_tolerance: 1e-3,
            min_step: 1e-3,
            require_goal: true,
            require_rest: false,
            rest_tolerance: default_rest_tolerance(),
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
    /// The plan was to end at rest, and its last knot is not an equilibrium of the model.
    Rest {
        /// Time of the last knot (s).
        time: f64,
        /// `‖f(x_K) + B(x_K)(u_K + ν(x_K))‖∞` there.
        residual: f64,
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
    let mut check = Checker::new(problem, settings);
    let (times, xs) = (trajectory.times(), trajectory.states());
    let k_last = times.len() - 1;
    check.state(times[0], &xs.column(0).into_owned());
    for k in 0..k_last {
        check.interval(trajectory, k);
    }
    if k_last == 0 {
        check.lone_knot(trajectory);
    }
    if settings.require_goal {
        check.goal(trajectory);
    }
    if settings.require_rest {
        check.rest(trajectory);
    }
    check.out
}

/// The check in progress: the problem, the tolerances, the re-integration buffers and the
/// verdict so far.
struct Checker<'p, 'a> {
    problem: &'p PlanningProblem<'a>,
    settings: &'p VerifySettings,
    rk4: Rk4,
    b: DMatrix<f64>,
    nu: DVector<f64>,
    x: DVector<f64>,
    u: DVector<f64>,
    /// Sub-step positions of the current interval.
    points: Vec<Point2<f64>>,
    out: Verification,
}

impl<'p, 'a> Checker<'p, 'a> {
    fn new(problem: &'p PlanningProblem<'a>, settings: &'p VerifySettings) -> Self {
        let system = problem.model.system();
        let (n, m) = (system.state_dim(), system.input_dim());
        Self {
            problem,
            settings,
            rk4: Rk4::new(n),
            b: DMatrix::zeros(n, m),
            nu: DVector::zeros(m),
            x: DVector::zeros(n),
            u: DVector::zeros(m),
            points: Vec::with_capacity(settings.substeps.max(1) + 1),
            out: Verification {
                passed: true,
                min_clearance_minus_rho: f64::INFINITY,
                max_defect: 0.0,
                failures: Vec::new(),
            },
        }
    }

    /// Records a failure (the first of each kind is kept).
    fn push(&mut self, f: VerificationFailure) {
        let out = &mut self.out;
        out.passed = false;
        if !out
            .failures
            .iter()
            .any(|g| std::mem::discriminant(g) == std::mem::discriminant(&f))
        {
            out.failures.push(f);
        }
    }

    /// State bounds (tightened by `ρ_i(t)` with a state tube) and the world rectangle shrunk
    /// by `ρ(t) + r_vehicle`, at time `t`.
    fn state(&mut self, t: f64, x: &DVector<f64>) {
        let problem = self.problem;
        let system = problem.model.system();
        let tol = self.settings.bound_tolerance;
        for i in 0..system.state_dim() {
            let (lower, upper) = problem.state_bounds_at(i, t);
            if !(x[i] >= lower - tol && x[i] <= upper + tol) {
                self.push(VerificationFailure::StateBound {
                    time: t,
                    coordinate: i,
                    value: x[i],
                });
            }
        }
        let region = problem.world.bounds();
        let req = problem.tube.radius_at(t) + problem.vehicle_radius;
        for (axis, &i) in system.position_coordinates().iter().enumerate() {
            if !(x[i] >= region.min[axis] + req - tol && x[i] <= region.max[axis] - req + tol) {
                self.push(VerificationFailure::StateBound {
                    time: t,
                    coordinate: i,
                    value: x[i],
                });
            }
        }
    }

    /// The input bounds for the input held from `t0`, already in `self.u`.
    fn input(&mut self, t0: f64) {
        let tol = self.settings.bound_tolerance;
        let ub = &self.problem.input_bounds;
        for j in 0..self.u.len() {
            let v = self.u[j];
            if !(v >= ub.lower[j] - tol && v <= ub.upper[j] + tol) {
                self.push(VerificationFailure::InputBound {
                    time: t0,
                    coordinate: j,
                    value: v,
                });
            }
        }
    }

    /// Knot interval `k`: its input, the re-integrated sub-steps and their bounds, the defect
    /// at the next knot, that knot's bounds, and the clearance of the sub-step polyline.
    fn interval(&mut self, trajectory: &Trajectory, k: usize) {
        let (times, xs, us) = (trajectory.times(), trajectory.states(), trajectory.inputs());
        let (t0, t1) = (times[k], times[k + 1]);
        let substeps = self.settings.substeps.max(1);
        let dt = (t1 - t0) / substeps as f64;
        self.x.copy_from(&xs.column(k));
        self.u.copy_from(&us.column(k));
        self.input(t0);
        self.integrate(t0, dt, substeps);
        self.defect(trajectory, k);
        self.state(t1, &xs.column(k + 1).into_owned());
        // The largest radius anywhere on the interval, not only at its samples.
        let rho = self.problem.tube.max_over(t0, t1);
        self.clearance(t0, dt, rho);
    }

    /// RK4 from `self.x` under `self.u` over `substeps` steps of `dt`, collecting the positions
    /// and checking the bounds at the inner sub-steps (each at its own time).
    fn integrate(&mut self, t0: f64, dt: f64, substeps: usize) {
        let problem = self.problem;
        let system = problem.model.system();
        let model = problem.model;
        self.points.clear();
        self.points.push(system.position(&self.x));
        for s in 1..=substeps {
            let (u, b, nu) = (&self.u, &mut self.b, &mut self.nu);
            self.rk4
                .step(&mut self.x, dt, |x, d| model.dynamics(x, u, b, nu, d));
            let t = t0 + s as f64 * dt;
            self.points.push(system.position(&self.x));
            if s < substeps {
                let x = std::mem::take(&mut self.x);
                self.state(t, &x);
                self.x = x;
            }
        }
    }

    /// `‖x̃(t_{k+1}) − x_d(t_{k+1})‖` (angles wrapped) against the tolerance.
    fn defect(&mut self, trajectory: &Trajectory, k: usize) {
        let system = self.problem.model.system();
        let angles = system.angle_coordinates();
        let (t0, xs) = (trajectory.times()[k], trajectory.states());
        let mut defect: f64 = 0.0;
        for i in 0..system.state_dim() {
            let mut e = self.x[i] - xs[(i, k + 1)];
            if angles.contains(&i) {
                e = crate::numerics::wrap_angle(e);
            }
            defect += e * e;
        }
        let defect = defect.sqrt();
        if !defect.is_finite() || defect > self.settings.defect_tolerance {
            self.push(VerificationFailure::Dynamics {
                knot: k,
                time: t0,
                defect,
            });
        }
        self.out.max_defect = self.out.max_defect.max(if defect.is_finite() {
            defect
        } else {
            f64::INFINITY
        });
    }

    /// The world's sphere tracing along the sub-step polyline at `ρ + r_vehicle`.
    fn clearance(&mut self, t0: f64, dt: f64, rho: f64) {
        let problem = self.problem;
        let required = rho + problem.vehicle_radius;
        let check = problem
            .world
            .check_path(&self.points, required, self.settings.min_step);
        self.out.min_clearance_minus_rho = self
            .out
            .min_clearance_minus_rho
            .min(check.min_clearance - rho);
        if let Some((seg, p)) = check.first_violation {
            self.push(VerificationFailure::Collision {
                time: t0 + seg as f64 * dt,
                position: p,
                clearance: problem.world.clearance(&Point2::new(p[0], p[1])),
                required,
            });
        }
    }

    /// A one-knot trajectory: the clearance of its only position.
    fn lone_knot(&mut self, trajectory: &Trajectory) {
        let problem = self.problem;
        let system = problem.model.system();
        let t = trajectory.times()[0];
        let p = system.position(&trajectory.states().column(0).into_owned());
        let rho = problem.tube.radius_at(t);
        let r_v = problem.vehicle_radius;
        let c = problem.world.clearance(&p);
        self.out.min_clearance_minus_rho = c - rho;
        if c < rho + r_v {
            self.push(VerificationFailure::Collision {
                time: t,
                position: [p.x, p.y],
                clearance: c,
                required: rho + r_v,
            });
        }
    }

    /// The last position in the goal region.
    fn goal(&mut self, trajectory: &Trajectory) {
        let problem = self.problem;
        let xs = trajectory.states();
        let p = problem
            .model
            .system()
            .position(&xs.column(xs.ncols() - 1).into_owned());
        if !problem.goal.contains(&p) {
            let distance = (p - problem.goal.position).norm();
            self.push(VerificationFailure::Goal {
                position: [p.x, p.y],
                distance,
            });
        }
    }

    /// The last knot at rest: `‖f(x_K) + B(x_K)(u_K + ν(x_K))‖∞` within the tolerance
    /// (theory.md §8.4), with `u_K` the input held after the end.
    fn rest(&mut self, trajectory: &Trajectory) {
        let (times, xs, us) = (trajectory.times(), trajectory.states(), trajectory.inputs());
        let last = times.len() - 1;
        self.x.copy_from(&xs.column(last));
        self.u.copy_from(&us.column(last));
        let mut xdot = DVector::zeros(self.x.len());
        self.problem
            .model
            .dynamics(&self.x, &self.u, &mut self.b, &mut self.nu, &mut xdot);
        let residual = if xdot.iter().all(|v| v.is_finite()) {
            xdot.amax()
        } else {
            f64::INFINITY
        };
        if residual > self.settings.rest_tolerance {
            self.push(VerificationFailure::Rest {
                time: times[last],
                residual,
            });
        }
    }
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
                VerificationFailure::Rest { time, residual } => format!(
                    "not at rest at the end (t = {time:.3} s): ‖ẋ‖∞ = {residual:.2e}"
                ),
            })
            .collect::<Vec<_>>()
            .join("; ")
    }
}
