//! The chain of masses written with the derive's arrays, loops and sums, against the same model
//! written by hand on dual numbers, at M = 3 (nx = 9) and M = 10 (nx = 51), at seeded random
//! points: every method to 1e-9.

mod common;

use cgmres::{Inequality, Method};
use cgmres_examples::problems::chain::{Chain10, Chain3};
use cgmres_testkit::dual::{Auto, Model, Scalar};
use cgmres_testkit::fixtures::Lcg;
use common::compare_within;

/// The chain of `N` masses by hand: masses 1..N − 1, positions p (3 each), velocities of
/// 1..N − 2.
struct Oracle<const N: usize>;

impl<const N: usize> Oracle<N> {
    const M: f64 = 0.03;
    const D: f64 = 10.0;
    const L: f64 = 0.033;
}

/// Position of mass k (0 the fixed origin) as a 3-vector.
fn pos<S: Scalar>(x: &[S], k: usize) -> [S; 3] {
    if k == 0 {
        [S::from(0.0); 3]
    } else {
        [x[3 * (k - 1)], x[3 * (k - 1) + 1], x[3 * (k - 1) + 2]]
    }
}

impl<const N: usize> Model for Oracle<N> {
    const NX: usize = 6 * N - 9;
    const NU: usize = 3;
    const NI: usize = N - 1;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        let m = N;
        let np = 3 * (m - 1);
        // The force a link from mass k to k + 1 exerts on k + 1, per axis.
        let link = |k: usize| {
            let (a, b) = (pos(x, k), pos(x, k + 1));
            let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let s = S::from(Self::D) * (S::from(1.0) - S::from(Self::L) / len);
            [s * d[0], s * d[1], s * d[2]]
        };
        for j in 1..m - 1 {
            let (pull, back) = (link(j), link(j - 1));
            for a in 0..3 {
                dx[3 * (j - 1) + a] = x[np + 3 * (j - 1) + a];
                let g = if a == 2 { -9.81 } else { 0.0 };
                dx[np + 3 * (j - 1) + a] = (pull[a] - back[a]) / S::from(Self::M) + S::from(g);
            }
        }
        for a in 0..3 {
            dx[3 * (m - 2) + a] = u[a];
        }
    }
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], w: &[f64]) -> S {
        let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        self.phi(t, x, w) + S::from(0.01) * uu
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        let m = N;
        let np = 3 * (m - 1);
        let mut v = S::from(0.0);
        for i in 0..3 * (m - 2) {
            v = v + x[np + i] * x[np + i];
        }
        let end = pos(x, m - 1);
        let target = [1.0, 0.0, 0.0];
        let mut e = S::from(0.0);
        for a in 0..3 {
            let d = end[a] - S::from(target[a]);
            e = e + d * d;
        }
        v + S::from(10.0) * e
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], _u: &[S], _w: &[f64], z: &mut [S]) {
        for k in 0..N - 1 {
            z[k] = x[3 * k + 1];
        }
    }
    fn inequality(&self, _i: usize) -> Option<Inequality> {
        Some(Inequality::at_least(
            -0.1,
            Method::RelaxedBarrier {
                weight: 1e-3,
                delta: 0.01,
            },
        ))
    }
}

fn check<O: cgmres::QuadraticModel, const N: usize>(derived: &O) {
    assert_eq!(O::NX, 6 * N - 9);
    assert_eq!(O::NU, 3);
    assert_eq!(O::NI, N - 1);
    let oracle = Auto(Oracle::<N>);
    let mut rng = Lcg(N as u64);
    for _ in 0..100 {
        // A chain roughly along x, perturbed; velocities and inputs anywhere.
        let x: Vec<f64> = (0..O::NX)
            .map(|i| {
                if i < 3 * (N - 1) {
                    let (k, a) = (i / 3 + 1, i % 3);
                    let base = if a == 0 { 0.1 * k as f64 } else { 0.0 };
                    base + rng.uniform(-0.04, 0.04)
                } else {
                    rng.uniform(-1.0, 1.0)
                }
            })
            .collect();
        let u: Vec<f64> = (0..3).map(|_| rng.uniform(-1.0, 1.0)).collect();
        compare_within(derived, &oracle, &x, &u, &[], 0.0, &mut rng, 1e-9);
    }
}

#[test]
fn the_chain_of_three_masses_matches_its_oracle() {
    check::<_, 3>(&Chain3::default());
}

#[test]
fn the_chain_of_ten_masses_matches_its_oracle() {
    check::<_, 10>(&Chain10::default());
}

/// `name: [f64; len]` declares the same array as `name[len]`.
#[test]
fn both_array_spellings_declare_the_same_states() {
    use cgmres::Ocp;
    #[derive(Ocp)]
    #[ocp(const N = 2, states(p: [f64; N], v[N]), inputs(u: [f64; 2]))]
    #[ocp(
        dynamics(p[i] = v[i] for i in 0..N, v[i] = u[i] - p[i] for i in 0..N),
        stage_cost = sum(0..N, |i| p[i].powi(2) + u[i].powi(2)),
    )]
    struct Pair {}
    assert_eq!((Pair::NX, Pair::NU), (4, 2));
    let mut dx = [0.0; 4];
    Pair {}.f(0.0, &[1.0, 2.0, 3.0, 4.0], &[0.5, 0.25], &[], &mut dx);
    assert_eq!(dx, [3.0, 4.0, -0.5, -1.75]);
}
