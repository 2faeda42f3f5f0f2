//! The decision function: from the filtered scenario posterior to the scenario flown in
//! the next slice and the placement of its tasks.
//!
//! 1. Scenario: an observed declared failure (`failure VAR = STATE`) decides the emergency
//!    scenario whatever the posterior (the failure rule, always first); then the first
//!    declared `threshold` rule whose state's posterior reaches its threshold; otherwise
//!    the argmax of the posterior (ties to the more urgent priority). A slice that failed
//!    safe flies the emergency scenario.
//! 2. Placement: every assignment of `hw`/`sw` to the scenario's tasks is an alternative;
//!    the eligible ones (those that fit, see `placement`) are ranked by expected utility
//!    from the MCDM (ties to the declared order); the best is chosen. Feasibility does not
//!    depend on evidence, so it is decided once, at construction.
//! 3. Fallback: when no alternative is eligible, the spec's `fallback` scenario (default:
//!    the emergency scenario) is flown instead, with its own best placement, and the
//!    decision says why.
//!
//! The host decides placements when a mission is built (`bundle::build` calls `place` for
//! every scenario and external evidence code); the slice decision itself is
//! `compiled::mission::Mission::step` (through `compiled::decide::fly`). The `Decider`
//! keeps the alternatives with their exact fits for reports.

pub mod mcdm;

pub use crate::compiled::decide::{Choice, Rule};
use crate::model::num::Q;
use crate::model::num::to_f64;
use crate::model::placement::{Fit, Site, figure, fit_loaded, parse_pattern, show_amount};
use crate::model::regions::Configurations;
use crate::model::{Model, Network};
use mcdm::Mcdm;

/// One placement alternative of a scenario.
#[derive(Clone, Debug)]
pub struct Alternative {
    /// The placement by task, as every report writes it: `motion_detection=hw
    /// pose_estimation=sw` (tasks in `run` order).
    pub name: String,
    /// The positional pattern, e.g. `hw_sw`: the MCDM's decision state.
    pub pattern: String,
    /// Per task (in `run` order), where it runs.
    pub sites: Vec<Site>,
    /// Per task (in `run` order), its name.
    pub tasks: Vec<String>,
    /// Its state in the MCDM decision variable, if there is an MCDM.
    pub mcdm_state: Option<usize>,
    /// Resources and latency, exact.
    pub fit: Fit,
    /// LUT, FF, DSP, BRAM18 and latency as f64, for reports.
    pub usage: [f64; 5],
    /// The MCDM variables derived from its figures: (variable, figure value, state). A
    /// figure that is undefined for this placement leaves it out (and its EU unknown).
    pub derived: Vec<(usize, Q, usize)>,
    /// The configuration (`regions::Configurations` number) the regions hold after it.
    pub next: usize,
    /// Expected utility in the current slice; `None` without an MCDM (the first eligible
    /// alternative in declared order is chosen) or when the MCDM ruled the slice's external
    /// evidence out (then the alternative is not eligible).
    pub eu: Option<f64>,
}

impl Alternative {
    /// Eligible: it fits the platform.
    pub fn feasible(&self) -> bool {
        self.fit.fits()
    }
}

/// Expected utilities this close are a tie: the alternative declared (or generated) first
/// is chosen, and reports say so. Far above f64 rounding of an EU, far below any difference
/// a weight or utility written to a few decimals can make.
pub const TIE_EU: f64 = 1e-9;

/// The levels of the MCDM's derived variables for a placement: (variable, figure, state),
/// for each variable whose figure is defined here.
fn derived_levels(
    model: &Model,
    scenario: &crate::model::Scenario,
    sites: &[Site],
    placed: &Fit,
) -> Vec<(usize, Q, usize)> {
    let Some(net) = &model.mcdm else { return Vec::new() };
    net.vars
        .iter()
        .enumerate()
        .filter_map(|(v, var)| {
            let d = var.derived.as_ref()?;
            let x = figure(model, scenario, sites, placed, d.figure)?;
            let level = d.level(&x);
            Some((v, x, level))
        })
        .collect()
}

/// `task=site` per task, space-separated: how a placement is written.
pub fn named(tasks: &[String], sites: &[Site]) -> String {
    tasks.iter().zip(sites).map(|(t, s)| format!("{t}={}", s.name())).collect::<Vec<_>>().join(" ")
}

