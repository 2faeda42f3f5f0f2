//! A mission of `n` scenarios (n - 1 flown ones and the emergency one) for the scaling
//! tests and benchmarks of `check`: a cue sensor with one state per flown scenario says
//! which to fly, the health monitor's alarm says when to land.

/// The spec text.
pub fn mission(n: usize) -> String {
    assert!(n >= 2);
    let m = n - 1;
    let mut s = String::from(
        "mission many {\n  slice 1 s\n  horizon 10\n}\n\nplatform xc7z020 {\n  lut 53200\n  ff 106400\n  dsp 220\n  bram18 280\n  cpu_cores 2\n  clock 100 MHz\n  deadline 1000 ms\n}\n\nsignal health_monitor \"HM verdict\"\nsignal cue_signal\n\ntask motion_detection {\n  sw {\n    latency 78 ms\n  }\n}\n\ntask emergency_landing {\n  sw {\n    latency 10 ms\n  }\n}\n\n",
    );
    for k in 0..m {
        s += &format!("scenario S{k} {{\n  run motion_detection(front)\n  priority {}\n}}\n\n", k + 2);
    }
    s += "scenario Su {\n  run emergency_landing\n  priority 1\n  emergency\n}\n\n";
    let modes: Vec<String> = (0..m).map(|k| format!("m{k}")).collect();
    let scenarios: Vec<String> = (0..m).map(|k| format!("S{k}")).chain(["Su".to_string()]).collect();
    s += &format!(
        "network {{\n  chance health {{ok, failed}}\n  sensor mode {{{}}} reads cue_signal\n  sensor hm_alarm {{off, on}} reads health_monitor\n  decision scenario {{{}}}\n",
        modes.join(", "),
        scenarios.join(", ")
    );
    s += "  initial health { ok 0.99 failed 0.01 }\n  health | health[t-1] {\n    ok: ok 0.995 failed 0.005\n    failed: {failed 1}\n  }\n";
    // A uniform cue in millionths, the remainder on the first state, so rows sum exactly.
    let base = 1_000_000 / m;
    let first = 1_000_000 - base * (m - 1);
    let cue: Vec<String> =
        (0..m).map(|k| format!("m{k} {:.6}", if k == 0 { first } else { base } as f64 / 1e6)).collect();
    s += &format!("  mode {{ {} }}\n", cue.join(" "));
    s += "  hm_alarm | health {\n    ok: {off 1}\n    failed: off 0.05 on 0.95\n  }\n";
    s += "  scenario | health, mode {\n";
    for k in 0..m {
        s += &format!("    ok, m{k}: {{S{k} 0.9 Su 0.1}}\n");
    }
    s += "    failed, *: {Su 1}\n  }\n  failure hm_alarm = on\n}\n";
    s
}
