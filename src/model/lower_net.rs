//! Lowering of `network` and `mcdm` blocks: variables, CPT rows, failures, placements.

use super::lower::{Cx, MAX_MAGNITUDE, Names, Range, unknown};
use super::num::Q;
use super::placement::parse_pattern;
use super::*;
use crate::spec::ast::{self, Decl, Dist, Pat, RowKey};
use crate::spec::codes;
use crate::spec::{Diagnostic, Span};
use num_traits::{One, Zero};

/// Most entries one CPT may expand to (parent configurations x child states).
pub const MAX_CPT_ENTRIES: usize = 1 << 20;

/// Most entries all of a spec's CPTs may expand to together: a short `otherwise` row can
/// stand for a million entries, and thousands of them would take minutes to expand.
pub const MAX_NETWORK_ENTRIES: usize = 1 << 26;

/// Variables allowed per network.
pub const MAX_VARS: usize = 4096;

impl Cx {
    pub(super) fn network(
        &mut self,
        net: NetId,
        block: &ast::NetBlock,
        names: &Names,
        dbn: Option<&Network>,
    ) -> Option<Network> {
        self.spans.0.insert(Site::Network(net), block.span);
        let errors_before = self.diags.iter().filter(|d| d.is_error()).count();
        let mut vars: Vec<Var> = Vec::new();
        let mut var_spans: Vec<&ast::Ident> = Vec::new();
        for d in &block.decls {
            match d {
                Decl::Var(v) => {
                    if let Some(var) = self.var(net, v, names) {
                        self.add_var(net, v, var, (&mut vars, &mut var_spans));
                    }
                }
                Decl::Input(name, span) => {
                    if net == NetId::Dbn {
                        self.error(
                            codes::E0130,
                            "`input` belongs in the `mcdm` block",
                            *span,
                            "not allowed in `network`",
                        );
                        continue;
                    }
                    let Some(dbn) = dbn else { continue };
                    let Some(src) = dbn.var_index(&name.name) else {
                        let cands: Vec<&str> = dbn.vars.iter().map(|v| v.name.as_str()).collect();
                        self.diags.push(unknown("network variable", name, &cands));
                        continue;
                    };
                    if let Some(prev) = var_spans.iter().find(|p| p.name == name.name) {
                        let prev = prev.span;
                        self.duplicate("variable", name, prev);
                        continue;
                    }
                    self.spans.0.insert(Site::Var(net, vars.len()), name.span);
                    vars.push(Var { kind: VarKind::Input, ..dbn.vars[src].clone() });
                    var_spans.push(name);
                }
                _ => {}
            }
        }
        if vars.len() > MAX_VARS {
            self.error(
                codes::E0131,
                format!("{} variables, the limit is {MAX_VARS}", vars.len()),
                block.span,
                "too many variables",
            );
            return None;
        }
        self.check_roles(net, block, &vars, names);
        let n = vars.len();
        let mut network = Network { cpt: vec![None; n], initial: vec![None; n], vars, ..Network::default() };
        let mut cpt_spans: Vec<Option<Span>> = vec![None; 2 * n];
        for d in &block.decls {
            match d {
                Decl::Cpt(c) => self.cpt(net, c, &mut network, &mut cpt_spans),
                Decl::Failure(f) => self.failure(net, f, &mut network),
                Decl::Threshold(t) => self.threshold(net, t, &mut network),
                Decl::Fallback(s, span) => self.fallback(net, s, *span, &mut network),
                Decl::Hysteresis(p, span) => {
                    self.network_hold(net, Site::Hysteresis, (Some(p), None), *span, &mut network)
                }
                Decl::Dwell(n, span) => self.network_hold(net, Site::Dwell, (None, Some(n)), *span, &mut network),
                Decl::Switches(k, w, span) => self.switch_limit(net, (k, w), *span, &mut network),
                _ => {}
            }
        }
        self.check_cpts_present(net, &mut network, &var_spans, &cpt_spans);
        let errors_after = self.diags.iter().filter(|d| d.is_error()).count();
        (errors_after == errors_before).then_some(network)
    }

    /// Adds a lowered variable unless its name is taken; two variables may not answer to one
    /// name of the file they came from either.
    fn add_var<'a>(
        &mut self,
        net: NetId,
        v: &'a ast::VarDecl,
        var: Var,
        (vars, spans): (&mut Vec<Var>, &mut Vec<&'a ast::Ident>),
    ) {
        if let Some(prev) = spans.iter().find(|p| p.name == v.name.name) {
            let prev = prev.span;
            self.duplicate("variable", &v.name, prev);
            return;
        }
        if let Some(other) = vars.iter().find(|o| o.file_name() == var.file_name()) {
            let msg = format!("variables `{}` and `{}` both answer to `{}`", other.name, var.name, var.file_name());
            self.error(codes::E0167, msg, v.name.span, "a second variable under this name");
        }
        self.spans.0.insert(Site::Var(net, vars.len()), v.name.span);
        vars.push(var);
        spans.push(&v.name);
    }

