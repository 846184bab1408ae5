//! Shares pairs of factors among the products of one block: where several products contain
//! the same two factors (reverse mode writes many `a·b·c·…` with common parts), the pair is
//! multiplied once and the products use it. Greedy: the pair in the most products first, until
//! no pair is in two.
//!
//! Pairs are formed only among factors free of the multipliers and seeds (λ, μ, v): those
//! are what the stage recursions carry from one stage to the next, so they enter each product
//! last (a pair holding one would put a multiplication more on the recursion's critical path).
//! For the same reason a planned product lists its shared pairs first and its late factors
//! last.
//!
//! The graph keeps products flat (its constructors would merge a product into its parent), so
//! the pairing is a plan for the scheduler, not a rewrite of the graph.

use std::collections::{BTreeMap, HashMap};

use crate::ir::{Graph, Id, Node, Sym};

/// A factor of a planned product: a graph node, or a shared pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Operand {
    Node(Id),
    Pair(usize),
}

/// The shared pairs, in the order made (a pair's operands are nodes or earlier pairs), and the
/// non-constant operands of every product of the block.
#[derive(Debug, Default)]
pub struct Pairing {
    pub pairs: Vec<(Operand, Operand)>,
    pub products: HashMap<Id, Vec<Operand>>,
}

/// Plans the pairs for the products among `order` (nodes for which `skip` holds are not
/// computed in this block and are left alone).
pub fn share_pairs(g: &Graph, order: &[Id], skip: impl Fn(Id) -> bool) -> Pairing {
    // Whether a node depends on a multiplier or seed (children come first in `order`).
    let mut late: HashMap<Id, bool> = HashMap::new();
    for &n in order {
        let l = !skip(n)
            && match g.node(n) {
                Node::Sym(s) => matches!(s, Sym::Lam(_) | Sym::Mu(_) | Sym::V(_)),
                _ => g.children(n).iter().any(|c| late.get(c) == Some(&true)),
            };
        late.insert(n, l);
    }
    let is_late = |o: &Operand| matches!(o, Operand::Node(n) if late.get(n) == Some(&true));
    let mut products: Vec<(Id, Vec<Operand>)> = order
        .iter()
        .filter(|&&n| !skip(n))
        .filter_map(|&n| match g.node(n) {
            Node::Mul(fs) => {
                let ops: Vec<Operand> = fs
                    .iter()
                    .filter(|&&f| g.as_const(f).is_none())
                    .map(|&f| Operand::Node(f))
                    .collect();
                Some((n, ops))
            }
            _ => None,
        })
        .collect();
    let mut pairs = Vec::new();
    loop {
        let mut count: BTreeMap<(Operand, Operand), usize> = BTreeMap::new();
        for (_, ops) in products.iter().filter(|(_, ops)| ops.len() >= 2) {
            let early: Vec<Operand> = ops.iter().copied().filter(|o| !is_late(o)).collect();
            for (i, &a) in early.iter().enumerate() {
                for &b in &early[i + 1..] {
                    *count.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
        }
        // The most shared pair; among equals, the first in order (deterministic output).
        let best = count.iter().fold(
            None,
            |best: Option<(&(Operand, Operand), usize)>, (k, &c)| match best {
                Some((_, bc)) if bc >= c => best,
                _ => Some((k, c)),
            },
        );
        let Some((&(a, b), c)) = best else { break };
        if c < 2 {
            break;
        }
        let p = Operand::Pair(pairs.len());
        pairs.push((a, b));
        for (_, ops) in &mut products {
            if ops.contains(&a) && ops.contains(&b) {
                ops.retain(|&o| o != a && o != b);
                ops.insert(0, p);
            }
        }
    }
    // Late factors last (stable: the rest keep their order).
    for (_, ops) in &mut products {
        ops.sort_by_key(|o| is_late(o));
    }
    Pairing {
        pairs,
        products: products.into_iter().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::Sym;

    #[test]
    fn costates_are_not_paired_and_come_last() {
        let mut g = Graph::default();
        let (a, b) = (g.sym(Sym::X(0)), g.sym(Sym::X(1)));
        let l = g.sym(Sym::Lam(0));
        let abl = g.mul(&[a, b, l]);
        let al = g.mul(&[a, l]);
        let order = g.reachable(&[abl, al]);
        let plan = share_pairs(&g, &order, |_| false);
        assert!(plan.pairs.is_empty(), "{:?}", plan.pairs);
        assert_eq!(plan.products[&abl].last(), Some(&Operand::Node(l)));
        assert_eq!(plan.products[&al].last(), Some(&Operand::Node(l)));
    }

    #[test]
    fn a_pair_in_three_products_is_made_once() {
        let mut g = Graph::default();
        let [a, b, c, d] = [0, 1, 2, 3].map(|i| g.sym(Sym::X(i)));
        let abc = g.mul(&[a, b, c]);
        let abd = g.mul(&[a, b, d]);
        let ab2 = g.mul(&[a, b]);
        let cd = g.mul(&[c, d]);
        let order = g.reachable(&[abc, abd, ab2, cd]);
        let plan = share_pairs(&g, &order, |_| false);
        assert_eq!(plan.pairs, vec![(Operand::Node(a), Operand::Node(b))]);
        let p = Operand::Pair(0);
        assert_eq!(plan.products[&abc], vec![p, Operand::Node(c)]);
        assert_eq!(plan.products[&abd], vec![p, Operand::Node(d)]);
        assert_eq!(plan.products[&ab2], vec![p]);
        assert_eq!(plan.products[&cd], vec![Operand::Node(c), Operand::Node(d)]);
    }
}
