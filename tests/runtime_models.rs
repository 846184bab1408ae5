//! Models given as text at run time (`cgmres::runtime::Model`) against the same models derived
//! at compile time: the cart-pole, the hexacopter, the mobile robot and the chain of 10 masses,
//! each read from its own `#[derive(Ocp)]` source (one definition), equal the derived code in
//! every `Ocp` and `QuadraticModel` method at random points, and their closed loops equal the
//! derived ones'. So does the flagship's problem, whose signals the application gives.

use cgmres::runtime::{Backend, Model, ModelError};
use cgmres::{Dims, MultipleShooting, Ocp, QuadraticModel, SingleShooting, Solver};
use cgmres_embedded::CartPole;
use cgmres_examples::haptic::model::HapticBarrier;
use cgmres_examples::haptic::scenario::Controller;
use cgmres_examples::problems::chain::{self, Chain10};
use cgmres_examples::problems::hexacopter;
use cgmres_examples::problems::mobile_robot::{self, MobileRobot};
use cgmres_examples::problems::text;
use cgmres_testkit::fixtures::Lcg;

/// `text` read as a model evaluated by `backend`, with the derived model's parameters.
fn twin_by<O: Ocp>(backend: Backend, text: &str, derived: &O) -> Model {
    let mut model = Model::from_text_with(text, backend).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.backend(), backend);
    let mut p = vec![0.0; derived.dims().np];
    derived.parameters(&mut p);
    model.set_parameters(&p);
    assert_eq!(model.nonfinite_parameter(), None);
    model
}

/// [`twin_by`] compiled.
fn runtime_twin<O: Ocp>(text: &str, derived: &O) -> Model {
    twin_by(Backend::Jit, text, derived)
}

fn close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-12 * y.abs().max(1.0),
            "{what}[{i}]: {x} against {y}"
        );
    }
}

