//! The L1 adaptive augmentation (math.md §5): the low-pass filter `C(s)` is here now; the
//! state predictor and the adaptation laws join it with the certification stage.

mod filter;
mod low_pass;

pub use filter::{Filter, FilterNorms};
pub use low_pass::FirstOrderLowPass;
