//! The flagship's problem linearised along its runs, in every mode, solved by C/GMRES and by the
//! Clarabel QP: the same problem, so the same numbers.

use cgmres::qp::{solve_linearised, Discretisation};
use cgmres::{InitSettings, SingleShooting, Solver};

/// The example's own closed loop (its adaptive run; the pair with the baseline is unused here).
#[allow(dead_code)]
#[path = "../examples/haptic_steering/closed_loop.rs"]
mod closed_loop;
use closed_loop::run_adaptive;

#[test]
fn haptic_linearised_in_every_mode_agrees_with_clarabel() {
    use cgmres::{Linearised, Ocp};
    use cgmres_examples::haptic::model::{HapticBarrier, HapticModel};
    use cgmres_examples::haptic::scenario::{Controller, Scenario};
    let ctl = Controller::default();
    for scenario in Scenario::four_modes() {
        let run = run_adaptive(HapticBarrier::new(), &scenario, &ctl).unwrap();
        let p = scenario.phases[0];
        let mut model = HapticBarrier::new();
        model.set_mode(p.mode, p.cooperation);
        // Several states along the manoeuvre, where the gains are well inside their bounds.
        for k in [150, 400, 700, 1000] {
            let (t, x, u) = (run.t[k], run.x[k], run.u[k]);
            let lin = Linearised::new(&model, t, &x, &u);
            let settings = ctl.settings();
            let mut solver = SingleShooting::new(lin.clone(), settings).unwrap();
            let init = InitSettings {
                tolerance: 1e-12,
                ..InitSettings::default()
            };
            let info = solver.init_dense_newton(t, &x, &u, &init).unwrap();
            assert!(info.converged, "{} k={k}: {info:?}", scenario.name);
            // F is linear here: two more Newton steps take it to rounding, so that what is
            // compared is two accurate solutions (the inputs are 1e5 times more sensitive than F).
            let polish = InitSettings {
                tolerance: 1e-300,
                max_iterations: 2,
                ..init
            };
            solver.refine_dense_newton(t, &x, &polish).unwrap();
            let n = settings.stages;
            let nominal: Vec<f64> = (0..n).flat_map(|_| u.to_vec()).collect();
            let qp =
                solve_linearised(&lin, &Discretisation::of(&settings, t), t, &x, &nominal).unwrap();
            let ours: Vec<f64> = (0..n)
                .flat_map(|i| solver.stage_input(i).unwrap().to_vec())
                .collect();
            let gap = ours
                .iter()
                .zip(&qp.u)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            let size = qp.u.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
            let mut fq = vec![0.0; qp.u.len()];
            solver.evaluate_residual(t, &x, &qp.u, &mut fq).unwrap();
            let mut fo = vec![0.0; qp.u.len()];
            let uo = solver.solution().to_vec();
            solver.evaluate_residual(t, &x, &uo, &mut fo).unwrap();
            let nrm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
            let xs = solver.predicted_states().to_vec();
            let xgap = xs
                .iter()
                .zip(&qp.x)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
                / nrm(&qp.x);
            let (rq, ro) = (nrm(&fq), nrm(&fo));
            // Measured (Clarabel at 1e-12 gaps): states within 1.7e-10, inputs within 1.5e-7 (the
            // inputs are 1e5 times more sensitive: the input penalty is 1e-5; the largest gaps
            // sit where the QP's own optimality residual, measured by our F, is largest: 2.8e-12
            // against C/GMRES's 5e-16 where the gap is 1.5e-7). Where the inputs differ by more
            // than 1e-8, the QP is the less optimal of the two by our F.
            let ugap = gap / size;
            eprintln!(
                "{} k={k}: state gap {xgap:.1e}, input gap {ugap:.1e}, F(QP) {rq:.1e}, F(C/GMRES) {ro:.1e}",
                scenario.name
            );
            assert!(xgap <= 2e-9, "{} k={k}: state gap {xgap:e}", scenario.name);
            assert!(
                ugap <= 1e-8 || rq > 100.0 * ro,
                "{} k={k}: input gap {ugap:e} where the QP is as optimal, F(QP) {rq:e}, \
                 F(C/GMRES) {ro:e}",
                scenario.name
            );
            assert!(
                ugap <= 3e-7,
                "{} k={k}: input gap {ugap:e}, F(QP) {rq:e}, F(C/GMRES) {ro:e}",
                scenario.name
            );
            assert_eq!(<Linearised<HapticBarrier> as Ocp>::NX, 8);
        }
    }
}