    fn var(&mut self, net: NetId, v: &ast::VarDecl, names: &Names) -> Option<Var> {
        let kind = self.var_kind(net, v)?;
        let mut states: Vec<String> = Vec::new();
        for (k, s) in v.states.iter().enumerate() {
            if let Some(prev) = v.states[..k].iter().find(|p| p.name == s.name) {
                // Reported once; the first occurrence stands so later rows still resolve.
                self.duplicate("state", s, prev.span);
                continue;
            }
            states.push(s.name.clone());
        }
        let reads = self.var_reads(v, kind, names);
        let (weight, utility) = if kind == VarKind::Criterion {
            self.criterion(v)
        } else {
            if let Some(w) = &v.weight {
                self.error(codes::E0134, "only a `criterion` has a weight", w.span, "unexpected `weight`");
            }
            if let Some((s, _)) = v.utility.first() {
                self.error(codes::E0134, "only a `criterion` has utilities", s.span, "unexpected `utility`");
            }
            (None, Vec::new())
        };
        let above = self.var_above(v, kind, &reads, names)?;
        let derived = self.var_derived(v, kind, &states, names);
        let meta = self.var_meta(v, &states);
        Some(Var { name: v.name.name.clone(), kind, states, reads, weight, utility, above, derived, meta })
    }

    /// The title and attributes: each key once per state (or for the variable), on a state
    /// it has; an `id` is a name, so it is not empty and not shared by two states.
    fn var_meta(&mut self, v: &ast::VarDecl, states: &[String]) -> VarMeta {
        let mut meta = VarMeta { title: v.title.as_ref().map(|t| t.value.clone()), attributes: Vec::new() };
        let mut seen: Vec<(Option<usize>, &str, Span)> = Vec::new();
        for a in &v.attributes {
            let state = match &a.state {
                None => None,
                Some(s) => match states.iter().position(|x| *x == s.name) {
                    Some(k) => Some(k),
                    None => {
                        let cands: Vec<&str> = states.iter().map(String::as_str).collect();
                        self.diags.push(unknown("state", s, &cands));
                        continue;
                    }
                },
            };
            if let Some((_, _, prev)) = seen.iter().find(|(s, k, _)| *s == state && *k == a.key.name) {
                let prev = *prev;
                let msg = format!("attribute `{}` is given twice", a.key.name);
                self.diags.push(
                    Diagnostic::error(codes::E0166, msg, a.key.span, "given again here").with_label(prev, "first here"),
                );
                continue;
            }
            if a.key.name == ID_ATTRIBUTE && a.value.value.is_empty() {
                self.error(codes::E0166, "an `id` is a name and cannot be empty", a.value.span, "empty");
                continue;
            }
            seen.push((state, &a.key.name, a.key.span));
            meta.attributes.push((state, a.key.name.clone(), a.value.value.clone()));
        }
        let answers: Vec<&str> =
            (0..states.len()).map(|k| meta.get(Some(k), ID_ATTRIBUTE).unwrap_or(&states[k])).collect();
        for k in 0..states.len() {
            if let Some(j) = (0..k).find(|&j| answers[j] == answers[k]) {
                let (a, b, name) = (&states[j], &states[k], answers[k]);
                let msg = format!("states `{a}` and `{b}` of `{}` both answer to `{name}`", v.name.name);
                self.error(codes::E0167, msg, v.name.span, "two states under one name");
            }
        }
        meta
    }

    /// The variable's kind, one its network has.
    fn var_kind(&mut self, net: NetId, v: &ast::VarDecl) -> Option<VarKind> {
        let kind = match (net, v.kind.name.as_str()) {
            (NetId::Dbn, "chance") => VarKind::Chance,
            (NetId::Dbn, "sensor") => VarKind::Sensor,
            (NetId::Dbn, "source") => VarKind::Source,
            (_, "decision") => VarKind::Decision,
            (NetId::Mcdm, "external") => VarKind::External,
            (NetId::Mcdm, "subcriterion") => VarKind::Subcriterion,
            (NetId::Mcdm, "criterion") => VarKind::Criterion,
            (NetId::Dbn, k) => {
                self.error(
                    codes::E0132,
                    format!("`{k}` variables belong in the `mcdm` block"),
                    v.kind.span,
                    "expected `chance`, `sensor`, `source` or `decision`",
                );
                return None;
            }
            (NetId::Mcdm, k) => {
                self.error(
                    codes::E0132,
                    format!("`{k}` variables belong in the `network` block"),
                    v.kind.span,
                    "expected `decision`, `external`, `subcriterion` or `criterion`",
                );
                return None;
            }
        };
        Some(kind)
    }

    /// What a sensor, source or external factor reads (reported where it must not read).
    fn var_reads(&mut self, v: &ast::VarDecl, kind: VarKind, names: &Names) -> Option<Reads> {
        match (&v.reads, kind) {
            (Some(r), _) if self.network_file => {
                self.error(
                    codes::E0170,
                    "a network file declares no tasks or signals to read",
                    r.span,
                    "`reads` needs a mission; paste the block into one (`sortie import --as-network`)",
                );
                None
            }
            (None, _) if self.network_file => None,
            (Some(r), VarKind::Sensor | VarKind::Source | VarKind::External) => self.reads(r, names),
            (Some(r), _) => {
                self.error(
                    codes::E0133,
                    format!("a `{}` variable reads nothing", kind.keyword()),
                    r.span,
                    "only sensors, sources and external factors read a task or signal",
                );
                None
            }
            (None, VarKind::Sensor) => {
                self.error(
                    codes::E0133,
                    format!("sensor `{}` does not say what it reads", v.name.name),
                    v.name.span,
                    "expected `reads TASK[(camera)]` or `reads SIGNAL`",
                );
                None
            }
            (None, _) => None,
        }
    }

