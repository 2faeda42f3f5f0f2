//! Several missions stepped at once, for studies that fly many (`simulate`).
//!
//! The core's forward and adjoint passes run once over `LANES`-wide numbers (lane l is
//! mission l), so each node's dispatch and operand loads serve every mission and the
//! arithmetic vectorises; then every lane finishes its slice with the core's own
//! `Filter::conclude` and `Mission::conclude`. The adjoint pass is pruned to the decision
//! variable's indicators (`Pruned`): a study reads no other marginal. A lane's arithmetic is
//! the IEEE operations the scalar core performs, in the same order, so its posterior, belief
//! and decisions are the bits a scalar `Engine` computes (tested); the other variables'
//! marginals are left at zero. A lane whose evidence the model rules out is
//! stepped again by the scalar core, whose fail-safe search is per mission. The batch skips
//! the one-step prediction, which is reported but read by no rule.

use super::Engine;
use crate::bundle::OwnedStorage;
use crate::compiled::filter::{Memory, PlanRef, StepError};
use crate::compiled::mission::{Decision, Mission, Storage};
use crate::compiled::{Inputs, Node, Num, forward};

/// Missions per batch: 32 measured fastest on the case study (8: 0.96, 16: 1.0, 32: 1.04, 64:
/// 0.89 million slices/s per thread; the lanes of a node still fit in cache).
pub const LANES: usize = 32;

/// One f64 per mission.
#[derive(Clone, Copy, Debug)]
struct Lanes([f64; LANES]);

impl Num for Lanes {
    fn zero() -> Self {
        Lanes([0.0; LANES])
    }
    fn one() -> Self {
        Lanes([1.0; LANES])
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        Lanes(core::array::from_fn(|l| self.0[l] + other.0[l]))
    }
    #[inline(always)]
    fn mul(self, other: Self) -> Self {
        Lanes(core::array::from_fn(|l| self.0[l] * other.0[l]))
    }
}

/// One step of a pruned adjoint pass: node `k` (an addition or a product of `a` and `b`)
/// gives its adjoint to the operands that lead to the decision.
#[derive(Clone, Copy, Debug)]
struct Give {
    k: u32,
    a: u32,
    b: u32,
    mul: bool,
    to_a: bool,
    to_b: bool,
}

/// The adjoint pass restricted to the nodes above the decision variable's indicators, the
/// only adjoints a study reads (its posterior decides; no other marginal is reported). Every
/// operation that reaches such a node runs, in the order `compiled::backward` runs it: a
/// node above the indicators has only such nodes as parents, so its adjoint gets the same
/// contributions in the same order, and the posterior has the scalar core's bits.
#[derive(Clone, Debug, Default)]
struct Pruned {
    /// The root's adjoint is 1 (false when no decision indicator is in the plan).
    seeded: bool,
    /// Nodes whose adjoints the pass writes (cleared before it).
    written: Vec<u32>,
    /// The steps, from the root down.
    steps: Vec<Give>,
}

impl Pruned {
    fn new(plan: &PlanRef<'_>, decision: Option<(usize, usize)>) -> Pruned {
        let n = plan.nodes.len();
        let mut above = vec![false; n];
        if let Some((first, len)) = decision {
            for &node in plan.indicator_node.get(first..first + len).unwrap_or(&[]) {
                if let Some(x) = above.get_mut(node as usize) {
                    *x = true;
                }
            }
        }
        for k in 0..n {
            if let Node::Add(a, b) | Node::Mul(a, b) = plan.nodes[k] {
                above[k] |= above[a as usize] || above[b as usize];
            }
        }
        let steps = (0..n)
            .rev()
            .filter(|&k| above[k])
            .filter_map(|k| match plan.nodes[k] {
                Node::Add(a, b) | Node::Mul(a, b) => Some(Give {
                    k: k as u32,
                    a,
                    b,
                    mul: matches!(plan.nodes[k], Node::Mul(..)),
                    to_a: above[a as usize],
                    to_b: above[b as usize],
                }),
                _ => None,
            })
            .collect();
        let written = (0..n as u32).filter(|&k| above[k as usize]).collect();
        Pruned { seeded: above.get(plan.root as usize).copied().unwrap_or(false), written, steps }
    }

    /// The initial and the transition plan's passes. They share the adjoint storage, so each
    /// clears what either writes: the other adjoints stay zero, and so do the marginals of
    /// the variables that do not decide.
    fn pair(mission: &Mission<'_>, decision: Option<(usize, usize)>) -> [Pruned; 2] {
        let mut pair = [Pruned::new(&mission.initial, decision), Pruned::new(&mission.transition, decision)];
        let mut both: Vec<u32> = pair.iter().flat_map(|p| p.written.iter().copied()).collect();
        both.sort_unstable();
        both.dedup();
        pair.iter_mut().for_each(|p| p.written.clone_from(&both));
        pair
    }

