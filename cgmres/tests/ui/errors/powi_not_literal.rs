use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = x.powi(n) + u * u)]
struct Problem {
    n: f64,
}

fn main() {}
