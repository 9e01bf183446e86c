//! # cl1-systems — the built-in robot models of cl1
//!
//! Control-affine models `ẋ = f(x) + B(x) u` ([`cl1::ControlAffineSystem`]) and the true
//! matched uncertainties `h(x)` the simulator adds to them ([`cl1::Uncertainty`]), as
//! specified in theory.md §7:
//!
//! * [`DubinsCar`] (§7.1): `x = (p_x, p_y, θ, v)`, `u = (ω, a)`, with the drag
//!   [`QuadraticDrag`], `h = (0, −c v²)`;
//! * [`KinematicBicycle`] (§7.5): the car-like robot, `u = (κ, a)` with `θ̇ = vκ`, so `B(x)`
//!   depends on the speed it actuates; the same drag applies;
//! * [`PlanarQuadrotor`] (§7.2): `x = (p_x, p_z, φ, v_x, v_z, φ̇)` with body-frame velocities,
//!   `u = (u₁, u₂)` rotor thrusts, with the drag and thrust offset [`PvtolDragOffset`],
//!   `h₁ = h₂ = ½ (−c (v_x² + v_z²) + c_T)`.
//!
//! The car and the quadrotor have constant `B`; every model gives closed-form `∂f/∂x`, `B†` and `B⊥`. Each component
//! is built from a parameter struct with serde defaults (`#[serde(deny_unknown_fields)]`)
//! whose `validate` the constructor runs; the components deserialise from their parameters
//! through the same validation.
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

mod buffer;
mod car_kinematics;
pub mod cart_pole;
pub mod cart_pole_friction;
mod checks;
pub mod dubins_car;
pub mod kinematic_bicycle;
pub mod planar_quadrotor;
pub mod pvtol_drag_offset;
pub mod quadratic_drag;
mod registry;
pub mod speed_polynomial;

pub use cart_pole::{CartPole, CartPoleParams};
pub use cart_pole_friction::{CartPoleFriction, CartPoleFrictionParams};
pub use dubins_car::{DubinsCar, DubinsCarParams};
pub use kinematic_bicycle::{KinematicBicycle, KinematicBicycleParams};
pub use planar_quadrotor::{PlanarQuadrotor, PlanarQuadrotorParams};
pub use pvtol_drag_offset::{PvtolDragOffset, PvtolDragOffsetParams};
pub use quadratic_drag::{QuadraticDrag, QuadraticDragParams};
pub use registry::link;
pub use speed_polynomial::{SpeedPolynomial, SpeedPolynomialParams};
