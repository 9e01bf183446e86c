//! Which runs keep their full trace (`runs/<label>_<k>.csv` and the figures): a Monte Carlo of
//! 10⁴ runs per mode cannot keep every trace (each is `K` control steps of state, input and
//! error, ~0.6 MB for the forest's 8 s at 1 kHz), while every run's summary is kept in
//! `results.json` and the columnar `runs.csv`.

use serde::{Deserialize, Serialize};

use super::RunResult;

/// Runs per mode kept by [`TraceSelection::Sample`]: the paper's figures show ten.
pub const TRACE_SAMPLE: usize = 10;

/// Which runs keep their trace.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TraceSelection {
    /// None (the figures then show the plans and tubes only).
    None,
    /// Every run that failed ([`RunResult::failed`]).
    Failed,
    /// The first [`TRACE_SAMPLE`] runs of every mode and every run that failed.
    #[default]
    Sample,
    /// Every run.
    All,
}

impl TraceSelection {
    /// The selection named `name` (`none`, `failed`, `sample`, `all`).
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "none" => Self::None,
            "failed" => Self::Failed,
            "sample" => Self::Sample,
            "all" => Self::All,
            _ => return None,
        })
    }

    /// Whether run `index` with result `run` keeps its trace.
    pub fn keeps(&self, index: usize, run: &RunResult) -> bool {
        match self {
            Self::None => false,
            Self::Failed => run.failed(),
            Self::Sample => index < TRACE_SAMPLE || run.failed(),
            Self::All => true,
        }
    }
}

impl RunResult {
    /// Whether the run collided, left a tube (`ρ`, `ρ_position` or a coordinate margin), left
    /// a decaying tube (`ρ(t)`, `ρ_position(t)` or a `ρ_i(t)`: [`RunResult::uub_violations`])
    /// or saturated its input.
    pub fn failed(&self) -> bool {
        self.collided
            || self.tube_violations > 0
            || self.position_violations > 0
            || self.coordinate_violations > 0
            || self.uub_violations > 0
            || self.saturated_steps > 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(collided: bool, saturated_steps: usize) -> RunResult {
        RunResult {
            index: 0,
            seed: 0,
            x0: vec![],
            reached_goal: !collided,
            collided,
            collision_time: None,
            max_error: 0.0,
            min_clearance: 1.0,
            max_error_over_rho: 0.1,
            tube_violations: 0,
            first_violation_time: None,
            uub_violations: 0,
            final_error: 0.0,
            max_energy: 0.0,
            steps: 1,
            max_position_error: 0.0,
            max_position_error_over_rho_position: 0.0,
            position_violations: 0,
            max_coordinate_error_over_margin: vec![],
            coordinate_violations: 0,
            decaying_violations: 0,
            decaying_position_violations: 0,
            decaying_coordinate_violations: 0,
            max_error_over_decaying: 0.0,
            max_position_error_over_decaying: 0.0,
            max_coordinate_error_over_decaying: 0.0,
            saturated_steps,
            guarantee_void: false,
            geodesic_capped: 0,
            geodesic_capped_poor_quality: 0,
            geodesic_proof_fallbacks: 0,
            geodesic_unproven_energy: 0,
            geodesic_outside_proven_set: 0,
        }
    }

    #[test]
    fn the_default_keeps_the_sample_and_every_failure() {
        let (ok, bad, saturated) = (run(false, 0), run(true, 0), run(false, 3));
        let s = TraceSelection::default();
        assert!(s.keeps(0, &ok) && s.keeps(TRACE_SAMPLE - 1, &ok));
        assert!(!s.keeps(TRACE_SAMPLE, &ok));
        assert!(s.keeps(5000, &bad) && s.keeps(5000, &saturated));
        assert!(!TraceSelection::Failed.keeps(0, &ok));
        assert!(TraceSelection::Failed.keeps(7, &bad));
        assert!(!TraceSelection::None.keeps(0, &bad));
        assert!(TraceSelection::All.keeps(123_456, &ok));
        for name in ["none", "failed", "sample", "all"] {
            assert!(TraceSelection::from_name(name).is_some());
        }
        assert_eq!(TraceSelection::from_name("some"), None);
    }
}
