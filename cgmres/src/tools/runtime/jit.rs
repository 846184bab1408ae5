//! The programs compiled to machine code in-process by Cranelift (feature `jit`): one function
//! per program, each temporary an SSA value, the special functions called through
//! `crate::math` (so that the results equal the interpreter's and the derived code's bit for
//! bit) except sine and cosine for |x| ≤ π/4, whose polynomials are inlined with the same
//! operations, and `sqrt` and `abs` as the instructions they are.
//!
//! A compiled function is `extern "C" fn(t, inputs, outputs, params) -> f64`, with `inputs` and
//! `outputs` arrays of pointers to the method's slices in signature order. It reads and writes
//! them without checks: [`Entry::call`] checks every slice's length first.

use alloc::{string::String, vec::Vec};
use std::collections::HashMap;

use cgmres_symbolic::Func;
use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{
    types, AbiParam, InstBuilder, MemFlagsData, Opcode, StackSlotData, StackSlotKind, UserFuncName,
    Value, ValueDef,
};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_codegen::Context;
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, FuncId, Linkage, Module};

use super::program::{Code, Operand, Program};
use crate::math;

/// A compiled program's machine code.
type Function = unsafe extern "C" fn(f64, *const *const f64, *const *mut f64, *const f64) -> f64;

/// A slice shorter than the model's size, reported as the derived code's slicing reports it.
#[cold]
#[inline(never)]
fn too_short() -> ! {
    panic!("a slice shorter than the model's size")
}

/// A compiled program's entry point, with the lengths of the slices it reads and writes (a
/// plain copy: the code stays alive while the [`Compiled`] it came from does).
#[derive(Clone, Copy)]
pub(crate) struct Entry {
    code: Function,
    inputs: [u32; 9],
    outputs: [u32; 4],
    params: u32,
}

impl Entry {
    /// Runs the program after checking every slice against its lengths (a slice too short is
    /// the caller's error, reported as the derived code's slicing reports it).
    #[inline(always)]
    pub(crate) fn call<const I: usize, const O: usize>(
        &self,
        t: f64,
        inputs: [&[f64]; I],
        outputs: [&mut [f64]; O],
        params: &[f64],
    ) -> f64 {
        // (Every method's signature has at most 9 input and 4 output slices.)
        const { assert!(I <= 9 && O <= 4) };
        let mut ins = [core::ptr::null::<f64>(); I];
        let mut outs = [core::ptr::null_mut::<f64>(); O];
        let mut short = params.len() < self.params as usize;
        for k in 0..I {
            short |= inputs[k].len() < self.inputs[k] as usize;
            ins[k] = inputs[k].as_ptr();
        }
        for k in 0..O {
            short |= outputs[k].len() < self.outputs[k] as usize;
            outs[k] = outputs[k].as_mut_ptr();
        }
        if short {
            too_short();
        }
        // SAFETY: every slice the code reads or writes is at least as long as it needs
        // (checked above), the outputs are distinct mutable borrows, `params` holds every
        // parameter it reads, and the code is alive (the model holds its `Compiled`). The
        // inputs and `params` are shared borrows, so nothing writes them while the code runs:
        // its read-only loads of them (see `define`) rely on that.
        unsafe { (self.code)(t, ins.as_ptr(), outs.as_ptr(), params.as_ptr()) }
    }
}

/// The compiled programs, and the module that owns their code (behind a lock only so that the
/// programs can be shared between threads: it is touched once more, to free the code).
pub(crate) struct Compiled {
    module: std::sync::Mutex<Option<JITModule>>,
    entries: Vec<Function>,
}

impl Drop for Compiled {
    fn drop(&mut self) {
        self.entries.clear();
        let module = self.module.get_mut().ok().and_then(Option::take);
        if let Some(module) = module {
            // SAFETY: the entries were just dropped, and nothing else holds a pointer into the
            // module's code.
            unsafe { module.free_memory() };
        }
    }
}

