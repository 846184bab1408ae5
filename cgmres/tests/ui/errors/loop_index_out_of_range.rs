use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x[3]), inputs(u))]
#[ocp(dynamics(x[i] = x[i + 1] - u for i in 0..3), stage_cost = sum(0..3, |i| x[i].powi(2)) + u * u)]
struct Problem {}

fn main() {}
