//! Every rejected input gives its error value, never a panic, and the solver stays usable.

use cgmres::__private::StageMethods;
use cgmres::{
    Error, HeldInput, Horizon, InitSettings, Integrator, MultipleShooting, Ocp, Prediction,
    Settings, SettingsError, SingleShooting, Solver,
};
use cgmres_testkit::dual::Auto;
use cgmres_testkit::fixtures::Rich;
use cgmres_testkit::lq::Lq;

fn lq() -> Lq<2, 1> {
    Lq::double_integrator()
}

fn settings() -> Settings {
    Settings {
        stages: 10,
        ..Settings::default()
    }
}

fn ready<O: Ocp>(ocp: O, s: Settings, x: &[f64]) -> SingleShooting<O> {
    let mut solver = SingleShooting::new(ocp, s).unwrap();
    let guess = vec![0.0; O::NU];
    solver
        .init_dense_newton(0.0, x, &guess, &InitSettings::default())
        .unwrap();
    solver
}

fn settings_error(s: Settings) -> SettingsError {
    match SingleShooting::new(lq(), s) {
        Err(Error::Settings(e)) => e,
        other => panic!("expected a settings error, got {other:?}"),
    }
}

#[test]
fn each_bad_setting_is_named() {
    let base = settings();
    assert_eq!(
        settings_error(Settings { stages: 0, ..base }),
        SettingsError::Stages(0)
    );
    assert_eq!(
        settings_error(Settings { kmax: 0, ..base }),
        SettingsError::Kmax(0)
    );
    let positive = |name: &str, s: Settings| match settings_error(s) {
        SettingsError::NotPositive { name: n, .. } => assert_eq!(n, name),
        e => panic!("{name}: {e:?}"),
    };
    positive(
        "zeta",
        Settings {
            zeta: Some(0.0),
            ..base
        },
    );
    positive(
        "zeta",
        Settings {
            zeta: Some(-1.0),
            ..base
        },
    );
    positive(
        "zeta",
        Settings {
            zeta: Some(f64::NAN),
            ..base
        },
    );
    positive(
        "fd_step",
        Settings {
            fd_step: 0.0,
            ..base
        },
    );
    positive(
        "fd_step",
        Settings {
            fd_step: f64::INFINITY,
            ..base
        },
    );
    positive(
        "sampling_time",
        Settings {
            sampling_time: -1e-3,
            ..base
        },
    );
    positive(
        "horizon.final_length",
        Settings {
            horizon: Horizon::fixed(0.0),
            ..base
        },
    );
    positive(
        "horizon.final_length",
        Settings {
            horizon: Horizon::fixed(f64::NAN),
            ..base
        },
    );
    assert!(matches!(
        settings_error(Settings {
            horizon: Horizon::growing(1.0, -1.0),
            ..base
        }),
        SettingsError::Negative {
            name: "horizon.rate",
            ..
        }
    ));
    assert!(matches!(
        settings_error(Settings {
            gmres_tolerance: -1.0,
            ..base
        }),
        SettingsError::Negative {
            name: "gmres_tolerance",
            ..
        }
    ));
    assert_eq!(
        settings_error(Settings {
            integrator: Integrator::Rk4 { substeps: 0 },
            ..base
        }),
        SettingsError::Substeps {
            name: "integrator",
            value: 0
        }
    );
    assert_eq!(
        settings_error(Settings {
            prediction: Prediction {
                integrator: Integrator::Rk4 { substeps: 0 },
                input: HeldInput::Updated,
            },
            ..base
        }),
        SettingsError::Substeps {
            name: "prediction.integrator",
            value: 0
        }
    );
}