// The math functions the compiled code calls, with the C calling convention.
extern "C" fn jit_powi(x: f64, k: i32) -> f64 {
    math::powi(x, k)
}
extern "C" fn jit_powf(x: f64, y: f64) -> f64 {
    math::powf(x, y)
}
extern "C" fn jit_atan2(y: f64, x: f64) -> f64 {
    math::atan2(y, x)
}
/// Writes sin x and cos x to `out[0]`, `out[1]`, as `math::sin_cos` computes them.
///
/// # Safety
/// `out` points to two writable f64s (a stack slot of the compiled code).
unsafe extern "C" fn jit_sin_cos(x: f64, out: *mut f64) {
    let (s, c) = math::sin_cos(x);
    // SAFETY: the caller's slot holds two f64s.
    unsafe {
        out.write(s);
        out.add(1).write(c);
    }
}

/// Sets `n` f64s from `out` to +0.0.
///
/// # Safety
/// `out` points to `n` writable f64s (an output slice of the compiled code's caller, whose
/// length `Entry::call` checked).
unsafe extern "C" fn jit_zero(out: *mut f64, n: usize) {
    // SAFETY: the caller's slice holds `n` f64s; all-zero bits are +0.0.
    unsafe { out.write_bytes(0, n) }
}

/// An output slice written whole with at least this many +0.0 entries (a Jacobian's or a
/// Hessian's structural zeros) is zero-filled by one call and only its other entries are
/// stored: the same values, with less code to compile (the chain of 10 masses' dense 51 × 51
/// derivatives were most of its compile time).
const ZERO_FILL: usize = 32;

/// Which output slices of `program` [`ZERO_FILL`] applies to: every entry stored exactly once,
/// none added to, at least `ZERO_FILL` of them +0.0.
fn zero_filled(program: &Program) -> Vec<bool> {
    program
        .output_lens
        .iter()
        .enumerate()
        .map(|(slot, &len)| {
            let mut seen = vec![false; len];
            let (mut stored, mut zeros) = (0, 0);
            for st in program.stores.iter().filter(|st| st.slot == slot) {
                if st.add || st.index >= len || core::mem::replace(&mut seen[st.index], true) {
                    return false;
                }
                stored += 1;
                zeros += usize::from(is_zero(st.value));
            }
            stored == len && zeros >= ZERO_FILL
        })
        .collect()
}

/// For each store of `program`, whether it is the only store to its entry.
fn stored_once(program: &Program) -> Vec<bool> {
    let mut count: HashMap<(usize, usize), usize> = HashMap::new();
    for s in &program.stores {
        *count.entry((s.slot, s.index)).or_default() += 1;
    }
    program
        .stores
        .iter()
        .map(|s| count[&(s.slot, s.index)] == 1)
        .collect()
}

/// Whether `v` is the constant +0.0 (bit for bit: −0.0 is stored as it is).
fn is_zero(v: Operand) -> bool {
    matches!(v, Operand::Const(c) if c.to_bits() == 0)
}

macro_rules! unary_entries {
    ($($f:ident => $name:ident),* $(,)?) => {
        $(extern "C" fn $name(x: f64) -> f64 { math::$f(x) })*
        /// The symbol and address of each unary function's entry.
        fn unary_symbols() -> Vec<(&'static str, *const u8)> {
            vec![$((stringify!($name), $name as *const u8)),*]
        }
    };
}

unary_entries! {
    sin => jit_sin, cos => jit_cos, tan => jit_tan, exp => jit_exp, ln => jit_ln,
    tanh => jit_tanh, signum => jit_signum, sinh => jit_sinh, cosh => jit_cosh,
    asin => jit_asin, acos => jit_acos, softplus => jit_softplus, logistic => jit_logistic,
}

/// The entry symbol of a unary function that is called (not an instruction).
fn unary_symbol(f: Func) -> &'static str {
    match f {
        Func::Sin => "jit_sin",
        Func::Cos => "jit_cos",
        Func::Tan => "jit_tan",
        Func::Exp => "jit_exp",
        Func::Ln => "jit_ln",
        Func::Tanh => "jit_tanh",
        Func::Signum => "jit_signum",
        Func::Sinh => "jit_sinh",
        Func::Cosh => "jit_cosh",
        Func::Asin => "jit_asin",
        Func::Acos => "jit_acos",
        Func::Softplus => "jit_softplus",
        Func::Logistic => "jit_logistic",
        // (Instructions: never called.)
        Func::Sqrt | Func::Abs => "",
    }
}

