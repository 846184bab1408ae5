use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = -k * x + v), stage_cost = x * x + u * u)]
struct Problem {
    k: f64,
}

fn main() {}
