//! The decision state in the fixed-point cores: on the shipped examples whose decision
//! carries state (`spec/examples/hysteresis.mission`: margins and a dwell;
//! `spec/examples/reconfiguration.mission`: two tasks taking turns in one region), the
//! golden vectors carry the held scenario, the challenger, its streak and what the regions
//! hold, in and out; the Rust fixed-point core decides as the exact one on every vector
//! (each proved by its margins, the hold comparison's included), and the generated HLS C
//! and Verilog replay every vector bit for bit, state words included. Also on
//! `spec/refuted/reload_misses_deadline.mission` (one region, two hardware-only tasks taking
//! turns) and on random small missions with a dwell and a margin.

mod common;

use proptest::prelude::*;
use sortie::model::Model;
use std::path::Path;
use std::process::Command;

const EXAMPLES: [&str; 3] = ["examples/hysteresis", "examples/reconfiguration", "refuted/reload_misses_deadline"];

fn example(name: &str) -> Model {
    let src = std::fs::read_to_string(format!("{}/spec/{name}.mission", env!("CARGO_MANIFEST_DIR"))).unwrap();
    sortie::pipeline::load_model(&src).unwrap().0
}

/// A random small mission (`common::small_missions`) whose S0 waits: a dwell of 2 to 4
/// slices and a margin of 0.01 to 0.3 before it replaces the held emergency scenario.
fn small_stateful_missions() -> impl Strategy<Value = String> {
    (common::small_missions(), 2u32..=4, 1u32..=30).prop_map(|(src, dwell, margin)| {
        let held = src.replacen("  priority 2\n}", &format!("  priority 2\n  dwell {dwell}\n}}"), 1);
        held.replacen("  failure alarm = on\n", &format!("  failure alarm = on\n  hysteresis 0.{margin:02}\n"), 1)
    })
}

/// The core's files and the vectors of `model` in `dir`, the expected outputs passed through `edit`.
fn write_all(model: &Model, dir: &Path, edit: impl Fn(&str) -> String) -> sortie::fpga::Generated {
    let g = sortie::fpga::generate(model, 30, sortie::fpga::DEFAULT_LANES, "test").unwrap().unwrap();
    let v = sortie::vectors::generate_bits(model, 30).unwrap();
    let hls = [("decision_core.h", &g.hls.header), ("decision_core.c", &g.hls.source), ("tb.c", &g.hls.testbench)];
    for (name, text) in g.verilog.files.iter().map(|(n, t)| (n.as_str(), t)).chain(hls) {
        std::fs::write(dir.join(name), text).unwrap();
    }
    std::fs::write(dir.join("inputs.hex"), &v.inputs).unwrap();
    std::fs::write(dir.join("outputs.hex"), edit(&v.outputs)).unwrap();
    g
}

