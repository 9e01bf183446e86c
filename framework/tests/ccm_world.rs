//! The shipped world files' `[metric] synthesize = …` sections produce verified metrics
//! through [`cl1::ccm::metric_for_world`] (the presets of `SynthesisPreset`), and a metric
//! file for another system is rejected.

use std::path::Path;

use cl1::ccm::{VerifySettings, metric_for_world, verify};
use cl1::spec::{Experiment, MetricSource};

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
        let s = synthesis.expect("synthesised");
        eprintln!(
            "{name}: λ = {}, {} samples, {:.2} s, w ∈ {:?}",
            metric.lambda(),
            s.samples,
            s.seconds,
            metric.w_bounds()
        );
        let report = verify(
            exp.system.as_ref(),
            &metric,
            &VerifySettings::denser_than(&s.settings.points, 3, 300),
        )
        .unwrap();
        assert!(report.passed, "{name}: {:?}", report.failures);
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
