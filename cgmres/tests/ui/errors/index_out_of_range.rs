use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u), stage_cost = q[2] * x * x + u * u)]
struct Problem {
    q: [f64; 2],
}

fn main() {}
