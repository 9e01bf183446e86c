//! The range checks of world-file numbers, in one place: each [`Range`] is a predicate and
//! the phrase of what was expected, so that every field of one kind is held to the same range
//! and says so in the same words (`expected a positive rate in Hz, got -3`).

use crate::limits::num;

/// What a number must be (every range excludes NaN and infinities).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Range<'a> {
    /// `v > 0`: "a positive {what}".
    Positive(&'a str),
    /// `0 < v ≤ max`: "a positive {what} ≤ {max}".
    PositiveAtMost(&'a str, f64),
    /// `v ≥ 0`: "a non-negative {what}".
    NonNegative(&'a str),
    /// `v ≥ lo`: "a finite {what} ≥ {lo}".
    AtLeast(&'a str, f64),
    /// `lo ≤ v ≤ hi`: "{what} in [{lo}, {hi}]".
    Closed(&'a str, f64, f64),
    /// `0 < v < 1`: "{what} in (0, 1)".
    OpenUnit(&'a str),
    /// `0 < v ≤ d` (`positive`) or `0 ≤ v ≤ d`, `d` the world's diagonal: "a positive
    /// {what} no larger than the world's diagonal {d}".
    UpToDiagonal {
        /// What the number is.
        what: &'a str,
        /// The world's diagonal (m).
        diagonal: f64,
        /// Whether 0 is excluded.
        positive: bool,
    },
}

impl Range<'_> {
    /// Whether `v` is in the range.
    pub(super) fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && match *self {
                Range::Positive(_) => v > 0.0,
                Range::PositiveAtMost(_, max) => v > 0.0 && v <= max,
                Range::NonNegative(_) => v >= 0.0,
                Range::AtLeast(_, lo) => v >= lo,
                Range::Closed(_, lo, hi) => (lo..=hi).contains(&v),
                Range::OpenUnit(_) => v > 0.0 && v < 1.0,
                Range::UpToDiagonal {
                    diagonal, positive, ..
                } => (if positive { v > 0.0 } else { v >= 0.0 }) && v <= diagonal,
            }
    }

    /// What was expected, as a phrase.
    pub(super) fn expected(&self) -> String {
        match *self {
            Range::Positive(what) => format!("a positive {what}"),
            Range::PositiveAtMost(what, max) => format!("a positive {what} ≤ {}", num(max)),
            Range::NonNegative(what) => format!("a non-negative {what}"),
            Range::AtLeast(what, lo) => format!("a finite {what} ≥ {}", num(lo)),
            Range::Closed(what, lo, hi) => format!("{what} in [{}, {}]", num(lo), num(hi)),
            Range::OpenUnit(what) => format!("{what} in (0, 1)"),
            Range::UpToDiagonal {
                what,
                diagonal,
                positive,
            } => format!(
                "a {} {what} no larger than the world's diagonal {}",
                if positive { "positive" } else { "non-negative" },
                num(diagonal)
            ),
        }
    }

    /// `Err("expected …, got v")` when `v` is outside the range.
    pub(super) fn check(&self, v: f64) -> Result<(), String> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(format!("expected {}, got {}", self.expected(), num(v)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_range_refuses_nan_and_infinities() {
        let all = [
            Range::Positive("x"),
            Range::PositiveAtMost("x", 1e12),
            Range::NonNegative("x"),
            Range::AtLeast("x", 1.0),
            Range::Closed("x", 0.0, 1e12),
            Range::OpenUnit("x"),
            Range::UpToDiagonal {
                what: "x",
                diagonal: 10.0,
                positive: false,
            },
        ];
        for r in all {
            for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                assert!(!r.contains(v), "{r:?} contains {v}");
            }
        }
    }

    #[test]
    fn the_bounds_are_open_or_closed_as_written() {
        assert!(!Range::Positive("x").contains(0.0));
        assert!(Range::NonNegative("x").contains(0.0));
        assert!(Range::PositiveAtMost("x", 2.0).contains(2.0));
        assert!(!Range::PositiveAtMost("x", 2.0).contains(2.0 + 1e-12));
        assert!(Range::Closed("x", 1e-6, 1.0).contains(1e-6));
        assert!(!Range::OpenUnit("x").contains(1.0) && !Range::OpenUnit("x").contains(0.0));
        let d = |positive| Range::UpToDiagonal {
            what: "x",
            diagonal: 3.0,
            positive,
        };
        assert!(!d(true).contains(0.0) && d(false).contains(0.0) && d(true).contains(3.0));
    }

    #[test]
    fn the_message_says_what_was_expected_and_what_was_given() {
        assert_eq!(
            Range::Positive("rate in Hz").check(-3.0).unwrap_err(),
            "expected a positive rate in Hz, got -3"
        );
        assert_eq!(
            Range::Closed("a predictor pole", 1e-6, 1e12)
                .check(0.0)
                .unwrap_err(),
            "expected a predictor pole in [1e-6, 1e12], got 0"
        );
        assert_eq!(
            Range::AtLeast("condition number", 1.0)
                .check(0.5)
                .unwrap_err(),
            "expected a finite condition number ≥ 1, got 0.5"
        );
    }
}
