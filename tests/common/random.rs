//! Random models for the round-trip tests: one seed describes one whole mission.

use sortie::model::{self, Model, Q};

/// A tiny deterministic generator, so one proptest seed describes one whole model.
pub struct Gen(pub u64);

impl Gen {
    pub fn next(&mut self) -> u64 {
        // SplitMix64.
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    pub fn chance(&mut self, pct: u64) -> bool {
        self.below(100) < pct
    }
    /// `n` probabilities in hundredths summing to exactly 1.
    pub fn dist(&mut self, n: usize) -> Vec<Q> {
        let mut left = 100u64;
        let mut out = Vec::new();
        for k in 0..n {
            let p = if k + 1 == n { left } else { self.below(left + 1) };
            left -= p;
            out.push(Q::new(p.into(), 100.into()));
        }
        out
    }
}

pub fn q(n: u64) -> Q {
    Q::from_integer(n.into())
}

fn fig(v: Q, assumed: bool) -> model::Figure<Q> {
    model::Figure { value: v, assumed }
}

/// Prefixes of the random names: ASCII, CJK, kana, Cyrillic, accented Latin.
const SCRIPTS: [&str; 5] = ["", "変数", "ねこ", "узел", "é"];

pub fn random_model(seed: u64) -> Model {
    use model::*;
    let mut g = Gen(seed);
    let n_tasks = 1 + g.below(3) as usize;
    let tasks: Vec<Task> = (0..n_tasks)
        .map(|k| {
            let hw = g.chance(50).then(|| Implementation {
                latency_ms: Some(fig(q(1 + g.below(100)), g.chance(30))),
                fabric: Resources {
                    lut: Some(Figure { value: Amount::Percent(q(g.below(30))), assumed: false }),
                    ff: Some(Figure { value: Amount::Count(q(g.below(5000))), assumed: true }),
                    dsp: None,
                    bram18: g.chance(50).then(|| Figure {
                        value: Amount::Percent(Q::new((g.below(300)).into(), 10.into())),
                        assumed: false,
                    }),
                },
                energy_mj: g.chance(50).then(|| fig(q(g.below(50)), true)),
                ..Default::default()
            });
            Task {
                name: format!("task{k}"),
                title: g.chance(50).then(|| format!("task \"{k}\" \\ title")),
                // Sensors read task 0, so it has a measure; the others have any kind or none.
                kind: if k == 0 {
                    Some(model::TaskKind::MotionDetection)
                } else {
                    g.chance(70).then(|| model::TaskKind::ALL[g.below(model::TaskKind::ALL.len() as u64) as usize])
                },
                period_ms: g.chance(30).then(|| fig(q(1 + g.below(100)), g.chance(50))),
                sw: Some(Implementation { latency_ms: Some(fig(q(1 + g.below(300)), false)), ..Default::default() }),
                hw,
            }
        })
        .collect();
    // Sometimes a reconfigurable region that some HW tasks load into.
    let regions: Vec<Region> = if g.chance(30) {
        let share = |p: u64| Some(Figure { value: Amount::Percent(q(p)), assumed: false });
        let ff = Some(Figure { value: Amount::Count(q(5000)), assumed: false });
        vec![Region {
            name: "rp0".into(),
            title: None,
            fabric: Resources { lut: share(30), ff, dsp: None, bram18: share(30) },
        }]
    } else {
        Vec::new()
    };
    let mut tasks = tasks;
    for t in tasks.iter_mut().filter_map(|t| t.hw.as_mut()) {
        if !regions.is_empty() && g.chance(60) {
            t.region = Some(0);
            t.bitstream_bytes = Some(fig(q(1000 * (1 + g.below(2000))), g.chance(50)));
            t.load_energy_mj = g.chance(30).then(|| fig(q(g.below(20)), true));
        }
    }
    let config_port_bps = (!regions.is_empty()).then(|| q(1_000_000 * (50 + g.below(400))));
    let n_sc = 1 + g.below(3) as usize;
    let mut scenarios: Vec<Scenario> = (0..n_sc)
        .map(|k| Scenario {
            id: format!("S{k}"),
            title: Some(format!("scenario {k}")),
            runs: {
                let picked: Vec<usize> = (0..n_tasks).filter(|_| g.chance(40)).take(2).collect();
                picked
                    .into_iter()
                    .map(|t| TaskRun {
                        task: t,
                        camera: g.chance(50).then(|| CameraId(g.below(2) as usize)),
                        pin: g.chance(20).then_some(sortie::model::placement::Site::Sw),
                    })
                    .collect()
            },
            priority: 2 + k as u32,
            emergency: false,
            hold: Default::default(),
            command: None,
        })
        .collect();
    scenarios.push(Scenario {
        id: "Su".into(),
        title: None,
        runs: vec![],
        priority: 1,
        emergency: true,
        hold: Default::default(),
        command: None,
    });
    let signals = vec![Signal { name: "hm".into(), title: None }];
    // DBN: hidden/observed variables, then the decision.
    let n_vars = 2 + g.below(4) as usize;
    let mut vars: Vec<Var> = (0..n_vars)
        .map(|k| {
            let kind = [VarKind::Chance, VarKind::Sensor, VarKind::Source][g.below(3) as usize];
            let n_states = 2 + g.below(2) as usize;
            let reads = match kind {
                VarKind::Sensor => Some(Reads::Task(0, None)),
                VarKind::Source if g.chance(50) => Some(Reads::Signal(0)),
                _ => None,
            };
            // Names in several scripts, so every round trip carries them (NFC, as the lexer keeps them).
            let script = SCRIPTS[g.below(SCRIPTS.len() as u64) as usize];
            let state = SCRIPTS[g.below(SCRIPTS.len() as u64) as usize];
            Var {
                name: format!("{script}v{k}"),
                kind,
                states: (0..n_states).map(|s| format!("{state}s{s}")).collect(),
                reads,
                weight: None,
                utility: vec![],
                above: (kind == VarKind::Sensor && g.chance(50)).then(|| Q::new(g.below(10_000).into(), 100.into())),
                derived: None,
                meta: Default::default(),
            }
        })
        .collect();
    vars.push(Var {
        name: "scenario".into(),
        kind: VarKind::Decision,
        states: scenarios.iter().map(|s| s.id.clone()).collect(),
        reads: None,
        weight: None,
        utility: vec![],
        above: None,
        derived: None,
        meta: Default::default(),
    });
    let n = vars.len();
    let mut cpt = Vec::new();
    let mut initial = Vec::new();
    for k in 0..n {
        let mut parents: Vec<Parent> =
            (0..k).filter(|_| g.chance(30)).take(2).map(|p| Parent { var: p, lag: 0 }).collect();
        let temporal = g.chance(40);
        if temporal {
            parents.push(Parent { var: k, lag: 1 });
        }
        let cards: Vec<usize> = parents.iter().map(|p| vars[p.var].states.len()).collect();
        let rows = random_rows(&mut g, &cards, vars[k].states.len());
        initial.push(temporal.then(|| Cpt {
            parents: vec![],
            rows: vec![CptRow {
                key: RowMatch::Pattern(vec![]),
                probs: g.dist(vars[k].states.len()),
                written_sum: None,
            }],
        }));
        cpt.push(Some(Cpt { parents, rows }));
    }
    let failures = (0..n).filter(|&v| vars[v].kind.is_observable()).take(1).map(|v| (v, 0)).collect();
    let n_scenarios = vars[n - 1].states.len();
    let thresholds = (0..g.below(3))
        .map(|_| Threshold {
            state: g.below(n_scenarios as u64) as usize,
            at_least: Q::new(g.below(101).into(), 100.into()),
            immediate: false,
        })
        .collect();
    let fallback = g.chance(50).then(|| g.below(n_scenarios as u64) as usize);
    let mut dbn = Network { vars, cpt, initial, failures, thresholds, fallback, ..Default::default() };
    let slice = 1 + g.below(2000);
    // Two cameras either way, so a run's `CameraId(0 | 1)` names one.
    let cameras = if g.chance(30) {
        ["ir", "side"]
            .into_iter()
            .map(|name| Camera {
                name: name.into(),
                title: Some(format!("{name} camera")),
                rate_hz: q(1000),
                frames_per_slice: slice as u32,
            })
            .collect()
    } else {
        Camera::paper_pair(&q(slice))
    };
    let horizon = 1 + g.below(50) as u32;
    // Hysteresis, dwell and immediate rules, drawn last so that the rest of a seed's model
    // is what it was before they existed.
    random_holds(&mut g, &mut dbn, &mut scenarios);
    let telemetry = random_onboard(&mut g, &dbn, &tasks, &mut scenarios);
    Model {
        mission: Mission {
            name: "random".into(),
            slice_ms: q(slice),
            horizon,
            tolerance: g.chance(30).then(|| Q::new(1.into(), 1_000_000.into())),
            interface_limit: g.chance(30).then_some(1 << 16),
        },
        platform: Platform {
            name: "xc7z020".into(),
            capacity: Resources { lut: 53200, ff: 106400, dsp: 220, bram18: 280 },
            cpu_cores: 2,
            clock_hz: q(100_000_000),
            deadline_ms: q(1000),
            config_port_bps,
            regions,
        },
        decision_core: Implementation { latency_ms: Some(fig(q(42), false)), ..Default::default() },
        decision_core_source: sortie::model::CoreSource::Spec,
        signals,
        cameras,
        tasks,
        scenarios,
        dbn,
        mcdm: None,
        telemetry,
    }
}

/// Telemetry rules on the observed variables that no frames give, `measure` names for some
/// tasks of one's own and commands on some scenarios, drawn after everything else.
fn random_onboard(
    g: &mut Gen,
    dbn: &model::Network,
    tasks: &[model::Task],
    scenarios: &mut [model::Scenario],
) -> sortie::model::telemetry::Telemetry {
    use sortie::model::telemetry::{Command, Condition, FIELDS, Rule, SENSOR_BITS, Telemetry};
    let mut t = Telemetry::default();
    for (v, x) in dbn.vars.iter().enumerate() {
        let framed = matches!(x.reads, Some(model::Reads::Task(k, _)) if tasks[k].kind.is_some());
        if !matches!(x.kind, model::VarKind::Sensor | model::VarKind::Source) || framed || !g.chance(40) {
            continue;
        }
        let condition = match g.below(3) {
            0 => Condition::HeartbeatMissing(1 + g.below(10) as u32),
            1 => Condition::Unhealthy(
                (0..2).map(|_| SENSOR_BITS[g.below(SENSOR_BITS.len() as u64) as usize].1).fold(0, |a, b| a | b),
            ),
            _ => Condition::Compare {
                field: FIELDS[g.below(FIELDS.len() as u64) as usize].0,
                above: g.chance(50),
                value: Q::new(g.below(2000).into(), 10.into()),
            },
        };
        let n = x.states.len() as u64;
        let state = g.below(n) as u16;
        let explicit_else = n > 2 || g.chance(50);
        let otherwise = if n == 2 { 1 - state } else { ((state as u64 + 1 + g.below(n - 1)) % n) as u16 };
        t.rules.push(Rule { var: v, state, otherwise, explicit_else, condition });
    }
    for (k, task) in tasks.iter().enumerate() {
        if task.kind.is_none() && g.chance(30) {
            t.measures.push((k, format!("m{k}")));
        }
    }
    let commands = [
        Command::Land,
        Command::ReturnToLaunch,
        Command::Loiter,
        Command::Hold,
        Command::Mode(4),
        Command::Mode(99),
        Command::Nothing,
    ];
    for sc in scenarios.iter_mut() {
        if g.chance(30) {
            sc.command = Some(commands[g.below(commands.len() as u64) as usize]);
        }
    }
    t
}

/// Hysteresis and dwell for the network and some scenarios (never the emergency one), and
/// `immediate` on some threshold rules.
fn random_holds(g: &mut Gen, dbn: &mut model::Network, scenarios: &mut [model::Scenario]) {
    let hold = |g: &mut Gen| sortie::model::Hold {
        margin: g.chance(50).then(|| Q::new(g.below(51).into(), 100.into())),
        dwell: g.chance(50).then(|| 1 + g.below(4) as u32),
    };
    if g.chance(30) {
        dbn.hold = hold(g);
    }
    for sc in scenarios.iter_mut().filter(|s| !s.emergency) {
        if g.chance(20) {
            sc.hold = hold(g);
        }
    }
    for t in &mut dbn.thresholds {
        t.immediate = g.chance(50);
    }
    if g.chance(20) {
        let window = 2 + g.below(10) as u32;
        dbn.switch_limit = Some(sortie::model::SwitchLimit { at_most: g.below(window.into()) as u32, window });
    }
}

/// Rows that cover every configuration: explicit, wildcarded, and a final `otherwise`.
pub fn random_rows(g: &mut Gen, cards: &[usize], n_states: usize) -> Vec<model::CptRow> {
    use model::{CptRow, RowMatch};
    if cards.is_empty() {
        return vec![CptRow { key: RowMatch::Pattern(vec![]), probs: g.dist(n_states), written_sum: None }];
    }
    let mut rows = Vec::new();
    for _ in 0..1 + g.below(3) {
        let pat = cards.iter().map(|&c| (!g.chance(30)).then(|| g.below(c as u64) as usize)).collect();
        rows.push(CptRow { key: RowMatch::Pattern(pat), probs: g.dist(n_states), written_sum: None });
    }
    rows.push(CptRow { key: RowMatch::Otherwise, probs: g.dist(n_states), written_sum: None });
    rows
}
