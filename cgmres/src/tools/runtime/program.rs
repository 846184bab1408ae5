//! A method's schedule as a flat program: every operand resolved to where its value is (a
//! constant, the time, an entry of an argument slice, a parameter, a temporary), run by the
//! interpreter here and compiled to machine code by `jit`. Both execute the steps in the
//! schedule's order with the derive's arithmetic (sums and products left to right, powers and
//! functions through [`crate::math`]), so that a run-time model computes what the derived code
//! computes, bit for bit.

use core::ops::Range;

use cgmres_model::analysis::{Given, Method, Outputs};
use cgmres_symbolic::{Func, Op, Step, Sym, Value};

use crate::math;

/// Where a value is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Operand {
    /// A constant.
    Const(f64),
    /// The time t.
    T,
    /// Entry `index` of the method's input slice `slot` (its inputs numbered in signature order).
    Input { slot: usize, index: usize },
    /// Parameter `index` (the fields' values, scalars and array elements in field order).
    Param(usize),
    /// An earlier step's temporary.
    Temp(usize),
}

/// What a step computes from its operands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Code {
    /// The sum, left to right.
    Add,
    /// The product, left to right, negated when `neg`.
    Mul { neg: bool },
    /// `b^k` (one operand): b·b for 2, b·b·b for 3, `math::powi` otherwise.
    Pow(i32),
    /// `1 / b`.
    Recip,
    /// `math::powf(a, b)`.
    Powf,
    /// A unary function of `crate::math`.
    Func(Func),
    /// `math::atan2(y, x)`.
    Atan2,
    /// The sine into `dst` and the cosine into temporary `cos` (`math::sin_cos`).
    SinCos { cos: usize },
}

/// One step: temporary `dst` is `code` of the operands `args` (a range of
/// [`Program::operands`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Inst {
    pub(crate) dst: usize,
    pub(crate) code: Code,
    pub(crate) args: Range<usize>,
}

/// One output: entry `index` of output slice `slot` set to (or, `add`, increased by) `value`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Store {
    pub(crate) slot: usize,
    pub(crate) index: usize,
    pub(crate) value: Operand,
    pub(crate) add: bool,
}

/// A straight-line program: steps, then stores, or a returned value.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Program {
    pub(crate) insts: Vec<Inst>,
    pub(crate) operands: Vec<Operand>,
    pub(crate) stores: Vec<Store>,
    pub(crate) returns: Option<Operand>,
    pub(crate) temps: usize,
    /// One more than the largest parameter index read (0: none).
    pub(crate) params: usize,
    /// The lengths of the input and of the output slices, in signature order.
    pub(crate) input_lens: Vec<usize>,
    pub(crate) output_lens: Vec<usize>,
}

/// The length of `program`'s output slice `slot` (0 where it has none).
fn out_len(program: &Program, slot: usize) -> usize {
    program.output_lens.get(slot).copied().unwrap_or(0)
}

impl Program {
    /// The program of a method of the plan; `param` gives the index of a field's element.
    pub(crate) fn new(method: &Method, param: &dyn Fn(usize, Option<usize>) -> usize) -> Self {
        let mut p = Program::default();
        let slot_of = |name: &str| -> Option<(bool, usize)> {
            let mut seen = (0, 0);
            for s in &method.slices {
                let at = if s.out { &mut seen.1 } else { &mut seen.0 };
                if s.name == name {
                    return Some((s.out, *at));
                }
                *at += 1;
            }
            None
        };
        for s in &method.slices {
            if s.out {
                p.output_lens.push(s.len);
            } else {
                p.input_lens.push(s.len);
            }
        }
        let input = |name: &str, index: usize| match slot_of(name) {
            Some((false, slot)) => Operand::Input { slot, index },
            // (A schedule reads only its method's inputs: the analysis builds them so.)
            _ => Operand::Const(f64::NAN),
        };
        let operand = |v: Value| -> Operand {
            match v {
                Value::Const(c) => Operand::Const(c),
                Value::Temp(k) => Operand::Temp(k),
                Value::Leaf(s) => match s {
                    Sym::T => Operand::T,
                    Sym::X(k) => input("x", k),
                    Sym::U(k) => input("u", k),
                    Sym::W(k) => input("w", k),
                    Sym::Lam(k) => input("lambda", k),
                    Sym::Mu(k) => input("mu", k),
                    Sym::V(k) => input("v", k),
                    Sym::Param(f, e) => Operand::Param(param(f, e)),
                },
                Value::Given(k) => match method.given[k] {
                    Given::Time(j) => input("time", j),
                    Given::Cache(j) => input("cache", j),
                },
            }
        };
        let schedule = &method.schedule;
        p.temps = schedule.temps;
        let params = core::cell::Cell::new(0);
        let operand = |v: Value| -> Operand {
            let o = operand(v);
            if let Operand::Param(k) = o {
                params.set(params.get().max(k + 1));
            }
            o
        };
        for step in &schedule.steps {
            let start = p.operands.len();
            let (dst, code) = match step {
                Step::Let { temp, op } => {
                    let code = match op {
                        Op::Add(ts) => {
                            p.operands.extend(ts.iter().map(|v| operand(*v)));
                            Code::Add
                        }
                        Op::Mul { factors, neg } => {
                            p.operands.extend(factors.iter().map(|v| operand(*v)));
                            Code::Mul { neg: *neg }
                        }
                        Op::Pow(b, k) => {
                            p.operands.push(operand(*b));
                            Code::Pow(*k)
                        }
                        Op::Recip(b) => {
                            p.operands.push(operand(*b));
                            Code::Recip
                        }
                        Op::Powf(a, b) => {
                            p.operands.extend([operand(*a), operand(*b)]);
                            Code::Powf
                        }
                        Op::Func(f, a) => {
                            p.operands.push(operand(*a));
                            Code::Func(*f)
                        }
                        Op::Atan2(y, x) => {
                            p.operands.extend([operand(*y), operand(*x)]);
                            Code::Atan2
                        }
                    };
                    (*temp, code)
                }
                Step::SinCos { sin, cos, arg } => {
                    p.operands.push(operand(*arg));
                    (*sin, Code::SinCos { cos: *cos })
                }
            };
            let args = start..p.operands.len();
            p.insts.push(Inst { dst, code, args });
        }
        match &method.outputs {
            Outputs::Scalar(e) => p.returns = Some(operand(schedule.get(*e))),
            Outputs::Slices(groups) => {
                for (name, exprs, add) in groups {
                    let Some((true, slot)) = slot_of(name) else {
                        continue;
                    };
                    for (index, &e) in exprs.iter().enumerate() {
                        let value = operand(schedule.get(e));
                        // The derive skips adding a zero; setting one is a store.
                        if *add && value == Operand::Const(0.0) {
                            continue;
                        }
                        p.stores.push(Store {
                            slot,
                            index,
                            value,
                            add: *add,
                        });
                    }
                }
            }
        }
        p.params = params.get();
        p
    }

