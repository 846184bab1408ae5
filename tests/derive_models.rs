//! The standard problems written with `#[derive(Ocp)]` against the same problems written
//! generically and differentiated by dual numbers, at many seeded random points.

mod common;

use cgmres::{Inequality, Method, Ocp};
use cgmres_examples::problems::hexacopter::{hexacopter, Hexacopter, HEX_Q};
use cgmres_testkit::dual::{Auto, Model, Scalar};
use cgmres_testkit::fixtures::Lcg;
use common::compare;

const G: f64 = 9.80665;

#[derive(Ocp)]
#[ocp(states(th, om), inputs(tau))]
#[ocp(
    dynamics(th = om, om = -(g / l) * th.sin() - b * om + tau / (m * l * l)),
    stage_cost = 0.5 * (q[0] * (th - f64::consts::PI).powi(2) + q[1] * om.powi(2) + r * tau.powi(2)),
    terminal_cost = 0.5 * (q[0] * (th - f64::consts::PI).powi(2) + q[1] * om.powi(2)),
)]
struct Pendulum {
    g: f64,
    l: f64,
    m: f64,
    b: f64,
    q: [f64; 2],
    r: f64,
}

struct PendulumModel;

impl Model for PendulumModel {
    const NX: usize = 2;
    const NU: usize = 1;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        dx[0] = x[1];
        dx[1] = -S::from(G / 0.7) * x[0].sin() - S::from(0.1) * x[1] + u[0] / S::from(1.3 * 0.49);
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        let e = x[0] - S::from(std::f64::consts::PI);
        S::from(0.5)
            * (S::from(2.0) * e * e + S::from(0.5) * x[1] * x[1] + S::from(0.3) * u[0] * u[0])
    }
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], _w: &[f64]) -> S {
        let e = x[0] - S::from(std::f64::consts::PI);
        S::from(0.5) * (S::from(2.0) * e * e + S::from(0.5) * x[1] * x[1])
    }
}

/// The derived pendulum with the oracle's parameters.
fn derived_pendulum() -> Pendulum {
    Pendulum {
        g: G,
        l: 0.7,
        m: 1.3,
        b: 0.1,
        q: [2.0, 0.5],
        r: 0.3,
    }
}

#[test]
fn pendulum() {
    let derived = derived_pendulum();
    let oracle = Auto(PendulumModel);
    let mut rng = Lcg(1);
    for _ in 0..200 {
        let x = [rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0)];
        let u = [rng.uniform(-3.0, 3.0)];
        compare(&derived, &oracle, &x, &u, &[], 0.0, &mut rng);
    }
}

struct HexModel(Hexacopter);

impl HexModel {
    fn refs(t: f64) -> [f64; 6] {
        [
            (2.0 * t).sin(),
            1.0 - (2.0 * t).cos(),
            5.0 + 2.0 * t.sin(),
            2.0 * (2.0 * t).cos(),
            2.0 * (2.0 * t).sin(),
            2.0 * t.cos(),
        ]
    }
    fn cost<S: Scalar>(&self, t: f64, x: &[S]) -> S {
        let r = Self::refs(t);
        let target = [
            r[0], r[1], r[2], 0.0, 0.0, 0.0, r[3], r[4], r[5], 0.0, 0.0, 0.0,
        ];
        let mut acc = S::from(0.0);
        for i in 0..12 {
            let e = x[i] - S::from(target[i]);
            acc = acc + S::from(0.5 * HEX_Q[i]) * e * e;
        }
        acc
    }
}

