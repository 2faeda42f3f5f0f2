//! What the decision obligations share: the DBN's two slice plans with exact and f64
//! parameters, the decision variable with its priorities, rules and emergency state, the
//! observed variables and failures, and the interface states that can carry mass.
//!
//! A belief entering a slice is a distribution over the previous interface, and P(S, e)
//! is linear in it, so the decision claims quantify over the simplex spanned by the
//! `support` (point masses on the interface states reachable from slice 0). Slice 0 is one
//! more "vertex" with no belief at all (`Vertex::Initial`).

use crate::compile::{Plan, SliceKind, compile};
use crate::compiled::decide::{
    Held, Holds, Lead, Rule, Rules, first_rule, hold_scenario, network_decision, observed_failure,
};
use crate::compiled::{Inputs, Node, Num, backward, forward};
use crate::model::num::to_f64;
use crate::model::{Model, Network, Q};
use num_traits::{One, Zero};

/// The boolean semiring: whether a value is non-zero. Exact, and what support and
/// structural arguments need (a sum of products of non-negative numbers is zero exactly
/// when every product has a zero factor).
impl Num for bool {
    fn zero() -> bool {
        false
    }
    fn one() -> bool {
        true
    }
    fn add(self, other: bool) -> bool {
        self || other
    }
    fn mul(self, other: bool) -> bool {
        self && other
    }
}

/// Where a slice starts: slice 0 (the initial plan, no belief) or a point mass on one
/// previous interface state (the transition plan).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Vertex {
    /// Slice 0.
    Initial,
    /// All mass on this interface state (mixed radix over `Network::interface`, last fastest).
    State(u32),
}

/// One slice plan with its parameters in both number types.
pub struct SlicePlan {
    /// The plan.
    pub plan: Plan,
    /// Parameters as f64.
    pub f: Vec<f64>,
    /// Parameters exact.
    pub q: Vec<Q>,
}

impl SlicePlan {
    fn new(plan: Plan) -> SlicePlan {
        let f = plan.param_values();
        let q = plan.params.iter().map(|p| p.exact_value()).collect();
        SlicePlan { plan, f, q }
    }
}

/// The most node evaluations one claim may spend (about a second of work); a claim that
/// would need more answers `unknown` and says so.
pub const MAX_WORK: u64 = 400_000_000;

/// The largest plan evaluated in exact rationals.
pub const MAX_EXACT_NODES: usize = 20_000;

/// Evidence: per DBN variable, the observed state or `None`.
pub type Evidence = Vec<Option<u16>>;

/// A decision read off an f64 joint.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Clear in f64.
    Decided(u16),
    /// P(e) = 0.
    Impossible,
    /// No rule fires and these states share the top posterior to f64 precision.
    Close(Vec<u16>),
    /// A threshold is too close to call: decide exactly.
    Exact,
}

/// The shared verification context of one model.
pub struct Cx<'m> {
    /// The model.
    pub model: &'m Model,
    /// Its DBN.
    pub net: &'m Network,
    /// Slice 0 and slices t >= 1.
    pub initial: SlicePlan,
    /// Slices t >= 1.
    pub transition: SlicePlan,
    /// The decision variable.
    pub decision: usize,
    /// Its emergency state.
    pub emergency: u16,
    /// Priority per decision state (1 = most urgent).
    pub priority: Vec<u32>,
    /// Threshold rules (state, at least), f64.
    pub thresholds: Vec<(u16, f64)>,
    /// Threshold rules, exact.
    pub thresholds_q: Vec<(u16, Q)>,
    /// The observed variables (sensors and sources), in variable order.
    pub observed: Vec<usize>,
    /// The declared failures as (variable, state).
    pub failures: Vec<(usize, u16)>,
    /// Interface states that can carry mass at some slice t >= 0.
    pub support: Vec<u32>,
    /// Per decision state, the hysteresis margin and dwell it needs (`Model::hold_of`),
    /// f64 and exact; per threshold rule, 1 when `immediate`.
    pub holds: HoldTables,
}

