//! Helpers shared by the integration tests: the binary, the case study, scratch files,
//! and CPTs built from random integer weights.

#![allow(dead_code)] // Each test binary uses its own subset.

pub mod bounded;
pub mod family;
pub mod random;
pub mod scenarios;

use sortie::model::expand::decode;
use sortie::model::{Cpt, CptRow, Model, Parent, Q, RowMatch};
use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `sortie` binary from the repository root, without colours.
pub fn sortie(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NO_COLOR", "1")
        .output()
        .expect("run sortie")
}

/// The shipped case-study model.
pub fn case_study() -> Model {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    sortie::pipeline::load_model(&src).unwrap().0
}

/// Writes `text` to a scratch file unique to this process and returns its path.
pub fn scratch(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    // Tests run in parallel and may write the same scratch file: write a private copy and
    // rename it into place, so a reader never sees half a file.
    let tmp = dir.join(format!("{name}.{:?}.tmp", std::thread::current().id()));
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, &path).unwrap();
    path
}

/// A complete CPT: one row per parent configuration (last parent fastest), each the
/// weights normalised as exact rationals (an all-zero row becomes uniform).
pub fn weighted_cpt(parents: Vec<Parent>, parent_cards: &[usize], weights: &[Vec<u32>]) -> Cpt {
    let rows = weights
        .iter()
        .enumerate()
        .map(|(cfg, w)| {
            let total: u32 = w.iter().sum();
            let probs = w
                .iter()
                .map(|&x| {
                    if total == 0 { Q::new(1.into(), (w.len() as i64).into()) } else { Q::new(x.into(), total.into()) }
                })
                .collect();
            CptRow {
                key: RowMatch::Pattern(decode(cfg, parent_cards).into_iter().map(Some).collect()),
                probs,
                written_sum: None,
            }
        })
        .collect();
    Cpt { parents, rows }
}

/// A small mission for the generator tests: two scenarios, a persistent health and world,
/// an alarm failure and a world sensor, an optional threshold rule; the numbers are
/// hundredths (zeros make some evidence impossible, so the fail-safe runs).
pub fn small_mission(
    alarm_ok: u32,
    world: [u32; 2],
    sensor: [u32; 2],
    scen: [u32; 4],
    threshold: Option<u32>,
) -> String {
    let row2 = |a: &str, b: &str, p: u32| format!("{a} 0.{:02} {b} 0.{:02}", p, 100 - p).replace("0.100", "1.00");
    let rule = threshold.map_or(String::new(), |t| format!("  threshold Su >= 0.{t:02}\n"));
    format!(
        "mission r {{\n  slice 1 s\n  horizon 2\n}}\n\nplatform p {{\n  lut 100\n  ff 100\n  dsp 10\n  bram18 10\n  cpu_cores 1\n  clock 100 MHz\n  deadline 100 ms\n}}\n\nsignal hm \"HM\"\n\ntask t {{\n  sw {{\n    latency 1 ms\n  }}\n}}\n\n\
scenario S0 \"a\" {{\n  run t\n  priority 2\n}}\n\nscenario Su \"land\" {{\n  run t\n  priority 1\n  emergency\n}}\n\n\
network {{\n  chance health {{ok, failed}}\n  chance world {{x, y}}\n  sensor alarm {{off, on}} reads hm\n  sensor seen {{no, yes}} reads hm\n  decision scenario {{S0, Su}}\n\n\
  initial health {{ ok 0.9 failed 0.1 }}\n  health | health[t-1] {{\n    ok: ok 0.9 failed 0.1\n    failed: {{failed 1}}\n  }}\n\
  initial world {{ x 0.5 y 0.5 }}\n  world | world[t-1] {{\n    x: {w0}\n    y: {w1}\n  }}\n\
  alarm | health {{\n    ok: {a}\n    failed: off 0.10 on 0.90\n  }}\n  seen | world {{\n    x: {s0}\n    y: {s1}\n  }}\n\
  scenario | health, world {{\n    ok, x: {c0}\n    ok, y: {c1}\n    failed, x: {c2}\n    failed, y: {c3}\n  }}\n\n  failure alarm = on\n{rule}}}\n",
        w0 = row2("x", "y", world[0]),
        w1 = row2("x", "y", world[1]),
        a = row2("off", "on", alarm_ok),
        s0 = row2("no", "yes", sensor[0]),
        s1 = row2("no", "yes", sensor[1]),
        c0 = row2("S0", "Su", scen[0]),
        c1 = row2("S0", "Su", scen[1]),
        c2 = row2("S0", "Su", scen[2]),
        c3 = row2("S0", "Su", scen[3]),
    )
}

