//! Factoring: `a·b + a·c → a·(b + c)`, greedily, so that sums of products (which reverse-mode
//! adjoints are) share their common factors instead of multiplying them out term by term.
//!
//! The graph's constructors already fold constants, apply identities, flatten sums and products
//! and collect coefficients and powers; this pass runs on the outputs before scheduling.

use std::collections::HashMap;

use crate::ir::{Graph, Id, Node};

/// Factors every node reachable from `root`; memoised across calls through `memo`.
pub fn factor(g: &mut Graph, root: Id, memo: &mut HashMap<Id, Id>) -> Id {
    if let Some(&r) = memo.get(&root) {
        return r;
    }
    let node = g.node(root).clone();
    let out = match node {
        Node::Const(_) | Node::Sym(_) => root,
        Node::Add(ts) => {
            let ts: Vec<Id> = ts.iter().map(|&t| factor(g, t, memo)).collect();
            factor_sum(g, ts)
        }
        Node::Mul(fs) => {
            let fs: Vec<Id> = fs.iter().map(|&f| factor(g, f, memo)).collect();
            g.mul(&fs)
        }
        Node::Powi(a, k) => {
            let a = factor(g, a, memo);
            g.powi(a, k)
        }
        Node::Powf(a, b) => {
            let (a, b) = (factor(g, a, memo), factor(g, b, memo));
            g.powf(a, b)
        }
        Node::Func(f, a) => {
            let a = factor(g, a, memo);
            g.func(f, a)
        }
        Node::Atan2(y, x) => {
            let (y, x) = (factor(g, y, memo), factor(g, x, memo));
            g.atan2(y, x)
        }
    };
    memo.insert(root, out);
    out
}

/// The factors of a term (constants included).
fn factors_of(g: &Graph, t: Id) -> Vec<Id> {
    match g.node(t) {
        Node::Mul(fs) => fs.clone(),
        _ => vec![t],
    }
}

/// A term without one occurrence of its factor `f` (removed from the list, not divided out:
/// dividing would rebuild products that the constructors flatten differently).
fn without_factor(g: &mut Graph, t: Id, f: Id) -> Id {
    let mut fs = factors_of(g, t);
    if let Some(p) = fs.iter().position(|&x| x == f) {
        fs.remove(p);
    }
    if fs.is_empty() {
        g.constant(1.0)
    } else {
        g.mul(&fs)
    }
}

/// Factors a sum: pulls out the non-constant factor shared by the most terms, then factors the
/// terms with it and the terms without it separately. Each recursion has fewer factors or fewer
/// terms, so it terminates.
fn factor_sum(g: &mut Graph, terms: Vec<Id>) -> Id {
    let mut count: HashMap<Id, usize> = HashMap::new();
    for &t in &terms {
        let mut fs: Vec<Id> = factors_of(g, t)
            .into_iter()
            .filter(|&f| g.as_const(f).is_none())
            .collect();
        fs.sort_unstable();
        fs.dedup();
        for f in fs {
            *count.entry(f).or_default() += 1;
        }
    }
    // The most shared factor; ties go to the lowest id, for a deterministic expansion.
    let best = count
        .iter()
        .filter(|&(_, &c)| c >= 2)
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map(|(&f, _)| f);
    let Some(f) = best else {
        return g.add(&terms);
    };
    let (mut with, mut rest) = (Vec::new(), Vec::new());
    for t in terms {
        if factors_of(g, t).contains(&f) {
            with.push(without_factor(g, t, f));
        } else {
            rest.push(t);
        }
    }
    let inner = factor_sum(g, with);
    let shared = g.mul(&[f, inner]);
    if rest.is_empty() {
        return shared;
    }
    let rest = factor_sum(g, rest);
    g.add(&[shared, rest])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Func, Sym};

    fn values(s: Sym) -> f64 {
        match s {
            Sym::X(i) => [0.7, -1.1, 0.3, 2.5][i],
            _ => 0.0,
        }
    }

    #[test]
    fn pulls_out_common_factors_and_keeps_the_value() {
        let mut g = Graph::default();
        let [a, b, c, d] = [0, 1, 2, 3].map(|i| g.sym(Sym::X(i)));
        // 3·a·b·c + a·b·d + a·c  →  a·(b·(3c + d) + c)
        let three = g.constant(3.0);
        let t1 = g.mul(&[three, a, b, c]);
        let t2 = g.mul(&[a, b, d]);
        let t3 = g.mul(&[a, c]);
        let e = g.add(&[t1, t2, t3]);
        let mut memo = HashMap::new();
        let f = factor(&mut g, e, &mut memo);
        assert!((g.eval(e, &values) - g.eval(f, &values)).abs() < 1e-14);
        match g.node(f) {
            Node::Mul(fs) => assert!(fs.contains(&a)),
            other => panic!("not factored: {other:?}"),
        }
    }

    #[test]
    fn reciprocals_of_products_factor_without_growing() {
        // The case that once looped: factors that are reciprocals of products.
        let mut g = Graph::default();
        let [a, b, c, d] = [0, 1, 2, 3].map(|i| g.sym(Sym::X(i)));
        let s = g.add(&[a, b]);
        let sc = g.mul(&[s, c]);
        let inv = g.powi(sc, -1);
        let sn = g.func(Func::Sin, d);
        let t1 = g.mul(&[s, inv, sn, a]);
        let t2 = g.mul(&[s, inv, b]);
        let t3 = g.mul(&[inv, d]);
        let e = g.add(&[t1, t2, t3]);
        let mut memo = HashMap::new();
        let f = factor(&mut g, e, &mut memo);
        assert!((g.eval(e, &values) - g.eval(f, &values)).abs() < 1e-12);
    }
}