/// Every `Ocp` and `QuadraticModel` method of `a` and `b` at random points.
fn same_methods<A: QuadraticModel, B: QuadraticModel>(a: &A, b: &B, scale: f64, seed: u64) {
    let d: Dims = b.dims();
    assert_eq!(a.dims(), d);
    assert_eq!(a.nonfinite_parameter(), b.nonfinite_parameter());
    let mut rng = Lcg(seed);
    let mut vec = |n: usize, s: f64| -> Vec<f64> { (0..n).map(|_| rng.uniform(-s, s)).collect() };
    for i in 0..d.ni {
        assert_eq!(a.inequality(i), b.inequality(i), "inequality {i}");
    }
    for i in 0..d.nti {
        assert_eq!(a.terminal_inequality(i), b.terminal_inequality(i));
    }
    for k in 0..d.nu {
        assert_eq!(a.input_bounds(k), b.input_bounds(k), "input box {k}");
    }
    let (mut pa, mut pb) = (vec![0.0; d.np], vec![0.0; d.np]);
    a.parameters(&mut pa);
    b.parameters(&mut pb);
    assert_eq!(pa, pb);
    for _ in 0..20 {
        let t = vec(1, 2.0)[0].abs();
        let (x, u, w) = (vec(d.nx, scale), vec(d.nu, scale), vec(d.nw, 1.0));
        let (lam, mu) = (vec(d.nx, 1.0), vec(d.nc, 1.0));
        let (vi, vtc, vti) = (vec(d.ni, 1.0), vec(d.ntc, 1.0), vec(d.nti, 1.0));
        // Each method into outputs that start from the same random values (they add).
        let start = |n: usize| -> Vec<f64> { (0..n).map(|k| 0.1 * k as f64 - 0.3).collect() };
        let pair = |n: usize| (start(n), start(n));
        macro_rules! both {
            ($name:literal, |$m:ident, $o:ident| $call:expr, $n:expr) => {{
                let (mut oa, mut ob) = pair($n);
                {
                    let ($m, $o) = (a, &mut oa);
                    $call;
                }
                {
                    let ($m, $o) = (b, &mut ob);
                    $call;
                }
                close(&oa, &ob, $name);
            }};
        }
        macro_rules! both2 {
            ($name:literal, |$m:ident, $o:ident, $p:ident| $call:expr, $n:expr, $k:expr) => {{
                let (mut oa, mut ob) = pair($n);
                let (mut qa, mut qb) = pair($k);
                {
                    let ($m, $o, $p) = (a, &mut oa, &mut qa);
                    $call;
                }
                {
                    let ($m, $o, $p) = (b, &mut ob, &mut qb);
                    $call;
                }
                close(&oa, &ob, $name);
                close(&qa, &qb, $name);
            }};
        }
        both!("f", |m, o| m.f(t, &x, &u, &w, o), d.nx);
        both2!(
            "l_grad",
            |m, o, p| m.l_grad(t, &x, &u, &w, o, p),
            d.nx,
            d.nu
        );
        both!("phi_x", |m, o| m.phi_x(t, &x, &w, o), d.nx);
        both2!(
            "f_vjp",
            |m, o, p| m.f_vjp(t, &x, &u, &w, &lam, o, p),
            d.nx,
            d.nu
        );
        both!("constraints", |m, o| m.constraints(t, &x, &u, &w, o), d.nc);
        both2!(
            "c_vjp",
            |m, o, p| m.c_vjp(t, &x, &u, &w, &mu, o, p),
            d.nx,
            d.nu
        );
        both!(
            "inequalities",
            |m, o| m.inequalities(t, &x, &u, &w, o),
            d.ni
        );
        both2!(
            "inequalities_vjp",
            |m, o, p| m.inequalities_vjp(t, &x, &u, &w, &vi, o, p),
            d.nx,
            d.nu
        );
        both2!(
            "h_grad",
            |m, o, p| m.h_grad(t, &x, &u, &w, &lam, &mu, o, p),
            d.nx,
            d.nu
        );
        both!(
            "terminal_constraints",
            |m, o| m.terminal_constraints(t, &x, &w, o),
            d.ntc
        );
        both!(
            "terminal_constraints_vjp",
            |m, o| m.terminal_constraints_vjp(t, &x, &w, &vtc, o),
            d.nx
        );
        both!(
            "terminal_inequalities",
            |m, o| m.terminal_inequalities(t, &x, &w, o),
            d.nti
        );
        both!(
            "terminal_inequalities_vjp",
            |m, o| m.terminal_inequalities_vjp(t, &x, &w, &vti, o),
            d.nx
        );
        // The cached pair, each with its own time values (the two may keep different ones).
        let (mut ta, mut tb) = (vec![0.0; d.ntime], vec![0.0; d.ntime]);
        a.time_values(t, &w, &mut ta);
        b.time_values(t, &w, &mut tb);
        close(&ta, &tb, "time_values");
        let (mut ca, mut cb) = (vec![0.0; d.ncache], vec![0.0; d.ncache]);
        let (mut fa, mut fb) = (vec![0.0; d.nx], vec![0.0; d.nx]);
        a.f_cached(t, &x, &u, &w, &ta, &mut fa, &mut ca);
        b.f_cached(t, &x, &u, &w, &tb, &mut fb, &mut cb);
        close(&fa, &fb, "f_cached");
        // The Euler step, which a run-time model forms in its own code: x + dt·f bit for bit,
        // with the same cache.
        let dt = 0.037;
        let (mut ea, mut eb) = (vec![0.0; d.nx], vec![0.0; d.nx]);
        let (mut cea, mut ceb) = (vec![0.0; d.ncache], vec![0.0; d.ncache]);
        a.euler_cached(t, &x, &u, &w, &ta, dt, &mut ea, &mut cea);
        b.euler_cached(t, &x, &u, &w, &tb, dt, &mut eb, &mut ceb);
        close(&ea, &eb, "euler_cached");
        for j in 0..d.nx {
            assert_eq!(
                ea[j].to_bits(),
                (x[j] + dt * fa[j]).to_bits(),
                "euler_cached {j}"
            );
        }
        assert_eq!(cea, ca, "euler_cached's cache");
        let (mut ga, mut gb) = (pair(d.nx), pair(d.nx));
        let (mut ha, mut hb) = (pair(d.nu), pair(d.nu));
        a.h_grad_cached(t, &x, &u, &w, &ta, &lam, &mu, &ca, &mut ga.0, &mut ha.0);
        b.h_grad_cached(t, &x, &u, &w, &tb, &lam, &mu, &cb, &mut gb.0, &mut hb.0);
        close(&ga.0, &gb.0, "h_grad_cached x");
        close(&ha.0, &hb.0, "h_grad_cached u");
        // The costate step, which a run-time model forms in its own code: the bits of the two
        // calls from zeros and λ + Δτ·g, with out_u set to H_u + z_uᵀν.
        let dtau = 0.021;
        let (mut g, mut h) = (vec![0.0; d.nx], vec![0.0; d.nu]);
        a.h_grad_cached(t, &x, &u, &w, &ta, &lam, &mu, &ca, &mut g, &mut h);
        if d.ni > 0 {
            a.inequalities_vjp(t, &x, &u, &w, &vi, &mut g, &mut h);
        }
        let expected: Vec<f64> = (0..d.nx).map(|j| lam[j] + dtau * g[j]).collect();
        let (mut sa, mut sb) = (vec![f64::NAN; d.nx], vec![f64::NAN; d.nx]);
        let (mut oa, mut ob) = (start(d.nu), start(d.nu));
        let mut scratch = vec![f64::NAN; d.nx];
        let step = (&lam, &mu, &vi);
        a.costate_euler_cached(
            t,
            &x,
            &u,
            &w,
            &ta,
            step.0,
            step.1,
            &ca,
            step.2,
            dtau,
            &mut scratch,
            &mut oa,
            &mut sa,
        );
        b.costate_euler_cached(
            t,
            &x,
            &u,
            &w,
            &tb,
            step.0,
            step.1,
            &cb,
            step.2,
            dtau,
            &mut scratch,
            &mut ob,
            &mut sb,
        );
        let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&sa), bits(&expected), "costate_euler_cached λ");
        assert_eq!(bits(&oa), bits(&h), "costate_euler_cached out_u");
        close(&sa, &sb, "costate_euler_cached λ");
        close(&oa, &ob, "costate_euler_cached out_u");
        // QuadraticModel.
        close(
            &[a.stage_cost(t, &x, &u, &w)],
            &[b.stage_cost(t, &x, &u, &w)],
            "stage_cost",
        );
        close(
            &[a.terminal_cost(t, &x, &w)],
            &[b.terminal_cost(t, &x, &w)],
            "terminal_cost",
        );
        both!("f_x", |m, o| m.f_x(t, &x, &u, &w, o), d.nx * d.nx);
        both!("f_u", |m, o| m.f_u(t, &x, &u, &w, o), d.nx * d.nu);
        both!("phi_xx", |m, o| m.phi_xx(t, &x, &w, o), d.nx * d.nx);
        let (mut ha, mut hb) = (
            [start(d.nx * d.nx), start(d.nx * d.nu), start(d.nu * d.nu)],
            [start(d.nx * d.nx), start(d.nx * d.nu), start(d.nu * d.nu)],
        );
        let [xx, xu, uu] = &mut ha;
        a.l_hessians(t, &x, &u, &w, xx, xu, uu);
        let [xx, xu, uu] = &mut hb;
        b.l_hessians(t, &x, &u, &w, xx, xu, uu);
        for (p, q) in ha.iter().zip(&hb) {
            close(p, q, "l_hessians");
        }
    }
}