/// The patterns of every assignment of `scenario`'s tasks to the implementations they
/// have (HW first), in `run` order: a task with only a SW implementation is never offered HW.
fn implemented(model: &Model, scenario: &crate::model::Scenario) -> Vec<String> {
    let mut out = vec![String::new()];
    for r in &scenario.runs {
        let t = &model.tasks[r.task];
        let sites: Vec<&str> = [(t.hw.is_some(), "hw"), (t.sw.is_some(), "sw")]
            .into_iter()
            .filter_map(|(has, s)| has.then_some(s))
            .collect();
        out = out
            .iter()
            .flat_map(|p| sites.iter().map(move |s| if p.is_empty() { s.to_string() } else { format!("{p}_{s}") }))
            .collect();
    }
    if scenario.runs.is_empty() { Vec::new() } else { out }
}

/// The alternatives of one scenario whose placements are `patterns`, evaluated when the
/// regions hold configuration `config`.
fn alternatives_of(
    model: &Model,
    scenario: &crate::model::Scenario,
    patterns: &[String],
    (configs, config): (&Configurations, usize),
    decision_vals: &[String],
) -> Vec<Alternative> {
    let tasks: Vec<String> = scenario.runs.iter().map(|r| model.tasks[r.task].name.clone()).collect();
    let loaded = configs.decode(config);
    // A `pin` holds a task to one site: the alternatives that move it are not offered.
    let pinned = |sites: &[Site]| scenario.runs.iter().zip(sites).all(|(r, s)| r.pin.is_none_or(|p| p == *s));
    patterns
        .iter()
        .map(|pattern| (parse_pattern(pattern).unwrap_or_default(), pattern))
        .filter(|(sites, _)| pinned(sites))
        .map(|(sites, pattern)| {
            let fit = fit_loaded(model, scenario, &sites, Some(&loaded));
            let f = &fit.fabric;
            let usage = [&f.lut, &f.ff, &f.dsp, &f.bram18, &fit.latency_ms].map(to_f64);
            let mcdm_state = decision_vals.iter().position(|p| p == pattern);
            let name = named(&tasks, &sites);
            let derived = derived_levels(model, scenario, &sites, &fit);
            let next = configs.index(&configs.after(model, scenario, &sites, &loaded));
            let tasks = tasks.clone();
            let pattern = pattern.clone();
            Alternative { name, pattern, sites, tasks, mcdm_state, fit, usage, derived, next, eu: None }
        })
        .collect()
}

/// The decision function of a model.
pub struct Decider {
    /// Per configuration of the regions, per scenario, its alternatives.
    by_config: Vec<Vec<Vec<Alternative>>>,
    /// The configuration `alternatives` and `place` read.
    config: usize,
    /// How many MCDM variables are derived from figures.
    n_derived: usize,
    /// The MCDM has no decision: the alternatives are generated from the tasks.
    generated: bool,
    mcdm: Option<Mcdm>,
    input_state: Vec<Option<usize>>,
    fallback: Option<u16>,
    emergency: Option<u16>,
}

