//! Interop: BIF and GeNIe XDSL in and out. Round trips are judged by meaning, not by
//! text: an imported network answers every reference query as the original does, and an
//! exported-then-imported network has the same variables and the same table entry for
//! every parent configuration. The hand-written XDSL fixtures under `tests/interop/` are
//! checked against hand-computed answers; the unsupported constructs under
//! `tests/interop/err/` against golden diagnostics (`UPDATE_EXPECT=1 cargo test --test
//! interop` rewrites them).

mod common;

use approx::assert_abs_diff_eq;
use common::random::random_model;
use common::{scratch, scratch_dir, sortie};
use proptest::prelude::*;
use serde_json::Value;
use sortie::infer::{PlanForm, StaticEngine};
use sortie::interop::{self, export, xdsl};
use sortie::model::{Cpt, Model, Network, Networks, Q, RowMatch, VarKind};
use sortie::spec::ast::Item;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn reference_dir() -> PathBuf {
    root().join("tests/reference/bnlearn")
}

fn reference_networks() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(reference_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bif"))
        .collect();
    v.sort();
    v
}

/// A network file's text lowered, or the diagnostics.
fn lower(text: &str) -> Networks {
    let parsed = sortie::spec::parse(text);
    assert!(parsed.diagnostics.is_empty(), "{:?}\n{text}", parsed.diagnostics);
    let checked = sortie::pipeline::check_networks(&parsed);
    let (n, _) = checked.networks.unwrap_or_else(|| panic!("{:?}\n{text}", checked.diagnostics));
    n
}

/// The text is what `sortie fmt` prints for it.
fn assert_fmt_clean(text: &str) {
    let parsed = sortie::spec::parse(text);
    let again = sortie::spec::print::print(&parsed.ast, text, &parsed.comments);
    assert_eq!(again, text, "not in canonical form");
}

fn engine(net: &Network) -> StaticEngine {
    StaticEngine::with_form(net, PlanForm::Auto, sortie::infer::DEFAULT_MAX_ENTRIES).unwrap()
}

#[test]
fn every_reference_bif_imports_to_a_spec_with_the_same_posteriors() {
    for path in reference_networks() {
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        let src = std::fs::read_to_string(&path).unwrap();
        let bif = sortie::bif::parse_bif(&src).unwrap();
        let imported = interop::from_bif(&bif);
        let text = interop::spec_text(&imported, &path.display().to_string(), false);
        assert_fmt_clean(&text);
        let spec = lower(&text).dbn;
        // Variables keep their order; names are identifiers (renames are comments).
        assert_eq!(spec.vars.len(), bif.network.vars.len(), "{name}");
        for r in &imported.renames {
            assert!(
                text.contains(&format!("renamed from `{}`", r.from)),
                "{name}: rename of `{}` not in the spec",
                r.from
            );
        }
        let reference: Value =
            serde_json::from_str(&std::fs::read_to_string(path.with_extension("json")).unwrap()).unwrap();
        let (mut from_bif, mut from_spec) = (engine(&bif.network), engine(&spec));
        for (k, case) in reference["cases"].as_array().unwrap().iter().enumerate() {
            let mut ev = vec![None; spec.vars.len()];
            for (var, state) in case["evidence"].as_object().unwrap() {
                let v = bif.network.var_index(var).unwrap();
                ev[v] = Some(bif.network.vars[v].states.iter().position(|s| s == state.as_str().unwrap()).unwrap());
            }
            let (a, b) = (from_bif.query(&ev).unwrap(), from_spec.query(&ev).unwrap());
            assert!((a.p_evidence - b.p_evidence).abs() <= 1e-12 * a.p_evidence.max(1e-300), "{name} case {k}");
            for (v, var) in bif.network.vars.iter().enumerate() {
                for (s, state) in var.states.iter().enumerate() {
                    let (pa, pb) = (a.marginals[v][s], b.marginals[v][s]);
                    assert!((pa - pb).abs() <= 1e-12, "{name} case {k}: P({}={state}) {pa} vs {pb}", var.name);
                    let expected = case["marginals"][&var.name][state].as_f64().unwrap();
                    assert!(
                        (pb - expected).abs() <= 1e-9,
                        "{name} case {k}: P({}={state}) {pb} vs reference {expected}",
                        var.name
                    );
                }
            }
        }
    }
}