#[test]
fn bad_init_settings_and_guesses_are_rejected() {
    let mut solver = SingleShooting::new(lq(), settings()).unwrap();
    let bad = InitSettings {
        tolerance: 0.0,
        ..InitSettings::default()
    };
    assert!(matches!(
        solver.init_dense_newton(0.0, &[1.0, 0.0], &[0.0], &bad),
        Err(Error::Settings(SettingsError::NotPositive {
            name: "tolerance",
            ..
        }))
    ));
    let bad = InitSettings {
        kmax: 0,
        ..InitSettings::default()
    };
    assert!(solver
        .init_newton_gmres(0.0, &[1.0, 0.0], &[0.0], &bad)
        .is_err());
    let ok = InitSettings::default();
    assert!(matches!(
        solver.init_dense_newton(0.0, &[1.0, 0.0], &[0.0, 0.0], &ok),
        Err(Error::Dimension {
            what: "u_guess",
            expected: 1,
            got: 2
        })
    ));
    assert!(matches!(
        solver.init_zero_horizon(0.0, &[1.0, 0.0], &[f64::NAN], &ok),
        Err(Error::NonFiniteInput { index: 0, .. })
    ));
    assert!(matches!(
        solver.init_zero_horizon(f64::NAN, &[1.0, 0.0], &[0.0], &ok),
        Err(Error::NonFiniteTime(_))
    ));
    assert!(matches!(
        solver.set_solution(&[0.0; 3]),
        Err(Error::Dimension {
            what: "solution",
            ..
        })
    ));
    assert!(matches!(
        solver.init_with_solution(f64::INFINITY, &[0.0; 10]),
        Err(Error::NonFiniteTime(_))
    ));
}

#[test]
fn update_before_initialisation_is_an_error() {
    let mut solver = SingleShooting::new(lq(), settings()).unwrap();
    assert!(matches!(
        solver.update(0.0, &[1.0, 0.0]),
        Err(Error::NotInitialized)
    ));
}

/// Runs a failing update and checks that the solution is untouched and the next good update works.
fn fails_then_recovers<O: Ocp>(
    solver: &mut SingleShooting<O>,
    bad: impl FnOnce(&mut SingleShooting<O>) -> Result<cgmres::UpdateInfo, Error>,
    check: impl FnOnce(&Error) -> bool,
    good_t: f64,
    good_x: &[f64],
) {
    let before = solver.solution().to_vec();
    let direction = solver.direction().to_vec();
    let err = bad(solver).unwrap_err();
    assert!(check(&err), "unexpected error {err:?}");
    assert_eq!(solver.solution(), &before[..]);
    assert_eq!(solver.direction(), &direction[..]);
    solver.update(good_t, good_x).unwrap();
}

#[test]
fn non_finite_time_state_and_dimensions() {
    let x = [1.0, 0.0];
    let mut solver = ready(lq(), settings(), &x);
    solver.update(0.0, &x).unwrap();
    fails_then_recovers(
        &mut solver,
        |s| s.update(f64::NAN, &x),
        |e| matches!(e, Error::NonFiniteTime(_)),
        1e-3,
        &x,
    );
    fails_then_recovers(
        &mut solver,
        |s| s.update(2e-3, &[1.0, f64::NAN]),
        |e| matches!(e, Error::NonFiniteState { index: 1, .. }),
        2e-3,
        &x,
    );
    fails_then_recovers(
        &mut solver,
        |s| s.update(3e-3, &[f64::INFINITY, 0.0]),
        |e| matches!(e, Error::NonFiniteState { index: 0, .. }),
        3e-3,
        &x,
    );
    fails_then_recovers(
        &mut solver,
        |s| s.update(4e-3, &[1.0]),
        |e| {
            matches!(
                e,
                Error::Dimension {
                    what: "x",
                    expected: 2,
                    got: 1
                }
            )
        },
        4e-3,
        &x,
    );
}

#[test]
fn non_finite_parameter_is_named() {
    let x = [1.0, 0.0];
    let mut bad = lq();
    bad.r[0][0] = f64::NAN;
    assert!(matches!(
        SingleShooting::new(bad, settings()),
        Err(Error::NonFiniteParameter("r"))
    ));
    let mut solver = ready(lq(), settings(), &x);
    solver.ocp_mut().q[1][1] = f64::INFINITY;
    let before = solver.solution().to_vec();
    assert!(matches!(
        solver.update(0.0, &x),
        Err(Error::NonFiniteParameter("q"))
    ));
    assert_eq!(solver.solution(), &before[..]);
    solver.ocp_mut().q[1][1] = 1.0;
    solver.update(0.0, &x).unwrap();
}

