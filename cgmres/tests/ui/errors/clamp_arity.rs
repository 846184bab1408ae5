use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u.clamp(1.0) - x), stage_cost = x * x + u * u)]
struct Problem {}

fn main() {}
