//! The free optimality estimate (`UpdateInfo::error_estimate`, the continuation's linear model)
//! against the measured error after each update (`error_after`, one more evaluation of F), along
//! the standard problems' closed loops.

use cgmres::sim::rk4_step;
use cgmres::{Dummies, InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};
use cgmres_examples::problems::cartpole::{
    multiple_shooting_settings, single_shooting_settings, CartPole,
};
use cgmres_examples::problems::hexacopter::{self, hexacopter};
use cgmres_examples::problems::pendubot::{swing_up_settings, Pendubot};

/// (measured, estimated) error after each of `steps` updates of a closed loop with the model as
/// the plant (RK4, ten substeps per sample).
fn pairs<S: Solver>(solver: &mut S, x0: &[f64], steps: usize) -> Vec<(f64, f64)> {
    let dt = solver.settings().sampling_time;
    let nx = S::Problem::NX;
    let (mut x, mut work, mut u) = (x0.to_vec(), vec![0.0; 5 * nx], vec![0.0; S::Problem::NU]);
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        let info = solver.update(t, &x).unwrap_or_else(|e| panic!("{t}: {e}"));
        if let (Some(a), Some(e)) = (info.error_after, info.error_estimate) {
            out.push((a, e));
        }
        u.copy_from_slice(solver.input());
        let ocp = solver.ocp();
        let mut plant = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| ocp.f(t, x, u, &[], dx);
        for j in 0..10 {
            rk4_step(
                &mut plant,
                t + j as f64 * dt / 10.0,
                dt / 10.0,
                &mut x,
                &u,
                &mut work,
            );
        }
    }
    out
}

/// Median, 90th percentile and largest of estimate / measured, and the share within 2×.
fn agreement(name: &str, p: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    assert!(
        p.len() > 2900,
        "{name}: {} updates with both numbers",
        p.len()
    );
    let mut r: Vec<f64> = p.iter().map(|(a, e)| e / a).collect();
    r.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| r[((r.len() - 1) as f64 * f).round() as usize];
    let within =
        p.iter().filter(|(a, e)| e / a > 0.5 && e / a < 2.0).count() as f64 / p.len() as f64;
    println!(
        "{name:<28} {} updates: estimate/measured median {:.3}, p10 {:.3}, p90 {:.3}, max {:.3}; within 2x {:.1} %",
        p.len(),
        q(0.5),
        q(0.1),
        q(0.9),
        q(1.0),
        100.0 * within
    );
    (q(0.5), q(0.9), q(1.0), within)
}

fn measured(s: Settings) -> Settings {
    Settings {
        measure_error_after: true,
        // The estimate is the plain continuation step's (recovery is on by default).
        recovery: cgmres::Recovery::OFF,
        ..s
    }
}

fn ms<O: Ocp>(
    model: O,
    s: Settings,
    dummies: Dummies,
    x0: &[f64],
    guess: &[f64],
) -> MultipleShooting<O> {
    let mut solver = MultipleShooting::new(model, measured(s)).unwrap();
    solver.set_dummies(dummies);
    assert!(
        solver
            .init_zero_horizon(0.0, x0, guess, &InitSettings::default())
            .unwrap()
            .converged
    );
    solver
}

/// Agreement (median, 90th percentile and largest of estimate / measured; the share of
/// updates within a factor of two) measured on this machine, 3000 updates each, where the
/// estimate is given (ζΔt at least 0.05 from 1):
///
/// | loop | ζΔt | median | p90 | max | within 2× |
/// |---|---|---|---|---|---|
/// | cart-pole MS | 0.5 | 0.77 | 0.96 | 1.03 | 99.8 % |
/// | hexacopter SS | 0.5 | 0.98 | 1.34 | 1.66 | 99.8 % |
/// | pendubot MS | 0.3 | 0.97 | 1.00 | 1.06 | 100 % |
///
/// With ζΔt = 1 (the default) the first-order model predicts only Δt·‖r‖ and the measured error
/// is mostly the O(Δt²) curvature the model leaves out (on the cart-pole in single shooting the
/// ratio's median was 0.001, and none of 3000 updates was within 2×): there the estimate is not
/// given. With ζΔt < 1 the (1 − ζΔt)·F term dominates and the estimate is within 2× of the
/// measured error at nearly every update. The assertions keep a margin on each of these numbers.
#[test]
fn estimate_tracks_the_measured_error_along_closed_loops() {
    // ζΔt = 1: no estimate, in either solver.
    let mut ss =
        SingleShooting::new(CartPole::default(), measured(single_shooting_settings())).unwrap();
    ss.init_zero_horizon(0.0, &[0.0; 4], &[0.01], &InitSettings::default())
        .unwrap();
    assert!(pairs(&mut ss, &[0.0; 4], 300).is_empty());
    let mut cart_ms = ms(
        CartPole::default(),
        multiple_shooting_settings(),
        Dummies::Unknowns,
        &[0.0; 4],
        &[0.01],
    );
    assert!(pairs(&mut cart_ms, &[0.0; 4], 300).is_empty());

    let half = Settings {
        zeta: Some(500.0),
        ..multiple_shooting_settings()
    };
    let (med, _, max, within) = agreement(
        "cart-pole MS, zeta dt 0.5",
        &pairs(
            &mut ms(
                CartPole::default(),
                half,
                Dummies::Unknowns,
                &[0.0; 4],
                &[0.01],
            ),
            &[0.0; 4],
            3000,
        ),
    );
    assert!(
        within > 0.99 && med > 0.6 && med < 1.3 && max < 1.2,
        "median {med}, max {max}, within {within}"
    );

    let hex = hexacopter();
    let g = [hex.m * hex.g / 6.0; 6];
    let s = Settings {
        zeta: Some(500.0),
        ..hexacopter::example_settings()
    };
    let mut h = SingleShooting::new(hex.clone(), measured(s)).unwrap();
    h.init_zero_horizon(0.0, &[0.0; 12], &g, &InitSettings::default())
        .unwrap();
    let (_, _, _, within) = agreement(
        "hexacopter SS, zeta dt 0.5",
        &pairs(&mut h, &[0.0; 12], 3000),
    );
    assert!(within > 0.99, "within {within}");
    let (med, _, _, within) = agreement(
        "pendubot MS",
        &pairs(
            &mut ms(
                Pendubot::default(),
                swing_up_settings(),
                Dummies::Unknowns,
                &[0.0; 4],
                &[0.01],
            ),
            &[0.0; 4],
            3000,
        ),
    );
    assert!(med > 0.9 && within > 0.99, "median {med}, within {within}");
}