#[test]
fn text_models_equal_the_derived_ones_in_every_method() {
    for backend in [Backend::Jit, Backend::Interpreter] {
        let cartpole = CartPole::new();
        let text = text::cartpole();
        same_methods(&twin_by(backend, &text, &cartpole), &cartpole, 3.0, 1);

        let hexa = hexacopter::hexacopter();
        let text = text::hexacopter();
        same_methods(&twin_by(backend, &text, &hexa), &hexa, 1.0, 2);

        let robot = MobileRobot::default();
        let text = text::mobile_robot();
        same_methods(&twin_by(backend, &text, &robot), &robot, 1.0, 3);

        let chain = Chain10::default();
        same_methods(&twin_by(backend, &text::chain(10), &chain), &chain, 1.0, 4);
    }
}

/// Runs `updates` updates of `solver` from `x0` with the plant the solver's own prediction
/// (Euler over the sample with the applied input and the model's signals): the states and
/// inputs of every step.
fn closed_loop<S: Solver>(mut solver: S, x0: &[f64], updates: usize) -> Vec<f64> {
    let dt = solver.settings().sampling_time;
    let nu = solver.ocp().dims().nu;
    solver
        .init_newton_gmres(0.0, x0, &vec![0.0; nu], &Default::default())
        .expect("initialised");
    let mut x = x0.to_vec();
    let mut out = Vec::new();
    let mut xdot = vec![0.0; x.len()];
    let mut w = vec![0.0; solver.ocp().dims().nw];
    for k in 0..updates {
        let t = k as f64 * dt;
        solver.update(t, &x).expect("updated");
        let u = solver.projected_input().to_vec();
        solver.ocp().signals(t, &mut w);
        solver.ocp().f(t, &x, &u, &w, &mut xdot);
        for (xi, d) in x.iter_mut().zip(&xdot) {
            *xi += dt * d;
        }
        out.extend(&x);
        out.extend(&u);
    }
    out
}

