//! A model read from text goes through the derive's own stages: the embedded controller's
//! cart-pole, its `#[derive(Ocp)]` source read as text with `from_text`, has the derived
//! model's sizes, and its plan's schedules, evaluated, equal the derived code at random points.

use cgmres::Ocp;
use cgmres_embedded::CartPole;
use cgmres_model::analysis::{Outputs, Plan};
use cgmres_model::parse::Problem;
use cgmres_symbolic::Sym;
use cgmres_testkit::fixtures::Lcg;

/// The embedded controller's source: its cart-pole is read from there, as written for the
/// derive, so that the text and the derived code are one definition.
const EMBEDDED: &str = include_str!("../../cgmres-embedded/src/lib.rs");

/// The cart-pole's `#[derive(Ocp)]` struct, attributes and fields, cut out of [`EMBEDDED`].
fn cartpole_text() -> &'static str {
    let start = EMBEDDED.find("\n#[derive(Ocp").expect("the derive") + 1;
    let body = EMBEDDED[start..]
        .find("pub struct CartPole {")
        .expect("the struct")
        + start;
    let end = EMBEDDED[body..].find("\n}\n").expect("the struct's end") + body + 2;
    &EMBEDDED[start..end]
}

/// The embedded cart-pole's parameters, by field name.
fn parameter(m: &CartPole, name: &str, k: Option<usize>) -> f64 {
    let k = k.unwrap_or(0);
    match name {
        "m_c" => m.m_c,
        "m_p" => m.m_p,
        "l" => m.l,
        "g" => m.g,
        "q" => m.q[k],
        "q_t" => m.q_t[k],
        "r" => m.r,
        "x_ref" => m.x_ref[k],
        "u_max" => m.u_max,
        "dummy_weight" => m.dummy_weight,
        other => panic!("no field {other}"),
    }
}

/// Evaluates the plan's method `name` at the point `leaf` gives: each output slice by name.
fn evaluate(plan: &Plan, name: &str, leaf: &dyn Fn(Sym) -> f64) -> Vec<(&'static str, Vec<f64>)> {
    let method = plan.methods.iter().find(|m| m.name == name).unwrap();
    assert!(method.given.is_empty(), "{name} reads no given values");
    let temps = method.schedule.eval(leaf, &[]);
    let Outputs::Slices(slices) = &method.outputs else {
        panic!("{name} writes slices");
    };
    slices
        .iter()
        .map(|(slice, ids, _)| {
            let v = ids
                .iter()
                .map(|&id| {
                    method
                        .schedule
                        .value(method.schedule.get(id), &temps, leaf, &[])
                })
                .collect();
            (*slice, v)
        })
        .collect()
}

fn close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-12 * (1.0 + y.abs()),
            "{what}[{i}]: {x} against {y}"
        );
    }
}

#[test]
fn the_cartpole_from_text_equals_the_derived_one() {
    let (problem, plan): (Problem, Plan) = cgmres_model::from_text(cartpole_text()).unwrap();
    assert_eq!(
        (plan.nx, plan.nu, plan.nw, plan.nc, plan.ni),
        (
            CartPole::NX,
            CartPole::NU,
            CartPole::NW,
            CartPole::NC,
            CartPole::NI
        )
    );
    assert_eq!(
        (plan.ntime, plan.ncache),
        (CartPole::NTIME, CartPole::NCACHE)
    );
    let model = CartPole::new();
    let names: Vec<String> = problem.fields.iter().map(|f| f.ident.to_string()).collect();
    let mut rng = Lcg(7);
    for _ in 0..50 {
        let t = rng.uniform(0.0, 2.0);
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let u = [rng.uniform(-15.0, 15.0)];
        let lam: Vec<f64> = (0..4).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let leaf = |s: Sym| match s {
            Sym::T => t,
            Sym::X(k) => x[k],
            Sym::U(k) => u[k],
            Sym::Lam(k) | Sym::V(k) => lam[k],
            Sym::Param(f, k) => parameter(&model, &names[f], k),
            Sym::W(_) | Sym::Mu(_) => panic!("the cart-pole has no signals or equalities"),
        };
        let mut xdot = [0.0; 4];
        model.f(t, &x, &u, &[], &mut xdot);
        close(&evaluate(&plan, "f", &leaf)[0].1, &xdot, "f");
        let (mut gx, mut gu) = ([0.0; 4], [0.0; 1]);
        model.h_grad(t, &x, &u, &[], &lam, &[], &mut gx, &mut gu);
        let h = evaluate(&plan, "h_grad", &leaf);
        close(&h[0].1, &gx, "h_grad x");
        close(&h[1].1, &gu, "h_grad u");
        let (mut vx, mut vu) = ([0.0; 4], [0.0; 1]);
        model.f_vjp(t, &x, &u, &[], &lam, &mut vx, &mut vu);
        let v = evaluate(&plan, "f_vjp", &leaf);
        close(&v[0].1, &vx, "f_vjp x");
        close(&v[1].1, &vu, "f_vjp u");
    }
}

