//! Synthesis presets are a capability of the system, not a match on its name: the built-ins
//! declare theirs (the values their shipped metrics were synthesised with), a system that
//! declares none gets the generic preset and is told so.

use cl1::ccm::{Basis, PresetSource, SynthesisPreset};
use cl1::{Bounds, ControlAffineSystem};
use nalgebra::{DMatrix, DVector};

/// A pendulum-like system without a preset: `θ̇ = ω, ω̇ = u`, `|θ| ≤ 1`, `|ω| ≤ 2`.
#[derive(Debug)]
struct NoPreset;

impl ControlAffineSystem for NoPreset {
    fn name(&self) -> &str {
        "dubins_car" // the same name as a built-in: names decide nothing
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out[0] = x[1];
        out[1] = 0.0;
    }
    fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        out[(1, 0)] = 1.0;
    }
    fn state_bounds(&self) -> Bounds {
        Bounds::from_slices(&[-1.0, -2.0], &[1.0, 2.0]).unwrap()
    }
    fn input_bounds(&self) -> Bounds {
        Bounds::from_slices(&[-1.0], &[1.0]).unwrap()
    }
    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }
}

#[test]
fn the_built_ins_declare_their_presets() {
    let car = cl1_systems::DubinsCar::new(Default::default()).unwrap();
    let p = SynthesisPreset::for_system(&car).unwrap();
    assert_eq!(p.source, PresetSource::System);
    assert_eq!(
        p.basis,
        Basis::CarTrig {
            heading: 2,
            speed: 3
        }
    );
    assert_eq!((p.settings.lambda, p.settings.epsilon), (1.0, 0.05));
    assert_eq!(p.settings.points, vec![1, 1, 13, 13]);
    assert!(p.describe(&car).contains("declares"));

    let quad = cl1_systems::PlanarQuadrotor::new(Default::default()).unwrap();
    let q = SynthesisPreset::for_system(&quad).unwrap();
    assert_eq!(q.source, PresetSource::System);
    assert_eq!((q.settings.lambda, q.settings.epsilon), (0.8, 5.0));
    assert_eq!(q.settings.points, vec![1, 1, 9, 9, 2, 2]);
    assert_eq!(q.settings.regularization, 0.01);
}

#[test]
fn a_system_without_a_preset_gets_the_generic_one_and_is_told() {
    let p = SynthesisPreset::for_system(&NoPreset).unwrap();
    assert_eq!(p.source, PresetSource::Generic);
    // The unactuated bounded state θ is the basis coordinate.
    assert_eq!(
        p.basis,
        Basis::Polynomial {
            coordinates: vec![0],
            degree: 2
        }
    );
    assert_eq!(p.domain, NoPreset.state_bounds());
    assert_eq!((p.settings.lambda, p.settings.epsilon), (0.5, 0.1));
    assert_eq!(p.settings.points, vec![9, 3]);
    let said = p.describe(&NoPreset);
    assert!(
        said.contains("generic") && said.contains("synthesis_preset"),
        "{said}"
    );
}
