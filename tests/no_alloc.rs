//! `update` allocates nothing after construction on the examples' derived models (the solver's
//! own allocation test is `cgmres/tests/no_alloc.rs`).

use cgmres::{Horizon, Settings};
use cgmres_testkit::alloc::{update_allocations as count, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_examples_models_update_without_allocating() {
    // Derived code, signals, RK4 and barriers (with their fraction-to-the-boundary check).
    let ctl = cgmres_examples::haptic::scenario::Controller::default();
    let x = [0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.5, 1.0];
    assert_eq!(
        count(
            cgmres_examples::haptic::model::HapticBarrier::new(),
            ctl.settings(),
            &x,
            &[0.0, 0.0]
        ),
        0
    );
    // Derived code with time values (the hexacopter's moving reference), Euler's cached pair
    // and six dummy bounds.
    let hexacopter = Settings {
        stages: 20,
        horizon: Horizon::growing(1.0, 1.0),
        ..Settings::default()
    };
    assert_eq!(
        count(
            cgmres_examples::problems::hexacopter::hexacopter(),
            hexacopter,
            &[0.0; 12],
            &[1.44 * 9.80665 / 6.0; 6]
        ),
        0
    );
}

/// A model given as text, compiled and interpreted: its evaluations allocate nothing either
/// (the interpreter's temporaries are allocated when the model is built).
#[test]
fn a_run_time_model_updates_without_allocating() {
    use cgmres::runtime::{Backend, Model};
    use cgmres::Ocp;
    let derived = cgmres_embedded::CartPole::new();
    let mut p = vec![0.0; derived.dims().np];
    derived.parameters(&mut p);
    for backend in [Backend::Jit, Backend::Interpreter] {
        let text = cgmres_examples::problems::text::cartpole();
        let mut model = Model::from_text_with(&text, backend).unwrap();
        model.set_parameters(&p);
        let settings = Settings {
            stages: 20,
            horizon: Horizon::growing(1.0, 1.0),
            ..Settings::default()
        };
        assert_eq!(count(model, settings, &[0.0, 0.3, 0.0, 0.0], &[0.0]), 0);
    }
}
