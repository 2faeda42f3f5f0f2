//! Fixed-interval smoothing and the most probable history, on the slice plans filtering runs.
//!
//! Forward, a slice runs its plan on the normalised belief over the previous interface, as
//! the filter does. Backward, the same plan runs its adjoint pass seeded with the backward
//! message beta_t over its outputs (the interface of slice t) instead of 1 at the root:
//! with f = sum_j out_j beta_t(j), the adjoint of indicator (x, s) times the indicator,
//! over f, is P(x_t = s | e_0..T-1); the adjoint of belief input i over f is beta_t-1(i)
//! (scaled so that sum_i alpha_t-1(i) beta_t-1(i) = 1, which keeps it in range over any
//! length); and a learning plan's parameter times its adjoint, over f, is the expected
//! count of its CPT entry in slice t. The most probable history evaluates the same plan in
//! the (max, x) semiring and walks back from the root, taking at each sum the operand
//! that attains it.

use crate::compile::{EntrySite, Plan, SliceKind, compile_learning};
use crate::compiled::{EvalError, Inputs, Node, Num, backward_weighted, forward};
use crate::model::Network;

/// Beliefs kept for the backward pass before the smoother switches to checkpoints: the
/// belief at every sqrt(T)-th slice, the slices between recomputed per segment.
pub const MAX_STORED_BELIEF: usize = 1 << 24;

/// One slice plan with what smoothing reads from it.
#[derive(Clone, Debug)]
pub struct SlicePlan {
    /// The circuit.
    pub plan: Plan,
    /// Current parameter values.
    pub params: Vec<f64>,
    /// Per belief input, its node.
    belief_node: Vec<Option<u32>>,
    /// Learned parameters: (node, parameter, entry).
    pub learned: Vec<(u32, u32, EntrySite)>,
}

impl SlicePlan {
    fn new(plan: Plan, sites: Vec<Option<EntrySite>>) -> SlicePlan {
        let mut belief_node = vec![None; plan.n_belief as usize];
        let mut learned = Vec::new();
        for (k, node) in plan.nodes.iter().enumerate() {
            match *node {
                Node::Belief(i) => belief_node[i as usize] = Some(k as u32),
                Node::Param(p) => {
                    if let Some(site) = sites[p as usize] {
                        learned.push((k as u32, p, site));
                    }
                }
                _ => {}
            }
        }
        let params = plan.param_values();
        SlicePlan { plan, params, belief_node, learned }
    }
}

/// Evidence the model rules out: P(e_t | e_0..t-1) = 0 at slice `t`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Impossible {
    /// The first impossible slice.
    pub t: usize,
}

impl std::fmt::Display for Impossible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "slice {}: the model rules the evidence out (P(e_t | e_0..t-1) = 0)", self.t)
    }
}

impl std::error::Error for Impossible {}

/// What a smoothing pass measured besides what it visited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pass {
    /// ln P(e_0..T-1).
    pub log_likelihood: f64,
    /// Whether the forward beliefs were checkpointed (and the slices between recomputed).
    pub checkpointed: bool,
}

/// A flight smoothed: per slice, P(x_t = s | e_0..T-1) for every variable state.
#[derive(Clone, Debug, PartialEq)]
pub struct Smoothed {
    /// Slice-major: slice t's marginals from `t * n_indicators`, variable v's states from
    /// `indicator_offset[v]` within.
    pub marginals: Vec<f64>,
    /// ln P(e_0..T-1).
    pub log_likelihood: f64,
    /// Whether the forward beliefs were checkpointed.
    pub checkpointed: bool,
}

/// Node values and adjoints of one slice, as a visitor sees them.
pub struct SliceView<'a> {
    /// The slice plan.
    pub plan: &'a SlicePlan,
    /// Node values (forward).
    pub values: &'a [f64],
    /// Adjoints of sum_j beta(j) out_j.
    pub adjoint: &'a [f64],
    /// sum_j beta(j) out_j: P(e_t..T-1 | e_0..t-1) up to the messages' scale.
    pub mass: f64,
    /// The slice's indicators.
    pub indicators: &'a [f64],
}

impl SliceView<'_> {
    /// P(x_t = s | all the evidence), per indicator (variable v's states from
    /// `indicator_offset[v]`), into `out`.
    pub fn marginals(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.plan.plan.indicator_node[i]
                .map_or(0.0, |k| self.adjoint[k as usize] * self.indicators[i] / self.mass);
        }
    }
}