    /// The Euler step of this program, `f_cached`'s (f into output slice `xdot`, from the
    /// states in input slice `x`): the same program with one more input slice, the step dt (one
    /// value), that writes `x + dt·f` into `xdot` instead of f, entry by entry. Its sums are the
    /// stage loop's, x + (dt·f). (f_cached sets every entry of f, zeros included; an entry it
    /// did not set would be NaN here, not what the slice held.)
    pub(crate) fn euler_step(&self, x: usize, xdot: usize) -> Program {
        let mut p = self.clone();
        let dt = Operand::Input {
            slot: p.input_lens.len(),
            index: 0,
        };
        p.input_lens.push(1);
        let n = out_len(&p, xdot);
        let mut value = vec![Operand::Const(f64::NAN); n];
        p.stores.retain(|s| {
            if s.slot == xdot && !s.add {
                value[s.index] = s.value;
            }
            s.slot != xdot
        });
        for (index, f) in value.into_iter().enumerate() {
            let step = p.push(Code::Mul { neg: false }, &[dt, f]);
            let value = p.push(Code::Add, &[Operand::Input { slot: x, index }, step]);
            p.stores.push(Store {
                slot: xdot,
                index,
                value,
                add: false,
            });
        }
        p
    }

    /// The Euler costate step of `h_grad` (this program, `h_grad_cached`'s: inputs x, u, w,
    /// time, λ, μ, cache; outputs H_x, H_u added to) and `vjp` (`inequalities_vjp`'s: inputs
    /// x, u, w, ν; outputs z_xᵀν, z_uᵀν added to), as one program: inputs x, u, w, time,
    /// λᵢ₊₁, μ, cache, ν and the step Δτ (one value); outputs `out_u` set to (0 + H_u) + z_uᵀν
    /// and λᵢ = λᵢ₊₁ + Δτ·g, where g = (0 + H_x) + z_xᵀν, entry by entry. Its sums are the
    /// stage loop's from zero-filled outputs with the two methods called in turn, so it gives
    /// their bits; g itself is never stored.
    pub(crate) fn costate_step(&self, vjp: &Program) -> Program {
        let mut p = self.clone();
        // (h_grad_cached's outputs: H_x, H_u.)
        let (nx, nu) = (out_len(&p, 0), out_len(&p, 1));
        let dtau = Operand::Input { slot: 8, index: 0 };
        p.input_lens
            .extend([vjp.input_lens.get(3).copied().unwrap_or(0), 1]);
        // vjp's temporaries after this program's, its inputs x, u, w, ν at slots 0, 1, 2, 7.
        let shift = p.temps;
        let moved = |o: Operand| match o {
            Operand::Temp(k) => Operand::Temp(k + shift),
            Operand::Input { slot: 3, index } => Operand::Input { slot: 7, index },
            o => o,
        };
        let base = p.operands.len();
        p.operands.extend(vjp.operands.iter().map(|&o| moved(o)));
        p.insts.extend(vjp.insts.iter().map(|inst| Inst {
            dst: inst.dst + shift,
            code: match inst.code {
                Code::SinCos { cos } => Code::SinCos { cos: cos + shift },
                c => c,
            },
            args: inst.args.start + base..inst.args.end + base,
        }));
        p.temps += vjp.temps;
        p.params = p.params.max(vjp.params);
        // g entry by entry as the two programs' stores form it in turn from zeros; their
        // stores to out_u as they are.
        let mut g = vec![Operand::Const(0.0); nx];
        let mut out_u = vec![Operand::Const(0.0); nu];
        let ours = self.stores.iter().map(|s| (*s, s.value));
        let theirs = vjp.stores.iter().map(|s| (*s, moved(s.value)));
        for (s, value) in ours.chain(theirs) {
            let sum = if s.slot == 0 { &mut g } else { &mut out_u };
            sum[s.index] = match s.add {
                true => p.push(Code::Add, &[sum[s.index], value]),
                false => value,
            };
        }
        // λᵢ first: it is the recursion's critical path (the next stage's λᵢ₊₁), and the code
        // computes each value where it is first stored.
        p.stores.clear();
        for (index, g) in g.into_iter().enumerate() {
            let step = p.push(Code::Mul { neg: false }, &[dtau, g]);
            let lam = Operand::Input { slot: 4, index };
            let value = p.push(Code::Add, &[lam, step]);
            p.stores.push(Store {
                slot: 1,
                index,
                value,
                add: false,
            });
        }
        p.stores
            .extend(out_u.into_iter().enumerate().map(|(index, value)| Store {
                slot: 0,
                index,
                value,
                add: false,
            }));
        p.output_lens = vec![nu, nx];
        p
    }

