use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = (1 / 2) * x + u), stage_cost = x * x + u * u)]
struct Problem {}

fn main() {}