/// Why the programs could not be compiled (the host has no Cranelift back end, or Cranelift
/// refused a function): the model then runs them with the interpreter.
pub(crate) type Failure = String;

impl Compiled {
    /// Compiles every program.
    pub(crate) fn new(programs: &[&Program]) -> Result<Self, Failure> {
        let mut flags = settings::builder();
        let set = |flags: &mut settings::Builder, k: &str, v: &str| {
            flags.set(k, v).map_err(|e| format!("{k}: {e}"))
        };
        set(&mut flags, "opt_level", "speed")?;
        set(&mut flags, "use_colocated_libcalls", "false")?;
        set(&mut flags, "is_pic", "false")?;
        let isa = cranelift_native::builder()
            .map_err(|e| format!("no Cranelift back end for this host: {e}"))?
            .finish(settings::Flags::new(flags))
            .map_err(|e| e.to_string())?;
        let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
        builder.symbol("jit_powi", jit_powi as *const u8);
        builder.symbol("jit_powf", jit_powf as *const u8);
        builder.symbol("jit_atan2", jit_atan2 as *const u8);
        builder.symbol("jit_sin_cos", jit_sin_cos as *const u8);
        builder.symbol("jit_zero", jit_zero as *const u8);
        for (name, f) in unary_symbols() {
            builder.symbol(name, f);
        }
        let mut module = JITModule::new(builder);
        let mut ctx = module.make_context();
        let mut fctx = FunctionBuilderContext::new();
        let mut ids = Vec::with_capacity(programs.len());
        for (k, program) in programs.iter().enumerate() {
            let id = define(&mut module, &mut ctx, &mut fctx, k, program)?;
            ids.push(id);
        }
        module.finalize_definitions().map_err(|e| e.to_string())?;
        let entries = ids
            .into_iter()
            .map(|id| {
                let code = module.get_finalized_function(id);
                // SAFETY: the function was defined with `Entry`'s signature in the platform's
                // default calling convention, which `extern "C"` is.
                unsafe { core::mem::transmute::<*const u8, Function>(code) }
            })
            .collect();
        Ok(Compiled {
            module: std::sync::Mutex::new(Some(module)),
            entries,
        })
    }

    /// Program `k`'s entry point (`program` is the program it was compiled from). A method's
    /// signature has at most 9 input and 4 output slices.
    pub(crate) fn entry(&self, k: usize, program: &Program) -> Entry {
        let len = |v: &[usize], k: usize| v.get(k).map_or(0, |&n| n as u32);
        Entry {
            code: self.entries[k],
            inputs: core::array::from_fn(|i| len(&program.input_lens, i)),
            outputs: core::array::from_fn(|o| len(&program.output_lens, o)),
            params: program.params as u32,
        }
    }
}

