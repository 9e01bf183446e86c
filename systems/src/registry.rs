//! World-file registration: each model and uncertainty is selectable by `type` through its
//! parameter struct (typetag), and [`link`] keeps the registrations in the final binary.

use std::sync::Arc;

use cl1::spec::{SystemSpec, UncertaintySpec};
use cl1::{ControlAffineSystem, Error, Result, Uncertainty};

use crate::{
    CartPole, CartPoleFriction, CartPoleFrictionParams, CartPoleParams, DubinsCar, DubinsCarParams,
    KinematicBicycle, KinematicBicycleParams, PlanarQuadrotor, PlanarQuadrotorParams,
    PvtolDragOffset, PvtolDragOffsetParams, QuadraticDrag, QuadraticDragParams, SpeedPolynomial,
    SpeedPolynomialParams,
};

#[typetag::serde(name = "dubins_car")]
impl SystemSpec for DubinsCarParams {
    fn build(&self) -> Result<Arc<dyn ControlAffineSystem>> {
        Ok(Arc::new(DubinsCar::new(self.clone())?))
    }
}

#[typetag::serde(name = "kinematic_bicycle")]
impl SystemSpec for KinematicBicycleParams {
    fn build(&self) -> Result<Arc<dyn ControlAffineSystem>> {
        Ok(Arc::new(KinematicBicycle::new(self.clone())?))
    }
}

#[typetag::serde(name = "planar_quadrotor")]
impl SystemSpec for PlanarQuadrotorParams {
    fn build(&self) -> Result<Arc<dyn ControlAffineSystem>> {
        Ok(Arc::new(PlanarQuadrotor::new(self.clone())?))
    }
}

#[typetag::serde(name = "cart_pole")]
impl SystemSpec for CartPoleParams {
    fn build(&self) -> Result<Arc<dyn ControlAffineSystem>> {
        Ok(Arc::new(CartPole::new(self.clone())?))
    }
}

/// An uncertainty built for a system it was not written for is an error at `type`.
fn require(system: &dyn ControlAffineSystem, name: &str, wanted: &str) -> Result<()> {
    require_one_of(system, name, &[wanted])
}

/// As [`require`], for an uncertainty written for several systems of the same layout.
fn require_one_of(system: &dyn ControlAffineSystem, name: &str, wanted: &[&str]) -> Result<()> {
    if wanted.contains(&system.name()) {
        Ok(())
    } else {
        Err(Error::setting(
            "type",
            format!(
                "`{name}` is the uncertainty of `{}`, not of `{}`",
                wanted.join("` or `"),
                system.name()
            ),
        ))
    }
}

/// The systems with the car's layout: `v` at index 3, acceleration on input 1.
const CAR_LAYOUT: [&str; 2] = ["dubins_car", "kinematic_bicycle"];

#[typetag::serde(name = "quadratic_drag")]
impl UncertaintySpec for QuadraticDragParams {
    fn build(&self, system: &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>> {
        require_one_of(system, "quadratic_drag", &CAR_LAYOUT)?;
        Ok(Arc::new(QuadraticDrag::new(self.clone())?))
    }
}

#[typetag::serde(name = "speed_polynomial")]
impl UncertaintySpec for SpeedPolynomialParams {
    fn build(&self, system: &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>> {
        require_one_of(system, "speed_polynomial", &CAR_LAYOUT)?;
        Ok(Arc::new(SpeedPolynomial::new(self.clone())?))
    }
}

#[typetag::serde(name = "pvtol_drag_offset")]
impl UncertaintySpec for PvtolDragOffsetParams {
    fn build(&self, system: &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>> {
        require(system, "pvtol_drag_offset", "planar_quadrotor")?;
        Ok(Arc::new(PvtolDragOffset::for_system(self.clone(), system)?))
    }
}

#[typetag::serde(name = "cart_pole_friction")]
impl UncertaintySpec for CartPoleFrictionParams {
    fn build(&self, system: &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>> {
        require(system, "cart_pole_friction", "cart_pole")?;
        Ok(Arc::new(CartPoleFriction::new(self.clone())?))
    }
}

/// Referenced by the `cl1` binary so the linker keeps this crate's registrations (typetag
/// collects them at start-up from every linked object that holds one). Returns the names
/// registered here.
pub fn link() -> [&'static str; 8] {
    [
        "dubins_car",
        "kinematic_bicycle",
        "planar_quadrotor",
        "cart_pole",
        "cart_pole_friction",
        "quadratic_drag",
        "speed_polynomial",
        "pvtol_drag_offset",
    ]
}