    /// A sensor's `above` threshold: `Some(None)` without one (or after reporting a task
    /// with no measure, so the variable stays), `None` when the variable is dropped.
    fn var_above(
        &mut self,
        v: &ast::VarDecl,
        kind: VarKind,
        reads: &Option<Reads>,
        names: &Names,
    ) -> Option<Option<Q>> {
        let above = match (&v.above, reads) {
            (None, _) => None,
            // Its `reads` is already reported (E0170); the measure goes with it.
            (Some(_), None) if self.network_file && v.reads.is_some() => None,
            (Some(x), Some(Reads::Task(t, _))) if kind == VarKind::Sensor => {
                let task = &names.tasks[*t];
                // A task without a kind is the user's own detector: its measure comes from
                // outside, so the threshold stands. A kind without a measure has none to give.
                if let Some(k) = task.kind.filter(|k| k.measure().is_none()) {
                    let why = format!("a task of kind `{}` has no measure", k.name());
                    self.diags.push(
                        Diagnostic::error(
                            codes::E0118,
                            format!("`{}` reads `{}` above a threshold, but {why}", v.name.name, task.name),
                            x.span,
                            "nothing to compare with this threshold",
                        )
                        .with_note(
                            "give the task a `kind` with a measure, or no `kind` for a detector of your own (spec/LANGUAGE.md, \"Task kinds\")",
                        ),
                    );
                    // The variable stays, so its CPT is not reported as unknown.
                    None
                } else {
                    let q = self.number(x)?;
                    self.in_range(&q, Range::Magnitude(MAX_MAGNITUDE), "`above`", x.span).then_some(q)
                }
            }
            (Some(x), _) => {
                self.error(
                    codes::E0157,
                    "`above` gives the measure at which a sensor on a task reads its last state",
                    x.span,
                    "only for `sensor ... reads TASK`",
                );
                return None;
            }
        };
        Some(above)
    }

    /// A criterion's `from FIGURE` clause.
    fn var_derived(&mut self, v: &ast::VarDecl, kind: VarKind, states: &[String], names: &Names) -> Option<Derived> {
        match &v.from {
            None => None,
            // On an error in the clause no model is built; the stand-in only keeps a `has
            // no CPT` error from following it.
            Some(f) if matches!(kind, VarKind::Criterion | VarKind::Subcriterion) => self
                .derived(f, states, names)
                .or(Some(Derived { figure: FigureKind::Latency, cuts: Vec::new(), otherwise: 0 })),
            Some(f) => {
                self.error(
                    codes::E0158,
                    format!("a `{}` variable is not derived from a figure", kind.keyword()),
                    f.span,
                    "only an mcdm `criterion` or `subcriterion` takes `from FIGURE {..}`",
                );
                None
            }
        }
    }

    /// `from FIGURE {STATE AT_LEAST ...}`: a known figure, listed states that exist, once
    /// each, and exactly one state left for when no cut is reached.
    fn derived(&mut self, f: &ast::FromClause, states: &[String], names: &Names) -> Option<Derived> {
        let Some(figure) = FigureKind::ALL.into_iter().find(|k| k.name() == f.figure.name) else {
            let list: Vec<&str> = FigureKind::ALL.iter().map(|k| k.name()).collect();
            self.diags.push(unknown("figure", &f.figure, &list));
            return None;
        };
        let mut cuts: Vec<(usize, Q)> = Vec::new();
        for (st, n) in &f.cuts {
            let Some(k) = states.iter().position(|x| *x == st.name) else {
                let list: Vec<&str> = states.iter().map(String::as_str).collect();
                self.diags.push(unknown("state", st, &list));
                return None;
            };
            if cuts.iter().any(|&(c, _)| c == k) {
                self.error(codes::E0159, format!("state `{}` has two cuts", st.name), st.span, "listed again");
                return None;
            }
            let q = self.number(n)?;
            if !self.in_range(&q, Range::Magnitude(MAX_MAGNITUDE), "a cut", n.span) {
                return None;
            }
            cuts.push((k, q));
        }
        let rest: Vec<usize> = (0..states.len()).filter(|k| !cuts.iter().any(|(c, _)| c == k)).collect();
        let [otherwise] = rest[..] else {
            self.error(
                codes::E0159,
                format!(
                    "`from {}` must leave exactly one state without a cut, for when no cut is reached",
                    figure.name()
                ),
                f.span,
                format!("{} state(s) without a cut", rest.len()),
            );
            return None;
        };
        if figure == FigureKind::Energy {
            for t in names.tasks {
                for (side, imp) in [("sw", &t.sw), ("hw", &t.hw)] {
                    if imp.as_ref().is_some_and(|i| i.energy_mj.is_none()) {
                        self.error(
                            codes::E0159,
                            format!(
                                "`from energy` needs every implementation's energy; `{}`'s {side} has none",
                                t.name
                            ),
                            f.figure.span,
                            "the energy of a placement is the sum over its tasks",
                        );
                        return None;
                    }
                }
            }
        }
        Some(Derived { figure, cuts, otherwise })
    }