impl Decider {
    /// Builds the alternatives of every scenario (one per DBN decision state).
    pub fn new(model: &Model) -> Decider {
        let dbn = &model.dbn;
        let states: Vec<String> = dbn.decision().map_or_else(Vec::new, |d| dbn.vars[d].states.clone());
        let mcdm_net = model.mcdm.as_ref();
        let mcdm = mcdm_net.and_then(Mcdm::new);
        let (input_vals, decision_vals) = match (&mcdm, mcdm_net) {
            (Some(m), Some(net)) => {
                let (i, d) = m.input_and_decision();
                (net.vars[i].states.clone(), d.map_or_else(Vec::new, |d| net.vars[d].states.clone()))
            }
            _ => (Vec::new(), Vec::new()),
        };
        // An MCDM without a decision scores generated placements by derived criteria.
        let generated = mcdm.as_ref().is_some_and(|m| m.input_and_decision().1.is_none());
        let configs = Configurations::of(model);
        let patterns: Vec<Option<(&crate::model::Scenario, Vec<String>)>> = states
            .iter()
            .map(|id| {
                let scenario = model.scenarios.iter().find(|s| s.id == *id)?;
                let n = scenario.runs.len();
                let patterns: Vec<String> = if generated || mcdm.is_none() {
                    implemented(model, scenario)
                } else {
                    decision_vals.iter().filter(|p| parse_pattern(p).is_some_and(|s| s.len() == n)).cloned().collect()
                };
                Some((scenario, patterns))
            })
            .collect();
        let by_config = (0..configs.count())
            .map(|c| {
                patterns
                    .iter()
                    .map(|p| {
                        p.as_ref().map_or_else(Vec::new, |(scenario, patterns)| {
                            alternatives_of(model, scenario, patterns, (&configs, c), &decision_vals)
                        })
                    })
                    .collect()
            })
            .collect();
        let input_state = states.iter().map(|s| input_vals.iter().position(|x| x == s)).collect();
        let emergency =
            states.iter().position(|s| model.scenarios.iter().any(|sc| sc.id == *s && sc.emergency)).map(|k| k as u16);
        let n_derived = mcdm_net.map_or(0, |n| n.vars.iter().filter(|v| v.derived.is_some()).count());
        Decider {
            by_config,
            config: 0,
            n_derived,
            generated,
            mcdm,
            input_state,
            fallback: dbn.fallback.map(|s| s as u16).or(emergency),
            emergency,
        }
    }

    /// The alternatives of `scenario` in the current configuration, with the EUs of the last `place`.
    pub fn alternatives(&self, scenario: u16) -> &[Alternative] {
        self.by_config[self.config].get(scenario as usize).map_or(&[], Vec::as_slice)
    }

    /// The alternatives of `scenario` when the regions hold configuration `config`.
    pub fn alternatives_in(&self, config: usize, scenario: u16) -> &[Alternative] {
        self.by_config.get(config).and_then(|c| c.get(scenario as usize)).map_or(&[], Vec::as_slice)
    }

    /// How many configurations the regions have (1 without regions).
    pub fn n_configs(&self) -> usize {
        self.by_config.len()
    }

    /// The configuration `alternatives` and `place` read.
    pub fn config(&self) -> usize {
        self.config
    }

    /// Evaluates the alternatives as the regions holding configuration `config` (clamped to
    /// the last one).
    pub fn set_config(&mut self, config: usize) {
        self.config = config.min(self.by_config.len() - 1);
    }

    /// Scores `scenario`'s alternatives and returns the best eligible one.
    pub fn place(&mut self, scenario: u16, observed: &[Option<u16>]) -> Option<usize> {
        let input = self.input_state.get(scenario as usize).copied().flatten();
        let alts = self.by_config[self.config].get_mut(scenario as usize)?;
        let scored = self.mcdm.is_some();
        let mut best: Option<(usize, f64)> = None;
        for (k, alt) in alts.iter_mut().enumerate() {
            let derived: Vec<(usize, usize)> = alt.derived.iter().map(|&(v, _, s)| (v, s)).collect();
            let state = alt.mcdm_state.or(self.generated.then_some(0));
            alt.eu = match (&mut self.mcdm, input, state) {
                (Some(m), Some(i), Some(d)) if derived.len() == self.n_derived => {
                    m.expected_utility(i, observed, d, &derived).ok()
                }
                _ => None,
            };
            // Without an MCDM every eligible alternative scores the same: declared order decides.
            let score = if scored { alt.eu } else { Some(0.0) };
            // Within `TIE_EU` of the best is a tie, and a tie keeps the earlier alternative.
            if let Some(eu) = score.filter(|&eu| alt.feasible() && best.is_none_or(|(_, b)| eu > b + TIE_EU)) {
                best = Some((k, eu));
            }
        }
        best.map(|(k, _)| k)
    }

    /// Why `choice` fell back, if it did.
    pub fn fallback_reason(&self, choice: &Choice) -> Option<String> {
        let from = choice.fallback_from?;
        let reason = self.why_none(from);
        Some(match (choice.scenario.filter(|&s| s != from), choice.placement) {
            (Some(_), Some(_)) => reason,
            (Some(to), None) => format!("{reason}; the fallback has none either: {}", self.why_none(to)),
            (None, _) => format!("{reason}; no other fallback is declared"),
        })
    }