/// A signal that turns non-finite is found inside the step (not by the input checks): the
/// solution is kept, and the direction that step was taking is dropped (U̇ = 0) rather than
/// handed to the next update.
#[test]
fn non_finite_signal_is_named_with_its_time() {
    let x = [0.3, -0.2, 0.1];
    let mut solver = ready(Auto(Rich::default()), settings(), &x);
    solver.update(0.0, &x).unwrap();
    assert!(solver.direction().iter().any(|d| *d != 0.0));
    solver.ocp_mut().0.nan_signal_after = 0.5;
    let before = solver.solution().to_vec();
    let err = solver.update(1e-3, &x).unwrap_err();
    assert!(
        matches!(err, Error::NonFiniteSignal { index: 0, time } if time > 0.5),
        "{err:?}"
    );
    assert_eq!(solver.solution(), &before[..]);
    assert!(solver.direction().iter().all(|d| *d == 0.0));
    solver.ocp_mut().0.nan_signal_after = f64::INFINITY;
    solver.update(2e-3, &x).unwrap();
}

/// The optimality error at a state outside a barrier's domain names the stage; an update there
/// does not fail but relaxes the barrier for that update and says so.
#[test]
fn leaving_a_barrier_domain_names_the_stage() {
    let x = [0.3, -0.2, 0.1];
    let mut solver = ready(Auto(Rich::default()), settings(), &x);
    // z₁ = x₀ + x₁ + 3 ≥ 0 fails at the first stage.
    fails_then_recovers(
        &mut solver,
        |s| {
            s.optimality_error(0.0, &[-4.0, 0.0, 0.0])
                .map(|_| cgmres::UpdateInfo::default())
        },
        |e| {
            matches!(
                e,
                Error::BarrierDomain {
                    stage: 0,
                    constraint: 1,
                    ..
                }
            )
        },
        0.0,
        &x,
    );
    let info = solver.update(1e-3, &[-4.0, 0.0, 0.0]).unwrap();
    assert!(info.relaxed, "{info:?}");
    assert!(solver.input().iter().all(|u| u.is_finite()));
    let info = solver.update(2e-3, &x).unwrap();
    assert!(!info.relaxed, "exact again inside: {info:?}");
}

#[test]
fn invalid_inequalities_and_method_changes() {
    let x = [0.3, -0.2, 0.1];
    let bad = Rich {
        dummy_weight: -1.0,
        ..Rich::default()
    };
    assert!(matches!(
        SingleShooting::new(Auto(bad), settings()),
        Err(Error::InvalidInequality { index: 0, .. })
    ));
    let mut solver = ready(Auto(Rich::default()), settings(), &x);
    solver.ocp_mut().0.barrier_weight = f64::NAN;
    assert!(matches!(
        solver.update(0.0, &x),
        Err(Error::InvalidInequality { index: 1, .. })
    ));
    solver.ocp_mut().0.barrier_weight = 1e-2;
    solver.ocp_mut().0.box_by_barrier = true;
    assert!(matches!(
        solver.update(0.0, &x),
        Err(Error::MethodChanged(0))
    ));
    solver.ocp_mut().0.box_by_barrier = false;
    solver.update(0.0, &x).unwrap();
}

/// `L = u`, `ẋ = −x`: F ≡ 1 whatever U, so F_U = 0 and GMRES has nothing to work with.
struct Degenerate;

impl Ocp for Degenerate {
    const NX: usize = 1;
    const NU: usize = 1;
    fn f(&self, _t: f64, x: &[f64], _u: &[f64], _w: &[f64], dx: &mut [f64]) {
        dx[0] = -x[0];
    }
    fn l_grad(&self, _t: f64, _x: &[f64], _u: &[f64], _w: &[f64], _lx: &mut [f64], lu: &mut [f64]) {
        lu[0] += 1.0;
    }
    fn phi_x(&self, _t: f64, _x: &[f64], _w: &[f64], _out: &mut [f64]) {}
    fn f_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        _out_u: &mut [f64],
    ) {
        out_x[0] -= v[0];
    }
}