/// The hold rules as the core reads them, in f64 and in exact rationals.
#[derive(Clone, Debug, Default)]
pub struct HoldTables {
    /// Per decision state, its margin.
    pub margin: Vec<f64>,
    /// Per decision state, its margin, exact.
    pub margin_q: Vec<Q>,
    /// Per decision state, its dwell.
    pub dwell: Vec<u32>,
    /// Per threshold rule, 1 when `immediate`.
    pub immediate: Vec<u32>,
    /// Some scenario waits (a positive margin or a dwell above one slice).
    pub any: bool,
}

/// Threshold rules as `Cx` keeps them, with their `immediate` flags.
struct Immediate<'a, T> {
    rules: &'a [(u16, T)],
    immediate: &'a [u32],
}

impl<T> Rules<T> for Immediate<'_, T> {
    fn count(&self) -> usize {
        self.rules.len()
    }
    fn rule(&self, k: usize) -> Option<(u16, &T)> {
        self.rules.rule(k)
    }
    fn immediate(&self, k: usize) -> bool {
        self.immediate.get(k).is_some_and(|&i| i != 0)
    }
}

impl Lead for Q {
    fn positive(&self) -> bool {
        num_traits::Signed::is_positive(self)
    }
    fn plus(&self, other: &Q) -> Q {
        self + other
    }
}

/// One evaluation: P(s, e) per decision state and P(e).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint<T> {
    /// P(S = s, e) per decision state.
    pub by_state: Vec<T>,
    /// P(e).
    pub total: T,
}

impl Joint<f64> {
    /// The posterior P(S | e).
    pub fn posterior(&self) -> Vec<f64> {
        self.by_state.iter().map(|p| p / self.total).collect()
    }
}

impl Joint<Q> {
    /// The posterior P(S | e), exact (`total` must be non-zero).
    pub fn posterior(&self) -> Vec<Q> {
        self.by_state.iter().map(|p| p / &self.total).collect()
    }
}

/// Why the decision obligations cannot be set up for a model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CxError {
    /// The DBN has no decision variable.
    NoDecision,
    /// No scenario is marked `emergency` among the decision states.
    NoEmergency,
}

impl std::error::Error for CxError {}

impl std::fmt::Display for CxError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CxError::NoDecision => write!(f, "the network has no decision variable"),
            CxError::NoEmergency => write!(f, "no decision state is an `emergency` scenario"),
        }
    }
}

