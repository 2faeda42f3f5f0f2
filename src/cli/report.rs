//! How `sortie run` shows a slice: one text line, an `--explain` block, a JSON object or a
//! CSV row. All four read the same `Step`; none computes anything the engine did not.

use anyhow::Result;
use serde_json::{Map, Value, json};
use sortie::engine::Step;
use sortie::engine::decision::{Alternative, assignment, describe};
use sortie::model::Model;
use std::io::Write;

/// `{"STATE": p, ...}`.
pub fn states_obj(names: &[String], ps: &[f64]) -> Value {
    Value::Object(names.iter().zip(ps).map(|(s, p)| (s.clone(), json!(p))).collect::<Map<_, _>>())
}

/// `{"task": "hw", ...}` of a placement.
fn assignment_json(a: &Alternative) -> Value {
    Value::Object(assignment(a).into_iter().map(|(t, s)| (t.to_string(), json!(s.name()))).collect::<Map<_, _>>())
}

/// The `task = site` pairs of a placement, if any.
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

    fn notes(&self, step: &Step<'_>, fallback: Option<&str>) -> Vec<String> {
        let mut notes = Vec::new();
        if let Some(rule) = step.choice.rule {
            notes.push(format!("rule: {}", sortie::engine::decision::describe_rule(&self.model.dbn, rule)));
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
            "t={:<4} {:<4} [{}]  next {} {:.4}  loglik {:.6}  | {}",
            step.t,
            self.name(step.decision()),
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
            writeln!(
                out,
                "  tie         {} has the EU of {} (within {:e}): the first in {} is chosen",
                step.placement().map_or("-", |a| a.name.as_str()),
                ties.join(", "),
                sortie::engine::decision::TIE_EU,
                sortie::engine::decision::tie_rule(self.model)
            )?;
        }
        Ok(())
    }

    /// The names of the alternatives tied with the chosen placement, if any.
    fn ties(&self, step: &Step<'_>) -> Option<Vec<String>> {
        let ties = sortie::engine::decision::ties(step.alternatives, step.choice.placement?);
        (!ties.is_empty()).then(|| ties.iter().map(|&i| step.alternatives[i].name.clone()).collect())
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

    fn alternative_json(&self, a: &Alternative) -> Value {
        let mut o = json!({
            "placement": assignment_json(a),
            "name": a.name,
            "eu": a.eu.filter(|eu| eu.is_finite()),
            "feasible": a.feasible(),
            "lut": a.usage[0],
            "ff": a.usage[1],
            "dsp": a.usage[2],
            "bram18": a.usage[3],
            "latency_ms": a.usage[4],
        });
        if let Some(r) = a.fit.infeasible() {
            o["reason"] = json!(r);
        }
        let derived: Map<String, Value> = self
            .derived(a)
            .into_iter()
            .map(|(var, figure, x, level)| (var.to_string(), json!({"figure": figure, "value": x, "level": level})))
            .collect();
        if !derived.is_empty() {
            o["derived"] = Value::Object(derived);
        }
        o
    }

    /// The JSON object of a slice.
    pub fn json(&self, step: &Step<'_>, fallback: Option<&str>) -> Value {
        let placement = step.placement().map_or_else(|| json!({}), assignment_json);
        let mut o = json!({
            "t": step.t,
            "posterior": states_obj(self.states, step.posterior),
            "prediction": states_obj(self.states, step.prediction),
            "ranking": step.ranking.iter().map(|&k| self.states[k as usize].clone()).collect::<Vec<_>>(),
            "argmax": step.argmax.map(|k| self.states[k as usize].clone()),
            "decision": step.decision().map(|k| self.states[k as usize].clone()),
            "placement": placement,
            "alternatives": step.alternatives.iter().map(|a| self.alternative_json(a)).collect::<Vec<_>>(),
            "p_evidence": step.p_evidence,
            "log_likelihood": if step.log_likelihood.is_finite() { json!(step.log_likelihood) } else { Value::Null },
        });
        if let Some(rule) = step.choice.rule {
            o["rule"] = json!(sortie::engine::decision::describe_rule(&self.model.dbn, rule));
        }
        if let Some(ties) = self.ties(step) {
            o["tie_with"] = json!(ties);
            o["tie_rule"] = json!(sortie::engine::decision::tie_rule(self.model));
        }
        if let Some(reason) = step.fail_safe {
            o["fail_safe"] = json!(reason.to_string());
        }
        if let (Some(from), Some(reason)) = (step.choice.fallback_from, fallback) {
            o["fallback"] = json!({"from": self.name(Some(from)), "reason": reason});
        }
        o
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
                writeln!(
                    out,
                    "t,decision,log_likelihood,{},{},{},fallback_from,fail_safe",
                    p.join(","),
                    n.join(","),
                    tasks.join(",")
                )?;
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
