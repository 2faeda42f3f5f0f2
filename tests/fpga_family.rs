//! The FPGA core beyond the case study: on every member of `common::family` (3 to 15
//! variables, 2 to 6 states, 2 to 10 scenarios, with and without MCDM externals) the spec
//! checks clean, `sortie fpga --synth --simulate` synthesises the core with yosys
//! `synth_xilinx` and simulates it bit-exactly on fresh golden vectors, and `verilator
//! --lint-only -Wall` prints nothing on it.

mod common;

use common::family::{MEMBERS, Shape, spec};

/// The member's figures (`--format json`), after asserting it synthesises, simulates and lints.
fn synthesise(shape: Shape) -> serde_json::Value {
    let name = format!(
        "family-v{}-s{}-n{}{}",
        shape.vars,
        shape.states,
        shape.scenarios,
        if shape.externals { "-x" } else { "" }
    );
    let path = common::scratch(&format!("{name}.mission"), &spec(shape));
    let out = common::scratch_dir(&name).join("core");
    let o = common::sortie(&[
        "fpga",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--synth",
        "--simulate",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{name}: {}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let lint = common::verilator_lint(&out.join("verilog"));
    assert!(lint.trim().is_empty(), "{name}: verilator --lint-only -Wall:\n{lint}");
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn every_member_of_the_family_synthesises_simulates_and_lints_clean() {
    // Two at a time: yosys is single-threaded and the CI machine has two cores.
    let figures: Vec<(Shape, serde_json::Value)> = std::thread::scope(|s| {
        let halves: Vec<_> = MEMBERS
            .chunks(MEMBERS.len().div_ceil(2))
            .map(|part| s.spawn(move || part.iter().map(|&m| (m, synthesise(m))).collect::<Vec<_>>()))
            .collect();
        halves.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    for (shape, f) in &figures {
        // The rows of fpga/README.md's family table (`-- --nocapture` prints them).
        eprintln!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            shape.vars,
            shape.states,
            shape.scenarios,
            if shape.externals { "yes" } else { "no" },
            f["lut"],
            f["ff"],
            f["dsp"],
            f["bram18"],
            f["cycles"]
        );
        for key in ["lut", "ff", "dsp", "bram18", "cycles"] {
            assert!(f[key].as_u64().is_some_and(|x| x > 0 || key == "bram18"), "{shape:?}: no {key} in {f}");
        }
        // Every member fits the XC7Z020 (53,200 LUTs, 220 DSP48E1, 280 BRAM18).
        assert!(f["lut"].as_u64().unwrap() < 53_200 && f["dsp"].as_u64().unwrap() <= 220, "{shape:?}: {f}");
        assert!(f["bram18"].as_u64().unwrap() <= 280, "{shape:?}: {f}");
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 16, ..Default::default() })]

    /// The slower sweep outside CI (`cargo test --release --test fpga_family -- --ignored`):
    /// members of random shapes synthesise, simulate and lint clean like the six above.
    #[test]
    #[ignore]
    fn members_of_random_shapes_synthesise_simulate_and_lint_clean(
        vars in 3usize..=15,
        states in 2usize..=6,
        scenarios in 2usize..=10,
        externals: bool,
    ) {
        let scenarios = if vars == 3 { 2 } else { scenarios };
        synthesise(Shape { vars, states, scenarios, externals });
    }
}
