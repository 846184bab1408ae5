//! Fixtures shared by the integration tests.
#![allow(dead_code)]

use cgmres::{Ocp, QuadraticModel};

/// Checks every method of `a` against `b` at one point, with random λ, μ, ν, to 1e-7 relative.
pub fn compare<A: QuadraticModel, B: QuadraticModel>(
    a: &A,
    b: &B,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    t: f64,
    rng: &mut cgmres_testkit::fixtures::Lcg,
) {
    compare_within(a, b, x, u, w, t, rng, 1e-7);
}

/// [`compare`] to `tol` relative (of 1 + |value|).
#[allow(clippy::too_many_arguments)]
pub fn compare_within<A: QuadraticModel, B: QuadraticModel>(
    a: &A,
    b: &B,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    t: f64,
    rng: &mut cgmres_testkit::fixtures::Lcg,
    tol: f64,
) {
    let (nx, nu) = (A::NX, A::NU);
    let close = |p: &[f64], q: &[f64], what: &str| {
        for (i, (x, y)) in p.iter().zip(q).enumerate() {
            assert!(
                (x - y).abs() <= tol * (1.0 + y.abs()),
                "{what}[{i}]: {x} vs {y}"
            );
        }
    };
    let rnd = |n: usize, rng: &mut cgmres_testkit::fixtures::Lcg| {
        (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect::<Vec<_>>()
    };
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
