//! Vehicles written as a new user writes them (the derive, `Settings` with only the sampling
//! time, stages, horizon and kmax set, everything else default), their setpoints changed at run
//! time by plain assignment between updates: each keeps its plant, its attitude never flips,
//! and it settles at the new setpoint, under every way of bounding its thrusts and in both
//! solvers. The same loops with the parameter path turned off
//! (`Settings::follow_parameters`) lose the vehicle: the path is what keeps it.

use cgmres::sim::{simulate, ClosedLoop, OnFailure};
use cgmres::{
    Horizon, InitSettings, MultipleShooting, Ocp, Recovery, Settings, SingleShooting, Solver,
};

/// A planar quadrotor: position (px, pz), attitude th, two thrusts in [0, u_max], its bounds
/// imposed as the macro's last tokens say.
macro_rules! quadrotor {
    ($(#[$doc:meta])* $name:ident, $($bounds:tt)*) => {
        $(#[$doc])*
        #[derive(Ocp, Clone, Debug)]
        #[ocp(states(px, pz, th, vx, vz, w), inputs(u1, u2))]
        #[ocp(
            dynamics(
                px = vx,
                pz = vz,
                th = w,
                vx = -(u1 + u2) * th.sin() / m,
                vz = (u1 + u2) * th.cos() / m - g,
                w = l * (u1 - u2) / inertia,
            ),
            stage_cost = 0.5 * (q_p * ((px - x_ref).powi(2) + (pz - z_ref).powi(2))
                + q_th * th.powi(2) + q_v * (vx.powi(2) + vz.powi(2)) + q_w * w.powi(2))
                + 0.5 * r * ((u1 - 0.5 * m * g).powi(2) + (u2 - 0.5 * m * g).powi(2)),
            terminal_cost = 0.5 * (q_p * ((px - x_ref).powi(2) + (pz - z_ref).powi(2))
                + q_th * th.powi(2) + q_v * (vx.powi(2) + vz.powi(2)) + q_w * w.powi(2)),
            $($bounds)*
        )]
        struct $name {
            m: f64,
            g: f64,
            l: f64,
            inertia: f64,
            q_p: f64,
            q_th: f64,
            q_v: f64,
            q_w: f64,
            r: f64,
            x_ref: f64,
            z_ref: f64,
            u_max: f64,
        }

        impl Default for $name {
            fn default() -> Self {
                $name {
                    m: 1.0,
                    g: 9.81,
                    l: 0.25,
                    inertia: 0.01,
                    q_p: 10.0,
                    q_th: 1.0,
                    q_v: 1.0,
                    q_w: 0.1,
                    r: 0.1,
                    x_ref: 0.0,
                    z_ref: 1.0,
                    u_max: 8.0,
                }
            }
        }

        impl Vehicle for $name {
            fn set_target(&mut self, x: f64, z: f64) {
                (self.x_ref, self.z_ref) = (x, z);
            }
        }
    };
}

quadrotor!(
    /// The thrusts bounded by the relaxed log barrier (defined everywhere).
    PlanarQuad,
    inequality(u1, lower = 0.0, upper = u_max, relaxed = 0.01, delta = 0.1),
    inequality(u2, lower = 0.0, upper = u_max, relaxed = 0.01, delta = 0.1),
);

quadrotor!(
    /// The thrusts bounded by dummy inputs.
    DummyQuad,
    inequality(u1, lower = 0.0, upper = u_max, dummy = 0.1),
    inequality(u2, lower = 0.0, upper = u_max, dummy = 0.1),
);

quadrotor!(
    /// The thrusts bounded by exact log barriers.
    BarrierQuad,
    inequality(u1, lower = 0.0, upper = u_max, barrier = 0.01),
    inequality(u2, lower = 0.0, upper = u_max, barrier = 0.01),
);

quadrotor!(
    /// The thrusts bounded by semi-smooth Fischer–Burmeister multipliers, one per bound.
    SemiSmoothQuad,
    inequality(u1, lower = 0.0, semismooth = 1e-3),
    inequality(u1, upper = u_max, semismooth = 1e-3),
    inequality(u2, lower = 0.0, semismooth = 1e-3),
    inequality(u2, upper = u_max, semismooth = 1e-3),
);

/// A vehicle of these tests: a setpoint to move.
trait Vehicle: Ocp + Clone + Default + 'static {
    fn set_target(&mut self, x: f64, z: f64);
}

