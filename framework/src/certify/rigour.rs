//! What a certificate's rigour is: which constants are proven bounds and which are sampled,
//! as JSON entries, labels and the lines files and terminals show — and what the certificate
//! covers at all (README, "Certification", **Guarantee**; theory.md §0, §6.6).
//!
//! "Rigorous" is narrow: every constant of the continuous-time argument (theory.md §6.3) is a
//! proven bound. That argument is about an idealised controller: the loop that runs holds its
//! inputs over the control period, discretises its predictor, applies the filter's output one
//! step late and follows a reference interpolated between plan knots, and the proof uses a
//! quadrature of the geodesic energy, assumes geodesic points in the proven box and leaves its
//! rounding margins unjustified. None of these terms ([`UNCOUNTED`]) is counted yet. The
//! probability `1 − δ` is over the GP prior of `h` with the hyperparameters treated as known
//! (the paper's Assumption 4), a modelling assumption ([`PROBABILITY`]).

use serde_json::{Value, json};

use super::certificate::TubeCertificate;
use super::constants::TubeConstants;
use super::directions::DirectionMethod;
use super::provenance::Method;

/// Every constant as `{"value", "method", "rigorous"}` (`reference_rate` is `null` when the
/// general form of `Δ_ẋ` is used).
pub fn constants_with_provenance(c: &TubeConstants) -> Value {
    let Value::Object(map) = serde_json::to_value(c).unwrap_or(Value::Null) else {
        return Value::Null;
    };
    let mut out = serde_json::Map::new();
    for (name, value) in map {
        if name == "provenance" || value.is_null() {
            continue;
        }
        let m = c.provenance.get(&name);
        out.insert(
            name,
            json!({ "value": value, "method": m.as_str(), "rigorous": m.rigorous() }),
        );
    }
    Value::Object(out)
}

/// [`sampled_constants`] as `"name (method)"` labels, as files and terminals show them.
pub fn sampled_labels(c: &TubeCertificate) -> Vec<String> {
    sampled_constants(c)
        .iter()
        .map(|(n, m)| format!("{n} ({})", m.as_str()))
        .collect()
}

/// What every certificate covers (`certificate.json`'s `"covers"`): the continuous-time
/// closed loop of theory.md §6.3, not yet the sampled-data loop as it runs.
pub const COVERS: &str = "continuous_time";

/// The terms between the continuous-time argument and the controller that runs which no
/// certificate counts yet (`certificate.json`'s `"uncounted"`; theory.md §6.6 (h)), each
/// with the words the command line prints for it. The first four are the sampled-data loop's;
/// the last three are steps of the proof not yet proven.
pub const UNCOUNTED: [(&str, &str); 7] = [
    ("predictor_hold", "predictor hold"),
    ("feedback_hold", "feedback hold"),
    ("filter_delay", "filter delay"),
    ("reference_between_knots", "reference between knots"),
    (
        "energy_quadrature",
        "energy upper bound (a quadrature is used)",
    ),
    ("geodesic_box", "geodesic points in the proven box"),
    ("rounding", "rounding margins"),
];

/// What the probability `1 − δ` is over (`certificate.json`'s `"probability"`).
pub const PROBABILITY: &str = "under the GP model of h with known hyperparameters (Assumption 4): \
     h is treated as a draw from the GP prior, not as a fixed function; not a frequency over \
     runs with the shipped deterministic truth";

/// The meaning of a certificate's `"rigorous": true` (and of `certificate_rigorous` in
/// `results.json`): no more than this.
pub const RIGOROUS_MEANS: &str = "every constant of the continuous-time argument proven";

/// The machine-readable scope of a certificate entry: `"covers"`, `"uncounted"`,
/// `"probability"` and `"rigorous_means"`, added beside `"rigorous"`.
pub fn scope_fields() -> [(&'static str, Value); 4] {
    [
        ("covers", json!(COVERS)),
        (
            "uncounted",
            json!(UNCOUNTED.iter().map(|(n, _)| *n).collect::<Vec<_>>()),
        ),
        ("probability", json!(PROBABILITY)),
        ("rigorous_means", json!(RIGOROUS_MEANS)),
    ]
}

/// The lines on the rigour of certificates, as `cl1 certify` and `cl1 run` print them: the
/// first says whether every constant of the continuous-time argument is proven (or what is
/// sampled, each label once, sorted) and what the probability is over; the second names
/// what no certificate covers yet ([`UNCOUNTED`]).
pub fn rigour_lines<'a>(
    certificates: impl IntoIterator<Item = &'a TubeCertificate>,
) -> [String; 2] {
    let mut sampled: Vec<String> = certificates.into_iter().flat_map(sampled_labels).collect();
    sampled.sort();
    sampled.dedup();
    let probability = "probability 1 − δ under the GP model of h with known hyperparameters \
                       (Assumption 4)";
    let first = if sampled.is_empty() {
        format!("certificate: {RIGOROUS_MEANS}; {probability}")
    } else {
        format!(
            "certificate: not rigorous; sampled: {}; {probability}",
            sampled.join(", ")
        )
    };
    let words = |r: std::ops::Range<usize>| -> String {
        UNCOUNTED[r]
            .iter()
            .map(|(_, w)| *w)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let second = format!(
        "not yet covering the sampled-data loop ({}); not yet proven: {}",
        words(0..4),
        words(4..UNCOUNTED.len())
    );
    [first, second]
}

/// [`rigour_lines`] as one text, the second line indented by two spaces.
pub fn rigour_line<'a>(certificates: impl IntoIterator<Item = &'a TubeCertificate>) -> String {
    let [first, second] = rigour_lines(certificates);
    format!("{first}\n  {second}")
}

/// The constants of a certificate that are not proven bounds, with their methods.
pub fn sampled_constants(c: &TubeCertificate) -> Vec<(String, Method)> {
    let mut out = c.solution.constants.provenance.not_rigorous();
    if let Some(d) = &c.directions
        && d.method == DirectionMethod::SampledGrid
    {
        out.push(("directions".into(), Method::Sampled));
    }
    out
}
