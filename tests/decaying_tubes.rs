//! Issue #30, deliverable 1 and its test of deliverable 8: the decaying tubes per direction,
//! `ρ(t) = min(δ̂(ω, t), ρ)`, `κ_P ρ(t)` and `κ_i ρ(t)`, that `certificate.json` (every
//! entry, and the nominal tube of `ccm`) and `results.json` (every mode) record as samples
//! with the closed form's coefficients. Read linearly between samples and held after the
//! last one (theory.md §6.3, "Sampled decaying tubes"), the sampled tube is never below the
//! closed form, evaluated here independently from the recorded coefficients on 100 points
//! per sample interval.

mod common;

use cl1::certify::{
    CHORD_TOLERANCE, DecayingCoefficients, DecayingTube, MAX_INTERVALS, MIN_INTERVALS,
};
use common::{certify, run_ok};
use serde_json::Value;

/// Points per sample interval the closed form is checked at.
const FINE: usize = 100;

/// `min(a e^{−λt} + b, cap)`, from the recorded coefficients.
fn closed_form(coefficients: &Value, t: f64) -> f64 {
    let f = |k: &str| coefficients[k].as_f64().unwrap_or_else(|| panic!("`{k}`"));
    (f("transient") * (-f("rate") * t).exp() + f("floor")).min(f("cap"))
}

/// The samples read as the doc says: linear between them, held before the first and after
/// the last.
fn read(times: &[f64], values: &[f64], t: f64) -> f64 {
    assert_eq!(times.len(), values.len());
    if t <= times[0] {
        return values[0];
    }
    for w in 0..times.len() - 1 {
        let (t0, t1) = (times[w], times[w + 1]);
        if t <= t1 {
            return values[w] + (values[w + 1] - values[w]) * (t - t0) / (t1 - t0);
        }
    }
    values[values.len() - 1]
}

