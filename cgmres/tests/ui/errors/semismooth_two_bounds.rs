use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = x * x + u * u)]
#[ocp(inequality(x, lower = -1.0, upper = 1.0, semismooth = 0.01))]
struct Problem {}

fn main() {}
