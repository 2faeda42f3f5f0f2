//! Names in any script, from a file's ids to `infer`'s answers: a GeNIe-style diagnosis
//! model with Chinese, Japanese, accented-Latin, German and Cyrillic ids and states is
//! imported without a rename, answers under its own names (from the XDSL and from the
//! imported spec alike) as pgmpy's reading of the file does, and keeps its names, titles and
//! diagnosis attributes through `fmt`, XDSL and BIF; names the language cannot hold are
//! renamed, reported, and mapped back.

mod common;

use serde_json::Value;
use std::collections::BTreeMap;

const FIXTURE: &str = "tests/interop/diagnosis_unicode.xdsl";
/// pgmpy 1.1.2's reading of the fixture (`tests/reference/unicode/pgmpy_unicode.py`).
const PGMPY: &str = "tests/reference/unicode/diagnosis_unicode.json";

fn ok(args: &[&str]) -> String {
    let out = common::sortie(args);
    assert!(out.status.success(), "sortie {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn read(path: &str) -> String {
    std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

/// Every node id of an XDSL file with its state ids, in file order.
fn xdsl_names(text: &str) -> Vec<(String, Vec<String>)> {
    let doc = roxmltree::Document::parse(text).unwrap();
    let nodes = doc.descendants().find(|n| n.has_tag_name("nodes")).unwrap();
    nodes
        .children()
        .filter(|n| n.is_element())
        .map(|n| {
            let states =
                n.children().filter(|s| s.has_tag_name("state")).map(|s| s.attribute("id").unwrap().to_string());
            (n.attribute("id").unwrap().to_string(), states.collect())
        })
        .collect()
}

/// The variables and states a spec declares, in order.
fn spec_names(text: &str) -> Vec<(String, Vec<String>)> {
    let parsed = sortie::spec::parse(text);
    assert!(parsed.diagnostics.is_empty(), "{:?}", parsed.diagnostics);
    let mut out = Vec::new();
    for item in &parsed.ast.items {
        if let sortie::spec::ast::Item::Network(b) = item {
            for d in &b.decls {
                if let sortie::spec::ast::Decl::Var(v) = d {
                    out.push((v.name.name.clone(), v.states.iter().map(|s| s.name.clone()).collect()));
                }
            }
        }
    }
    out
}

fn sorted(mut v: Vec<(String, Vec<String>)>) -> Vec<(String, Vec<String>)> {
    v.sort();
    v
}

fn evidence_arg(ev: &serde_json::Map<String, Value>) -> String {
    ev.iter().map(|(k, v)| format!("{k}={}", v.as_str().unwrap())).collect::<Vec<_>>().join(",")
}

fn infer(path: &str, evidence: &str) -> Value {
    serde_json::from_str(&ok(&["infer", path, "--format", "json", "--evidence", evidence])).unwrap()
}

/// The largest difference between two `marginals` objects, which must name the same
/// variables and states.
fn worst(a: &Value, b: &Value) -> f64 {
    let (a, b) = (a.as_object().unwrap(), b.as_object().unwrap());
    let keys = |m: &serde_json::Map<String, Value>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(a), keys(b), "the same variables");
    let mut w = 0.0f64;
    for (v, da) in a {
        let (da, db) = (da.as_object().unwrap(), b[v].as_object().unwrap());
        assert_eq!(keys(da), keys(db), "the same states of `{v}`");
        for (s, p) in da {
            w = w.max((p.as_f64().unwrap() - db[s].as_f64().unwrap()).abs());
        }
    }
    w
}

#[test]
fn a_diagnosis_model_in_five_scripts_imports_unrenamed_and_answers_as_pgmpy_under_its_own_names() {
    let xdsl = read(FIXTURE);
    let ids = xdsl_names(&xdsl);
    let out = common::sortie(&["import", FIXTURE]);
    assert!(out.status.success());
    let (spec, note) = (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap());
    assert!(!note.contains("changed") && !spec.contains("renamed from"), "nothing is renamed:\n{note}\n{spec}");
    assert_eq!(spec_names(&spec), ids, "import keeps every id and state as written");
    let imported = common::scratch("diagnosis_unicode.mission", &spec);
    let imported = imported.to_str().unwrap();
    let reference: Value = serde_json::from_str(&read(PGMPY)).unwrap();
    let cases = reference["cases"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for case in cases {
        let ev = evidence_arg(case["evidence"].as_object().unwrap());
        let (from_xdsl, from_spec) = (infer(FIXTURE, &ev), infer(imported, &ev));
        let keys: Vec<(String, Vec<String>)> = from_xdsl["marginals"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(v, m)| (v.clone(), m.as_object().unwrap().keys().cloned().collect()))
            .collect();
        // JSON objects come back sorted, so the file's names are sorted to compare.
        let mut file = ids.clone();
        file.iter_mut().for_each(|(_, s)| s.sort());
        assert_eq!(keys, sorted(file), "`infer` answers under the file's ids and states ({ev})");
        assert!(from_xdsl.get("renamed").is_none(), "nothing to map back");
        assert!(worst(&from_xdsl["marginals"], &from_spec["marginals"]) <= 1e-12, "XDSL vs imported spec ({ev})");
        let w = worst(&from_xdsl["marginals"], &case["marginals"]);
        assert!(w <= 1e-12, "sortie vs pgmpy: {w:e} ({ev})");
    }
}

#[test]
fn titles_and_diagnosis_attributes_survive_import_and_export() {
    let spec = ok(&["import", FIXTURE]);
    assert!(spec.contains("chance 燃油油滤1_1 \"1.1 燃油油滤\" {阻塞, 正常} [diagtype = \"target\", ranked = \"true\", 阻塞.fault = \"true\"]"), "{spec}");
    assert!(spec.contains("chance датчик_давления \"Датчик давления\""), "{spec}");
    let path = common::scratch("diagnosis_attrs.mission", &spec);
    let xdsl = ok(&["export", path.to_str().unwrap(), "--to", "xdsl"]);
    let (a, b) = (attributes(&read(FIXTURE)), attributes(&xdsl));
    assert_eq!(a, b, "every node's and state's attributes are written back");
    let doc = roxmltree::Document::parse(&xdsl).unwrap();
    let titles: BTreeMap<String, String> = doc
        .descendants()
        .filter(|n| n.has_tag_name("node") && n.parent().is_some_and(|p| p.has_tag_name("genie")))
        .map(|n| {
            let name = n.children().find(|c| c.has_tag_name("name")).and_then(|c| c.text()).unwrap_or("");
            (n.attribute("id").unwrap().to_string(), name.to_string())
        })
        .collect();
    assert_eq!(titles["燃油油滤1_1"], "1.1 燃油油滤");
    assert_eq!(titles["température"], "Température du carburant");
    assert_eq!(titles["燃料残量"], "燃料残量", "a node without a title is shown by its id");
    let dot = ok(&["graph", FIXTURE, "--format", "dot"]);
    assert!(dot.contains("label=\"燃油油滤1_1\\n1.1 燃油油滤\\n2 states\""), "graph shows the title: {dot}");
}

/// `(node, state, attribute, value)` of every XML attribute but the ids and the parents' lists.
fn attributes(xdsl: &str) -> Vec<(String, String, String, String)> {
    let doc = roxmltree::Document::parse(xdsl).unwrap();
    let nodes = doc.descendants().find(|n| n.has_tag_name("nodes")).unwrap();
    let mut out = Vec::new();
    for n in nodes.children().filter(|n| n.is_element()) {
        let id = n.attribute("id").unwrap();
        for a in n.attributes().filter(|a| a.name() != "id") {
            out.push((id.into(), String::new(), a.name().into(), a.value().into()));
        }
        for s in n.children().filter(|s| s.has_tag_name("state")) {
            for a in s.attributes().filter(|a| a.name() != "id") {
                out.push((id.into(), s.attribute("id").unwrap().into(), a.name().into(), a.value().into()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn names_round_trip_byte_for_byte_through_xdsl_bif_and_fmt() {
    let spec = ok(&["import", FIXTURE]);
    let path = common::scratch("diagnosis_rt.mission", &spec);
    let path = path.to_str().unwrap();
    assert_eq!(ok(&["fmt", path]), spec, "`fmt` keeps every name");
    let want = spec_names(&spec);
    for to in ["xdsl", "bif"] {
        let file = common::scratch(&format!("diagnosis_rt.{to}"), &ok(&["export", path, "--to", to]));
        let back = ok(&["import", file.to_str().unwrap()]);
        assert_eq!(sorted(spec_names(&back)), sorted(want.clone()), "spec -> {to} -> spec keeps the names");
        assert!(!back.contains("renamed from"), "{back}");
        // Titles and attributes too (XDSL as GeNIe has them, BIF as `property` clauses).
        let decls = |t: &str| {
            let mut v: Vec<String> =
                t.lines().filter(|l| l.trim_start().starts_with("chance ")).map(String::from).collect();
            v.sort();
            v
        };
        assert_eq!(decls(&back), decls(&spec), "spec -> {to} -> spec keeps titles and attributes");
    }
}

#[test]
fn a_name_the_language_cannot_hold_is_renamed_reported_and_mapped_back() {
    let bif = "tests/interop/renamed_names.bif";
    let out = common::sortie(&["import", bif]);
    assert!(out.status.success());
    let (spec, note) = (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap());
    assert!(note.contains("5 name(s) changed"), "reported: {note}");
    for line in ["renamed from `12+`", "state `_0_3_days` renamed from `0-3_days`", "renamed from `otherwise`"] {
        assert!(spec.contains(line), "`{line}` in\n{spec}");
    }
    assert!(spec.contains("chance Störung {ja, nein}") && spec.contains("höchst"), "identifiers are kept: {spec}");
    let path = common::scratch("renamed_names.mission", &spec);
    let path = path.to_str().unwrap();
    // P(12+, otherwise, Störung) enumerated from the file's tables, Störung = ja observed.
    let (p12, pot, pst) = ([0.3, 0.7], [[0.5, 0.3, 0.2], [0.1, 0.6, 0.3]], [0.9, 0.4, 0.05]);
    let joint = |a: usize, o: usize| p12[a] * pot[a][o] * pst[o];
    let pe: f64 = (0..2).flat_map(|a| (0..3).map(move |o| (a, o))).map(|(a, o)| joint(a, o)).sum();
    let p_days = (0..3).map(|o| joint(0, o)).sum::<f64>() / pe;
    let p_mid = (0..2).map(|a| joint(a, 1)).sum::<f64>() / pe;
    for (file, evidence) in [(bif, "Störung=ja"), (path, "Störung=ja"), (path, "St\u{f6}rung=ja")] {
        let answer = infer(file, evidence);
        let m = &answer["marginals"];
        assert!((m["12+"]["0-3_days"].as_f64().unwrap() - p_days).abs() <= 1e-12, "{file}: {answer}");
        assert!((m["otherwise"]["mid.high"].as_f64().unwrap() - p_mid).abs() <= 1e-12, "{file}: {answer}");
        assert!((answer["p_evidence"].as_f64().unwrap() - pe).abs() <= 1e-12);
        let renamed = &answer["renamed"];
        assert_eq!(renamed["12+"]["spec"], "_12_", "{file}: the JSON says both names: {answer}");
        assert_eq!(renamed["12+"]["states"]["0-3_days"], "_0_3_days");
        assert_eq!(renamed["otherwise"]["spec"], "otherwise_");
        assert_eq!(renamed["otherwise"]["states"]["mid.high"], "mid_high");
        assert!(renamed.get("Störung").is_none(), "a name kept as written is not listed");
    }
    // Evidence by either name.
    let by_file = infer(path, "12+=0-3_days");
    let by_spec = infer(path, "_12_=_0_3_days");
    assert_eq!(by_file["marginals"], by_spec["marginals"]);
    // A file name BIF cannot hold as a word travels as `property id`, and comes back.
    let spaced = common::scratch(
        "spaced.mission",
        "network {\n  chance a_b {x, y} [id = \"a b\"]\n  a_b { x 0.25 y 0.75 }\n}\n",
    );
    let bif_text = ok(&["export", spaced.to_str().unwrap(), "--to", "bif"]);
    assert!(bif_text.contains("variable a_b {") && bif_text.contains("property id = \"a b\" ;"), "{bif_text}");
    let spaced_bif = common::scratch("spaced.bif", &bif_text);
    let answer = infer(spaced_bif.to_str().unwrap(), "");
    assert_eq!(answer["marginals"]["a b"]["x"], 0.25, "{answer}");
    // A state name with dots keeps its attributes through BIF; a title holding `;` cannot be a
    // BIF property and is left out there, while XDSL keeps it.
    let dotted = common::scratch(
        "dotted.mission",
        "network {\n  chance v \"a; b\" {mid_high, low} [mid_high.id = \"mid.high\", mid_high.fault = \"true\"]\n  v { mid_high 0.5 low 0.5 }\n}\n",
    );
    let dotted_bif = ok(&["export", dotted.to_str().unwrap(), "--to", "bif"]);
    assert!(
        dotted_bif.contains("property mid.high.fault = \"true\" ;") && !dotted_bif.contains("a; b"),
        "{dotted_bif}"
    );
    let back = ok(&["import", common::scratch("dotted.bif", &dotted_bif).to_str().unwrap()]);
    assert!(back.contains("mid_high.fault = \"true\""), "the state's attribute comes back: {back}");
    let dotted_xdsl = ok(&["export", dotted.to_str().unwrap(), "--to", "xdsl"]);
    assert!(dotted_xdsl.contains("<name>a; b</name>"), "{dotted_xdsl}");
    // `graph` draws the file's names; back to BIF, the file's names return.
    let dot = ok(&["graph", bif, "--format", "dot"]);
    assert!(dot.contains("[label=\"12+\\n2 states\"") && !dot.contains("_12_"), "{dot}");
    let again = ok(&["export", path, "--to", "bif"]);
    assert!(again.contains("variable 12+ {") && again.contains("{ 0-3_days, 4+_days }"), "{again}");
}

/// Text tables line names up by the columns a terminal draws (a CJK character takes two):
/// `check`'s location column and `infer`'s state column start at the same column on every row.
#[test]
fn text_tables_align_names_by_drawn_width() {
    let columns = sortie::graph::layout::columns;
    let check = ok(&["check", "spec/examples/rescue_unicode.mission"]);
    let starts: Vec<usize> = check
        .lines()
        .filter(|l| l.starts_with("proved"))
        .map(|l| columns(&l[..l.find("spec/examples").expect("a location")]))
        .collect();
    assert!(starts.len() > 10 && starts.iter().all(|&c| c == starts[0]), "{starts:?}\n{check}");
    let infer = ok(&["infer", FIXTURE]);
    let state_col: Vec<usize> = infer
        .lines()
        .skip(1)
        .map(|l| {
            let name_end = l.find(' ').unwrap();
            let rest = &l[name_end..];
            columns(&l[..name_end + rest.len() - rest.trim_start().len()])
        })
        .collect();
    // Eight variables, each name padded to 24 columns and a space.
    assert!(state_col.len() == 8 && state_col.iter().all(|&c| c == 25), "{state_col:?}\n{infer}");
}