fn same_loops(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-10 * y.abs().max(1.0),
            "{what}: value {i}: {x} against {y}"
        );
    }
}

#[test]
fn text_models_close_the_loop_as_the_derived_ones_do() {
    // The cart-pole, single and multiple shooting, at the reference's settings.
    let cartpole = CartPole::new();
    let text = text::cartpole();
    let s = cgmres_embedded::settings();
    let x0 = [0.0; 4];
    let a = closed_loop(
        SingleShooting::new(runtime_twin(&text, &cartpole), s).unwrap(),
        &x0,
        300,
    );
    let b = closed_loop(SingleShooting::new(cartpole.clone(), s).unwrap(), &x0, 300);
    same_loops(&a, &b, "cart-pole SS");
    let a = closed_loop(
        MultipleShooting::new(runtime_twin(&text, &cartpole), s).unwrap(),
        &x0,
        300,
    );
    let b = closed_loop(MultipleShooting::new(cartpole, s).unwrap(), &x0, 300);
    same_loops(&a, &b, "cart-pole MS");

    // The hexacopter and the mobile robot in multiple and single shooting.
    let hexa = hexacopter::hexacopter();
    let text = text::hexacopter();
    let s = hexacopter::example_settings();
    let x0 = [0.0; 12];
    let a = closed_loop(
        MultipleShooting::new(runtime_twin(&text, &hexa), s).unwrap(),
        &x0,
        200,
    );
    let b = closed_loop(MultipleShooting::new(hexa, s).unwrap(), &x0, 200);
    same_loops(&a, &b, "hexacopter MS");

    let robot = MobileRobot::default();
    let text = text::mobile_robot();
    let s = mobile_robot::example_settings();
    let x0 = [0.0; 3];
    let a = closed_loop(
        SingleShooting::new(runtime_twin(&text, &robot), s).unwrap(),
        &x0,
        200,
    );
    let b = closed_loop(SingleShooting::new(robot, s).unwrap(), &x0, 200);
    same_loops(&a, &b, "mobile robot SS");

    // The chain of 10 masses (RK4 stages), from rest.
    let chain = Chain10::default();
    let s = chain::settings();
    let x0 = chain::rest_state(&chain);
    let a = closed_loop(
        SingleShooting::new(runtime_twin(&text::chain(10), &chain), s).unwrap(),
        &x0,
        60,
    );
    let b = closed_loop(SingleShooting::new(chain, s).unwrap(), &x0, 60);
    same_loops(&a, &b, "chain SS");
}

