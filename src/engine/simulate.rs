//! Mission statistics: missions sampled from a world (the spec's own DBN, or another spec's
//! with the same observed variables), flown by the spec's engine, and scored against the
//! sampled truth.
//!
//! The truth of a slice is the world's sampled state of every variable; its true scenario
//! is the sampled state of the world's decision variable, and a slice is a true failure
//! when a chosen world variable is in a chosen state (`--failure health=failed`), or by
//! default when the true scenario is the emergency one. Each
//! mission draws from its own seed, derived from the study's seed and the mission's index,
//! and every figure is an integer count, so a study split over threads or shards merges to
//! the same bits.

use super::Engine;
use super::batch::{Batch, LANES};
use super::sample::Sampler;
use crate::model::{Model, VarKind};
use crate::spec::codes;
use crate::spec::{Diagnostic, Span};
use serde_json::{Value, json};

/// The most slices a mission may have: the latency and dwell histograms hold one count per
/// slice (8 bytes each, per scenario for the dwell).
pub const MAX_SLICES: u64 = 1_000_000;

/// The most threads a study may ask for.
pub const MAX_THREADS: usize = 1024;

/// The most missions a study may have (the counters are u64).
pub const MAX_MISSIONS: u64 = 1_000_000_000_000;

/// EU is summed in these units, so sums are exact and order-free.
const EU_UNIT: f64 = 1e9;

/// What to simulate.
pub struct Study<'m> {
    /// The spec the engine flies.
    pub spec: &'m Model,
    /// The world the missions are sampled from (`spec` itself, or `--truth`).
    pub world: &'m Model,
    /// Slices per mission.
    pub slices: u64,
    /// The study's seed.
    pub seed: u64,
    /// Probability that an observation is missing.
    pub missing: f64,
    /// The true failure: a world variable in a state (`None`: the true scenario is the
    /// emergency one).
    pub failure: Option<(usize, usize)>,
}

/// The counts of a study (or of part of one): every figure is derived from these.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    /// Missions flown.
    pub missions: u64,
    /// Slices flown.
    pub slices: u64,
    /// `confusion[decided][true]`: slices by decided and true scenario (decided `n` is none).
    pub confusion: Vec<Vec<u64>>,
    /// Missions with a true failure.
    pub failures: u64,
    /// `latency[k]`: missions whose first emergency decision came k slices after the first
    /// true failure.
    pub latency: Vec<u64>,
    /// Missions with a true failure and no emergency decision from it to the end.
    pub never: u64,
    /// Slices before any true failure.
    pub healthy_slices: u64,
    /// Of those, the slices that decided the emergency scenario.
    pub false_emergency: u64,
    /// `dwell[s][k]`: runs of k + 1 consecutive slices deciding scenario s.
    pub dwell: Vec<Vec<u64>>,
    /// `placements[s][i]`: slices that flew scenario s on its alternative i.
    pub placements: Vec<Vec<u64>>,
    /// Slices whose chosen placement does not fit (fallback without a feasible one).
    pub infeasible: u64,
    /// The chosen placements' expected utility, summed in 1e-9 units.
    pub eu_units: i128,
    /// Slices with an expected utility.
    pub eu_slices: u64,
    /// Scenario switches: slices that decided another scenario than the slice before.
    pub switches: u64,
    /// The sum over missions of each mission's switches squared (for the interval).
    pub switches_sq: u128,
    /// Hardware loads: tasks placed in fabric that the slice before did not have there (a
    /// partial bitstream to load; slice 0's configuration is the boot bitstream's).
    pub loads: u64,
    /// The sum over missions of each mission's loads squared.
    pub loads_sq: u128,
    /// Partial bitstreams loaded into reconfigurable regions.
    pub reconfigurations: u64,
    /// The sum over missions of each mission's reconfigurations squared.
    pub reconfigurations_sq: u128,
    /// Time spent loading them, in whole microseconds (each slice's rounded).
    pub load_us: u64,
    /// The sum over missions of each mission's load time squared (us^2).
    pub load_us_sq: u128,
}

