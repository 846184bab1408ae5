use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = x * x, horizon = 2.0)]
struct Problem {}

fn main() {}