/// Parameters are set and read by name; a wrong name or length is an error, and a model with
/// a parameter never set is refused by the solver by that parameter's name.
#[test]
fn parameters_by_name() {
    let text = text::cartpole();
    let mut model = Model::from_text(&text).unwrap();
    let names: Vec<&str> = model.parameter_names().collect();
    assert_eq!(names[..4], ["m_c", "m_p", "l", "g"]);
    assert_eq!(model.nonfinite_parameter(), Some("m_c"));
    let refused = SingleShooting::new(
        Model::from_text(&text).unwrap(),
        cgmres_embedded::settings(),
    );
    assert_eq!(
        refused.err(),
        Some(cgmres::Error::NonFiniteParameter("m_c"))
    );
    model.set("m_c", 2.0).unwrap();
    assert_eq!(model.get("m_c").unwrap(), [2.0]);
    assert_eq!(model.parameter_len("m_c"), Ok(None));
    assert_eq!(model.parameter_len("q"), Ok(Some(4)));
    model.set_array("q", &[1.0, 2.0, 3.0, 4.0]).unwrap();
    assert_eq!(model.get("q").unwrap(), [1.0, 2.0, 3.0, 4.0]);
    assert_eq!(
        model.set("mass", 1.0),
        Err(ModelError::UnknownParameter("mass".into()))
    );
    assert_eq!(
        model.set("q", 1.0),
        Err(ModelError::ParameterLength {
            name: "q".into(),
            expected: 4,
            given: 1
        })
    );
    // A mistake in the text: the derive's message at its line and column.
    let wrong = "#[ocp(states(p), inputs(a),\n      dynamics(p = vel + a), stage_cost = a * a)]\nstruct S {}";
    let Err(ModelError::Invalid(errors)) = Model::from_text(wrong) else {
        panic!("accepted");
    };
    assert_eq!((errors[0].line, errors[0].column), (2, 19));
    assert!(
        errors[0].message.starts_with("unknown symbol `vel`"),
        "{errors:?}"
    );
}

/// The shipped model files (`models/*.toml`) are the derived models: the same parameters, the
/// same settings, and closed loops equal to the derived ones'.
#[test]
fn the_model_files_are_the_derived_models() {
    use cgmres::runtime::{ModelFile, SolverKind};
    let read = |path: &str| -> ModelFile {
        let text = std::fs::read_to_string(path).unwrap();
        toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
    };
    let parameters = |m: &dyn Fn(&mut [f64]), n: usize| {
        let mut p = vec![0.0; n];
        m(&mut p);
        p
    };

    let file = read("models/cartpole.toml");
    let cartpole = CartPole::new();
    let model = file.model().unwrap();
    let np = cartpole.dims().np;
    assert_eq!(
        parameters(&|p| model.parameters(p), np),
        parameters(&|p| cartpole.parameters(p), np)
    );
    assert_eq!(file.settings, cgmres_embedded::settings());
    assert_eq!(file.solver, SolverKind::SingleShooting);
    let x0 = &file.closed_loop.x0;
    let a = closed_loop(SingleShooting::new(model, file.settings).unwrap(), x0, 300);
    let b = closed_loop(
        SingleShooting::new(cartpole, file.settings).unwrap(),
        x0,
        300,
    );
    same_loops(&a, &b, "cart-pole from its file");

    let file = read("models/hexacopter.toml");
    let hexa = hexacopter::hexacopter();
    let model = file.model().unwrap();
    let np = hexa.dims().np;
    assert_eq!(
        parameters(&|p| model.parameters(p), np),
        parameters(&|p| hexa.parameters(p), np)
    );
    assert_eq!(file.settings, hexacopter::example_settings());
    assert_eq!(file.solver, SolverKind::MultipleShooting);
    let x0 = &file.closed_loop.x0;
    let a = closed_loop(
        MultipleShooting::new(model, file.settings).unwrap(),
        x0,
        200,
    );
    let b = closed_loop(MultipleShooting::new(hexa, file.settings).unwrap(), x0, 200);
    same_loops(&a, &b, "hexacopter from its file");
}

