//! Model -> syntax tree, so a model built in memory can be printed as a spec.
//!
//! Used by `sortie fmt`'s property test and by generators. Numbers print exactly
//! (every model number that came from a decimal literal is a terminating decimal).

use super::num::show;
use super::*;
use crate::spec::Span;
use crate::spec::ast::*;

fn id(name: &str) -> Ident {
    Ident { name: name.to_string(), span: Span::default() }
}

fn text(value: &str) -> Str {
    Str { value: value.to_string(), span: Span::default() }
}

fn num(q: &Q) -> Number {
    Number { text: show(q), span: Span::default() }
}

fn field(key: &str, q: &Q, unit: Option<&str>, assumed: bool) -> Field {
    Field { key: id(key), value: num(q), unit: unit.map(id), assumed, span: Span::default() }
}

fn block(name: Option<&str>, fields: Vec<Field>) -> Block {
    Block { name: name.map(id), fields, region: None, span: Span::default() }
}

fn title(t: &Option<String>) -> Option<Str> {
    t.as_ref().map(|v| Str { value: v.clone(), span: Span::default() })
}

fn count(n: u64) -> Q {
    Q::from_integer(n.into())
}

/// The syntax tree that prints as `model`.
pub fn raise(model: &Model) -> Ast {
    let mut items = Vec::new();
    let m = &model.mission;
    let mut fs =
        vec![field("slice", &m.slice_ms, Some("ms"), false), field("horizon", &count(m.horizon.into()), None, false)];
    if let Some(t) = &m.tolerance {
        fs.push(field("tolerance", t, None, false));
    }
    if let Some(l) = m.interface_limit {
        fs.push(field("interface_limit", &count(l), None, false));
    }
    items.push(Item::Mission(block(Some(&m.name), fs)));
    platform_items(&model.platform, &mut items);
    if model.decision_core != Implementation::default() {
        items.push(Item::DecisionCore(block(None, implementation(&model.decision_core))));
    }
    for s in &model.signals {
        items.push(Item::Signal(crate::spec::ast::Signal {
            name: id(&s.name),
            title: title(&s.title),
            span: Span::default(),
        }));
    }
    // The paper's pair is what a spec without `camera` items means; printing it would
    // change no model.
    if model.cameras != super::Camera::paper_pair(&model.mission.slice_ms) {
        for c in &model.cameras {
            items.push(Item::Camera(crate::spec::ast::Camera {
                name: id(&c.name),
                title: title(&c.title),
                fields: block(None, vec![field("rate", &c.rate_hz, Some("Hz"), false)]),
                span: Span::default(),
            }));
        }
    }
    for t in &model.tasks {
        items.push(Item::Task(crate::spec::ast::Task {
            name: id(&t.name),
            title: title(&t.title),
            kind: t.kind.map(|k| id(k.name())),
            fields: t.period_ms.iter().map(|p| field("period", &p.value, Some("ms"), p.assumed)).collect(),
            sw: t.sw.as_ref().map(|i| block(Some("sw"), implementation(i))),
            hw: t.hw.as_ref().map(|i| Block {
                region: i.region.map(|r| (id("region"), id(&model.platform.regions[r].name))),
                ..block(Some("hw"), implementation(i))
            }),
            span: Span::default(),
        }));
    }
    items.extend(model.scenarios.iter().map(|s| Item::Scenario(scenario(model, s))));
    items.push(Item::Network(network(model, &model.dbn)));
    if let Some(mcdm) = &model.mcdm {
        items.push(Item::Mcdm(network(model, mcdm)));
    }
    if let Some(t) = telemetry(model) {
        items.push(Item::Telemetry(t));
    }
    Ast { items }
}

/// The `telemetry` block: its rules and the measures whose names are not the default.
fn telemetry(model: &Model) -> Option<crate::spec::ast::Telemetry> {
    use super::telemetry::{Condition as C, bit_names};
    let t = &model.telemetry;
    let mut rules: Vec<TelemetryRule> = Vec::new();
    for r in &t.rules {
        let var = &model.dbn.vars[r.var];
        let condition = match &r.condition {
            C::HeartbeatMissing(n) => {
                Condition::HeartbeatMissing { slices: num(&count((*n).into())), span: Span::default() }
            }
            C::Unhealthy(mask) => Condition::Unhealthy {
                message: id("sys_status"),
                bits: bit_names(*mask).into_iter().map(id).collect(),
                span: Span::default(),
            },
            C::Compare { field, above, value } => {
                let name = field.name();
                let (m, f) = name.split_once('.').unwrap_or((&name, ""));
                Condition::Compare {
                    message: id(m),
                    field: id(f),
                    above: *above,
                    value: num(value),
                    span: Span::default(),
                }
            }
        };
        rules.push(TelemetryRule::State {
            var: id(&var.name),
            state: id(&var.states[r.state as usize]),
            condition,
            otherwise: r.explicit_else.then(|| id(&var.states[r.otherwise as usize])),
            span: Span::default(),
        });
    }
    for (task, name) in &t.measures {
        rules.push(TelemetryRule::Measure {
            task: id(&model.tasks[*task].name),
            name: text(name),
            span: Span::default(),
        });
    }
    (!rules.is_empty()).then_some(crate::spec::ast::Telemetry { rules, span: Span::default() })
}