/// Declares and defines program `k` as function `m{k}`.
fn define(
    module: &mut JITModule,
    ctx: &mut Context,
    fctx: &mut FunctionBuilderContext,
    k: usize,
    program: &Program,
) -> Result<FuncId, Failure> {
    let ptr = module.target_config().pointer_type();
    let mut sig = module.make_signature();
    sig.params.push(AbiParam::new(types::F64));
    sig.params.extend([AbiParam::new(ptr); 3]);
    sig.returns.push(AbiParam::new(types::F64));
    let id = module
        .declare_function(&format!("m{k}"), Linkage::Local, &sig)
        .map_err(|e| e.to_string())?;
    // The functions the body calls, imported by name.
    let mut unary = module.make_signature();
    unary.params.push(AbiParam::new(types::F64));
    unary.returns.push(AbiParam::new(types::F64));
    let mut binary = unary.clone();
    binary.params.push(AbiParam::new(types::F64));
    let mut powi = unary.clone();
    powi.params.push(AbiParam::new(types::I32));
    let mut zero = module.make_signature();
    zero.params.extend([AbiParam::new(ptr), AbiParam::new(ptr)]);
    let mut sin_cos = module.make_signature();
    sin_cos
        .params
        .extend([AbiParam::new(types::F64), AbiParam::new(ptr)]);
    let mut import = |name: &str, sig: &cranelift_codegen::ir::Signature| {
        module
            .declare_function(name, Linkage::Import, sig)
            .map_err(|e| e.to_string())
    };
    let mut imports: HashMap<&'static str, FuncId> = HashMap::new();
    let filled = zero_filled(program);
    if filled.contains(&true) {
        imports.insert("jit_zero", import("jit_zero", &zero)?);
    }
    for inst in &program.insts {
        let (name, sig) = match inst.code {
            Code::Pow(n) if !(1..=3).contains(&n) => ("jit_powi", &powi),
            Code::Powf => ("jit_powf", &binary),
            Code::Atan2 => ("jit_atan2", &binary),
            Code::SinCos { .. } => ("jit_sin_cos", &sin_cos),
            Code::Func(f) if !matches!(f, Func::Sqrt | Func::Abs) => (unary_symbol(f), &unary),
            _ => continue,
        };
        if !imports.contains_key(name) {
            imports.insert(name, import(name, sig)?);
        }
    }

    ctx.func.signature = sig;
    ctx.func.name = UserFuncName::user(0, id.as_u32());
    let config = module.target_config();
    {
        let mut b = FunctionBuilder::new(&mut ctx.func, fctx);
        let block = b.create_block();
        b.append_block_params_for_function_params(block);
        b.switch_to_block(block);
        let params = b.block_params(block).to_vec();
        let (t, inputs, outputs, pars) = (params[0], params[1], params[2], params[3]);
        let refs: HashMap<&'static str, cranelift_codegen::ir::FuncRef> = imports
            .iter()
            .map(|(name, id)| (*name, module.declare_func_in_func(*id, b.func)))
            .collect();
        // Outputs are read (to add into them) and written; everything else the function reads
        // (the slice tables, the inputs, the parameters) is not written while it runs, so those
        // loads are pure: Cranelift places each at its first use rather than all at the top,
        // which kept every input live across the body and spilled them.
        let flags = MemFlagsData::trusted();
        let fixed = flags.with_readonly().with_can_move();
        let slot =
            b.create_sized_stack_slot(StackSlotData::new(StackSlotKind::ExplicitSlot, 16, 3));
        let mut temps: Vec<Option<Value>> = vec![None; program.temps];
        let mut slices: HashMap<(bool, usize), Value> = HashMap::new();
        let mut loaded: HashMap<(usize, usize), Value> = HashMap::new();
        let mut loaded_params: HashMap<usize, Value> = HashMap::new();
        // v ↦ w where v = −w, so that a sum takes w by a subtraction (see `add`).
        let mut negated: HashMap<Value, Value> = HashMap::new();
        let offset = |i: usize| -> Result<i32, Failure> {
            i32::try_from(8 * i).map_err(|_| String::from("a slice too long to compile"))
        };
        // The address of slice `slot` (an output when `out`), loaded once.
        let mut slice =
            |b: &mut FunctionBuilder, out: bool, slot: usize| -> Result<Value, Failure> {
                if let Some(v) = slices.get(&(out, slot)) {
                    return Ok(*v);
                }
                let base = if out { outputs } else { inputs };
                let v = b.ins().load(ptr, fixed, base, offset(slot)?);
                slices.insert((out, slot), v);
                Ok(v)
            };
        macro_rules! operand {
            ($o:expr) => {{
                let o: Operand = $o;
                match o {
                    Operand::Const(c) => b.ins().f64const(c),
                    Operand::T => t,
                    Operand::Temp(k) => temps[k]
                        .ok_or_else(|| String::from("a temporary read before it is written"))?,
                    Operand::Param(k) => match loaded_params.get(&k) {
                        Some(v) => *v,
                        None => {
                            let v = b.ins().load(types::F64, fixed, pars, offset(k)?);
                            loaded_params.insert(k, v);
                            v
                        }
                    },
                    Operand::Input { slot, index } => match loaded.get(&(slot, index)) {
                        Some(v) => *v,
                        None => {
                            let base = slice(&mut b, false, slot)?;
                            let v = b.ins().load(types::F64, fixed, base, offset(index)?);
                            loaded.insert((slot, index), v);
                            v
                        }
                    },
                }
            }};
        }
        for inst in &program.insts {
            let args = &program.operands[inst.args.clone()];
            let mut vals = Vec::with_capacity(args.len());
            for a in args {
                vals.push(operand!(*a));
            }
            let call = |b: &mut FunctionBuilder, name: &str, args: &[Value]| -> Value {
                let call = b.ins().call(refs[name], args);
                b.inst_results(call)[0]
            };
            let v = match inst.code {
                Code::Add => add(&mut b, &vals, &negated),
                Code::Mul { neg } => {
                    let p = fold(&mut b, &vals, 1.0, |b, x, y| {
                        let (x, y) = constant_last(b, x, y);
                        b.ins().fmul(x, y)
                    });
                    if neg {
                        let v = b.ins().fneg(p);
                        negated.insert(v, p);
                        v
                    } else {
                        p
                    }
                }
                Code::Pow(n) => match n {
                    1 => vals[0],
                    2 => b.ins().fmul(vals[0], vals[0]),
                    3 => {
                        let sq = b.ins().fmul(vals[0], vals[0]);
                        b.ins().fmul(sq, vals[0])
                    }
                    _ => {
                        let n = b.ins().iconst(types::I32, i64::from(n));
                        call(&mut b, "jit_powi", &[vals[0], n])
                    }
                },
                Code::Recip => {
                    let one = b.ins().f64const(1.0);
                    b.ins().fdiv(one, vals[0])
                }
                Code::Powf => call(&mut b, "jit_powf", &vals[..2]),
                Code::Atan2 => call(&mut b, "jit_atan2", &vals[..2]),
                Code::Func(Func::Sqrt) => b.ins().sqrt(vals[0]),
                Code::Func(Func::Abs) => b.ins().fabs(vals[0]),
                Code::Func(f @ (Func::Sin | Func::Cos)) => {
                    let sin = f == Func::Sin;
                    let (s, c) = inline_sin_cos(&mut b, vals[0], (sin, !sin), |b| {
                        let v = call(b, unary_symbol(f), &vals[..1]);
                        (v, v)
                    });
                    if sin {
                        s
                    } else {
                        c
                    }
                }
                Code::Func(f) => call(&mut b, unary_symbol(f), &vals[..1]),
                Code::SinCos { cos } => {
                    let (s, c) = inline_sin_cos(&mut b, vals[0], (true, true), |b| {
                        let at = b.ins().stack_addr(ptr, slot, 0);
                        b.ins().call(refs["jit_sin_cos"], &[vals[0], at]);
                        let s = b.ins().stack_load(ptr, types::F64, slot, 0);
                        (s, b.ins().stack_load(ptr, types::F64, slot, 8))
                    });
                    temps[cos] = Some(c);
                    s
                }
            };
            temps[inst.dst] = Some(v);
        }
        for (slot, _) in filled.iter().enumerate().filter(|(_, f)| **f) {
            let base = slice(&mut b, true, slot)?;
            let n = b.ins().iconst(ptr, program.output_lens[slot] as i64);
            b.ins().call(refs["jit_zero"], &[base, n]);
        }
        let once = stored_once(program);
        for (s, once) in program.stores.iter().zip(once) {
            if filled[s.slot] && is_zero(s.value) {
                continue;
            }
            let value = operand!(s.value);
            let base = slice(&mut b, true, s.slot)?;
            let at = offset(s.index)?;
            let value = if s.add {
                // An entry this program stores once is not written before this load (a
                // zero-filled slice is never added to): the load may then move to where the
                // sum is formed rather than stay above every computation before it (which kept
                // the old value live across them).
                let load_flags = if once { fixed } else { flags };
                let old = b.ins().load(types::F64, load_flags, base, at);
                b.ins().fadd(value, old)
            } else {
                value
            };
            b.ins().store(flags, value, base, at);
        }
        let ret = match program.returns {
            Some(r) => operand!(r),
            None => b.ins().f64const(0.0),
        };
        b.ins().return_(&[ret]);
        b.seal_all_blocks();
        b.finalize(config);
    }
    module
        .define_function(id, ctx)
        .map_err(|e| format!("{e:?}"))?;
    module.clear_context(ctx);
    Ok(id)
}