/// Why a study cannot run.
#[derive(Debug)]
pub enum StudyError {
    /// The world's observed variables or states differ from the spec's: located in the world.
    Mismatch(Diagnostic),
    /// The spec has no decision variable or emergency scenario.
    NoDecision,
    /// Too many slices for the summary.
    TooManySlices(u64),
    /// Too many missions for the counters.
    TooManyMissions(u64),
    /// The engine could not be built.
    Engine(super::EngineError),
    /// The engine refused a sampled slice's evidence.
    Step(crate::compiled::filter::StepError),
}

impl std::error::Error for StudyError {}

impl std::fmt::Display for StudyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StudyError::Mismatch(d) => write!(f, "{}", d.message),
            StudyError::NoDecision => write!(f, "the spec has no decision variable with an emergency scenario"),
            StudyError::TooManySlices(t) => {
                write!(f, "--slices {t} is more than the summary holds (at most {MAX_SLICES})")
            }
            StudyError::TooManyMissions(n) => {
                write!(f, "--missions {n} is more than the counters hold (at most {MAX_MISSIONS})")
            }
            StudyError::Engine(e) => write!(f, "{e}"),
            StudyError::Step(e) => write!(f, "the engine refused a sampled slice: {e}"),
        }
    }
}

/// Per observed variable of the spec, the world's variable of the same name with the same
/// states; else the error, at the world's declaration (or its network block).
fn observed_map(
    spec: &Model,
    world: &Model,
    world_spans: &crate::model::SpanTable,
) -> Result<Vec<(usize, usize)>, StudyError> {
    let (sn, wn) = (&spec.dbn, &world.dbn);
    let mut map = Vec::new();
    for v in sn.observed() {
        let name = &sn.vars[v].name;
        let at = |w: Option<usize>| {
            let site = match w {
                Some(w) => crate::model::Site::Var(crate::model::NetId::Dbn, w),
                None => crate::model::Site::Network(crate::model::NetId::Dbn),
            };
            world_spans.0.get(&site).copied().unwrap_or_default()
        };
        let Some(w) = wn.vars.iter().position(|x| x.name == *name) else {
            return Err(mismatch(at(None), format!("the world has no variable `{name}`, which the spec observes")));
        };
        if !matches!(wn.vars[w].kind, VarKind::Sensor | VarKind::Source) {
            return Err(mismatch(at(Some(w)), format!("`{name}` is observed in the spec but hidden in the world")));
        }
        if wn.vars[w].states != sn.vars[v].states {
            return Err(mismatch(
                at(Some(w)),
                format!(
                    "`{name}` has states {{{}}} in the world but {{{}}} in the spec",
                    wn.vars[w].states.join(", "),
                    sn.vars[v].states.join(", ")
                ),
            ));
        }
        map.push((v, w));
    }
    Ok(map)
}

fn mismatch(span: Span, message: String) -> StudyError {
    StudyError::Mismatch(Diagnostic::error(codes::S0001, message, span, "differs from the spec"))
}

/// A mission's seed: the study's seed and the mission's index, mixed (splitmix64).
fn mission_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(0x6a09_e667_f3bc_c909);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A study ready to fly missions.
pub struct Runner<'m> {
    study: &'m Study<'m>,
    map: Vec<(usize, usize)>,
    /// Per scenario and alternative, the tasks (spec indices) it places in fabric, sorted.
    in_fabric: Vec<Vec<Vec<usize>>>,
    world_decision: usize,
    world_emergency: usize,
    n_states: usize,
    emergency: u16,
}

