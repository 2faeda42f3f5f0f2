//! The Verilog core's microprogram: each slice plan as single-assignment operations (the
//! forward pass; the adjoint pass pruned to the nodes the posterior reads, the decision
//! variable's marginals being the only ones the core reports or decides by; the
//! normalisation), list-scheduled onto K lanes. Each lane adds, multiplies or gates one
//! pair of words a cycle and writes its own memory bank; each bank has two read ports, one
//! per operand side, so a cycle reads at most two addresses from a bank. A result can be
//! read `LATENCY` cycles after its operation issues (fetch, read, multiply, write).
//!
//! Why the order of the adjoint sums may differ from `compiled::backward`'s: sums are exact
//! in Q1.N (no rounding) and never saturate in the datapath's word (the range analysis,
//! `fixed_point_sound`), so any order gives the same bits; every product is rounded once,
//! as in the Rust core.

use crate::compiled::filter::PlanRef;
use crate::compiled::{ABSENT, Node};

/// Cycles from an operation's issue to the first issue that can read its result.
pub const LATENCY: usize = 3;

/// A lane's operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// a + b.
    Add,
    /// a * b, rounded to nearest (ties up).
    Mul,
    /// a when indicator `ind` is set, else 0: a product with an indicator.
    Gate,
    /// a times the slice's reciprocal of P(e), rounded (lane 0 only).
    MulInv,
    /// `MulInv`, then at most 1: a posterior (lane 0 only).
    MulInvClamp,
}

impl Op {
    /// The opcode in the microinstruction (0 is no operation).
    pub fn code(self) -> u64 {
        match self {
            Op::Add => 1,
            Op::Mul => 2,
            Op::Gate => 3,
            Op::MulInv => 4,
            Op::MulInvClamp => 5,
        }
    }
    fn lane0_only(self) -> bool {
        matches!(self, Op::MulInv | Op::MulInvClamp)
    }
}

/// Where a value lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Home {
    /// The same address in every bank (constants, written at configuration).
    Everywhere(usize),
    /// One bank and address.
    At(usize, usize),
}

/// One single-assignment operation: `out = op(a, b)`, to bank 0's `fixed` address when set.
#[derive(Clone, Copy, Debug)]
struct Instr {
    op: Op,
    a: usize,
    b: usize,
    ind: u32,
    out: usize,
    fixed: Option<usize>,
}

/// What one lane does in a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slot {
    /// The operation.
    pub op: Op,
    /// The bank operand a is read from (its side-0 port).
    pub a_bank: usize,
    /// The bank operand b is read from (its side-1 port).
    pub b_bank: usize,
    /// The indicator of a `Gate`.
    pub ind: u32,
    /// The address in the lane's own bank the result is written to.
    pub dst: usize,
}

/// One microinstruction: the banks' read addresses and the lanes' operations.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cycle {
    /// Per bank, the address each read port reads.
    pub ports: Vec<[Option<usize>; 2]>,
    /// Per lane, its operation.
    pub lanes: Vec<Option<Slot>>,
}

/// Bank 0's fixed words and the constants every bank holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// P(e_t | past) of the last forward pass (bank 0).
    pub root: usize,
    /// The belief (bank 0), written by the host and by the normalisation.
    pub belief: usize,
    /// The marginals, one per indicator (bank 0); only `posterior`'s are computed.
    pub marginals: usize,
    /// The decision variable's indicators, `posterior.0..posterior.1`: the marginals the
    /// core reads (the posterior the host reads, the argmax and the threshold rules).
    pub posterior: (usize, usize),
    /// 0, then 1, then slice 0's and the transition's parameters (every bank).
    pub consts: usize,
    /// The first address of the single-assignment values.
    pub free: usize,
}

/// The scheduled program of one slice plan: three segments run one after the other.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanProgram {
    /// The forward pass (ends with P(e) in `Layout::root`).
    pub forward: Vec<Cycle>,
    /// The adjoint pass.
    pub backward: Vec<Cycle>,
    /// Marginals and the next belief, from the reciprocal of P(e).
    pub normalise: Vec<Cycle>,
    /// Words each bank needs.
    pub depth: usize,
    /// Operations scheduled.
    pub operations: usize,
}

