//! Models given as text at run time (`cgmres::runtime::Model`) against the same models derived
//! at compile time: the update of each, side by side in one run (interleaved batches of the
//! derived, the compiled and the interpreted model's update, each from the same warmed-up
//! solution), and the time to read and compile each model.
//!
//! Prints the medians and minima of the batches and the ratios to the derived update.
//! (`cargo test --benches` runs every case once, briefly.)

use std::hint::black_box;
use std::time::Instant;

use cgmres::runtime::{Backend, Model};
use cgmres::{InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};
use cgmres_embedded::CartPole;
use cgmres_examples::problems::hexacopter;
use cgmres_examples::problems::text;
use criterion::{criterion_group, criterion_main, Criterion};

/// Whether criterion is measuring (`cargo bench`) rather than smoke-testing (`cargo test`).
fn measuring() -> bool {
    std::env::args().any(|a| a == "--bench")
}

/// `text` read by `backend`, with the parameters of `derived`.
fn twin<O: Ocp>(text: &str, backend: Backend, derived: &O) -> Model {
    let mut model = Model::from_text_with(text, backend).expect("the model reads");
    let mut p = vec![0.0; derived.dims().np];
    derived.parameters(&mut p);
    model.set_parameters(&p);
    model
}

/// A solver initialised at x and warmed up by `warmup` updates (a growing horizon has grown).
fn warmed<S: Solver>(mut solver: S, x: &[f64], warmup: usize) -> S {
    let nu = solver.ocp().dims().nu;
    solver
        .init_zero_horizon(0.0, x, &vec![0.0; nu], &InitSettings::default())
        .expect("initialised");
    let dt = solver.settings().sampling_time;
    for k in 0..warmup {
        solver.update(k as f64 * dt, x).expect("updated");
    }
    solver
}

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    (v[v.len() / 2], v[0])
}

/// Interleaved batches of each solver's update at x; prints each one's median and minimum and
/// its ratios to the first's.
fn side_by_side(name: &str, solvers: &mut [(&str, &mut dyn FnMut(f64))], dt: f64, t0: f64) {
    let (batches, batch) = if measuring() { (41, 100) } else { (2, 2) };
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); solvers.len()];
    let mut t = t0;
    for _ in 0..batches {
        for (k, (_, update)) in solvers.iter_mut().enumerate() {
            let s = Instant::now();
            let mut tk = t;
            for _ in 0..batch {
                tk += dt;
                update(tk);
            }
            times[k].push(s.elapsed().as_secs_f64() / batch as f64);
        }
        t += batch as f64 * dt;
    }
    let all: Vec<(f64, f64)> = times.into_iter().map(stats).collect();
    for ((label, _), (median, min)) in solvers.iter().zip(&all) {
        println!(
            "{name} {label}: median {:.2} µs ({:.3}× derived), min {:.2} µs ({:.3}×)",
            median * 1e6,
            median / all[0].0,
            min * 1e6,
            min / all[0].1
        );
    }
}

/// The derived, compiled and interpreted models' updates, one solver type.
fn three<S: Solver, T: Solver, D: Ocp>(
    name: &str,
    new: impl Fn(Model) -> S,
    derived: T,
    text: &str,
    model: &D,
    x: &[f64],
    warmup: usize,
) {
    let dt = derived.settings().sampling_time;
    let t0 = warmup as f64 * dt;
    let mut d = warmed(derived, x, warmup);
    let mut j = warmed(new(twin(text, Backend::Jit, model)), x, warmup);
    let mut i = warmed(new(twin(text, Backend::Interpreter, model)), x, warmup);
    side_by_side(
        name,
        &mut [
            ("derived", &mut |t| {
                black_box(d.update(t, x).unwrap());
            }),
            ("jit", &mut |t| {
                black_box(j.update(t, x).unwrap());
            }),
            ("interpreter", &mut |t| {
                black_box(i.update(t, x).unwrap());
            }),
        ],
        dt,
        t0,
    );
}

fn updates(c: &mut Criterion) {
    let cartpole = CartPole::new();
    let s: Settings = cgmres_embedded::settings();
    let x = [0.0, 0.3, 0.0, 0.0];
    let text = text::cartpole();
    three(
        "cart-pole SS",
        |m| SingleShooting::new(m, s).unwrap(),
        SingleShooting::new(cartpole.clone(), s).unwrap(),
        &text,
        &cartpole,
        &x,
        100,
    );
    three(
        "cart-pole MS",
        |m| MultipleShooting::new(m, s).unwrap(),
        MultipleShooting::new(cartpole.clone(), s).unwrap(),
        &text,
        &cartpole,
        &x,
        100,
    );
    let hexa = hexacopter::hexacopter();
    let s = hexacopter::example_settings();
    let x = [0.0; 12];
    let text = text::hexacopter();
    three(
        "hexacopter MS",
        |m| MultipleShooting::new(m, s).unwrap(),
        MultipleShooting::new(hexa.clone(), s).unwrap(),
        &text,
        &hexa,
        &x,
        100,
    );
    // One criterion estimate, of the compiled cart-pole's update.
    let s = cgmres_embedded::settings();
    let x = [0.0, 0.3, 0.0, 0.0];
    let mut j = warmed(
        SingleShooting::new(twin(&text::cartpole(), Backend::Jit, &cartpole), s).unwrap(),
        &x,
        100,
    );
    let mut t = 0.1;
    c.bench_function("runtime/cartpole_ss_jit_update", |b| {
        b.iter(|| {
            t += 1e-3;
            black_box(j.update(t, &x).unwrap())
        })
    });
}

/// The time to read, analyse and compile each model (medians and minima of repeated builds).
fn compile(_c: &mut Criterion) {
    let runs = if measuring() { 11 } else { 1 };
    let models = [
        ("cart-pole", text::cartpole()),
        ("hexacopter", text::hexacopter()),
        ("mobile robot", text::mobile_robot()),
        ("chain of 10 masses", text::chain(10)),
    ];
    for (name, text) in &models {
        for backend in [Backend::Interpreter, Backend::Jit] {
            let times: Vec<f64> = (0..runs)
                .map(|_| {
                    let s = Instant::now();
                    black_box(Model::from_text_with(text, backend).unwrap());
                    s.elapsed().as_secs_f64()
                })
                .collect();
            let (median, min) = stats(times);
            println!(
                "build {name} ({backend:?}): median {:.1} ms, min {:.1} ms",
                median * 1e3,
                min * 1e3
            );
        }
    }
}

criterion_group!(benches, updates, compile);
criterion_main!(benches);
