//! The whole onboard decision in the core: a compiled mission (`Mission`, borrowed tables:
//! the slice plans, the tabulated prediction, the scenario rules and the placement table)
//! and `step`, which filters one slice, fails safe when the evidence is impossible, ranks,
//! applies the failure and threshold rules, and looks the placement up. Generic over the
//! number type; no allocation, no panics.
//!
//! Everything MCDM-shaped was decided on the host when the mission was built: the
//! placement table holds, for every scenario and every code of the MCDM's external
//! evidence (`decide::evidence_code`), the best eligible alternative, so onboard the
//! placement is one lookup. The host engine (`engine::Engine`) runs this same `step`.

use super::decide::{Choice, Held, Holds, Thresholds, decide_scenario, evidence_code, fly, hold_scenario, rank};
use super::filter::{Filter, Memory, PlanRef, Prediction, SliceSummary, StepError};
use super::{ABSENT, EvalError, Real};

/// The decision variable's scenarios and the rules that choose among them.
#[derive(Clone, Copy, Debug)]
pub struct Scenarios<'a, T = f64> {
    /// The DBN's decision variable.
    pub var: u32,
    /// Per scenario (state of `var`), its priority (1 = most urgent).
    pub priority: &'a [u32],
    /// The declared threshold rules, in order.
    pub thresholds: Thresholds<'a, T>,
    /// The declared failures: (variable, state).
    pub failures: &'a [[u32; 2]],
    /// The emergency scenario, or `ABSENT`.
    pub emergency: u32,
    /// The scenario flown when the chosen one has no eligible placement, or `ABSENT`.
    pub fallback: u32,
    /// Per scenario, the hysteresis margin and dwell it needs to replace the held one.
    pub holds: Holds<'a, T>,
    /// The placement table, absent for a bare network (no tasks, no placements).
    pub placement: Option<Placement<'a>>,
}

/// Placements decided on the host, per configuration of the reconfigurable regions,
/// scenario and MCDM external evidence.
#[derive(Clone, Copy, Debug)]
pub struct Placement<'a> {
    /// The MCDM's external variables: (MCDM variable, number of states).
    pub externals: &'a [[u32; 2]],
    /// Number of MCDM variables (the length of the MCDM evidence vector).
    pub n_mcdm_vars: u32,
    /// Number of external evidence codes: the product of (states + 1).
    pub n_codes: u32,
    /// Number of configurations of the regions (`model::regions`; 1 without regions).
    pub n_configs: u32,
    /// Scenario `s`'s alternatives are `alt_base[s]..alt_base[s + 1]`.
    pub alt_base: &'a [u32],
    /// `choice[(c * n_states + s) * n_codes + code]`: the best eligible alternative of
    /// scenario `s` (index among its alternatives) when the regions hold configuration `c`,
    /// or `ABSENT` when none is eligible.
    pub choice: &'a [u32],
    /// `eu[(c * n_alts + alt_base[s] + k) * n_codes + code]`: alternative k's expected
    /// utility (NaN when there is no MCDM or it ruled the evidence out). For reports; the
    /// decision reads `choice`.
    pub eu: &'a [f64],
    /// `next_config[c * n_alts + alt_base[s] + k]`: what the regions hold after alternative
    /// k of scenario `s` ran from configuration `c`.
    pub next_config: &'a [u32],
    /// `load_ms[c * n_alts + alt_base[s] + k]`: the time that alternative spends loading
    /// partial bitstreams from configuration `c` (ms). For reports; the fit already paid it.
    pub load_ms: &'a [f64],
}

