//! Schedules shared subexpressions: every node the outputs need is computed once, in
//! topological order, into a temporary; leaves and constants are used in place. The result is
//! a list of [`Step`]s that a back end renders (the derive prints them as `let`s) or evaluates,
//! with the count of arithmetic operations.
//!
//! Beyond sharing, the schedule makes a few choices of its own, each exact: a reciprocal is
//! computed once per base (so 1/b² is (1/b)², not a division), sin a and cos a of one argument
//! are one `SinCos` step, small positive powers are products, and the pairs of factors that
//! several products share ([`pairs`](crate::pairs)) are multiplied once.

use std::collections::HashMap;

use crate::ir::{Func, Graph, Id, Node, Sym};
use crate::pairs::{share_pairs, Operand, Pairing};

/// A value a step reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A constant.
    Const(f64),
    /// A symbol, read in place.
    Leaf(Sym),
    /// The temporary of an earlier step.
    Temp(usize),
    /// The k-th value the caller gave (see [`schedule_given`]).
    Given(usize),
}

/// What a step computes.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    /// The sum of the terms, left to right.
    Add(Vec<Value>),
    /// The product of the factors, left to right (a constant coefficient first), negated when
    /// `neg`.
    Mul {
        /// The factors.
        factors: Vec<Value>,
        /// Whether the product is negated (a coefficient of −1).
        neg: bool,
    },
    /// `b^k`, k ≥ 1: the value itself for 1, products for 2 and 3, `powi` above.
    Pow(Value, i32),
    /// `1 / b`.
    Recip(Value),
    /// `a^b`.
    Powf(Value, Value),
    /// A unary function.
    Func(Func, Value),
    /// `atan2(y, x)`.
    Atan2(Value, Value),
}

/// One step of a schedule.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Temporary `temp` is `op`.
    Let {
        /// The temporary written.
        temp: usize,
        /// Its value.
        op: Op,
    },
    /// Temporaries `sin` and `cos` are the sine and cosine of `arg`, in one call.
    SinCos {
        /// The temporary of the sine.
        sin: usize,
        /// The temporary of the cosine.
        cos: usize,
        /// The argument.
        arg: Value,
    },
}

/// The straight-line program for a set of outputs.
#[derive(Debug, Clone, Default)]
pub struct Schedule {
    /// The steps, in order.
    pub steps: Vec<Step>,
    /// Temporaries written.
    pub temps: usize,
    /// Arithmetic operations in the steps (a call of a special function counts one).
    pub ops: usize,
    refs: HashMap<Id, Value>,
}

impl Schedule {
    /// The value of node `id` after the steps (`id` must be an output or below one).
    pub fn get(&self, id: Id) -> Value {
        self.refs[&id]
    }

    fn temp(&mut self) -> usize {
        self.temps += 1;
        self.temps - 1
    }

    fn push(&mut self, op: Op, ops: usize) -> Value {
        let temp = self.temp();
        self.steps.push(Step::Let { temp, op });
        self.ops += ops;
        Value::Temp(temp)
    }

    /// Runs the steps with the symbols' values from `leaf` and the given values `given`;
    /// returns the temporaries.
    pub fn eval(&self, leaf: &dyn Fn(Sym) -> f64, given: &[f64]) -> Vec<f64> {
        let mut t = vec![f64::NAN; self.temps];
        for step in &self.steps {
            match step {
                Step::Let { temp, op } => {
                    let v = |x: &Value| value(*x, &t, leaf, given);
                    t[*temp] = match op {
                        Op::Add(ts) => ts.iter().map(v).reduce(|a, b| a + b).unwrap_or(0.0),
                        Op::Mul { factors, neg } => {
                            let p = factors.iter().map(v).reduce(|a, b| a * b).unwrap_or(1.0);
                            if *neg {
                                -p
                            } else {
                                p
                            }
                        }
                        Op::Pow(b, k) => pow(v(b), *k),
                        Op::Recip(b) => 1.0 / v(b),
                        Op::Powf(a, b) => v(a).powf(v(b)),
                        Op::Func(f, a) => f.eval(v(a)),
                        Op::Atan2(y, x) => v(y).atan2(v(x)),
                    };
                }
                Step::SinCos { sin, cos, arg } => {
                    let a = value(*arg, &t, leaf, given);
                    (t[*sin], t[*cos]) = a.sin_cos();
                }
            }
        }
        t
    }

    /// The value of `v` given the temporaries from [`eval`](Self::eval).
    pub fn value(&self, v: Value, temps: &[f64], leaf: &dyn Fn(Sym) -> f64, given: &[f64]) -> f64 {
        value(v, temps, leaf, given)
    }
}

fn value(v: Value, temps: &[f64], leaf: &dyn Fn(Sym) -> f64, given: &[f64]) -> f64 {
    match v {
        Value::Const(c) => c,
        Value::Leaf(s) => leaf(s),
        Value::Temp(k) => temps[k],
        Value::Given(k) => given[k],
    }
}

/// `b^k` as [`Op::Pow`] computes it.
fn pow(b: f64, k: i32) -> f64 {
    match k {
        1 => b,
        2 => b * b,
        3 => b * b * b,
        _ => b.powi(k),
    }
}

/// Operations of `b^k`, k ≥ 1, as [`Op::Pow`] computes it.
fn pow_ops(k: i32) -> usize {
    match k {
        1 => 0,
        2 => 1,
        3 => 2,
        _ => 1,
    }
}

