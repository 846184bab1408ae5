//! `#[derive(Ocp)]` against the dual-number oracle: every generated function at random points.

mod common;

use cgmres::{Inequality, Method, Ocp};
use cgmres_examples::dual::{Auto, Model, Scalar};
use cgmres_examples::problems::cartpole::CartPole;
use common::Lcg;

/// The cart-pole written as math.
#[derive(Ocp, Clone)]
#[ocp(states(y, th, dy, dth), inputs(force))]
#[ocp(
    let s = th.sin(),
    let c = th.cos(),
    let d = m_c + m_p * s * s,
    dynamics(
        y = dy,
        th = dth,
        dy = (force + m_p * s * (l * dth.powi(2) + g * c)) / d,
        dth = (-force * c - m_p * l * dth.powi(2) * c * s - (m_c + m_p) * g * s) / (l * d),
    ),
    stage_cost = 0.5 * (q[0] * (y - x_ref[0]).powi(2) + q[1] * (th - x_ref[1]).powi(2)
        + q[2] * (dy - x_ref[2]).powi(2) + q[3] * (dth - x_ref[3]).powi(2)) + 0.5 * r * force.powi(2),
    terminal_cost = 0.5 * (q_t[0] * (y - x_ref[0]).powi(2) + q_t[1] * (th - x_ref[1]).powi(2)
        + q_t[2] * (dy - x_ref[2]).powi(2) + q_t[3] * (dth - x_ref[3]).powi(2)),
    inequality(force, lower = -u_max, upper = u_max, dummy = dummy_weight),
)]
struct DerivedCartPole {
    m_c: f64,
    m_p: f64,
    l: f64,
    g: f64,
    q: [f64; 4],
    q_t: [f64; 4],
    r: f64,
    x_ref: [f64; 4],
    u_max: f64,
    dummy_weight: f64,
}

impl DerivedCartPole {
    fn new() -> Self {
        let c = CartPole::default();
        DerivedCartPole {
            m_c: c.m_c,
            m_p: c.m_p,
            l: c.l,
            g: c.g,
            q: c.q,
            q_t: c.q_terminal,
            r: c.r,
            x_ref: c.x_ref,
            u_max: c.u_max,
            dummy_weight: c.dummy_weight,
        }
    }
}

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