/// The smoother of one network: its initial and transition plans, compiled once.
#[derive(Clone, Debug)]
pub struct Smoother {
    /// Slice 0.
    pub initial: SlicePlan,
    /// Slices t >= 1.
    pub transition: SlicePlan,
    n_vars: usize,
    /// Checkpoint every this many slices whatever the length (tests; `None`: only past
    /// `MAX_STORED_BELIEF`).
    stride: Option<usize>,
}

/// Scratch storage of a pass (`Smoother::scratch`), reused across slices and calls.
pub struct Work {
    values: Vec<f64>,
    adjoint: Vec<f64>,
    indicators: Vec<f64>,
    ones: Vec<f64>,
}

impl Smoother {
    /// Plain smoothing (no learned entries).
    pub fn new(net: &Network) -> Smoother {
        Smoother::learning(net, &|_| false)
    }

    /// Smoothing whose plans give each entry `own` names a parameter of its own, so a pass
    /// can read expected counts.
    pub fn learning(net: &Network, own: &dyn Fn(EntrySite) -> bool) -> Smoother {
        let slice = |kind| {
            let (plan, sites) = compile_learning(net, kind, own);
            SlicePlan::new(plan, sites)
        };
        Smoother {
            initial: slice(SliceKind::Initial),
            transition: slice(SliceKind::Transition),
            n_vars: net.vars.len(),
            stride: None,
        }
    }

    /// Checkpoints the forward beliefs every `stride` slices, however short the flight
    /// (what a long flight does past `MAX_STORED_BELIEF`).
    pub fn checkpoint_every(mut self, stride: usize) -> Smoother {
        self.stride = Some(stride.max(1));
        self
    }

    /// Whether slices are independent of each other (no interface: a static network).
    pub fn independent(&self) -> bool {
        self.transition.plan.n_belief == 0
    }

    /// The slice plan of slice `t`.
    pub fn plan(&self, t: usize) -> &SlicePlan {
        if t == 0 { &self.initial } else { &self.transition }
    }

    /// Number of indicators (variable states).
    pub fn n_indicators(&self) -> usize {
        self.initial.plan.indicator_node.len()
    }

    /// Storage for `slice_pass` (and what `pass` allocates once per flight).
    pub fn scratch(&self) -> Work {
        let n = self.initial.plan.nodes.len().max(self.transition.plan.nodes.len());
        let outputs = self.initial.plan.outputs.len().max(self.transition.plan.outputs.len());
        Work {
            values: vec![0.0; n],
            adjoint: vec![0.0; n],
            indicators: vec![0.0; self.n_indicators()],
            ones: vec![1.0; outputs],
        }
    }

    fn set_indicators(&self, sp: &SlicePlan, ev: &[Option<u16>], ind: &mut [f64]) {
        for (v, e) in ev.iter().enumerate() {
            let start = sp.plan.indicator_offset[v] as usize;
            let end = sp.plan.indicator_offset.get(v + 1).map_or(ind.len(), |&o| o as usize);
            for (s, x) in ind[start..end].iter_mut().enumerate() {
                *x = match e {
                    Some(k) if *k as usize != s => 0.0,
                    _ => 1.0,
                };
            }
        }
    }

    /// Runs slice `t`'s plan forward; returns its root.
    fn eval(&self, t: usize, ev: &[Option<u16>], belief: &[f64], w: &mut Work) -> Result<f64, EvalError> {
        let sp = self.plan(t);
        self.set_indicators(sp, ev, &mut w.indicators);
        let inputs = Inputs { params: &sp.params, indicators: &w.indicators, belief };
        forward(&sp.plan.nodes, inputs, &mut w.values)?;
        Ok(w.values[sp.plan.root as usize])
    }

    /// The normalised belief after slice `t` (whose forward values are in `w`), for the next.
    fn next_belief(&self, t: usize, w: &Work, root: f64, out: &mut Vec<f64>) {
        out.clear();
        if self.independent() {
            return;
        }
        let sp = self.plan(t);
        out.extend(sp.plan.outputs.iter().map(|&k| w.values[k as usize] / root));
    }