impl Model for HexModel {
    const NX: usize = 12;
    const NU: usize = 6;
    const NI: usize = 6;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        let p = &self.0;
        let c = |v: f64| S::from(v);
        let u1 = u[0] + u[1] + u[2] + u[3] + u[4] + u[5];
        let u2 =
            c(p.l) * (-u[0] / c(2.0) - u[1] - u[2] / c(2.0) + u[3] / c(2.0) + u[4] + u[5] / c(2.0));
        let u3 = c(p.l * 3.0f64.sqrt() / 2.0) * (-u[0] + u[2] + u[3] - u[5]);
        let u4 = c(p.k) * (-u[0] + u[1] - u[2] + u[3] - u[4] + u[5]) - c(p.gamma) * x[11];
        let (phi, th, psi) = (x[3], x[4], x[5]);
        dx[..6].copy_from_slice(&x[6..12]);
        dx[6] = (psi.cos() * th.sin() * phi.cos() + psi.sin() * phi.sin()) * u1 / c(p.m);
        dx[7] = (psi.sin() * th.sin() * phi.cos() - psi.cos() * phi.sin()) * u1 / c(p.m);
        dx[8] = -c(p.g) + phi.cos() * th.cos() * u1 / c(p.m);
        dx[9] = c((p.i_yy - p.i_zz) / p.i_xx) * x[10] * x[11] + u2 / c(p.i_xx);
        dx[10] = c((p.i_zz - p.i_xx) / p.i_yy) * x[9] * x[11] + u3 / c(p.i_yy);
        dx[11] = c((p.i_xx - p.i_yy) / p.i_zz) * x[9] * x[10] + u4 / c(p.i_zz);
    }
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], _w: &[f64]) -> S {
        let hover = self.0.m * G / 6.0;
        let mut acc = self.cost(t, x);
        for ui in u.iter().take(6) {
            let e = *ui - S::from(hover);
            acc = acc + S::from(0.5 * 0.01) * e * e;
        }
        acc
    }
    fn phi<S: Scalar>(&self, t: f64, x: &[S], _w: &[f64]) -> S {
        self.cost(t, x)
    }
    fn z<S: Scalar>(&self, _t: f64, _x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
        z[..6].copy_from_slice(&u[..6]);
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        (i < 6).then(|| Inequality::new(0.144, 6.0, Method::Dummy { weight: 0.1 }))
    }
}

#[test]
fn hexacopter_matches() {
    let derived = hexacopter();
    let oracle = Auto(HexModel(hexacopter()));
    let mut rng = Lcg(2);
    for _ in 0..100 {
        let t = rng.uniform(0.0, 10.0);
        let x: Vec<f64> = (0..12).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let u: Vec<f64> = (0..6).map(|_| rng.uniform(0.2, 5.0)).collect();
        compare(&derived, &oracle, &x, &u, &[], t, &mut rng);
    }
}

/// The mobile robot with two circular obstacles, (x − X)² + (y − Y)² ≥ R², by barriers.
#[derive(Ocp)]
#[ocp(states(px, py, heading), inputs(v, w))]
#[ocp(
    dynamics(px = v * heading.cos(), py = v * heading.sin(), heading = w),
    stage_cost = 0.5 * (10.0 * (px - 0.4 * t).powi(2) + py.powi(2) + 0.01 * heading.powi(2))
        + 0.5 * (0.1 * (v * heading.cos() - 0.4).powi(2) + 0.1 * w.powi(2)),
    terminal_cost = 0.5 * (10.0 * (px - 0.4 * t).powi(2) + py.powi(2) + 0.01 * heading.powi(2)),
    inequality((px - obstacles[0]).powi(2) + (py - obstacles[1]).powi(2), lower = obstacles[2].powi(2), barrier = 0.01),
    inequality((px - obstacles[3]).powi(2) + (py - obstacles[4]).powi(2), lower = obstacles[5].powi(2), barrier = 0.01),
    inequality(v, lower = -1.0, upper = 1.0, dummy = 0.1),
    inequality(w, lower = -1.0, upper = 1.0, dummy = 0.1),
)]
struct MobileRobot {
    obstacles: [f64; 6],
}

struct RobotModel;

impl Model for RobotModel {
    const NX: usize = 3;
    const NU: usize = 2;
    const NI: usize = 4;
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], dx: &mut [S]) {
        dx[0] = u[0] * x[2].cos();
        dx[1] = u[0] * x[2].sin();
        dx[2] = u[1];
    }
    fn l<S: Scalar>(&self, t: f64, x: &[S], u: &[S], w: &[f64]) -> S {
        let e = u[0] * x[2].cos() - S::from(0.4);
        self.phi(t, x, w) + S::from(0.5) * (S::from(0.1) * e * e + S::from(0.1) * u[1] * u[1])
    }
    fn phi<S: Scalar>(&self, t: f64, x: &[S], _w: &[f64]) -> S {
        let e = x[0] - S::from(0.4 * t);
        S::from(0.5) * (S::from(10.0) * e * e + x[1] * x[1] + S::from(0.01) * x[2] * x[2])
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], _w: &[f64], z: &mut [S]) {
        let d = |a: f64, b: f64| {
            (x[0] - S::from(a)) * (x[0] - S::from(a)) + (x[1] - S::from(b)) * (x[1] - S::from(b))
        };
        z[0] = d(1.0, 0.25);
        z[1] = d(2.0, -0.25);
        z[2] = u[0];
        z[3] = u[1];
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        match i {
            0 | 1 => Some(Inequality::at_least(0.25, Method::Barrier { weight: 0.01 })),
            2 | 3 => Some(Inequality::new(-1.0, 1.0, Method::Dummy { weight: 0.1 })),
            _ => None,
        }
    }
}

