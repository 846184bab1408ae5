//! Reverse-mode symbolic differentiation on the DAG: one backward sweep gives the gradient of a
//! scalar with respect to every symbol, with the adjoints of shared nodes shared.

use std::collections::HashMap;

use crate::ir::{Func, Graph, Id, Node, Sym};

/// The gradient of `root` with respect to `wrt` (zero where it does not depend on one).
pub fn gradient(g: &mut Graph, root: Id, wrt: &[Sym]) -> Vec<Id> {
    let order = g.reachable(&[root]);
    let mut adj: HashMap<Id, Vec<Id>> = HashMap::new();
    adj.insert(root, vec![g.constant(1.0)]);
    let mut done: HashMap<Id, Id> = HashMap::new();
    for &n in order.iter().rev() {
        let Some(terms) = adj.remove(&n) else {
            continue;
        };
        let a = g.add(&terms);
        done.insert(n, a);
        if g.as_const(a) == Some(0.0) {
            continue;
        }
        for (child, local) in partials(g, n) {
            let contrib = g.mul(&[a, local]);
            adj.entry(child).or_default().push(contrib);
        }
    }
    wrt.iter()
        .map(|s| {
            let id = g.sym(*s);
            match done.get(&id) {
                Some(&a) => a,
                None => g.constant(0.0),
            }
        })
        .collect()
}

/// (child, ∂node/∂child) for each child of `n`.
fn partials(g: &mut Graph, n: Id) -> Vec<(Id, Id)> {
    let node = g.node(n).clone();
    match node {
        Node::Const(_) | Node::Sym(_) => vec![],
        Node::Add(ts) => {
            let one = g.constant(1.0);
            ts.into_iter().map(|t| (t, one)).collect()
        }
        Node::Mul(fs) => (0..fs.len())
            .map(|i| {
                let others: Vec<Id> = fs
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, &f)| f)
                    .collect();
                (fs[i], g.mul(&others))
            })
            .collect(),
        Node::Powi(a, k) => {
            let c = g.constant(k as f64);
            let p = g.powi(a, k - 1);
            vec![(a, g.mul(&[c, p]))]
        }
        Node::Powf(a, b) => {
            // d(a^b) = a^b·(b/a·da + ln a·db)
            let ba = g.div(b, a);
            let da = g.mul(&[n, ba]);
            let ln = g.func(Func::Ln, a);
            let db = g.mul(&[n, ln]);
            vec![(a, da), (b, db)]
        }
        Node::Func(f, a) => {
            let d = match f {
                Func::Sin => g.func(Func::Cos, a),
                Func::Cos => {
                    let s = g.func(Func::Sin, a);
                    g.neg(s)
                }
                Func::Tan => {
                    let one = g.constant(1.0);
                    let t2 = g.powi(n, 2);
                    g.add(&[one, t2])
                }
                Func::Exp => n,
                Func::Ln => g.powi(a, -1),
                Func::Sqrt => {
                    let half = g.constant(0.5);
                    let inv = g.powi(n, -1);
                    g.mul(&[half, inv])
                }
                Func::Abs => g.func(Func::Signum, a),
                Func::Tanh => {
                    let one = g.constant(1.0);
                    let t2 = g.powi(n, 2);
                    g.sub(one, t2)
                }
                Func::Signum => g.constant(0.0),
                Func::Sinh => g.func(Func::Cosh, a),
                Func::Cosh => g.func(Func::Sinh, a),
                Func::Asin | Func::Acos => {
                    // ±(1 − a²)^(−1/2)
                    let one = g.constant(1.0);
                    let a2 = g.powi(a, 2);
                    let r = g.sub(one, a2);
                    let s = g.func(Func::Sqrt, r);
                    let inv = g.powi(s, -1);
                    if f == Func::Asin {
                        inv
                    } else {
                        g.neg(inv)
                    }
                }
                Func::Softplus => g.func(Func::Logistic, a),
                Func::Logistic => {
                    let one = g.constant(1.0);
                    let c = g.sub(one, n);
                    g.mul(&[n, c])
                }
            };
            vec![(a, d)]
        }
        Node::Atan2(y, x) => {
            let x2 = g.powi(x, 2);
            let y2 = g.powi(y, 2);
            let r2 = g.add(&[x2, y2]);
            let dy = g.div(x, r2);
            let ny = g.neg(y);
            let dx = g.div(ny, r2);
            vec![(y, dy), (x, dx)]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd(g: &Graph, e: Id, at: &[f64], k: usize) -> f64 {
        let h = 1e-6;
        let val = |d: f64| {
            g.eval(e, &|s| match s {
                Sym::X(i) => at[i] + if i == k { d } else { 0.0 },
                _ => 0.0,
            })
        };
        (val(h) - val(-h)) / (2.0 * h)
    }

    #[test]
    fn gradients_match_finite_differences() {
        let mut g = Graph::default();
        let x = g.sym(Sym::X(0));
        let y = g.sym(Sym::X(1));
        let z = g.sym(Sym::X(2));
        // sin(x)·y³/z + exp(x·y) + sqrt(z)·ln(z) + atan2(y, x) + tanh(x)·|y| + z^x + tan(y)
        let s = g.func(Func::Sin, x);
        let y3 = g.powi(y, 3);
        let t1 = g.mul(&[s, y3]);
        let t1 = g.div(t1, z);
        let xy = g.mul(&[x, y]);
        let t2 = g.func(Func::Exp, xy);
        let sq = g.func(Func::Sqrt, z);
        let ln = g.func(Func::Ln, z);
        let t3 = g.mul(&[sq, ln]);
        let t4 = g.atan2(y, x);
        let th = g.func(Func::Tanh, x);
        let ab = g.func(Func::Abs, y);
        let t5 = g.mul(&[th, ab]);
        let t6 = g.powf(z, x);
        let t7 = g.func(Func::Tan, y);
        // sinh(x)·cosh(y) + asin(x) + acos(x·y) + softplus(y)·logistic(z)
        let sh = g.func(Func::Sinh, x);
        let ch = g.func(Func::Cosh, y);
        let t8 = g.mul(&[sh, ch]);
        let t9 = g.func(Func::Asin, x);
        let t10 = g.func(Func::Acos, xy);
        let sp = g.func(Func::Softplus, y);
        let lg = g.func(Func::Logistic, z);
        let t11 = g.mul(&[sp, lg]);
        let e = g.add(&[t1, t2, t3, t4, t5, t6, t7, t8, t9, t10, t11]);
        let at = [0.4, -0.7, 1.3];
        let grad = gradient(&mut g, e, &[Sym::X(0), Sym::X(1), Sym::X(2), Sym::U(0)]);
        for (k, &d) in grad.iter().enumerate().take(3) {
            let exact = g.eval(d, &|s| match s {
                Sym::X(i) => at[i],
                _ => 0.0,
            });
            let approx = fd(&g, e, &at, k);
            assert!(
                (exact - approx).abs() < 1e-7 * (1.0 + approx.abs()),
                "∂/∂x{k}: {exact} vs {approx}"
            );
        }
        assert_eq!(g.as_const(grad[3]), Some(0.0));
    }
}
