//! A state or input held as a nalgebra vector goes into the solver and comes out without a copy:
//! slices in, views of the solver's own buffers out.

use cgmres::{Horizon, InitSettings, Settings, SingleShooting, Solver};
use cgmres_testkit::fixtures::CartPole;
use nalgebra::{DMatrixView, SVector, SVectorView};

#[test]
fn vectors_go_in_and_views_come_out_without_copies() {
    let settings = Settings {
        stages: 20,
        horizon: Horizon::fixed(0.5),
        ..Settings::default()
    };
    let mut solver = SingleShooting::new(CartPole::new(), settings).unwrap();
    let x = SVector::<f64, 4>::new(0.0, 0.1, 0.0, 0.0);
    solver
        .init_zero_horizon(0.0, x.as_slice(), &[0.01], &InitSettings::default())
        .unwrap();
    // In: the vector's own storage, borrowed.
    let info = solver.update(0.0, x.as_slice()).unwrap();
    assert!(info.error_before.is_finite());

    // Out: a fixed-size view of the input, at the solver's buffer.
    let u = SVectorView::<f64, 1>::from_slice(solver.input());
    assert_eq!(u.as_ptr(), solver.input().as_ptr());
    assert_eq!(u[0], solver.input()[0]);

    // The rollout as a 4 × (N + 1) matrix, one column per stage (stage-major is column-major).
    let xs = solver.rollout(0.0, x.as_slice()).unwrap();
    let ptr = xs.as_ptr();
    let m = DMatrixView::from_slice(xs, 4, 21);
    assert_eq!(m.as_ptr(), ptr);
    assert_eq!(m.column(0), x);
    assert_eq!(m[(1, 20)], xs[20 * 4 + 1]);
}
