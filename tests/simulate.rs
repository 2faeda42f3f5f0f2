//! `sortie simulate` against closed-form statistics, thread-count and shard invariance, and
//! its refusals.

mod common;

use common::{scratch, sortie};
use serde_json::Value;
use sortie::engine::simulate::{Runner, Study, fly_parallel, proportion};
use sortie::model::SpanTable;

const HMM: &str = "tests/simulate/hmm.mission";

fn hmm() -> sortie::model::Model {
    let src = std::fs::read_to_string(format!("{}/{HMM}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    sortie::pipeline::load_model(&src).unwrap().0
}

/// The HMM's scenario follows the alarm, so the emergency is decided exactly when the alarm
/// rings: before a failure at the false-alarm rate a = 0.03 a slice, and after one with a
/// latency L that is geometric, P(L = k) = m^k (1 - m) with the miss rate m = 0.3 (mean
/// m / (1 - m) = 0.4286). The reported figures' 95% intervals hold the analytic values.
#[test]
fn the_latency_and_false_emergency_rate_match_the_closed_form() {
    let model = hmm();
    let failure = Some((0, 1)); // health = failed
    let study = Study { spec: &model, world: &model, slices: 200, seed: 7, missing: 0.0, failure };
    let runner = Runner::new(&study, &SpanTable::default()).unwrap();
    let s = fly_parallel(&runner, 0..20_000, 2).unwrap();
    let (a, m) = (0.03, 0.3);
    let (p, lo, hi) = proportion(s.false_emergency, s.healthy_slices);
    assert!(lo <= a && a <= hi, "false emergency rate {p} [{lo}, {hi}] against {a}");
    let (mean, half) = s.latency_mean().unwrap();
    let expected = m / (1.0 - m);
    assert!((mean - expected).abs() <= half, "latency {mean} +/- {half} against {expected}");
    let answered: u64 = s.latency.iter().sum();
    for k in 0..3 {
        let (p, lo, hi) = proportion(s.latency[k], answered);
        let want = m.powi(k as i32) * (1.0 - m);
        assert!(lo <= want && want <= hi, "P(L = {k}) = {p} [{lo}, {hi}] against {want}");
    }
    // The failure time is geometric with p = 0.05 from slice 1: almost every mission fails
    // within 200 slices, and none is left unanswered for long.
    assert!(s.failures >= 19_990, "{}", s.failures);
    assert!(s.never <= 2, "{}", s.never);
}

/// A scenario that follows an iid sensor (on with p = 0.3) switches on 2p(1 - p) of the
/// slices after the first, and loads its fabric task on the p(1 - p) that switch to it; the
/// per-mission means' 95% intervals hold those values, and those of the same flights with
/// S1 held for two slices (`dwell 2`).
#[test]
fn switches_and_loads_per_mission_match_the_closed_form() {
    let src = std::fs::read_to_string("tests/simulate/switching.mission").unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let study = Study { spec: &model, world: &model, slices: 50, seed: 11, missing: 0.0, failure: None };
    let runner = Runner::new(&study, &SpanTable::default()).unwrap();
    let s = fly_parallel(&runner, 0..4000, 2).unwrap();
    let p = 0.3f64;
    for (what, (mean, half), want) in [
        ("switches", s.per_mission(s.switches, s.switches_sq), 49.0 * 2.0 * p * (1.0 - p)),
        ("loads", s.per_mission(s.loads, s.loads_sq), 49.0 * p * (1.0 - p)),
    ] {
        assert!((mean - want).abs() <= half && half < 0.05 * want, "{what}: {mean} +/- {half} against {want}");
    }
    let held = src.replace("  priority 2\n", "  priority 2\n  dwell 2\n");
    let held = sortie::pipeline::load_model(&held).unwrap().0;
    let study = Study { spec: &held, ..study };
    let h = fly_parallel(&Runner::new(&study, &SpanTable::default()).unwrap(), 0..4000, 2).unwrap();
    // S1 (dwell 2) is flown at t exactly when `seen` is on at t and at t - 1 (or t = 0, where
    // nothing is held): f_t = x_t & x_t-1. It switches at t = 1 when x0 & !x1, and at t >= 2
    // when x_t-1 & (x_t != x_t-2); it loads when x_t & x_t-1 & !x_t-2.
    for (what, (mean, half), want) in [
        ("held switches", h.per_mission(h.switches, h.switches_sq), p * (1.0 - p) + 48.0 * 2.0 * p * p * (1.0 - p)),
        ("held loads", h.per_mission(h.loads, h.loads_sq), 48.0 * p * p * (1.0 - p)),
    ] {
        assert!((mean - want).abs() <= half && half < 0.05 * want, "{what}: {mean} +/- {half} against {want}");
    }
}

/// With `watcher` and `tracker` taking turns in one region (watcher's at take-off), each
/// switch between S0 and S1 loads a bitstream, and so does slice 0 when it flies S1:
/// p + 49 x 2p(1 - p) reconfigurations per mission, each 1 MB through a 100 MB/s port (10 ms).
#[test]
fn reconfigurations_per_mission_match_the_closed_form() {
    let src = std::fs::read_to_string("tests/simulate/switching.mission").unwrap();
    let with_regions = src
        .replace("  deadline 1000 ms\n", "  deadline 1000 ms\n  config_port 100 MB/s\n")
        .replace("signal health_monitor", "region rp0 {\n  lut 2000\n}\n\nsignal health_monitor")
        .replace(
            "task watcher {\n  sw {\n    latency 20 ms\n  }",
            "task watcher {\n  hw {\n    latency 20 ms\n    lut 1000\n    bitstream 1 MB\n    region rp0\n  }",
        )
        .replace(
            "    latency 5 ms\n    lut 1000\n",
            "    latency 5 ms\n    lut 1000\n    bitstream 1 MB\n    region rp0\n",
        );
    assert_eq!(with_regions.matches("region rp0\n").count(), 2, "{with_regions}");
    let model = sortie::pipeline::load_model(&with_regions).unwrap().0;
    let study = Study { spec: &model, world: &model, slices: 50, seed: 11, missing: 0.0, failure: None };
    let s = fly_parallel(&Runner::new(&study, &SpanTable::default()).unwrap(), 0..4000, 2).unwrap();
    let p = 0.3f64;
    let want = p + 49.0 * 2.0 * p * (1.0 - p);
    let (mean, half) = s.per_mission(s.reconfigurations, s.reconfigurations_sq);
    assert!((mean - want).abs() <= half && half < 0.05 * want, "reconfigurations: {mean} +/- {half} against {want}");
    assert_eq!(s.load_us, 10_000 * s.reconfigurations, "every load takes 10 ms");
    // Every switch loads, and at most one more load per mission (slice 0).
    assert!(s.reconfigurations >= s.switches && s.reconfigurations - s.switches <= s.missions);
}

/// The same seed gives the same counts on 1 and 2 threads, and two halves merge to the whole.
#[test]
fn the_summary_does_not_depend_on_threads_or_shards() {
    let model = common::case_study();
    let failure = model.dbn.vars.iter().position(|v| v.name == "health").map(|v| (v, 1));
    let study = Study { spec: &model, world: &model, slices: 40, seed: 3, missing: 0.1, failure };
    let runner = Runner::new(&study, &SpanTable::default()).unwrap();
    let one = fly_parallel(&runner, 0..300, 1).unwrap();
    let two = fly_parallel(&runner, 0..300, 2).unwrap();
    assert_eq!(one.to_json().to_string(), two.to_json().to_string());
    let mut halves = fly_parallel(&runner, 0..113, 2).unwrap();
    halves.merge(&fly_parallel(&runner, 113..300, 1).unwrap());
    assert_eq!(halves, one);
    assert_eq!(one.missions, 300);
    assert_eq!(one.slices, 300 * 40);
}

/// Through the binary: `--shard K/N --format json` parts, `--merge`d, report what the whole
/// run reports, byte for byte.
#[test]
fn merged_shards_report_the_whole_run() {
    let args = ["simulate", HMM, "--missions", "500", "--slices", "30", "--seed", "5", "--failure", "health=failed"];
    let run = |extra: &[&str]| -> String {
        let mut all = args.to_vec();
        all.extend(extra);
        let out = sortie(&all);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    let whole: Value = serde_json::from_str(&run(&["--format", "json", "--threads", "1"])).unwrap();
    let parts: Vec<String> = (1..=3)
        .map(|k| {
            let text = run(&["--format", "json", "--shard", &format!("{k}/3")]);
            scratch(&format!("shard{k}.json"), &text).display().to_string()
        })
        .collect();
    let mut merge = vec!["simulate", "--merge"];
    merge.extend(parts.iter().map(String::as_str));
    merge.extend(["--format", "json"]);
    let out = sortie(&merge);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let merged: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(merged["summary"], whole["summary"]);
    assert_eq!(merged["figures"], whole["figures"]);
    assert_eq!(merged["study"]["range"], serde_json::json!([0, 500]));
}

/// A world that differs from the spec where a study needs them alike (S0001), rendered as
/// in its golden file (`UPDATE_EXPECT=1 cargo test --test simulate` rewrites it).
#[test]
fn a_mismatched_world_matches_its_golden_file() {
    let world = "tests/simulate/err/world_states.mission";
    let out = sortie(&["simulate", HMM, "--truth", world, "--missions", "2"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    let expect = format!("{}/tests/simulate/err/world_states.expect", env!("CARGO_MANIFEST_DIR"));
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&expect, err.as_bytes()).unwrap();
    }
    assert_eq!(std::fs::read_to_string(&expect).unwrap_or_default(), err, "(UPDATE_EXPECT=1 rewrites it)");
}

#[test]
fn a_world_that_observes_otherwise_is_a_located_error_and_sizes_are_bounded() {
    let src = std::fs::read_to_string(format!("{}/{HMM}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let world = scratch("world_states.mission", &src.replace("off", "quiet"));
    let out = sortie(&["simulate", HMM, "--truth", world.to_str().unwrap(), "--missions", "2"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("`hm_alarm` has states {quiet, on} in the world but {off, on} in the spec"), "{err}");
    assert!(err.contains("world_states.mission:"), "{err}");
    let hidden = scratch(
        "world_hidden.mission",
        &src.replace("sensor hm_alarm {off, on} reads health_monitor", "chance hm_alarm {off, on}")
            .replace("failure hm_alarm = on", ""),
    );
    let out = sortie(&["simulate", HMM, "--truth", hidden.to_str().unwrap(), "--missions", "2"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("observed in the spec but hidden in the world"), "{out:?}");
    let out = sortie(&["simulate", HMM, "--slices", "2000000", "--missions", "1"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("more than the summary holds"), "{out:?}");
    let out = sortie(&["simulate", HMM, "--missions", "2000000000000"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("more than the counters hold"), "{out:?}");
    let out = sortie(&["simulate", HMM, "--shard", "4/3"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("K must be 1 to N"), "{out:?}");
    for (args, says) in [
        (vec!["--missing", "1.5"], "--missing must be a probability"),
        (vec!["--missing", "NaN"], "--missing must be a probability"),
        (vec!["--threads", "100000"], "--threads must be 0 (every core) to 1024"),
        (vec!["--failure", "health"], "--failure is VAR=STATE"),
        (vec!["--failure", "health=broken"], "`broken` is not a state of `health`"),
        (vec!["--plot", HMM], "must end in .svg or .png"),
    ] {
        let mut all = vec!["simulate", HMM, "--missions", "2"];
        all.extend(&args);
        let out = sortie(&all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(says), "{args:?}: {err}");
    }
    let not_a_summary = scratch("not_a_summary.json", "{\"study\": {}}");
    let out = sortie(&["simulate", "--merge", not_a_summary.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a `simulate --format json` summary"), "{out:?}");
}

/// `--plot` draws the confusion matrix and the latency histogram (SVG here); `trace
/// --truth` writes the hidden state beside the evidence, and without missing cells the
/// evidence is the truth's observed columns.
#[test]
fn the_plot_is_drawn_and_the_trace_truth_matches_its_evidence() {
    let dir = common::scratch_dir("simulate-plot");
    let svg = dir.join("sim.svg");
    let out = sortie(&["simulate", HMM, "--missions", "50", "--slices", "20", "--plot", svg.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") && text.contains("P(decided | true)") && text.contains("latency"),
        "{}",
        &text[..200]
    );
    let out = sortie(&["simulate", HMM, "--plot", dir.join("sim.txt").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "a plot must be .svg or .png");
    let truth = dir.join("truth.csv");
    let out = sortie(&["trace", HMM, "--slices", "40", "--seed", "9", "--truth", truth.to_str().unwrap()]);
    assert!(out.status.success());
    let evidence = String::from_utf8(out.stdout).unwrap();
    let hidden = std::fs::read_to_string(&truth).unwrap();
    assert_eq!(hidden.lines().next(), Some("t,health,hm_alarm,scenario"));
    for (e, h) in evidence.lines().skip(1).zip(hidden.lines().skip(1)) {
        let (e, h): (Vec<&str>, Vec<&str>) = (e.split(',').collect(), h.split(',').collect());
        assert_eq!((e[0], e[1]), (h[0], h[2]), "the alarm observed is the alarm sampled");
    }
    assert_eq!(hidden.lines().count(), 41);
}