#[test]
fn gmres_breakdown_and_singular_jacobian() {
    let mut solver = SingleShooting::new(Degenerate, settings()).unwrap();
    assert!(matches!(
        solver.init_dense_newton(0.0, &[1.0], &[0.0], &InitSettings::default()),
        Err(Error::SingularJacobian)
    ));
    solver.init_with_solution(0.0, &[0.0; 10]).unwrap();
    let err = solver.update(0.0, &[1.0]).unwrap_err();
    assert!(matches!(err, Error::GmresBreakdown { .. }), "{err:?}");
    assert_eq!(solver.solution(), &[0.0; 10]);
}

#[test]
fn a_prediction_that_blows_up_is_a_non_finite_residual() {
    let x = [1.0, 0.0];
    let mut solver = ready(
        lq(),
        Settings {
            horizon: Horizon::fixed(1.0),
            ..settings()
        },
        &x,
    );
    // An absurd plant parameter makes the prediction overflow to infinity.
    solver.ocp_mut().a[0][0] = 1e300;
    let before = solver.solution().to_vec();
    let err = solver.update(0.0, &x).unwrap_err();
    assert!(matches!(err, Error::NonFiniteResidual { .. }), "{err:?}");
    assert_eq!(solver.solution(), &before[..]);
    solver.ocp_mut().a[0][0] = 0.0;
    solver.update(0.0, &x).unwrap();
}

#[test]
fn multiple_shooting_rejects_bad_input_and_recovers() {
    use cgmres::MultipleShooting;
    let x = [1.0, 0.0];
    // The plain step: after the bad inputs, the update goes on from where it was.
    let plain = Settings {
        recovery: cgmres::Recovery::OFF,
        ..settings()
    };
    let mut solver = MultipleShooting::new(lq(), plain).unwrap();
    assert!(matches!(solver.update(0.0, &x), Err(Error::NotInitialized)));
    assert!(matches!(
        solver.optimality_error(0.0, &x),
        Err(Error::NotInitialized)
    ));
    assert!(solver.states().is_empty());
    solver
        .init_dense_newton(0.0, &x, &[0.0], &InitSettings::default())
        .unwrap();
    solver.update(0.0, &x).unwrap();
    assert_eq!(solver.states().len(), 10 * 2);
    let keep = |s: &MultipleShooting<Lq<2, 1>>| {
        (
            s.solution().to_vec(),
            s.states().to_vec(),
            s.costates().to_vec(),
        )
    };
    let before = keep(&solver);
    let bad_state = [f64::NAN, 0.0];
    assert!(matches!(
        solver.update(1e-3, &bad_state),
        Err(Error::NonFiniteState { index: 0, .. })
    ));
    assert!(matches!(
        solver.update(f64::INFINITY, &x),
        Err(Error::NonFiniteTime(_))
    ));
    assert!(matches!(
        solver.update(1e-3, &[1.0]),
        Err(Error::Dimension { what: "x", .. })
    ));
    assert_eq!(keep(&solver), before);
    // Trajectories of the wrong length or with NaN are refused and change nothing.
    let n = solver.states().len();
    assert!(matches!(
        solver.set_trajectories(&vec![0.0; n - 1], &vec![0.0; n]),
        Err(Error::Dimension { what: "states", .. })
    ));
    let mut nan = vec![0.0; n];
    nan[3] = f64::NAN;
    assert!(matches!(
        solver.set_trajectories(&vec![0.0; n], &nan),
        Err(Error::NonFiniteTrajectory { index, .. }) if index == n + 3
    ));
    assert_eq!(keep(&solver), before);
    let info = solver.update(1e-3, &x).unwrap();
    assert!(info.error_before < 1e-2, "{info:?}");
    // A prediction that blows up is an error, and the solver goes on from where it was.
    let before = keep(&solver);
    assert!(solver.update(2e-3, &[1e300, 1e300]).is_err());
    assert_eq!(keep(&solver), before);
    solver.update(2e-3, &x).unwrap();
}

/// A declaration of the stage inequalities' methods.
const fn declare(
    costs: &'static [usize],
    dummies: &'static [usize],
    semismooth: &'static [usize],
) -> Option<StageMethods> {
    Some(StageMethods {
        costs,
        dummies,
        semismooth,
    })
}

