//! Expressions in Python's syntax, as SymPy's `str()` prints them (`x**2`, `sin(x)`, `pi`,
//! `sqrt(x)`, `atan2(y, x)`, `Abs(x)`, `3/2`), written in the model as a string literal
//! wherever an expression goes: `dynamics(v = "-g*sin(th) - c*v**2")`. Each is read with
//! Python's rules (`**` binds tighter than a unary minus and from the right; every number is a
//! float, so `1/2` is 0.5) and rewritten as the derive's syntax, which the model then reads as
//! if it had been written so.

use std::fmt::Write;

/// The expression `text`, in Python's syntax, as the derive's; or what is wrong, with the
/// character offset in `text` where it is.
pub(crate) fn to_rust(text: &str) -> Result<String, (usize, String)> {
    let tokens = tokenize(text)?;
    let mut p = Parser {
        tokens: &tokens,
        at: 0,
        end: text.chars().count(),
    };
    let e = p.expr(0)?;
    if let Some((at, t)) = p.peek() {
        return Err((*at, format!("unexpected `{}`", t.text())));
    }
    let mut out = String::new();
    e.write(&mut out);
    Ok(out)
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(String),
    Name(String),
    Op(&'static str),
}

impl Token {
    fn text(&self) -> &str {
        match self {
            Token::Number(s) | Token::Name(s) => s,
            Token::Op(s) => s,
        }
    }
}

fn tokenize(text: &str) -> Result<Vec<(usize, Token)>, (usize, String)> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit))
        {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            // An exponent: e, an optional sign, digits.
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            out.push((start, Token::Number(chars[start..i].iter().collect())));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push((start, Token::Name(chars[start..i].iter().collect())));
        } else {
            let op = match (c, chars.get(i + 1)) {
                ('*', Some('*')) => "**",
                ('+', _) => "+",
                ('-', _) => "-",
                ('*', _) => "*",
                ('/', _) => "/",
                ('(', _) => "(",
                (')', _) => ")",
                ('[', _) => "[",
                (']', _) => "]",
                (',', _) => ",",
                _ => return Err((i, format!("unexpected character `{c}`"))),
            };
            out.push((i, Token::Op(op)));
            i += op.len();
        }
    }
    Ok(out)
}

/// A parsed expression.
#[derive(Debug)]
enum Node {
    Number(String),
    Name(String),
    Index(String, String),
    Neg(Box<Node>),
    Binary(&'static str, Box<Node>, Box<Node>),
    Call(String, Vec<Node>),
}

impl Node {
    /// The integer this node is, if it is an integer literal (possibly negated).
    fn integer(&self) -> Option<i64> {
        match self {
            Node::Number(s) if s.bytes().all(|b| b.is_ascii_digit()) => s.parse().ok(),
            Node::Neg(a) => a.integer().map(|k| -k),
            _ => None,
        }
    }

    /// The derive's syntax, parenthesised throughout.
    fn write(&self, out: &mut String) {
        match self {
            // Every number is an f64: an integer gets a fractional part (`2` → `2.0`).
            Node::Number(s) => {
                let f = if s.contains(['.', 'e', 'E']) {
                    s.clone()
                } else {
                    format!("{s}.0")
                };
                let f = if f.starts_with('.') {
                    format!("0{f}")
                } else {
                    f
                };
                let f = if f.ends_with('.') { format!("{f}0") } else { f };
                out.push_str(&f);
            }
            // (SymPy's `E` is left alone: a model may name a parameter so.)
            Node::Name(n) if n == "pi" => out.push_str("core::f64::consts::PI"),
            Node::Name(n) => out.push_str(n),
            Node::Index(n, k) => {
                let _ = write!(out, "{n}[{k}]");
            }
            Node::Neg(a) => {
                out.push_str("(-");
                a.write(out);
                out.push(')');
            }
            Node::Binary("**", a, b) => {
                out.push('(');
                a.write(out);
                match b.integer() {
                    Some(k) => {
                        let _ = write!(out, ").powi({k})");
                    }
                    None => {
                        out.push_str(").powf(");
                        b.write(out);
                        out.push(')');
                    }
                }
            }
            Node::Binary(op, a, b) => {
                out.push('(');
                a.write(out);
                let _ = write!(out, " {op} ");
                b.write(out);
                out.push(')');
            }
            Node::Call(f, args) => {
                let method = |out: &mut String, m: &str| {
                    out.push('(');
                    args[0].write(out);
                    let _ = write!(out, ").{m}(");
                    for (k, a) in args[1..].iter().enumerate() {
                        if k > 0 {
                            out.push_str(", ");
                        }
                        a.write(out);
                    }
                    out.push(')');
                };
                match f.as_str() {
                    "atan2" => {
                        out.push_str("atan2(");
                        args[0].write(out);
                        out.push_str(", ");
                        args[1].write(out);
                        out.push(')');
                    }
                    other => method(out, other),
                }
            }
        }
    }
}

/// Python's functions, by the names SymPy prints, with the derive's method and arity.
const FUNCTIONS: &[(&str, &str, usize)] = &[
    ("sin", "sin", 1),
    ("cos", "cos", 1),
    ("tan", "tan", 1),
    ("exp", "exp", 1),
    ("log", "ln", 1),
    ("sqrt", "sqrt", 1),
    ("Abs", "abs", 1),
    ("abs", "abs", 1),
    ("sinh", "sinh", 1),
    ("cosh", "cosh", 1),
    ("tanh", "tanh", 1),
    ("asin", "asin", 1),
    ("acos", "acos", 1),
    ("atan", "atan", 1),
    ("atan2", "atan2", 2),
    ("Min", "min", 2),
    ("min", "min", 2),
    ("Max", "max", 2),
    ("max", "max", 2),
];

struct Parser<'a> {
    tokens: &'a [(usize, Token)],
    at: usize,
    end: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<&(usize, Token)> {
        self.tokens.get(self.at)
    }