/// (sin x, cos x) as [`math::sin_cos`] computes them: for |x| ≤ π/4 its polynomials inline (the
/// same operations in the same order, so the same bits, without a call that spills every
/// floating-point register), beyond it and for NaN what `call` emits (the functions of
/// `math`). `want` says which of the two the polynomials compute (the other is then
/// unspecified).
fn inline_sin_cos(
    b: &mut FunctionBuilder,
    x: Value,
    want: (bool, bool),
    call: impl FnOnce(&mut FunctionBuilder) -> (Value, Value),
) -> (Value, Value) {
    let (small, large, join) = (b.create_block(), b.create_block(), b.create_block());
    b.append_block_param(join, types::F64);
    b.append_block_param(join, types::F64);
    let ax = b.ins().fabs(x);
    let quarter = b.ins().f64const(core::f64::consts::FRAC_PI_4);
    let inside = b.ins().fcmp(FloatCC::LessThanOrEqual, ax, quarter);
    b.ins().brif(inside, small, &[], large, &[]);

    b.switch_to_block(small);
    let k = |b: &mut FunctionBuilder, c: f64| b.ins().f64const(c);
    // a + z·c, a and c constants.
    let lin = |b: &mut FunctionBuilder, a: f64, z: Value, c: f64| {
        let (a, c) = (k(b, a), k(b, c));
        let zc = b.ins().fmul(z, c);
        b.ins().fadd(zc, a)
    };
    // p + q·r.
    let madd = |b: &mut FunctionBuilder, p: Value, q: Value, r: Value| {
        let qr = b.ins().fmul(q, r);
        b.ins().fadd(p, qr)
    };
    let z = b.ins().fmul(x, x);
    let z2 = b.ins().fmul(z, z);
    let z4 = b.ins().fmul(z2, z2);
    let tiny = k(b, math::SIN_COS_TINY);
    let tiny = b.ins().fcmp(FloatCC::LessThan, ax, tiny);
    let one = k(b, 1.0);
    let s = if want.0 {
        let [s1, s2, s3, s4, s5, s6, s7, s8] = math::SIN_TAYLOR;
        let (lo, hi) = (lin(b, s1, z, s2), lin(b, s3, z, s4));
        let p = madd(b, lo, z2, hi);
        let (lo, hi) = (lin(b, s5, z, s6), lin(b, s7, z, s8));
        let q = madd(b, lo, z2, hi);
        let ps = madd(b, p, z4, q);
        let yz = b.ins().fmul(x, z);
        let s = madd(b, x, yz, ps);
        b.ins().select(tiny, x, s)
    } else {
        x
    };
    let c = if want.1 {
        let [c1, c2, c3, c4, c5, c6, c7] = math::COS_TAYLOR;
        let (lo, hi) = (lin(b, c1, z, c2), lin(b, c3, z, c4));
        let p = madd(b, lo, z2, hi);
        let (lo, hi) = (lin(b, c5, z, c6), k(b, c7));
        let q = madd(b, lo, z2, hi);
        let pc = madd(b, p, z4, q);
        let half = k(b, 0.5);
        let hz = b.ins().fmul(z, half);
        let w = b.ins().fsub(one, hz);
        let e = b.ins().fsub(one, w);
        let e = b.ins().fsub(e, hz);
        let e = madd(b, e, z2, pc);
        let c = b.ins().fadd(w, e);
        b.ins().select(tiny, one, c)
    } else {
        one
    };
    b.ins().jump(join, &[s.into(), c.into()]);

    b.switch_to_block(large);
    let (s, c) = call(b);
    b.ins().jump(join, &[s.into(), c.into()]);

    b.switch_to_block(join);
    let params = b.block_params(join);
    (params[0], params[1])
}

