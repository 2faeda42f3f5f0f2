//! How `sortie run` shows a slice: one text line, an `--explain` block, a JSON object or a
//! CSV row. All four read the same `Step`; none computes anything the engine did not.

use crate::step_json::{AlternativeJson, Entries, Fallback, Level, Load, Marginals, Pairs, Regions, StepJson, Waiting};
use anyhow::Result;
use sortie::decide::{Alternative, assignment, describe};
use sortie::engine::Step;
use sortie::model::Model;
use std::io::Write;

/// `text` padded with spaces to `cols` columns as a terminal draws it (a CJK character
/// takes two, a combining mark none), for the text tables that line names up.
pub fn padded(text: &str, cols: usize) -> String {
    let pad = cols.saturating_sub(sortie::graph::layout::columns(text));
    format!("{text}{}", " ".repeat(pad))
}

/// The task -> site pairs of a placement, none without one.
fn assignment_of(a: Option<&Alternative>) -> Vec<(&str, sortie::model::placement::Site)> {
    a.map(assignment).unwrap_or_default()
}

/// What the plot needs of a slice.
pub struct Record {
    /// Slice index.
    pub t: u64,
    /// The decision variable's posterior.
    pub posterior: Vec<f64>,
    /// The flown scenario.
    pub decision: Option<u16>,
    /// `task=site` pairs of the chosen placement.
    pub placement: String,
}

/// The formatter for one model's run.
pub struct Report<'m> {
    model: &'m Model,
    states: &'m [String],
}

