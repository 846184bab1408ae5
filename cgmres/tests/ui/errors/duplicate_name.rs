use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x, u), inputs(u), dynamics(x = u, u = x), stage_cost = x * x)]
struct Problem {}

fn main() {}