/// The sum of `vals` left to right, a term −w (`negated`) taken as a subtraction of w: the same
/// value bit for bit (a + (−w) is a − w in IEEE arithmetic, and addition commutes), without
/// materialising the sign mask a negation costs on x86.
fn add(b: &mut FunctionBuilder, vals: &[Value], negated: &HashMap<Value, Value>) -> Value {
    let Some((&first, rest)) = vals.split_first() else {
        return b.ins().f64const(0.0);
    };
    rest.iter().fold(first, |acc, &v| {
        match (negated.get(&acc), negated.get(&v)) {
            (_, Some(&w)) => b.ins().fsub(acc, w),
            (Some(&w), None) => b.ins().fsub(v, w),
            (None, None) => {
                let (acc, v) = constant_last(b, acc, v);
                b.ins().fadd(acc, v)
            }
        }
    })
}

/// The operands of a commutative operation with a constant second: x86 reads a constant from
/// memory as the second operand only, and otherwise builds it in a register (two instructions).
/// The result is the same bits (addition and multiplication commute in IEEE arithmetic).
fn constant_last(b: &FunctionBuilder, x: Value, y: Value) -> (Value, Value) {
    let constant = |v: Value| match b.func.dfg.value_def(v) {
        ValueDef::Result(inst, _) => b.func.dfg.insts[inst].opcode() == Opcode::F64const,
        _ => false,
    };
    if constant(x) && !constant(y) {
        (y, x)
    } else {
        (x, y)
    }
}