    /// Appends the step `code` of `args` into a new temporary, which it returns.
    fn push(&mut self, code: Code, args: &[Operand]) -> Operand {
        let start = self.operands.len();
        self.operands.extend_from_slice(args);
        self.insts.push(Inst {
            dst: self.temps,
            code,
            args: start..start + args.len(),
        });
        self.temps += 1;
        Operand::Temp(self.temps - 1)
    }

    /// Runs the program: the inputs and outputs in signature order (each at least its
    /// method's length), the parameters, and `temps` (at least [`temps`](Self::temps) values);
    /// returns the value of a scalar method (0 for one that writes slices).
    pub(crate) fn run(
        &self,
        t: f64,
        inputs: &[&[f64]],
        outputs: &mut [&mut [f64]],
        params: &[f64],
        temps: &mut [f64],
    ) -> f64 {
        let value = |o: Operand, temps: &[f64]| -> f64 {
            match o {
                Operand::Const(c) => c,
                Operand::T => t,
                Operand::Input { slot, index } => inputs[slot][index],
                Operand::Param(k) => params[k],
                Operand::Temp(k) => temps[k],
            }
        };
        for inst in &self.insts {
            let args = &self.operands[inst.args.clone()];
            let a = |i: usize, temps: &[f64]| value(args[i], temps);
            let v = match inst.code {
                Code::Add => args.iter().map(|o| value(*o, temps)).reduce(|x, y| x + y),
                Code::Mul { neg } => args
                    .iter()
                    .map(|o| value(*o, temps))
                    .reduce(|x, y| x * y)
                    .map(|p| if neg { -p } else { p }),
                Code::Pow(k) => Some(pow(a(0, temps), k)),
                Code::Recip => Some(1.0 / a(0, temps)),
                Code::Powf => Some(math::powf(a(0, temps), a(1, temps))),
                Code::Func(f) => Some(func(f, a(0, temps))),
                Code::Atan2 => Some(math::atan2(a(0, temps), a(1, temps))),
                Code::SinCos { cos } => {
                    let (s, c) = math::sin_cos(a(0, temps));
                    temps[cos] = c;
                    Some(s)
                }
            };
            temps[inst.dst] = v.unwrap_or(match inst.code {
                Code::Mul { .. } => 1.0,
                _ => 0.0,
            });
        }
        for s in &self.stores {
            let v = value(s.value, temps);
            let out = &mut outputs[s.slot][s.index];
            if s.add {
                *out += v;
            } else {
                *out = v;
            }
        }
        self.returns.map_or(0.0, |r| value(r, temps))
    }
}

/// `b^k` as the derive writes it.
#[inline]
pub(crate) fn pow(b: f64, k: i32) -> f64 {
    match k {
        1 => b,
        2 => b * b,
        3 => b * b * b,
        _ => math::powi(b, k),
    }
}

/// A unary function, through `crate::math` as the derive calls it.
pub(crate) fn func(f: Func, a: f64) -> f64 {
    match f {
        Func::Sin => math::sin(a),
        Func::Cos => math::cos(a),
        Func::Tan => math::tan(a),
        Func::Exp => math::exp(a),
        Func::Ln => math::ln(a),
        Func::Sqrt => math::sqrt(a),
        Func::Abs => math::abs(a),
        Func::Tanh => math::tanh(a),
        Func::Signum => math::signum(a),
        Func::Sinh => math::sinh(a),
        Func::Cosh => math::cosh(a),
        Func::Asin => math::asin(a),
        Func::Acos => math::acos(a),
        Func::Softplus => math::softplus(a),
        Func::Logistic => math::logistic(a),
    }
}