/// The C testbench's output on the files in `dir`.
fn run_c(dir: &Path) -> String {
    let cc = Command::new("cc")
        .args(["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o", "tb", "tb.c", "decision_core.c"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(cc.status.success(), "cc: {}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(dir.join("tb")).args(["inputs.hex", "outputs.hex"]).current_dir(dir).output().unwrap();
    String::from_utf8_lossy(&run.stdout).to_string()
}

fn words(line: &str) -> Vec<u32> {
    line.split_whitespace().map(|w| u32::from_str_radix(w, 16).unwrap()).collect()
}

/// The state words follow the inputs and the outputs, the fixed-point core decides as the
/// exact one everywhere (state after the slice included), and the vectors exercise the
/// state: challengers held back, challengers that win after their dwell, placements that
/// load a region, vectors from every configuration.
#[test]
fn the_vectors_carry_the_decision_state_and_the_cores_agree_on_it() {
    for name in EXAMPLES {
        let model = example(name);
        let v = sortie::vectors::generate_bits(&model, 30).unwrap();
        assert_eq!(v.unproved, 0, "{name}: a fixed-point decision is not proved equal to the exact one");
        let doc: serde_json::Value = serde_json::from_str(&v.json).unwrap();
        let (n_vars, n_if, n_states) =
            (doc["n_vars"].as_u64().unwrap(), doc["n_interface"].as_u64().unwrap(), doc["n_states"].as_u64().unwrap());
        let n_ext = doc["externals"].as_array().unwrap().len() as u64;
        let (inputs, outputs): (Vec<_>, Vec<_>) = (v.inputs.lines().collect(), v.outputs.lines().collect());
        let (mut held_back, mut won, mut loaded, mut configs) = (0, 0, 0, std::collections::BTreeSet::new());
        for (k, x) in doc["vectors"].as_array().unwrap().iter().enumerate() {
            let (input, output) = (words(inputs[k]), words(outputs[k]));
            assert_eq!(input.len() as u64, 1 + n_vars + n_if + n_ext + 4, "{name}: vector {k}'s inputs");
            assert_eq!(output.len() as u64, 1 + n_if + n_states + 3 + 4, "{name}: vector {k}'s outputs");
            let state = &x["state"];
            let word = |v: &serde_json::Value| v.as_u64().map_or(u32::MAX, |s| s as u32);
            let fields = ["held", "challenger", "streak", "config"];
            let start: Vec<u32> = fields.iter().map(|f| word(&state[f])).collect();
            assert_eq!(input[input.len() - 4..], start[..], "{name}: vector {k}'s state words");
            let next = &x["fixed"]["next_state"];
            let after: Vec<u32> = fields.iter().map(|f| word(&next[f])).collect();
            assert_eq!(output[output.len() - 4..], after[..], "{name}: vector {k}'s next state words");
            for key in ["decision", "placement", "next_state", "fail_safe"] {
                assert_eq!(x["exact"][key], x["fixed"][key], "{name}: vector {k} ({}): {key}", x["source"]);
            }
            held_back += usize::from(!next["challenger"].is_null());
            won += usize::from(!state["challenger"].is_null() && next["held"] == state["challenger"]);
            loaded += usize::from(next["config"] != state["config"]);
            configs.insert(state["config"].as_u64().unwrap());
        }
        eprintln!("{name}: {} vectors, {held_back} held back, {won} won after waiting, {loaded} loads", v.count);
        match name {
            "examples/hysteresis" => assert!(held_back >= 10 && won >= 3, "{name}: {held_back} held back, {won} won"),
            "examples/reconfiguration" => {
                assert!(loaded >= 10 && configs.len() >= 2, "{name}: {loaded} loads, configurations {configs:?}")
            }
            // Every placement that loads misses the deadline, so none is eligible: the core
            // falls back in the configuration it holds, from either one.
            _ => assert!(loaded == 0 && configs.len() == 2, "{name}: {loaded} loads, configurations {configs:?}"),
        }
    }
}

#[test]
fn the_hls_c_replays_every_stateful_vector_and_a_wrong_state_word_fails_it() {
    for name in EXAMPLES {
        let model = example(name);
        let dir = common::scratch_dir(&format!("state-hls-{name}"));
        let v = sortie::vectors::generate_bits(&model, 30).unwrap();
        write_all(&model, &dir, str::to_string);
        let out = run_c(&dir);
        assert_eq!(out.trim(), format!("TESTBENCH OK {} vectors", v.count), "{name}");
        // The first vector's expected configuration after the slice, off by one.
        let n_words = words(v.outputs.lines().next().unwrap()).len();
        write_all(&model, &dir, |o| {
            let (first, rest) = o.split_once('\n').unwrap();
            let mut w = words(first);
            *w.last_mut().unwrap() ^= 1;
            let line: Vec<String> = w.iter().map(|x| format!("{x:08x}")).collect();
            format!("{}\n{rest}", line.join(" "))
        });
        let out = run_c(&dir);
        assert!(out.starts_with(&format!("FAILED vector 0 word {}", n_words - 1)), "{name}: {out}");
    }
}

#[test]
fn the_verilog_replays_every_stateful_vector_over_the_bus() {
    for name in EXAMPLES {
        let model = example(name);
        let dir = common::scratch_dir(&format!("state-verilog-{name}"));
        let v = sortie::vectors::generate_bits(&model, 30).unwrap();
        let g = write_all(&model, &dir, str::to_string);
        let out = common::lint_and_simulate(&dir);
        let line = out.lines().find(|l| l.starts_with("TESTBENCH OK") || l.starts_with("FAILED")).unwrap_or(&out);
        assert!(line.starts_with(&format!("TESTBENCH OK {} vectors", v.count)), "{name}: {out}");
        // The longest slice the bus saw is within the generator's count, hold stage included
        // (no example vector fails safe).
        let worst: usize = line.rsplit(" cycles").nth(1).and_then(|s| s.rsplit(' ').next()).unwrap().parse().unwrap();
        assert!(worst <= g.verilog.cycles, "{name}: {worst} cycles, the generator counts {}", g.verilog.cycles);
        let map: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("regmap.json")).unwrap()).unwrap();
        let state: Vec<&str> = map["registers"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|r| r["name"].as_str().filter(|n| n.starts_with("state.")))
            .collect();
        assert_eq!(state, ["state.held", "state.challenger", "state.streak", "state.config"], "{name}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]

    /// The C and the Verilog of random missions that hold replay their vectors bit for bit.
    #[test]
    fn random_missions_that_hold_replay_in_c_and_verilog(src in small_stateful_missions(), lanes in 1usize..=4) {
        let (model, _) = sortie::pipeline::load_model(&src).map_err(|d| TestCaseError::fail(format!("{d:?}")))?;
        prop_assert!(model.holds_anything(), "{}", src);
        let dir = common::scratch_dir(&format!("state-random-{lanes}"));
        let v = sortie::vectors::generate_bits(&model, 30).unwrap();
        let g = sortie::fpga::generate(&model, 30, lanes, "test").unwrap().unwrap();
        let hls = [("decision_core.h", &g.hls.header), ("decision_core.c", &g.hls.source), ("tb.c", &g.hls.testbench)];
        for (name, text) in g.verilog.files.iter().map(|(n, t)| (n.as_str(), t)).chain(hls) {
            std::fs::write(dir.join(name), text).unwrap();
        }
        std::fs::write(dir.join("inputs.hex"), &v.inputs).unwrap();
        std::fs::write(dir.join("outputs.hex"), &v.outputs).unwrap();
        let want = format!("TESTBENCH OK {} vectors", v.count);
        let c = run_c(&dir);
        prop_assert!(c.starts_with(&want), "C: {}", c);
        let verilog = common::lint_and_simulate(&dir);
        prop_assert!(verilog.lines().any(|l| l.starts_with(&want)), "Verilog: {}", verilog);
    }
}

/// `sortie fpga --simulate` and `sortie vectors` take a spec whose decision carries state.
#[test]
fn the_generator_commands_take_a_stateful_spec() {
    let dir = common::scratch_dir("state-cli");
    let (fpga, vectors) = (dir.join("fpga"), dir.join("vectors"));
    let spec = "spec/examples/reconfiguration.mission";
    let o = common::sortie(&["fpga", spec, "--out", fpga.to_str().unwrap(), "--simulate"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = common::sortie(&["vectors", spec, "--out", vectors.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let header = std::fs::read_to_string(fpga.join("hls/decision_core.h")).unwrap();
    assert!(header.contains("sortie_fpga_state *state"), "{header}");
    assert!(std::fs::read_to_string(vectors.join("README.md")).unwrap().contains("the challenger's streak"));
}

/// The stateful core synthesises for the XC7 family (yosys) and stays small beside the
/// tasks: under a tenth of the XC7Z020's LUTs and flip-flops.
#[test]
fn the_stateful_core_synthesises_within_a_tenth_of_the_device() {
    let dir = common::scratch_dir("state-synth");
    write_all(&example("examples/reconfiguration"), &dir, str::to_string);
    let (_, r) = sortie::fpga::synth::synthesise(&dir).expect("yosys is missing: scripts/test.sh installs it");
    assert!(r.dsp > 0 && r.bram18 > 0, "{r:?}");
    assert!(r.lut < 5_320 && r.ff < 10_640, "{r:?}");
}

/// The HLS C refuses a configuration beyond the regions' (returns -1, state untouched) and
/// takes the last one.
#[test]
fn the_hls_c_refuses_a_configuration_out_of_range() {
    let dir = common::scratch_dir("state-hls-range");
    write_all(&example("examples/reconfiguration"), &dir, str::to_string);
    let main = r#"#include <stdio.h>
#include "decision_core.h"
int main(void) {
    int32_t ev[SORTIE_VARS], ext[SORTIE_EXTERNALS + 1];
    uint64_t belief[SORTIE_INTERFACE] = {0};
    for (int x = 0; x < SORTIE_VARS; x++) ev[x] = -1;
    for (int e = 0; e < SORTIE_EXTERNALS; e++) ext[e] = -1;
    sortie_fpga_out out;
    sortie_fpga_state bad = {-1, -1, 0, SORTIE_CONFIGS}, last = {-1, -1, 0, SORTIE_CONFIGS - 1};
    int refused = sortie_fpga_slice(0, ev, ext, belief, &bad, &out);
    int taken = sortie_fpga_slice(0, ev, ext, belief, &last, &out);
    printf("%d %d %u\n", refused, taken, bad.config == SORTIE_CONFIGS);
    return 0;
}
"#;
    std::fs::write(dir.join("range.c"), main).unwrap();
    let cc = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-o", "range", "range.c", "decision_core.c"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(cc.status.success(), "cc: {}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(dir.join("range")).output().unwrap();
    assert_eq!(String::from_utf8_lossy(&run.stdout).trim(), "-1 0 1");
}