impl<'m> Runner<'m> {
    /// Checks `study` (the world's spans locate a mismatch).
    pub fn new(study: &'m Study<'m>, world_spans: &crate::model::SpanTable) -> Result<Runner<'m>, StudyError> {
        if study.slices > MAX_SLICES {
            return Err(StudyError::TooManySlices(study.slices));
        }
        let map = observed_map(study.spec, study.world, world_spans)?;
        let (sn, wn) = (&study.spec.dbn, &study.world.dbn);
        let d = sn.decision().ok_or(StudyError::NoDecision)?;
        let wd = wn.decision().ok_or(StudyError::NoDecision)?;
        let emergency_id =
            study.spec.scenarios.iter().find(|s| s.emergency).map(|s| s.id.clone()).ok_or(StudyError::NoDecision)?;
        let emergency = sn.vars[d].states.iter().position(|s| *s == emergency_id).ok_or(StudyError::NoDecision)? as u16;
        let world_emergency =
            wn.vars[wd].states.iter().position(|s| *s == emergency_id).ok_or(StudyError::NoDecision)?;
        if wn.vars[wd].states != sn.vars[d].states {
            let span =
                world_spans.0.get(&crate::model::Site::Var(crate::model::NetId::Dbn, wd)).copied().unwrap_or_default();
            return Err(mismatch(span, "the world's scenarios differ from the spec's".into()));
        }
        let n_states = sn.vars[d].states.len();
        let decider = crate::decide::Decider::new(study.spec);
        let in_fabric = (0..n_states as u16)
            .map(|s| decider.alternatives(s).iter().map(|a| fabric_tasks(study.spec, a)).collect())
            .collect();
        Ok(Runner { study, map, in_fabric, world_decision: wd, world_emergency, n_states, emergency })
    }

    /// Per scenario, the names of its placement alternatives, in `Summary::placements` order.
    pub fn alternative_names(&self) -> Vec<Vec<String>> {
        let decider = crate::decide::Decider::new(self.study.spec);
        (0..self.n_states as u16).map(|s| decider.alternatives(s).iter().map(|a| a.name.clone()).collect()).collect()
    }

    /// An empty summary of this study's shape.
    pub fn empty(&self) -> Summary {
        let t = self.study.slices as usize;
        Summary {
            confusion: vec![vec![0; self.n_states]; self.n_states + 1],
            latency: vec![0; t],
            dwell: vec![vec![0; t]; self.n_states],
            placements: vec![Vec::new(); self.n_states],
            ..Summary::default()
        }
    }

    /// Flies missions `range` (their indices) into `out`, `LANES` at a time through a
    /// `Batch` (the scalar engine's bits, so the counts are those of one mission at a time).
    pub fn fly(&self, range: std::ops::Range<u64>, out: &mut Summary) -> Result<(), StudyError> {
        let engine = Engine::new(self.study.spec).map_err(StudyError::Engine)?;
        let mission = engine.mission();
        let placement = mission.scenarios.and_then(|s| s.placement);
        let code = mission.evidence_code(&[]);
        let decider = engine.decider().ok_or(StudyError::NoDecision)?;
        let mut batch = Batch::new(&engine);
        let observed_world: Vec<usize> = self.map.iter().map(|&(_, w)| w).collect();
        let mut ev: [Vec<Option<u16>>; LANES] = std::array::from_fn(|_| vec![None; self.study.spec.dbn.vars.len()]);
        let mut wev = vec![None; self.study.world.dbn.vars.len()];
        let mut samplers: Vec<Sampler> = (0..LANES).map(|_| Sampler::new(&self.study.world.dbn, 0)).collect();
        let mut first = range.start;
        while first < range.end {
            let active = (range.end - first).min(LANES as u64) as usize;
            batch.reset();
            for (l, sampler) in samplers.iter_mut().enumerate().take(active) {
                sampler.restart(mission_seed(self.study.seed, first + l as u64));
            }
            // Lanes past the last mission fly with nothing observed; their decisions are dropped.
            ev[active..].iter_mut().for_each(|e| e.iter_mut().for_each(|x| *x = None));
            let mut tallies = [Tally::default(); LANES];
            for t in 0..self.study.slices {
                let mut truths = [(0, false); LANES];
                for (l, sampler) in samplers.iter_mut().enumerate().take(active) {
                    sampler.next_evidence(&observed_world, self.study.missing, &mut wev);
                    for &(s, w) in &self.map {
                        ev[l][s] = wev[w];
                    }
                    let truth = sampler.state()[self.world_decision];
                    let failing = match self.study.failure {
                        Some((v, st)) => sampler.state()[v] == st,
                        None => truth == self.world_emergency,
                    };
                    truths[l] = (truth, failing);
                }
                // The sampler only draws states the spec declares, so this cannot fail; if it
                // did, the study would be wrong, not short.
                let decisions = batch.step(&ev).map_err(StudyError::Step)?;
                for l in 0..active {
                    let choice = decisions[l].choice;
                    let c = decisions[l].config;
                    let chosen = choice.scenario.zip(choice.placement).map(|(s, i)| {
                        // The alternative as the regions held them when it was chosen.
                        let alt = decider.alternatives_in(c as usize, s).get(i);
                        tallies[l].reconfigurations += alt.map_or(0, |a| a.fit.loads.len() as u64);
                        tallies[l].load_us += (decisions[l].load_ms * 1000.0).round() as u64;
                        let fits = alt.is_some_and(|a| a.feasible());
                        (s, i, fits, placement.and_then(|p| p.expected_utility(c, s, i, code)))
                    });
                    let (truth, failing) = truths[l];
                    tallies[l].slice(self, out, t, truth, failing, choice.scenario, chosen);
                }
            }
            tallies[..active].iter().for_each(|tally| tally.finish(out));
            first += active as u64;
        }
        Ok(())
    }
}

