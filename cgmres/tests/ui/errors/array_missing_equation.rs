use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(const N = 3, states(x[N]), inputs(u))]
#[ocp(dynamics(x[i] = u - x[i] for i in 0..N - 1), stage_cost = u * u)]
struct Problem {}

fn main() {}
