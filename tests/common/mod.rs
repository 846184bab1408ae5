//! Fixtures shared by the integration tests.
#![allow(dead_code)]

use cgmres::{Inequality, Method, Ocp, QuadraticModel};
use cgmres_dual::{Model, Scalar};

/// A deterministic generator of uniform numbers in [lo, hi).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A nonlinear problem with every feature: signals, an equality constraint, a dummy-method box
/// on an input and a barrier on a state combination.
#[derive(Debug, Clone)]
pub struct Rich {
    pub dummy_weight: f64,
    pub barrier_weight: f64,
    /// The first signal is NaN after this time.
    pub nan_signal_after: f64,
    /// Impose the input box by a barrier instead of a dummy input.
    pub box_by_barrier: bool,
    /// Impose the state bound by the semi-smooth method instead of a barrier.
    pub state_bound_semismooth: bool,
}

impl Default for Rich {
    fn default() -> Self {
        Rich {
            dummy_weight: 0.05,
            barrier_weight: 1e-2,
            nan_signal_after: f64::INFINITY,
            box_by_barrier: false,
            state_bound_semismooth: false,
        }
    }
}

impl Model for Rich {
    const NX: usize = 3;
    const NU: usize = 2;
    const NC: usize = 1;
    const NI: usize = 2;
    const NW: usize = 2;

    fn signals(&self, t: f64, w: &mut [f64]) {
        w[0] = if t > self.nan_signal_after {
            f64::NAN
        } else {
            1.0 + 0.5 * (2.0 * t).sin()
        };
        w[1] = 0.3 * t.cos();
    }
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], w: &[f64], dx: &mut [S]) {
        dx[0] = x[1] + S::from(w[0]) * u[0];
        dx[1] = -x[0].sin() + x[2] * u[1];
        dx[2] = -x[2] + x[1].cos() * u[0] + S::from(w[1]);
    }
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        let half = S::from(0.5);
        half * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            + half * S::from(1.0 + 0.1 * t.sin()) * (u[0] * u[0] + u[1] * u[1])
            + x[0] * x[1] * u[1]
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        x[0] * x[0] + S::from(0.5) * x[1] * x[1] + x[2].exp()
    }
    fn c<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], w: &[f64], c: &mut [S]) {
        c[0] = u[0] - u[1] * x[0] - S::from(0.01 * w[0]);
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = u[1];
        z[1] = x[0] + x[1] + S::from(3.0);
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        match i {
            0 if self.box_by_barrier => Some(Inequality::new(
                -2.0,
                2.0,
                Method::Barrier {
                    weight: self.dummy_weight,
                },
            )),
            0 => Some(Inequality::new(
                -2.0,
                2.0,
                Method::Dummy {
                    weight: self.dummy_weight,
                },
            )),
            1 if self.state_bound_semismooth => Some(Inequality::at_least(
                0.0,
                Method::SemiSmooth {
                    weight: self.barrier_weight,
                },
            )),
            1 => Some(Inequality::at_least(
                0.0,
                Method::Barrier {
                    weight: self.barrier_weight,
                },
            )),
            _ => None,
        }
    }
}

/// Checks every method of `a` against `b` at one point, with random λ, μ, ν, to 1e-7 relative.
pub fn compare<A: QuadraticModel, B: QuadraticModel>(
    a: &A,
    b: &B,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    t: f64,
    rng: &mut Lcg,
) {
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
    // Each fused pair of outputs: (∂/∂x, ∂/∂u) written by `eval` into zeroed vectors.
    let pair = |eval: &dyn Fn(&mut [f64], &mut [f64])| {
        let (mut ox, mut ou) = (vec![0.0; nx], vec![0.0; nu]);
        eval(&mut ox, &mut ou);
        (ox, ou)
    };
    let check = |p: (Vec<f64>, Vec<f64>), q: (Vec<f64>, Vec<f64>), what: &str| {
        close(&p.0, &q.0, &format!("{what} x"));
        close(&p.1, &q.1, &format!("{what} u"));
    };
    check(
        pair(&|ox, ou| a.l_grad(t, x, u, w, ox, ou)),
        pair(&|ox, ou| b.l_grad(t, x, u, w, ox, ou)),
        "l_grad",
    );
    close(
        &vx(&|o| a.phi_x(t, x, w, o)),
        &vx(&|o| b.phi_x(t, x, w, o)),
        "phi_x",
    );
    check(
        pair(&|ox, ou| a.c_vjp(t, x, u, w, &mu, ox, ou)),
        pair(&|ox, ou| b.c_vjp(t, x, u, w, &mu, ox, ou)),
        "c_vjp",
    );
    let (mut ax, mut au, mut bx, mut bu) =
        (vec![0.0; nx], vec![0.0; nu], vec![0.0; nx], vec![0.0; nu]);
    a.h_grad(t, x, u, w, &lam, &mu, &mut ax, &mut au);
    b.h_grad(t, x, u, w, &lam, &mu, &mut bx, &mut bu);
    close(&ax, &bx, "h_grad x");
    close(&au, &bu, "h_grad u");
    // The cached pair: f_cached's f and, from its cache, H's gradient, both with the time
    // values at t.
    let mut time = vec![f64::NAN; A::NTIME];
    a.time_values(t, w, &mut time);
    assert!(
        time.iter().all(|v| !v.is_nan()),
        "time_values left a slot unset"
    );
    let mut cache = vec![f64::NAN; A::NCACHE];
    let mut dx = vec![0.0; nx];
    a.f_cached(t, x, u, w, &time, &mut dx, &mut cache);
    b.f(t, x, u, w, &mut q);
    close(&dx, &q, "f_cached");
    assert!(
        cache.iter().all(|v| !v.is_nan()),
        "f_cached left a cache slot unset"
    );
    let (mut ax, mut au) = (vec![0.0; nx], vec![0.0; nu]);
    a.h_grad_cached(t, x, u, w, &time, &lam, &mu, &cache, &mut ax, &mut au);
    close(&ax, &bx, "h_grad_cached x");
    close(&au, &bu, "h_grad_cached u");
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
    let (mut pa, mut pb) = (vec![0.0; nx * nx], vec![0.0; nx * nx]);
    a.phi_xx(t, x, w, &mut pa);
    b.phi_xx(t, x, w, &mut pb);
    close(&pa, &pb, "phi_xx");
    for i in 0..A::NI {
        assert_eq!(a.inequality(i), b.inequality(i));
    }
}

/// [`cgmres_examples::report::multiple_shooting_run`], which must succeed and run to the end.
pub fn multiple_shooting_run<O: Ocp + Clone>(
    model: &O,
    settings: cgmres::Settings,
    dummies: cgmres::Dummies,
    x0: &[f64],
    guess: &[f64],
    duration: f64,
) -> cgmres::sim::Log {
    let log = cgmres_examples::report::multiple_shooting_run(
        model, settings, dummies, x0, guess, duration,
    )
    .unwrap();
    assert!(log.failure.is_none(), "{:?}", log.failure);
    assert_eq!(
        log.len(),
        (duration / settings.sampling_time).round() as usize
    );
    log
}