    /// Why `scenario` has no eligible placement.
    fn why_none(&self, scenario: u16) -> String {
        let alts = self.alternatives(scenario);
        if alts.is_empty() {
            return "the scenario has no placement alternatives".into();
        }
        let each: Vec<String> = alts
            .iter()
            .map(|a| {
                format!(
                    "{}: {}",
                    a.name,
                    a.fit.infeasible().unwrap_or_else(|| "the MCDM ruled the evidence out".into())
                )
            })
            .collect();
        format!("no placement fits ({})", each.join("; "))
    }

    /// The emergency scenario.
    pub fn emergency(&self) -> Option<u16> {
        self.emergency
    }

    /// The fallback scenario (the spec's `fallback`, else the emergency scenario).
    pub fn fallback(&self) -> Option<u16> {
        self.fallback
    }

    /// Sets the expected utilities of `scenario`'s alternatives for display (`eu(k)` for
    /// alternative k), as the bundle's table gives them for a slice's evidence.
    pub fn show_eu(&mut self, scenario: u16, eu: impl Fn(usize) -> Option<f64>) {
        if let Some(alts) = self.by_config[self.config].get_mut(scenario as usize) {
            alts.iter_mut().enumerate().for_each(|(k, a)| a.eu = eu(k));
        }
    }
}

/// The order that breaks a tie: the spec's `decision` states, or the generated order
/// (HW first, in `run` order) when the MCDM has no `decision`.
pub fn tie_rule(model: &Model) -> &'static str {
    let generated =
        model.mcdm.as_ref().is_some_and(|m| !m.vars.iter().any(|v| v.kind == crate::model::VarKind::Decision));
    if generated { "generated order (HW first)" } else { "declared order" }
}

/// The eligible alternatives other than `chosen` whose expected utility is within
/// `TIE_EU` of the chosen one's: the ties declared order broke. Empty without an MCDM,
/// where declared order is the rule itself.
pub fn ties(alternatives: &[Alternative], chosen: usize) -> Vec<usize> {
    let Some(best) = alternatives.get(chosen).and_then(|a| a.eu) else { return Vec::new() };
    let tied = |a: &Alternative| a.feasible() && a.eu.is_some_and(|eu| (eu - best).abs() <= TIE_EU);
    (0..alternatives.len()).filter(|&k| k != chosen && tied(&alternatives[k])).collect()
}

/// A rule as the spec writes it: `failure hm_alarm=on`, `threshold Su >= 0.3`.
pub fn describe_rule(dbn: &Network, rule: Rule) -> String {
    match rule {
        Rule::Failure(k) => {
            let (v, s) = dbn.failures[k];
            format!("failure {}={}", dbn.vars[v].name, dbn.vars[v].states[s])
        }
        Rule::Threshold(k) => {
            let t = &dbn.thresholds[k];
            let d = dbn.decision().map_or("?", |d| dbn.vars[d].states[t.state].as_str());
            format!("threshold {d} >= {}", crate::model::num::show(&t.at_least))
        }
    }
}

/// A one-line account of an alternative (for `--explain`), its name padded to `width`.
pub fn describe(a: &Alternative, chosen: bool, width: usize) -> String {
    let f = &a.fit.fabric;
    let mark = if chosen { "*" } else { " " };
    let verdict = match a.fit.infeasible() {
        None => "fits".to_string(),
        Some(r) => format!("rejected: {r}"),
    };
    let eu = a.eu.map_or("-".to_string(), |eu| format!("{eu:.5}"));
    format!(
        "{mark} {:<width$}  EU {eu:>8}  LUT {:>8} FF {:>8} DSP {:>5} BRAM18 {:>6}  {:>6} ms  {verdict}",
        a.name,
        show_amount(&f.lut),
        show_amount(&f.ff),
        show_amount(&f.dsp),
        show_amount(&f.bram18),
        show_amount(&a.fit.latency_ms),
    )
}

/// `task = site` pairs of an alternative.
pub fn assignment(a: &Alternative) -> Vec<(&str, Site)> {
    a.tasks.iter().map(String::as_str).zip(a.sites.iter().copied()).collect()
}
