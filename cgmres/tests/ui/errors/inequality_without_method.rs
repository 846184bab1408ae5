use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = x * x + u * u)]
#[ocp(inequality(u, lower = -1.0))]
struct Problem {}

fn main() {}