/// The schedule of `roots`.
pub fn schedule(g: &Graph, roots: &[Id]) -> Schedule {
    schedule_given(g, roots, &HashMap::new())
}

/// Like [`schedule`], with the nodes of `given` already available as [`Value::Given`] (nothing
/// below them is computed for their sake).
pub fn schedule_given(g: &Graph, roots: &[Id], given: &HashMap<Id, usize>) -> Schedule {
    let mut s = Schedule::default();
    // The reciprocal of each base already computed, so that 1/b² is (1/b)² and not a division.
    let mut recips: HashMap<Id, Value> = HashMap::new();
    let order = g.reachable_until(roots, |n| given.contains_key(&n));
    let pairing = share_pairs(g, &order, |n| given.contains_key(&n));
    let mut made: Vec<Option<Value>> = vec![None; pairing.pairs.len()];
    // sin a and cos a both needed: one `SinCos` step.
    let mut sines: HashMap<Id, Id> = HashMap::new();
    let mut cosines: HashMap<Id, Id> = HashMap::new();
    for &n in &order {
        if given.contains_key(&n) {
            continue;
        }
        match g.node(n) {
            Node::Func(Func::Sin, a) => {
                sines.insert(*a, n);
            }
            Node::Func(Func::Cos, a) => {
                cosines.insert(*a, n);
            }
            _ => {}
        }
    }
    for n in order {
        if let Some(&k) = given.get(&n) {
            s.refs.insert(n, Value::Given(k));
            if let Node::Powi(b, -1) = g.node(n) {
                recips.insert(*b, Value::Given(k));
            }
            continue;
        }
        let r = |s: &Schedule, i: &Id| s.refs[i];
        let (op, count) = match g.node(n) {
            Node::Const(b) => {
                s.refs.insert(n, Value::Const(f64::from_bits(*b)));
                continue;
            }
            Node::Sym(sym) => {
                s.refs.insert(n, Value::Leaf(*sym));
                continue;
            }
            Node::Add(ts) => {
                let ts: Vec<Value> = ts.iter().map(|t| r(&s, t)).collect();
                let c = ts.len() - 1;
                (Op::Add(ts), c)
            }
            Node::Mul(fs) => {
                // A reciprocal factor is its own shared temporary (one division, however many
                // products use it), so a product is multiplications only; pairs of factors
                // that several products share are multiplied once (see `pairs`).
                let coef = fs.iter().find_map(|&f| g.as_const(f)).unwrap_or(1.0);
                let mut factors = Vec::new();
                for &o in &pairing.products[&n] {
                    factors.push(operand(&mut s, o, &pairing, &mut made));
                }
                let neg = coef == -1.0;
                if coef != 1.0 && !neg {
                    factors.insert(0, Value::Const(coef));
                }
                let c = factors.len().saturating_sub(1) + usize::from(neg);
                (Op::Mul { factors, neg }, c)
            }
            Node::Powi(b, k) => {
                let (b, k) = (*b, *k);
                if k > 0 {
                    (Op::Pow(r(&s, &b), k), pow_ops(k))
                } else if k == -1 {
                    match recips.get(&b) {
                        Some(&rv) => (Op::Pow(rv, 1), 0),
                        None => (Op::Recip(r(&s, &b)), 1),
                    }
                } else {
                    let rv = match recips.get(&b) {
                        Some(&rv) => rv,
                        None => {
                            let rb = r(&s, &b);
                            let rv = s.push(Op::Recip(rb), 1);
                            recips.insert(b, rv);
                            rv
                        }
                    };
                    (Op::Pow(rv, -k), pow_ops(-k))
                }
            }
            Node::Powf(a, b) => (Op::Powf(r(&s, a), r(&s, b)), 1),
            Node::Func(Func::Sin | Func::Cos, a)
                if sines.contains_key(a) && cosines.contains_key(a) =>
            {
                if s.refs.contains_key(&n) {
                    // Its partner's `SinCos` defined it.
                    continue;
                }
                let (sn, cn) = (sines[a], cosines[a]);
                let arg = r(&s, a);
                let (sin, cos) = (s.temp(), s.temp());
                s.steps.push(Step::SinCos { sin, cos, arg });
                s.refs.insert(sn, Value::Temp(sin));
                s.refs.insert(cn, Value::Temp(cos));
                s.ops += 2;
                continue;
            }
            Node::Func(f, a) => (Op::Func(*f, r(&s, a)), 1),
            Node::Atan2(y, x) => (Op::Atan2(r(&s, y), r(&s, x)), 1),
        };
        let v = s.push(op, count);
        s.refs.insert(n, v);
        if let Node::Powi(b, -1) = g.node(n) {
            recips.insert(*b, v);
        }
    }
    s
}

/// The value of a planned product's operand, making a shared pair's step (and those of the
/// pairs it is made of) at its first use.
fn operand(s: &mut Schedule, o: Operand, pairing: &Pairing, made: &mut [Option<Value>]) -> Value {
    match o {
        Operand::Node(n) => s.refs[&n],
        Operand::Pair(k) => {
            if let Some(v) = made[k] {
                return v;
            }
            let (a, b) = pairing.pairs[k];
            let a = operand(s, a, pairing, made);
            let b = operand(s, b, pairing, made);
            let v = s.push(
                Op::Mul {
                    factors: vec![a, b],
                    neg: false,
                },
                1,
            );
            made[k] = Some(v);
            v
        }
    }
}
