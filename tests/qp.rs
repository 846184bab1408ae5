//! The Clarabel QP of the linearised problem against converged C/GMRES: on random
//! linear-quadratic problems they are the same problem, so they must give the same numbers.

mod common;

use cgmres::qp::solve_linearised;
use cgmres::{Horizon, InitSettings, Integrator, Settings, SingleShooting};
use cgmres_examples::problems::lq::Lq;
use common::Lcg;

fn random_lq<const X: usize, const U: usize>(rng: &mut Lcg, unstable: bool) -> Lq<X, U> {
    let mut p = Lq {
        a: [[0.0; X]; X],
        b: [[0.0; U]; X],
        q: [[0.0; X]; X],
        r: [[0.0; U]; U],
        qf: [[0.0; X]; X],
    };
    for i in 0..X {
        for j in 0..X {
            p.a[i][j] = rng.uniform(-1.0, 1.0);
        }
        // Shift the spectrum: stable (−2 on the diagonal) or unstable (+1).
        p.a[i][i] += if unstable { 1.0 } else { -2.0 };
        for j in 0..U {
            p.b[i][j] = rng.uniform(-1.0, 1.0);
        }
    }
    // Symmetric positive definite weights: M = G·Gᵀ + c·I.
    let spd = |n: usize, c: f64, rng: &mut Lcg| {
        let g: Vec<Vec<f64>> = (0..n)
            .map(|_| (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect())
            .collect();
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        (0..n).map(|k| g[i][k] * g[j][k]).sum::<f64>()
                            + if i == j { c } else { 0.0 }
                    })
                    .collect::<Vec<f64>>()
            })
            .collect::<Vec<_>>()
    };
    let (q, r, qf) = (spd(X, 0.5, rng), spd(U, 0.2, rng), spd(X, 0.5, rng));
    for i in 0..X {
        for j in 0..X {
            p.q[i][j] = q[i][j];
            p.qf[i][j] = qf[i][j];
        }
    }
    for i in 0..U {
        for j in 0..U {
            p.r[i][j] = r[i][j];
        }
    }
    p
}

fn check<const X: usize, const U: usize>(seed: u64) {
    let mut rng = Lcg(seed);
    for case in 0..3 {
        let unstable = case % 2 == 1;
        let p: Lq<X, U> = random_lq(&mut rng, unstable);
        let n = 5 + (rng.uniform(0.0, 1.0) * 45.0) as usize;
        let integrator = if case == 2 {
            Integrator::Rk4 { substeps: 2 }
        } else {
            Integrator::Euler
        };
        let horizon = Horizon::fixed(1.0);
        let x0: Vec<f64> = (0..X).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let settings = Settings {
            stages: n,
            horizon,
            integrator,
            ..Settings::default()
        };
        let mut solver = SingleShooting::new(p.clone(), settings).unwrap();
        let init = InitSettings {
            tolerance: 1e-11,
            ..InitSettings::default()
        };
        let info = solver
            .init_dense_newton(0.0, &x0, &[0.0; U], &init)
            .unwrap();
        assert!(info.converged, "{info:?}");
        // Linearise around an arbitrary nominal input: the problem is linear-quadratic, so the
        // QP is exact whatever the nominal.
        let nominal: Vec<f64> = (0..n * U).map(|_| rng.uniform(-0.5, 0.5)).collect();
        let qp = solve_linearised(&p, &horizon, n, integrator, 0.0, 0.0, &x0, &nominal).unwrap();
        let ours: Vec<f64> = (0..n)
            .flat_map(|i| solver.stage_input(i).unwrap().to_vec())
            .collect();
        let gap = ours
            .iter()
            .zip(&qp.u)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let size = qp.u.iter().map(|v| v * v).sum::<f64>().sqrt();
        eprintln!(
            "X={X} U={U} N={n} {integrator:?}: gap {gap:.2e}, |u| {size:.2e}, {} iterations",
            qp.iterations
        );
        assert!(
            gap <= 1e-6 * size,
            "X={X} U={U} N={n} {integrator:?} unstable={unstable}: gap {gap:e} of {size:e}"
        );
    }
}

#[test]
fn random_linear_quadratic_problems_agree_with_clarabel() {
    check::<2, 1>(1);
    check::<3, 2>(2);
    check::<5, 3>(3);
    check::<8, 2>(4);
    check::<6, 1>(5);
}