struct Builder {
    homes: Vec<Option<Home>>,
    instrs: Vec<Instr>,
}

impl Builder {
    fn value(&mut self, home: Option<Home>) -> usize {
        self.homes.push(home);
        self.homes.len() - 1
    }
    fn emit(&mut self, op: Op, a: usize, b: usize, ind: u32, fixed: Option<usize>) -> usize {
        let out = self.value(None);
        self.instrs.push(Instr { op, a, b, ind, out, fixed });
        out
    }
    /// The sum of `terms` as a balanced tree (sums are exact, so the shape is free).
    fn sum(&mut self, mut terms: Vec<usize>, zero: usize) -> usize {
        if terms.is_empty() {
            return zero;
        }
        while terms.len() > 1 {
            let next = terms
                .chunks(2)
                .map(|p| if p.len() == 2 { self.emit(Op::Add, p[0], p[1], 0, None) } else { p[0] })
                .collect();
            terms = next;
        }
        terms[0]
    }
}

/// A node's forward value: a value, or an indicator (which only gates).
#[derive(Clone, Copy)]
enum Src {
    Val(usize),
    Ind(u32),
}

/// Builds and schedules `p` on `lanes` lanes; its parameters are at `params` in every bank.
pub fn plan_program<T>(p: &PlanRef<'_, T>, params: usize, l: &Layout, lanes: usize) -> PlanProgram {
    let mut b = Builder { homes: Vec::new(), instrs: Vec::new() };
    let zero = b.value(Some(Home::Everywhere(l.consts)));
    let one = b.value(Some(Home::Everywhere(l.consts + 1)));
    let mut src = b.leaves(p, params, l, (zero, one));
    let outputs = b.forward(p, l, &mut src, (zero, one));
    let forward_end = b.instrs.len();
    let adjoint = b.adjoint(p, &src, l.posterior, (zero, one));
    let backward_end = b.instrs.len();
    // The normalisation: marginal k = min(1, adjoint * indicator / P(e)), belief = output / P(e).
    for (k, &node) in p.indicator_node.iter().enumerate().filter(|&(k, _)| (l.posterior.0..l.posterior.1).contains(&k))
    {
        let x = match node {
            ABSENT => zero,
            nd => {
                let d = adjoint.get(nd as usize).copied().unwrap_or(zero);
                b.emit(Op::Gate, d, d, k as u32, None)
            }
        };
        b.emit(Op::MulInvClamp, x, x, 0, Some(l.marginals + k));
    }
    for (i, &o) in outputs.iter().enumerate() {
        b.emit(Op::MulInv, o, o, 0, Some(l.belief + i));
    }
    let operations = b.instrs.len();
    let mut next = vec![l.free; lanes];
    let mut homes = b.homes;
    let forward = schedule(&b.instrs[..forward_end], &mut homes, &mut next);
    let backward = schedule(&b.instrs[forward_end..backward_end], &mut homes, &mut next);
    let normalise = schedule(&b.instrs[backward_end..], &mut homes, &mut next);
    PlanProgram { forward, backward, normalise, depth: next.into_iter().max().unwrap_or(l.free), operations }
}

impl Builder {
    /// The leaves' values where they live (constants, parameters, the belief); indicators
    /// stay indicators; sums and products are filled by `forward`.
    fn leaves<T>(&mut self, p: &PlanRef<'_, T>, params: usize, l: &Layout, (zero, one): (usize, usize)) -> Vec<Src> {
        p.nodes
            .iter()
            .map(|node| match *node {
                Node::Zero => Src::Val(zero),
                Node::One => Src::Val(one),
                Node::Param(i) => Src::Val(self.value(Some(Home::Everywhere(params + i as usize)))),
                Node::Belief(i) => Src::Val(self.value(Some(Home::At(0, l.belief + i as usize)))),
                Node::Indicator(i) => Src::Ind(i),
                Node::Add(..) | Node::Mul(..) => Src::Val(usize::MAX),
            })
            .collect()
    }

