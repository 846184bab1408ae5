//! The stress suite's models move the same plants as the standard problems: for every way of
//! bounding, the dynamics equal those of the embedded cart-pole and of the BENCH_PROBLEMS
//! hexacopter at random states and inputs, and their physical parameters are the standard
//! problems'.

use cgmres::Ocp;
use cgmres_embedded::CartPole;
use cgmres_examples::problems::hexacopter::hexacopter;
use cgmres_examples::stress::models::{
    CartPoleBarrier, CartPoleDummy, CartPoleRelaxed, CartPoleSemiSmooth, CartPoleSoft,
    HexacopterBarrier, HexacopterDummy, HexacopterRelaxed, HexacopterSemiSmooth, HexacopterSoft,
};
use proptest::prelude::*;

/// `a`'s and `b`'s f at (t, x, u), each with its own signals, agree to 1e-13 relative.
fn same_dynamics<A: Ocp, B: Ocp>(a: &A, b: &B, t: f64, x: &[f64], u: &[f64]) {
    let (da, db) = (a.dims(), b.dims());
    assert_eq!((da.nx, da.nu), (db.nx, db.nu));
    let (mut wa, mut wb) = (vec![0.0; da.nw], vec![0.0; db.nw]);
    a.signals(t, &mut wa);
    b.signals(t, &mut wb);
    let (mut fa, mut fb) = (vec![0.0; da.nx], vec![0.0; db.nx]);
    a.f(t, x, u, &wa, &mut fa);
    b.f(t, x, u, &wb, &mut fb);
    for (i, (p, q)) in fa.iter().zip(&fb).enumerate() {
        assert!(
            (p - q).abs() <= 1e-13 * (1.0 + q.abs()),
            "row {i}: {p} against {q}"
        );
    }
}

proptest! {
    #[test]
    fn the_stress_cart_poles_move_as_the_embedded_one(
        x in prop::array::uniform4(-4.0f64..4.0),
        u in -20.0f64..20.0,
    ) {
        let reference = CartPole::new();
        let u = [u];
        same_dynamics(&CartPoleDummy::default(), &reference, 0.0, &x, &u);
        same_dynamics(&CartPoleBarrier::default(), &reference, 0.0, &x, &u);
        same_dynamics(&CartPoleRelaxed::default(), &reference, 0.0, &x, &u);
        same_dynamics(&CartPoleSemiSmooth::default(), &reference, 0.0, &x, &u);
        same_dynamics(&CartPoleSoft::default(), &reference, 0.0, &x, &u);
    }

    #[test]
    fn the_stress_hexacopters_move_as_the_standard_one(
        x in prop::array::uniform12(-2.0f64..2.0),
        u in prop::array::uniform6(0.0f64..6.0),
        t in 0.0f64..10.0,
    ) {
        let reference = hexacopter();
        same_dynamics(&HexacopterDummy::default(), &reference, t, &x, &u);
        same_dynamics(&HexacopterBarrier::default(), &reference, t, &x, &u);
        same_dynamics(&HexacopterRelaxed::default(), &reference, t, &x, &u);
        same_dynamics(&HexacopterSemiSmooth::default(), &reference, t, &x, &u);
        same_dynamics(&HexacopterSoft::default(), &reference, t, &x, &u);
    }
}

/// A mismatched plant (`scale_parameters`, the ±20 % runs) moves as the standard problem with
/// those masses, lengths and inertias scaled.
#[test]
fn a_scaled_plant_is_scaled_alike() {
    use cgmres_examples::stress::models::StressModel;
    let mut stress = CartPoleDummy::default();
    stress.scale_parameters(1.2);
    let mut reference = CartPole::new();
    reference.m_c *= 1.2;
    reference.m_p *= 1.2;
    reference.l *= 1.2;
    same_dynamics(&stress, &reference, 0.0, &[0.1, 2.0, -0.3, 0.5], &[3.0]);
    let mut stress = HexacopterBarrier::default();
    stress.scale_parameters(0.8);
    let mut reference = hexacopter();
    reference.m *= 0.8;
    reference.l *= 0.8;
    reference.i_xx *= 0.8;
    reference.i_yy *= 0.8;
    reference.i_zz *= 0.8;
    let x = [
        0.1, -0.2, 5.0, 0.2, -0.1, 0.3, 0.5, -0.4, 0.1, 0.2, 0.1, -0.3,
    ];
    same_dynamics(
        &stress,
        &reference,
        1.0,
        &x,
        &[1.0, 2.0, 1.5, 1.2, 0.8, 2.2],
    );
}
