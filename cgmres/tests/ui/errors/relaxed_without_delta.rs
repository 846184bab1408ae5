use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = u.powi(2),
      inequality(x, lower = -1.0, relaxed = 0.01))]
struct Problem {}

fn main() {}