/// `vals` combined left to right by `op` (`empty` for none).
fn fold(
    b: &mut FunctionBuilder,
    vals: &[Value],
    empty: f64,
    op: impl Fn(&mut FunctionBuilder, Value, Value) -> Value,
) -> Value {
    match vals.split_first() {
        None => b.ins().f64const(empty),
        Some((first, rest)) => rest.iter().fold(*first, |acc, v| op(b, acc, *v)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tools::runtime::program::{Inst, Store};

    /// A program storing `values` into one output slice of `len` entries (`add` for every
    /// store where `add`).
    fn storing(len: usize, values: &[(usize, f64)], add: bool) -> Program {
        Program {
            stores: values
                .iter()
                .map(|&(index, v)| Store {
                    slot: 0,
                    index,
                    value: Operand::Const(v),
                    add,
                })
                .collect(),
            output_lens: vec![len],
            ..Program::default()
        }
    }

    /// Only a slice stored whole, once per entry, none added to, with enough +0.0 entries is
    /// zero-filled; −0.0 is not a zero to fill.
    #[test]
    fn a_slice_is_zero_filled_only_where_that_writes_what_its_stores_write() {
        let n = 2 * ZERO_FILL;
        let dense: Vec<(usize, f64)> = (0..n).map(|i| (i, (i % 2) as f64)).collect();
        assert_eq!(zero_filled(&storing(n, &dense, false)), [true]);
        // Added to: the old values matter.
        assert_eq!(zero_filled(&storing(n, &dense, true)), [false]);
        // An entry not stored keeps the caller's value.
        assert_eq!(zero_filled(&storing(n, &dense[1..], false)), [false]);
        // An entry stored twice.
        let mut twice = dense.clone();
        twice[1].0 = 0;
        assert_eq!(zero_filled(&storing(n, &twice, false)), [false]);
        // Too few zeros.
        let few: Vec<(usize, f64)> = (0..n).map(|i| (i, (i % 8) as f64)).collect();
        assert_eq!(zero_filled(&storing(n, &few, false)), [false]);
        let negative: Vec<(usize, f64)> = (0..n).map(|i| (i, -0.0)).collect();
        assert_eq!(zero_filled(&storing(n, &negative, false)), [false]);
    }

    /// A zero-filled slice gets the values its stores give, whatever it held.
    #[test]
    fn compiled_zero_filling_writes_the_stores_values() {
        let n = 2 * ZERO_FILL;
        let values: Vec<(usize, f64)> = (0..n)
            .map(|i| (i, if i % 3 == 0 { 1.5 } else { 0.0 }))
            .collect();
        let program = storing(n, &values, false);
        assert_eq!(zero_filled(&program), [true]);
        let compiled = Compiled::new(&[&program]).expect("compiled");
        let entry = compiled.entry(0, &program);
        let mut out = vec![f64::NAN; n];
        entry.call::<0, 1>(0.0, [], [&mut out], &[]);
        let expected: Vec<f64> = values.iter().map(|v| v.1).collect();
        assert_eq!(out, expected);
    }

    /// An entry added to once is loaded where its sum is formed; one added to twice keeps its
    /// loads in order, so that the second addition reads the first one's store.
    #[test]
    fn compiled_additions_add_to_what_the_entry_held_before_each() {
        let mut program = storing(3, &[(0, 1.5), (1, 2.0), (0, 0.25)], true);
        // The first store's value is a product, so that its load has a computation to move past.
        program.insts.push(Inst {
            dst: 0,
            code: Code::Mul { neg: false },
            args: 0..2,
        });
        program.operands = vec![Operand::T, Operand::Const(3.0)];
        program.temps = 1;
        program.stores[0].value = Operand::Temp(0);
        assert_eq!(stored_once(&program), [false, true, false]);
        let compiled = Compiled::new(&[&program]).expect("compiled");
        let entry = compiled.entry(0, &program);
        let mut out = vec![1.0, 2.0, 7.0];
        entry.call::<0, 1>(0.5, [], [&mut out], &[]);
        assert_eq!(out, [1.0 + 1.5 + 0.25, 2.0 + 2.0, 7.0]);
    }

    /// The inlined sine and cosine give `math`'s bits: at both sides of π/4 and 2⁻²⁷, at ±0,
    /// subnormals, large and non-finite arguments, and a sweep of [−1, 1].
    #[test]
    fn compiled_sines_and_cosines_are_maths_bit_for_bit() {
        let x = Operand::Input { slot: 0, index: 0 };
        let inst = |dst: usize, code: Code| Inst {
            dst,
            code,
            args: 0..1,
        };
        let store = |index: usize, temp: usize| Store {
            slot: 0,
            index,
            value: Operand::Temp(temp),
            add: false,
        };
        let program = Program {
            insts: vec![
                inst(0, Code::SinCos { cos: 1 }),
                inst(2, Code::Func(Func::Sin)),
                inst(3, Code::Func(Func::Cos)),
            ],
            operands: vec![x],
            stores: (0..4).map(|k| store(k, k)).collect(),
            temps: 4,
            input_lens: vec![1],
            output_lens: vec![4],
            ..Program::default()
        };
        let compiled = Compiled::new(&[&program]).expect("compiled");
        let entry = compiled.entry(0, &program);
        let quarter = core::f64::consts::FRAC_PI_4;
        let tiny = math::SIN_COS_TINY;
        let mut xs = vec![
            0.0,
            -0.0,
            5e-324,
            -1e-310,
            1e-20,
            tiny,
            f64::from_bits(tiny.to_bits() - 1),
            f64::from_bits(tiny.to_bits() + 1),
            quarter,
            -quarter,
            f64::from_bits(quarter.to_bits() - 1),
            f64::from_bits(quarter.to_bits() + 1),
            1.0,
            -3.0,
            1e6,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..10_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            xs.push(2.0 * (state >> 11) as f64 / (1u64 << 53) as f64 - 1.0);
        }
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        for x in xs {
            let mut out = [0.0; 4];
            entry.call::<1, 1>(0.0, [&[x]], [&mut out], &[]);
            let (s, c) = math::sin_cos(x);
            let expected = [s, c, math::sin(x), math::cos(x)];
            for (k, (&got, &want)) in out.iter().zip(&expected).enumerate() {
                assert!(
                    same(got, want),
                    "x = {x:e}, output {k}: {got:e} against {want:e}"
                );
            }
        }
    }
}