impl<'m> Report<'m> {
    /// For `model`, whose DBN decision variable is `d`.
    pub fn new(model: &'m Model, d: usize) -> Report<'m> {
        Report { model, states: &model.dbn.vars[d].states }
    }

    fn name(&self, k: Option<u16>) -> &str {
        k.and_then(|k| self.states.get(k as usize)).map_or("-", String::as_str)
    }

    /// `task=hw task=sw` of the chosen placement, or `-`.
    fn placement_text(&self, step: &Step<'_>) -> String {
        step.placement().map_or_else(|| "-".into(), |a| a.name.clone())
    }

    /// The plot's record of `step`.
    pub fn record(&self, step: &Step<'_>) -> Record {
        Record {
            t: step.t,
            posterior: step.posterior.to_vec(),
            decision: step.decision(),
            placement: self.placement_text(step),
        }
    }

    /// The proposal hysteresis or dwell held back this slice, with what it had and needed.
    fn waiting(&self, step: &Step<'_>) -> Option<Waiting<'_>> {
        let (p, h) = (step.choice.waiting?, step.held.scenario?);
        let hold = self.model.hold_of(p as usize);
        let margin = hold.margin.as_ref().map(sortie::model::num::to_f64).filter(|m| *m > 0.0);
        let dwell = hold.dwell.filter(|&d| d > 1);
        let lead = step.posterior.get(p as usize)? - step.posterior.get(h as usize)?;
        let streak = if step.held.challenger == Some(p) { step.held.streak } else { 0 };
        Some(Waiting { scenario: self.name(Some(p)), held: self.name(Some(h)), lead, margin, streak, dwell })
    }

    /// What the regions held and what the chosen placement loads; `None` without regions.
    fn regions(&self, step: &Step<'_>) -> Option<Regions<'_>> {
        let p = &self.model.platform;
        if p.regions.is_empty() {
            return None;
        }
        let loaded = sortie::model::regions::Configurations::of(self.model).decode(step.config as usize);
        let task = |t: Option<usize>| t.map_or("-", |t| self.model.tasks[t].name.as_str());
        let held = Entries(p.regions.iter().zip(&loaded).map(|(r, &t)| (r.name.as_str(), task(t))).collect());
        let loads = step.placement().map_or_else(Vec::new, |a| {
            a.fit
                .loads
                .iter()
                .map(|&(r, t)| Load {
                    region: p.regions[r].name.as_str(),
                    task: task(Some(t)),
                    ms: sortie::model::num::to_f64(&sortie::model::placement::load_ms(self.model, t)),
                })
                .collect()
        });
        Some(Regions { held, loads, load_ms: step.load_ms })
    }

    fn notes(&self, step: &Step<'_>, fallback: Option<&str>) -> Vec<String> {
        let mut notes = Vec::new();
        if let Some(rule) = step.choice.rule {
            notes.push(format!("rule: {}", sortie::decide::describe_rule(&self.model.dbn, rule)));
        }
        if let Some(w) = self.waiting(step) {
            let mut why = vec![format!("lead {:.4}", w.lead)];
            if let Some(m) = w.margin {
                why.push(format!("needs {m}"));
            }
            if let Some(d) = w.dwell {
                why.push(format!("{} of {d} slices", w.streak));
            }
            notes.push(format!("held: {} waits behind {} ({})", w.scenario, w.held, why.join(", ")));
        }
        if let Some(r) = self.regions(step).filter(|r| !r.loads.is_empty()) {
            let each: Vec<String> = r.loads.iter().map(|l| format!("{} <- {}", l.region, l.task)).collect();
            notes.push(format!("loads: {} ({:.3} ms)", each.join(", "), r.load_ms));
        }
        if let Some(reason) = step.fail_safe {
            notes.push(format!("FAIL-SAFE: {reason}"));
        }
        if let (Some(from), Some(reason)) = (step.choice.fallback_from, fallback) {
            notes.push(format!("FALLBACK from {}: {reason}", self.name(Some(from))));
        }
        notes
    }

    /// One line per slice.
    pub fn line(&self, out: &mut impl Write, step: &Step<'_>, fallback: Option<&str>) -> Result<()> {
        let top: Vec<String> = step
            .ranking
            .iter()
            .take(3)
            .map(|&k| format!("{} {:.4}", self.states[k as usize], step.posterior[k as usize]))
            .collect();
        let next =
            step.prediction.iter().enumerate().fold((0, f64::MIN), |a, (k, &p)| if p > a.1 { (k, p) } else { a });
        write!(
            out,
            "t={:<4} {} [{}]  next {} {:.4}  loglik {:.6}  | {}",
            step.t,
            padded(self.name(step.decision()), 4),
            top.join(", "),
            self.states[next.0],
            next.1,
            step.log_likelihood,
            self.placement_text(step)
        )?;
        for n in self.notes(step, fallback) {
            write!(out, "  {n}")?;
        }
        writeln!(out)?;
        Ok(())
    }

    /// The `--explain` block: the ranking with posteriors, every alternative with its EU,
    /// resources and latency, and why each rejected one was rejected.
    pub fn explain(&self, out: &mut impl Write, step: &Step<'_>, fallback: Option<&str>) -> Result<()> {
        let how = if step.choice.rule.is_some() {
            "by rule"
        } else if step.choice.waiting.is_some() {
            "held"
        } else if step.fail_safe.is_some() {
            "fail-safe"
        } else if step.choice.fallback_from.is_some() {
            "fallback"
        } else {
            "argmax"
        };
        writeln!(
            out,
            "t={}  decision {} ({how})  P(e_t | past) {:.6}  log-likelihood {:.6}",
            step.t,
            self.name(step.decision()),
            step.p_evidence,
            step.log_likelihood
        )?;
        let ranking: Vec<String> = step
            .ranking
            .iter()
            .map(|&k| format!("{} {:.4}", self.states[k as usize], step.posterior[k as usize]))
            .collect();
        writeln!(out, "  ranking     {}", ranking.join("  "))?;
        let next: Vec<String> = self.states.iter().zip(step.prediction).map(|(s, p)| format!("{s} {p:.4}")).collect();
        writeln!(out, "  prediction  {}", next.join("  "))?;
        if let Some(r) = self.regions(step) {
            let held: Vec<String> = r.held.0.iter().map(|(k, v)| format!("{k}={v}")).collect();
            writeln!(out, "  regions     hold {} before the slice", held.join(" "))?;
        }
        for n in self.notes(step, fallback) {
            writeln!(out, "  {n}")?;
        }
        let scenario = self.name(step.decision());
        let tasks = self
            .model
            .scenarios
            .iter()
            .find(|s| s.id == scenario)
            .map(|s| s.runs.iter().map(|r| self.model.tasks[r.task].name.as_str()).collect::<Vec<_>>().join(", "))
            .unwrap_or_default();
        writeln!(out, "  placements of {scenario} ({tasks}), best eligible EU marked *:")?;
        let width = step.alternatives.iter().map(|a| a.name.len()).max().unwrap_or(0);
        for (k, a) in step.alternatives.iter().enumerate() {
            writeln!(out, "   {}", describe(a, step.choice.placement == Some(k), width))?;
            let levels: Vec<String> = self
                .derived(a)
                .iter()
                .map(|(var, figure, x, level)| format!("{var} {level} ({figure} {x:.4})"))
                .collect();
            if !levels.is_empty() {
                writeln!(out, "     {:width$}  from its figures: {}", "", levels.join(", "))?;
            }
        }
        writeln!(out, "  placement   {}", self.placement_text(step))?;
        if let Some(ties) = self.ties(step) {
            let names: Vec<&str> = ties.iter().map(|&k| step.alternatives[k].name.as_str()).collect();
            writeln!(
                out,
                "  tie         {} has the EU of {} (within {:e}): the first in {} is chosen",
                step.placement().map_or("-", |a| a.name.as_str()),
                names.join(", "),
                sortie::decide::TIE_EU,
                sortie::decide::tie_rule(self.model)
            )?;
        }
        Ok(())
    }

    /// The alternatives tied with the chosen placement, if any.
    fn ties(&self, step: &Step<'_>) -> Option<Vec<usize>> {
        let ties = sortie::decide::ties(step.alternatives, step.choice.placement?);
        (!ties.is_empty()).then_some(ties)
    }

    /// The alternative's derived MCDM levels: (variable, figure, value, state).
    fn derived(&self, a: &Alternative) -> Vec<(&str, &'static str, f64, &str)> {
        let Some(net) = &self.model.mcdm else { return Vec::new() };
        a.derived
            .iter()
            .filter_map(|(v, x, level)| {
                let var = &net.vars[*v];
                let figure = var.derived.as_ref()?.figure.name();
                Some((var.name.as_str(), figure, sortie::model::num::to_f64(x), var.states[*level].as_str()))
            })
            .collect()
    }

    fn alternative_json<'a>(&'a self, a: &'a Alternative) -> AlternativeJson<'a> {
        let derived: Vec<(&str, Level<'_>)> = self
            .derived(a)
            .into_iter()
            .map(|(var, figure, value, level)| (var, Level { figure, value, level }))
            .collect();
        AlternativeJson {
            placement: Entries(assignment(a).into_iter().map(|(t, s)| (t, s.name())).collect()),
            name: &a.name,
            eu: a.eu.filter(|eu| eu.is_finite()),
            feasible: a.feasible(),
            lut: a.usage[0],
            ff: a.usage[1],
            dsp: a.usage[2],
            bram18: a.usage[3],
            latency_ms: a.usage[4],
            reason: a.fit.infeasible().map(|r| r.to_string()),
            derived: (!derived.is_empty()).then_some(Entries(derived)),
        }
    }

    /// The JSON of a slice, borrowed from the step (`step_json`); `marginals` when asked.
    pub fn json<'a>(
        &'a self,
        step: &'a Step<'a>,
        fallback: Option<&'a str>,
        marginals: Option<Marginals<'a>>,
    ) -> StepJson<'a> {
        let state = |k: u16| self.states[k as usize].as_str();
        let ties = self.ties(step);
        StepJson {
            t: step.t,
            posterior: Pairs(self.states, step.posterior),
            prediction: Pairs(self.states, step.prediction),
            ranking: step.ranking.iter().map(|&k| state(k)).collect(),
            argmax: step.argmax.map(state),
            decision: step.decision().map(state),
            placement: Entries(assignment_of(step.placement()).into_iter().map(|(t, s)| (t, s.name())).collect()),
            alternatives: step.alternatives.iter().map(|a| self.alternative_json(a)).collect(),
            p_evidence: step.p_evidence,
            log_likelihood: step.log_likelihood.is_finite().then_some(step.log_likelihood),
            rule: step.choice.rule.map(|rule| sortie::decide::describe_rule(&self.model.dbn, rule)),
            tie_rule: ties.as_ref().map(|_| sortie::decide::tie_rule(self.model)),
            tie_with: ties.map(|t| t.into_iter().map(|k| step.alternatives[k].name.as_str()).collect()),
            fail_safe: step.fail_safe.map(|r| r.to_string()),
            fallback: match (step.choice.fallback_from, fallback) {
                (Some(from), Some(reason)) => Some(Fallback { from: self.name(Some(from)), reason }),
                _ => None,
            },
            waiting: self.waiting(step),
            regions: self.regions(step),
            marginals,
        }
    }

    /// The CSV row of a slice, written field by field (no string per number: the row is
    /// most of what `run --format csv` costs).
    pub fn csv(&self, out: &mut impl Write, step: &Step<'_>) -> Result<()> {
        let decision = self.name(step.decision()).trim_start_matches('-');
        write!(out, "{},{decision},{}", step.t, step.log_likelihood)?;
        for p in step.posterior.iter().chain(step.prediction) {
            write!(out, ",{p}")?;
        }
        // One column per task of the spec: where it runs, empty when it does not run.
        let placed = assignment_of(step.placement());
        for t in &self.model.tasks {
            let site = placed.iter().find(|(n, _)| *n == t.name).map_or("", |(_, s)| s.name());
            write!(out, ",{site}")?;
        }
        let from = step.choice.fallback_from.map_or("", |k| self.states[k as usize].as_str());
        write!(out, ",{from},")?;
        if let Some(r) = step.fail_safe {
            write!(out, "{r:?}")?;
        }
        write!(out, ",{}", self.name(step.choice.waiting).trim_start_matches('-'))?;
        // With regions, the slice's load time (ms).
        if !self.model.platform.regions.is_empty() {
            write!(out, ",{}", step.load_ms)?;
        }
        writeln!(out)?;
        Ok(())
    }

    /// What precedes the first slice.
    pub fn begin(&self, out: &mut impl Write, format: super::run::RunFormat) -> Result<()> {
        match format {
            super::run::RunFormat::Json => write!(out, "{{\"steps\": [")?,
            super::run::RunFormat::Csv => {
                let p: Vec<String> = self.states.iter().map(|s| format!("p_{s}")).collect();
                let n: Vec<String> = self.states.iter().map(|s| format!("next_{s}")).collect();
                let tasks: Vec<String> = self.model.tasks.iter().map(|t| format!("place_{}", t.name)).collect();
                write!(
                    out,
                    "t,decision,log_likelihood,{},{},{},fallback_from,fail_safe,waiting",
                    p.join(","),
                    n.join(","),
                    tasks.join(",")
                )?;
                writeln!(out, "{}", if self.model.platform.regions.is_empty() { "" } else { ",load_ms" })?;
            }
            super::run::RunFormat::Text => {}
        }
        Ok(())
    }

    /// What follows the last slice.
    pub fn end(&self, out: &mut impl Write, format: super::run::RunFormat) -> Result<()> {
        if format == super::run::RunFormat::Json {
            writeln!(out, "\n]}}")?;
        }
        Ok(())
    }
}