/// Every sample interval at `FINE` points, and as far again after the last sample.
fn fine_grid(times: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for w in times.windows(2) {
        out.extend((0..FINE).map(|k| w[0] + (w[1] - w[0]) * k as f64 / FINE as f64));
    }
    let last = *times.last().unwrap();
    out.extend((0..=FINE).map(|k| last * (1.0 + k as f64 / FINE as f64)));
    out
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Checks one recorded `"decaying"` object: the samples' shape, and every direction's tube,
/// read by the rule, at or above its closed form `κ min(δ̂, ρ)` everywhere. `kappa` are the
/// factors `(κ_P, κ_i)` as the certificate's `directions` give them. Returns `ρ(t)` at the
/// last sample.
fn check_conservative(what: &str, d: &Value, kappa: (f64, &[f64])) -> f64 {
    let c = &d["coefficients"];
    let t = floats(&d["t"]);
    let full = floats(&d["full"]);
    let position = floats(&d["position"]);
    let coordinates: Vec<Vec<f64>> = d["coordinates"]
        .as_array()
        .unwrap()
        .iter()
        .map(floats)
        .collect();
    assert_eq!(t[0], 0.0, "{what}");
    assert!(t.windows(2).all(|w| w[1] > w[0]), "{what}: times increase");
    assert_eq!(*t.last().unwrap(), d["horizon"].as_f64().unwrap(), "{what}");
    assert!(t.len() > MIN_INTERVALS, "{what}: {} samples", t.len());
    assert_eq!(d["position_factor"].as_f64().unwrap(), kappa.0, "{what}");
    assert_eq!(floats(&d["coordinate_factors"]), kappa.1, "{what}");
    assert_eq!(coordinates.len(), kappa.1.len(), "{what}");
    let cap = c["cap"].as_f64().unwrap();
    assert!(full.iter().all(|&v| v <= cap), "{what}: capped at ρ");
    let mut tubes = vec![("full", 1.0, &full), ("position", kappa.0, &position)];
    tubes.extend(
        kappa
            .1
            .iter()
            .zip(&coordinates)
            .map(|(&k, v)| ("coordinate", k, v)),
    );
    let excess = d["chord_excess_bound"].as_f64().unwrap();
    let horizon = *t.last().unwrap();
    for s in fine_grid(&t) {
        let exact = closed_form(c, s);
        for (name, k, values) in &tubes {
            let sampled = read(&t, values, s);
            assert!(
                sampled >= k * exact,
                "{what}: the sampled {name} tube {sampled:e} is below the closed form {:e} at t = {s}",
                k * exact
            );
            // And, up to the horizon, no looser than the recorded bound on the chord's excess
            // (tightness; after it the last value is held).
            assert!(
                s > horizon || sampled - k * exact <= k * (excess + 1e-13 * cap),
                "{what}: the sampled {name} tube {sampled:e} exceeds the closed form {:e} at t = {s} by more than {excess:e}",
                k * exact
            );
        }
    }
    *full.last().unwrap()
}

/// The coefficients are the certificate's own `δ̂`: they add up, and give its `uub` samples.
fn check_coefficients(what: &str, entry: &Value) {
    let c = &entry["decaying"]["coefficients"];
    let f = |k: &str| c[k].as_f64().unwrap();
    assert_eq!(f("cap"), entry["rho"].as_f64().unwrap(), "{what}");
    assert_eq!(f("rho_a"), entry["rho_a"].as_f64().unwrap(), "{what}");
    assert_eq!(
        f("rate"),
        entry["constants"]["lambda"]["value"].as_f64().unwrap(),
        "{what}"
    );
    let sum = f("initial_error_term") + f("filter_transient_term");
    assert!((f("transient") - sum).abs() <= 1e-15 * sum, "{what}");
    let sum = f("filter_floor_term") + f("rho_a");
    assert!((f("floor") - sum).abs() <= 1e-15 * sum, "{what}");
    for s in entry["uub"].as_array().unwrap() {
        let (t, r) = (s[0].as_f64().unwrap(), s[1].as_f64().unwrap());
        let exact = closed_form(c, t);
        assert!(
            (exact - r).abs() <= 1e-12 * r,
            "{what}: δ̂({t}) = {exact} from the coefficients, {r} in `uub`"
        );
    }
}

fn kappa(directions: &Value) -> (f64, Vec<f64>) {
    (
        directions["position_factor"].as_f64().unwrap(),
        floats(&directions["coordinate_factors"]),
    )
}

#[test]
fn the_sampled_tube_is_never_below_the_closed_form_between_samples() {
    for (world, last_expected) in [
        // The decaying bound at the last sample, cl1 / N = 25 / N = 100 (the sampled-data tube
        // of theory.md §6.8; the table had 0.069 / 0.024 / 0.017 in continuous time).
        ("worlds/dubins_forest.toml", Some([0.061, 0.023, 0.018])),
        ("worlds/quadrotor_bugtrap.toml", None),
    ] {
        let (doc, _) = certify(&[world]);
        let certificates = doc["certificates"].as_array().unwrap();
        let mut last = Vec::new();
        for entry in certificates {
            let what = format!("{world} {} N = {}", entry["mode"], entry["data_size"]);
            let d = &entry["decaying"];
            assert_eq!(d["certified"], true, "{what}");
            check_coefficients(&what, entry);
            let (kp, ki) = kappa(&entry["directions"]);
            let end = check_conservative(&what, d, (kp, &ki));
            // The certificate's horizon is its `uub`'s: the same value at the last sample, up
            // to the outward rounding.
            let uub_end = entry["uub"].as_array().unwrap().last().unwrap()[1]
                .as_f64()
                .unwrap();
            assert!(end >= uub_end && end <= uub_end * (1.0 + 1e-11), "{what}");
            // At t = 0 the tubes are within the uniform ones.
            let position0 = d["position"][0].as_f64().unwrap();
            assert!(
                position0 <= entry["rho_position"].as_f64().unwrap(),
                "{what}"
            );
            for (i, r) in floats(&entry["rho_coordinates"]).iter().enumerate() {
                assert!(d["coordinates"][i][0].as_f64().unwrap() <= *r, "{what}");
            }
            last.push(end);
        }
        if let Some(expected) = last_expected {
            let rounded: Vec<f64> = last.iter().map(|v| (v * 1e3).round() / 1e3).collect();
            assert_eq!(rounded, expected, "{world}: {last:?}");
        }
        // More data, a lower floor.
        assert!(
            last[1..].windows(2).all(|w| w[1] < w[0]),
            "{world}: {last:?}"
        );
        // The nominal tube of `ccm`: √(ᾱ/α̲) r₀ e^{−λt}, not certified.
        let nominal = &doc["nominal_decaying"];
        assert_eq!(nominal["certified"], false, "{world}");
        let c = &nominal["coefficients"];
        assert_eq!(c["transient"], doc["nominal_rho"], "{world}");
        assert_eq!(c["cap"], doc["nominal_rho"], "{world}");
        assert_eq!(c["floor"], 0.0, "{world}");
        let (kp, ki) = kappa(&certificates[0]["directions"]);
        check_conservative(&format!("{world} nominal"), nominal, (kp, &ki));
        assert_eq!(
            nominal["position"][0], doc["nominal_rho_position"],
            "{world}"
        );
    }
}

#[test]
fn results_carry_each_modes_decaying_tubes_over_its_runs() {
    let dir = tempfile::tempdir().unwrap();
    let r = run_ok(
        &["worlds/dubins_forest.toml", "--runs", "1"],
        &dir.path().join("forest"),
    );
    let certificates = r["certificates"].as_array().unwrap();
    let (kp, ki) = kappa(&certificates[0]["directions"]);
    for m in r["modes"].as_array().unwrap() {
        let label = m["label"].as_str().unwrap();
        let d = &m["decaying"];
        assert_eq!(d["certified"], m["certified"], "{label}");
        // Timed as the mode's runs are: its plan's duration plus `extra_time` (0 here).
        let plan = r["plans"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["mode"] == m["plan_of"])
            .unwrap();
        assert_eq!(d["horizon"], plan["duration"], "{label}");
        check_conservative(label, d, (kp, &ki));
        let cap = &d["coefficients"]["cap"];
        assert_eq!(cap, &m["rho"], "{label}");
        if m["certified"] == true {
            let entry = certificates
                .iter()
                .find(|c| c["data_size"] == m["data_size"])
                .unwrap();
            assert_eq!(
                d["coefficients"], entry["decaying"]["coefficients"],
                "{label}"
            );
        } else {
            assert_eq!(&d["coefficients"]["transient"], cap, "{label}");
            assert_eq!(d["coefficients"]["floor"], 0.0, "{label}");
        }
    }
}

/// Synthetic bounds: a cap that binds until `t*` inside the horizon (and `t*` at a grid time),
/// none that binds, the nominal shape, a floor above the cap, no transient, and a decay too
/// fast for the tolerance within the most intervals.
#[test]
fn the_sampling_is_conservative_on_synthetic_bounds() {
    let coefficients = |transient: f64, floor: f64, rate: f64, cap: f64| DecayingCoefficients {
        transient,
        floor,
        rate,
        cap,
        initial_error_term: transient,
        filter_transient_term: 0.0,
        filter_floor_term: floor,
        rho_a: 0.0,
    };
    let cases = [
        ("cap binds", coefficients(1.0, 0.1, 0.8, 0.6), 20.0),
        // A uniform grid of 0.1 s (as on the forest) with t* = 1 s, at a grid time.
        (
            "t* on the grid",
            coefficients(1.0, 0.1, 0.5, 0.1 + (-0.5f64).exp()),
            10.0,
        ),
        ("uncapped", coefficients(0.4, 0.05, 0.5, 0.5), 10.0),
        ("nominal", DecayingCoefficients::nominal(0.39, 0.5), 8.0),
        ("floor above cap", coefficients(0.3, 0.6, 0.5, 0.5), 10.0),
        ("no transient", coefficients(0.0, 0.2, 0.5, 0.5), 10.0),
        ("fast decay", coefficients(1.0, 0.01, 50.0, 2.0), 60.0),
    ];
    for (what, c, horizon) in cases {
        let tube = DecayingTube::new(c, None, 3, horizon, true);
        let t = &tube.t;
        assert!(
            t.len() > MIN_INTERVALS && t.len() <= MAX_INTERVALS + 2,
            "{what}"
        );
        assert!(
            t.windows(2)
                .all(|w| w[1] - w[0] <= horizon / MIN_INTERVALS as f64 * (1.0 + 1e-9)),
            "{what}: steps of at most T/100"
        );
        let d = serde_json::to_value(&tube).unwrap();
        let end = check_conservative(what, &d, (1.0, &[1.0; 3]));
        assert!(end <= c.cap, "{what}");
        // The library's own reading agrees with the doc's.
        for s in fine_grid(t).into_iter().step_by(37) {
            assert_eq!(tube.full_at(s), read(t, &tube.full, s), "{what}");
        }
        if what != "fast decay" {
            assert!(
                tube.chord_excess_bound <= CHORD_TOLERANCE * c.value(0.0),
                "{what}: {}",
                tube.chord_excess_bound
            );
        }
    }
    // The kink needs its sample: `min(δ̂, ρ)` read linearly from a uniform grid alone falls
    // below the curve just after `t*` (which this test would catch).
    let c = coefficients(1.0, 0.1, 0.8, 0.6);
    let t: Vec<f64> = (0..=100).map(|k| 20.0 * k as f64 / 100.0).collect();
    let naive: Vec<f64> = t.iter().map(|&s| c.value(s)).collect();
    let t_star = (1.0f64 / 0.5).ln() / 0.8;
    assert!(read(&t, &naive, t_star) < c.value(t_star) - 1e-3);
    let tube = DecayingTube::new(c, None, 1, 20.0, true);
    let k = tube.capped_until.unwrap();
    assert!(
        k >= t_star && k - t_star < 1e-6,
        "the kink sample {k}, t* = {t_star}"
    );
}
