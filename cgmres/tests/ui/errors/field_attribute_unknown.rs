use cgmres::Ocp;

#[derive(Ocp)]
#[ocp(states(x), inputs(u), dynamics(x = u - gain * x), stage_cost = x * x + u * u)]
struct Problem {
    #[ocp(ignore)]
    gain: f64,
}

fn main() {}