impl<'m> Cx<'m> {
    /// Compiles the model's slices. The model checked well-formed (every row covered,
    /// interface within its limit).
    pub fn new(model: &'m Model) -> Result<Cx<'m>, CxError> {
        let net = &model.dbn;
        let decision = net.decision().ok_or(CxError::NoDecision)?;
        let states = &net.vars[decision].states;
        let scenario = |s: &str| model.scenarios.iter().find(|sc| sc.id == s);
        let emergency =
            states.iter().position(|s| scenario(s).is_some_and(|sc| sc.emergency)).ok_or(CxError::NoEmergency)?;
        let priority = states.iter().map(|s| scenario(s).map_or(u32::MAX, |sc| sc.priority)).collect();
        let hold: Vec<_> = (0..states.len()).map(|s| model.hold_of(s)).collect();
        let holds = HoldTables {
            margin_q: hold.iter().map(|h| h.margin.clone().unwrap_or_else(Q::zero)).collect(),
            margin: hold.iter().map(|h| h.margin.as_ref().map_or(0.0, to_f64)).collect(),
            dwell: hold.iter().map(|h| h.dwell.unwrap_or(0)).collect(),
            immediate: net.thresholds.iter().map(|t| u32::from(t.immediate)).collect(),
            any: hold.iter().any(|h| h.holds()),
        };
        let mut cx = Cx {
            model,
            net,
            initial: SlicePlan::new(compile(net, SliceKind::Initial)),
            transition: SlicePlan::new(compile(net, SliceKind::Transition)),
            decision,
            emergency: emergency as u16,
            priority,
            thresholds: net.thresholds.iter().map(|t| (t.state as u16, to_f64(&t.at_least))).collect(),
            thresholds_q: net.thresholds.iter().map(|t| (t.state as u16, t.at_least.clone())).collect(),
            observed: net.observed(),
            failures: net.failures.iter().map(|&(v, s)| (v, s as u16)).collect(),
            support: Vec::new(),
            holds,
        };
        cx.support = cx.reachable_support();
        Ok(cx)
    }

    /// Whether `evaluations` passes over the transition plan fit `MAX_WORK`.
    pub fn affordable(&self, evaluations: u64) -> bool {
        evaluations.saturating_mul(self.transition.plan.nodes.len().max(self.initial.plan.nodes.len()) as u64)
            <= MAX_WORK
    }

    /// Whether exact rational evaluation is affordable: rationals grow with the plan's
    /// depth, so above `MAX_EXACT_NODES` nodes decisions are taken in f64 only where the
    /// margin is wide (`decide_f64`'s 1e-9 relative, far above the rounding of a plan's
    /// sums and products of non-negative numbers), and near ties are left undecided.
    pub fn exact_ok(&self) -> bool {
        self.initial.plan.nodes.len().max(self.transition.plan.nodes.len()) <= MAX_EXACT_NODES
    }

    /// Number of decision states.
    pub fn n_states(&self) -> usize {
        self.net.vars[self.decision].states.len()
    }

    /// The slice-0 vertex and a point mass on every support state.
    pub fn vertices(&self) -> Vec<Vertex> {
        std::iter::once(Vertex::Initial).chain(self.support.iter().map(|&i| Vertex::State(i))).collect()
    }

    /// The plan a vertex runs.
    pub fn slice(&self, v: Vertex) -> &SlicePlan {
        match v {
            Vertex::Initial => &self.initial,
            Vertex::State(_) => &self.transition,
        }
    }

    /// Indicator values for `ev` (1 for every state of an unobserved variable), with the
    /// decision variable restricted to `only` when given.
    pub fn indicators<T: Num>(&self, plan: &Plan, ev: &[Option<u16>], only: Option<u16>) -> Vec<T> {
        let n = plan.indicator_node.len();
        let mut ind = vec![T::one(); n];
        for (v, &off) in plan.indicator_offset.iter().enumerate() {
            let end = plan.indicator_offset.get(v + 1).map_or(n, |&o| o as usize);
            let keep = if v == self.decision { only } else { ev.get(v).copied().flatten() };
            if let Some(s) = keep {
                for (k, x) in ind[off as usize..end].iter_mut().enumerate() {
                    if k != s as usize {
                        *x = T::zero();
                    }
                }
            }
        }
        ind
    }

    /// The belief of a vertex, as the plan's belief inputs.
    pub fn point_mass<T: Num>(&self, v: Vertex) -> Vec<T> {
        match v {
            Vertex::Initial => Vec::new(),
            Vertex::State(i) => {
                (0..self.transition.plan.n_belief).map(|k| if k == i { T::one() } else { T::zero() }).collect()
            }
        }
    }

    /// The belief of a vertex in exact rationals (`None` for slice 0).
    pub fn point_mass_exact(&self, v: Vertex) -> Option<Vec<Q>> {
        match v {
            Vertex::Initial => None,
            Vertex::State(i) => {
                Some((0..self.transition.plan.n_belief).map(|k| if k == i { Q::one() } else { Q::zero() }).collect())
            }
        }
    }

    /// Forward values of `plan` in any `Num` (bool, f64, intervals).
    pub fn values<T: Num>(&self, plan: &Plan, params: &[T], ind: &[T], belief: &[T]) -> Vec<T> {
        let mut values = vec![T::zero(); plan.nodes.len()];
        forward(&plan.nodes, Inputs { params, indicators: ind, belief }, &mut values)
            .expect("a compiled plan evaluates");
        values
    }

    /// P(s, e) for every decision state and P(e), by one forward and one adjoint pass (the
    /// adjoint of an indicator of the unobserved decision variable is P(s, e)).
    pub fn joint_num<T: Num>(&self, plan: &Plan, params: &[T], ev: &[Option<u16>], belief: &[T]) -> Joint<T> {
        self.joint_and_values(plan, params, ev, belief).0
    }

    /// As `joint_num`, with the forward values of every node (for the next belief).
    pub fn joint_and_values<T: Num>(
        &self,
        plan: &Plan,
        params: &[T],
        ev: &[Option<u16>],
        belief: &[T],
    ) -> (Joint<T>, Vec<T>) {
        let ind: Vec<T> = self.indicators(plan, ev, None);
        let values = self.values(plan, params, &ind, belief);
        let mut adjoint = vec![T::zero(); plan.nodes.len()];
        backward(&plan.nodes, plan.root, &values, &mut adjoint).expect("a compiled plan evaluates");
        let off = plan.indicator_offset[self.decision] as usize;
        let by_state = (0..self.n_states())
            .map(|s| plan.indicator_node[off + s].map_or(T::zero(), |k| adjoint[k as usize]))
            .collect();
        let total = values[plan.root as usize];
        (Joint { by_state, total }, values)
    }

    /// P(s, e) and P(e) in f64 at a vertex.
    pub fn joint_f64(&self, v: Vertex, ev: &[Option<u16>]) -> Joint<f64> {
        let sp = self.slice(v);
        self.joint_num(&sp.plan, &sp.f, ev, &self.point_mass(v))
    }

    /// Whether P(s, e) > 0 per decision state, and P(e) > 0, exactly, at a vertex (the
    /// adjoint pass in the boolean semiring: the derivative of a polynomial with
    /// non-negative coefficients is non-zero exactly when it is positive).
    pub fn joint_bool(&self, v: Vertex, ev: &[Option<u16>]) -> Joint<bool> {
        let sp = self.slice(v);
        self.joint_num(&sp.plan, &bool_params(&sp.q), ev, &self.point_mass(v))
    }

    /// P(s, e) and P(e) exactly, for a belief over the previous interface (`None`: slice 0).
    pub fn joint_exact(&self, belief: Option<&[Q]>, ev: &[Option<u16>]) -> Joint<Q> {
        let sp = if belief.is_some() { &self.transition } else { &self.initial };
        let plan = &sp.plan;
        let belief = belief.unwrap_or(&[]);
        let ind = self.indicators::<bool>(plan, ev, None);
        let values = eval_exact(plan, &sp.q, &ind, belief);
        // The root is linear in each of the decision's indicators (all 1 here), so its
        // derivative by indicator s is P(s, e): one adjoint pass for every state at once.
        let adjoint = adjoint_exact(plan, &values);
        let off = plan.indicator_offset[self.decision] as usize;
        let by_state = (0..self.n_states())
            .map(|s| match plan.indicator_node.get(off + s).copied().flatten() {
                Some(node) => adjoint[node as usize].clone(),
                None => Q::zero(),
            })
            .collect();
        Joint { by_state, total: values[plan.root as usize].clone() }
    }

    /// The next belief exactly (the interface outputs over P(e)), for a slice that starts
    /// from `belief` (`None`: slice 0). `None` when the evidence is impossible.
    pub fn next_belief_exact(&self, belief: Option<&[Q]>, ev: &[Option<u16>]) -> Option<Vec<Q>> {
        let sp = if belief.is_some() { &self.transition } else { &self.initial };
        let plan = &sp.plan;
        let ind = self.indicators::<bool>(plan, ev, None);
        let values = eval_exact(plan, &sp.q, &ind, belief.unwrap_or(&[]));
        let total = &values[plan.root as usize];
        if total.is_zero() {
            return None;
        }
        Some(plan.outputs.iter().map(|&k| &values[k as usize] / total).collect())
    }

    /// The decision flown after hysteresis and dwell, from `held` (updated): `proposed` is
    /// the slice's decision before them (failure rule included) at `posterior`, which
    /// `rules` and `margin` are in (f64 or exact). The core's `hold_scenario` decides, given
    /// the rule that proposed.
    fn hold<T: Lead>(
        &self,
        held: &mut Held,
        proposed: u16,
        ev: &[Option<u16>],
        posterior: &[T],
        (rules, margin): (&[(u16, T)], &[T]),
    ) -> u16 {
        let rule = match observed_failure(ev, &self.failures[..]) {
            Some(k) => Some(Rule::Failure(k)),
            None => first_rule(posterior, rules).map(Rule::Threshold),
        };
        let rules = Immediate { rules, immediate: &self.holds.immediate };
        let holds = Holds { margin, dwell: &self.holds.dwell };
        let ((flown, _), _) =
            hold_scenario((Some(proposed), rule), false, Some(self.emergency), &rules, &holds, held, posterior);
        flown.unwrap_or(proposed)
    }

    /// `hold` in f64.
    pub fn hold_f64(&self, held: &mut Held, proposed: u16, ev: &[Option<u16>], posterior: &[f64]) -> u16 {
        self.hold(held, proposed, ev, posterior, (&self.thresholds, &self.holds.margin))
    }

    /// `hold` in exact rationals.
    pub fn hold_exact(&self, held: &mut Held, proposed: u16, ev: &[Option<u16>], posterior: &[Q]) -> u16 {
        self.hold(held, proposed, ev, posterior, (&self.thresholds_q, &self.holds.margin_q))
    }

    /// The network's decision (rules, then argmax with ties to priority) on an f64 joint.
    pub fn decide_f64(&self, joint: &Joint<f64>) -> Verdict {
        if joint.total <= 0.0 {
            return Verdict::Impossible;
        }
        let post = joint.posterior();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300);
        if self.thresholds.iter().any(|&(s, p)| close(post[s as usize], p)) {
            return Verdict::Exact;
        }
        let mut ranking = vec![0u16; post.len()];
        let Some((d, rule)) = network_decision(&post, &self.priority, &self.thresholds[..], &mut ranking) else {
            return Verdict::Impossible;
        };
        if rule.is_none() {
            let top = post[ranking[0] as usize];
            let tied: Vec<u16> = ranking.iter().copied().take_while(|&s| close(post[s as usize], top)).collect();
            if tied.len() > 1 {
                return Verdict::Close(tied);
            }
        }
        Verdict::Decided(d)
    }

