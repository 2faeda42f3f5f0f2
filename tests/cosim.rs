//! The generated C driver (`sortie_hw.c`) against verilator's C++ model of the generated
//! Verilog (`tests/cosim/harness.cpp` turns the driver's register reads and writes into
//! AXI4-Lite transactions on the model): every golden vector through
//! `sortie_hw_step`/`sortie_hw_read` gives the Rust fixed-point core's words, on the case
//! study and on a family spec with MCDM externals; the driver is C99 that compiles
//! warning-free on its own.

mod common;

use sortie::model::Model;
use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The core and vectors of `model` in `dir`, built into verilator's model with the driver
/// and the harness: the harness's output.
fn cosim(model: &Model, dir: &Path, corrupt_outputs: bool) -> String {
    let v = sortie::fpga::generate(model, 30, sortie::fpga::DEFAULT_LANES, "test").unwrap().unwrap().verilog;
    let vectors = sortie::vectors::generate_bits(model, 30).unwrap();
    for (name, text) in &v.files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let mut outputs = vectors.outputs.clone();
    if corrupt_outputs {
        // The last word of the first vector (its fail-safe flag) flipped.
        let line_end = outputs.find('\n').unwrap();
        let last = outputs[..line_end].rfind(' ').unwrap() + 1;
        let flipped = if &outputs[last..line_end] == "00000000" { "00000001" } else { "00000000" };
        outputs.replace_range(last..line_end, flipped);
    }
    std::fs::write(dir.join("inputs.hex"), &vectors.inputs).unwrap();
    std::fs::write(dir.join("outputs.hex"), outputs).unwrap();
    let lint = common::verilator_lint(dir);
    assert!(lint.trim().is_empty(), "verilator --lint-only -Wall:\n{lint}");
    let build = Command::new("verilator")
        .args(["--cc", "--exe", "--build", "-j", "2", "decision_core.v", "sortie_hw.c", "-o", "cosim"])
        .arg(Path::new(ROOT).join("tests/cosim/harness.cpp"))
        .arg("-CFLAGS")
        .arg(format!("-I{}", dir.display()))
        .current_dir(dir)
        .output()
        .expect("verilator is missing: scripts/test.sh installs it (apt-get install verilator g++ make)");
    assert!(build.status.success(), "verilator build: {}", String::from_utf8_lossy(&build.stderr));
    let run = Command::new(dir.join("obj_dir/cosim")).current_dir(dir).output().unwrap();
    String::from_utf8_lossy(&run.stdout).to_string()
}

#[test]
fn the_c_driver_through_verilators_model_gives_the_rust_cores_words_on_every_vector() {
    let out = cosim(&common::case_study(), &common::scratch_dir("cosim-case"), false);
    assert_eq!(out.trim(), "COSIM OK 300 vectors");
    let model = sortie::pipeline::load_model(&common::family::spec(common::family::MEMBERS[3])).unwrap().0;
    let out = cosim(&model, &common::scratch_dir("cosim-family"), false);
    assert!(out.starts_with("COSIM OK"), "{out}");
}

/// A core that carries decision state: the driver writes each vector's state words
/// (`sortie_hw_set_state`, which reads them back) and reads the state after the decision.
#[test]
fn the_driver_sets_and_reads_the_decision_state_of_a_stateful_core() {
    let src = std::fs::read_to_string(Path::new(ROOT).join("spec/examples/reconfiguration.mission")).unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let count = sortie::vectors::generate_bits(&model, 30).unwrap().count;
    let out = cosim(&model, &common::scratch_dir("cosim-state"), false);
    assert_eq!(out.trim(), format!("COSIM OK {count} vectors"));
}

/// The comparison is real: one expected word changed, and the co-simulation says where.
#[test]
fn a_wrong_expected_word_fails_the_cosimulation() {
    let out = cosim(&common::case_study(), &common::scratch_dir("cosim-corrupt"), true);
    assert!(out.starts_with("FAILED vector 0 word 43"), "{out}");
}

/// The driver is plain C99 (plus POSIX for the window): no warning under `-Wall -Wextra
/// -pedantic`.
#[test]
fn the_driver_compiles_warning_free_as_c99() {
    let dir = common::scratch_dir("driver-c99");
    let v = sortie::fpga::generate(&common::case_study(), 30, sortie::fpga::DEFAULT_LANES, "test")
        .unwrap()
        .unwrap()
        .verilog;
    for (name, text) in &v.files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let o = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-c", "sortie_hw.c", "-o", "sortie_hw.o"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
