//! One continuation update against the residual evaluations it cannot avoid.
//!
//! Prints, besides criterion's own estimates, the medians of interleaved batches of both and
//! their ratio `update / ((kmax + 3)·F)` (`kmax + 4` with `measure_error_after`).

use std::hint::black_box;
use std::time::Instant;

use cgmres::{Horizon, InitSettings, Integrator, Ocp, Settings, SingleShooting};
use cgmres_examples::problems::cartpole::CartPole;
use criterion::{criterion_group, criterion_main, Criterion};

fn cartpole(measure_error_after: bool) -> (SingleShooting<CartPole>, Vec<f64>) {
    let settings = Settings {
        sampling_time: 1e-3,
        zeta: 1000.0,
        fd_step: 1e-6,
        kmax: 10,
        stages: 100,
        horizon: Horizon::growing(2.0, 1.0),
        integrator: Integrator::Euler,
        measure_error_after,
        ..Settings::default()
    };
    let mut solver = SingleShooting::new(CartPole::default(), settings).unwrap();
    let x = vec![0.1, 0.5, 0.0, 0.0];
    solver
        .init_zero_horizon(0.0, &x, &[0.01], &InitSettings::default())
        .unwrap();
    // Let the horizon grow to its full length first.
    for k in 0..3000 {
        solver.update(k as f64 * 1e-3, &x).unwrap();
    }
    (solver, x)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Medians (seconds per call) of interleaved batches of the update and of one residual.
fn side_by_side<O: Ocp>(solver: &mut SingleShooting<O>, x: &[f64]) -> (f64, f64) {
    let dim = solver.layout().dim();
    let u = solver.solution().to_vec();
    let mut f = vec![0.0; dim];
    let (mut upd, mut res) = (Vec::new(), Vec::new());
    let batch = 200;
    let mut t = 3.0;
    for _ in 0..51 {
        let s = Instant::now();
        for _ in 0..batch {
            t += 1e-3;
            black_box(solver.update(t, x).unwrap());
        }
        upd.push(s.elapsed().as_secs_f64() / batch as f64);
        let s = Instant::now();
        for _ in 0..batch {
            solver.evaluate_residual(t, x, &u, &mut f).unwrap();
            black_box(&f);
        }
        res.push(s.elapsed().as_secs_f64() / batch as f64);
    }
    (median(upd), median(res))
}

fn bench(c: &mut Criterion) {
    for after in [false, true] {
        let (mut solver, x) = cartpole(after);
        let name = if after {
            "cartpole_ss_n100_k10_with_error_after"
        } else {
            "cartpole_ss_n100_k10"
        };
        let mut group = c.benchmark_group(name);
        let mut t = 3.0;
        group.bench_function("update", |b| {
            b.iter(|| {
                t += 1e-3;
                black_box(solver.update(t, &x).unwrap())
            })
        });
        let u = solver.solution().to_vec();
        let mut f = vec![0.0; solver.layout().dim()];
        group.bench_function("residual", |b| {
            b.iter(|| {
                solver.evaluate_residual(t, &x, &u, &mut f).unwrap();
                black_box(f[0])
            })
        });
        group.finish();
        let (upd, res) = side_by_side(&mut solver, &x);
        let evals = 10.0 + 3.0 + if after { 1.0 } else { 0.0 };
        println!(
            "{name}: median update {:.2} µs, residual {:.3} µs, update / ({evals}·F) = {:.3}",
            upd * 1e6,
            res * 1e6,
            upd / (evals * res)
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