    fn here(&self) -> usize {
        self.peek().map_or(self.end, |(at, _)| *at)
    }

    fn next(&mut self) -> Option<(usize, Token)> {
        let t = self.tokens.get(self.at).cloned();
        self.at += 1;
        t
    }

    fn eat(&mut self, op: &str) -> bool {
        if matches!(self.peek(), Some((_, Token::Op(o))) if *o == op) {
            self.at += 1;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, op: &str) -> Result<(), (usize, String)> {
        if self.eat(op) {
            Ok(())
        } else {
            Err((self.here(), format!("expected `{op}`")))
        }
    }

    /// Binary operators at or above `min` (1: + −, 2: * /), left-associative.
    fn expr(&mut self, min: u8) -> Result<Node, (usize, String)> {
        let mut left = self.unary()?;
        loop {
            let (op, level) = match self.peek() {
                Some((_, Token::Op(o @ ("+" | "-")))) => (*o, 1),
                Some((_, Token::Op(o @ ("*" | "/")))) => (*o, 2),
                _ => break,
            };
            if level < min.max(1) {
                break;
            }
            self.at += 1;
            let right = self.expr(level + 1)?;
            left = Node::Binary(op, Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    /// A unary minus (or plus) binds looser than `**`: `-x**2` is `-(x**2)`.
    fn unary(&mut self) -> Result<Node, (usize, String)> {
        if self.eat("-") {
            return Ok(Node::Neg(Box::new(self.unary()?)));
        }
        if self.eat("+") {
            return self.unary();
        }
        self.power()
    }

    /// `a ** b`, right-associative, its exponent a unary expression (`x**-2`).
    fn power(&mut self) -> Result<Node, (usize, String)> {
        let base = self.atom()?;
        if self.eat("**") {
            let exponent = self.unary()?;
            return Ok(Node::Binary("**", Box::new(base), Box::new(exponent)));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Node, (usize, String)> {
        let at = self.here();
        match self.next() {
            Some((_, Token::Number(n))) => Ok(Node::Number(n)),
            Some((_, Token::Op("("))) => {
                let e = self.expr(0)?;
                self.expect(")")?;
                Ok(e)
            }
            Some((_, Token::Name(name))) => {
                if self.eat("(") {
                    let mut args = Vec::new();
                    if !self.eat(")") {
                        loop {
                            args.push(self.expr(0)?);
                            if self.eat(")") {
                                break;
                            }
                            self.expect(",")?;
                        }
                    }
                    let Some(&(_, method, arity)) = FUNCTIONS.iter().find(|f| f.0 == name) else {
                        return Err((at, format!("unknown function `{name}`")));
                    };
                    if args.len() != arity {
                        return Err((at, format!("`{name}` takes {arity} argument(s)")));
                    }
                    return Ok(Node::Call(method.into(), args));
                }
                if self.eat("[") {
                    let k = match self.next() {
                        Some((_, Token::Number(k))) if k.bytes().all(|b| b.is_ascii_digit()) => k,
                        _ => return Err((self.here(), "an index is an integer".into())),
                    };
                    self.expect("]")?;
                    return Ok(Node::Index(name, k));
                }
                Ok(Node::Name(name))
            }
            Some((at, t)) => Err((at, format!("unexpected `{}`", t.text()))),
            None => Err((at, "the expression ends early".into())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::to_rust;

    #[test]
    fn python_precedence_and_numbers() {
        assert_eq!(to_rust("-x**2").unwrap(), "(-(x).powi(2))");
        assert_eq!(to_rust("2*x**-1").unwrap(), "(2.0 * (x).powi(-1))");
        assert_eq!(to_rust("a**b**2").unwrap(), "(a).powf((b).powi(2))");
        assert_eq!(to_rust("1/2 - x").unwrap(), "((1.0 / 2.0) - x)");
        assert_eq!(to_rust("x**0.5").unwrap(), "(x).powf(0.5)");
        assert_eq!(
            to_rust("atan2(y, x) + Abs(q[1])*pi").unwrap(),
            "(atan2(y, x) + ((q[1]).abs() * core::f64::consts::PI))"
        );
        assert_eq!(to_rust("1.5e-3*log(x)").unwrap(), "(1.5e-3 * (x).ln())");
        assert_eq!(to_rust("a - b - c").unwrap(), "((a - b) - c)");
        assert_eq!(to_rust("a/b/c").unwrap(), "((a / b) / c)");
        assert_eq!(to_rust("Max(a, 0)").unwrap(), "(a).max(0.0)");
    }

    /// Every function the converter names is one the language reads.
    #[test]
    fn every_function_is_read_by_the_language() {
        for &(name, _, arity) in super::FUNCTIONS {
            let args = ["x", "0.5"][..arity].join(", ");
            let text = format!(
                "#[ocp(states(x), inputs(u), dynamics(x = \"{name}({args}) + u\"), stage_cost = u * u + x * x)]\nstruct S {{}}"
            );
            if let Err(e) = crate::from_text(&text) {
                panic!("{name}: {e:?}");
            }
        }
    }

    #[test]
    fn mistakes_are_placed() {
        assert_eq!(to_rust("x + * y").unwrap_err().0, 4);
        assert_eq!(
            to_rust("foo(x)").unwrap_err(),
            (0, "unknown function `foo`".into())
        );
        assert_eq!(to_rust("(x + y").unwrap_err().1, "expected `)`");
        assert_eq!(
            to_rust("x $ y").unwrap_err(),
            (2, "unexpected character `$`".into())
        );
    }
}
