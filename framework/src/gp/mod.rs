//! Gaussian-process learning of the matched uncertainty (theory.md §1.4, §2, §3): one
//! independent GP per component of `h`, with the posterior of the Jacobian, hyperparameter
//! fitting, online updates and the uniform error bounds of Theorem 3.

mod bound_constants;
mod bound_report;
mod data;
mod fit;
mod fit_box;
mod learning_settings;
mod likelihood;
mod mean_bound;
mod memory;
mod multi;
mod output;
mod uniform_bound;
mod update;

pub use bound_constants::{
    BoundSettings, OutputBoundConstants, log_covering_number, output_constants,
    probabilistic_lipschitz,
};
pub use data::Dataset;
pub use fit::{FitReport, FitSettings, FitStart, fit_hyperparameters};
pub use fit_box::{FitBox, StartOrigin};
pub use learning_settings::{HyperparameterFit, LearningSettings, PriorBound};
pub use likelihood::log_marginal_likelihood_with_gradient;
pub use mean_bound::{MeanSuprema, MeanSupremumSettings, mean_suprema, sampled_mean_suprema};
pub use memory::{
    default_memory_limit, format_bytes, gram_bytes, parse_memory_size, physical_memory,
    required_bytes,
};
pub use multi::MultiOutputGp;
pub(crate) use multi::select_rows;
pub use output::{CholeskyStatus, GpOutput, Prediction};
pub use uniform_bound::{
    BoundReport, OutputSupremum, PointBound, SupremumMethod, UniformErrorBound,
};
