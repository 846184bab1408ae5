//! How the update grows with the state dimension: the chain of masses at M = 3 … 10
//! (nx = 6M − 9), single and multiple shooting, beside one evaluation of F, with the exponents
//! of a least-squares fit of log(time) against log(nx); and the update against kmax at M = 10.
//! Each chain hangs at rest (`problems::chain::rest_state`), its controller at its own settings
//! (N = 20, kmax = 10, RK4 stages), `measure_error_after` off. (`cargo test --benches` runs
//! every case once, briefly.)

use std::hint::black_box;
use std::time::Instant;

use cgmres::{InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};
use cgmres_examples::problems::chain::{
    rest_state, settings, Chain10, Chain3, Chain4, Chain5, Chain6, Chain7, Chain8, Chain9,
};
use criterion::{criterion_group, criterion_main, Criterion};

fn measuring() -> bool {
    std::env::args().any(|a| a == "--bench")
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Median seconds per call of `f` over interleaved batches.
fn timed(mut f: impl FnMut()) -> f64 {
    let (batches, batch) = if measuring() { (21, 50) } else { (2, 2) };
    median(
        (0..batches)
            .map(|_| {
                let s = Instant::now();
                for _ in 0..batch {
                    f();
                }
                s.elapsed().as_secs_f64() / batch as f64
            })
            .collect(),
    )
}

/// (nx, single-shooting update, multiple-shooting update, F), seconds.
fn case<O: Ocp + Clone>(model: O, s: Settings) -> (usize, f64, f64, f64) {
    let x = rest_state(&model);
    let s = Settings {
        measure_error_after: false,
        ..s
    };
    let init = InitSettings::default();
    let mut ss = SingleShooting::new(model.clone(), s).unwrap();
    ss.init_dense_newton(0.0, &x, &[0.0; 3], &init).unwrap();
    let mut ms = MultipleShooting::new(model, s).unwrap();
    ms.init_dense_newton(0.0, &x, &[0.0; 3], &init).unwrap();
    let mut reference = ss.clone();
    let u = reference.solution().to_vec();
    let mut f = vec![0.0; u.len()];
    let dt = s.sampling_time;
    let (mut ts, mut tm) = (0.0, 0.0);
    // Interleaved: one batch of each in turn.
    let mut upd_s = Vec::new();
    let mut upd_m = Vec::new();
    let mut res = Vec::new();
    for _ in 0..if measuring() { 5 } else { 1 } {
        upd_s.push(timed(|| {
            ts += dt;
            black_box(ss.update(ts, &x).unwrap());
        }));
        upd_m.push(timed(|| {
            tm += dt;
            black_box(ms.update(tm, &x).unwrap());
        }));
        res.push(timed(|| {
            reference.evaluate_residual(0.0, &x, &u, &mut f).unwrap();
            black_box(&f);
        }));
    }
    (O::NX, median(upd_s), median(upd_m), median(res))
}

/// The slope of log(y) against log(x), least squares.
fn exponent(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

fn scaling(c: &mut Criterion) {
    let s = settings();
    // A first case warms the machine up (its timing is discarded).
    black_box(case(Chain3::default(), s));
    let rows = [
        case(Chain3::default(), s),
        case(Chain4::default(), s),
        case(Chain5::default(), s),
        case(Chain6::default(), s),
        case(Chain7::default(), s),
        case(Chain8::default(), s),
        case(Chain9::default(), s),
        case(Chain10::default(), s),
    ];
    println!("chain of masses, N = 20, kmax = 10, RK4: median µs per call");
    println!("   M   nx   single   multiple        F   single/(12·F)   multiple/(12·F)");
    for (k, (nx, us, um, f)) in rows.iter().enumerate() {
        println!(
            "  {:2}  {nx:3}  {:7.1}  {:9.1}  {:7.2}  {:14.3}  {:16.3}",
            k + 3,
            us * 1e6,
            um * 1e6,
            f * 1e6,
            us / (12.0 * f),
            um / (12.0 * f)
        );
    }
    let fit = |pick: fn(&(usize, f64, f64, f64)) -> f64| {
        exponent(
            &rows
                .iter()
                .map(|r| (r.0 as f64, pick(r)))
                .collect::<Vec<_>>(),
        )
    };
    println!(
        "fitted exponent of time against nx (M = 3..10): single shooting {:.2}, multiple shooting {:.2}, F {:.2}",
        fit(|r| r.1),
        fit(|r| r.2),
        fit(|r| r.3)
    );
    println!("chain M = 10: median µs per update against kmax");
    for kmax in [2, 5, 10, 20] {
        let (_, us, um, f) = case(Chain10::default(), Settings { kmax, ..s });
        println!(
            "  kmax {kmax:2}: single {:.1}, multiple {:.1}, F {:.2}, single/((kmax + 2)·F) {:.3}",
            us * 1e6,
            um * 1e6,
            f * 1e6,
            us / ((kmax + 2) as f64 * f)
        );
    }
    let x = rest_state(&Chain10::default());
    let mut ms = MultipleShooting::new(Chain10::default(), s).unwrap();
    ms.init_dense_newton(0.0, &x, &[0.0; 3], &InitSettings::default())
        .unwrap();
    let mut t = 0.0;
    c.bench_function("chain/multiple_shooting_m10", |b| {
        b.iter(|| {
            t += s.sampling_time;
            black_box(ms.update(t, &x).unwrap())
        })
    });
}

criterion_group!(benches, scaling);
criterion_main!(benches);