impl Placement<'_> {
    /// The number of alternatives of scenario `s`.
    pub fn n_alternatives(&self, s: u16) -> usize {
        let s = s as usize;
        match (self.alt_base.get(s), self.alt_base.get(s + 1)) {
            (Some(&a), Some(&b)) => b.saturating_sub(a) as usize,
            _ => 0,
        }
    }

    fn n_states(&self) -> usize {
        self.alt_base.len().saturating_sub(1)
    }

    fn n_alts(&self) -> usize {
        self.alt_base.last().copied().unwrap_or(0) as usize
    }

    /// Alternative k of scenario `s` in configuration `c`, as an index into the
    /// per-configuration tables.
    fn slot(&self, c: u32, s: u16, k: usize) -> Option<usize> {
        let base = *self.alt_base.get(s as usize)? as usize;
        (c as usize).checked_mul(self.n_alts())?.checked_add(base)?.checked_add(k)
    }

    /// The best eligible alternative of scenario `s` under external evidence `code` when
    /// the regions hold configuration `c`.
    pub fn best(&self, c: u32, s: u16, code: usize) -> Option<usize> {
        let row = (c as usize).checked_mul(self.n_states())?.checked_add(s as usize)?;
        let slot = row.checked_mul(self.n_codes as usize)?.checked_add(code)?;
        match *self.choice.get(slot)? {
            ABSENT => None,
            k => Some(k as usize),
        }
    }

    /// Expected utility of alternative `k` of scenario `s` under external evidence `code`
    /// in configuration `c`.
    pub fn expected_utility(&self, c: u32, s: u16, k: usize, code: usize) -> Option<f64> {
        let slot = self.slot(c, s, k)?.checked_mul(self.n_codes as usize)?.checked_add(code)?;
        self.eu.get(slot).copied().filter(|eu| !eu.is_nan())
    }

    /// The configuration after alternative `k` of scenario `s` ran from configuration `c`
    /// (`c` itself for an alternative out of range).
    pub fn next(&self, c: u32, s: u16, k: usize) -> u32 {
        self.slot(c, s, k).and_then(|i| self.next_config.get(i).copied()).unwrap_or(c)
    }

    /// The time alternative `k` of scenario `s` spends loading from configuration `c` (ms).
    pub fn load_ms(&self, c: u32, s: u16, k: usize) -> f64 {
        self.slot(c, s, k).and_then(|i| self.load_ms.get(i).copied()).unwrap_or(0.0)
    }
}

/// A compiled mission: everything a slice needs, borrowed (from a bundle, or from host tables).
#[derive(Clone, Copy, Debug)]
pub struct Mission<'a, T = f64> {
    /// Slice 0.
    pub initial: PlanRef<'a, T>,
    /// Slices t >= 1.
    pub transition: PlanRef<'a, T>,
    /// The decision variable's one-step prediction.
    pub prediction: Option<Prediction<'a, T>>,
    /// The scenarios and rules; absent without a decision variable.
    pub scenarios: Option<Scenarios<'a, T>>,
}

/// How much storage a mission needs, in elements of each buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ram {
    /// Node values and adjoints (each): the larger plan's node count.
    pub nodes: usize,
    /// Indicators and marginals (each).
    pub indicators: usize,
    /// The belief over the interface.
    pub belief: usize,
    /// Prediction and ranking (each): the scenarios.
    pub states: usize,
    /// The fail-safe's evidence buffer: the DBN's variables.
    pub vars: usize,
}

impl Ram {
    /// Bytes for storage in number type `T` (plus the ranking and the fail-safe buffer).
    pub fn bytes<T>(&self) -> usize {
        let n = 2 * self.nodes + 2 * self.indicators + self.belief + self.states;
        n * core::mem::size_of::<T>()
            + self.states * core::mem::size_of::<u16>()
            + self.vars * core::mem::size_of::<Option<u16>>()
    }
}

/// The caller's storage for `step`, sized by `Mission::ram`.
#[derive(Debug)]
pub struct Storage<'b, T = f64> {
    /// Node values.
    pub values: &'b mut [T],
    /// Node adjoints.
    pub adjoint: &'b mut [T],
    /// Evidence indicators.
    pub indicators: &'b mut [T],
    /// The belief over the interface (kept between slices).
    pub belief: &'b mut [T],
    /// Filtered marginals, indexed like the indicators.
    pub marginals: &'b mut [T],
    /// The one-step prediction of the decision variable.
    pub prediction: &'b mut [T],
    /// The scenarios, best first.
    pub ranking: &'b mut [u16],
    /// The fail-safe's consistent part of the evidence.
    pub kept: &'b mut [Option<u16>],
}

