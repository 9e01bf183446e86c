//! What a certificate's rigour is: which constants are proven bounds and which are sampled,
//! as JSON entries, labels and the lines files and terminals show — and what the certificate
//! covers at all (README, "Certification", **Guarantee**; theory.md §0, §6.6).
//!
//! "Rigorous" is narrow: every constant of the argument for the loop the certificate covers
//! is a proven bound. For the piecewise-constant law that loop is the sampled-data loop as it
//! runs (theory.md §6.8: held inputs, the discrete predictor, the filter applied over the next
//! period, the reference held at the same samples); for the projection law it is still the
//! continuous-time loop of §6.3 ([`SAMPLED_DATA_TERMS`] uncounted). Steps of the proof not
//! yet proven are listed in [`UNCOUNTED`]. The probability `1 − δ` is over the GP prior of `h`
//! with the hyperparameters treated as known (the paper's Assumption 4), a modelling
//! assumption ([`PROBABILITY`]).

use serde_json::{Value, json};

use super::certificate::TubeCertificate;
use super::conditions::LawParameters;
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

/// What a certificate covers (`certificate.json`'s `"covers"`): the sampled-data loop as it
/// runs for the piecewise-constant law (theory.md §6.8), the continuous-time closed loop of
/// §6.3 for the projection law, whose sampled integration is not derived.
pub fn covers(law: &LawParameters) -> &'static str {
    match law {
        LawParameters::PiecewiseConstant { .. } => "sampled_data",
        LawParameters::Projection { .. } => "continuous_time",
    }
}

/// The sampled-data loop's own terms (theory.md §6.8), counted in ρ for the
/// piecewise-constant law and uncounted for the projection law, with the words the command
/// line prints for them.
pub const SAMPLED_DATA_TERMS: [(&str, &str); 3] = [
    ("predictor_hold", "predictor hold"),
    ("feedback_hold", "feedback hold"),
    ("filter_delay", "filter delay"),
];

/// The steps between the argument and the controller that runs which no certificate counts
/// yet (`certificate.json`'s `"uncounted"`; theory.md §6.6 (h)), with their words.
pub const UNCOUNTED: [(&str, &str); 2] = [
    ("reference_between_knots", "reference between knots"),
    ("rounding", "rounding margins"),
];

/// What a certificate with this law does not count: [`UNCOUNTED`], and for the projection law
/// the [`SAMPLED_DATA_TERMS`] first.
pub fn uncounted(law: &LawParameters) -> Vec<(&'static str, &'static str)> {
    let mut out = Vec::new();
    if matches!(law, LawParameters::Projection { .. }) {
        out.extend(SAMPLED_DATA_TERMS);
    }
    out.extend(UNCOUNTED);
    out
}

/// What the probability `1 − δ` is over (`certificate.json`'s `"probability"`).
pub const PROBABILITY: &str = "under the GP model of h with known hyperparameters (Assumption 4): \
     h is treated as a draw from the GP prior, not as a fixed function; not a frequency over \
     runs with the shipped deterministic truth";

/// The meaning of a certificate's `"rigorous": true` (and of `certificate_rigorous` in
/// `results.json`): no more than this.
pub const RIGOROUS_MEANS: &str =
    "every constant of the argument for the loop named in covers proven; uncounted steps excepted";

/// The machine-readable scope of a certificate entry: `"covers"`, `"uncounted"`,
/// `"probability"` and `"rigorous_means"`, added beside `"rigorous"`.
pub fn scope_fields(law: &LawParameters) -> [(&'static str, Value); 4] {
    [
        ("covers", json!(covers(law))),
        (
            "uncounted",
            json!(uncounted(law).iter().map(|(n, _)| *n).collect::<Vec<_>>()),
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
    let certificates: Vec<&TubeCertificate> = certificates.into_iter().collect();
    let mut sampled: Vec<String> = certificates
        .iter()
        .flat_map(|c| sampled_labels(c))
        .collect();
    sampled.sort();
    sampled.dedup();
    let continuous = certificates
        .iter()
        .any(|c| covers(&c.solution.law) == "continuous_time");
    let probability = "probability 1 − δ under the GP model of h with known hyperparameters \
                       (Assumption 4)";
    let loop_words = if continuous {
        "continuous-time loop"
    } else {
        "sampled-data loop as it runs"
    };
    let first = if sampled.is_empty() {
        format!("certificate: every constant proven for the {loop_words}; {probability}")
    } else {
        format!(
            "certificate: not rigorous; sampled: {}; {probability}",
            sampled.join(", ")
        )
    };
    let words = |terms: &[(&str, &str)]| -> String {
        terms.iter().map(|(_, w)| *w).collect::<Vec<_>>().join(", ")
    };
    let second = if continuous {
        format!(
            "covering the continuous-time loop, not the sampled-data loop ({} uncounted); not yet proven: {}",
            words(&SAMPLED_DATA_TERMS),
            words(&UNCOUNTED)
        )
    } else {
        format!(
            "covering the sampled-data loop ({} counted, theory.md §6.8); not yet proven: {}",
            words(&SAMPLED_DATA_TERMS),
            words(&UNCOUNTED)
        )
    };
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