    /// The pass over every lane.
    fn run(&self, root: u32, values: &[Lanes], adjoint: &mut [Lanes]) {
        for &k in &self.written {
            adjoint[k as usize] = Lanes::zero();
        }
        if !self.seeded {
            return;
        }
        adjoint[root as usize] = Lanes::one();
        for g in &self.steps {
            let d = adjoint[g.k as usize];
            let (da, db) = if g.mul { (d.mul(values[g.b as usize]), d.mul(values[g.a as usize])) } else { (d, d) };
            if g.to_a {
                adjoint[g.a as usize] = adjoint[g.a as usize].add(da);
            }
            if g.to_b {
                adjoint[g.b as usize] = adjoint[g.b as usize].add(db);
            }
        }
    }
}

/// One mission's storage and state, as a scalar engine would hold them.
struct Lane {
    storage: OwnedStorage,
    state: crate::compiled::mission::State,
}

/// `LANES` missions of one engine's bundle, stepped in lockstep.
pub struct Batch<'e> {
    mission: Mission<'e>,
    lanes: Vec<Lane>,
    decisions: Vec<Decision>,
    /// The initial and the transition plan's parameters, the same in every lane.
    params: [Vec<Lanes>; 2],
    values: Vec<Lanes>,
    adjoint: Vec<Lanes>,
    indicators: Vec<Lanes>,
    belief: Vec<Lanes>,
    /// The initial and the transition plan's adjoint passes, pruned to the decision.
    pruned: [Pruned; 2],
}

fn broadcast(plan: &PlanRef<'_>) -> Vec<Lanes> {
    plan.params.iter().map(|&p| Lanes([p; LANES])).collect()
}

/// The filter's view of a lane's storage (reborrowed, so the rest stays usable).
fn memory<'s>(st: &'s mut Storage<'_>) -> Memory<'s> {
    Memory {
        values: &mut *st.values,
        adjoint: &mut *st.adjoint,
        indicators: &mut *st.indicators,
        belief: &mut *st.belief,
        marginals: &mut *st.marginals,
        prediction: &mut *st.prediction,
    }
}