    /// One forward-backward pass over a flight; `visit` sees every slice, last first.
    pub fn pass(
        &self,
        evidence: &[Option<u16>],
        visit: &mut dyn FnMut(usize, &SliceView<'_>),
    ) -> Result<Pass, Impossible> {
        let n = self.n_vars;
        let len = evidence.len() / n.max(1);
        let nb = self.transition.plan.n_belief as usize;
        let stride = match self.stride {
            Some(s) => s,
            None if len.saturating_mul(nb) <= MAX_STORED_BELIEF => 1,
            None => (len as f64).sqrt().ceil() as usize,
        };
        let mut w = self.scratch();
        let (kept, log_likelihood) = self.forward_kept(evidence, stride, &mut w)?;
        let mut next = Vec::new();
        // Backward, segment by segment from the end.
        let mut beta: Vec<f64> = Vec::new();
        let mut segment: Vec<Vec<f64>> = Vec::new();
        let mut seg_start = len.div_ceil(stride).saturating_sub(1) * stride;
        loop {
            let seg_end = (seg_start + stride).min(len);
            // With every belief kept (stride 1) the segment is one slice and reads it there.
            segment.clear();
            if stride > 1 {
                let mut b = kept[seg_start / stride].clone();
                for t in seg_start..seg_end {
                    segment.push(b.clone());
                    if t + 1 < seg_end {
                        let ev = &evidence[t * n..(t + 1) * n];
                        let root = self.eval(t, ev, &b, &mut w).map_err(|_| Impossible { t })?;
                        self.next_belief(t, &w, root, &mut next);
                        std::mem::swap(&mut b, &mut next);
                    }
                }
            }
            for t in (seg_start..seg_end).rev() {
                let b = if stride > 1 { &segment[t - seg_start] } else { &kept[t] };
                let ev = &evidence[t * n..(t + 1) * n];
                self.eval(t, ev, b, &mut w).map_err(|_| Impossible { t })?;
                let sp = self.plan(t);
                let outputs = &sp.plan.outputs;
                if beta.len() != outputs.len() || t + 1 == len || self.independent() {
                    beta.clear();
                    beta.resize(outputs.len(), 1.0);
                }
                backward_weighted(&sp.plan.nodes, outputs, &beta, &w.values, &mut w.adjoint)
                    .map_err(|_| Impossible { t })?;
                let mass: f64 = outputs.iter().zip(&beta).map(|(&k, &x)| w.values[k as usize] * x).sum();
                if !(mass > 0.0 && mass.is_finite()) {
                    return Err(Impossible { t });
                }
                let view =
                    SliceView { plan: sp, values: &w.values, adjoint: &w.adjoint, mass, indicators: &w.indicators };
                visit(t, &view);
                beta.clear();
                beta.extend(sp.belief_node.iter().map(|k| k.map_or(0.0, |k| w.adjoint[k as usize] / mass)));
            }
            if seg_start == 0 {
                break;
            }
            seg_start -= stride;
        }
        Ok(Pass { log_likelihood, checkpointed: stride > 1 })
    }

    /// The forward pass: the belief entering each slice (every slice, or every `stride`-th
    /// one) and the log-likelihood.
    fn forward_kept(
        &self,
        evidence: &[Option<u16>],
        stride: usize,
        w: &mut Work,
    ) -> Result<(Vec<Vec<f64>>, f64), Impossible> {
        let n = self.n_vars;
        let len = evidence.len() / n.max(1);
        let mut kept: Vec<Vec<f64>> = Vec::new();
        let mut belief = Vec::new();
        let mut next = Vec::new();
        let mut log_likelihood = 0.0;
        for t in 0..len {
            if t % stride == 0 {
                kept.push(belief.clone());
            }
            let root = self.eval(t, &evidence[t * n..(t + 1) * n], &belief, w).map_err(|_| Impossible { t })?;
            if !(root > 0.0 && root.is_finite()) {
                return Err(Impossible { t });
            }
            log_likelihood += root.ln();
            self.next_belief(t, w, root, &mut next);
            std::mem::swap(&mut belief, &mut next);
        }
        Ok((kept, log_likelihood))
    }

    /// Every slice's smoothed marginals (memory: the marginals, T x states, plus the
    /// beliefs or their checkpoints).
    pub fn smooth(&self, evidence: &[Option<u16>]) -> Result<Smoothed, Impossible> {
        let per = self.n_indicators();
        let len = evidence.len() / self.n_vars.max(1);
        let mut marginals = vec![0.0; len * per];
        let pass = self.pass(evidence, &mut |t, view| view.marginals(&mut marginals[t * per..(t + 1) * per]))?;
        Ok(Smoothed { marginals, log_likelihood: pass.log_likelihood, checkpointed: pass.checkpointed })
    }

    /// One slice of a network without an interface, alone (slices of a static network are
    /// independent): `visit` sees it as `pass` would. Returns ln P(e).
    pub fn slice_pass(
        &self,
        t: usize,
        ev: &[Option<u16>],
        w: &mut Work,
        visit: &mut dyn FnMut(&SliceView<'_>),
    ) -> Result<f64, Impossible> {
        let root = self.eval(t, ev, &[], w).map_err(|_| Impossible { t })?;
        if !(root > 0.0 && root.is_finite()) {
            return Err(Impossible { t });
        }
        let sp = self.plan(t);
        backward_weighted(&sp.plan.nodes, &sp.plan.outputs, &w.ones, &w.values, &mut w.adjoint)
            .map_err(|_| Impossible { t })?;
        visit(&SliceView { plan: sp, values: &w.values, adjoint: &w.adjoint, mass: root, indicators: &w.indicators });
        Ok(root.ln())
    }

    /// The most probable assignment of every unobserved variable in every slice (observed
    /// ones keep their evidence), and ln P(that history, e). Ties go to the lower state.
    pub fn viterbi(&self, evidence: &[Option<u16>]) -> Result<(Vec<u16>, f64), Impossible> {
        let n = self.n_vars;
        let len = evidence.len() / n.max(1);
        let mut values = vec![MaxP(0.0); self.initial.plan.nodes.len().max(self.transition.plan.nodes.len())];
        let mut ind = vec![0.0; self.n_indicators()];
        let mut ind_max = vec![MaxP(0.0); ind.len()];
        let params: [Vec<MaxP>; 2] =
            [&self.initial, &self.transition].map(|sp| sp.params.iter().map(|&p| MaxP(p)).collect());
        // delta entering each slice, normalised to a maximum of 1.
        let mut deltas: Vec<Vec<MaxP>> = vec![Vec::new()];
        let mut log_p = 0.0;
        let mut max_eval = |t: usize, b: &[MaxP], values: &mut [MaxP]| -> Result<MaxP, Impossible> {
            let sp = self.plan(t);
            self.set_indicators(sp, &evidence[t * n..(t + 1) * n], &mut ind);
            ind_max.iter_mut().zip(&ind).for_each(|(m, &x)| *m = MaxP(x));
            let inputs = Inputs { params: &params[usize::from(t > 0)], indicators: &ind_max, belief: b };
            forward(&sp.plan.nodes, inputs, values).map_err(|_| Impossible { t })?;
            Ok(values[sp.plan.root as usize])
        };
        for t in 0..len {
            let root = max_eval(t, &deltas[t], &mut values)?;
            if !(root.0 > 0.0 && root.0.is_finite()) {
                return Err(Impossible { t });
            }
            log_p += root.0.ln();
            let next = if self.independent() {
                Vec::new()
            } else {
                self.plan(t).plan.outputs.iter().map(|&k| MaxP(values[k as usize].0 / root.0)).collect()
            };
            deltas.push(next);
        }
        let mut states = vec![0u16; len * n];
        let mut from: Option<u32> = None;
        for t in (0..len).rev() {
            max_eval(t, &deltas[t], &mut values)?;
            let sp = self.plan(t);
            let top = match from {
                Some(j) if !self.independent() => sp.plan.outputs[j as usize],
                _ => sp.plan.root,
            };
            from = backtrack(&sp.plan, &values, top, &mut states[t * n..(t + 1) * n]);
        }
        Ok((states, log_p))
    }
}

/// A probability in the (max, x) semiring.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
struct MaxP(f64);

impl Num for MaxP {
    fn zero() -> Self {
        MaxP(0.0)
    }
    fn one() -> Self {
        MaxP(1.0)
    }
    fn add(self, o: Self) -> Self {
        if o.0 > self.0 { o } else { self }
    }
    fn mul(self, o: Self) -> Self {
        MaxP(self.0 * o.0)
    }
}

/// Walks a max-product evaluation down from `top`: at a sum the operand that attains it
/// (the first on a tie), at a product both. Writes each indicator reached as its variable's
/// state and returns the belief input reached (the previous interface state), if any.
fn backtrack(plan: &Plan, values: &[MaxP], top: u32, states: &mut [u16]) -> Option<u32> {
    let mut seen = vec![false; plan.nodes.len()];
    let mut stack = vec![top];
    let mut belief = None;
    while let Some(k) = stack.pop() {
        if std::mem::replace(&mut seen[k as usize], true) {
            continue;
        }
        match plan.nodes[k as usize] {
            Node::Add(a, b) => stack.push(if values[b as usize].0 > values[a as usize].0 { b } else { a }),
            Node::Mul(a, b) => stack.extend([a, b]),
            Node::Indicator(i) => {
                let v = plan.indicator_offset.partition_point(|&o| o <= i) - 1;
                states[v] = (i - plan.indicator_offset[v]) as u16;
            }
            Node::Belief(i) => belief = Some(i),
            Node::Param(_) | Node::Zero | Node::One => {}
        }
    }
    belief
}