    /// The network's decision on an exact joint; `None` when the evidence is impossible.
    pub fn decide_exact(&self, joint: &Joint<Q>) -> Option<u16> {
        if joint.total.is_zero() {
            return None;
        }
        let post = joint.posterior();
        let mut ranking = vec![0u16; post.len()];
        network_decision(&post, &self.priority, &self.thresholds_q[..], &mut ranking).map(|(d, _)| d)
    }

    /// Settles a verdict exactly for a slice that starts from `belief` (`None`: slice 0):
    /// near-tied candidates compare their exact joints (no rule is near its threshold, so
    /// the argmax among them is the decision); otherwise the whole decision is exact.
    pub fn settle(&self, verdict: Verdict, belief: Option<&[Q]>, ev: &[Option<u16>]) -> Option<u16> {
        match verdict {
            Verdict::Decided(d) => Some(d),
            Verdict::Impossible => None,
            _ if !self.exact_ok() => None,
            Verdict::Close(tied) => {
                let sp = if belief.is_some() { &self.transition } else { &self.initial };
                let plan = &sp.plan;
                let joints: Vec<Q> = tied
                    .iter()
                    .map(|&s| {
                        let ind = self.indicators::<bool>(plan, ev, Some(s));
                        eval_exact(plan, &sp.q, &ind, belief.unwrap_or(&[]))[plan.root as usize].clone()
                    })
                    .collect();
                let priority: Vec<u32> = tied.iter().map(|&s| self.priority[s as usize]).collect();
                let mut ranking = vec![0u16; tied.len()];
                crate::compiled::decide::rank(&joints, &priority, &mut ranking).map(|k| tied[k as usize])
            }
            Verdict::Exact => self.decide_exact(&self.joint_exact(belief, ev)),
        }
    }