    fn reads(&mut self, r: &ast::Run, names: &Names) -> Option<Reads> {
        if let Some(t) = names.tasks.iter().position(|t| t.name == r.task.name) {
            let camera = r.camera.as_ref().and_then(|c| self.camera(c, names.cameras));
            return Some(Reads::Task(t, camera));
        }
        if let Some(s) = names.signals.iter().position(|s| s.name == r.task.name) {
            if let Some(c) = &r.camera {
                self.error(codes::E0135, "a signal has no camera", c.span, "remove the camera");
            }
            return Some(Reads::Signal(s));
        }
        let cands: Vec<&str> =
            names.tasks.iter().map(|t| t.name.as_str()).chain(names.signals.iter().map(|s| s.name.as_str())).collect();
        self.diags.push(unknown("task or signal", &r.task, &cands));
        None
    }

    fn criterion(&mut self, v: &ast::VarDecl) -> (Option<Q>, Vec<Q>) {
        let weight = match &v.weight {
            Some(w) => {
                let q = self.number(w);
                q.filter(|q| self.in_range(q, Range::Count(0, MAX_MAGNITUDE), "a weight", w.span))
            }
            None => {
                self.error(
                    codes::E0136,
                    format!("criterion `{}` has no weight", v.name.name),
                    v.name.span,
                    "expected `weight W`",
                );
                None
            }
        };
        if v.utility.is_empty() {
            self.error(
                codes::E0136,
                format!("criterion `{}` has no utilities", v.name.name),
                v.name.span,
                "expected `utility { STATE U ... }`",
            );
            return (weight, Vec::new());
        }
        let names: Vec<&str> = v.states.iter().map(|s| s.name.as_str()).collect();
        let utility = self.named_values(&v.utility, &names, v.name.span, "utility").unwrap_or_default();
        for (q, (_, n)) in utility.iter().zip(&v.utility) {
            self.in_range(q, Range::Magnitude(MAX_MAGNITUDE), "a utility", n.span);
        }
        (weight, utility)
    }

    /// Values given by state name, every state exactly once, in state order.
    fn named_values(
        &mut self,
        entries: &[(ast::Ident, ast::Number)],
        states: &[&str],
        at: Span,
        what: &str,
    ) -> Option<Vec<Q>> {
        let mut out: Vec<Option<Q>> = vec![None; states.len()];
        let mut ok = true;
        for (s, p) in entries {
            let Some(k) = states.iter().position(|x| *x == s.name) else {
                self.diags.push(unknown("state", s, states));
                ok = false;
                continue;
            };
            if out[k].is_some() {
                self.error(
                    codes::E0137,
                    format!("state `{}` is given twice", s.name),
                    s.span,
                    format!("a second {what} for it"),
                );
                ok = false;
            }
            out[k] = self.number(p);
            ok &= out[k].is_some();
        }
        let missing: Vec<&str> = states.iter().zip(&out).filter(|(_, v)| v.is_none()).map(|(s, _)| *s).collect();
        if ok && !missing.is_empty() {
            let list = missing.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ");
            self.diags.push(
                Diagnostic::error(
                    codes::E0138,
                    format!("no {what} for {list}"),
                    at,
                    format!("expected a {what} for every state"),
                )
                .with_note("name every state, or write a sparse row `{state p ...}` in which the others are 0"),
            );
            return None;
        }
        ok.then(|| out.into_iter().map(Option::unwrap_or_default).collect())
    }

    fn check_input(&mut self, start: Span, vars: &[Var]) {
        if vars.iter().filter(|v| v.kind == VarKind::Input).count() != 1 {
            self.error(
                codes::E0141,
                "the mcdm block needs exactly one `input` (the scenario variable)",
                start,
                "expected `input scenario`",
            );
        }
    }