/// A model file with a key nobody reads, a parameter missing, or one the model does not have
/// is refused, with the key's or the parameter's name.
#[test]
fn a_wrong_model_file_is_refused_by_name() {
    use cgmres::runtime::ModelFile;
    let model = "model = \"#[ocp(states(p), inputs(a), dynamics(p = a), stage_cost = r * a * a + p * p)] struct S { r: f64 }\"\n";
    let unknown: Result<ModelFile, _> = toml::from_str(&format!("{model}[settings]\nstage = 10\n"));
    assert!(unknown.unwrap_err().to_string().contains("stage"));
    let unknown: Result<ModelFile, _> =
        toml::from_str(&format!("{model}solvr = \"single_shooting\"\n"));
    assert!(unknown.unwrap_err().to_string().contains("solvr"));
    let missing: ModelFile = toml::from_str(model).unwrap();
    assert_eq!(
        missing.model().err(),
        Some(ModelError::MissingParameter("r".into()))
    );
    let extra: ModelFile =
        toml::from_str(&format!("{model}[parameters]\nr = 1.0\nq = 2.0\n")).unwrap();
    assert_eq!(
        extra.model().err(),
        Some(ModelError::UnknownParameter("q".into()))
    );
    let fine: ModelFile = toml::from_str(&format!("{model}[parameters]\nr = 1.0\n")).unwrap();
    assert_eq!(fine.model().unwrap().get("r").unwrap(), [1.0]);
}

/// The cart-pole written with SymPy's `str()` of each expression (Python's syntax, in string
/// literals; the strings below are SymPy 1.14's own output for the embedded cart-pole's
/// expressions) equals the derived cart-pole in every method.
#[test]
fn the_cartpole_in_sympys_syntax_equals_the_derived_one() {
    let text = r#"
        #[ocp(states(y, th, dy, dth), inputs(force),
          dynamics(
            y = "dy",
            th = "dth",
            dy = "(force + m_p*(dth**2*l + g*cos(th))*sin(th))/(m_c + m_p*sin(th)**2)",
            dth = "(-dth**2*l*m_p*sin(th)*cos(th) - force*cos(th) - g*(m_c + m_p)*sin(th))/(l*(m_c + m_p*sin(th)**2))",
          ),
          stage_cost = "force**2*r/2 + (dth - x_ref[3])**2*q[3]/2 + (dy - x_ref[2])**2*q[2]/2 + (th - x_ref[1])**2*q[1]/2 + (y - x_ref[0])**2*q[0]/2",
          terminal_cost = "(dth - x_ref[3])**2*q_t[3]/2 + (dy - x_ref[2])**2*q_t[2]/2 + (th - x_ref[1])**2*q_t[1]/2 + (y - x_ref[0])**2*q_t[0]/2",
          inequality(force, lower = "-u_max", upper = u_max, dummy = dummy_weight),
        )]
        struct CartPole {
            m_c: f64, m_p: f64, l: f64, g: f64, q: [f64; 4], q_t: [f64; 4], r: f64,
            x_ref: [f64; 4], u_max: f64, dummy_weight: f64,
        }
    "#;
    let cartpole = CartPole::new();
    same_methods(&runtime_twin(text, &cartpole), &cartpole, 3.0, 5);

    // A mistake inside an expression: placed at its string, with the character it is at.
    let wrong = text.replace("g*cos(th)", "g*cos(th");
    let Err(ModelError::Invalid(errors)) = Model::from_text(&wrong) else {
        panic!("accepted");
    };
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].line, 6);
    assert!(errors[0].message.contains("expected `)`"), "{}", errors[0]);
    // An undeclared name inside one: the derive's message.
    let wrong = text.replace("\"dy\"", "\"dyy\"");
    let Err(ModelError::Invalid(errors)) = Model::from_text(&wrong) else {
        panic!("accepted");
    };
    assert!(
        errors[0].message.starts_with("unknown symbol `dyy`"),
        "{}",
        errors[0]
    );
}

/// The Clarabel cross-check takes a run-time model as it takes a derived one: the QP of the
/// linearisation around the same solution is the same QP.
#[test]
fn the_qp_cross_check_takes_a_run_time_model() {
    let robot = MobileRobot::default();
    let s = mobile_robot::example_settings();
    let x0 = [0.0; 3];
    let mut derived = SingleShooting::new(robot.clone(), s).unwrap();
    let mut compiled = SingleShooting::new(runtime_twin(&text::mobile_robot(), &robot), s).unwrap();
    let init = Default::default();
    derived
        .init_newton_gmres(0.0, &x0, &[0.0; 2], &init)
        .unwrap();
    compiled
        .init_newton_gmres(0.0, &x0, &[0.0; 2], &init)
        .unwrap();
    for k in 0..50 {
        let t = k as f64 * 1e-3;
        derived.update(t, &x0).unwrap();
        compiled.update(t, &x0).unwrap();
    }
    let a = cgmres::qp::cross_check(&compiled, 0.05, &x0).unwrap();
    let b = cgmres::qp::cross_check(&derived, 0.05, &x0).unwrap();
    same_loops(&a.u, &b.u, "the QP's inputs");
    same_loops(&a.x, &b.x, "the QP's states");
}

