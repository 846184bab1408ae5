//! `#[derive(Ocp)]` against the dual-number oracle: every generated function at random points.

mod common;

use cgmres::{Inequality, Method, Ocp};
use cgmres_examples::problems::cartpole::{CartPole, DerivedCartPole};
use cgmres_testkit::dual::{Auto, Model, Scalar};
use cgmres_testkit::fixtures::Lcg;
use common::compare;

/// A model with signals, an equality, both inequality methods and every supported function.
#[derive(Ocp, Clone)]
#[ocp(states(a, b), inputs(p, q), signals(ref_a))]
#[ocp(signal_fn = reference)]
#[ocp(
    dynamics(a = b * p.tanh() + ref_a, b = -a.sin() + q * b.cos().exp() / (1.0 + a.powi(2))),
    stage_cost = k * (a - ref_a).powi(2) + (p * p + q * q).sqrt() + q.atan2(1.5 + p.abs()) + t * 0.1 * b,
    terminal_cost = (a.powi(2) + 1.0).ln() + b.powf(2.0) * f64::consts::PI,
    equality(p - 0.5 * q - a * 0.1),
    inequality(a + b, lower = -3.0, barrier = 1e-3),
    inequality(q, lower = -1.0, upper = 1.0, dummy = 0.1),
)]
struct Features {
    k: f64,
}

impl Features {
    fn reference(&self, t: f64, w: &mut [f64]) {
        w[0] = 0.3 * t.sin();
    }
}

/// The same model, generically, for the oracle.
#[derive(Clone)]
struct FeaturesModel {
    k: f64,
}

impl Model for FeaturesModel {
    const NX: usize = 2;
    const NU: usize = 2;
    const NC: usize = 1;
    const NI: usize = 2;
    const NW: usize = 1;
    fn signals(&self, t: f64, w: &mut [f64]) {
        w[0] = 0.3 * t.sin();
    }
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], w: &[f64], dx: &mut [S]) {
        let tanh = |v: S| (v.exp() - (-v).exp()) / (v.exp() + (-v).exp());
        dx[0] = x[1] * tanh(u[0]) + S::from(w[0]);
        dx[1] = -x[0].sin() + u[1] * x[1].cos().exp() / (S::from(1.0) + x[0] * x[0]);
    }
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], w: &[f64]) -> S {
        let e = x[0] - S::from(w[0]);
        // atan2(q, 1.5 + |p|) = atan(q / (1.5 + p)) where p > 0, as the test evaluates it.
        let den = S::from(1.5) + u[0];
        let at = (u[1] / den).atan();
        S::from(self.k) * e * e + (u[0] * u[0] + u[1] * u[1]).sqrt() + at + S::from(0.1 * t) * x[1]
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        (x[0] * x[0] + S::from(1.0)).ln() + x[1] * x[1] * S::from(std::f64::consts::PI)
    }
    fn c<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], c: &mut [S]) {
        c[0] = u[0] - S::from(0.5) * u[1] - x[0] * S::from(0.1);
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = x[0] + x[1];
        z[1] = u[1];
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        match i {
            0 => Some(Inequality::at_least(-3.0, Method::Barrier { weight: 1e-3 })),
            1 => Some(Inequality::new(-1.0, 1.0, Method::Dummy { weight: 0.1 })),
            _ => None,
        }
    }
}

#[test]
fn derived_cartpole_matches_the_oracle_and_the_hand_written_model() {
    let derived = DerivedCartPole::new();
    let oracle = Auto(CartPole::default());
    let hand = CartPole::default();
    let mut rng = Lcg(11);
    for _ in 0..300 {
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-4.0, 4.0)).collect();
        let u = [rng.uniform(-15.0, 15.0)];
        compare(&derived, &oracle, &x, &u, &[], 0.0, &mut rng);
        compare(&derived, &hand, &x, &u, &[], 0.0, &mut rng);
    }
}

#[test]
fn derived_features_match_the_oracle() {
    let derived = Features { k: 2.5 };
    let oracle = Auto(FeaturesModel { k: 2.5 });
    let mut rng = Lcg(5);
    for _ in 0..300 {
        let t = rng.uniform(0.0, 3.0);
        let x = [rng.uniform(-1.0, 1.0), rng.uniform(0.1, 1.0)];
        // p > 0 where the oracle's atan2 form applies
        let u = [rng.uniform(0.05, 1.0), rng.uniform(-0.9, 0.9)];
        let mut w = [0.0];
        derived.signals(t, &mut w);
        let mut w2 = [0.0];
        oracle.signals(t, &mut w2);
        assert_eq!(w, w2);
        compare(&derived, &oracle, &x, &u, &w, t, &mut rng);
    }
}

#[test]
fn nonfinite_parameters_are_named() {
    let mut d = DerivedCartPole::new();
    assert_eq!(d.nonfinite_parameter(), None);
    d.q[2] = f64::NAN;
    assert_eq!(d.nonfinite_parameter(), Some("q"));
}

#[test]
fn generated_code_is_compact() {
    let counts = <DerivedCartPole as Ocp>::operation_counts();
    for (name, n) in counts {
        println!("cart-pole {name}: {n} operations");
    }
    let get = |name: &str| counts.iter().find(|(n, _)| *n == name).unwrap().1;
    // H_x and H_u together (the fused h_grad) in under 95 operations, sin and cos counted one
    // each (measured: 93 with shared pairs of costate-free factors, 102 with factoring alone,
    // 114 before; pairing the costates too gives 87 but lengthens the costate recursion's
    // critical path and measured slower), and the vector–Jacobian product of f in 78
    // (measured 75; 84 without shared pairs).
    assert!(get("h_grad") <= 95, "h_grad takes {}", get("h_grad"));
    assert!(get("f_vjp") <= 78, "f_vjp takes {}", get("f_vjp"));
    assert!(get("f") <= 35, "f takes {}", get("f"));
}