/// The tasks `a` places in fabric, as spec task indices, sorted.
fn fabric_tasks(model: &Model, a: &crate::decide::Alternative) -> Vec<usize> {
    let mut out: Vec<usize> = a
        .tasks
        .iter()
        .zip(&a.sites)
        .filter(|(_, site)| **site == crate::model::placement::Site::Hw)
        .filter_map(|(name, _)| model.tasks.iter().position(|t| t.name == *name))
        .collect();
    out.sort_unstable();
    out
}

/// One mission's running figures between slices.
#[derive(Clone, Copy, Default)]
struct Tally {
    failed_at: Option<u64>,
    landed_after: bool,
    /// The scenario decided in a row, and for how many slices.
    run: Option<(u16, usize)>,
    /// The last slice's placement (scenario, alternative), for the loads.
    placed: Option<(u16, usize)>,
    switches: u64,
    loads: u64,
    reconfigurations: u64,
    load_us: u64,
}

impl Tally {
    /// Counts slice `t`: its true scenario, whether it is a true failure, the decided
    /// scenario and the chosen placement (scenario, alternative, fits, expected utility).
    #[allow(clippy::too_many_arguments)]
    fn slice(
        &mut self,
        runner: &Runner<'_>,
        out: &mut Summary,
        t: u64,
        truth: usize,
        failing: bool,
        decided: Option<u16>,
        chosen: Option<(u16, usize, bool, Option<f64>)>,
    ) {
        if self.failed_at.is_none() && failing {
            self.failed_at = Some(t);
        }
        out.slices += 1;
        out.confusion[decided.map_or(runner.n_states, usize::from)][truth] += 1;
        match chosen {
            Some((d, i, fits, eu)) => {
                let row = &mut out.placements[d as usize];
                if row.len() <= i {
                    row.resize(i + 1, 0);
                }
                row[i] += 1;
                out.infeasible += u64::from(!fits);
                if let Some(eu) = eu {
                    out.eu_units += (eu * EU_UNIT).round() as i128;
                    out.eu_slices += 1;
                }
            }
            None => out.infeasible += u64::from(decided.is_some()),
        }
        let placed = chosen.map(|(d, i, _, _)| (d, i));
        if t > 0 {
            self.switches += u64::from(decided != self.run.map(|(s, _)| s));
            let fabric = |p: Option<(u16, usize)>| {
                p.and_then(|(d, i)| runner.in_fabric.get(d as usize)?.get(i)).map_or(&[][..], Vec::as_slice)
            };
            let before = fabric(self.placed);
            self.loads += fabric(placed).iter().filter(|t| before.binary_search(t).is_err()).count() as u64;
        }
        self.placed = placed;
        let emergency = decided == Some(runner.emergency);
        match self.failed_at {
            None => {
                out.healthy_slices += 1;
                out.false_emergency += u64::from(emergency);
            }
            Some(f) if emergency && !self.landed_after => {
                self.landed_after = true;
                out.latency[(t - f) as usize] += 1;
            }
            Some(_) => {}
        }
        self.run = match (self.run, decided) {
            (Some((s, k)), Some(d)) if s == d => Some((s, k + 1)),
            (prev, d) => {
                if let Some((s, k)) = prev {
                    out.dwell[s as usize][k - 1] += 1;
                }
                d.map(|d| (d, 1))
            }
        };
    }

