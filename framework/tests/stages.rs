//! The typed stages of an experiment (issue #18): composed by hand they give exactly what
//! `run_experiment` gives, and each hands the next what it promises.

use cl1::experiment::{
    ConvergenceRule, Experiment, Learned, Mode, Planned, RunOptions, Silent, TraceSelection,
    certify, certify_and_plan, learn, report, results_json, run_experiment, track,
};

fn forest(runs: usize) -> Experiment {
    let _ = cl1_systems::link();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/dubins_forest.toml");
    let mut e = Experiment::load(path).unwrap();
    e.monte_carlo.runs = runs;
    e
}

/// The learn stage, then the certify⇄plan iteration under `rule`.
fn learn_and_plan(experiment: &Experiment, rule: ConvergenceRule) -> (Learned, Planned) {
    let mut timings = Vec::new();
    let learned = learn(experiment, &Silent, &mut timings).unwrap();
    let planned = certify_and_plan(experiment, &learned, rule, &Silent, &mut timings).unwrap();
    (learned, planned)
}

#[test]
fn the_stages_composed_by_hand_are_run_experiment() {
    let experiment = forest(2);
    let options = RunOptions {
        traces: TraceSelection::None,
        ..RunOptions::default()
    };
    let mut timings = Vec::new();
    let learned = learn(&experiment, &Silent, &mut timings).unwrap();
    assert_eq!(
        learned.sizes(),
        vec![25, 100],
        "[learning].batches without 0"
    );
    let planned = certify_and_plan(
        &experiment,
        &learned,
        ConvergenceRule::default(),
        &Silent,
        &mut timings,
    )
    .unwrap();
    // ccm, ccm_own_plan, cl1, and cl1_gp once per batch.
    assert_eq!(planned.modes.len(), 5);
    assert!(
        planned.convergence.converged(),
        "{}",
        planned.convergence.describe()
    );
    let tracked = track(
        &experiment,
        &learned,
        &planned,
        &options,
        &Silent,
        &mut timings,
    )
    .unwrap();
    assert!(
        tracked.runs.iter().all(|r| r.len() == 2),
        "two runs per solved mode"
    );
    let by_hand = report(&experiment, &planned, &tracked);

    let outcome = run_experiment(&experiment, &options, &Silent).unwrap();
    assert_eq!(
        serde_json::to_string(&by_hand).unwrap(),
        serde_json::to_string(&outcome.results).unwrap()
    );
    assert!(!results_json(&outcome).is_empty());
}

#[test]
fn a_certificate_for_larger_assumed_plan_bounds_is_no_smaller() {
    // Certify is monotone in what it assumes of the plans: assuming more input can only grow
    // the tube (the constants Δ_{u_d}, Δ_ẋ grow with it).
    let mut experiment = forest(1);
    experiment.monte_carlo.modes = vec![Mode::Cl1];
    let (learned, planned) = learn_and_plan(&experiment, ConvergenceRule::default());
    let assumed = planned.certified.assumed;
    let more = certify(&experiment, &learned, assumed.scaled(1.5)).unwrap();
    let (rho, rho_more) = (
        planned.certified.certificates.prior.rho,
        more.certificates.prior.rho,
    );
    assert!(
        rho_more >= rho,
        "ρ {rho} for the plan's bounds, {rho_more} for 1.5× them"
    );
}

#[test]
fn a_round_limit_of_one_is_reported_when_the_plans_need_more() {
    // With one round and nothing assumed beyond the nominal plan, a certified plan that needs
    // more input than assumed ends the iteration without convergence, and says so; when the
    // first plans fit, it converges in one round. Either way the report is consistent with
    // each mode's `within_assumed_bounds`.
    let mut experiment = forest(1);
    experiment.monte_carlo.modes = vec![Mode::Cl1];
    let rule = ConvergenceRule {
        max_rounds: 1,
        growth: 1.1,
    };
    let (learned, planned) = learn_and_plan(&experiment, rule);
    let mut timings = Vec::new();
    let options = RunOptions {
        traces: TraceSelection::None,
        ..RunOptions::default()
    };
    let tracked = track(
        &experiment,
        &learned,
        &planned,
        &options,
        &Silent,
        &mut timings,
    )
    .unwrap();
    let all_within = tracked.modes.iter().all(|m| m.within_assumed_bounds);
    assert_eq!(
        planned.convergence.converged(),
        all_within,
        "{}",
        planned.convergence.describe()
    );
}