    /// One decision per network (an MCDM whose criteria are derived from the placements'
    /// figures may have none: its placements are generated); the DBN's decision states are the scenarios; the MCDM
    /// has one input and placement patterns for every scenario's task count.
    fn check_roles(&mut self, net: NetId, block: &ast::NetBlock, vars: &[Var], names: &Names) {
        let start =
            Span::new(block.span.start as usize, block.span.start as usize + if net == NetId::Dbn { 7 } else { 4 });
        let decisions: Vec<usize> = (0..vars.len()).filter(|&k| vars[k].kind == VarKind::Decision).collect();
        if self.network_file {
            // No scenarios or tasks: at most one decision with free states, at most one input.
            if let [_, second, ..] = decisions[..] {
                let sp = self.spans.get(Site::Var(net, second));
                self.error(codes::E0139, "a second `decision` variable", sp, "a network has exactly one");
            }
            if vars.iter().filter(|v| v.kind == VarKind::Input).count() > 1 {
                self.error(codes::E0141, "the mcdm block has more than one `input`", start, "expected at most one");
            }
            return;
        }
        match decisions.as_slice() {
            // Placements generated from the tasks, scored by criteria derived from their figures.
            [] if net == NetId::Mcdm && vars.iter().any(|v| v.derived.is_some()) => {
                self.check_input(start, vars);
                return;
            }
            [] => {
                let what = if net == NetId::Dbn { "the scenario node" } else { "the placement decision" };
                self.error(
                    codes::E0139,
                    format!("no `decision` variable ({what})"),
                    start,
                    if net == NetId::Dbn {
                        "expected one `decision` variable in this block"
                    } else {
                        "expected a `decision` with a placement pattern per state, or criteria derived from the placements' figures (`from FIGURE {..}`)"
                    },
                );
                return;
            }
            [_] => {}
            [_, second, ..] => {
                let sp = self.spans.get(Site::Var(net, *second));
                self.error(codes::E0139, "a second `decision` variable", sp, "a network has exactly one");
                return;
            }
        }
        let d = &vars[decisions[0]];
        let dspan = self.spans.get(Site::Var(net, decisions[0]));
        if net == NetId::Dbn {
            self.check_scenario_states(d, dspan, names);
            return;
        }
        self.check_input(start, vars);
        for st in &d.states {
            if parse_pattern(st).is_none() {
                self.error(
                    codes::E0142,
                    format!("placement `{st}` is not a pattern like `hw_sw`"),
                    dspan,
                    "states are `hw`/`sw` per task, joined by `_`",
                );
            }
        }
        for s in names.scenarios {
            for pat in patterns(s.runs.len()) {
                if !d.states.contains(&pat) {
                    self.error(
                        codes::E0143,
                        format!("placement `{pat}` is missing, scenario `{}` runs {} task(s)", s.id, s.runs.len()),
                        dspan,
                        "every hw/sw assignment needs a state",
                    );
                }
            }
        }
        self.deprecated_patterns(d, dspan, names);
    }

    /// The scenario node's states are the declared scenarios, each once.
    fn check_scenario_states(&mut self, d: &Var, dspan: Span, names: &Names) {
        for s in names.scenarios {
            if !d.states.contains(&s.id) {
                self.error(
                    codes::E0140,
                    format!("scenario `{}` is not a state of `{}`", s.id, d.name),
                    dspan,
                    "every scenario must be a state of the decision variable",
                );
            }
        }
        for st in &d.states {
            if !names.scenarios.iter().any(|s| &s.id == st) {
                self.error(
                    codes::E0140,
                    format!("state `{st}` of `{}` is not a declared scenario", d.name),
                    dspan,
                    "every state must be a scenario",
                );
            }
        }
    }

    /// Positional patterns still work, with a warning (`W0005`) that shows what one of them
    /// means in each scenario, named by task, and the form that replaces them.
    fn deprecated_patterns(&mut self, d: &Var, dspan: Span, names: &Names) {
        // The first of the longest mixed patterns shows best that one word names different
        // tasks per scenario (`max_by_key` keeps the last maximum, hence `rev`).
        let mixed = |p: &Vec<super::placement::Site>| p.iter().any(|s| *s != p[0]);
        let Some(pat) = d
            .states
            .iter()
            .rev()
            .filter_map(|st| Some((st, parse_pattern(st)?)))
            .max_by_key(|(_, p)| (p.len(), mixed(p)))
        else {
            return;
        };
        let mut w = Diagnostic::warning(
            codes::W0005,
            format!("placement patterns such as `{}` are positional and deprecated", pat.0),
            dspan,
            "positional placements",
        );
        for s in names.scenarios.iter().filter(|s| s.runs.len() == pat.1.len()) {
            let named: Vec<String> = s
                .runs
                .iter()
                .zip(&pat.1)
                .map(|(r, site)| format!("{}={}", names.tasks[r.task].name, site.name()))
                .collect();
            w = w.with_note(format!("in `{}`, `{}` is `{}`", s.id, pat.0, named.join(" ")));
        }
        w = w.with_note(
            "omit the `decision` and derive the criteria from the placements' figures (`from speedup {high 1.5}`, \
             LANGUAGE.md \"Derived criteria\"): the placements are then generated and named by task",
        );
        self.diags.push(w);
    }