    /// Counts the finished mission.
    fn finish(&self, out: &mut Summary) {
        if let Some((s, k)) = self.run {
            out.dwell[s as usize][k - 1] += 1;
        }
        out.missions += 1;
        out.switches += self.switches;
        out.switches_sq += u128::from(self.switches) * u128::from(self.switches);
        out.loads += self.loads;
        out.loads_sq += u128::from(self.loads) * u128::from(self.loads);
        out.reconfigurations += self.reconfigurations;
        out.reconfigurations_sq += u128::from(self.reconfigurations) * u128::from(self.reconfigurations);
        out.load_us += self.load_us;
        out.load_us_sq += u128::from(self.load_us) * u128::from(self.load_us);
        if self.failed_at.is_some() {
            out.failures += 1;
            if !self.landed_after {
                out.never += 1;
            }
        }
    }
}

/// Why a study summary (a shard's, or a merge of shards) cannot be used.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SummaryError {
    /// Merging would overflow a count.
    Overflow,
    /// The counts do not bind together as a study's do: which totals disagree.
    Inconsistent(String),
}

impl std::fmt::Display for SummaryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SummaryError::Overflow => f.write_str("the merged counts overflow"),
            SummaryError::Inconsistent(what) => write!(f, "inconsistent counts: {what}"),
        }
    }
}

impl std::error::Error for SummaryError {}

