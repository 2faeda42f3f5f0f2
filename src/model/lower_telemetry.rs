//! Lowering of what `sortie onboard` reads and sends: the `telemetry` block against the
//! DBN's observed variables and the tasks, and the scenarios' `command` clauses.

use super::lower::{Cx, Range, unknown};
use super::telemetry::{
    COMMAND_ACTIONS, COPTER_MODES, Command, Condition, FIELDS, Field, MAX_HEARTBEAT_SLICES, MAX_VALUE_NAME, Rule,
    SENSOR_BITS, Telemetry,
};
use super::*;
use crate::spec::ast;
use crate::spec::codes;
use crate::spec::{Diagnostic, Span};

impl Cx {
    /// The `telemetry` blocks' rules (one block; a second is `E0103`) and the measures'
    /// MAVLink names.
    pub(super) fn telemetry(&mut self, blocks: &[&ast::Telemetry], dbn: &Network, tasks: &[Task]) -> Telemetry {
        let mut out = Telemetry::default();
        let mut named: Vec<(usize, String, Span)> = Vec::new();
        let mut ruled: Vec<(usize, Span)> = Vec::new();
        for rule in blocks.iter().take(1).flat_map(|b| &b.rules) {
            match rule {
                ast::TelemetryRule::State { var, state, condition, otherwise, span } => {
                    let Some(v) = self.telemetry_var(var, dbn, tasks) else { continue };
                    if let Some(&(_, prev)) = ruled.iter().find(|(w, _)| *w == v) {
                        self.diags.push(
                            Diagnostic::error(
                                codes::E0177,
                                format!("`{}` has two telemetry rules", var.name),
                                var.span,
                                "second rule",
                            )
                            .with_label(prev, "first rule"),
                        );
                        continue;
                    }
                    ruled.push((v, *span));
                    let cond = self.condition(condition);
                    let states = self.rule_states(&dbn.vars[v], state, otherwise.as_ref());
                    if let (Some(condition), Some((state, other))) = (cond, states) {
                        out.rules.push(Rule {
                            var: v,
                            state,
                            otherwise: other,
                            explicit_else: otherwise.is_some(),
                            condition,
                        });
                    }
                }
                ast::TelemetryRule::Measure { task, name, span: _ } => {
                    if let Some(t) = self.measured_task(task, name, tasks) {
                        if let Some((_, _, prev)) = named.iter().find(|(u, n, _)| *u == t || *n == name.value) {
                            let d = Diagnostic::error(
                                codes::E0177,
                                format!("a second `measure` for `{}` or for the name \"{}\"", task.name, name.value),
                                task.span,
                                "second measure",
                            );
                            self.diags.push(d.with_label(*prev, "first"));
                            continue;
                        }
                        named.push((t, name.value.clone(), task.span));
                    }
                }
            }
        }
        if let Some(second) = blocks.get(1) {
            let first = blocks[0].span;
            self.diags.push(
                Diagnostic::error(
                    codes::E0103,
                    "a second `telemetry` block",
                    Span::new(second.span.start as usize, second.span.start as usize + "telemetry".len()),
                    "not allowed",
                )
                .with_label(first, "the first is here"),
            );
        }
        out.measures = named.into_iter().map(|(t, n, _)| (t, n)).collect();
        out.measures.sort();
        out
    }

    /// The observed variable a rule sets: a source, or a sensor that no frames give.
    fn telemetry_var(&mut self, var: &ast::Ident, dbn: &Network, tasks: &[Task]) -> Option<usize> {
        let Some(v) = dbn.var_index(&var.name) else {
            let observed: Vec<&str> = dbn.observed().iter().map(|&v| dbn.vars[v].name.as_str()).collect();
            self.diags.push(unknown("sensor or source", var, &observed));
            return None;
        };
        let x = &dbn.vars[v];
        if !matches!(x.kind, VarKind::Sensor | VarKind::Source) {
            let message =
                format!("`{}` is a {} variable; telemetry sets sensors and sources", x.name, x.kind.keyword());
            self.error(codes::E0175, message, var.span, "not observed");
            return None;
        }
        if let Some(Reads::Task(t, _)) = x.reads
            && let Some(kind) = tasks[t].kind
        {
            let message = format!(
                "`{}` reads {}, a {} task: the frames give it, not telemetry",
                x.name,
                tasks[t].name,
                kind.name()
            );
            self.error(codes::E0175, message, var.span, "read from the camera");
            return None;
        }
        Some(v)
    }

    /// The state a rule sets and the one it sets otherwise.
    fn rule_states(&mut self, x: &Var, state: &ast::Ident, otherwise: Option<&ast::Ident>) -> Option<(u16, u16)> {
        let find = |cx: &mut Cx, s: &ast::Ident| {
            let k = x.states.iter().position(|n| *n == s.name);
            if k.is_none() {
                let d = Diagnostic::error(
                    codes::E0176,
                    format!("`{}` is not a state of `{}`", s.name, x.name),
                    s.span,
                    "unknown state",
                );
                cx.diags.push(d.with_note(format!("states of `{}`: {}", x.name, x.states.join(", "))));
            }
            k.map(|k| k as u16)
        };
        let on = find(self, state)?;
        let off = match otherwise {
            Some(o) => find(self, o)?,
            None if x.states.len() == 2 => 1 - on,
            None => {
                let message = format!("`{}` has {} states: say which it reads otherwise", x.name, x.states.len());
                self.error(codes::E0176, message, state.span, "expected `else STATE` after the condition");
                return None;
            }
        };
        if off == on {
            let message = format!("`{}` reads `{}` whether or not the condition holds", x.name, state.name);
            self.error(codes::E0176, message, otherwise.map_or(state.span, |o| o.span), "the same state");
            return None;
        }
        Some((on, off))
    }

