//! `sortie learn` against independent learners and counts: hmmlearn's Baum-Welch on an HMM,
//! plain counting and pyAgrum's EM on bnlearn networks (fixtures written by the scripts in
//! tests/reference/), recovery of a world's tables with calibrated intervals, and located
//! errors on bad data.

mod common;

use approx::assert_abs_diff_eq;
use common::{scratch, sortie};
use serde_json::Value;
use sortie::engine::sample::Sampler;
use sortie::learn::data::{Data, Flight};
use sortie::learn::em::{self, Options, Prior};
use sortie::learn::write::interval;
use std::collections::BTreeMap;
use std::path::Path;

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn root(rel: &str) -> String {
    format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"))
}

/// Runs `sortie learn` and returns the report.
fn learn(spec: &str, data: &[&str], extra: &[&str], name: &str) -> (Value, String) {
    let out = scratch(&format!("{name}.mission"), "");
    let report = scratch(&format!("{name}.json"), "");
    let mut args = vec!["learn", spec, "--data"];
    args.extend(data);
    args.extend(["-o", out.to_str().unwrap(), "--report", report.to_str().unwrap()]);
    args.extend(extra);
    let o = sortie(&args);
    assert!(o.status.success(), "learn failed: {}", String::from_utf8_lossy(&o.stderr));
    (json(&report), std::fs::read_to_string(&out).unwrap())
}