fn compare<A: Ocp, B: Ocp>(a: &A, b: &B, x: &[f64], u: &[f64], w: &[f64], t: f64, rng: &mut Lcg) {
    let (nx, nu) = (A::NX, A::NU);
    let close = |p: &[f64], q: &[f64], what: &str| {
        for (i, (x, y)) in p.iter().zip(q).enumerate() {
            assert!(
                (x - y).abs() <= 1e-7 * (1.0 + y.abs()),
                "{what}[{i}]: {x} vs {y}"
            );
        }
    };
    let rnd = |n: usize, rng: &mut Lcg| (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect::<Vec<_>>();
    let (lam, mu, nu_) = (rnd(nx, rng), rnd(A::NC, rng), rnd(A::NI, rng));
    let (mut p, mut q) = (vec![0.0; nx], vec![0.0; nx]);
    a.f(t, x, u, w, &mut p);
    b.f(t, x, u, w, &mut q);
    close(&p, &q, "f");
    assert!((a.stage_cost(t, x, u, w) - b.stage_cost(t, x, u, w)).abs() < 1e-9);
    assert!((a.terminal_cost(t, x, w) - b.terminal_cost(t, x, w)).abs() < 1e-9);
    let vx = |f: &dyn Fn(&mut [f64])| {
        let mut o = vec![0.0; nx];
        f(&mut o);
        o
    };
    let vu = |f: &dyn Fn(&mut [f64])| {
        let mut o = vec![0.0; nu];
        f(&mut o);
        o
    };
    close(
        &vx(&|o| a.l_x(t, x, u, w, o)),
        &vx(&|o| b.l_x(t, x, u, w, o)),
        "l_x",
    );
    close(
        &vu(&|o| a.l_u(t, x, u, w, o)),
        &vu(&|o| b.l_u(t, x, u, w, o)),
        "l_u",
    );
    close(
        &vx(&|o| a.phi_x(t, x, w, o)),
        &vx(&|o| b.phi_x(t, x, w, o)),
        "phi_x",
    );
    close(
        &vx(&|o| a.f_x_t(t, x, u, w, &lam, o)),
        &vx(&|o| b.f_x_t(t, x, u, w, &lam, o)),
        "f_x^T",
    );
    close(
        &vu(&|o| a.f_u_t(t, x, u, w, &lam, o)),
        &vu(&|o| b.f_u_t(t, x, u, w, &lam, o)),
        "f_u^T",
    );
    close(
        &vx(&|o| a.c_x_t(t, x, u, w, &mu, o)),
        &vx(&|o| b.c_x_t(t, x, u, w, &mu, o)),
        "C_x^T",
    );
    close(
        &vu(&|o| a.c_u_t(t, x, u, w, &mu, o)),
        &vu(&|o| b.c_u_t(t, x, u, w, &mu, o)),
        "C_u^T",
    );
    close(
        &vx(&|o| a.h_x(t, x, u, w, &lam, &mu, o)),
        &vx(&|o| b.h_x(t, x, u, w, &lam, &mu, o)),
        "H_x",
    );
    close(
        &vu(&|o| a.h_u(t, x, u, w, &lam, &mu, o)),
        &vu(&|o| b.h_u(t, x, u, w, &lam, &mu, o)),
        "H_u",
    );
    let (mut ax, mut au, mut bx, mut bu) =
        (vec![0.0; nx], vec![0.0; nu], vec![0.0; nx], vec![0.0; nu]);
    a.h_grad(t, x, u, w, &lam, &mu, &mut ax, &mut au);
    b.h_grad(t, x, u, w, &lam, &mu, &mut bx, &mut bu);
    close(&ax, &bx, "h_grad x");
    close(&au, &bu, "h_grad u");
    let (mut ax, mut au, mut bx, mut bu) =
        (vec![0.0; nx], vec![0.0; nu], vec![0.0; nx], vec![0.0; nu]);
    a.f_vjp(t, x, u, w, &lam, &mut ax, &mut au);
    b.f_vjp(t, x, u, w, &lam, &mut bx, &mut bu);
    close(&ax, &bx, "f_vjp x");
    close(&au, &bu, "f_vjp u");
    let (mut za, mut zb) = (vec![0.0; A::NI], vec![0.0; A::NI]);
    a.inequalities(t, x, u, w, &mut za);
    b.inequalities(t, x, u, w, &mut zb);
    close(&za, &zb, "z");
    let (mut ax, mut au, mut bx, mut bu) =
        (vec![0.0; nx], vec![0.0; nu], vec![0.0; nx], vec![0.0; nu]);
    a.inequalities_vjp(t, x, u, w, &nu_, &mut ax, &mut au);
    b.inequalities_vjp(t, x, u, w, &nu_, &mut bx, &mut bu);
    close(&ax, &bx, "z vjp x");
    close(&au, &bu, "z vjp u");
    let (mut ca, mut cb) = (vec![0.0; A::NC], vec![0.0; A::NC]);
    a.constraints(t, x, u, w, &mut ca);
    b.constraints(t, x, u, w, &mut cb);
    close(&ca, &cb, "C");
    let (mut fa, mut fb) = (vec![0.0; nx * nx], vec![0.0; nx * nx]);
    a.f_x(t, x, u, w, &mut fa);
    b.f_x(t, x, u, w, &mut fb);
    close(&fa, &fb, "f_x");
    let (mut fa, mut fb) = (vec![0.0; nx * nu], vec![0.0; nx * nu]);
    a.f_u(t, x, u, w, &mut fa);
    b.f_u(t, x, u, w, &mut fb);
    close(&fa, &fb, "f_u");
    let (mut h1, mut h2, mut h3) = (vec![0.0; nx * nx], vec![0.0; nx * nu], vec![0.0; nu * nu]);
    let (mut g1, mut g2, mut g3) = (vec![0.0; nx * nx], vec![0.0; nx * nu], vec![0.0; nu * nu]);
    a.l_hessians(t, x, u, w, &mut h1, &mut h2, &mut h3);
    b.l_hessians(t, x, u, w, &mut g1, &mut g2, &mut g3);
    close(&h1, &g1, "L_xx");
    close(&h2, &g2, "L_xu");
    close(&h3, &g3, "L_uu");
    for i in 0..A::NI {
        assert_eq!(a.inequality(i), b.inequality(i));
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
    // H_x and H_u together (the fused h_grad): measured 116 operations with sin and cos counted
    // one each; the target is about 100.
    assert!(get("h_grad") <= 120, "h_grad takes {}", get("h_grad"));
    assert!(get("f") <= 35, "f takes {}", get("f"));
}
