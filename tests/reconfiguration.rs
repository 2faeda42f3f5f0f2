//! Partial reconfiguration: regions hold one task's bitstream at a time, a placement that
//! needs another pays its load on the slice's latency, `placement_fits` checks every
//! (loaded, chosen) transition the decisions reach, and the engine carries what the regions
//! hold. Oracles: the load times and latencies worked by hand from the spec's figures, and
//! the regions' contents replayed from the reported placements.

mod common;

use common::{scratch, sortie};
use serde_json::Value;

const REFUTED: &str = "spec/refuted/reload_misses_deadline.mission";
const EXAMPLE: &str = "spec/examples/reconfiguration.mission";

fn check_json(path: &str) -> (Option<i32>, Vec<Value>) {
    let o = sortie(&["check", path, "--format", "json"]);
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stderr)));
    (o.status.code(), v["obligations"].as_array().unwrap().clone())
}

fn placement_fits(obligations: &[Value]) -> Value {
    obligations.iter().find(|o| o["id"] == "placement_fits:mission").unwrap().clone()
}

fn variant(name: &str, from: &str, to: &str) -> String {
    let src = std::fs::read_to_string(REFUTED).unwrap();
    assert!(src.contains(from), "no `{from}` in {REFUTED}");
    scratch(name, &src.replace(from, to)).to_str().unwrap().to_string()
}

/// Must show 3: one region, two hardware tasks that take turns in it, a deadline (50 ms)
/// that each placement meets (40 ms) but not with the 2 MB load through a 100 MB/s port
/// (20 ms): refuted with the transition; a 400 MB/s port (5 ms) proves it.
#[test]
fn a_deadline_that_fits_each_placement_but_not_the_load_is_refuted_with_the_transition() {
    let (code, obligations) = check_json(REFUTED);
    assert_eq!(code, Some(1));
    let pf = placement_fits(&obligations);
    assert_eq!(pf["status"], "refuted", "{pf}");
    let cx = &pf["counterexample"];
    // At take-off the region holds `detect`, the first task declared to load into it.
    assert_eq!(cx["loaded"], "rp0=detect", "{cx}");
    assert_eq!(cx["scenario"], "S1", "{cx}");
    assert_eq!(cx["path"], serde_json::json!([]), "{cx}");
    let reason = &cx["alternatives"][0]["reasons"][0];
    assert_eq!((reason["load_ms"].as_str(), reason["used"].as_str()), (Some("20"), Some("60")), "{reason}");
    assert!(pf["message"].as_str().unwrap().contains("HW 40 ms after 20 ms of loads"), "{pf}");
    // Everything else holds: only the load is wrong.
    assert!(obligations.iter().filter(|o| o["id"] != pf["id"]).all(|o| o["status"] == "proved"));

    let fast = variant("fast_port.mission", "config_port 100 MB/s", "config_port 400 MB/s");
    let (code, obligations) = check_json(&fast);
    let pf = placement_fits(&obligations);
    assert_eq!((code, pf["status"].as_str()), (Some(0), Some("proved")), "{pf}");
    assert!(pf["message"].as_str().unwrap().contains("x 2 reachable configuration(s) of the regions (of 2)"), "{pf}");

    // The same tasks in static fabric never load: proved at 100 MB/s too.
    let src = std::fs::read_to_string(REFUTED).unwrap();
    let static_fabric = src.replace("    bitstream 2 MB\n    region rp0\n", "");
    let (code, obligations) = check_json(scratch("static.mission", &static_fabric).to_str().unwrap());
    assert_eq!((code, placement_fits(&obligations)["status"].as_str()), (Some(0), Some("proved")));
}

/// The transition is found after the choices that loaded the region: with `classify`
/// declared first, the region holds it at take-off and S0's `detect` is what loads.
#[test]
fn the_witness_names_what_the_regions_hold() {
    let src = std::fs::read_to_string(REFUTED).unwrap();
    let (detect, classify) = (src.find("task detect {").unwrap(), src.find("task classify {").unwrap());
    let end = src.find("task emergency_landing").unwrap();
    let swapped = format!("{}{}{}{}", &src[..detect], &src[classify..end], &src[detect..classify], &src[end..]);
    let (_, obligations) = check_json(scratch("swapped.mission", &swapped).to_str().unwrap());
    let pf = placement_fits(&obligations);
    assert_eq!(pf["status"], "refuted", "{pf}");
    assert_eq!(
        (pf["counterexample"]["loaded"].as_str(), pf["counterexample"]["scenario"].as_str()),
        (Some("rp0=classify"), Some("S0"))
    );
}

