//! Round trips: spec -> fmt -> spec keeps the model, and random models print and reparse
//! to themselves.

use proptest::prelude::*;
use sortie::model::{self, Model, Q};
use sortie::pipeline::{check_source_with, load_model};
use sortie::spec::print::print;
use std::path::PathBuf;

/// Parsing and well-formedness only: these tests are about the front half.
static WF: std::sync::LazyLock<sortie::obligations::Options> =
    std::sync::LazyLock::new(sortie::obligations::Options::wellformed_only);

fn all_specs() -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("spec");
    let mut out = Vec::new();
    for dir in ["", "examples", "refuted", "warn"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "mission") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn fmt_keeps_the_model_and_is_idempotent() {
    let specs = all_specs();
    assert!(specs.len() >= 8);
    for p in specs {
        let src = std::fs::read_to_string(&p).unwrap();
        let c = check_source_with(&src, &WF);
        let (m1, _) = c.model.unwrap_or_else(|| panic!("{} does not load", p.display()));
        let once = print(&c.parsed.ast, &src, &c.parsed.comments);
        let c2 = check_source_with(&once, &WF);
        let (m2, _) = c2.model.unwrap_or_else(|| panic!("formatted {} does not load:\n{once}", p.display()));
        assert_eq!(m1, m2, "{}: fmt changed the model", p.display());
        let twice = print(&c2.parsed.ast, &once, &c2.parsed.comments);
        assert_eq!(once, twice, "{}: fmt is not idempotent", p.display());
        assert_eq!(src.matches("//").count(), once.matches("//").count(), "{}: fmt lost a comment", p.display());
    }
}

/// Every shipped spec's model, raised back to a spec and printed, loads as the same model
/// (tolerated rows print as written, derived criteria keep their `from` and no table).
#[test]
fn shipped_models_raise_to_themselves() {
    for p in all_specs() {
        let src = std::fs::read_to_string(&p).unwrap();
        let (m1, _) = load_model(&src).unwrap_or_else(|_| panic!("{} does not load", p.display()));
        let raised = print(&model::raise::raise(&m1), "", &[]);
        let (m2, _) =
            load_model(&raised).unwrap_or_else(|e| panic!("{} raised does not load: {e:?}\n{raised}", p.display()));
        assert_eq!(m1, m2, "{}: raising changed the model", p.display());
    }
}

#[test]
fn shipped_specs_are_in_canonical_form() {
    for p in all_specs() {
        let src = std::fs::read_to_string(&p).unwrap();
        let c = check_source_with(&src, &WF);
        assert_eq!(
            print(&c.parsed.ast, &src, &c.parsed.comments),
            src,
            "{} is not canonical; run `sortie fmt --write`",
            p.display()
        );
    }
}

/// A tiny deterministic generator, so one proptest seed describes one whole model.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        // SplitMix64.
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn chance(&mut self, pct: u64) -> bool {
        self.below(100) < pct
    }
    /// `n` probabilities in hundredths summing to exactly 1.
    fn dist(&mut self, n: usize) -> Vec<Q> {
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

fn q(n: u64) -> Q {
    Q::from_integer(n.into())
}

fn fig(v: Q, assumed: bool) -> model::Figure<Q> {
    model::Figure { value: v, assumed }
}

fn random_model(seed: u64) -> Model {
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
            });
            Task {
                name: format!("task{k}"),
                title: g.chance(50).then(|| format!("task \"{k}\" \\ title")),
                period_ms: g.chance(30).then(|| fig(q(1 + g.below(100)), g.chance(50))),
                sw: Some(Implementation { latency_ms: Some(fig(q(1 + g.below(300)), false)), ..Default::default() }),
                hw,
            }
        })
        .collect();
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
                        camera: g.chance(50).then_some(Camera::Front),
                        pin: g.chance(20).then_some(sortie::model::placement::Site::Sw),
                    })
                    .collect()
            },
            priority: 2 + k as u32,
            emergency: false,
        })
        .collect();
    scenarios.push(Scenario { id: "Su".into(), title: None, runs: vec![], priority: 1, emergency: true });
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
            Var {
                name: format!("v{k}"),
                kind,
                states: (0..n_states).map(|s| format!("s{s}")).collect(),
                reads,
                weight: None,
                utility: vec![],
                above: (kind == VarKind::Sensor && g.chance(50)).then(|| Q::new(g.below(10_000).into(), 100.into())),
                derived: None,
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
        })
        .collect();
    let fallback = g.chance(50).then(|| g.below(n_scenarios as u64) as usize);
    let dbn = Network { vars, cpt, initial, failures, thresholds, fallback };
    Model {
        mission: Mission {
            name: "random".into(),
            slice_ms: q(1 + g.below(2000)),
            horizon: 1 + g.below(50) as u32,
            tolerance: g.chance(30).then(|| Q::new(1.into(), 1_000_000.into())),
            interface_limit: g.chance(30).then_some(1 << 16),
        },
        platform: Platform {
            name: "xc7z020".into(),
            capacity: Resources { lut: 53200, ff: 106400, dsp: 220, bram18: 280 },
            cpu_cores: 2,
            clock_hz: q(100_000_000),
            deadline_ms: q(1000),
        },
        decision_core: Implementation { latency_ms: Some(fig(q(42), false)), ..Default::default() },
        decision_core_source: sortie::model::CoreSource::Spec,
        signals,
        tasks,
        scenarios,
        dbn,
        mcdm: None,
    }
}

/// Rows that cover every configuration: explicit, wildcarded, and a final `otherwise`.
fn random_rows(g: &mut Gen, cards: &[usize], n_states: usize) -> Vec<model::CptRow> {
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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_models_print_and_reparse_to_themselves(seed in any::<u64>()) {
        let m = random_model(seed);
        let text = print(&model::raise::raise(&m), "", &[]);
        let (back, _) = load_model(&text).map_err(|d| TestCaseError::fail(format!("{d:?}\n{text}")))?;
        prop_assert_eq!(back, m, "{}", text);
    }
}