/// The `platform` block and the `region` items.
fn platform_items(p: &Platform, items: &mut Vec<Item>) {
    let c = &p.capacity;
    items.push(Item::Platform(block(
        Some(&p.name),
        vec![
            field("lut", &count(c.lut), None, false),
            field("ff", &count(c.ff), None, false),
            field("dsp", &count(c.dsp), None, false),
            field("bram18", &count(c.bram18), None, false),
            field("cpu_cores", &count(p.cpu_cores.into()), None, false),
            field("clock", &p.clock_hz, Some("Hz"), false),
            field("deadline", &p.deadline_ms, Some("ms"), false),
        ]
        .into_iter()
        .chain(p.config_port_bps.iter().map(|b| field("config_port", b, Some("B/s"), false)))
        .collect(),
    )));
    for r in &p.regions {
        items.push(Item::Region(crate::spec::ast::Region {
            name: id(&r.name),
            title: title(&r.title),
            fields: block(None, fabric_fields(&r.fabric)),
            span: Span::default(),
        }));
    }
}

/// A scenario as the spec writes it: its runs, priority, emergency flag and pins.
fn scenario(model: &Model, s: &super::Scenario) -> crate::spec::ast::Scenario {
    crate::spec::ast::Scenario {
        id: id(&s.id),
        title: title(&s.title),
        runs: s
            .runs
            .iter()
            .map(|r| Run {
                task: id(&model.tasks[r.task].name),
                camera: r.camera.map(|c| id(&model.cameras[c.0].name)),
                span: Span::default(),
            })
            .collect(),
        priority: Some(num(&count(s.priority.into()))),
        emergency: s.emergency.then_some(Span::default()),
        pins: s
            .runs
            .iter()
            .filter_map(|r| {
                let site = r.pin?;
                Some(crate::spec::ast::Pin {
                    task: id(&model.tasks[r.task].name),
                    site: id(site.name()),
                    span: Span::default(),
                })
            })
            .collect(),
        hysteresis: s.hold.margin.as_ref().map(num),
        dwell: s.hold.dwell.map(|d| num(&count(d.into()))),
        command: s.command.map(|c| {
            let spelt = c.spelling();
            let mut words = spelt.split(' ');
            let action = id(words.next().unwrap_or("none"));
            let mode = words.next().map(|m| match m.parse::<u32>() {
                Ok(_) => ModeArg::Number(Number { text: m.to_string(), span: Span::default() }),
                Err(_) => ModeArg::Name(id(m)),
            });
            CommandClause { action, mode, span: Span::default() }
        }),
        span: Span::default(),
    }
}

fn implementation(i: &Implementation) -> Vec<Field> {
    let mut fs = Vec::new();
    if let Some(l) = &i.latency_ms {
        fs.push(field("latency", &l.value, Some("ms"), l.assumed));
    }
    fs.extend(fabric_fields(&i.fabric));
    if let Some(e) = &i.energy_mj {
        fs.push(field("energy", &e.value, Some("mJ"), e.assumed));
    }
    if let Some(b) = &i.bitstream_bytes {
        fs.push(field("bitstream", &b.value, Some("B"), b.assumed));
    }
    if let Some(e) = &i.load_energy_mj {
        fs.push(field("load_energy", &e.value, Some("mJ"), e.assumed));
    }
    fs
}

fn fabric_fields(f: &Resources<Option<Figure<Amount>>>) -> Vec<Field> {
    let mut fs = Vec::new();
    for (key, fig) in [("lut", &f.lut), ("ff", &f.ff), ("dsp", &f.dsp), ("bram18", &f.bram18)] {
        if let Some(fig) = fig {
            fs.push(match &fig.value {
                Amount::Count(q) => field(key, q, None, fig.assumed),
                Amount::Percent(q) => field(key, q, Some("%"), fig.assumed),
            });
        }
    }
    fs
}

fn network(model: &Model, net: &Network) -> NetBlock {
    raise_network(net, &|r| match r {
        Reads::Task(t, cam) => Run {
            task: id(&model.tasks[*t].name),
            camera: cam.map(|c| id(&model.cameras[c.0].name)),
            span: Span::default(),
        },
        Reads::Signal(s) => Run { task: id(&model.signals[*s].name), camera: None, span: Span::default() },
    })
}

