//! A hash-consing circuit builder: identical subexpressions get one node, and products or
//! sums with the constants 0 and 1 fold away.

use crate::compiled::Node;
use std::collections::HashMap;

/// Builds a circuit node by node, in topological order by construction.
#[derive(Default)]
pub struct Builder {
    /// The nodes so far.
    pub nodes: Vec<Node>,
    index: HashMap<Node, u32>,
}

impl Builder {
    /// The node, shared if it exists already.
    pub fn node(&mut self, n: Node) -> u32 {
        // Operands are put in a canonical order so that a*b and b*a are one node.
        let n = match n {
            Node::Add(a, b) if a > b => Node::Add(b, a),
            Node::Mul(a, b) if a > b => Node::Mul(b, a),
            n => n,
        };
        if let Some(&k) = self.index.get(&n) {
            return k;
        }
        let k = self.nodes.len() as u32;
        self.nodes.push(n);
        self.index.insert(n, k);
        k
    }

    /// The constant 0.
    pub fn zero(&mut self) -> u32 {
        self.node(Node::Zero)
    }

    /// The constant 1.
    pub fn one(&mut self) -> u32 {
        self.node(Node::One)
    }

    fn is(&self, k: u32, n: Node) -> bool {
        self.nodes[k as usize] == n
    }

    /// `a + b`, folding zeros.
    pub fn add(&mut self, a: u32, b: u32) -> u32 {
        if self.is(a, Node::Zero) {
            return b;
        }
        if self.is(b, Node::Zero) {
            return a;
        }
        self.node(Node::Add(a, b))
    }

    /// `a * b`, folding zeros and ones.
    pub fn mul(&mut self, a: u32, b: u32) -> u32 {
        if self.is(a, Node::Zero) || self.is(b, Node::Zero) {
            return self.zero();
        }
        if self.is(a, Node::One) {
            return b;
        }
        if self.is(b, Node::One) {
            return a;
        }
        self.node(Node::Mul(a, b))
    }

    /// The sum of `xs` as a balanced tree (shallow circuits schedule better in hardware).
    pub fn sum(&mut self, xs: &[u32]) -> u32 {
        match self.balanced(xs, Builder::add) {
            Some(k) => k,
            None => self.zero(),
        }
    }

    /// The product of `xs` as a balanced tree.
    pub fn product(&mut self, xs: &[u32]) -> u32 {
        match self.balanced(xs, Builder::mul) {
            Some(k) => k,
            None => self.one(),
        }
    }

    /// Folds `xs` with `op` as a balanced binary tree; `None` for no operands.
    fn balanced(&mut self, xs: &[u32], op: fn(&mut Builder, u32, u32) -> u32) -> Option<u32> {
        match xs {
            [] => None,
            [x] => Some(*x),
            _ => {
                let (l, r) = xs.split_at(xs.len() / 2);
                let l = self.balanced(l, op)?;
                let r = self.balanced(r, op)?;
                Some(op(self, l, r))
            }
        }
    }
}