/// Where a mission stands between slices.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// The next slice's index.
    pub t: u64,
    /// ln P(e_0..t-1); -inf once a slice failed safe.
    pub log_likelihood: f64,
    /// The held scenario and its challenger (hysteresis and dwell).
    pub held: Held,
    /// What the reconfigurable regions hold (a `model::regions` configuration number; 0:
    /// take-off, each region holding the first task declared to load into it).
    pub config: u32,
}

/// One slice's decision. Plain data; the posterior, prediction and ranking stay in the storage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision<T = f64> {
    /// The slice index.
    pub t: u64,
    /// P(e_t | e_0..t-1); zero when the slice failed safe.
    pub p_evidence: T,
    /// ln P(e_0..t); -inf from a failed-safe slice on.
    pub log_likelihood: f64,
    /// The argmax of the posterior (ties to the more urgent priority).
    pub argmax: Option<u16>,
    /// The scenario flown next, the rule that chose it, fallback and placement.
    pub choice: Choice,
    /// The slice's evidence was impossible: it kept its largest consistent part (failures
    /// first) and flies the emergency scenario.
    pub fail_safe: bool,
    /// What the regions held when the placement was chosen (the configuration before it).
    pub config: u32,
    /// The time the chosen placement spends loading partial bitstreams (ms; 0 when it
    /// keeps what is loaded).
    pub load_ms: f64,
}

fn opt(k: u32) -> Option<u16> {
    if k == ABSENT { None } else { u16::try_from(k).ok() }
}

impl<'a, T: Real> Mission<'a, T> {
    /// The storage `step` needs.
    pub fn ram(&self) -> Ram {
        Ram {
            nodes: self.initial.nodes.len().max(self.transition.nodes.len()),
            indicators: self.transition.n_indicators(),
            belief: self.initial.outputs.len(),
            states: self.scenarios.map_or(0, |s| s.priority.len()),
            vars: self.transition.indicator_offset.len(),
        }
    }

    /// Whether a slice's decision depends on more than the belief: some scenario waits
    /// (a positive margin, a dwell above one slice) or the regions have more than one
    /// configuration. A core for such a mission carries `State::held` and `State::config`.
    pub fn carries_state(&self) -> bool {
        self.scenarios.is_some_and(|sc| {
            sc.holds.margin.iter().any(|m| *m > T::zero())
                || sc.holds.dwell.iter().any(|&d| d > 1)
                || sc.placement.is_some_and(|p| p.n_configs > 1)
        })
    }