    fn cpt(&mut self, net: NetId, c: &ast::CptDecl, network: &mut Network, seen: &mut [Option<Span>]) {
        let names: Vec<&str> = network.vars.iter().map(|v| v.name.as_str()).collect();
        let Some(child) = network.var_index(&c.child.name) else {
            self.diags.push(unknown("variable", &c.child, &names));
            return;
        };
        let slot = 2 * child + usize::from(c.initial);
        if let Some(prev) = seen[slot] {
            let what = if c.initial { "initial CPT" } else { "CPT" };
            self.duplicate(what, &c.child, prev);
            return;
        }
        seen[slot] = Some(c.child.span);
        let kind = network.vars[child].kind;
        if net == NetId::Mcdm && matches!(kind, VarKind::Input | VarKind::Decision) {
            self.error(
                codes::E0144,
                format!("`{}` is a {} and has no CPT", c.child.name, kind.keyword()),
                c.child.span,
                "remove this table",
            );
            return;
        }
        if let Some(d) = &network.vars[child].derived {
            self.error(
                codes::E0144,
                format!("`{}` is derived from `{}` and has no CPT", c.child.name, d.figure.name()),
                c.child.span,
                "remove this table, or the `from` clause",
            );
            return;
        }
        let key = CptKey { net, var: child, initial: c.initial };
        self.spans.0.insert(Site::Cpt(key), c.span);
        let Some(parents) = self.cpt_parents(net, c, network, key) else { return };
        if !self.cpt_fits(c, network, child, &parents) {
            return;
        }
        let mut rows = Vec::new();
        for (r_idx, row) in c.rows.iter().enumerate() {
            let Some(matcher) = self.row_match(c, &row.key, &parents, network) else { continue };
            let states: Vec<&str> = network.vars[child].states.iter().map(String::as_str).collect();
            let Some(probs) = self.dist(&row.dist, &states) else { continue };
            self.spans.0.insert(Site::Row(key, r_idx), row.span);
            rows.push(CptRow { key: matcher, probs, written_sum: None });
        }
        let cpt = Cpt { parents, rows };
        if c.initial {
            network.initial[child] = Some(cpt);
        } else {
            network.cpt[child] = Some(cpt);
        }
    }

    /// The CPT's parents, each a variable of the network listed once (with no lag in the
    /// mcdm network or an `initial` table); `None` after reporting any that is not.
    fn cpt_parents(&mut self, net: NetId, c: &ast::CptDecl, network: &Network, key: CptKey) -> Option<Vec<Parent>> {
        let names: Vec<&str> = network.vars.iter().map(|v| v.name.as_str()).collect();
        let mut parents = Vec::new();
        let mut ok = true;
        for (k, p) in c.parents.iter().enumerate() {
            let Some(var) = network.var_index(&p.name.name) else {
                self.diags.push(unknown("variable", &p.name, &names));
                ok = false;
                continue;
            };
            if net == NetId::Mcdm && p.lag > 0 {
                self.error(codes::E0145, "the mcdm network is static", p.span, "no `[t-k]` parents here");
                ok = false;
            }
            if c.initial && p.lag > 0 {
                self.error(
                    codes::E0145,
                    "slice 0 has no previous slice",
                    p.span,
                    "an `initial` CPT has no `[t-k]` parents",
                );
                ok = false;
            }
            let parent = Parent { var, lag: p.lag };
            if parents.contains(&parent) {
                self.error(
                    codes::E0146,
                    format!("parent `{}` is listed twice", p.name.name),
                    p.span,
                    "duplicate parent",
                );
                ok = false;
            }
            self.spans.0.insert(Site::Parent(key, k), p.span);
            parents.push(parent);
        }
        ok.then_some(parents)
    }

    /// Whether the table, and the network's tables with it, stay within the size limits
    /// (reported when not).
    fn cpt_fits(&mut self, c: &ast::CptDecl, network: &Network, child: usize, parents: &[Parent]) -> bool {
        let child_states = network.vars[child].states.len();
        let configs = parents.iter().try_fold(1usize, |acc, p| acc.checked_mul(network.vars[p.var].states.len()));
        let entries = configs.and_then(|n| n.checked_mul(child_states));
        if entries.is_none_or(|n| n > MAX_CPT_ENTRIES) {
            self.error(
                codes::E0147,
                format!("the CPT of `{}` would have more than {MAX_CPT_ENTRIES} entries", c.child.name),
                c.child.span,
                "too large",
            );
            return false;
        }
        self.entries = self.entries.saturating_add(entries.unwrap_or(0));
        if self.entries > MAX_NETWORK_ENTRIES {
            self.error(
                codes::E0147,
                format!(
                    "with the CPT of `{}` the tables expand to more than {MAX_NETWORK_ENTRIES} entries in all",
                    c.child.name
                ),
                c.child.span,
                "too large",
            );
            self.entries = 0;
            return false;
        }
        true
    }

    /// A row's key against the parents: `None` after reporting a pattern of the wrong length.
    fn row_match(&mut self, c: &ast::CptDecl, key: &RowKey, parents: &[Parent], network: &Network) -> Option<RowMatch> {
        let matcher = match key {
            RowKey::Unconditional => RowMatch::Pattern(Vec::new()),
            RowKey::Otherwise(_) => RowMatch::Otherwise,
            RowKey::Pattern(pats) => {
                if pats.len() != parents.len() {
                    let sp = pat_span(pats);
                    self.error(
                        codes::E0148,
                        format!(
                            "this row has {} pattern(s) but `{}` has {} parent(s)",
                            pats.len(),
                            c.child.name,
                            parents.len()
                        ),
                        sp,
                        format!("expected {} comma-separated states or `*`", parents.len()),
                    );
                    return None;
                }
                let mut m = Vec::new();
                for (p, parent) in pats.iter().zip(parents) {
                    match p {
                        Pat::Any(_) => m.push(None),
                        Pat::State(s) => {
                            let pv = &network.vars[parent.var];
                            match pv.states.iter().position(|x| *x == s.name) {
                                Some(k) => m.push(Some(k)),
                                None => {
                                    let cands: Vec<&str> = pv.states.iter().map(String::as_str).collect();
                                    self.diags.push(unknown(&format!("state of `{}`", pv.name), s, &cands));
                                    m.push(None);
                                }
                            }
                        }
                    }
                }
                RowMatch::Pattern(m)
            }
        };
        Some(matcher)
    }