impl<'e> Batch<'e> {
    /// `LANES` missions at slice 0 of `engine`'s bundle.
    pub fn new(engine: &'e Engine) -> Batch<'e> {
        let mut mission = engine.mission();
        // The one-step prediction is a report no rule reads; a study has no use for it.
        mission.prediction = None;
        let ram = mission.ram();
        let decision = mission.scenarios.map(|sc| {
            let first = mission.transition.indicator_offset.get(sc.var as usize).map_or(0, |&o| o as usize);
            (first, sc.priority.len())
        });
        let lane = || Lane { storage: OwnedStorage::new(&mission), state: Default::default() };
        Batch {
            lanes: (0..LANES).map(|_| lane()).collect(),
            decisions: Vec::with_capacity(LANES),
            params: [broadcast(&mission.initial), broadcast(&mission.transition)],
            values: vec![Lanes::zero(); ram.nodes],
            adjoint: vec![Lanes::zero(); ram.nodes],
            indicators: vec![Lanes::one(); ram.indicators],
            belief: vec![Lanes::zero(); ram.belief],
            pruned: Pruned::pair(&mission, decision),
            mission,
        }
    }

    /// Every lane back to slice 0.
    pub fn reset(&mut self) {
        self.lanes.iter_mut().for_each(|l| l.state = Default::default());
    }

    /// Filters and decides one slice of every lane: `evidence[l]` is lane l's (as
    /// `Engine::step` takes it; the MCDM's external factors are unobserved). Returns each
    /// lane's decision. An error is the first lane's that had one (evidence of the wrong
    /// shape, a corrupt plan); the batch is then half stepped and should be reset.
    pub fn step(&mut self, evidence: &[Vec<Option<u16>>; LANES]) -> Result<&[Decision], StepError> {
        let t = self.lanes[0].state.t;
        let plan = if t == 0 { self.mission.initial } else { self.mission.transition };
        let n_belief = if t == 0 { 0 } else { plan.n_belief as usize };
        for (l, lane) in self.lanes.iter_mut().enumerate() {
            let mut st = lane.storage.storage();
            let mut filter = self.mission.filter(memory(&mut st), &lane.state)?;
            for (x, &v) in self.indicators.iter_mut().zip(filter.set_indicators(&evidence[l])?) {
                x.0[l] = v;
            }
            for (x, &v) in self.belief.iter_mut().zip(&filter.belief()[..n_belief]) {
                x.0[l] = v;
            }
        }
        let inputs = Inputs {
            params: &self.params[usize::from(t > 0)],
            indicators: &self.indicators,
            belief: &self.belief[..n_belief],
        };
        forward(plan.nodes, inputs, &mut self.values)?;
        if self.adjoint.len() < plan.nodes.len() || plan.root as usize >= plan.nodes.len() {
            return Err(StepError::Eval(crate::compiled::EvalError::MalformedPlan));
        }
        self.pruned[usize::from(t > 0)].run(plan.root, &self.values, &mut self.adjoint);
        self.decisions.clear();
        for (l, lane) in self.lanes.iter_mut().enumerate() {
            let p_e = self.values.get(plan.root as usize).map_or(f64::NAN, |x| x.0[l]);
            if !p_e.is_finite() {
                return Err(StepError::NotFinite);
            }
            let mut st = lane.storage.storage();
            let decision = if crate::compiled::Real::carried(p_e) {
                let mut filter = self.mission.filter(memory(&mut st), &lane.state)?;
                let (values, adjoint) = (&self.values, &self.adjoint);
                let summary = filter.conclude(p_e, |n| Some(adjoint.get(n)?.0[l]), |n| Some(values.get(n)?.0[l]))?;
                self.mission.conclude(st.marginals, st.ranking, &mut lane.state, &evidence[l], &[], summary, false)
            } else {
                self.mission.step(&mut st, &mut lane.state, &evidence[l], &[])?
            };
            self.decisions.push(decision);
        }
        Ok(&self.decisions)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::sample::Sampler;

    /// Every lane decides what a scalar engine decides on the same evidence, to the bit,
    /// including lanes whose evidence is impossible (the fail-safe) and lanes with nothing observed.
    #[test]
    fn lanes_are_the_scalar_engine() {
        let root = env!("CARGO_MANIFEST_DIR");
        let case_study = std::fs::read_to_string(format!("{root}/spec/uav_case_study.mission")).unwrap();
        assert_eq!(lockstep(&case_study), 0, "the case study rules no evidence out");
        // The test HMM with an exact alarm: an alarm, then silence, is impossible.
        let hmm = std::fs::read_to_string(format!("{root}/tests/simulate/hmm.mission")).unwrap();
        let exact = hmm
            .replace("ok: off 0.97 on 0.03", "ok: off 1 on 0")
            .replace("failed: off 0.3 on 0.7", "failed: off 0 on 1");
        assert_ne!(exact, hmm);
        let fail_safes = lockstep(&exact);
        assert!(fail_safes > 10, "only {fail_safes} fail-safe slices: the test does not reach the scalar path");
    }

    /// Steps a batch and `LANES` scalar engines over the same evidence, asserting they agree;
    /// returns the number of fail-safe lane slices.
    fn lockstep(src: &str) -> usize {
        let model = crate::pipeline::load_model(src).unwrap().0;
        let net = &model.dbn;
        let observed = net.observed();
        let engine = Engine::new(&model).unwrap();
        let mut batch = Batch::new(&engine);
        let mut scalar: Vec<Engine> = (0..LANES).map(|_| Engine::new(&model).unwrap()).collect();
        let mut samplers: Vec<Sampler> = (0..LANES).map(|l| Sampler::new(net, 100 + l as u64)).collect();
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(9);
        let mut evidence: [Vec<Option<u16>>; LANES] = core::array::from_fn(|_| vec![None; net.vars.len()]);
        let mut fail_safes = 0;
        for t in 0..200 {
            for (l, s) in samplers.iter_mut().enumerate() {
                s.next_evidence(&observed, 0.1, &mut evidence[l]);
                // Lanes 4 to 11 observe states drawn regardless of the model (often
                // impossible: the fail-safe); the last lane observes nothing.
                if (4..12).contains(&l) {
                    for &v in &observed {
                        let card = net.vars[v].states.len() as u16;
                        evidence[l][v] = Some(rand::Rng::random_range(&mut rng, 0..card));
                    }
                }
                if l == LANES - 1 {
                    evidence[l].iter_mut().for_each(|e| *e = None);
                }
            }
            let decisions = batch.step(&evidence).unwrap().to_vec();
            for (l, e) in scalar.iter_mut().enumerate() {
                let want = e.step(&evidence[l]).unwrap();
                let got = decisions[l];
                fail_safes += usize::from(got.fail_safe);
                assert_eq!(got.choice, want.choice, "slice {t} lane {l}");
                assert_eq!(got.fail_safe, want.fail_safe.is_some(), "slice {t} lane {l}");
                assert_eq!(got.p_evidence.to_bits(), want.p_evidence.to_bits(), "slice {t} lane {l}");
                assert_eq!(got.log_likelihood.to_bits(), want.log_likelihood.to_bits(), "slice {t} lane {l}");
                let bits = |xs: &[f64]| xs.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let posterior = batch.mission.posterior(batch.lanes[l].storage.marginals());
                assert_eq!(bits(posterior), bits(want.posterior), "slice {t} lane {l}");
                assert_eq!(bits(batch.lanes[l].storage.belief()), bits(e.belief()), "slice {t} lane {l}");
            }
        }
        fail_safes
    }
}