    /// An indicator outside a product becomes a word first.
    fn word(&mut self, s: Src, one: usize) -> usize {
        match s {
            Src::Val(v) => v,
            Src::Ind(j) => self.emit(Op::Gate, one, one, j, None),
        }
    }

    /// The forward pass: every sum and product (the root into its fixed address); returns
    /// the outputs' values.
    fn forward<T>(
        &mut self,
        p: &PlanRef<'_, T>,
        l: &Layout,
        src: &mut [Src],
        (zero, one): (usize, usize),
    ) -> Vec<usize> {
        let root = p.root as usize;
        for (k, node) in p.nodes.iter().enumerate() {
            let fixed = (k == root).then_some(l.root);
            let (x, y) = match *node {
                Node::Add(x, y) | Node::Mul(x, y) => (x as usize, y as usize),
                _ => continue,
            };
            let v = match (*node, src[x], src[y]) {
                (Node::Mul(..), Src::Val(a), Src::Ind(j)) | (Node::Mul(..), Src::Ind(j), Src::Val(a)) => {
                    self.emit(Op::Gate, a, a, j, fixed)
                }
                (Node::Mul(..), sa, Src::Ind(j)) => {
                    let a = self.word(sa, one);
                    self.emit(Op::Gate, a, a, j, fixed)
                }
                (node, sa, sb) => {
                    let (a, c) = (self.word(sa, one), self.word(sb, one));
                    let op = if matches!(node, Node::Add(..)) { Op::Add } else { Op::Mul };
                    self.emit(op, a, c, 0, fixed)
                }
            };
            src[k] = Src::Val(v);
        }
        if !matches!(p.nodes.get(root), Some(Node::Add(..) | Node::Mul(..))) {
            let r = match src.get(root) {
                Some(&s) => self.word(s, one),
                None => zero,
            };
            self.emit(Op::Add, r, zero, 0, Some(l.root));
        }
        // An output that is a belief leaf is read after the normalisation overwrites it: copy.
        p.outputs
            .iter()
            .map(|&o| match p.nodes.get(o as usize) {
                Some(Node::Belief(_)) => {
                    let v = self.word(src[o as usize], one);
                    self.emit(Op::Add, v, zero, 0, None)
                }
                _ => src.get(o as usize).map_or(zero, |&s| self.word(s, one)),
            })
            .collect()
    }

    /// The adjoint pass over the nodes one of `seeds`' indicators lies under: each node's adjoint.
    fn adjoint<T>(
        &mut self,
        p: &PlanRef<'_, T>,
        src: &[Src],
        seeds: (usize, usize),
        (zero, one): (usize, usize),
    ) -> Vec<usize> {
        let (n, root) = (p.nodes.len(), p.root as usize);
        let mut need = vec![false; n];
        for k in 0..n {
            need[k] = match p.nodes[k] {
                Node::Indicator(i) => (seeds.0..seeds.1).contains(&(i as usize)),
                Node::Add(x, y) | Node::Mul(x, y) => need[x as usize] || need[y as usize],
                _ => false,
            };
        }
        let mut terms: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut adjoint = vec![zero; n];
        for k in (0..n).rev() {
            if !need[k] || k > root {
                continue;
            }
            let d = if k == root { one } else { self.sum(std::mem::take(&mut terms[k]), zero) };
            adjoint[k] = d;
            match p.nodes[k] {
                Node::Add(x, y) => {
                    for c in [x as usize, y as usize] {
                        if need[c] {
                            terms[c].push(d);
                        }
                    }
                }
                Node::Mul(x, y) => {
                    let (x, y) = (x as usize, y as usize);
                    for (c, other) in [(x, y), (y, x)] {
                        if !need[c] {
                            continue;
                        }
                        let t = match src[other] {
                            Src::Val(v) => self.emit(Op::Mul, d, v, 0, None),
                            Src::Ind(j) => self.emit(Op::Gate, d, d, j, None),
                        };
                        terms[c].push(t);
                    }
                }
                _ => {}
            }
        }
        adjoint
    }
}

