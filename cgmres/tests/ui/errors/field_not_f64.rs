use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = steps * u), stage_cost = x * x + u * u)]
struct Problem {
    steps: usize,
}

fn main() {}