    /// The network's decision at a vertex, exact (f64 with exact re-evaluation near ties).
    /// `None` when the evidence is impossible there.
    pub fn decide_at(&self, v: Vertex, ev: &[Option<u16>]) -> Option<u16> {
        let verdict = self.decide_f64(&self.joint_f64(v, ev));
        self.settle(verdict, self.point_mass_exact(v).as_deref(), ev)
    }

    /// Interface states that can carry mass: those with mass after slice 0 with no
    /// evidence, closed under the transition (a finite fixpoint, in the boolean semiring).
    fn reachable_support(&self) -> Vec<u32> {
        let n_iface = self.initial.plan.outputs.len() as u32;
        if !self.affordable(n_iface as u64) {
            // Too many states to close over: every interface state, a sound over-approximation.
            return (0..n_iface).collect();
        }
        let none = vec![None; self.net.vars.len()];
        let mut seen = vec![false; self.initial.plan.outputs.len()];
        let mut stack = Vec::new();
        let mark = |values: &[bool], plan: &Plan, seen: &mut Vec<bool>, stack: &mut Vec<u32>| {
            for (i, &k) in plan.outputs.iter().enumerate() {
                if values[k as usize] && !seen[i] {
                    seen[i] = true;
                    stack.push(i as u32);
                }
            }
        };
        for (plan, params, v) in [(&self.initial, Vertex::Initial)].map(|(sp, v)| (&sp.plan, bool_params(&sp.q), v)) {
            let ind = self.indicators::<bool>(plan, &none, None);
            let values = self.values(plan, &params, &ind, &self.point_mass(v));
            mark(&values, plan, &mut seen, &mut stack);
        }
        let plan = &self.transition.plan;
        let params = bool_params(&self.transition.q);
        let ind = self.indicators::<bool>(plan, &none, None);
        while let Some(i) = stack.pop() {
            let values = self.values(plan, &params, &ind, &self.point_mass(Vertex::State(i)));
            mark(&values, plan, &mut seen, &mut stack);
        }
        (0..seen.len() as u32).filter(|&i| seen[i as usize]).collect()
    }

