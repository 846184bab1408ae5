use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = x.cbrt() + u), stage_cost = x * x + u * u)]
struct Problem {}

fn main() {}