    fn dist(&mut self, d: &Dist, states: &[&str]) -> Option<Vec<Q>> {
        match d {
            Dist::Named(es, span) => self.named_values(es, states, *span, "probability"),
            Dist::Sparse(es, _) => {
                let mut out = vec![Q::zero(); states.len()];
                let mut seen = vec![false; states.len()];
                let mut ok = true;
                for (s, p) in es {
                    let Some(k) = states.iter().position(|x| *x == s.name) else {
                        self.diags.push(unknown("state", s, states));
                        ok = false;
                        continue;
                    };
                    if seen[k] {
                        self.error(
                            codes::E0137,
                            format!("state `{}` is given twice", s.name),
                            s.span,
                            "a second probability for it",
                        );
                        ok = false;
                    }
                    seen[k] = true;
                    out[k] = self.number(p)?;
                }
                ok.then_some(out)
            }
            Dist::Positional(ps, span) => {
                if ps.len() != states.len() {
                    self.error(
                        codes::E0149,
                        format!("{} probabilities for {} states", ps.len(), states.len()),
                        *span,
                        format!("expected {} numbers, in state order", states.len()),
                    );
                    return None;
                }
                ps.iter().map(|p| self.number(p)).collect()
            }
        }
    }

    fn failure(&mut self, net: NetId, f: &ast::FailureDecl, network: &mut Network) {
        if net == NetId::Mcdm {
            self.error(codes::E0150, "failures are declared in the `network` block", f.span, "not allowed in `mcdm`");
            return;
        }
        let names: Vec<&str> = network.vars.iter().map(|v| v.name.as_str()).collect();
        let Some(var) = network.var_index(&f.var.name) else {
            self.diags.push(unknown("variable", &f.var, &names));
            return;
        };
        let v = &network.vars[var];
        if !v.kind.is_observable() {
            self.error(
                codes::E0151,
                format!("`{}` is a {} variable and is never observed", v.name, v.kind.keyword()),
                f.var.span,
                "a failure is evidence on a sensor or source",
            );
            return;
        }
        let cands: Vec<&str> = v.states.iter().map(String::as_str).collect();
        let Some(state) = v.states.iter().position(|s| *s == f.state.name) else {
            self.diags.push(unknown(&format!("state of `{}`", v.name), &f.state, &cands));
            return;
        };
        if network.failures.contains(&(var, state)) {
            self.error(codes::E0152, "this failure is declared twice", f.span, "duplicate");
            return;
        }
        self.spans.0.insert(Site::Failure(network.failures.len()), f.span);
        network.failures.push((var, state));
    }

    /// The decision variable's state named `state`, or an error (rules live in `network`).
    fn decision_state(
        &mut self,
        net: NetId,
        what: &str,
        state: &ast::Ident,
        span: Span,
        network: &Network,
    ) -> Option<usize> {
        if net == NetId::Mcdm {
            self.error(
                codes::E0153,
                format!("{what} rules are declared in the `network` block"),
                span,
                "not allowed in `mcdm`",
            );
            return None;
        }
        let Some(d) = network.decision() else {
            self.error(
                codes::E0154,
                format!("a {what} rule needs the network's `decision` variable"),
                span,
                "no decision variable",
            );
            return None;
        };
        let states = &network.vars[d].states;
        let found = states.iter().position(|s| *s == state.name);
        if found.is_none() {
            let cands: Vec<&str> = states.iter().map(String::as_str).collect();
            self.diags.push(unknown(&format!("state of `{}`", network.vars[d].name), state, &cands));
        }
        found
    }

    fn threshold(&mut self, net: NetId, t: &ast::ThresholdDecl, network: &mut Network) {
        let Some(state) = self.decision_state(net, "threshold", &t.state, t.span, network) else {
            return;
        };
        let Some(at_least) = self.number(&t.at_least) else {
            return;
        };
        if at_least < Q::zero() || at_least > Q::one() {
            self.error(codes::E0155, "a threshold is a probability, in [0, 1]", t.at_least.span, "out of range");
            return;
        }
        self.spans.0.insert(Site::Threshold(network.thresholds.len()), t.span);
        network.thresholds.push(Threshold { state, at_least, immediate: t.immediate.is_some() });
    }

    /// The network's `hysteresis` or `dwell`: once, in the DBN, which has a decision variable.
    fn network_hold(
        &mut self,
        net: NetId,
        site: Site,
        (margin, dwell): (Option<&ast::Number>, Option<&ast::Number>),
        span: Span,
        network: &mut Network,
    ) {
        let what = if site == Site::Dwell { "dwell" } else { "hysteresis" };
        if !self.network_rule(net, what, site, span, network) {
            return;
        }
        let Hold { margin, dwell } = self.hold(margin, dwell);
        network.hold.margin = margin.or(network.hold.margin.take());
        network.hold.dwell = dwell.or(network.hold.dwell);
    }

