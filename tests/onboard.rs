//! `sortie onboard` against an autopilot played by pymavlink over UDP loopback
//! (tests/onboard/autopilot.py, in the venv `scripts/test.sh` makes): the case study flown on
//! telemetry, the landing commanded within a slice of the failing SYS_STATUS and stopped by
//! its ACK, retried and given up without one, only announced without `--command`; a
//! detector's measure by NAMED_VALUE_FLOAT and by `--measure udp:`; and the log replayed
//! through `run` to the same decisions.

mod common;

use serde_json::Value;
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

const SPEC: &str = "spec/uav_case_study.mission";
const THERMAL: &str = "spec/examples/thermal_detection.mission";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> PathBuf {
    let p = root().join("target/mavlink-venv/bin/python");
    assert!(
        p.exists(),
        "{} is missing: scripts/test.sh makes it (python3 -m venv; pip install pymavlink)",
        p.display()
    );
    p
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-onboard-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// The spec's bundle, built for one test (the tests run at once).
fn bundle(spec: &str, test: &str) -> PathBuf {
    let out = scratch(&format!("{test}.bin"));
    let o = common::sortie(&["build", spec, "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

fn onboard(bin: &Path, port: u16, extra: &[&str]) -> Child {
    let url = format!("udpin:127.0.0.1:{port}");
    Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["onboard", bin.to_str().unwrap(), "--mavlink", &url, "--slice-ms", "100"])
        .args(extra)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn autopilot(port: u16, name: &str, args: &[&str]) -> Value {
    let out = scratch(&format!("{name}.json"));
    let o = Command::new(python())
        .arg(root().join("tests/onboard/autopilot.py"))
        .args(["--port", &port.to_string(), "--out", out.to_str().unwrap()])
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "autopilot.py: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

fn finish(child: Child) -> String {
    let o: Output = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// The log's rows as (header -> cell) maps.
fn rows(log: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(log).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines.map(|l| header.iter().map(|h| h.to_string()).zip(l.split(',').map(str::to_string)).collect()).collect()
}

/// `run --trace LOG` on the same bundle decides what the flight decided, slice by slice.
fn assert_replays(bin: &Path, log: &Path) {
    let o = common::sortie(&["run", bin.to_str().unwrap(), "--trace", log.to_str().unwrap(), "--format", "json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let replayed: Vec<&str> = v["steps"].as_array().unwrap().iter().map(|s| s["decision"].as_str().unwrap()).collect();
    let flown: Vec<String> = rows(log).iter().map(|r| r["@scenario"].clone()).collect();
    assert_eq!(replayed, flown, "the log replays to the decisions flown");
}

fn commands(heard: &Value) -> Vec<(f64, u64, u64)> {
    heard["commands"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["t"].as_f64().unwrap(), c["command"].as_u64().unwrap(), c["confirmation"].as_u64().unwrap()))
        .collect()
}

#[test]
fn the_landing_goes_out_within_a_slice_of_the_failing_gyro_and_stops_on_its_ack() {
    let (bin, port, log) = (bundle(SPEC, "ack"), free_port(), scratch("ack.csv"));
    let child = onboard(&bin, port, &["--command", "--slices", "35", "--log", log.to_str().unwrap()]);
    let heard = autopilot(port, "ack", &["--duration", "3.6", "--fail-at", "1.5"]);
    let out = finish(child);
    let sent = commands(&heard);
    assert_eq!(sent.len(), 1, "one COMMAND_LONG, no resend after the ACK: {heard}");
    assert_eq!((sent[0].1, sent[0].2), (21, 0), "MAV_CMD_NAV_LAND, first transmission");
    let fail = heard["fail_sent_at"].as_f64().unwrap();
    let latency = sent[0].0 - fail;
    eprintln!("command latency: COMMAND_LONG heard {:.1} ms after the failing SYS_STATUS went out", latency * 1e3);
    assert!(latency < 0.2, "the landing {latency:.3} s after the failing SYS_STATUS");
    let rows = rows(&log);
    let first_alarm = rows.iter().position(|r| r["hm_alarm"] == "on").expect("the alarm is logged");
    assert!(rows[first_alarm]["@command"].contains("land sent (attempt 1)"), "{:?}", rows[first_alarm]);
    assert_eq!(rows[first_alarm]["@scenario"], "Su");
    assert!(rows[..first_alarm].iter().all(|r| r["hm_alarm"] != "on" && r["@scenario"] == "S0"));
    let accepted = rows.iter().position(|r| r["@command"].contains("land accepted")).expect("the ACK is logged");
    assert!(accepted > first_alarm && rows[accepted..].iter().all(|r| !r["@command"].contains("sent")));
    assert!(out.contains("1 transmission(s), 1 accepted, 0 refused, 0 failed"), "{out}");
    let texts: Vec<&str> = heard["statustext"].as_array().unwrap().iter().map(|t| t.as_str().unwrap()).collect();
    assert!(texts.contains(&"sortie: scenario Su (land)"), "{texts:?}");
    assert!(heard["named"]["scenario"].as_u64().unwrap() >= 20, "NAMED_VALUE_INT every slice: {heard}");
    assert!(heard["heartbeats"].as_u64().unwrap() >= 2, "sortie heartbeats as an onboard computer: {heard}");
    assert_replays(&bin, &log);
}

#[test]
fn a_missing_ack_is_resent_each_slice_then_logged_as_failed() {
    let (bin, port, log) = (bundle(SPEC, "noack"), free_port(), scratch("noack.csv"));
    let child = onboard(&bin, port, &["--command", "--slices", "30", "--retries", "2", "--log", log.to_str().unwrap()]);
    let heard = autopilot(port, "noack", &["--duration", "3.1", "--fail-at", "1.0", "--no-ack"]);
    let out = finish(child);
    let sent = commands(&heard);
    assert_eq!(sent.iter().map(|c| (c.1, c.2)).collect::<Vec<_>>(), [(21, 0), (21, 1), (21, 2)], "{heard}");
    assert!(sent.windows(2).all(|w| (0.05..0.2).contains(&(w[1].0 - w[0].0))), "a resend a slice: {sent:?}");
    let rows = rows(&log);
    assert!(rows.iter().any(|r| r["@command"] == "land failed: no COMMAND_ACK after 3 attempts"), "{rows:?}");
    assert!(out.contains("3 transmission(s), 0 accepted, 0 refused, 1 failed"), "{out}");
    assert_replays(&bin, &log);
}

#[test]
fn without_command_the_landing_is_announced_and_nothing_is_sent() {
    let (bin, port, log) = (bundle(SPEC, "dry"), free_port(), scratch("dry.csv"));
    let child = onboard(&bin, port, &["--slices", "25", "--log", log.to_str().unwrap()]);
    let heard = autopilot(port, "dry", &["--duration", "2.6", "--fail-at", "1.0"]);
    let out = finish(child);
    assert!(commands(&heard).is_empty(), "{heard}");
    let rows = rows(&log);
    assert!(rows.iter().any(|r| r["@command"] == "land not sent (no --command)" && r["@scenario"] == "Su"));
    assert!(out.contains("0 transmission(s)"), "{out}");
    // `learn` reads the log as flight data: the notes are skipped, the evidence counted.
    let learned = scratch("dry_learned.mission");
    let o = common::sortie(&["learn", SPEC, "--data", log.to_str().unwrap(), "-o", learned.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_detectors_measure_arrives_by_named_value_float_and_by_udp() {
    let bin = bundle(THERMAL, "thermal");
    // NAMED_VALUE_FLOAT "thermal" (the spec's `measure thermal_detection named "thermal"`).
    let (port, log) = (free_port(), scratch("thermal_named.csv"));
    let child = onboard(&bin, port, &["--slices", "20", "--log", log.to_str().unwrap()]);
    autopilot(port, "thermal", &["--duration", "2.1", "--value", "thermal=45.5"]);
    finish(child);
    let rows_named = rows(&log);
    assert!(rows_named[5..15].iter().all(|r| r["warm"] == "yes" && r["autopilot_link"] == "ok"), "{rows_named:?}");
    assert_eq!(rows_named.last().unwrap()["@scenario"], "S1", "a warm body found: circle it");
    assert_replays(&bin, &log);
    // `--measure thermal_detection=udp:PORT`: a line per value; 12 is below the `above 30`.
    let (port, mport, log) = (free_port(), free_port(), scratch("thermal_udp.csv"));
    let measure = format!("thermal_detection=udp:{mport}");
    let child = onboard(&bin, port, &["--slices", "20", "--measure", &measure, "--log", log.to_str().unwrap()]);
    let sender = std::thread::spawn(move || {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        for k in 0..40 {
            let _ = s.send_to(format!("12.{k}\nnot a number\n").as_bytes(), ("127.0.0.1", mport));
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    });
    autopilot(port, "thermal_udp", &["--duration", "2.1"]);
    sender.join().unwrap();
    let out = finish(child);
    assert!(out.contains("line(s) that were not a number, ignored"), "{out}");
    let rows_udp = rows(&log);
    assert!(rows_udp[5..15].iter().all(|r| r["warm"] == "no"), "{rows_udp:?}");
    assert_replays(&bin, &log);
}

#[test]
fn an_autopilot_that_stops_heartbeating_is_a_lost_link_after_three_slices() {
    let (bin, port, log) = (bundle(THERMAL, "lost"), free_port(), scratch("lost.csv"));
    let child = onboard(&bin, port, &["--slices", "40", "--log", log.to_str().unwrap()]);
    autopilot(port, "lost", &["--duration", "2.0"]);
    finish(child);
    let rows = rows(&log);
    assert!(rows[5..18].iter().all(|r| r["autopilot_link"] == "ok"), "{rows:?}");
    // The autopilot stops at 2.0 s (slice 20); three slices without a HEARTBEAT follow.
    let lost = rows.iter().position(|r| r["autopilot_link"] == "lost").expect("the link is lost");
    assert!((21..=24).contains(&lost), "lost at slice {lost}");
    assert_eq!(rows[lost]["@scenario"], "Su");
    assert!(rows[lost]["@command"].contains("land not sent"), "{:?}", rows[lost]);
}

/// Deadlines count from the start, so a late slice does not push the next ones: over 3,600
/// slices of 1 ms (a fast clock), the last slices begin within 1 ms of their schedule.
#[test]
fn the_slice_clock_does_not_drift_over_3600_slices() {
    let (bin, log) = (bundle(SPEC, "clock"), scratch("clock.csv"));
    let url = format!("udpin:127.0.0.1:{}", free_port());
    let o = common::sortie(&[
        "onboard",
        bin.to_str().unwrap(),
        "--mavlink",
        &url,
        "--slice-ms",
        "1",
        "--slices",
        "3600",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows(&log);
    assert_eq!(rows.len(), 3600);
    let mut late: Vec<u64> = rows[3500..].iter().map(|r| r["@late_us"].parse().unwrap()).collect();
    late.sort_unstable();
    let (median, worst) = (late[late.len() / 2], late[late.len() - 1]);
    eprintln!("clock: the last 100 of 3,600 slices began {median} us late (median), {worst} us at worst");
    assert!(median < 1000, "the schedule drifted: the last slices begin {median} us late (median)");
}

/// SIGTERM ends the flight after the slice in progress: the log's rows are whole, the
/// summary is printed and the exit is clean.
#[test]
fn sigterm_finishes_the_slice_and_the_log() {
    let (bin, port, log) = (bundle(SPEC, "sigterm"), free_port(), scratch("sigterm.csv"));
    let child = onboard(&bin, port, &["--log", log.to_str().unwrap()]);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let out = finish(child);
    let rows = rows(&log);
    assert!(rows.len() >= 5, "{} rows", rows.len());
    assert!(rows.iter().all(|r| r.len() == rows[0].len() && r["@scenario"] == "S0"), "{rows:?}");
    assert!(out.contains(&format!("onboard: {} slices", rows.len())), "{out}");
}

/// What a user can get wrong before the flight starts is a clear error, not a flight.
#[test]
fn bad_arguments_are_clear_errors() {
    let bin = bundle(SPEC, "bad_args");
    let b = bin.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["onboard", SPEC, "--mavlink", "udpin:127.0.0.1:0"], "onboard flies a mission bundle"),
        (&["onboard", b, "--mavlink", "mavlink://autopilot"], "is not a MAVLink connection"),
        (&["onboard", b, "--mavlink", "udpin:nowhere"], "expected HOST:PORT"),
        (&["onboard", b, "--mavlink", "udpin:127.0.0.1:0", "--measure", "motion_detection=udp:9"], "comes from frames"),
        (&["onboard", b, "--mavlink", "udpin:127.0.0.1:0", "--slice-ms", "0"], "--slice-ms must be"),
    ];
    for (args, said) in cases {
        let o = common::sortie(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(said), "{args:?}: {err}");
    }
}

/// The flight log never overwrites its bundle, and a measure is given once.
#[test]
fn the_log_is_not_written_over_the_bundle_and_a_measure_is_given_once() {
    let bin = bundle(THERMAL, "log_over");
    let b = bin.to_str().unwrap();
    let before = std::fs::read(&bin).unwrap();
    let o = common::sortie(&["onboard", b, "--mavlink", "udpin:127.0.0.1:0", "--log", b]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is the input"), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(&bin).unwrap(), before, "the bundle is untouched");
    let twice = ["--measure", "thermal_detection=udp:0", "--measure", "thermal_detection=udp:0"];
    let o = common::sortie(&[&["onboard", b, "--mavlink", "udpin:127.0.0.1:0"][..], &twice].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("given twice"), "{}", String::from_utf8_lossy(&o.stderr));
}