/// ẋ = u with L = ½(x² + u²), a dummy box |u| ≤ 1 and a semi-smooth bound x ≥ −1; `DECLARE`
/// selects the stage-loop hook `STAGE_METHODS`: 0 none, 1 the true methods (the dummy 0, the
/// semi-smooth 1), 2 and up wrong ones.
struct Bounded<const DECLARE: u8>;

impl<const DECLARE: u8> Ocp for Bounded<DECLARE> {
    const NX: usize = 1;
    const NU: usize = 1;
    const NI: usize = 2;
    const STAGE_METHODS: Option<StageMethods> = match DECLARE {
        0 => None,
        1 => declare(&[], &[0], &[1]),
        2 => declare(&[], &[], &[1]),
        3 => declare(&[], &[0], &[]),
        4 => declare(&[], &[1], &[0]),
        _ => declare(&[2], &[0], &[1]),
    };
    fn f(&self, _t: f64, _x: &[f64], u: &[f64], _w: &[f64], dx: &mut [f64]) {
        dx[0] = u[0];
    }
    fn l_grad(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], lx: &mut [f64], lu: &mut [f64]) {
        lx[0] += x[0];
        lu[0] += u[0];
    }
    fn phi_x(&self, _t: f64, x: &[f64], _w: &[f64], out: &mut [f64]) {
        out[0] += x[0];
    }
    fn f_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        v: &[f64],
        _out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        out_u[0] += v[0];
    }
    fn inequality(&self, i: usize) -> Option<cgmres::Inequality> {
        use cgmres::{Inequality, Method};
        match i {
            0 => Some(Inequality::new(-1.0, 1.0, Method::Dummy { weight: 0.1 })),
            1 => Some(Inequality::at_least(
                -1.0,
                Method::SemiSmooth { weight: 0.01 },
            )),
            _ => None,
        }
    }
    fn inequalities(&self, _t: f64, x: &[f64], u: &[f64], _w: &[f64], z: &mut [f64]) {
        z[0] = u[0];
        z[1] = x[0];
    }
    fn inequalities_vjp(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        v: &[f64],
        out_x: &mut [f64],
        out_u: &mut [f64],
    ) {
        out_u[0] += v[0];
        out_x[0] += v[1];
    }
}

/// A model's declared methods of its stage inequalities (the stage loop's constant layout and
/// indices) must match its methods; declared or not, the residual is the same to the bit.
#[test]
fn declared_stage_methods_are_checked_and_change_nothing() {
    // The error names the first inequality whose declared method differs, else (a declaration
    // of more inequalities than the model has) the last.
    for (solver, expected) in [
        (SingleShooting::new(Bounded::<2>, settings()).map(|_| ()), 0),
        (SingleShooting::new(Bounded::<3>, settings()).map(|_| ()), 1),
        (
            MultipleShooting::new(Bounded::<4>, settings()).map(|_| ()),
            0,
        ),
        (
            MultipleShooting::new(Bounded::<5>, settings()).map(|_| ()),
            1,
        ),
    ] {
        assert!(
            matches!(solver, Err(Error::InvalidInequality { index, .. }) if index == expected),
            "{solver:?}, expected inequality {expected}"
        );
    }
    let mut plain = SingleShooting::new(Bounded::<0>, settings()).unwrap();
    let mut declared = SingleShooting::new(Bounded::<1>, settings()).unwrap();
    let layout = plain.layout();
    assert_eq!((layout.nd, layout.nf), (1, 1));
    // An arbitrary point: inputs, dummies and multipliers all away from their roots.
    let u: Vec<f64> = (0..layout.dim())
        .map(|k| 0.3 + 0.1 * ((k * 7) % 5) as f64)
        .collect();
    let (mut a, mut b) = (vec![0.0; u.len()], vec![0.0; u.len()]);
    plain.evaluate_residual(0.0, &[0.4], &u, &mut a).unwrap();
    declared.evaluate_residual(0.0, &[0.4], &u, &mut b).unwrap();
    assert!(a.iter().all(|v| v.is_finite() && *v != 0.0), "{a:?}");
    assert_eq!(a, b);
}
