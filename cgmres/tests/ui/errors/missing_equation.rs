use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x, v), inputs(u), dynamics(x = v), stage_cost = x * x + u * u)]
struct Problem {}

fn main() {}
