//! The modelling language of cgmres: a problem written in the attribute syntax of
//! `#[derive(Ocp)]` (see the `cgmres` crate's documentation), taken through the same stages
//! whether it arrives as the derive's tokens or as text at run time:
//!
//! - [`parse`]: the struct and its `#[ocp(...)]` attributes into an AST that keeps spans;
//! - `check`: every rule of the language, every error collected;
//! - `lower`: the AST into the hash-consed expression DAG of `cgmres-symbolic`;
//! - [`analysis`]: every decision (reverse-mode derivatives, factoring, time values, the cached
//!   pair, each method's schedule) as one table of methods, [`analysis::Plan`].
//!
//! A back end takes the plan from there: the derive prints each method as Rust; a run-time
//! model evaluates the schedules. One language, one set of rules, one set of messages.
//!
//! ```
//! let model = r#"
//!     #[ocp(states(p, v), inputs(a), dynamics(p = v, v = a),
//!           stage_cost = 0.5 * (p.powi(2) + v.powi(2) + r * a.powi(2)))]
//!     struct DoubleIntegrator { r: f64 }
//! "#;
//! let (problem, plan) = cgmres_model::from_text(model).unwrap();
//! assert_eq!((plan.nx, plan.nu), (2, 1));
//! assert_eq!(problem.fields.len(), 1);
//!
//! // A mistake is reported at its line and column, with the derive's words.
//! let wrong = "#[ocp(states(p), inputs(a), dynamics(p = q + a), stage_cost = a * a)]\nstruct S {}";
//! let Err(errors) = cgmres_model::from_text(wrong) else { panic!("accepted") };
//! assert_eq!((errors[0].line, errors[0].column), (1, 41));
//! assert!(errors[0].message.contains("unknown symbol `q`"), "{}", errors[0].message);
//! // Rendered as a compiler prints it: the line, and a caret under the token.
//! let caret = format!(" | {}^\n", " ".repeat(errors[0].column));
//! assert!(errors[0].render(wrong).contains(&caret));
//! ```

pub mod analysis;
mod check;
mod ctxt;
mod lower;
pub mod parse;
mod python;
mod symbol;

use std::fmt;

use syn::DeriveInput;

/// Parses, checks, lowers and analyses the derive's input: the problem as written and its plan,
/// or every error found (combined into one, each at its span).
pub fn from_input(input: &DeriveInput) -> Result<(parse::Problem, analysis::Plan), syn::Error> {
    let cx = ctxt::Ctxt::new();
    let problem = parse::Problem::from_input(&cx, input);
    if let Some(problem) = &problem {
        check::check(&cx, problem);
    }
    let lowered = problem.as_ref().and_then(|p| lower::lower(&cx, p));
    cx.check()?;
    match (problem, lowered) {
        (Some(problem), Some(model)) => Ok((problem, analysis::analyse(model))),
        // (Every stage that returns nothing records why.)
        _ => Err(syn::Error::new(
            proc_macro2::Span::call_site(),
            "the model could not be read",
        )),
    }
}

/// One mistake in a model given as text: where it is (1-based line, 0-based column in
/// characters, as `proc-macro2` counts them, and the byte range of the text it is about) and
/// the derive's message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// The line of the token the message is about, from 1.
    pub line: usize,
    /// Its column, in characters from 0.
    pub column: usize,
    /// The bytes of the text the message is about (`&text[range]`: the token, or the tokens
    /// of the expression).
    pub range: core::ops::Range<usize>,
    /// What is wrong, in the derive's words.
    pub message: String,
}

impl Diagnostic {
    /// The message with the line of `text` it is about and a caret under its token, as a
    /// compiler prints it:
    ///
    /// ```text
    /// 2:19: unknown symbol `vel`
    ///   |
    /// 2 |       dynamics(p = vel + a), stage_cost = a * a)]
    ///   |                    ^
    /// help: declare it as a state, input, signal, `let` or field
    /// ```
    pub fn render(&self, text: &str) -> String {
        let (first, rest) = self.message.split_once('\n').unwrap_or((&self.message, ""));
        let mut out = format!("{}:{}: {first}\n", self.line, self.column);
        if let Some(source) = text.lines().nth(self.line.wrapping_sub(1)) {
            let number = self.line.to_string();
            let pad = " ".repeat(number.len());
            let caret = " ".repeat(self.column);
            out += &format!("{pad} |\n{number} | {source}\n{pad} | {caret}^\n");
        }
        for line in rest.lines() {
            out += line.trim_start();
            out.push('\n');
        }
        out
    }
}

/// The byte offset in `text` of a line (from 1) and column (in characters, from 0); the end of
/// the text past its last line.
fn byte_offset(text: &str, at: proc_macro2::LineColumn) -> usize {
    let mut offset = 0;
    for (k, line) in text.split_inclusive('\n').enumerate() {
        if k + 1 == at.line {
            return offset
                + line
                    .char_indices()
                    .nth(at.column)
                    .map_or(line.len(), |(i, _)| i);
        }
        offset += line.len();
    }
    text.len()
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

/// [`from_input`] for a model given as text (a struct with its `#[ocp(...)]` attributes, as it
/// would be written for the derive), with every error as a [`Diagnostic`].
pub fn from_text(text: &str) -> Result<(parse::Problem, analysis::Plan), Vec<Diagnostic>> {
    let diagnostics = |e: syn::Error| -> Vec<Diagnostic> {
        e.into_iter()
            .map(|e| {
                let (start, end) = (e.span().start(), e.span().end());
                let (from, to) = (byte_offset(text, start), byte_offset(text, end));
                Diagnostic {
                    line: start.line,
                    column: start.column,
                    range: from..to.max(from),
                    message: e.to_string(),
                }
            })
            .collect()
    };
    let input: DeriveInput = syn::parse_str(text).map_err(diagnostics)?;
    from_input(&input).map_err(diagnostics)
}