impl Summary {
    /// Adds `other` (a summary of the same study's shape).
    pub fn merge(&mut self, other: &Summary) {
        fn add(a: &mut Vec<u64>, b: &[u64]) {
            if a.len() < b.len() {
                a.resize(b.len(), 0);
            }
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        fn add_table(a: &mut Vec<Vec<u64>>, b: &[Vec<u64>]) {
            if a.len() < b.len() {
                a.resize(b.len(), Vec::new());
            }
            a.iter_mut().zip(b).for_each(|(x, y)| add(x, y));
        }
        self.missions += other.missions;
        self.slices += other.slices;
        add_table(&mut self.confusion, &other.confusion);
        self.failures += other.failures;
        add(&mut self.latency, &other.latency);
        self.never += other.never;
        self.healthy_slices += other.healthy_slices;
        self.false_emergency += other.false_emergency;
        add_table(&mut self.dwell, &other.dwell);
        add_table(&mut self.placements, &other.placements);
        self.infeasible += other.infeasible;
        self.eu_units += other.eu_units;
        self.eu_slices += other.eu_slices;
        self.switches += other.switches;
        self.switches_sq += other.switches_sq;
        self.loads += other.loads;
        self.loads_sq += other.loads_sq;
        self.reconfigurations += other.reconfigurations;
        self.reconfigurations_sq += other.reconfigurations_sq;
        self.load_us += other.load_us;
        self.load_us_sq += other.load_us_sq;
    }

    /// The mergeable counts as JSON (`from_json` reads them back).
    pub fn to_json(&self) -> Value {
        json!({
            "missions": self.missions, "slices": self.slices, "confusion": self.confusion,
            "failures": self.failures, "latency": self.latency, "never": self.never,
            "healthy_slices": self.healthy_slices, "false_emergency": self.false_emergency,
            "dwell": self.dwell, "placements": self.placements, "infeasible": self.infeasible,
            "eu_units": self.eu_units.to_string(), "eu_slices": self.eu_slices,
            "switches": self.switches, "switches_sq": self.switches_sq.to_string(),
            "loads": self.loads, "loads_sq": self.loads_sq.to_string(),
            "reconfigurations": self.reconfigurations, "reconfigurations_sq": self.reconfigurations_sq.to_string(),
            "load_us": self.load_us, "load_us_sq": self.load_us_sq.to_string(),
        })
    }

    /// Adds `other` like `merge`, refusing a count that would overflow.
    pub fn checked_merge(&mut self, other: &Summary) -> Result<(), SummaryError> {
        let probe = [
            self.missions.checked_add(other.missions),
            self.slices.checked_add(other.slices),
            self.failures.checked_add(other.failures),
            self.healthy_slices.checked_add(other.healthy_slices),
        ];
        let wide = [
            self.switches_sq.checked_add(other.switches_sq),
            self.loads_sq.checked_add(other.loads_sq),
            self.reconfigurations_sq.checked_add(other.reconfigurations_sq),
            self.load_us_sq.checked_add(other.load_us_sq),
        ];
        let more = [
            self.switches.checked_add(other.switches),
            self.loads.checked_add(other.loads),
            self.reconfigurations.checked_add(other.reconfigurations),
            self.load_us.checked_add(other.load_us),
        ];
        if probe.iter().chain(&more).any(Option::is_none)
            || wide.iter().any(Option::is_none)
            || self.eu_units.checked_add(other.eu_units).is_none()
        {
            return Err(SummaryError::Overflow);
        }
        self.merge(other);
        Ok(())
    }

    /// Whether the counts are those of a study of `missions` missions of `slices` slices over
    /// `alternatives[s]` placements of each of its scenarios: every table of its shape, and
    /// the totals that bind them equal (an edited or truncated summary fails here).
    pub fn validate(&self, missions: u64, slices: u64, alternatives: &[usize]) -> Result<(), SummaryError> {
        let n = alternatives.len();
        let sum = |xs: &[u64]| xs.iter().try_fold(0u64, |a, &x| a.checked_add(x));
        let sum2 = |xs: &[Vec<u64>]| xs.iter().try_fold(0u64, |a, r| a.checked_add(sum(r)?));
        let fail = |what: &str| Err(SummaryError::Inconsistent(what.to_string()));
        if self.missions != missions {
            return fail(&format!("{} missions, the shard's range holds {missions}", self.missions));
        }
        if Some(self.slices) != missions.checked_mul(slices) {
            return fail(&format!("{} slices for {missions} missions of {slices}", self.slices));
        }
        if self.confusion.len() != n + 1 || self.confusion.iter().any(|r| r.len() != n) {
            return fail(&format!("the confusion table is not {} x {n}", n + 1));
        }
        if sum2(&self.confusion) != Some(self.slices) {
            return fail("the confusion table does not add up to the slices");
        }
        if self.latency.len() as u64 > slices
            || self.dwell.len() != n
            || self.dwell.iter().any(|r| r.len() as u64 > slices)
        {
            return fail("a latency or dwell table is longer than a mission");
        }
        if self.failures > self.missions
            || sum(&self.latency).and_then(|l| l.checked_add(self.never)) != Some(self.failures)
        {
            return fail("answered and unanswered failures do not add up to the failures");
        }
        if self.false_emergency > self.healthy_slices || self.healthy_slices > self.slices {
            return fail("more false emergencies than healthy slices, or more healthy slices than slices");
        }
        for (s, runs) in self.dwell.iter().enumerate() {
            let decided = sum(&self.confusion[s]);
            let in_runs =
                runs.iter().enumerate().try_fold(0u64, |a, (k, &c)| a.checked_add(c.checked_mul(k as u64 + 1)?));
            if decided != in_runs {
                return fail(&format!("scenario {s}'s runs do not add up to the slices that decided it"));
            }
        }
        if self.placements.len() != n || self.placements.iter().zip(alternatives).any(|(r, &a)| r.len() > a) {
            return fail("a placement count names an alternative the scenario does not have");
        }
        if sum2(&self.placements).is_none_or(|p| p > self.slices)
            || self.eu_slices > self.slices
            || self.infeasible > self.slices
        {
            return fail("more placed slices than slices");
        }
        if self.switches > self.slices.saturating_sub(self.missions)
            || u128::from(self.switches) > self.switches_sq
            || u128::from(self.loads) > self.loads_sq
            || u128::from(self.reconfigurations) > self.reconfigurations_sq
            || u128::from(self.load_us) > self.load_us_sq
        {
            return fail("more switches than slices after the first, or squares below their sums");
        }
        Ok(())
    }

    /// Events per mission (`sum` of per-mission counts whose squares add to `sq`): the mean
    /// and its 95% half-width (normal approximation over the missions).
    pub fn per_mission(&self, sum: u64, sq: u128) -> (f64, f64) {
        let n = self.missions.max(1) as f64;
        let mean = sum as f64 / n;
        let var = ((sq as f64) - n * mean * mean).max(0.0) / (self.missions.max(2) - 1) as f64;
        (mean, 1.96 * (var / n).sqrt())
    }

    /// The counts `to_json` wrote; `None` when a key is missing or of the wrong type.
    pub fn from_json(v: &Value) -> Option<Summary> {
        let n = |k: &str| v.get(k)?.as_u64();
        let list = |x: &Value| x.as_array()?.iter().map(Value::as_u64).collect::<Option<Vec<u64>>>();
        let table = |k: &str| v.get(k)?.as_array()?.iter().map(list).collect::<Option<Vec<Vec<u64>>>>();
        Some(Summary {
            missions: n("missions")?,
            slices: n("slices")?,
            confusion: table("confusion")?,
            failures: n("failures")?,
            latency: list(v.get("latency")?)?,
            never: n("never")?,
            healthy_slices: n("healthy_slices")?,
            false_emergency: n("false_emergency")?,
            dwell: table("dwell")?,
            placements: table("placements")?,
            infeasible: n("infeasible")?,
            eu_units: v.get("eu_units")?.as_str()?.parse().ok()?,
            eu_slices: n("eu_slices")?,
            switches: n("switches")?,
            switches_sq: v.get("switches_sq")?.as_str()?.parse().ok()?,
            loads: n("loads")?,
            loads_sq: v.get("loads_sq")?.as_str()?.parse().ok()?,
            // Absent from a summary written before regions existed: none happened.
            reconfigurations: v.get("reconfigurations").map_or(Some(0), Value::as_u64)?,
            reconfigurations_sq: v.get("reconfigurations_sq").map_or(Some(0), |x| x.as_str()?.parse().ok())?,
            load_us: v.get("load_us").map_or(Some(0), Value::as_u64)?,
            load_us_sq: v.get("load_us_sq").map_or(Some(0), |x| x.as_str()?.parse().ok())?,
        })
    }

    /// Mean latency (slices) over the missions whose failure was answered, and its 95%
    /// half-width (normal approximation).
    pub fn latency_mean(&self) -> Option<(f64, f64)> {
        let n: u64 = self.latency.iter().sum();
        if n == 0 {
            return None;
        }
        let mean = self.latency.iter().enumerate().map(|(k, &c)| k as f64 * c as f64).sum::<f64>() / n as f64;
        let var = self.latency.iter().enumerate().map(|(k, &c)| (k as f64 - mean).powi(2) * c as f64).sum::<f64>()
            / (n.max(2) - 1) as f64;
        Some((mean, 1.96 * (var / n as f64).sqrt()))
    }

    /// The smallest k with at least a fraction `q` of the answered latencies at most k.
    pub fn latency_quantile(&self, q: f64) -> Option<usize> {
        let n: u64 = self.latency.iter().sum();
        let mut acc = 0;
        for (k, &c) in self.latency.iter().enumerate() {
            acc += c;
            if n > 0 && acc as f64 >= q * n as f64 {
                return Some(k);
            }
        }
        None
    }
}

/// A proportion and its 95% Wilson interval.
pub fn proportion(k: u64, n: u64) -> (f64, f64, f64) {
    if n == 0 {
        return (0.0, 0.0, 1.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.96f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    (p, (centre - half).max(0.0), (centre + half).min(1.0))
}

/// Flies missions `range` on `threads` threads (contiguous chunks, merged in order; the
/// counts do not depend on the split).
pub fn fly_parallel(runner: &Runner<'_>, range: std::ops::Range<u64>, threads: usize) -> Result<Summary, StudyError> {
    let len = range.end - range.start;
    // No more threads than missions: a thread with nothing to fly is only overhead.
    let threads = (threads as u64).clamp(1, len.max(1));
    let chunk = len.div_ceil(threads).max(1);
    let parts: Vec<Result<Summary, StudyError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                let lo = (range.start + k * chunk).min(range.end);
                let hi = (lo + chunk).min(range.end);
                scope.spawn(move || {
                    let mut s = runner.empty();
                    runner.fly(lo..hi, &mut s).map(|()| s)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a simulation thread panicked")).collect()
    });
    let mut total = runner.empty();
    for p in parts {
        total.merge(&p?);
    }
    Ok(total)
}