/// What a closed loop of [`fly`] did.
struct Flight {
    failed: usize,
    /// The largest |θ| (rad).
    tilt: f64,
    /// The distance from the last setpoint at the end (m).
    miss: f64,
    /// Whether the applied thrusts stayed in [0, u_max].
    inside: bool,
    /// Whether the plant's state stayed finite to the end.
    completed: bool,
}

/// 8 s from hover at (0, 1): the setpoint moves to (2, 2) at 1 s and to (−1, 1) at 4 s; at 6 s
/// a push turns the attitude rate by `push` rad/s.
fn fly<V: Vehicle>(settings: Settings) -> Flight {
    fly_pushed::<V>(settings, PUSH)
}

/// The push on the attitude rate at 6 s (rad/s) the defaults are asked to absorb.
const PUSH: f64 = 1.0;

fn fly_pushed<V: Vehicle>(settings: Settings, push: f64) -> Flight {
    fly_solver(SingleShooting::new(V::default(), settings).unwrap(), push)
}

/// [`fly_pushed`] with `solver` (not yet initialised), of either shooting engine.
fn fly_solver<S>(mut solver: S, push: f64) -> Flight
where
    S: Solver,
    S::Problem: Vehicle,
{
    let quad = solver.ocp().clone();
    let x0 = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    let hover = 0.5 * 9.81;
    solver
        .init_zero_horizon(0.0, &x0, &[hover, hover], &InitSettings::default())
        .unwrap();
    let plant = move |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| quad.f(t, x, u, &[], dx);
    let config = ClosedLoop {
        duration: 8.0,
        on_failure: OnFailure::Hold,
        ..ClosedLoop::default()
    };
    let log = simulate(&mut solver, plant, 0.0, &x0, &config, |t, x, s| {
        if (t - 1.0).abs() < 5e-4 {
            s.ocp_mut().set_target(2.0, 2.0);
        }
        if (t - 4.0).abs() < 5e-4 {
            s.ocp_mut().set_target(-1.0, 1.0);
        }
        if (t - 6.0).abs() < 5e-4 {
            x[5] += push;
        }
    });
    let tilt = (0..log.len())
        .map(|k| log.state(k)[2].abs())
        .fold(0.0, f64::max);
    let inside = (0..log.len()).all(|k| log.input(k).iter().all(|u| (0.0..=8.0).contains(u)));
    let last = log.state(log.len() - 1);
    Flight {
        failed: log.failed_updates,
        tilt,
        miss: (last[0] + 1.0).hypot(last[1] - 1.0),
        inside,
        completed: log.failure.is_none() && log.len() == 8000,
    }
}

fn new_user_settings() -> Settings {
    Settings {
        sampling_time: 1e-3,
        stages: 50,
        horizon: Horizon::growing(1.0, 1.0),
        kmax: 10,
        ..Settings::default()
    }
}

fn keeps_its_attitude(flight: &Flight) {
    assert!(flight.completed);
    assert_eq!(flight.failed, 0);
    assert!(flight.inside);
    // No flip: the attitude stays within ±π/2.
    assert!(
        flight.tilt < 0.5 * std::f64::consts::PI,
        "tilt {}",
        flight.tilt
    );
    assert!(flight.miss < 1e-2, "miss {}", flight.miss);
}

#[test]
fn a_planar_quadrotor_with_default_settings_follows_setpoint_steps_without_flipping() {
    keeps_its_attitude(&fly::<PlanarQuad>(new_user_settings()));
}

#[test]
fn with_semi_smooth_thrust_bounds_too() {
    keeps_its_attitude(&fly::<SemiSmoothQuad>(new_user_settings()));
}

