//! `cl1 certify --design` on the shipped forest: the search's best candidate is feasible —
//! its world-file lines, pasted into a copy of the world, certify with exit 0 and the
//! predicted prior ρ — and no listed candidate with a smaller ρ is feasible (each candidate's
//! minimal tube recomputed independently, and every margin's targets refused by the design
//! for those below the best).

mod common;

use std::sync::Arc;

use cl1::LearnedModel;
use cl1::ccm::metric_for_world;
use cl1::certify::{LawParameters, LawRequest, TubeRequest, design, recertify};
use cl1::experiment::{
    FrozenHyperparameters, TARGET_MARGINS, plan_input_bound, round_up, search_design, space_for,
    with_prior_constants,
};
use cl1::spec::Experiment;
use common::{cl1, repo_root};

const RATES: [f64; 4] = [250.0, 500.0, 1000.0, 2000.0];
const OMEGA_TS: [f64; 4] = [0.05, 0.1, 0.2, 0.3];

#[test]
fn the_best_design_is_feasible_and_no_smaller_candidate_is() {
    let _ = cl1_systems::link();
    let world = repo_root().join("worlds/dubins_forest.toml");
    let experiment = Experiment::load(&world).unwrap();
    let (metric, _) = metric_for_world(
        experiment.system.as_ref(),
        experiment.metric.as_ref().unwrap(),
    )
    .unwrap();
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let plan = plan_input_bound(&experiment, &nominal).unwrap();
    let frozen = FrozenHyperparameters::for_experiment(&experiment).unwrap();
    let r0 = experiment.monte_carlo.initial_error.norm();
    let space = space_for(&experiment, RATES.to_vec(), OMEGA_TS.to_vec()).unwrap();

    let (search, checks) = with_prior_constants(&experiment, &metric, &frozen, plan, |c| {
        let search = search_design(&space, r0, c).unwrap();
        let (best, feasible) = search.best().expect("the forest has a feasible design");
        // Independently: each candidate's minimal tube, and for any below the best, the
        // design refusing every margin's targets.
        let mut checks = Vec::new();
        for (i, cand) in search.candidates.iter().enumerate() {
            let law = LawParameters::PiecewiseConstant {
                sample_period: cand.sample_period,
                a_s: space.a_s,
            };
            let Ok(prior) = recertify(cand.omega, &law, r0, f64::INFINITY, c) else {
                assert!(cand.outcome.is_err(), "{cand:?}");
                continue;
            };
            if prior.rho < feasible.prior.rho {
                for m in TARGET_MARGINS {
                    let request = TubeRequest {
                        initial_error: r0,
                        epsilon: round_up(prior.zeta_omega * (1.0 + m)),
                        rho_a: round_up(prior.zeta_adaptation * (1.0 + m)),
                        bandwidth: Some(cand.omega),
                        law: LawRequest::PiecewiseConstant {
                            sample_period: cand.sample_period,
                            a_s: space.a_s,
                        },
                    };
                    assert!(
                        design(&request, c).is_err(),
                        "a candidate below the best is feasible: {cand:?}"
                    );
                }
            }
            checks.push((i, prior.rho));
        }
        assert_eq!(best.rate_hz, 2000.0);
        (search, checks)
    })
    .unwrap();
    let (_, best) = search.best().unwrap();
    assert!(checks.len() >= search.candidates.len() / 2, "{checks:?}");
    for &(i, rho) in &checks {
        let cand = &search.candidates[i];
        // A candidate whose minimal tube exists may still lack targets the design accepts;
        // a feasible one carries exactly that tube, never below the best.
        if let Ok(f) = &cand.outcome {
            assert!((f.prior.rho - rho).abs() <= 1e-12 * rho, "{cand:?}");
            assert!(f.prior.rho >= best.prior.rho, "{cand:?}");
        }
    }
    // The shipped setting (1 kHz, ω = 300) is one of the candidates: README's 0.4535 m (the
    // sampled-data tube of theory.md §6.8).
    let shipped = search
        .candidates
        .iter()
        .find(|c| c.rate_hz == 1000.0 && (c.omega - 300.0).abs() < 1e-9)
        .unwrap();
    let rho = shipped.outcome.as_ref().unwrap().prior.rho;
    assert!((rho - 0.4535).abs() < 5e-5, "{rho}");

    // Through the binary: the printed lines, set in a copy of the world, certify with the
    // predicted ρ for mode cl1.
    let out = cl1(&["certify", "worlds/dubins_forest.toml", "--design"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(text.contains("<- best"), "{text}");
    assert!(text.contains("what limits ρ:"), "{text}");
    let lines = &text[text.find("[certificate]").expect("world lines")..];
    let world_text = std::fs::read_to_string(&world).unwrap();
    assert_eq!(Some(lines), search.world_lines(&world_text).as_deref());
    // The filter's line is the world's own inline `l1 = { … }` with the new bandwidth: it
    // pastes over the world's line, in the layout the scaffold writes.
    let l1_line = lines
        .lines()
        .find(|l| l.starts_with("l1 = {"))
        .expect("{lines}");
    assert!(
        l1_line.contains("law = \"piecewise_constant\""),
        "{l1_line}"
    );
    assert!(l1_line.contains("type = \"first_order\""), "{l1_line}");
    let set: toml_edit::DocumentMut = lines.parse().unwrap();
    let mut doc: toml_edit::DocumentMut = std::fs::read_to_string(&world).unwrap().parse().unwrap();
    doc["certificate"]["epsilon"] = set["certificate"]["epsilon"].clone();
    doc["certificate"]["rho_a"] = set["certificate"]["rho_a"].clone();
    doc["controller"]["rate_hz"] = set["controller"]["rate_hz"].clone();
    doc["simulation"]["plant_step"] = set["simulation"]["plant_step"].clone();
    let bandwidth = set["controller"]["l1"]["filter"]["bandwidth"]
        .as_float()
        .unwrap();
    let shipped_filter = "bandwidth = 300.0 }";
    let text = doc.to_string();
    assert_eq!(
        text.matches(shipped_filter).count(),
        1,
        "the forest's filter changed"
    );
    let text = text.replace(shipped_filter, &format!("bandwidth = {bandwidth:?} }}"));
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("forest_designed.toml");
    std::fs::write(&copy, text).unwrap();
    let (cert, _) = common::certify(&[copy.to_str().unwrap()]);
    let prior = cert["certificates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["mode"] == "cl1")
        .unwrap();
    let certified = prior["rho"].as_f64().unwrap();
    assert!(
        (certified - best.prior.rho).abs() <= 1e-9 * certified,
        "certified {certified} vs searched {}",
        best.prior.rho
    );
}

#[test]
fn an_infeasible_setting_names_the_settings_that_move_it() {
    // 250 Hz cannot meet the forest's ρ_a = 0.08 (its comment says so): the message says
    // which keys move ζ_Ts.
    let text = std::fs::read_to_string(repo_root().join("worlds/dubins_forest.toml"))
        .unwrap()
        .replace("rate_hz = 1000", "rate_hz = 250");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("slow.toml");
    std::fs::write(&path, text).unwrap();
    // (Not the directory holding the world file: that is the user's, and cl1 refuses it.)
    let out = cl1(&[
        "certify",
        path.to_str().unwrap(),
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("ζ_Ts"), "{err}");
    assert!(err.contains("raise `controller.rate_hz`"), "{err}");
    assert!(err.contains("`simulation.plant_step` a divisor"), "{err}");
    assert!(err.contains("`certificate.rho_a`"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
}
