use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = u.powi(2),
      terminal_equality(x - u))]
struct Problem {}

fn main() {}
