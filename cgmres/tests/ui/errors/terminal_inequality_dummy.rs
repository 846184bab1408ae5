use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = u.powi(2),
      terminal_inequality(x, upper = 1.0, dummy = 0.1))]
struct Problem {}

fn main() {}