#[test]
fn baum_welch_equals_hmmlearn() {
    let want = json(Path::new(&root("tests/reference/hmm/hmmlearn.json")));
    let (got, text) = learn(
        "tests/reference/hmm/hmm.mission",
        &["tests/reference/hmm/data.csv"],
        &["--iterations", "30", "--tolerance", "0"],
        "hmm",
    );
    let history: Vec<f64> = got["history"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let expected: Vec<f64> = want["history"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(history.len(), 31);
    assert_eq!(expected.len(), 31);
    for (k, (a, b)) in history.iter().zip(&expected).enumerate() {
        assert!((a - b).abs() <= 1e-6, "history[{k}]: sortie {a}, hmmlearn {b}");
    }
    let z = ["calm", "busy", "storm"];
    let x = ["o0", "o1", "o2", "o3"];
    let row = |var: &str, slice: &str, parent: Option<(&str, &str)>| -> &Value {
        got["tables"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| {
                t["variable"] == var
                    && t["slice"] == slice
                    && parent.is_none_or(|(p, s)| t["parents"][p] == s)
                    && t["method"] == "em"
            })
            .unwrap_or_else(|| panic!("no row for {var} {slice} {parent:?}"))
    };
    let close = |r: &Value, states: &[&str], want: &Value| {
        for (k, s) in states.iter().enumerate() {
            let (a, b) = (r["distribution"][s].as_f64().unwrap(), want[k].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-6, "{}: {s}: sortie {a}, hmmlearn {b}", r["variable"]);
        }
    };
    close(row("z", "initial", None), &z, &want["startprob"]);
    for (i, from) in z.iter().enumerate() {
        close(row("z", "transition", Some(("z[t-1]", from))), &z, &want["transmat"][i]);
        close(row("x", "transition", Some(("z", from))), &x, &want["emissionprob"][i]);
    }
    // The written spec carries the same numbers (to its 9 decimals) and checks.
    assert!(text.contains("// learned from"), "{text}");
    let checked = sortie::pipeline::check_source(&text);
    assert!(!checked.has_errors());
}

/// Counts in a report row, keyed by the parents' states in name order.
fn report_counts(report: &Value, var: &str) -> BTreeMap<String, BTreeMap<String, u64>> {
    let mut out = BTreeMap::new();
    for t in report["tables"].as_array().unwrap().iter().filter(|t| t["variable"] == var) {
        assert_eq!(t["method"], "counted", "{var} is fully observed");
        let parents: BTreeMap<String, String> =
            t["parents"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_str().unwrap().into())).collect();
        let key = parents.values().cloned().collect::<Vec<_>>().join(",");
        let counts = t["counts"].as_object().unwrap().iter().map(|(s, n)| (s.clone(), n.as_u64().unwrap()));
        out.insert(key, counts.filter(|(_, n)| *n > 0).collect());
    }
    out
}

#[test]
fn fully_observed_data_gives_the_counts_and_em_beats_pyagrum() {
    for name in ["asia", "child"] {
        let bif = root(&format!("tests/reference/bnlearn/{name}.bif"));
        let complete = root(&format!("tests/reference/em/{name}_complete.csv"));
        let (report, _) = learn(&bif, &[&complete], &[], &format!("{name}_counted"));
        let counts = json(Path::new(&root(&format!("tests/reference/em/{name}_counts.json"))));
        let mut compared = 0;
        for (var, table) in counts.as_object().unwrap() {
            let parents: Vec<String> =
                table["parents"].as_array().unwrap().iter().map(|p| p.as_str().unwrap().to_string()).collect();
            let mut order: Vec<usize> = (0..parents.len()).collect();
            order.sort_by_key(|&k| parents[k].clone());
            let got = report_counts(&report, var);
            for (config, by_state) in table["counts"].as_object().unwrap() {
                let states: Vec<&str> = if config.is_empty() { vec![] } else { config.split(',').collect() };
                let key = order.iter().map(|&k| states[k]).collect::<Vec<_>>().join(",");
                let want: BTreeMap<String, u64> =
                    by_state.as_object().unwrap().iter().map(|(s, n)| (s.clone(), n.as_u64().unwrap())).collect();
                // A deterministic row (asia's `either`) is kept, not learned.
                let Some(g) = got.get(&key) else { continue };
                assert_eq!(g, &want, "{name}: {var} at {key}");
                compared += 1;
            }
        }
        assert!(compared > 10, "{name}: compared {compared} rows");
        // EM on the blanked data reaches at least pyAgrum's log-likelihood from the same start.
        let missing = root(&format!("tests/reference/em/{name}_missing.csv"));
        let (em, _) = learn(&bif, &[&missing], &["--tolerance", "1e-9", "--iterations", "500"], &format!("{name}_em"));
        let peer = json(Path::new(&root(&format!("tests/reference/em/{name}_pyagrum.json"))));
        let history: Vec<f64> = em["history"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let ours = *history.last().unwrap();
        let theirs = peer["log_likelihood"].as_f64().unwrap();
        assert!(ours >= theirs - 1e-6, "{name}: sortie {ours} < pyAgrum {theirs}");
        assert!((history[0] - peer["start_log_likelihood"].as_f64().unwrap()).abs() < 1e-3 * history[0].abs());
        assert!(history.windows(2).all(|w| w[1] >= w[0] - 1e-9), "{name}: the log-likelihood decreased");
        assert_eq!(em["decreased"].as_array().unwrap().len(), 0);
    }
}

fn load(rel: &str) -> sortie::model::Model {
    sortie::pipeline::load_model(&std::fs::read_to_string(root(rel)).unwrap()).unwrap().0
}

/// Samples `flights` x `slices` fully labelled slices of `world`.
fn labelled(world: &sortie::model::Network, flights: usize, slices: usize, seed: u64) -> Data {
    let mut data = Data::new(world);
    for f in 0..flights {
        let mut s = Sampler::new(world, seed * 1000 + f as u64);
        let mut evidence = Vec::new();
        for _ in 0..slices {
            evidence.extend(s.next_slice().iter().map(|&x| Some(x as u16)));
        }
        data.flights.push(Flight { file: 0, rows: vec![0; slices], evidence });
    }
    data.has_column.iter_mut().for_each(|c| *c = true);
    data
}

/// The largest error of a learned table against the world's (over rows some slice used),
/// and the share of entries whose 95% interval holds the world's value.
fn score(world: &sortie::model::Network, learned: &em::Learned) -> (f64, usize, usize) {
    let (w, _, inside, total) = score_rows(world, learned);
    (w, inside, total)
}

/// The count-weighted RMS error of the learned rows, sqrt(sum n_r err_r^2 / sum n_r) over
/// entries: each row's error shrinks as 1/sqrt(n_r), so this shrinks as 1/sqrt(n) whatever
/// the rows' shares of the data, where the largest error waits for the rarest row.
fn weighted_rms(world: &sortie::model::Network, learned: &em::Learned) -> f64 {
    let (mut sum, mut weight) = (0.0, 0.0);
    for row in &learned.rows {
        let table = if row.table.initial { &world.initial[row.table.var] } else { &world.cpt[row.table.var] };
        let truth = &table.as_ref().unwrap().rows[row.row].probs;
        let n = row.count();
        for (p, t) in row.probs.iter().zip(truth) {
            sum += n * (p - sortie::model::num::to_f64(t)).powi(2);
            weight += n;
        }
    }
    (sum / weight.max(1.0)).sqrt()
}

/// As `score`, with the row of the largest error.
fn score_rows(world: &sortie::model::Network, learned: &em::Learned) -> (f64, String, usize, usize) {
    let (mut worst, mut at, mut inside, mut total) = (0.0f64, String::new(), 0, 0);
    for row in &learned.rows {
        let table = if row.table.initial { &world.initial[row.table.var] } else { &world.cpt[row.table.var] };
        let truth: Vec<f64> =
            table.as_ref().unwrap().rows[row.row].probs.iter().map(sortie::model::num::to_f64).collect();
        let err = row.probs.iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if row.count() > 0.0 && err > worst {
            worst = err;
            at = sortie::obligations::region::row_name(world, (row.table, row.row));
        }
        for (&(lo, hi), &p) in interval(row, Prior::None).iter().zip(&truth) {
            total += 1;
            inside += usize::from(lo <= p && p <= hi);
        }
    }
    (worst, at, inside, total)
}

#[test]
fn labelled_intervals_cover_the_world_at_their_nominal_rate() {
    let spec = load("spec/uav_case_study.mission").dbn;
    let world = load("spec/worlds/learning_world.mission").dbn;
    let (mut inside, mut total) = (0, 0);
    for seed in 0..50 {
        let data = labelled(&world, 1, 1000, seed);
        let learned = em::learn(&spec, &data, &Options::default()).unwrap();
        assert!(learned.rows.iter().all(|r| r.method == em::Method::Counted));
        let (_, i, t) = score(&world, &learned);
        inside += i;
        total += t;
    }
    let rate = inside as f64 / total as f64;
    assert!((0.90..=0.99).contains(&rate), "95% intervals cover the truth in {rate:.3} of {total} entries");
    // Four times the data, half the error (the count-weighted RMS, median of 11 runs).
    let rms = |slices: usize| {
        let mut r: Vec<f64> = (0..11)
            .map(|seed| {
                let data = labelled(&world, slices / 100, 100, 100 + seed);
                weighted_rms(&world, &em::learn(&spec, &data, &Options::default()).unwrap())
            })
            .collect();
        r.sort_by(f64::total_cmp);
        r[5]
    };
    let ratio = rms(4000) / rms(1000);
    assert!((0.35..=0.7).contains(&ratio), "the error shrank by {ratio:.3} for 4x the data");
}

/// The recovery table of BENCHMARKS.md: `cargo test --release --test learning -- --ignored
/// --nocapture recovery_table`. Flights of 100 slices, so the `initial` tables learn too;
/// labelled columns are medians over 50 seeded repetitions, EM one run (seed 99).
#[test]
#[ignore]
fn recovery_table() {
    let spec = load("spec/uav_case_study.mission").dbn;
    let world = load("spec/worlds/learning_world.mission").dbn;
    let observed = spec.observed();
    println!(
        "| slices | labelled: largest error | labelled: weighted RMS error | labelled: 95% coverage | EM: largest error, row | EM: weighted RMS error |"
    );
    println!("|---:|---:|---:|---:|---|---:|");
    let mut previous = f64::INFINITY;
    for n in [1_000usize, 10_000, 100_000] {
        let (mut worst, mut rms, mut inside, mut total) = (Vec::new(), Vec::new(), 0, 0);
        for seed in 0..50 {
            let data = labelled(&world, n / 100, 100, seed);
            let learned = em::learn(&spec, &data, &Options::default()).unwrap();
            let (w, i, t) = score(&world, &learned);
            worst.push(w);
            rms.push(weighted_rms(&world, &learned));
            inside += i;
            total += t;
        }
        worst.sort_by(f64::total_cmp);
        rms.sort_by(f64::total_cmp);
        // Ten times the data: about 1/sqrt(10) = 0.32 of the error.
        assert!(rms[25] < 0.5 * previous, "{n} slices: {} after {previous}", rms[25]);
        previous = rms[25];
        // EM from the observed columns alone (hidden variables blanked), from the spec's tables.
        let mut data = labelled(&world, n / 100, 100, 99);
        for flight in &mut data.flights {
            for slice in flight.evidence.chunks_mut(spec.vars.len()) {
                for (v, e) in slice.iter_mut().enumerate() {
                    if !observed.contains(&v) {
                        *e = None;
                    }
                }
            }
        }
        let opts = Options { iterations: 100, tolerance: 1e-4, threads: 2, ..Options::default() };
        let em = em::learn(&spec, &data, &opts).unwrap();
        let (em_worst, at, _, _) = score_rows(&world, &em);
        println!(
            "| {n} | {:.4} | {:.4} | {:.3} | {em_worst:.4}, {at} | {:.4} ({} iterations) |",
            worst[25],
            rms[25],
            inside as f64 / total as f64,
            weighted_rms(&world, &em),
            em.history.len() - 1
        );
    }
}

/// A data file's error, rendered: (stderr, status).
fn learn_error(data: &str, name: &str) -> String {
    let path = scratch(name, data);
    let out = scratch(&format!("{name}.mission"), "");
    let o = sortie(&[
        "learn",
        "spec/examples/minimal.mission",
        "--data",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_data_gets_located_errors() {
    let cases: &[(&str, &str, &[&str])] = &[
        ("unknown_state.csv", "t,hm_alarm\n0,off\n1,maybe\n", &[":3:3", "`maybe` is not a state of `hm_alarm`"]),
        ("wrong_cells.csv", "t,hm_alarm\n0,off,on\n", &[":2:1", "3 cells, the header has 2"]),
        ("unknown_var.csv", "t,altitude\n0,high\n", &[":1:3", "unknown variable `altitude`"]),
        (
            "not_monotone.csv",
            "t,hm_alarm\n0,off\n1,off\n3,off\n",
            &[":4:1", "expected t = 2 (or 0 to start the next flight)"],
        ),
        ("no_rows.csv", "t,hm_alarm\n", &["no_rows.csv:1:", "a header but no slices"]),
        ("empty.csv", "", &["empty.csv:1:1", "the trace is empty"]),
        // The alarm sounds while health is labelled ok: the spec's HM raises no false alarm.
        // (Health is unlabelled at t = 0, so its tables are learned by EM, whose first
        // E-step meets the impossible slice.)
        (
            "impossible.csv",
            "t,health,hm_alarm\n0,,off\n1,ok,on\n2,ok,off\n",
            &["impossible.csv:3:1", "slice t = 1", "probability 0 under the spec's tables"],
        ),
    ];
    for (name, data, wants) in cases {
        let err = learn_error(data, name);
        for want in *wants {
            assert!(err.contains(want), "{name}: expected `{want}` in\n{err}");
        }
        assert!(!err.contains("NaN") && !err.contains("panicked"), "{name}: {err}");
    }
}

#[test]
fn a_labelled_flight_through_a_structural_zero_needs_a_prior() {
    // Fully labelled, so `health` is counted: the spec's `failed: {failed 1}` row meets a
    // recovery. Without a prior that is a located error; with one, the row is learned.
    let data = "t,health,hm_alarm,scenario\n0,ok,off,S0\n1,failed,on,Su\n2,ok,off,S0\n3,ok,off,S0\n";
    let err = learn_error(data, "zero.csv");
    assert!(err.contains("zero.csv:4:1") && err.contains("structural zero"), "{err}");
    assert!(err.contains("minimal.mission:") && err.contains("--prior dirichlet=1"), "{err}");
    let path = scratch("zero_prior.csv", data);
    let (report, text) =
        learn("spec/examples/minimal.mission", &[path.to_str().unwrap()], &["--prior", "dirichlet=1"], "zero_prior");
    let failed = report["tables"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["variable"] == "health" && t["parents"]["health[t-1]"] == "failed")
        .expect("the failed row is learned");
    assert_eq!(failed["contradicted"], serde_json::json!(["ok"]));
    assert!(failed["distribution"]["ok"].as_f64().unwrap() > 0.0);
    assert!(text.contains("failed: ok "), "{text}");
}

/// The data errors a flight log meets only while learning (an impossible slice, L0001; a
/// labelled slice through a structural zero, L0002), rendered as in their golden files.
#[test]
fn learning_data_errors_match_their_golden_files() {
    for case in ["impossible", "structural_zero"] {
        let data = format!("tests/learning/err/{case}.csv");
        let out = scratch(&format!("{case}_learned.mission"), "");
        let o = sortie(&["learn", "spec/examples/minimal.mission", "--data", &data, "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{case}");
        golden(&format!("tests/learning/err/{case}.expect"), &String::from_utf8_lossy(&o.stderr));
    }
}

/// Compares `text` with a golden file (`UPDATE_EXPECT=1 cargo test --test learning` rewrites it).
fn golden(rel: &str, text: &str) {
    let path = root(rel);
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&path, text).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(want == text, "{rel} is stale: run `UPDATE_EXPECT=1 cargo test --test learning`\n--- got\n{text}");
}

/// Replaces what varies between runs in `check`'s text: the scratch path and timings.
fn stable(text: &str, path: &str) -> String {
    let text = text.replace(path, "LEARNED");
    let mut out = String::new();
    for line in text.lines() {
        // `[exact 0.1 ms, size 3, ...]`: the milliseconds vary.
        let line = match (line.find(" ms, size"), line.rfind('[')) {
            (Some(ms), Some(open)) if open < ms => {
                let engine_end = line[open..].find(' ').map_or(open, |k| open + k);
                format!("{}[..]{}", &line[..engine_end], &line[ms + 3..])
            }
            _ => line.to_string(),
        };
        out.push_str(&line);
        out.push('\n');
    }
    out
}

#[test]
fn a_failure_row_learned_from_three_slices_is_refuted_over_its_region() {
    // 5000 healthy slices with 10 false alarms, then three failed ones: the failure row
    // (on 1, off 2) is learned from three slices and its interval reaches far below its
    // estimate, where an alarm no longer outweighs the false alarms.
    let (report, _) = learn(
        "tests/learning/false_alarms.mission",
        &["tests/learning/false_alarms.csv"],
        &["--fix", "health", "scenario"],
        "false_alarms",
    );
    let failed = report["tables"].as_array().unwrap().iter().find(|t| t["parents"]["health"] == "failed").unwrap();
    assert_eq!(failed["count"].as_f64(), Some(3.0));
    assert_eq!(failed["little_data"], true);
    let out_path = std::env::temp_dir().join(format!("sortie-test-{}", std::process::id()));
    let spec = out_path.join("false_alarms.mission");
    let rep = out_path.join("false_alarms.json");
    let (spec, rep) = (spec.to_str().unwrap(), rep.to_str().unwrap());
    let o = sortie(&["check", spec, "--uncertainty", rep]);
    assert_eq!(o.status.code(), Some(1), "a region refutation fails the check");
    let text = stable(&String::from_utf8_lossy(&o.stdout), spec);
    golden("tests/learning/false_alarms_check.expect", &text);
    assert!(text.contains("region: refuted") && text.contains("hm_alarm | health=failed (transition)"), "{text}");
    // JSON: a region verdict on every obligation; the witness names the changed row.
    let o = sortie(&["check", spec, "--uncertainty", rep, "--format", "json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let obligations = v["obligations"].as_array().unwrap();
    assert!(obligations.iter().all(|o| o["region"]["status"].is_string()));
    let su = obligations.iter().find(|o| o["id"] == "su_on_failure:dbn").unwrap();
    assert_eq!(su["status"], "proved");
    assert_eq!(su["region"]["status"], "refuted");
    assert_eq!(su["region"]["rows"], serde_json::json!(["hm_alarm | health=failed (transition)"]));
    let on = su["region"]["witness"]["rows"][0]["distribution"]["on"].as_str().unwrap().parse::<f64>().unwrap();
    let lo = failed["interval"]["on"][0].as_f64().unwrap();
    assert!(on >= lo - 1e-9 && on < 1.0 / 3.0, "the refuting entry {on} lies in the interval from {lo}");
    // JUnit: the region verdict is a test case of its own.
    let o = sortie(&["check", spec, "--uncertainty", rep, "--format", "junit"]);
    let xml = String::from_utf8_lossy(&o.stdout);
    assert!(xml.contains("name=\"su_on_failure:dbn (region)\""), "{xml}");
    // A report of another spec is refused.
    let o = sortie(&["check", "spec/examples/minimal.mission", "--uncertainty", rep]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("in the report but"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_learned_case_study_gets_region_verdicts() {
    // Flight logs from a world whose tables differ from the spec's, fully labelled.
    let labels = scratch("world_labels.csv", "");
    let o = sortie(&[
        "trace",
        "spec/worlds/learning_world.mission",
        "--slices",
        "3000",
        "--seed",
        "5",
        "--truth",
        labels.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let (report, text) =
        learn("spec/uav_case_study.mission", &[labels.to_str().unwrap()], &["--prior", "dirichlet=1"], "case_learned");
    assert!(report["tables"].as_array().unwrap().len() > 30);
    assert!(text.contains("// learned from"));
    let dir = std::env::temp_dir().join(format!("sortie-test-{}", std::process::id()));
    let spec = dir.join("case_learned.mission");
    let rep = dir.join("case_learned.json");
    let o = sortie(&["check", spec.to_str().unwrap(), "--uncertainty", rep.to_str().unwrap(), "--format", "json"]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let obligations = v["obligations"].as_array().unwrap();
    assert!(obligations.len() > 20);
    for o in obligations {
        let status = o["region"]["status"].as_str().unwrap_or_else(|| panic!("{} has no region verdict", o["id"]));
        assert!(["proved", "refuted", "unknown"].contains(&status));
        // A refutation at the estimate is one over the region; a region proof needs a point proof.
        if o["status"] == "refuted" {
            assert_eq!(status, "refuted");
        }
        if status == "proved" {
            assert_eq!(o["status"], "proved", "{}", o["id"]);
        }
    }
    let su = obligations.iter().find(|o| o["id"] == "su_on_failure:dbn").unwrap();
    assert_eq!(su["region"]["status"], "proved", "{}", su["region"]);
}

#[test]
fn smooth_prints_every_slice_in_each_format_and_plots() {
    let spec = "spec/uav_case_study.mission";
    let trace = "spec/traces/case_study.csv";
    let o = sortie(&["smooth", spec, "--trace", trace, "--format", "json", "--viterbi"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let flight = &v["flights"][0];
    let slices = flight["slices"].as_array().unwrap();
    let rows = std::fs::read_to_string(root(trace)).unwrap().lines().count() - 1;
    assert_eq!(slices.len(), rows);
    for s in slices {
        for (var, m) in s["marginals"].as_object().unwrap() {
            let sum: f64 = m.as_object().unwrap().values().map(|p| p.as_f64().unwrap()).sum();
            assert!((sum - 1.0).abs() < 1e-9, "{var} at t={}: {sum}", s["t"]);
        }
        assert!(s["most_probable"]["health"].is_string());
    }
    assert_eq!(flight["memory"], "stored");
    assert!(flight["most_probable_log_probability"].as_f64().unwrap() <= flight["log_likelihood"].as_f64().unwrap());
    // The last slice's smoothed posterior is `run`'s filtered one.
    let run = sortie(&["run", spec, "--trace", trace, "--format", "json"]);
    let run: Value = serde_json::from_slice(&run.stdout).unwrap();
    let last = run["steps"].as_array().unwrap().last().unwrap();
    let posterior = last["posterior"].as_object().unwrap();
    assert_eq!(posterior.len(), 8);
    for (state, p) in posterior {
        let q = slices.last().unwrap()["marginals"]["scenario"][state].as_f64().unwrap();
        assert!((p.as_f64().unwrap() - q).abs() < 1e-9, "{state}");
    }
    let o = sortie(&["smooth", spec, "--trace", trace, "--format", "csv"]);
    let csv = String::from_utf8_lossy(&o.stdout);
    assert!(csv.starts_with("flight,t,variable,state,probability\n0,0,health,ok,"), "{csv}");
    let plot = scratch("smoothed.svg", "");
    let o = sortie(&["smooth", spec, "--trace", trace, "--plot", plot.to_str().unwrap()]);
    assert!(o.status.success());
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("<svg") && svg.contains("P(scenario | evidence)"), "{}", &svg[..200.min(svg.len())]);
}

#[test]
fn learn_smooth_and_check_refuse_bad_arguments() {
    let spec = "spec/examples/minimal.mission";
    let data = scratch("args.csv", "t,health,hm_alarm\n0,ok,off\n1,ok,off\n2,failed,on\n");
    let data = data.to_str().unwrap();
    let out = scratch("args_out.mission", "");
    let out = out.to_str().unwrap();
    let refused = |args: &[&str], want: &str| {
        let o = sortie(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected `{want}` in\n{err}");
    };
    for (prior, want) in [
        ("dirichlet=-1", "at least 0"),
        ("dirichlet=inf", "finite"),
        ("dirichlet=NaN", "finite"),
        ("bdeu=x", "must be a number"),
        ("laplace", "expected `none`, `dirichlet=A` or `bdeu=ESS`"),
    ] {
        refused(&["learn", spec, "--data", data, "-o", out, "--prior", prior], want);
    }
    for tol in ["-1", "NaN", "inf"] {
        refused(&["learn", spec, "--data", data, "-o", out, &format!("--tolerance={tol}")], "--tolerance");
    }
    refused(&["learn", spec, "--data", data, "-o", out, "--iterations=-3"], "--iterations");
    refused(&["learn", spec, "--data", data, "-o", out, "--fix", "altitude"], "--fix altitude: no such variable");
    refused(&["learn", spec, "--data", data, "-o", spec], "is the input");
    refused(&["learn", spec, "--data", data, "-o", data], "is the input");
    refused(&["learn", spec, "--data", data, "-o", out, "--report", out], "");
    refused(&["smooth", spec, "--trace", data, "--plot", "x.txt"], "must end in .svg or .png");
    let svg_trace = scratch("args_trace.svg", &std::fs::read_to_string(data).unwrap());
    let svg_trace = svg_trace.to_str().unwrap();
    refused(&["smooth", spec, "--trace", svg_trace, "--plot", svg_trace], "is the input");
    refused(&["smooth", spec, "--trace", data, "--variable", "altitude"], "--variable altitude");
    refused(&["trace", spec, "--slices", "3", "-o", spec], "is the input");
    refused(&["check", spec, "--uncertainty", data], "not a JSON report");
    refused(&["check", spec, "--uncertainty", "tests/reference/hmm/hmmlearn.json"], "no `tables` array");
    // --fix keeps a table as written; bdeu=4 on two one-parent rows of two states is one
    // pseudo-count per entry: (n + 1) / (N + 2).
    let (report, text) = learn(spec, &[data], &["--fix", "health", "--prior", "bdeu=4"], "args_bdeu");
    let tables = report["tables"].as_array().unwrap();
    assert!(tables.iter().all(|t| t["variable"] != "health"), "{tables:?}");
    assert!(text.contains("ok: ok 0.995 failed 0.005"), "{text}");
    let failed = tables.iter().find(|t| t["variable"] == "hm_alarm" && t["parents"]["health"] == "failed").unwrap();
    assert_abs_diff_eq!(failed["distribution"]["on"].as_f64().unwrap(), 2.0 / 3.0, epsilon = 1e-12);
}
