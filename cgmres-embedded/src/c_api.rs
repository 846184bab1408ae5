//! The controller as C functions, with the panic handler and the heap a static library without
//! `std` must bring (feature `staticlib`). The C side owns one opaque controller:
//!
//! ```c
//! void *c = cgmres_cartpole_new();            /* NULL when it could not be built */
//! int ok = cgmres_cartpole_start(c, 0.0, x);  /* 0 on success */
//! double u;
//! ok = cgmres_cartpole_update(c, t, x, &u);   /* 0 on success, u the force to apply */
//! ```

use alloc::boxed::Box;
use core::sync::atomic::{AtomicBool, Ordering};

use linked_list_allocator::LockedHeap;

use crate::Controller;

/// Bytes of heap: the solver's buffers and the initialiser's temporaries (`size.sh` prints what
/// the controller holds after starting).
const HEAP_BYTES: usize = 256 * 1024;

#[global_allocator]
static ALLOCATOR: LockedHeap = LockedHeap::empty();

/// The heap's memory, handed to the allocator once.
static mut HEAP: [u8; HEAP_BYTES] = [0; HEAP_BYTES];
static HEAP_READY: AtomicBool = AtomicBool::new(false);

/// Halts: the library reports every failure as an error value; a panic would be a bug.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// The unwinding personality the host's prebuilt `alloc` refers to. Built with panic = abort,
/// nothing unwinds and this is never called; targets built for bare metal (`thumbv7em-none-*`)
/// do not refer to it at all.
#[no_mangle]
extern "C" fn rust_eh_personality() {}

/// Builds the controller (its only allocations); NULL if it could not be built.
#[no_mangle]
pub extern "C" fn cgmres_cartpole_new() -> *mut Controller {
    if !HEAP_READY.swap(true, Ordering::AcqRel) {
        // SAFETY: runs once, before any allocation; the buffer is used by nothing else.
        unsafe {
            ALLOCATOR
                .lock()
                .init(core::ptr::addr_of_mut!(HEAP).cast(), HEAP_BYTES)
        };
    }
    match Controller::new() {
        Ok(c) => Box::into_raw(Box::new(c)),
        Err(_) => core::ptr::null_mut(),
    }
}

/// Bytes of the heap in use.
#[no_mangle]
pub extern "C" fn cgmres_heap_used() -> usize {
    ALLOCATOR.lock().used()
}

/// Starts the controller at time `t` and state `x` (4 values); 0 on success, 1 on an error,
/// 2 when it did not converge, −1 for a null pointer.
///
/// # Safety
/// `c` comes from [`cgmres_cartpole_new`]; `x` points at 4 doubles.
#[no_mangle]
pub unsafe extern "C" fn cgmres_cartpole_start(c: *mut Controller, t: f64, x: *const f64) -> i32 {
    let (Some(c), false) = (c.as_mut(), x.is_null()) else {
        return -1;
    };
    match c.start(t, &*x.cast::<[f64; 4]>()) {
        Ok(info) if info.converged => 0,
        Ok(_) => 2,
        Err(_) => 1,
    }
}

/// One update at time `t` and state `x` (4 values); writes the force to `u`. 0 on success,
/// 1 on an error (the controller keeps its solution), −1 for a null pointer.
///
/// # Safety
/// `c` comes from [`cgmres_cartpole_new`]; `x` points at 4 doubles, `u` at one.
#[no_mangle]
pub unsafe extern "C" fn cgmres_cartpole_update(
    c: *mut Controller,
    t: f64,
    x: *const f64,
    u: *mut f64,
) -> i32 {
    let (Some(c), false, false) = (c.as_mut(), x.is_null(), u.is_null()) else {
        return -1;
    };
    match c.update(t, &*x.cast::<[f64; 4]>()) {
        Ok(force) => {
            *u = force;
            0
        }
        Err(_) => 1,
    }
}
