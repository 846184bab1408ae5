//! The no-std controller's update against the same controller with `std`: one criterion case,
//! named after the build. Run it both ways and compare the medians:
//!
//! ```text
//! cargo bench -p cgmres-embedded                  # cgmres without std
//! cargo bench -p cgmres-embedded --features std   # cgmres with std
//! ```
//!
//! Each timed update is one of the swing-up's closed loop (the model as the plant, four Euler
//! substeps per 1 ms sample), restarted untimed every 2 s.

use std::hint::black_box;
use std::time::{Duration, Instant};

use cgmres::{Ocp, Solver};
use cgmres_embedded::Controller;
use criterion::{criterion_group, criterion_main, Criterion};

const DT: f64 = 1e-3;
const STEPS: usize = 2000;

/// The plant: the model's own dynamics, four Euler substeps of Δt/4.
fn plant(c: &Controller, x: &mut [f64; 4], u: f64) {
    let mut dx = [0.0; 4];
    for _ in 0..4 {
        c.solver().ocp().f(0.0, x, &[u], &[], &mut dx);
        for (xi, di) in x.iter_mut().zip(&dx) {
            *xi += 0.25 * DT * di;
        }
    }
}

fn update(c: &mut Criterion) {
    let name = if cfg!(feature = "std") {
        "cartpole update (cgmres with std)"
    } else {
        "cartpole update (cgmres no_std)"
    };
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut ctl = Controller::new().expect("the controller builds");
            let (mut x, mut k) = ([0.0; 4], STEPS);
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                if k == STEPS {
                    x = [0.0; 4];
                    ctl.start(0.0, &x)
                        .expect("the zero-horizon problem is solved");
                    k = 0;
                }
                let s = Instant::now();
                let u = black_box(ctl.update(k as f64 * DT, black_box(&x)));
                total += s.elapsed();
                plant(&ctl, &mut x, u.unwrap_or(0.0));
                k += 1;
            }
            total
        })
    });
}

criterion_group!(benches, update);
criterion_main!(benches);
