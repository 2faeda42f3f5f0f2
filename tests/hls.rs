//! The generated HLS C against the Rust fixed-point core: compiled with the system C
//! compiler (`-std=c99 -Wall -Wextra -Werror`), its testbench runs the golden vectors and
//! must match every output word. On the case study (the checked-in `vectors/` and
//! `fpga/uav_case_study/hls/`, which must be fresh) and on small random missions.

mod common;

use proptest::prelude::*;
use sortie::model::Model;
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const COMMAND: &str = "sortie fpga spec/uav_case_study.mission --out fpga/uav_case_study";

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-hls-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes the C and the vectors of `model` into `dir`, compiles, runs; the testbench's stdout.
fn simulate(model: &Model, frac_bits: u32, dir: &Path) -> String {
    let hls = sortie::fpga::hls(model, frac_bits, "test").unwrap().unwrap();
    let v = sortie::vectors::generate_bits(model, frac_bits).unwrap();
    for (name, text) in [
        ("decision_core.h", &hls.header),
        ("decision_core.c", &hls.source),
        ("tb.c", &hls.testbench),
        ("inputs.hex", &v.inputs),
        ("outputs.hex", &v.outputs),
    ] {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let exe = dir.join("tb");
    let cc = Command::new("cc")
        .args(["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o"])
        .arg(&exe)
        .arg(dir.join("tb.c"))
        .arg(dir.join("decision_core.c"))
        .output()
        .unwrap();
    assert!(cc.status.success(), "cc: {}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(&exe).arg(dir.join("inputs.hex")).arg(dir.join("outputs.hex")).output().unwrap();
    let out = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(run.status.success(), "{out}");
    out
}

#[test]
fn the_case_study_c_matches_the_rust_fixed_point_core_on_every_vector() {
    let model = common::case_study();
    let out = simulate(&model, 30, &scratch_dir("case"));
    assert!(out.starts_with("TESTBENCH OK 300 vectors"), "{out}");
}

#[test]
fn the_checked_in_hls_c_is_fresh() {
    let model = common::case_study();
    let hls = sortie::fpga::hls(&model, 30, COMMAND).unwrap().unwrap();
    let dir = Path::new(ROOT).join("fpga/uav_case_study/hls");
    let files = [("decision_core.h", &hls.header), ("decision_core.c", &hls.source), ("tb.c", &hls.testbench)];
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap();
        }
    }
    for (name, text) in files {
        let old = std::fs::read_to_string(dir.join(name)).unwrap_or_default();
        assert!(
            old == *text,
            "fpga/uav_case_study/hls/{name} is stale: run `{COMMAND}` (or UPDATE_EXPECT=1 cargo test --test hls)"
        );
    }
}

/// A random mission: the generator of `bundle_roundtrip.rs` is richer; this one varies the
/// network's numbers (zeros included, so the fail-safe runs) on the minimal spec's shape.
fn mission(alarm_ok: u32, world: [u32; 2], sensor: [u32; 2], scen: [u32; 4], threshold: Option<u32>) -> String {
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn generated_c_matches_the_rust_core_on_random_missions(
        alarm_ok in 50u32..=100,
        world in prop::array::uniform2(0u32..=100),
        sensor in prop::array::uniform2(0u32..=100),
        scen in prop::array::uniform4(0u32..=100),
        threshold in prop::option::of(1u32..99),
        frac_bits in 12u32..=30,
    ) {
        let src = mission(alarm_ok, world, sensor, scen, threshold);
        let (model, _) = sortie::pipeline::load_model(&src).map_err(|d| TestCaseError::fail(format!("{d:?}\n{src}")))?;
        let out = simulate(&model, frac_bits, &scratch_dir(&format!("random-{frac_bits}")));
        prop_assert!(out.starts_with("TESTBENCH OK"), "{}", out);
    }
}
