use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x[2]), inputs(u))]
#[ocp(dynamics(x[0] = x[1], x[1] = u), stage_cost = x[k].powi(2) + u * u)]
struct Problem {}

fn main() {}