/// The block that prints as `net`; `reads` names what a sensor reads (a network file's
/// variables read nothing, so it is never called for them).
pub fn raise_network(net: &Network, reads: &dyn Fn(&Reads) -> Run) -> NetBlock {
    let mut decls = Vec::new();
    for v in &net.vars {
        if v.kind == VarKind::Input {
            decls.push(Decl::Input(id(&v.name), Span::default()));
            continue;
        }
        let reads = v.reads.as_ref().map(reads);
        decls.push(Decl::Var(VarDecl {
            kind: id(v.kind.keyword()),
            name: id(&v.name),
            title: v.meta.title.as_ref().map(|t| Box::new(text(t))),
            states: v.states.iter().map(|s| id(s)).collect(),
            attributes: v
                .meta
                .attributes
                .iter()
                .map(|(s, k, x)| Attribute { state: s.map(|s| id(&v.states[s])), key: id(k), value: text(x) })
                .collect(),
            reads,
            above: v.above.as_ref().map(num),
            weight: v.weight.as_ref().map(num),
            utility: v.states.iter().zip(&v.utility).map(|(s, u)| (id(s), num(u))).collect(),
            from: v.derived.as_ref().map(|d| {
                Box::new(FromClause {
                    figure: id(d.figure.name()),
                    cuts: d.cuts.iter().map(|(k, q)| (id(&v.states[*k]), num(q))).collect(),
                    span: Span::default(),
                })
            }),
            span: Span::default(),
        }));
    }
    // A derived variable's uniform table is lowering's, not the spec's.
    for (k, v) in net.vars.iter().enumerate().filter(|(_, v)| v.derived.is_none()) {
        for (cpt, initial) in [(&net.initial[k], true), (&net.cpt[k], false)] {
            if let Some(c) = cpt {
                decls.push(Decl::Cpt(cpt_decl(net, v, c, initial)));
            }
        }
    }
    for (var, state) in &net.failures {
        let v = &net.vars[*var];
        decls.push(Decl::Failure(FailureDecl {
            var: id(&v.name),
            state: id(&v.states[*state]),
            span: Span::default(),
        }));
    }
    let decision = net.decision();
    let state_name = |s: usize| id(&net.vars[decision.expect("rules imply a decision variable")].states[s]);
    for t in &net.thresholds {
        decls.push(Decl::Threshold(ThresholdDecl {
            state: state_name(t.state),
            at_least: Number { text: show(&t.at_least), span: Span::default() },
            immediate: t.immediate.then(Span::default),
            span: Span::default(),
        }));
    }
    if let Some(s) = net.fallback {
        decls.push(Decl::Fallback(state_name(s), Span::default()));
    }
    if let Some(m) = &net.hold.margin {
        decls.push(Decl::Hysteresis(num(m), Span::default()));
    }
    if let Some(d) = net.hold.dwell {
        decls.push(Decl::Dwell(num(&count(d.into())), Span::default()));
    }
    if let Some(l) = net.switch_limit {
        decls.push(Decl::Switches(num(&count(l.at_most.into())), num(&count(l.window.into())), Span::default()));
    }
    NetBlock { decls, span: Span::default() }
}

fn cpt_decl(net: &Network, child: &Var, c: &Cpt, initial: bool) -> CptDecl {
    let parents = c
        .parents
        .iter()
        .map(|p| ParentRef { name: id(&net.vars[p.var].name), lag: p.lag, span: Span::default() })
        .collect();
    let rows = c
        .rows
        .iter()
        .map(|r| {
            let key = match &r.key {
                RowMatch::Otherwise => RowKey::Otherwise(Span::default()),
                RowMatch::Pattern(p) if p.is_empty() && c.parents.is_empty() => RowKey::Unconditional,
                RowMatch::Pattern(p) => RowKey::Pattern(
                    p.iter()
                        .zip(&c.parents)
                        .map(|(m, par)| match m {
                            None => Pat::Any(Span::default()),
                            Some(s) => Pat::State(id(&net.vars[par.var].states[*s])),
                        })
                        .collect(),
                ),
            };
            // A renormalised row prints as written (its entries times the written sum).
            let written = |p: &Q| r.written_sum.as_ref().map_or_else(|| p.clone(), |w| p * w);
            let entries = child.states.iter().zip(&r.probs).map(|(s, p)| (id(s), num(&written(p)))).collect();
            Row { key, dist: Dist::Named(entries, Span::default()), span: Span::default() }
        })
        .collect();
    CptDecl { initial, child: id(&child.name), parents, rows, span: Span::default() }
}