/// The derived mobile robot with barrier obstacles, at the benchmark's obstacles.
fn barrier_robot() -> MobileRobot {
    MobileRobot {
        obstacles: [1.0, 0.25, 0.5, 2.0, -0.25, 0.5],
    }
}

#[test]
fn mobile_robot_matches() {
    let derived = barrier_robot();
    let oracle = Auto(RobotModel);
    let mut rng = Lcg(3);
    for _ in 0..200 {
        let t = rng.uniform(0.0, 10.0);
        let x = [
            rng.uniform(-1.0, 4.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-3.0, 3.0),
        ];
        let u = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        compare(&derived, &oracle, &x, &u, &[], t, &mut rng);
    }
}

#[test]
fn operation_counts_are_reported() {
    for (model, counts) in [
        ("pendulum", <Pendulum as Ocp>::operation_counts()),
        ("hexacopter", <Hexacopter as Ocp>::operation_counts()),
        ("mobile robot", <MobileRobot as Ocp>::operation_counts()),
    ] {
        let get = |n: &str| {
            counts
                .iter()
                .find(|(name, _)| *name == n)
                .map(|c| c.1)
                .unwrap()
        };
        let (f, l, h) = (get("f"), get("stage_cost"), get("h_grad"));
        println!("{model}: f {f}, L {l}, h_grad {h}, f_x {}", get("f_x"));
        // Reverse mode's cheap-gradient bound: the whole gradient of H = L + λᵀf costs a small
        // multiple of evaluating L and f (Baur–Strassen: at most about 4–5×).
        assert!(h <= 4 * (f + l + 3), "{model}: h_grad {h} vs f {f} + L {l}");
    }
}

/// The stage inequalities a derived model declares for each kind of method (the stage loop's
/// constant indices, `Ocp::STAGE_METHODS`), and the ones its `inequality` gives, by index.
fn stage_methods<O: Ocp>(ocp: &O) -> (Option<[Vec<usize>; 3]>, [Vec<usize>; 3]) {
    let of = |is: fn(&Method) -> bool| {
        (0..O::NI)
            .filter(|&i| is(&ocp.inequality(i).unwrap().method))
            .collect::<Vec<_>>()
    };
    let declared =
        O::STAGE_METHODS.map(|m| [m.costs, m.dummies, m.semismooth].map(|list| list.to_vec()));
    let cost = |m: &Method| !m.is_dummy() && !m.is_semismooth();
    (
        declared,
        [of(cost), of(Method::is_dummy), of(Method::is_semismooth)],
    )
}

#[test]
fn stage_methods_are_declared() {
    let robot = barrier_robot();
    let fb_robot = cgmres_examples::problems::mobile_robot::MobileRobot::default();
    let none: [usize; 0] = [];
    for (model, (declared, read), expected) in [
        (
            "pendulum",
            stage_methods(&derived_pendulum()),
            [&none[..], &[], &[]],
        ),
        (
            "hexacopter",
            stage_methods(&hexacopter()),
            [&[], &[0, 1, 2, 3, 4, 5], &[]],
        ),
        (
            "mobile robot, barriers",
            stage_methods(&robot),
            [&[0, 1], &[2, 3], &[]],
        ),
        (
            "mobile robot, semi-smooth",
            stage_methods(&fb_robot),
            [&[], &[2, 3], &[0, 1]],
        ),
        (
            "haptic",
            stage_methods(&cgmres_examples::haptic::model::HapticBarrier::new()),
            [&[0, 1], &[], &[]],
        ),
    ] {
        assert_eq!(
            read,
            expected.map(|l| l.to_vec()),
            "{model}: the fixture changed"
        );
        assert_eq!(declared, Some(read), "{model}");
    }
}

