//! `update` allocates nothing after construction: counted by a global allocator.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use cgmres::{
    Horizon, InitSettings, Integrator, MultipleShooting, Ocp, Settings, SingleShooting, Solver,
};
use cgmres_dual::Auto;
use cgmres_examples::problems::cartpole::CartPole;
use common::Rich;

/// Counts the allocations of the threads that opted in (the test harness runs tests, and
/// allocates, on other threads at the same time).
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn note() {
    if COUNTED.with(|c| c.get()) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations this thread makes while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    COUNTED.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(false));
    after - before
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by 200 updates (and by one failing update) of both solvers after
/// initialisation; the multiple-shooting one also measures the error after each update.
fn count<O: Ocp + Clone>(ocp: O, settings: Settings, x: &[f64], guess: &[f64]) -> usize {
    let init = InitSettings::default();
    let mut single = SingleShooting::new(ocp.clone(), settings).unwrap();
    single.init_dense_newton(0.0, x, guess, &init).unwrap();
    let settings = Settings {
        measure_error_after: true,
        ..settings
    };
    let mut multiple = MultipleShooting::new(ocp.clone(), settings).unwrap();
    multiple.init_dense_newton(0.0, x, guess, &init).unwrap();
    let mut closed = MultipleShooting::new(ocp, settings).unwrap();
    closed.set_dummies(cgmres::Dummies::ClosedForm);
    closed.init_dense_newton(0.0, x, guess, &init).unwrap();
    updates(&mut single, x) + updates(&mut multiple, x) + updates(&mut closed, x)
}

fn updates<S: Solver>(solver: &mut S, x: &[f64]) -> usize {
    let mut bad = x.to_vec();
    bad[0] = f64::NAN;
    allocations_in(|| {
        for k in 0..200 {
            let info = solver.update(k as f64 * 1e-3, x).unwrap();
            assert!(info.error_before.is_finite());
        }
        assert!(solver.update(0.2, &bad).is_err());
    })
}

#[test]
fn update_allocates_nothing() {
    let euler = Settings {
        stages: 50,
        horizon: Horizon::growing(2.0, 1.0),
        ..Settings::default()
    };
    assert_eq!(count(CartPole::default(), euler, &[0.0; 4], &[0.01]), 0);
    let rk4 = Settings {
        stages: 10,
        horizon: Horizon::fixed(0.5),
        integrator: Integrator::Rk4 { substeps: 2 },
        ..Settings::default()
    };
    assert_eq!(
        count(Auto(Rich::default()), rk4, &[0.3, -0.2, 0.1], &[0.1, 0.1]),
        0
    );
    // Derived code, signals, RK4 and barriers (with their fraction-to-the-boundary check).
    let ctl = cgmres_examples::haptic::scenario::Controller::default();
    let x = [0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.5, 1.0];
    assert_eq!(
        count(
            cgmres_examples::haptic::model::HapticBarrier::new(),
            ctl.settings(),
            &x,
            &[0.0, 0.0]
        ),
        0
    );
    // Derived code with time values (the hexacopter's moving reference), Euler's cached pair
    // and six dummy bounds.
    let hexacopter = Settings {
        stages: 20,
        horizon: Horizon::growing(1.0, 1.0),
        ..Settings::default()
    };
    assert_eq!(
        count(
            cgmres_examples::problems::hexacopter::hexacopter(),
            hexacopter,
            &[0.0; 12],
            &[1.44 * 9.80665 / 6.0; 6]
        ),
        0
    );
}

#[test]
fn the_counter_sees_allocations() {
    let n = allocations_in(|| drop(std::hint::black_box(vec![1.0f64; 16])));
    assert_eq!(n, 1);
}