/// The same mistake through the derive and through text gives the same words: the derive's
/// message for an undeclared name (its compile-fail test, `cgmres/tests/ui/errors/unknown_symbol.stderr`), at the token's
/// line and column.
#[test]
fn a_mistake_in_text_is_reported_at_its_token() {
    let text = "#[ocp(states(p), inputs(a),\n      dynamics(p = vel + a), stage_cost = a * a)]\nstruct S {}";
    let Err(errors) = cgmres_model::from_text(text) else {
        panic!("accepted");
    };
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!((errors[0].line, errors[0].column), (2, 19));
    assert_eq!(&text[errors[0].range.clone()], "vel");
    assert!(
        errors[0].message.starts_with("unknown symbol `vel`"),
        "{}",
        errors[0]
    );
    // Rendered with its line and a caret under the token.
    let rendered = errors[0].render(text);
    let expected = "2:19: unknown symbol `vel`\n  |\n2 |       dynamics(p = vel + a), stage_cost = a * a)]\n  |                    ^\nhelp: declare it as a state, input, signal, `let` or field\n";
    assert_eq!(rendered, expected, "{rendered}");
    // Text that is not a struct at all: syn's own message, at its token.
    let Err(errors) = cgmres_model::from_text("struct S {") else {
        panic!("accepted");
    };
    assert_eq!(errors[0].line, 1);
}

/// The messages `from_text` gives for `text`, which it must refuse, each as `line:column:
/// message`.
fn errors_of(text: &str) -> Vec<String> {
    match cgmres_model::from_text(text) {
        Ok(_) => panic!("accepted: {text}"),
        Err(errors) => errors.iter().map(|e| e.to_string()).collect(),
    }
}

/// An undeclared name used with an index is an unknown symbol (not "not an array"); a misspelt
/// name gets the declared name it is one edit from; a field of the wrong type, and a `let`
/// array whose definition fails, are reported once, not again at every use (before: three and
/// four follow-up errors).
#[test]
fn one_mistake_gives_one_error_with_what_to_do() {
    let e = errors_of(
        "#[ocp(states(p), inputs(a), dynamics(p = a), stage_cost = a * a + vel[0])]\nstruct S {}",
    );
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(e[0].starts_with("1:66: unknown symbol `vel`"), "{e:?}");

    let e = errors_of(
        "#[ocp(states(pos, vel), inputs(a), dynamics(pos = vell, vel = a), stage_cost = a * a)]\n\
         struct S {}",
    );
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(e[0].ends_with("help: did you mean `vel`?"), "{e:?}");
    // One-letter names are one edit from each other: no suggestion.
    let e =
        errors_of("#[ocp(states(p), inputs(a), dynamics(p = q), stage_cost = a * a)]\nstruct S {}");
    assert!(
        e[0].ends_with("declare it as a state, input, signal, `let` or field"),
        "{e:?}"
    );

    let e = errors_of(
        "#[ocp(states(p), inputs(a), dynamics(p = steps * a), stage_cost = steps * a * a)]\n\
         struct S { steps: usize }",
    );
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(e[0].contains("field `steps` is not f64"), "{e:?}");

    let e = errors_of(
        "#[ocp(states(p), inputs(a), let ext[i] = q[i + 1] for i in 0..2,\n\
         dynamics(p = ext[0] * a), stage_cost = ext[1] * a * a + ext[0])]\nstruct S { q: [f64; 2] }",
    );
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        e[0].contains("index 2 is out of range for `q` of length 2"),
        "{e:?}"
    );
}