    fn condition(&mut self, c: &ast::Condition) -> Option<Condition> {
        match c {
            ast::Condition::HeartbeatMissing { slices, .. } => {
                let n = self.whole(slices, "`heartbeat missing` (slices)")?;
                let range = Range::Count(1, MAX_HEARTBEAT_SLICES);
                self.in_range(&Q::from_integer(n.into()), range, "`heartbeat missing` (slices)", slices.span)
                    .then_some(Condition::HeartbeatMissing(n as u32))
            }
            ast::Condition::Unhealthy { message, bits, .. } => {
                if message.name != "sys_status" {
                    self.diags.push(unknown("message with health bits", message, &["sys_status"]));
                    return None;
                }
                let names: Vec<&str> = SENSOR_BITS.iter().map(|b| b.0).collect();
                let mut mask = 0;
                for b in bits {
                    match SENSOR_BITS.iter().find(|x| x.0 == b.name) {
                        Some((_, bit)) => mask |= bit,
                        None => {
                            self.diags.push(unknown("SYS_STATUS sensor", b, &names));
                            return None;
                        }
                    }
                }
                Some(Condition::Unhealthy(mask))
            }
            ast::Condition::Compare { message, field, above, value, .. } => {
                let Some(f) = Field::parse(&message.name, &field.name) else {
                    let spelt: Vec<String> = FIELDS.iter().map(|x| format!("{}.{}", x.1, x.2)).collect();
                    let names: Vec<&str> = spelt.iter().map(String::as_str).collect();
                    let written = ast::Ident {
                        name: format!("{}.{}", message.name, field.name),
                        span: message.span.to(field.span),
                    };
                    self.diags.push(unknown("telemetry field", &written, &names));
                    return None;
                };
                let q = self.number(value)?;
                let range = Range::Magnitude(u32::MAX.into());
                self.in_range(&q, range, &format!("a threshold on `{}`", f.name()), value.span).then_some(())?;
                Some(Condition::Compare { field: f, above: *above, value: q })
            }
        }
    }

    /// The task a `measure` names: one without a vision kind, with a name MAVLink can carry.
    fn measured_task(&mut self, task: &ast::Ident, name: &ast::Str, tasks: &[Task]) -> Option<usize> {
        let Some(t) = tasks.iter().position(|x| x.name == task.name) else {
            let names: Vec<&str> = tasks.iter().map(|x| x.name.as_str()).collect();
            self.diags.push(unknown("task", task, &names));
            return None;
        };
        if let Some(kind) = tasks[t].kind {
            let message =
                format!("`{}` is a {} task: its measure is computed from frames, not sent", task.name, kind.name());
            self.error(codes::E0178, message, task.span, "a task with a vision kind");
            return None;
        }
        if name.value.is_empty() || name.value.len() > MAX_VALUE_NAME || !name.value.is_ascii() {
            let message = format!(
                "a NAMED_VALUE_FLOAT name is 1 to {MAX_VALUE_NAME} ASCII bytes, found \"{}\" ({} bytes)",
                name.value,
                name.value.len()
            );
            self.error(codes::E0178, message, name.span, "not a MAVLink name");
            return None;
        }
        Some(t)
    }

    /// `command ACTION [MODE]`.
    pub(super) fn command(&mut self, c: &ast::CommandClause) -> Option<Command> {
        let cmd = match c.action.name.as_str() {
            "land" => Command::Land,
            "return_to_launch" => Command::ReturnToLaunch,
            "loiter" => Command::Loiter,
            "hold" => Command::Hold,
            "none" => Command::Nothing,
            "mode" => match &c.mode {
                Some(ast::ModeArg::Name(n)) => match COPTER_MODES.iter().find(|m| m.0 == n.name) {
                    Some(&(_, m)) => Command::Mode(m),
                    None => {
                        let names: Vec<&str> = COPTER_MODES.iter().map(|m| m.0).collect();
                        self.diags.push(unknown("ArduCopter mode", n, &names));
                        return None;
                    }
                },
                Some(ast::ModeArg::Number(n)) => {
                    let m = self.whole(n, "a custom mode")?;
                    let range = Range::Count(0, u32::MAX.into());
                    self.in_range(&Q::from_integer(m.into()), range, "a custom mode", n.span).then_some(())?;
                    Command::Mode(m as u32)
                }
                None => return None,
            },
            _ => {
                self.diags.push(unknown("command", &c.action, COMMAND_ACTIONS));
                return None;
            }
        };
        Some(cmd)
    }

    /// `W0006`: a spec written for `sortie onboard` (a `telemetry` block or a `command`)
    /// whose emergency scenario commands nothing would decide the landing and not land.
    pub(super) fn check_commands(&mut self, items: &[&ast::Scenario], scenarios: &[Scenario], onboard: bool) {
        let commands = scenarios.iter().any(|s| s.command.is_some());
        if !(onboard || commands) {
            return;
        }
        for (item, s) in items.iter().zip(scenarios) {
            if s.emergency && s.command.is_none() {
                let message =
                    format!("the emergency scenario `{}` commands nothing: `sortie onboard` would not land", s.id);
                let d = Diagnostic::warning(codes::W0006, message, item.id.span, "no `command`")
                    .with_note("add `command land` (or `return_to_launch`), or `command none` if that is meant");
                self.diags.push(d);
            }
        }
    }
}