/// The haptic steering model, written generically with the same parameters as
/// `HapticBarrier::new()` in active safety, uncooperative.
struct HapticOracle(cgmres_examples::haptic::model::HapticBarrier);

impl Model for HapticOracle {
    const NX: usize = 8;
    const NU: usize = 2;
    const NI: usize = 2;
    const NW: usize = 7;
    fn signals(&self, t: f64, w: &mut [f64]) {
        cgmres::Ocp::signals(&self.0, t, w)
    }
    fn f<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], w: &[f64], dx: &mut [S]) {
        let p = &self.0;
        let c = |v: f64| S::from(v);
        let tau_t = c(p.k_t) * (x[0] - x[2]);
        dx[0] = x[1];
        dx[1] = (x[4] * (c(w[1]) - x[1]) + x[5] * (c(w[0]) - x[0]) - tau_t) / c(p.j_sw + p.j_h);
        dx[2] = x[3];
        dx[3] = (c(p.rho) * x[6] * (c(w[3]) - c(p.rho) * x[3])
            + c(p.rho) * x[7] * (c(w[2]) - c(p.rho) * x[2])
            + tau_t
            + c(w[4]))
            / c(p.j_s + p.rho * p.rho * p.j_m);
        dx[4] = c(p.alpha_bh) * x[4] + c(p.beta_bh * w[5]);
        dx[5] = c(p.alpha_kh) * x[5] + c(p.beta_kh * w[6]);
        dx[6] = c(p.alpha_ba) * x[6] + c(p.beta_ba) * u[0];
        dx[7] = c(p.alpha_ka) * x[7] + c(p.beta_ka) * u[1];
    }
    fn l<S: Scalar>(&self, _t: f64, x: &[S], u: &[S], w: &[f64]) -> S {
        let p = &self.0;
        let c = |v: f64| S::from(v);
        let (eh, ea) = (c(w[0]) - x[2], c(w[2]) - x[2]);
        let tau_t = c(p.k_t) * (x[0] - x[2]);
        c(p.w1) * eh * eh
            + c(p.w2) * ea * ea
            + c(p.w3) * tau_t * tau_t
            + c(0.5 * p.r) * (u[0] * u[0] + u[1] * u[1])
    }
    /// Δτ·ℓ(x_N) without the input penalty: the whole horizon costed.
    fn phi<S: Scalar>(&self, _t: f64, x: &[S], w: &[f64]) -> S {
        let p = &self.0;
        let c = |v: f64| S::from(v);
        let (eh, ea) = (c(w[0]) - x[2], c(w[2]) - x[2]);
        let tau_t = c(p.k_t) * (x[0] - x[2]);
        c(p.terminal_weight) * (c(p.w1) * eh * eh + c(p.w2) * ea * ea + c(p.w3) * tau_t * tau_t)
    }
    fn z<S: Scalar>(&self, _t: f64, x: &[S], _u: &[S], _w: &[f64], z: &mut [S]) {
        z[0] = x[6];
        z[1] = x[7];
    }
    fn inequality(&self, i: usize) -> Option<Inequality> {
        cgmres::Ocp::inequality(&self.0, i)
    }
}

#[test]
fn haptic_matches() {
    use cgmres_examples::haptic::model::{Cooperation, HapticBarrier, HapticModel, Mode};
    let mut derived = HapticBarrier::new();
    derived.set_mode(Mode::ActiveSafety, Cooperation::Uncooperative);
    let oracle = Auto(HapticOracle(derived.clone()));
    let mut rng = Lcg(4);
    for _ in 0..200 {
        let t = rng.uniform(0.0, 15.0);
        let mut w = [0.0; 7];
        derived.signals(t, &mut w);
        let x: Vec<f64> = (0..8)
            .map(|i| {
                if i >= 4 {
                    rng.uniform(0.05, 1.5)
                } else {
                    rng.uniform(-1.0, 1.0)
                }
            })
            .collect();
        let u = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        compare(&derived, &oracle, &x, &u, &w, t, &mut rng);
    }
}