/// Random `small_mission`s (what the generator property tests draw from).
pub fn small_missions() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    let hundredths = || 0u32..=100;
    (
        50u32..=100,
        prop::array::uniform2(hundredths()),
        prop::array::uniform2(hundredths()),
        prop::array::uniform4(hundredths()),
        prop::option::of(1u32..99),
    )
        .prop_map(|(alarm_ok, world, sensor, scen, threshold)| small_mission(alarm_ok, world, sensor, scen, threshold))
}

/// A fresh scratch folder unique to this process and `name`.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-test-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Checked-in generated files equal their fresh generation `files` (name, text) in `dir`;
/// with `UPDATE_EXPECT` set they are rewritten first. `how` says what regenerates them.
pub fn assert_fresh(dir: &std::path::Path, files: &[(&str, &String)], how: &str) {
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::create_dir_all(dir).unwrap();
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap();
        }
    }
    for (name, text) in files {
        let old = std::fs::read_to_string(dir.join(name)).unwrap_or_default();
        assert!(old == **text, "{} is stale: run `{how}` (or scripts/regenerate-fpga.sh)", dir.join(name).display());
    }
}

/// A plain variable: a name, a kind and states, nothing read, no criterion, not derived.
pub fn plain_var(name: &str, kind: sortie::model::VarKind, states: &[&str]) -> sortie::model::Var {
    sortie::model::Var {
        name: name.into(),
        kind,
        states: states.iter().map(|s| s.to_string()).collect(),
        reads: None,
        weight: None,
        utility: vec![],
        above: None,
        derived: None,
        meta: Default::default(),
    }
}

/// `verilator --lint-only -Wall` on the generated core in `dir` (`decision_core.v`): every
/// line it prints (none for a lint-clean core).
pub fn verilator_lint(dir: &std::path::Path) -> String {
    let o = std::process::Command::new("verilator")
        .args(["--lint-only", "-Wall", "decision_core.v"])
        .current_dir(dir)
        .output()
        .expect("verilator is missing: scripts/test.sh installs it (apt-get install verilator)");
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Reads `good` (a bundle) with `bytes` written at `offset` and the checksum recomputed, so
/// only the table validation can refuse it: its error.
pub fn forged_bundle_error(good: &[u8], offset: usize, bytes: &[u8]) -> sortie::compiled::bundle::BundleError {
    use sortie::compiled::bundle::{Bundle, checksum};
    let mut b = good.to_vec();
    b[offset..offset + bytes.len()].copy_from_slice(bytes);
    let crc = checksum(&b);
    b[20..24].copy_from_slice(&crc.to_le_bytes());
    let aligned = sortie::bundle::AlignedBytes::new(&b);
    Bundle::<f64>::from_bytes(aligned.as_bytes()).expect_err("a forged table is refused")
}

/// The Verilog testbench's stdout on the core and vectors in `dir` (`tb.v`, `decision_core.v`
/// and the `.hex` files), simulated with iverilog after a clean `verilator --lint-only -Wall`
/// (every core the tests generate lints clean).
pub fn lint_and_simulate(dir: &std::path::Path) -> String {
    let lint = verilator_lint(dir);
    assert!(lint.trim().is_empty(), "verilator --lint-only -Wall:\n{lint}");
    let build = std::process::Command::new("iverilog")
        .args(["-g2005", "-o", "sim", "tb.v", "decision_core.v"])
        .current_dir(dir)
        .output()
        .expect("iverilog is missing: scripts/test.sh installs it (apt-get install iverilog)");
    assert!(build.status.success(), "iverilog: {}", String::from_utf8_lossy(&build.stderr));
    let run = std::process::Command::new("vvp").args(["-n", "sim"]).current_dir(dir).output().unwrap();
    String::from_utf8_lossy(&run.stdout).to_string()
}