fn run_json(spec: &str, trace: &str) -> Vec<Value> {
    let o = sortie(&["run", spec, "--trace", trace, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["steps"].as_array().unwrap().clone()
}

/// The engine's region state against a replay of the reported placements: a slice loads
/// exactly when its placement puts a region's task in fabric that the region does not
/// hold, the load takes bitstream / port (1500 kB / 145 MB/s = 10.3448 ms for pose
/// estimation, 1300 kB for tracking), and the slice latency pays it.
#[test]
fn the_engine_carries_what_the_regions_hold_and_pays_each_load() {
    let mut csv = String::from("t,target_seen,hm_alarm\n");
    let seen = ["yes", "yes", "no", "no", "yes", "no", "yes", "no", "no", "yes"];
    for (t, s) in seen.iter().enumerate() {
        csv.push_str(&format!("{t},{s},off\n"));
    }
    csv.push_str("10,no,on\n");
    let trace = scratch("reconfiguration.csv", &csv);
    let steps = run_json(EXAMPLE, trace.to_str().unwrap());
    let ms = |bytes: f64| bytes / 145e6 * 1000.0;
    let mut held = "video_tracking".to_string(); // the first task declared in rp0
    let mut loads = 0;
    for s in &steps {
        let r = &s["regions"];
        assert_eq!(r["held"]["rp0"], held.as_str(), "slice {}", s["t"]);
        let hw_region_task = ["video_tracking", "pose_estimation"].into_iter().find(|t| s["placement"][t] == "hw");
        let expected: Vec<(&str, f64)> = match hw_region_task {
            Some(t) if t != held => vec![(t, ms(if t == "pose_estimation" { 1.5e6 } else { 1.3e6 }))],
            _ => Vec::new(),
        };
        let got: Vec<(&str, f64)> = r["loads"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| (l["task"].as_str().unwrap(), l["ms"].as_f64().unwrap()))
            .collect();
        assert_eq!(got.len(), expected.len(), "slice {}: {r}", s["t"]);
        for ((gt, gm), (et, em)) in got.iter().zip(&expected) {
            assert_eq!(gt, et);
            assert!((gm - em).abs() < 1e-9, "{gm} vs {em}");
        }
        let load: f64 = expected.iter().map(|e| e.1).sum();
        assert!((r["load_ms"].as_f64().unwrap() - load).abs() < 1e-9);
        // The chosen alternative's latency: max(SW schedule, loads + longest HW task).
        let chosen = s["alternatives"].as_array().unwrap().iter().find(|a| a["placement"] == s["placement"]).unwrap();
        if let Some(t) = hw_region_task {
            let hw: f64 = if t == "pose_estimation" { 127.0 } else { 50.0 };
            let md: f64 = if s["placement"]["motion_detection"] == "hw" { 0.0 } else { 78.0 };
            assert!((chosen["latency_ms"].as_f64().unwrap() - md.max(load + hw)).abs() < 1e-6, "{chosen}");
            held = t.to_string();
        }
        loads += expected.len();
    }
    assert!(loads >= 4, "the trace should switch the region back and forth: {loads} loads");
    assert_eq!(steps.last().unwrap()["decision"], "Su");
}

/// Units: sizes in powers of 1000 and 1024, rates as sizes per second, exactly.
#[test]
fn sizes_and_rates_convert_exactly() {
    let spec = variant("mib.mission", "config_port 100 MB/s", "config_port 1 MiB/s");
    let src = std::fs::read_to_string(&spec).unwrap().replacen("bitstream 2 MB", "bitstream 1 MiB", 1);
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let detect = model.tasks.iter().position(|t| t.name == "detect").unwrap();
    assert_eq!(sortie::model::placement::load_ms(&model, detect), sortie::model::Q::from_integer(1000.into()));
    let classify = model.tasks.iter().position(|t| t.name == "classify").unwrap();
    // 2 MB = 2,000,000 bytes through 1,048,576 bytes/s.
    assert_eq!(
        sortie::model::placement::load_ms(&model, classify),
        sortie::model::Q::new(2_000_000_000u64.into(), 1_048_576u64.into())
    );
}

/// A bundle whose region tables are forged (a next configuration out of range, a negative
/// load time), with a recomputed checksum, is refused at the forged word's offset.
#[test]
fn forged_region_tables_are_refused_at_their_offset() {
    use sortie::compiled::bundle::{Bundle, Problem, Section};
    let src = std::fs::read_to_string(EXAMPLE).unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let good = sortie::bundle::build(&model, None, [0; 32]).unwrap().as_bytes().to_vec();
    let aligned = sortie::bundle::AlignedBytes::new(&good);
    let bundle = Bundle::<f64>::from_bytes(aligned.as_bytes()).unwrap();
    let p = bundle.mission().scenarios.unwrap().placement.unwrap();
    assert_eq!(p.n_configs, 2, "rp0 holds tracking or pose");
    let at = |s: Section| bundle.section(s).0;
    for (s, bytes, problem) in [
        (Section::NextConfig, 2u32.to_le_bytes().to_vec(), Problem::Index(Section::NextConfig)),
        (Section::LoadMs, (-1.0f64).to_le_bytes().to_vec(), Problem::Number(Section::LoadMs)),
    ] {
        let off = at(s);
        let e = common::forged_bundle_error(&good, off, &bytes);
        assert_eq!((e.offset, e.problem), (off, problem), "{s:?}: {e}");
    }
}

/// A load's declared energy adds to the `energy` figure of the placement that loads, and
/// only to it.
#[test]
fn a_load_costs_its_declared_energy() {
    use sortie::model::FigureKind;
    use sortie::model::placement::{Site, figure, fit_loaded};
    let src = std::fs::read_to_string(REFUTED)
        .unwrap()
        .replace("    bitstream 2 MB\n", "    bitstream 2 MB\n    energy 10 mJ\n    load_energy 3 mJ\n");
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let s1 = model.scenarios.iter().find(|s| s.id == "S1").unwrap();
    let (detect, classify) = (0, 1);
    assert_eq!((model.tasks[detect].name.as_str(), model.tasks[classify].name.as_str()), ("detect", "classify"));
    let energy = |held: usize| {
        let fit = fit_loaded(&model, s1, &[Site::Hw], Some(&[Some(held)]));
        figure(&model, s1, &[Site::Hw], &fit, FigureKind::Energy).unwrap()
    };
    let mj = |n: i64| sortie::model::Q::from_integer(n.into());
    assert_eq!(energy(detect), mj(13), "classify loads over detect: 10 + 3 mJ");
    assert_eq!(energy(classify), mj(10), "classify already loaded: no load energy");
}

/// The text line, `--explain` and CSV say what LANGUAGE.md says they do.
#[test]
fn text_explain_and_csv_show_the_loads() {
    let trace = scratch("rc_text.csv", "t,target_seen,hm_alarm\n0,yes,off\n1,no,off\n2,no,off\n");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", EXAMPLE, "--trace", trace.to_str().unwrap()];
        args.extend(extra);
        let o = sortie(&args);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let text = run(&[]);
    let loading: Vec<&str> = text.lines().filter(|l| l.contains("loads: ")).collect();
    assert_eq!(loading.len(), 1, "{text}");
    assert!(
        loading[0].starts_with("t=1") && loading[0].ends_with("loads: rp0 <- pose_estimation (10.345 ms)"),
        "{text}"
    );
    let explain = run(&["--explain"]);
    assert!(explain.contains("  regions     hold rp0=video_tracking before the slice"), "{explain}");
    assert!(explain.contains("  regions     hold rp0=pose_estimation before the slice"), "{explain}");
    let csv = run(&["--format", "csv"]);
    let rows: Vec<&str> = csv.lines().collect();
    assert!(rows[0].ends_with(",waiting,load_ms"), "{}", rows[0]);
    let load: Vec<f64> = rows[1..].iter().map(|r| r.rsplit(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(load.len(), 3);
    assert!(load[0] == 0.0 && (load[1] - 1.5e6 / 145e6 * 1e3).abs() < 1e-9 && load[2] == 0.0, "{load:?}");
}
