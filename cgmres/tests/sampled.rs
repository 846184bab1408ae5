//! A reference given as samples: `Sampled` interpolates them, a field marked `#[ocp(skip)]`
//! holds it (any type), and the problem's `signal_fn` reads it over the horizon.

use cgmres::{Error, Horizon, InitSettings, MultipleShooting, Ocp, Sampled, Settings, Solver};

#[test]
fn samples_interpolate_linearly_and_hold_at_the_ends() {
    let s = Sampled::new(vec![0.0, 1.0, 3.0], vec![0.0, 10.0, 2.0, 20.0, 6.0, 0.0], 2).unwrap();
    let mut w = [0.0; 2];
    for (t, want) in [
        (-1.0, [0.0, 10.0]),
        (0.0, [0.0, 10.0]),
        (0.5, [1.0, 15.0]),
        (1.0, [2.0, 20.0]),
        (2.0, [4.0, 10.0]),
        (3.0, [6.0, 0.0]),
        (9.0, [6.0, 0.0]),
    ] {
        s.at(t, &mut w);
        assert_eq!(w, want, "t = {t}");
    }
    s.at(f64::NAN, &mut w);
    assert_eq!(w, [0.0, 10.0]);
}

#[test]
fn malformed_samples_are_errors() {
    let bad = [
        Sampled::new(vec![], vec![], 1),
        Sampled::new(vec![0.0, 0.0], vec![1.0, 2.0], 1),
        Sampled::new(vec![1.0, 0.0], vec![1.0, 2.0], 1),
        Sampled::new(vec![0.0, f64::NAN], vec![1.0, 2.0], 1),
        Sampled::new(vec![0.0, 1.0], vec![1.0, f64::INFINITY], 1),
        Sampled::new(vec![0.0, 1.0], vec![1.0], 1),
    ];
    for (k, r) in bad.into_iter().enumerate() {
        assert!(
            matches!(r, Err(Error::InvalidSamples(_) | Error::Dimension { .. })),
            "case {k}: {r:?}"
        );
    }
}

/// A double integrator following a position reference.
macro_rules! follower {
    ($name:ident, $($field:tt)*) => {
        #[derive(Ocp, Clone)]
        #[ocp(states(p, v), inputs(a), signals(p_ref), signal_fn = reference_at)]
        #[ocp(
            dynamics(p = v, v = a),
            stage_cost = 0.5 * (20.0 * (p - p_ref).powi(2) + v.powi(2) + 0.01 * a.powi(2)),
            terminal_cost = 0.5 * (20.0 * (p - p_ref).powi(2) + v.powi(2)),
        )]
        struct $name {
            $($field)*
        }
    };
}

follower!(FromSamples, #[ocp(skip)] path: Sampled, #[ocp(skip)] label: String,);
follower!(FromFormula,);

impl FromSamples {
    fn reference_at(&self, t: f64, w: &mut [f64]) {
        self.path.at(t, w);
    }
}

impl FromFormula {
    fn reference_at(&self, t: f64, w: &mut [f64]) {
        w[0] = t.sin();
    }
}

/// The reference as a trajectory `Vec` (sin t sampled every 10 ms, as a planner would give it)
/// and as the formula itself: the two controllers' inputs agree to the interpolation's error
/// (|sin''|·h²/8 ≈ 1.25e-5 in the reference) through a closed loop, and both track.
#[test]
fn a_sampled_trajectory_drives_the_controller_like_its_formula() {
    let times: Vec<f64> = (0..=600).map(|k| k as f64 * 0.01).collect();
    let values: Vec<f64> = times.iter().map(|t| t.sin()).collect();
    let sampled = FromSamples {
        path: Sampled::new(times, values, 1).unwrap(),
        label: "planner".into(),
    };
    assert_eq!(sampled.label, "planner");
    let settings = Settings {
        stages: 20,
        horizon: Horizon::fixed(0.5),
        ..Settings::default()
    };
    let mut a = MultipleShooting::new(sampled, settings).unwrap();
    let mut b = MultipleShooting::new(FromFormula {}, settings).unwrap();
    let x0 = [0.0, 1.0];
    let init = InitSettings::default();
    a.init_dense_newton(0.0, &x0, &[0.0], &init).unwrap();
    b.init_dense_newton(0.0, &x0, &[0.0], &init).unwrap();
    let (mut xa, mut xb) = (x0, x0);
    let (mut gap, mut error) = (0.0f64, 0.0f64);
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        a.update(t, &xa).unwrap();
        b.update(t, &xb).unwrap();
        gap = gap.max((a.input()[0] - b.input()[0]).abs());
        let (ua, ub) = (a.input()[0], b.input()[0]);
        xa = [xa[0] + 1e-3 * xa[1], xa[1] + 1e-3 * ua];
        xb = [xb[0] + 1e-3 * xb[1], xb[1] + 1e-3 * ub];
        if t > 1.0 {
            error = error.max((xa[0] - (t + 1e-3).sin()).abs());
        }
    }
    eprintln!("largest input gap {gap:.1e}, tracking error after 1 s {error:.1e}");
    assert!(gap < 1e-3, "{gap}");
    assert!(error < 0.05, "{error}");
}
