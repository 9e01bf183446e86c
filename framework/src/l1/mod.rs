//! The L1 adaptive augmentation (theory.md §5): the state predictor, the adaptation laws
//! (projection, piecewise constant), the low-pass filter `C(s)`, the Lyapunov solve, and the
//! CL1-GP controller that adds the augmentation to the CCM law.

mod augmentation;
mod cl1_controller;
mod filter;
mod low_pass;
mod lyapunov;
mod predictor;
mod projection;
mod settings;

pub use augmentation::{L1Augmentation, Law};
pub use cl1_controller::Cl1Controller;
pub use filter::{Filter, FilterNorms};
pub use low_pass::FirstOrderLowPass;
pub use lyapunov::solve_lyapunov;
pub use predictor::StatePredictor;
pub use projection::project;
pub use settings::{AdaptationLaw, ControllerSettings};
