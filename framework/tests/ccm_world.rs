//! The shipped world files' `[metric]` sections (synthesised through the presets of
//! `SynthesisPreset`, or a metric file) give metrics that verify on a denser grid, over a
//! box that contains the world's tube set; a metric file for another system is rejected.

use std::path::Path;

use cl1::ccm::MetricSource;
use cl1::ccm::{VerifySettings, metric_for_world, verify};
use cl1::certify::tube_set;
use cl1::spec::Experiment;

fn world(name: &str) -> Experiment {
    let _ = cl1_systems::link();
    Experiment::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../worlds/{name}.toml")))
        .unwrap()
}

#[test]
fn shipped_worlds_get_verified_metrics() {
    for name in ["dubins_forest", "quadrotor_bugtrap"] {
        let exp = world(name);
        let source = exp
            .metric
            .as_ref()
            .expect("the shipped worlds have a [metric] section");
        let (metric, synthesis) = metric_for_world(exp.system.as_ref(), source).unwrap();
        let settings = match &synthesis {
            Some(s) => {
                eprintln!(
                    "{name}: λ = {}, {} samples, {:.2} s, w ∈ {:?}",
                    metric.lambda(),
                    s.samples,
                    s.seconds,
                    metric.w_bounds()
                );
                VerifySettings::denser_than(&s.settings.points, 3, 300)
            }
            None => VerifySettings::uniform(&metric, 13, 300),
        };
        let report = verify(exp.system.as_ref(), &metric, &settings).unwrap();
        assert!(report.passed, "{name}: {:?}", report.failures);
        // The certificate's suprema are taken over the tube set: the metric must hold there.
        let set = tube_set(exp.system.as_ref(), &exp.world).unwrap();
        let domain = metric.domain();
        for i in 0..set.lower.len() {
            assert!(
                domain.lower[i] <= set.lower[i] && set.upper[i] <= domain.upper[i],
                "{name}: coordinate {i} of the tube set [{}, {}] is outside the metric's box [{}, {}]",
                set.lower[i],
                set.upper[i],
                domain.lower[i],
                domain.upper[i]
            );
        }
    }
}

#[test]
fn a_metric_file_for_another_system_is_rejected() {
    let exp = world("dubins_forest");
    let quad_metric =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds/metrics/planar_quadrotor.json");
    let err = metric_for_world(exp.system.as_ref(), &MetricSource::File(quad_metric)).unwrap_err();
    assert!(err.is_bad_input());
    assert!(err.to_string().contains("planar_quadrotor"), "{err}");
}