/// Per bank, the address each read port reads this cycle.
type Ports = Vec<[Option<usize>; 2]>;

/// Whether `home` can be read on `side` this cycle; the bank it is read from.
fn port(ports: &[[Option<usize>; 2]], home: Home, side: usize) -> Option<(usize, usize)> {
    let fits = |bank: usize, addr: usize| ports[bank][side].is_none_or(|a| a == addr);
    match home {
        Home::At(bank, addr) => fits(bank, addr).then_some((bank, addr)),
        Home::Everywhere(addr) => {
            // A bank already reading the address first, so the port is shared.
            let shared = (0..ports.len()).find(|&k| ports[k][side] == Some(addr));
            shared.or_else(|| (0..ports.len()).find(|&k| ports[k][side].is_none())).map(|k| (k, addr))
        }
    }
}

/// List scheduling of one segment, longest path to the segment's end first. Values from
/// earlier segments are ready at cycle 0; `next` is each bank's next free address.
fn schedule(instrs: &[Instr], homes: &mut [Option<Home>], next: &mut [usize]) -> Vec<Cycle> {
    let lanes = next.len();
    let first = instrs.first().map_or(0, |i| i.out);
    let local = |v: usize| v.checked_sub(first).filter(|&k| k < instrs.len());
    // Heights: instructions are in dependency order and each defines value first + index.
    let mut height = vec![1usize; instrs.len()];
    for i in (0..instrs.len()).rev() {
        for v in [instrs[i].a, instrs[i].b] {
            if let Some(p) = local(v) {
                height[p] = height[p].max(height[i] + LATENCY);
            }
        }
    }
    let mut order: Vec<usize> = (0..instrs.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(height[i]));
    let mut ready = vec![usize::MAX; instrs.len()];
    let mut cycles = Vec::new();
    while !order.is_empty() {
        let c = cycles.len();
        let mut cy = Cycle { ports: vec![[None; 2]; lanes], lanes: vec![None; lanes] };
        order.retain(|&i| {
            let ins = instrs[i];
            let is_ready = |v: usize| local(v).is_none_or(|p| ready[p] <= c);
            if !is_ready(ins.a) || !is_ready(ins.b) {
                return true;
            }
            let lane = if ins.fixed.is_some() || ins.op.lane0_only() {
                (cy.lanes[0].is_none()).then_some(0)
            } else {
                (1..lanes).chain([0]).find(|&k| cy.lanes[k].is_none())
            };
            let Some(lane) = lane else { return true };
            let (ha, hb) = (homes[ins.a].expect("operands come first"), homes[ins.b].expect("operands come first"));
            let single = matches!(ins.op, Op::Gate | Op::MulInv | Op::MulInvClamp);
            let try_sides = |x: Home, y: Option<Home>| -> Option<(usize, usize, Ports)> {
                let mut ports = cy.ports.clone();
                let (ba, aa) = port(&ports, x, 0)?;
                ports[ba][0] = Some(aa);
                let bb = match y {
                    Some(y) => {
                        let (bb, ab) = port(&ports, y, 1)?;
                        ports[bb][1] = Some(ab);
                        bb
                    }
                    None => 0,
                };
                Some((ba, bb, ports))
            };
            let placed =
                if single { try_sides(ha, None) } else { try_sides(ha, Some(hb)).or_else(|| try_sides(hb, Some(ha))) };
            let Some((a_bank, b_bank, ports)) = placed else { return true };
            cy.ports = ports;
            let dst = match ins.fixed {
                Some(addr) => addr,
                None => {
                    next[lane] += 1;
                    next[lane] - 1
                }
            };
            cy.lanes[lane] = Some(Slot { op: ins.op, a_bank, b_bank, ind: ins.ind, dst });
            homes[ins.out] = Some(Home::At(lane, dst));
            ready[i] = c + LATENCY;
            false
        });
        cycles.push(cy);
    }
    cycles
}
