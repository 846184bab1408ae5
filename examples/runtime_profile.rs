use cgmres::runtime::{Backend, Model};
use cgmres::{Ocp, SingleShooting, Solver, InitSettings};
fn main() {
    let cp = cgmres_embedded::CartPole::new();
    let mut m = Model::from_text_with(&cgmres_examples::problems::text::cartpole(), Backend::Jit).unwrap();
    let mut p = vec![0.0; cp.dims().np];
    cp.parameters(&mut p);
    m.set_parameters(&p);
    let s = cgmres_embedded::settings();
    let mut solver = SingleShooting::new(m, s).unwrap();
    let x = [0.0, 0.3, 0.0, 0.0];
    solver.init_zero_horizon(0.0, &x, &[0.0], &InitSettings::default()).unwrap();
    for k in 0..20000 { solver.update(k as f64 * 1e-3, &x).unwrap(); }
}
