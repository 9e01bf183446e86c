//! The L1 adaptive augmentation (math.md §5): the state predictor, the adaptation laws
//! (projection, piecewise constant), the low-pass filter `C(s)` and the Lyapunov solve.

mod augmentation;
mod filter;
mod low_pass;
mod lyapunov;
mod predictor;
mod projection;

pub use augmentation::{L1Augmentation, Law};
pub use filter::{Filter, FilterNorms};
pub use low_pass::FirstOrderLowPass;
pub use lyapunov::solve_lyapunov;
pub use predictor::StatePredictor;
pub use projection::project;
