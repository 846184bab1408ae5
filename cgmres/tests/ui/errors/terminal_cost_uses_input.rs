use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = x * x, terminal_cost = x * u)]
struct Problem {}

fn main() {}