/// 3 s of the flagship's closed loop (its plant the solver's model, with its signals, by RK4 at
/// 1 ms, as the example integrates it), from dense Newton at (0, `x0`): the states and inputs
/// of every sample.
fn flagship_loop<S: Solver>(mut solver: S, x0: &[f64]) -> Vec<f64>
where
    S::Problem: Clone,
{
    use cgmres::sim::{simulate, ClosedLoop};
    let init = cgmres::InitSettings {
        tolerance: 1e-10,
        ..Default::default()
    };
    solver
        .init_dense_newton(0.0, x0, &[0.0; 2], &init)
        .expect("initialised");
    let plant = solver.ocp().clone();
    let mut w = [0.0; 7];
    let dynamics = |t: f64, x: &[f64], u: &[f64], dx: &mut [f64]| {
        plant.signals(t, &mut w);
        plant.f(t, x, u, &w, dx);
    };
    let config = ClosedLoop {
        duration: 3.0,
        plant_substeps: 10,
        ..ClosedLoop::default()
    };
    let log = simulate(&mut solver, dynamics, 0.0, x0, &config, |_, _, _| {});
    assert!(log.failure.is_none(), "{:?}", log.failure);
    let mut out = log.x.clone();
    out.extend(&log.u);
    out
}

/// A model with signals read as text (the flagship's problem: the driver's intent as seven
/// signals): its signals are NaN, and refused by the solver, until the application gives the
/// function that writes them; then it equals the derived model in every method, its signals
/// included, and closes the loop as the derived one does. A model without signals refuses one.
#[test]
fn a_model_with_signals_takes_them_from_the_application() {
    let derived = HapticBarrier::new();
    let settings = Controller::default().settings();
    let x0 = [0.0, 0.0, 0.0, 0.0, 0.5, 2.0, 0.5, 2.0];
    for backend in [Backend::Jit, Backend::Interpreter] {
        let mut model = twin_by(backend, &text::haptic_barrier(), &derived);
        let names = ["th_h", "dth_h", "th_a", "dth_a", "tau_v", "g_bh", "g_kh"];
        assert_eq!(model.signal_names(), names);
        let mut w = [0.0; 7];
        model.signals(1.0, &mut w);
        assert!(w.iter().all(|v| v.is_nan()));
        let mut solver = SingleShooting::new(model.clone(), settings).unwrap();
        let refused = solver.init_newton_gmres(0.0, &x0, &[0.0; 2], &Default::default());
        assert!(
            matches!(
                refused,
                Err(cgmres::Error::NonFiniteSignal { index: 0, .. })
            ),
            "{refused:?}"
        );

        let intent = derived.clone();
        model.set_signals(move |t, w| intent.signals(t, w)).unwrap();
        for t in [0.0, 0.7, 1.9, 3.3, 8.0] {
            let (mut a, mut b) = ([0.0; 7], [0.0; 7]);
            model.signals(t, &mut a);
            derived.signals(t, &mut b);
            assert_eq!(a, b);
        }
        same_methods(&model, &derived, 1.0, 5);
        let a = flagship_loop(SingleShooting::new(model, settings).unwrap(), &x0);
        let b = flagship_loop(SingleShooting::new(derived.clone(), settings).unwrap(), &x0);
        same_loops(&a, &b, "flagship SS");
    }
    let mut no_signals = runtime_twin(&text::cartpole(), &CartPole::new());
    assert_eq!(
        no_signals.set_signals(|_, _| {}),
        Err(ModelError::NoSignals)
    );
}