    /// The decision variable's filtered posterior after the last step (empty without one).
    pub fn posterior<'s>(&self, marginals: &'s [T]) -> &'s [T] {
        let Some(sc) = self.scenarios else { return &[] };
        let start = self.transition.indicator_offset.get(sc.var as usize).map_or(0, |&o| o as usize);
        marginals.get(start..start + sc.priority.len()).unwrap_or(&[])
    }

    /// The MCDM external evidence code of `mcdm_evidence` (0 without a placement table).
    pub fn evidence_code(&self, mcdm_evidence: &[Option<u16>]) -> usize {
        match self.scenarios.and_then(|s| s.placement) {
            Some(p) => evidence_code(p.externals, mcdm_evidence),
            None => 0,
        }
    }

    /// Filters slice `state.t` and decides. `evidence[v]` is DBN variable `v`'s observed
    /// state; `mcdm_evidence[v]` MCDM variable `v`'s (only the externals are read).
    /// Evidence the model rules out fails safe (`Decision::fail_safe`); malformed evidence
    /// (length, a state out of range) is an error and leaves `state` unchanged.
    pub fn step(
        &self,
        storage: &mut Storage<'_, T>,
        state: &mut State,
        evidence: &[Option<u16>],
        mcdm_evidence: &[Option<u16>],
    ) -> Result<Decision<T>, StepError> {
        let Storage { values, adjoint, indicators, belief, marginals, prediction, ranking, kept } = storage;
        let ram = self.ram();
        if ranking.len() < ram.states || kept.len() < ram.vars {
            return Err(StepError::Eval(EvalError::StorageTooSmall));
        }
        let mem = Memory { values, adjoint, indicators, belief, marginals, prediction };
        let mut filter = self.filter(mem, state)?;
        let (summary, fail_safe) = match filter.step(evidence) {
            Ok(s) => (s, false),
            Err(StepError::ImpossibleEvidence) => {
                self.keep_consistent(&mut filter, evidence, kept)?;
                let s = filter.step(kept)?;
                (SliceSummary { p_evidence: T::zero(), ..s }, true)
            }
            Err(e) => return Err(e),
        };
        Ok(self.conclude(marginals, ranking, state, evidence, mcdm_evidence, summary, fail_safe))
    }

    /// The filter of slice `state.t` over `mem` (the storage's numbers).
    pub fn filter<'s>(&self, mem: Memory<'s, T>, state: &State) -> Result<Filter<'s, T>, StepError>
    where
        'a: 's,
    {
        Filter::resume(self.initial, self.transition, self.prediction, mem, state.t, state.log_likelihood)
    }

    /// Decides a slice the filter has finished (`summary`, with the marginals in storage):
    /// the ranking, the failure and threshold rules, the placement lookup, and the state
    /// of the next slice. `step` ends here; so does a batch of lanes, per lane.
    #[allow(clippy::too_many_arguments)]
    pub fn conclude(
        &self,
        marginals: &[T],
        ranking: &mut [u16],
        state: &mut State,
        evidence: &[Option<u16>],
        mcdm_evidence: &[Option<u16>],
        summary: SliceSummary<T>,
        fail_safe: bool,
    ) -> Decision<T> {
        let log_likelihood = if fail_safe { f64::NEG_INFINITY } else { summary.log_likelihood };
        let mut held = state.held;
        let (config, mut next, mut load_ms) = (state.config, state.config, 0.0);
        let (argmax, choice) = match self.scenarios {
            Some(sc) => {
                let post = self.posterior(marginals);
                let argmax = rank(post, sc.priority, ranking);
                let emergency = opt(sc.emergency);
                let decided = decide_scenario(evidence, sc.failures, emergency, post, &sc.thresholds, argmax);
                let (decided, waiting) =
                    hold_scenario(decided, fail_safe, emergency, &sc.thresholds, &sc.holds, &mut held, post);
                let choice = match sc.placement {
                    Some(p) => {
                        let code = evidence_code(p.externals, mcdm_evidence);
                        let c = fly(decided, fail_safe, emergency, opt(sc.fallback), |s| p.best(config, s, code));
                        if let (Some(s), Some(k)) = (c.scenario, c.placement) {
                            (next, load_ms) = (p.next(config, s, k), p.load_ms(config, s, k));
                        }
                        c
                    }
                    // A bare network: the decision is the argmax, nothing is placed.
                    None => Choice { scenario: decided.0, rule: decided.1, ..Choice::default() },
                };
                (argmax, Choice { waiting, ..choice })
            }
            None => (None, Choice::default()),
        };
        *state = State { t: summary.t + 1, log_likelihood, held, config: next };
        let (t, p_evidence) = (summary.t, summary.p_evidence);
        Decision { t, p_evidence, log_likelihood, argmax, choice, fail_safe, config, load_ms }
    }

    /// The largest consistent part of an impossible slice's evidence, into `kept`: the
    /// declared failure observations first (in declared order), then every other
    /// observation in variable order, each kept when the evidence kept so far stays
    /// possible. So a failure that is possible on its own is never dropped.
    fn keep_consistent(
        &self,
        filter: &mut Filter<'_, T>,
        evidence: &[Option<u16>],
        kept: &mut [Option<u16>],
    ) -> Result<(), StepError> {
        let kept = kept.get_mut(..evidence.len()).ok_or(StepError::EvidenceLength)?;
        kept.iter_mut().for_each(|k| *k = None);
        let failures: &[[u32; 2]] = self.scenarios.map_or(&[], |s| s.failures);
        for k in 0..failures.len() + evidence.len() {
            let (v, wanted) = match failures.get(k) {
                Some(&[v, s]) => (v as usize, Some(s)),
                None => (k - failures.len(), None),
            };
            let Some(obs) = evidence.get(v).copied().flatten() else { continue };
            if wanted.is_some_and(|s| u32::from(obs) != s) || kept.get(v).copied().flatten().is_some() {
                continue;
            }
            let Some(slot) = kept.get_mut(v) else { continue };
            *slot = Some(obs);
            if !filter.possible(kept)? {
                kept[v] = None;
            }
        }
        Ok(())
    }
}