    /// A decision rule of the network block (`hysteresis`, `dwell`, `switches`): in the DBN,
    /// which has a decision variable, once. False (reported) otherwise.
    fn network_rule(&mut self, net: NetId, what: &str, site: Site, span: Span, network: &Network) -> bool {
        if net == NetId::Mcdm {
            self.error(
                codes::E0153,
                format!("`{what}` is declared in the `network` block"),
                span,
                "not allowed in `mcdm`",
            );
            return false;
        }
        if network.decision().is_none() {
            self.error(
                codes::E0154,
                format!("`{what}` needs the network's `decision` variable"),
                span,
                "no decision variable",
            );
            return false;
        }
        if self.spans.0.contains_key(&site) {
            self.error(codes::E0156, format!("a second `{what}`"), span, "duplicate");
            return false;
        }
        self.spans.0.insert(site, span);
        true
    }

    /// `switches K in W`: once, in the DBN; W from 2 to `MAX_SWITCH_WINDOW`, K below W.
    fn switch_limit(&mut self, net: NetId, (k, w): (&ast::Number, &ast::Number), span: Span, network: &mut Network) {
        if !self.network_rule(net, "switches", Site::Switches, span, network) {
            return;
        }
        let in_range = |cx: &mut Cx, n: &ast::Number, range: Range, what: &str| {
            let v = cx.whole(n, what)?;
            cx.in_range(&Q::from_integer(v.into()), range, what, n.span).then_some(v)
        };
        let window_range = Range::Count(2, MAX_SWITCH_WINDOW.into());
        let Some(window) = in_range(self, w, window_range, "the window of `switches` (slices)") else { return };
        let Some(at_most) = in_range(self, k, Range::Count(0, window - 1), "`switches` (a count below its window)")
        else {
            return;
        };
        network.switch_limit = Some(SwitchLimit { at_most: at_most as u32, window: window as u32 });
    }

    fn fallback(&mut self, net: NetId, state: &ast::Ident, span: Span, network: &mut Network) {
        let Some(s) = self.decision_state(net, "fallback", state, span, network) else {
            return;
        };
        if network.fallback.is_some() {
            self.error(codes::E0156, "a second `fallback`", span, "duplicate");
            return;
        }
        self.spans.0.insert(Site::Fallback, span);
        network.fallback = Some(s);
    }

    /// `declared` marks tables that were written, even if they failed to lower (their own
    /// errors are reported already).
    fn check_cpts_present(
        &mut self,
        net: NetId,
        network: &mut Network,
        idents: &[&ast::Ident],
        declared: &[Option<Span>],
    ) {
        // A derived variable is observed for every alternative (its state is computed), so
        // its table is a root with a uniform row: as evidence, the prior drops out.
        for k in 0..network.vars.len() {
            if network.vars[k].derived.is_some() && network.cpt[k].is_none() {
                let n = network.vars[k].states.len();
                let row = CptRow {
                    key: RowMatch::Pattern(Vec::new()),
                    probs: vec![Q::new(1.into(), (n as i64).into()); n],
                    written_sum: None,
                };
                network.cpt[k] = Some(Cpt { parents: Vec::new(), rows: vec![row] });
            }
        }
        for (k, v) in network.vars.iter().enumerate() {
            let needs = !(net == NetId::Mcdm && matches!(v.kind, VarKind::Input | VarKind::Decision));
            let span = idents.get(k).map_or(Span::default(), |i| i.span);
            match &network.cpt[k] {
                None if needs && declared[2 * k].is_none() => {
                    self.error(
                        codes::E0153,
                        format!("`{}` has no CPT", v.name),
                        span,
                        format!("expected `{} | PARENTS {{ .. }}` or `{} {{ .. }}`", v.name, v.name),
                    );
                }
                Some(c) if c.parents.iter().any(|p| p.lag > 0) && network.initial[k].is_none() => {
                    self.error(
                        codes::E0154,
                        format!("`{}` depends on the previous slice but has no `initial` CPT", v.name),
                        span,
                        format!("expected `initial {} {{ .. }}` for slice 0", v.name),
                    );
                }
                _ => {}
            }
        }
    }
}

fn pat_span(pats: &[Pat]) -> Span {
    let sp = |p: &Pat| match p {
        Pat::Any(s) => *s,
        Pat::State(i) => i.span,
    };
    match (pats.first(), pats.last()) {
        (Some(a), Some(b)) => sp(a).to(sp(b)),
        _ => Span::default(),
    }
}

/// Every placement pattern for `n` tasks, `hw` first (`hw_hw, hw_sw, sw_hw, sw_sw`).
pub fn patterns(n: usize) -> Vec<String> {
    if n == 0 {
        return Vec::new();
    }
    (0..1usize << n)
        .map(|bits| {
            (0..n).map(|k| if bits >> (n - 1 - k) & 1 == 0 { "hw" } else { "sw" }).collect::<Vec<_>>().join("_")
        })
        .collect()
}