    /// `var=state` pairs of an evidence vector, observed only.
    pub fn describe_evidence(&self, ev: &[Option<u16>]) -> serde_json::Map<String, serde_json::Value> {
        ev.iter()
            .enumerate()
            .filter_map(|(v, s)| {
                s.map(|s| (self.net.vars[v].name.clone(), serde_json::json!(self.net.vars[v].states[s as usize])))
            })
            .collect()
    }

    /// An interface state as `var=state` pairs.
    pub fn describe_state(&self, i: u32) -> String {
        let iface = self.net.interface();
        let mut rest = i as usize;
        let mut parts = Vec::new();
        for &v in iface.iter().rev() {
            let card = self.net.vars[v].states.len();
            parts.push(format!("{}={}", self.net.vars[v].name, self.net.vars[v].states[rest % card]));
            rest /= card;
        }
        parts.reverse();
        parts.join(",")
    }
}

fn bool_params(q: &[Q]) -> Vec<bool> {
    q.iter().map(|q| !q.is_zero()).collect()
}

/// Every node of `plan` in exact rationals, with 0/1 indicators.
/// The exact adjoint pass: d root / d node for every node, given `eval_exact`'s values.
pub fn adjoint_exact(plan: &Plan, values: &[Q]) -> Vec<Q> {
    let mut adjoint = vec![Q::zero(); plan.nodes.len()];
    let root = plan.root as usize;
    adjoint[root] = Q::one();
    for k in (0..=root).rev() {
        if adjoint[k].is_zero() {
            continue;
        }
        let d = adjoint[k].clone();
        match plan.nodes[k] {
            Node::Add(a, b) => {
                adjoint[a as usize] += &d;
                adjoint[b as usize] += &d;
            }
            Node::Mul(a, b) => {
                let (a, b) = (a as usize, b as usize);
                if !values[b].is_zero() {
                    let x = &d * &values[b];
                    adjoint[a] += x;
                }
                if !values[a].is_zero() {
                    let y = &d * &values[a];
                    adjoint[b] += y;
                }
            }
            _ => {}
        }
    }
    adjoint
}

pub fn eval_exact(plan: &Plan, params: &[Q], ind: &[bool], belief: &[Q]) -> Vec<Q> {
    let mut values: Vec<Q> = Vec::with_capacity(plan.nodes.len());
    for node in &plan.nodes {
        let v = match *node {
            Node::Zero => Q::zero(),
            Node::One => Q::one(),
            Node::Param(k) => params[k as usize].clone(),
            Node::Indicator(k) => {
                if ind[k as usize] {
                    Q::one()
                } else {
                    Q::zero()
                }
            }
            Node::Belief(k) => belief.get(k as usize).cloned().unwrap_or_else(Q::zero),
            Node::Add(a, b) => &values[a as usize] + &values[b as usize],
            Node::Mul(a, b) => {
                let (x, y) = (&values[a as usize], &values[b as usize]);
                if x.is_zero() || y.is_zero() { Q::zero() } else { x * y }
            }
        };
        values.push(v);
    }
    values
}