#[test]
fn import_then_infer_through_the_cli_equals_infer_on_the_bif() {
    let bif = reference_dir().join("asia.bif");
    let dir = scratch_dir("import-asia");
    let spec = dir.join("asia.mission");
    let out = sortie(&["import", bif.to_str().unwrap(), "-o", spec.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let fmt = sortie(&["fmt", "--check", spec.to_str().unwrap()]);
    assert!(fmt.status.success(), "{}", String::from_utf8_lossy(&fmt.stderr));
    for ev in ["", "smoke=yes", "xray=yes,dysp=no", "either=yes,asia=yes"] {
        let a = sortie(&["infer", bif.to_str().unwrap(), "--format", "json", "--evidence", ev]);
        let b = sortie(&["infer", spec.to_str().unwrap(), "--format", "json", "--evidence", ev]);
        assert!(a.status.success() && b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
        assert_eq!(String::from_utf8_lossy(&a.stdout), String::from_utf8_lossy(&b.stdout), "evidence `{ev}`");
    }
}

/// The first row of `cpt` that covers the assignment `at` (by parent name and lag), as
/// written.
fn entries(net: &Network, cpt: &Cpt, at: &dyn Fn(&str, u32) -> usize) -> Vec<Q> {
    let row = cpt
        .rows
        .iter()
        .find(|r| match &r.key {
            RowMatch::Otherwise => true,
            RowMatch::Pattern(p) => {
                p.iter().zip(&cpt.parents).all(|(m, par)| m.is_none_or(|m| m == at(&net.vars[par.var].name, par.lag)))
            }
        })
        .expect("covered");
    row.probs.iter().map(|p| row.written_sum.as_ref().map_or_else(|| p.clone(), |w| p * w)).collect()
}

/// Two tables give the same entries for every configuration of both tables' parents.
fn same_table(an: &Network, a: &Cpt, bn: &Network, b: &Cpt) -> Result<(), String> {
    let mut over: Vec<(String, u32, usize)> = Vec::new();
    for (net, cpt) in [(an, a), (bn, b)] {
        for p in &cpt.parents {
            let v = &net.vars[p.var];
            if !over.iter().any(|(n, l, _)| *n == v.name && *l == p.lag) {
                over.push((v.name.clone(), p.lag, v.states.len()));
            }
        }
    }
    let cards: Vec<usize> = over.iter().map(|o| o.2).collect();
    for cfg in 0..cards.iter().product::<usize>() {
        let states = sortie::model::expand::decode(cfg, &cards);
        let at = |name: &str, lag: u32| states[over.iter().position(|(n, l, _)| n == name && *l == lag).unwrap()];
        let (x, y) = (entries(an, a, &at), entries(bn, b, &at));
        if x != y {
            return Err(format!("configuration {cfg} of {over:?}: {x:?} vs {y:?}"));
        }
    }
    Ok(())
}

/// Same variables (by name: kind, states, what they read, criteria, derivations), the
/// same slice-0 and transition tables by meaning, the same failures and rules.
fn same_networks(a: &Network, b: &Network) -> Result<(), String> {
    let mut an: Vec<&str> = a.vars.iter().map(|v| v.name.as_str()).collect();
    let mut bn: Vec<&str> = b.vars.iter().map(|v| v.name.as_str()).collect();
    an.sort_unstable();
    bn.sort_unstable();
    if an != bn {
        return Err(format!("variables {an:?} vs {bn:?}"));
    }
    for (i, va) in a.vars.iter().enumerate() {
        let j = b.var_index(&va.name).unwrap();
        let vb = &b.vars[j];
        if (va.kind, &va.states, &va.reads, &va.above, &va.weight, &va.utility, &va.derived)
            != (vb.kind, &vb.states, &vb.reads, &vb.above, &vb.weight, &vb.utility, &vb.derived)
        {
            return Err(format!("`{}`: {va:?} vs {vb:?}", va.name));
        }
        for (x, y, what) in
            [(a.cpt_at_start(i), b.cpt_at_start(j), "slice 0"), (a.cpt[i].as_ref(), b.cpt[j].as_ref(), "t >= 1")]
        {
            match (x, y) {
                (Some(x), Some(y)) => same_table(a, x, b, y).map_err(|e| format!("`{}` {what}: {e}", va.name))?,
                (None, None) => {}
                _ => return Err(format!("`{}` {what}: a table on one side only", va.name)),
            }
        }
    }
    let named = |n: &Network, (v, s): (usize, usize)| (n.vars[v].name.clone(), n.vars[v].states[s].clone());
    let mut fa: Vec<_> = a.failures.iter().map(|&f| named(a, f)).collect();
    let mut fb: Vec<_> = b.failures.iter().map(|&f| named(b, f)).collect();
    fa.sort();
    fb.sort();
    if fa != fb {
        return Err(format!("failures {fa:?} vs {fb:?}"));
    }
    if a.thresholds != b.thresholds || a.fallback != b.fallback || a.hold != b.hold {
        return Err(format!(
            "rules {:?} {:?} {:?} vs {:?} {:?} {:?}",
            a.thresholds, a.fallback, a.hold, b.thresholds, b.fallback, b.hold
        ));
    }
    Ok(())
}

/// The model's networks through XDSL and back, spliced into the rest of its spec.
fn through_xdsl(m: &Model) -> Result<Model, String> {
    let xml = export::to_xdsl(&m.mission.name, &m.dbn, m.mcdm.as_ref(), m.mission.horizon.into(), &|r| m.reads_name(r))
        .map_err(|e| e.to_string())?;
    roxmltree::Document::parse(&xml).map_err(|e| format!("not well-formed: {e}"))?;
    let imported = xdsl::read(&xml).map_err(|d| format!("{d:?}\n{xml}"))?;
    let mut ast = sortie::model::raise::raise(m);
    ast.items.retain(|i| !matches!(i, Item::Network(_) | Item::Mcdm(_)));
    ast.items.extend(interop::blocks(&imported));
    let text = sortie::spec::print::print(&ast, "", &[]);
    sortie::pipeline::load_model(&text).map(|(m, _)| m).map_err(|d| format!("{d:?}\n{text}"))
}

#[test]
fn the_case_study_through_xdsl_is_the_same_model() {
    let m = common::case_study();
    let back = through_xdsl(&m).unwrap();
    same_networks(&m.dbn, &back.dbn).unwrap();
    same_networks(m.mcdm.as_ref().unwrap(), back.mcdm.as_ref().unwrap()).unwrap();
    assert_eq!(
        (&back.mission, &back.platform, &back.tasks, &back.scenarios),
        (&m.mission, &m.platform, &m.tasks, &m.scenarios)
    );
}

/// End to end through the binary: export, import the blocks, paste them in place of the
/// spec's own, and the mission checks clean and flies every trace exactly as before.
#[test]
fn the_case_study_exported_and_imported_flies_the_same() {
    let dir = scratch_dir("xdsl-case-study");
    let spec = root().join("spec/uav_case_study.mission");
    let xml = dir.join("case_study.xdsl");
    let out = sortie(&["export", spec.to_str().unwrap(), "--to", "xdsl", "-o", xml.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let blocks = sortie(&["import", xml.to_str().unwrap(), "--as-network"]);
    assert!(blocks.status.success(), "{}", String::from_utf8_lossy(&blocks.stderr));
    let text = std::fs::read_to_string(&spec).unwrap();
    let cut = text.find("\nnetwork {").expect("the case study ends with its networks");
    let spliced = format!("{}\n{}", &text[..cut + 1], String::from_utf8(blocks.stdout).unwrap());
    let copy = dir.join("spliced.mission");
    std::fs::write(&copy, &spliced).unwrap();
    let check = sortie(&["check", copy.to_str().unwrap(), "--quiet", "--no-robustness"]);
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    for trace in ["case_study.csv", "nominal.csv", "sampled_200.csv"] {
        let trace = root().join("spec/traces").join(trace);
        let run = |s: &Path| {
            sortie(&["run", s.to_str().unwrap(), "--trace", trace.to_str().unwrap(), "--format", "json", "--marginals"])
        };
        let (a, b) = (run(&spec), run(&copy));
        assert!(a.status.success() && b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
        let (a, b): (Value, Value) =
            (serde_json::from_slice(&a.stdout).unwrap(), serde_json::from_slice(&b.stdout).unwrap());
        // XDSL lists parents first, so the variables come back in another order and the
        // elimination sums in another order: numbers agree to rounding, the rest exactly.
        assert_close(&a, &b, "").unwrap_or_else(|e| panic!("{}: {e}", trace.display()));
    }
}

fn assert_close(a: &Value, b: &Value, at: &str) -> Result<(), String> {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if (x - y).abs() > 1e-12 * x.abs().max(1.0) {
                return Err(format!("{at}: {x} vs {y}"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            if x.len() != y.len() {
                return Err(format!(
                    "{at}: keys {:?} vs {:?}",
                    x.keys().collect::<Vec<_>>(),
                    y.keys().collect::<Vec<_>>()
                ));
            }
            for (k, v) in x {
                let w = y.get(k).ok_or_else(|| format!("{at}: no `{k}`"))?;
                assert_close(v, w, &format!("{at}.{k}"))?;
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (k, (v, w)) in x.iter().zip(y).enumerate() {
                assert_close(v, w, &format!("{at}[{k}]"))?;
            }
        }
        _ if a == b => {}
        _ => return Err(format!("{at}: {a} vs {b}")),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_specs_through_xdsl_are_the_same_model(seed in any::<u64>(), mcdm in any::<bool>()) {
        let mut m = random_model(seed);
        if mcdm {
            // As lowering reads it back (the derived level's table is lowering's own).
            m.mcdm = Some(random_mcdm(&m, seed));
            let text = sortie::spec::print::print(&sortie::model::raise::raise(&m), "", &[]);
            m = sortie::pipeline::load_model(&text).map_err(|d| TestCaseError::fail(format!("{d:?}\n{text}")))?.0;
        }
        let back = through_xdsl(&m).map_err(TestCaseError::fail)?;
        same_networks(&m.dbn, &back.dbn).map_err(TestCaseError::fail)?;
        match (&m.mcdm, &back.mcdm) {
            (Some(a), Some(b)) => same_networks(a, b).map_err(TestCaseError::fail)?,
            (None, None) => {}
            _ => prop_assert!(false, "an mcdm on one side only"),
        }
    }

    /// The slice-0 network through BIF, and through BIF into a spec, answers as the
    /// spec's own slice 0 for every single-variable evidence.
    #[test]
    fn random_specs_through_bif_answer_the_same(seed in any::<u64>()) {
        let m = random_model(seed);
        let text = export::to_bif("random", &m.dbn).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let bif = sortie::bif::parse_bif(&text).map_err(|d| TestCaseError::fail(format!("{d:?}\n{text}")))?;
        let spec = lower(&interop::spec_text(&interop::from_bif(&bif), "random.bif", false)).dbn;
        let (mut e0, mut e1, mut e2) = (engine(&m.dbn), engine(&bif.network), engine(&spec));
        let n = m.dbn.vars.len();
        let mut cases = vec![vec![None; n]];
        for v in 0..n {
            for s in 0..m.dbn.vars[v].states.len() {
                let mut ev = vec![None; n];
                ev[v] = Some(s);
                cases.push(ev);
            }
        }
        for ev in cases {
            let (a, b, c) = (e0.query(&ev), e1.query(&ev), e2.query(&ev));
            match (a, b, c) {
                (Ok(a), Ok(b), Ok(c)) => {
                    prop_assert!((a.p_evidence - b.p_evidence).abs() <= 1e-12 && (a.p_evidence - c.p_evidence).abs() <= 1e-12);
                    for v in 0..n {
                        for s in 0..a.marginals[v].len() {
                            prop_assert!((a.marginals[v][s] - b.marginals[v][s]).abs() <= 1e-12);
                            prop_assert!((a.marginals[v][s] - c.marginals[v][s]).abs() <= 1e-12);
                        }
                    }
                }
                (Err(_), Err(_), Err(_)) => {}
                other => prop_assert!(false, "one side failed: {other:?}"),
            }
        }
    }
}

/// An MCDM on generated placements: the scenario input, an external factor with a prior,
/// a level derived from the speed-up, and a weighted criterion over both.
fn random_mcdm(m: &Model, seed: u64) -> Network {
    use sortie::model::{Cpt, CptRow, Derived, FigureKind, Parent};
    let mut g = common::random::Gen(seed ^ 0x5eed);
    let scenario = m.dbn.vars.iter().find(|v| v.kind == VarKind::Decision).unwrap();
    let var = common::plain_var;
    let mut input = scenario.clone();
    input.kind = VarKind::Input;
    let load = var("load", VarKind::External, &["low", "high"]);
    let mut gain = var("gain", VarKind::Subcriterion, &["high", "low"]);
    gain.derived = Some(Derived {
        figure: FigureKind::Speedup,
        cuts: vec![(0, Q::new((100 + g.below(100)).into(), 100.into()))],
        otherwise: 1,
    });
    let mut speed = var("speed", VarKind::Criterion, &["fast", "slow"]);
    speed.weight = Some(Q::new((1 + g.below(99)).into(), 100.into()));
    speed.utility = vec![Q::from_integer(1.into()), Q::from_integer(0.into())];
    let rows = common::random::random_rows(&mut g, &[2, 2], 2);
    let prior = CptRow { key: RowMatch::Pattern(vec![]), probs: g.dist(2), written_sum: None };
    Network {
        vars: vec![input, load, gain, speed],
        cpt: vec![
            None,
            Some(Cpt { parents: vec![], rows: vec![prior] }),
            None,
            Some(Cpt { parents: vec![Parent { var: 2, lag: 0 }, Parent { var: 1, lag: 0 }], rows }),
        ],
        initial: vec![None; 4],
        ..Network::default()
    }
}

fn fixture(name: &str) -> PathBuf {
    root().join("tests/interop").join(name)
}

fn import_fixture(name: &str) -> (String, Networks) {
    let src = std::fs::read_to_string(fixture(name)).unwrap();
    let imported = xdsl::read(&src).unwrap();
    let text = interop::spec_text(&imported, name, false);
    assert_fmt_clean(&text);
    let nets = lower(&text);
    (text, nets)
}

/// The umbrella world (AIMA 15.2.1) from a hand-written GeNIe dynamic network: filtered
/// through the temporal arc, the textbook's 0.818 and 0.883 after two umbrella days.
#[test]
fn a_genie_dynamic_network_filters_like_the_textbook() {
    let (text, mut nets) = import_fixture("umbrella_dbn.xdsl");
    assert!(text.contains("Rain | Rain[t-1]") && text.contains("initial Rain"), "{text}");
    assert!(
        text.contains("chance Rain \"Rain today\" {yes, no}") && text.contains("// Does it rain at the secret"),
        "{text}"
    );
    let rain = nets.dbn.var_index("Rain").unwrap();
    assert_eq!(nets.dbn.vars[rain].meta.title.as_deref(), Some("Rain today"), "GeNIe's display name is the title");
    let umbrella = nets.dbn.var_index("Umbrella").unwrap();
    // Filter on rain: make it the network's decision variable.
    nets.dbn.vars[rain].kind = VarKind::Decision;
    let mut engine = sortie::engine::Engine::for_network(&nets.dbn, 16).unwrap();
    let mut seen = vec![None; 2];
    seen[umbrella] = Some(0);
    let p1 = engine.step(&seen).unwrap().posterior[0];
    let p2 = engine.step(&seen).unwrap().posterior[0];
    assert!((p1 - 0.818).abs() < 5e-4, "day 1: {p1}");
    assert!((p2 - 0.883).abs() < 5e-4, "day 2: {p2}");
    // And through the CLI: slice 0 of the XDSL itself.
    let out = sortie(&[
        "infer",
        fixture("umbrella_dbn.xdsl").to_str().unwrap(),
        "--format",
        "json",
        "--evidence",
        "Umbrella=yes",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = v["marginals"]["Rain"]["yes"].as_f64().unwrap();
    assert_abs_diff_eq!(p, 0.45 / 0.55, epsilon = 1e-12);
}

/// A hand-written influence diagram: the decision, the utility nodes and the MAU become
/// the MCDM's decision and weighted criteria; EU by hand: hw 5.04, sw 1.4.
#[test]
fn a_genie_influence_diagram_imports_to_weighted_criteria() {
    let (text, nets) = import_fixture("placement_id.xdsl");
    let m = nets.mcdm.expect("an mcdm block");
    assert!(text.contains("criterion Speed {fast, slow} weight 0.7 utility {fast 10 slow 0}"), "{text}");
    assert!(text.contains("criterion Area {small, large} weight 0.3 utility {small 0 large -4}"), "{text}");
    assert_eq!(m.vars[m.var_index("Load").unwrap()].kind, VarKind::External);
    assert_eq!(m.vars[m.var_index("Placement").unwrap()].kind, VarKind::Decision);
    let out = sortie(&["infer", fixture("placement_id.xdsl").to_str().unwrap(), "--format", "json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let eu = &v["expected_utility"]["by_state"];
    assert!((eu["hw"].as_f64().unwrap() - 5.04).abs() < 1e-12, "{v}");
    assert!((eu["sw"].as_f64().unwrap() - 1.4).abs() < 1e-12, "{v}");
    // Seen the FPGA loaded, the fabric is slower: 0.7 * 10 * 0.6 - 0.3 * 4 * 0.7 = 3.36.
    let out = sortie(&[
        "infer",
        fixture("placement_id.xdsl").to_str().unwrap(),
        "--format",
        "json",
        "--evidence",
        "Load=high",
    ]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_abs_diff_eq!(v["expected_utility"]["by_state"]["hw"].as_f64().unwrap(), 3.36, epsilon = 1e-12);
}

/// Deterministic nodes become 0/1 rows; ids that are no identifiers are renamed, each
/// rename a comment; the posteriors by hand.
#[test]
fn deterministic_nodes_and_foreign_names_import() {
    let (text, nets) = import_fixture("sensors_static.xdsl");
    assert!(
        text.contains("// renamed from `otherwise`") && text.contains("chance otherwise_ {all_ok, degraded}"),
        "{text}"
    );
    assert!(
        text.contains("// renamed from `2nd_opinion`") && text.contains("// state `all_ok` renamed from `all-ok`"),
        "{text}"
    );
    assert!(text.contains("ok, drift: {degraded 1}"), "{text}");
    let mut e = engine(&nets.dbn);
    let post = e.query(&vec![None; nets.dbn.vars.len()]).unwrap();
    let degraded = post.marginals[nets.dbn.var_index("otherwise_").unwrap()][1];
    let agree = post.marginals[nets.dbn.var_index("_2nd_opinion").unwrap()][0];
    assert_abs_diff_eq!(degraded, 1.0 - 0.95 * 0.9, epsilon = 1e-12);
    assert_abs_diff_eq!(agree, 0.855 * 0.99 + 0.145 * 0.4, epsilon = 1e-12);
}

#[test]
fn unsupported_xdsl_constructs_and_malformed_bif_give_located_errors() {
    let dir = root().join("tests/interop/err");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "xdsl" || x == "bif"))
        .collect();
    files.sort();
    assert!(files.len() >= 26);
    for f in files {
        let rel = f.strip_prefix(root()).unwrap().to_str().unwrap().to_string();
        let out = sortie(&["import", &rel]);
        assert_eq!(out.status.code(), Some(2), "{rel}");
        let got = String::from_utf8(out.stderr).unwrap();
        let expect = f.with_extension("expect");
        if std::env::var_os("UPDATE_EXPECT").is_some() {
            std::fs::write(&expect, &got).unwrap();
            continue;
        }
        let want = std::fs::read_to_string(&expect).unwrap_or_else(|_| {
            panic!("{} is missing; run `UPDATE_EXPECT=1 cargo test --test interop`", expect.display())
        });
        assert_eq!(got, want, "{rel} (`UPDATE_EXPECT=1 cargo test --test interop` rewrites it)");
    }
}

/// Files are told apart by content: each command says what it got.
#[test]
fn the_file_type_comes_from_the_content() {
    let bif_text = std::fs::read_to_string(reference_dir().join("asia.bif")).unwrap();
    let disguised = scratch("asia_disguised.mission", &bif_text);
    let out = sortie(&["infer", disguised.to_str().unwrap(), "--evidence", "smoke=yes"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the content is a BIF network, not a `.mission` spec; read as a BIF network"), "{err}");
    let xml = std::fs::read_to_string(fixture("umbrella_dbn.xdsl")).unwrap();
    let no_ext = scratch("umbrella_network", &xml);
    let out = sortie(&["check", no_ext.to_str().unwrap(), "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("read as a GeNIe XDSL network (by its content)"));
    let out = sortie(&["run", fixture("umbrella_dbn.xdsl").to_str().unwrap(), "--trace", "x.csv"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a GeNIe XDSL network, not a mission spec"));
    let out = sortie(&["import", root().join("spec/uav_case_study.mission").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already a `.mission` spec"));
    for (text, kind) in [
        ("network unknown {\n}\nvariable a {\n", interop::FileKind::Bif),
        ("// c\nnetwork {\n  chance a {x, y}\n", interop::FileKind::Mission),
        ("<?xml version=\"1.0\"?>\n<smile>", interop::FileKind::Xdsl),
        ("mission m {\n", interop::FileKind::Mission),
    ] {
        assert_eq!(interop::FileKind::sniff(text), kind, "{text}");
    }
}

/// A network file (only `network`/`mcdm` blocks) is checked, but flying it needs a mission.
#[test]
fn a_network_file_checks_but_does_not_fly() {
    let text = "network {\n  chance a {x, y}\n  a { x 0.5 y 0.6 }\n}\n";
    let f = scratch("refuted_network.mission", text);
    let out = sortie(&["check", f.to_str().unwrap(), "--quiet"]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(String::from_utf8_lossy(&out.stdout).contains("normalized"));
    let ok = scratch("network.mission", "network {\n  chance a {x, y}\n  a { x 0.5 y 0.5 }\n}\n");
    let nf = ok.to_str().unwrap();
    let dir = scratch_dir("nf");
    let (bin, out_dir) = (dir.join("x.bin"), dir.join("out"));
    let (bin, out_dir) = (bin.to_str().unwrap(), out_dir.to_str().unwrap());
    for args in [
        vec!["build", nf, "-o", bin],
        vec!["run", nf, "--trace", "x.csv"],
        vec!["trace", nf, "--slices", "3"],
        vec!["vectors", nf, "--out", out_dir],
        vec!["fpga", nf, "--out", out_dir],
        vec!["simulate", nf, "--missions", "2", "--slices", "2"],
    ] {
        let out = sortie(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("E0171"),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = sortie(&["infer", nf]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("a "), "infer reads it");
    let reads = scratch("reads.mission", "network {\n  sensor a {x, y} reads hm\n  a { x 0.5 y 0.5 }\n}\n");
    let out = sortie(&["check", reads.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("E0170"));
}

/// XDSL written by pgmpy's XDSLWriter (from the reference BIFs: `tests/interop/*_pgmpy.xdsl`,
/// listed in an order GeNIe would not write, numbers to 16 places) imports with the
/// reference posteriors. `tests/reference/pgmpy_xdsl.py` does this for every network.
#[test]
fn xdsl_written_by_pgmpy_imports_with_the_reference_posteriors() {
    for name in ["asia", "child"] {
        let src = std::fs::read_to_string(fixture(&format!("{name}_pgmpy.xdsl"))).unwrap();
        let imported = xdsl::read(&src).unwrap();
        let text = interop::spec_text(&imported, name, false);
        let net = lower(&text).dbn;
        let var = |n: &str| {
            imported
                .renames
                .iter()
                .find(|r| r.what == "variable" && r.from == n)
                .map_or(n.to_string(), |r| r.to.clone())
        };
        let state = |v: &str, s: &str| {
            let what = format!("state of `{}`", var(v));
            imported.renames.iter().find(|r| r.what == what && r.from == s).map_or(s.to_string(), |r| r.to.clone())
        };
        let reference: Value =
            serde_json::from_str(&std::fs::read_to_string(reference_dir().join(format!("{name}.json"))).unwrap())
                .unwrap();
        let mut e = engine(&net);
        for case in reference["cases"].as_array().unwrap() {
            let mut ev = vec![None; net.vars.len()];
            for (v, s) in case["evidence"].as_object().unwrap() {
                let k = net.var_index(&var(v)).unwrap();
                ev[k] = net.vars[k].states.iter().position(|x| *x == state(v, s.as_str().unwrap()));
            }
            let post = e.query(&ev).unwrap();
            for (v, dist) in case["marginals"].as_object().unwrap() {
                let k = net.var_index(&var(v)).unwrap();
                for (s, p) in dist.as_object().unwrap() {
                    let j = net.vars[k].states.iter().position(|x| *x == state(v, s)).unwrap();
                    assert!((post.marginals[k][j] - p.as_f64().unwrap()).abs() <= 1e-9, "{name}: P({v}={s})");
                }
            }
        }
    }
}

/// `sortie graph` on the case study: well-formed SVG naming every variable of both blocks
/// once per block, temporal arcs marked, and the checked-in `docs/case_study_network.svg`
/// is the current picture (`UPDATE_EXPECT=1 cargo test --test interop` redraws it).
#[test]
fn the_case_study_graph_names_every_variable_and_is_fresh() {
    let spec = root().join("spec/uav_case_study.mission");
    let out = sortie(&["graph", spec.to_str().unwrap(), "--format", "svg"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let svg = String::from_utf8(out.stdout).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let texts: Vec<&str> = doc.descendants().filter(|n| n.has_tag_name("text")).filter_map(|n| n.text()).collect();
    let m = common::case_study();
    for v in m.dbn.vars.iter().chain(m.mcdm.as_ref().unwrap().vars.iter()) {
        assert!(texts.contains(&v.name.as_str()), "`{}` is not named in the picture", v.name);
    }
    let temporal = m.dbn.cpt.iter().flatten().flat_map(|c| &c.parents).filter(|p| p.lag == 1).count();
    assert_eq!(texts.iter().filter(|t| **t == "t-1").count(), temporal, "one `t-1` mark per temporal arc");
    let dot = sortie(&["graph", spec.to_str().unwrap(), "--format", "dot"]);
    let dot = String::from_utf8(dot.stdout).unwrap();
    assert!(dot.starts_with("digraph") && dot.contains("subgraph cluster_mcdm") && dot.contains("label=\"t-1\""));
    let path = root().join("docs/case_study_network.svg");
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&path, &svg).unwrap();
    }
    let old = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(old == svg, "docs/case_study_network.svg is stale: UPDATE_EXPECT=1 cargo test --test interop");
}

/// A spec `check` refutes cannot always be written: each refusal names why, exit 2.
#[test]
fn export_refuses_what_the_formats_cannot_hold() {
    for (spec, to, why) in [
        ("cycle", "xdsl", "have a cycle through `health`"),
        ("cycle", "bif", "have a cycle through `health`"),
        ("rows_uncovered", "xdsl", "has no row (`sortie check` refutes `rows_cover`)"),
        ("lag_two", "xdsl", "depends on `health[t-2]`; only one-slice temporal arcs are written"),
    ] {
        let path = root().join(format!("spec/refuted/{spec}.mission"));
        let out = sortie(&["export", path.to_str().unwrap(), "--to", to]);
        assert_eq!(out.status.code(), Some(2), "{spec} {to}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(why), "{spec} {to}: {err}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Mutated XDSL (bytes replaced, cut, a stretch repeated) is read or refused, never a
    /// panic; what reads goes through lowering, the obligations and the picture.
    #[test]
    fn mutated_xdsl_never_panics(
        file in 0usize..5,
        edits in prop::collection::vec((any::<usize>(), any::<u8>()), 0..6),
        cut in any::<usize>(),
        repeat in any::<(usize, usize)>(),
    ) {
        let names = ["umbrella_dbn.xdsl", "placement_id.xdsl", "sensors_static.xdsl", "asia_pgmpy.xdsl", "err/wrong_count.xdsl"];
        let mut bytes = std::fs::read(fixture(names[file])).unwrap();
        for (at, b) in edits {
            let k = at % bytes.len();
            bytes[k] = b" <>/=\"0123456789abcdefgx.-\n"[b as usize % 27];
        }
        let (a, b) = (repeat.0 % bytes.len(), repeat.1 % bytes.len());
        let (a, b) = (a.min(b), a.max(b).min(a + 200));
        let stretch = bytes[a..b].to_vec();
        bytes.splice(b..b, stretch);
        bytes.truncate(bytes.len() - cut % 8);
        let text = String::from_utf8_lossy(&bytes).into_owned();
        if let Ok(imported) = xdsl::read(&text) {
            let spec = interop::spec_text(&imported, "mutated", false);
            let parsed = sortie::spec::parse(&spec);
            let checked = sortie::pipeline::check_networks(&parsed);
            if let Some((n, _)) = checked.networks {
                let g = sortie::graph::Graph::new(&n.dbn, n.mcdm.as_ref());
                prop_assert!(sortie::graph::svg::svg(&g, "t").ends_with("</svg>\n"));
            }
        }
    }
}

/// Two ids that become the same identifier are told apart by a suffix, and both renames
/// are reported; a state named like a keyword is escaped.
#[test]
fn colliding_names_get_distinct_identifiers() {
    let xml = r#"<?xml version="1.0"?>
<smile version="1.0" id="Clash">
  <nodes>
    <cpt id="a_b"><state id="x"/><state id="otherwise"/><probabilities>0.5 0.5</probabilities></cpt>
    <cpt id="a.b"><state id="x"/><state id="y"/><parents>a_b</parents><probabilities>1 0 0 1</probabilities></cpt>
  </nodes>
</smile>"#;
    let imported = xdsl::read(xml).unwrap();
    let text = interop::spec_text(&imported, "clash.xdsl", false);
    assert!(text.contains("chance a_b {x, otherwise_}") && text.contains("chance a_b_2 {x, y}"), "{text}");
    assert!(
        text.contains("// renamed from `a.b`") && text.contains("state `otherwise_` renamed from `otherwise`"),
        "{text}"
    );
    assert!(text.contains("a_b_2 | a_b {"), "{text}");
    let net = lower(&text).dbn;
    let post = engine(&net).query(&[None, None]).unwrap();
    assert_eq!(post.marginals[1], vec![0.5, 0.5]);
}

/// The new inputs' bad values: an output path over the input, a zero entry limit, an
/// `initial` table GeNIe cannot hold; and a network file's sensor needs no `reads`.
#[test]
fn interop_commands_refuse_bad_arguments() {
    let bif = scratch("over_input.bif", &std::fs::read_to_string(reference_dir().join("asia.bif")).unwrap());
    let b = bif.to_str().unwrap();
    for args in [
        vec!["import", b, "-o", b],
        vec!["export", b, "--to", "xdsl", "-o", b],
        vec!["graph", b, "-o", b],
        vec!["plan", b, "-o", b],
    ] {
        let out = sortie(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("is the input"), "{args:?}");
    }
    assert!(std::fs::read_to_string(&bif).unwrap().starts_with("network"), "the input is untouched");
    let out = sortie(&["plan", b, "--max-entries", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("the limit is 0"));
    let two_tables = scratch(
        "initial_only.mission",
        "network {\n  sensor a {x, y}\n  initial a { x 0.2 y 0.8 }\n  a { x 0.5 y 0.5 }\n}\n",
    );
    let t = two_tables.to_str().unwrap();
    assert!(sortie(&["check", t, "--quiet"]).status.success(), "a sensor without `reads` in a network file");
    let out = sortie(&["export", t, "--to", "xdsl"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("has an `initial` table that differs"));
    assert!(sortie(&["export", t, "--to", "bif"]).status.success(), "BIF holds slice 0 only");
}
