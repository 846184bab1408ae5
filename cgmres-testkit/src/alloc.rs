//! An allocator that counts the allocations of the threads that opt in, to prove that a code
//! path allocates nothing. Install it in a test crate:
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: cgmres_testkit::alloc::Counting = cgmres_testkit::alloc::Counting;
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use cgmres::{InitSettings, MultipleShooting, Ocp, Settings, SingleShooting, Solver};

/// Counts the allocations of the threads that opted in, each thread its own count (the test
/// harness runs tests, and allocates, on other threads at the same time: a shared count would
/// see another test's allocations).
pub struct Counting;

thread_local! {
    static COUNTED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    if COUNTED.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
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
pub fn allocations_in(f: impl FnOnce()) -> usize {
    COUNTED.with(|c| c.set(true));
    let before = ALLOCATIONS.with(Cell::get);
    f();
    let after = ALLOCATIONS.with(Cell::get);
    COUNTED.with(|c| c.set(false));
    after - before
}

/// Allocations made by 200 updates (and by one failing update, at a NaN state) of single
/// shooting and of multiple shooting with the dummies as unknowns and in closed form, after a
/// dense-Newton start from (0, x, guess); multiple shooting also measures the error after each
/// update. Needs [`Counting`] installed as the global allocator.
pub fn update_allocations<O: Ocp + Clone>(
    ocp: O,
    settings: Settings,
    x: &[f64],
    guess: &[f64],
) -> usize {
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
