//! The flagship example: adaptive haptic shared steering control (see `../shared/HAPTIC_SPEC.md`).
//!
//! Not built yet: this program only says so. The solver core and `#[derive(Ocp)]` it needs are in
//! place; the scenarios, figures, CSVs and summary table come next.

fn main() {
    println!(
        "haptic_steering: the flagship scenarios are not implemented yet.\n\
         Meanwhile `cargo test --workspace --release` exercises the solver on LQ problems against \
         Riccati, the cart-pole swing-up, and #[derive(Ocp)] against dual numbers."
    );
}
