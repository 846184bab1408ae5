use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x, y), inputs(u), dynamics(x = y.foo(), z = u), stage_cost = w + u.powi(1.5))]
struct Problem {}

fn main() {}
