//! The standard problems as model text for `cgmres::runtime::Model`: each one's
//! `#[derive(Ocp)]` source, cut out of the file that derives it, so that the text and the
//! derived code are one definition.

/// The `#[derive(Ocp ...)]` struct named `name` in `source`: its attributes, the struct and its
/// fields (up to the closing brace at the struct's own indentation).
fn derive_text(source: &str, name: &str) -> String {
    let body = source
        .find(&format!("pub struct {name} {{"))
        .expect("the struct");
    let start = source[..body].rfind("#[derive(Ocp").expect("the derive");
    let line = source[..body].rfind('\n').map_or(0, |n| n + 1);
    let close = format!("\n{}}}\n", &source[line..body]);
    let end = source[body..].find(&close).expect("the struct's end") + body + close.len();
    source[start..end].to_string()
}

/// The embedded controller's cart-pole ([`cgmres_embedded::CartPole`]).
pub fn cartpole() -> String {
    derive_text(include_str!("../../cgmres-embedded/src/lib.rs"), "CartPole")
}

/// The hexacopter ([`super::hexacopter::Hexacopter`]).
pub fn hexacopter() -> String {
    derive_text(include_str!("hexacopter.rs"), "Hexacopter")
}

/// The mobile robot ([`super::mobile_robot::MobileRobot`]).
pub fn mobile_robot() -> String {
    derive_text(include_str!("mobile_robot.rs"), "MobileRobot")
}

/// The chain of `masses` masses ([`super::chain`]), from the macro that writes every chain.
pub fn chain(masses: usize) -> String {
    derive_text(include_str!("chain.rs"), "$name")
        .replace("$m", &masses.to_string())
        .replace("$name", &format!("Chain{masses}"))
}

/// The flagship's problem with its gain bounds as log barriers
/// ([`crate::haptic::model::HapticBarrier`]), from the macro that writes each formulation: the
/// struct with that invocation's bounds. Its signals (the driver's intent) are the
/// application's to give (`Model::set_signals`).
pub fn haptic_barrier() -> String {
    let source = include_str!("../haptic/model.rs");
    let name = "\n    HapticBarrier,\n";
    let invocation = &source[source.find(name).expect("the invocation") + name.len()..];
    let bounds = &invocation[..invocation.find("\n);").expect("its end")];
    derive_text(source, "$name")
        .replace("$($bounds)*", bounds)
        .replace("$name", "HapticBarrier")
}