/// A push of 3 rad/s on the attitude rate flips both vehicles without recovery (measured: the
/// relaxed-barrier one to 6.3 rad, ending 0.24 m from its setpoint, the semi-smooth one to
/// 6.9 rad and 19 m); bounded recovery (above ‖F‖ = 1e-3, 50 evaluations, 40 GMRES iterations
/// per direction) brings both back without a flip (|θ| ≤ 0.87 rad on the whole flight), and so
/// do the defaults (`Recovery::ON`).
#[test]
fn recovery_brings_back_a_push_that_loses_both_vehicles_without_it() {
    let on = Settings {
        recovery: Recovery {
            threshold: 1e-3,
            budget: cgmres::Budget::Evaluations(50),
            krylov: 40,
            follow_path: true,
        },
        ..new_user_settings()
    };
    let off = Settings {
        recovery: cgmres::Recovery::OFF,
        ..new_user_settings()
    };
    let defaults = new_user_settings();
    for (with, defaults, without) in [
        (
            fly_pushed::<PlanarQuad>(on, 3.0),
            fly_pushed::<PlanarQuad>(defaults, 3.0),
            fly_pushed::<PlanarQuad>(off, 3.0),
        ),
        (
            fly_pushed::<SemiSmoothQuad>(on, 3.0),
            fly_pushed::<SemiSmoothQuad>(defaults, 3.0),
            fly_pushed::<SemiSmoothQuad>(off, 3.0),
        ),
    ] {
        keeps_its_attitude(&with);
        keeps_its_attitude(&defaults);
        assert!(
            without.tilt > std::f64::consts::PI,
            "tilt {} miss {}",
            without.tilt,
            without.miss
        );
    }
}

/// Every way of bounding the thrusts, in both solvers, at defaults: the setpoint steps and a
/// 3 rad/s push, no failed update, no flip, the thrusts in their box, and the vehicle at its last
/// setpoint (the dummy inputs' penalty leaves it about 1e-3 m off).
#[test]
fn every_bounding_method_in_both_solvers_keeps_its_attitude_at_defaults() {
    fn both<V: Vehicle>() -> [Flight; 2] {
        let s = new_user_settings();
        [
            fly_solver(SingleShooting::new(V::default(), s).unwrap(), 3.0),
            fly_solver(MultipleShooting::new(V::default(), s).unwrap(), 3.0),
        ]
    }
    let flights = [
        both::<DummyQuad>(),
        both::<BarrierQuad>(),
        both::<PlanarQuad>(),
        both::<SemiSmoothQuad>(),
    ];
    for flight in flights.iter().flatten() {
        keeps_its_attitude(flight);
    }
}

#[test]
fn the_same_quadrotor_jumping_to_its_setpoints_is_lost() {
    let flight = fly::<PlanarQuad>(Settings {
        follow_parameters: false,
        recovery: Recovery::OFF,
        ..new_user_settings()
    });
    // Without the path (and without recovery) the first step sends ‖F‖ from 1e-7 to 8e2 and
    // on: the vehicle tumbles and falls.
    assert!(
        flight.tilt > std::f64::consts::PI || flight.miss > 1.0,
        "tilt {} miss {}",
        flight.tilt,
        flight.miss
    );
}

#[test]
fn the_application_reads_its_own_parameters_while_the_solver_follows_them() {
    let quad = PlanarQuad::default();
    let x0 = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
    let mut solver = SingleShooting::new(quad.clone(), new_user_settings()).unwrap();
    let mut p = vec![0.0; PlanarQuad::NP];
    quad.parameters(&mut p);
    assert_eq!(p.len(), 12);
    assert_eq!((p[9], p[10], p[11]), (0.0, 1.0, 8.0));
    let hover = 0.5 * quad.m * quad.g;
    solver
        .init_zero_horizon(0.0, &x0, &[hover, hover], &InitSettings::default())
        .unwrap();
    // Hovering while the horizon grows (to 95 % of its length).
    for k in 0..3000 {
        let info = solver.update(k as f64 * 1e-3, &x0).unwrap();
        assert_eq!(info.parameter_fraction, None);
    }
    solver.ocp_mut().x_ref = 2.0;
    let info = solver.update(3.0, &x0).unwrap();
    let s = info.parameter_fraction.unwrap();
    assert!(s > 0.0 && s < 0.1, "{s}");
    // The update worked short of the new setpoint, and gave the application's value back.
    assert_eq!(solver.ocp().x_ref, 2.0);
    // Its error before is that at its point, far below the error at the new setpoint.
    let at_target = solver.optimality_error(3.0 + 1e-3, &x0).unwrap();
    assert!(
        info.error_before < 0.1 * at_target,
        "{} {at_target}",
        info.error_before
    );
    // set_parameters writes what parameters reads.
    let mut q = PlanarQuad::default();
    p[9] = -3.0;
    q.set_parameters(&p);
    assert_eq!(q.x_ref, -3.0);
}
