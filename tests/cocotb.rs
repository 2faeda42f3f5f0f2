//! The generated core driven by an independent AXI4-Lite master: `tests/cocotb/` (cocotb
//! with cocotbext-axi's `AxiLiteMaster`, over iverilog) replays every golden vector over
//! the bus and runs the protocol cases, on the case study, on specs of the family and on
//! random missions; a
//! core whose handshake is mutated (ap_done not clearing on read, OKAY outside the map)
//! fails it. `scripts/test.sh` installs cocotb into `target/cocotb-venv`
//! (`SORTIE_COCOTB_PYTHON` names another interpreter).

mod common;

use common::family::{MEMBERS, spec};
use sortie::model::Model;
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn python() -> PathBuf {
    std::env::var_os("SORTIE_COCOTB_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(ROOT).join("target/cocotb-venv/bin/python"))
}

/// The core of `model` and its golden vectors in `dir`, the core's text passed through `edit`.
fn core_in(model: &Model, dir: &Path, edit: impl Fn(&str) -> String) {
    let v = sortie::fpga::generate(model, 30, sortie::fpga::DEFAULT_LANES, "test").unwrap().unwrap().verilog;
    let vectors = sortie::vectors::generate_bits(model, 30).unwrap();
    for (name, text) in &v.files {
        let text = if name == "decision_core.v" { edit(text) } else { text.clone() };
        std::fs::write(dir.join(name), text).unwrap();
    }
    std::fs::write(dir.join("inputs.hex"), &vectors.inputs).unwrap();
    std::fs::write(dir.join("outputs.hex"), &vectors.outputs).unwrap();
}

/// `core_in` unedited, and lint-clean like every core the tests generate.
fn clean_core_in(model: &Model, dir: &Path) {
    core_in(model, dir, str::to_string);
    let lint = common::verilator_lint(dir);
    assert!(lint.trim().is_empty(), "verilator --lint-only -Wall:\n{lint}");
}

/// Runs the cocotb suite on the core in `dir`: (passed, its output).
fn cocotb(dir: &Path) -> (bool, String) {
    let py = python();
    assert!(py.exists(), "{} is missing: scripts/test.sh creates it (pip install cocotb cocotbext-axi)", py.display());
    let o = Command::new(&py)
        .arg(Path::new(ROOT).join("tests/cocotb/run.py"))
        .arg(dir)
        .output()
        .expect("cannot run the cocotb runner");
    let out = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    (o.status.success(), out)
}

/// The suite's summary line and its failing tests, for assertion messages.
fn summary(out: &str) -> String {
    out.lines()
        .filter(|l| l.contains("COCOTB") || l.contains(" FAIL ") || l.contains("Error"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_case_study_core_passes_the_cocotb_suite() {
    let dir = common::scratch_dir("cocotb-case");
    clean_core_in(&common::case_study(), &dir);
    let (ok, out) = cocotb(&dir);
    assert!(ok && out.contains("COCOTB 11 of 11 passed"), "{}", summary(&out));
}

#[test]
fn cores_of_the_family_pass_the_cocotb_suite() {
    // The smallest member and one with MCDM externals and more scenarios.
    for shape in [MEMBERS[0], MEMBERS[1]] {
        let model = sortie::pipeline::load_model(&spec(shape)).unwrap().0;
        let dir = common::scratch_dir(&format!("cocotb-family-{}", shape.vars));
        clean_core_in(&model, &dir);
        let (ok, out) = cocotb(&dir);
        assert!(ok && out.contains("COCOTB 11 of 11 passed"), "{shape:?}: {}", summary(&out));
    }
}

/// Cores that carry decision state (region 5): the vectors with their state words over
/// the bus, the state words' range checks, and a core that keeps its state between decisions.
#[test]
fn cores_that_carry_decision_state_pass_the_cocotb_suite() {
    for name in ["hysteresis", "reconfiguration"] {
        let src = std::fs::read_to_string(Path::new(ROOT).join(format!("spec/examples/{name}.mission"))).unwrap();
        let model = sortie::pipeline::load_model(&src).unwrap().0;
        let dir = common::scratch_dir(&format!("cocotb-state-{name}"));
        clean_core_in(&model, &dir);
        let (ok, out) = cocotb(&dir);
        assert!(ok && out.contains("COCOTB 11 of 11 passed"), "{name}: {}", summary(&out));
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 2, ..Default::default() })]

    /// Random missions (zeros make some evidence impossible, so fail-safe slices are on the bus too).
    #[test]
    fn cores_of_random_missions_pass_the_cocotb_suite(src in common::small_missions()) {
        let model = sortie::pipeline::load_model(&src).unwrap().0;
        let dir = common::scratch_dir("cocotb-random");
        clean_core_in(&model, &dir);
        let (ok, out) = cocotb(&dir);
        proptest::prop_assert!(ok && out.contains("COCOTB 11 of 11 passed"), "{}", summary(&out));
    }
}

/// The suite is not a rubber stamp: each mutation of the handshake fails it.
#[test]
fn a_mutated_handshake_fails_the_cocotb_suite() {
    let model = sortie::pipeline::load_model(&spec(MEMBERS[0])).unwrap().0;
    let mutations: [(&str, &str, &str, &str); 2] = [
        (
            "done-not-cleared",
            "if (rd_ctrl) begin done <= 0; ap_ready <= 0; end",
            "if (rd_ctrl) begin ap_ready <= 0; end",
            "clear_on_read",
        ),
        ("okay-outside", "rresp <= !rd_in_map ? DECERR", "rresp <= !rd_in_map ? OKAY", "outside_the_map"),
    ];
    for (name, from, to, test) in mutations {
        let dir = common::scratch_dir(&format!("cocotb-mutant-{name}"));
        core_in(&model, &dir, |text| {
            assert!(text.contains(from), "the core no longer has `{from}`: update the mutation");
            text.replace(from, to)
        });
        let (ok, out) = cocotb(&dir);
        assert!(!ok, "{name}: the suite passed a mutated core");
        let failed: Vec<&str> = out.lines().filter(|l| l.contains(" FAIL ")).collect();
        assert!(failed.iter().any(|l| l.contains(test)), "{name}: expected a `{test}` test to fail, got {failed:?}");
    }
}
