//! A detector of one's own: a task without a vision kind whose sensor thresholds its own
//! measure. `check`, `run` and `build` need no measure and accept it; `fly` and a timeline take
//! the sensor's state from outside; a kind that has no measure is still refused (E0118).

mod common;

use common::{scratch, sortie};
use serde_json::Value;

const SPEC: &str = "spec/examples/thermal_detection.mission";

fn ok(o: &std::process::Output) -> String {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn decisions(json: &str) -> Vec<String> {
    let v: Value = serde_json::from_str(json).unwrap();
    v["steps"].as_array().unwrap().iter().map(|s| s["decision"].as_str().unwrap().to_string()).collect()
}

#[test]
fn check_run_and_build_accept_a_sensor_on_a_task_of_ones_own() {
    ok(&sortie(&["check", SPEC, "--quiet"]));
    let bin = std::env::temp_dir().join(format!("sortie-own-{}.bin", std::process::id()));
    ok(&sortie(&["build", SPEC, "-o", bin.to_str().unwrap()]));
    let trace = scratch("warm.csv", "t,warm,hm_alarm\n0,no,off\n1,yes,off\n2,yes,off\n3,yes,off\n4,no,off\n");
    let d = decisions(&ok(&sortie(&["run", SPEC, "--trace", trace.to_str().unwrap(), "--format", "json"])));
    assert_eq!(d, ["S0", "S0", "S1", "S1", "S0"]);
}

#[test]
fn fly_takes_the_sensor_from_the_sources_and_says_when_they_lack_it() {
    let trace = scratch("warm_sources.csv", "t,warm,hm_alarm\n0,no,off\n1,yes,off\n2,yes,off\n3,yes,off\n4,no,off\n");
    let o = sortie(&["fly", SPEC, "--sources", trace.to_str().unwrap(), "--format", "json"]);
    let flown = decisions(&ok(&o));
    let run = decisions(&ok(&sortie(&["run", SPEC, "--trace", trace.to_str().unwrap(), "--format", "json"])));
    assert_eq!(flown, run, "the sources' sensor states are the evidence `run` reads");
    assert!(String::from_utf8_lossy(&o.stderr).is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    let alarms = scratch("alarm_only.csv", "t,hm_alarm\n0,off\n1,off\n");
    let o = sortie(&["fly", SPEC, "--sources", alarms.to_str().unwrap()]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("`warm` reads thermal_detection(thermal), a task without a vision kind"), "{err}");
    assert!(!err.contains("--camera thermal"), "a detector of one's own reads no frames: {err}");
}

#[test]
fn a_timeline_may_observe_the_sensor_of_a_task_of_ones_own() {
    let timeline = scratch("warm_timeline.csv", "start,end,event,what\n0,5,flight,\n2,4,observe,warm=yes\n");
    let out = std::env::temp_dir().join(format!("sortie-own-synth-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let args = ["vision", "synth", "--mission", SPEC, "--timeline", timeline.to_str().unwrap()];
    ok(&sortie(&[&args[..], &["--out", out.to_str().unwrap(), "--width", "64", "--height", "48"]].concat()));
    let sources = std::fs::read_to_string(out.join("sources.csv")).unwrap();
    let warm: Vec<&str> = sources.lines().skip(1).map(|l| l.split(',').nth(1).unwrap_or("")).collect();
    assert!(sources.starts_with("t,"), "{sources}");
    assert!(sources.lines().next().unwrap().split(',').any(|c| c == "warm"), "{sources}");
    assert_eq!(warm.iter().filter(|s| **s == "yes").count(), 2, "{sources}");
}

#[test]
fn a_kind_without_a_measure_is_still_refused() {
    let src = std::fs::read_to_string(SPEC).unwrap();
    let bad = src.replace(
        "task thermal_detection \"hot blobs in the infrared image\" {",
        "task thermal_detection {\n  kind emergency_landing",
    );
    assert_ne!(bad, src);
    let path = scratch("measureless.mission", &bad);
    let o = sortie(&["check", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("error[E0118]"), "{}", String::from_utf8_lossy(&o.stderr));
}
