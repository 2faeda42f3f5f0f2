//! The golden vectors of the case study (`vectors/uav_case_study/`, written by
//! `sortie vectors spec/uav_case_study.mission --out vectors/uav_case_study`): the
//! checked-in files equal a fresh generation (regenerate with `UPDATE_EXPECT=1 cargo test
//! --test vectors`), and on every vector the fixed-point core decides as the exact one
//! wherever the exact margin exceeds twice the bound, with the measured posterior error
//! within the bound.

mod common;

use std::path::Path;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/vectors/uav_case_study");

fn regenerate() -> sortie::vectors::Vectors {
    sortie::vectors::generate_bits(&common::case_study(), 30).unwrap()
}

#[test]
fn the_checked_in_vectors_are_fresh() {
    let v = regenerate();
    let files =
        [("inputs.hex", &v.inputs), ("outputs.hex", &v.outputs), ("vectors.json", &v.json), ("README.md", &v.readme)];
    common::assert_fresh(
        Path::new(DIR),
        &files,
        "sortie vectors spec/uav_case_study.mission --out vectors/uav_case_study",
    );
}

#[test]
fn fixed_point_decides_as_exact_where_the_margin_exceeds_twice_the_bound() {
    let v = regenerate();
    let doc: serde_json::Value = serde_json::from_str(&v.json).unwrap();
    let vectors = doc["vectors"].as_array().unwrap();
    assert_eq!(vectors.len(), v.count);
    assert_eq!(v.inputs.lines().count(), v.count);
    assert_eq!(v.outputs.lines().count(), v.count);
    let (mut compared, mut worst_ratio) = (0, 0.0f64);
    for (k, x) in vectors.iter().enumerate() {
        let post = |side: &str| -> Vec<f64> {
            x[side]["posterior"].as_array().unwrap().iter().map(|p| p.as_f64().unwrap()).collect()
        };
        let (exact, fixed) = (post("exact"), post("fixed"));
        let err = exact.iter().zip(&fixed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let Some(bound) = x["bound"].as_f64() else { continue };
        assert!(err <= bound, "vector {k} ({}): error {err:e} beyond the bound {bound:e}", x["source"]);
        if bound > 0.0 {
            worst_ratio = worst_ratio.max(err / bound);
        }
        if x["margin"].as_f64().unwrap() > 2.0 * bound && x["exact"]["fail_safe"] == x["fixed"]["fail_safe"] {
            compared += 1;
            for key in ["decision", "placement"] {
                assert_eq!(x["exact"][key], x["fixed"][key], "vector {k} ({}): {key}", x["source"]);
            }
        }
    }
    // The margin condition is met almost everywhere at 30 bits, so the comparison is real.
    assert!(compared * 10 >= v.count * 9, "{compared} of {} vectors compared", v.count);
    eprintln!("{compared} of {} vectors compared; the measured error reaches {worst_ratio:.3} of the bound", v.count);
}

/// `sortie vectors` and `sortie fpga` refuse widths outside 8..=30, an output folder that is
/// a file, and outputs over the spec, with exit 2, a message, and nothing written.
#[test]
fn generator_arguments_out_of_range_are_clear_errors() {
    let dir = common::scratch_dir("generator-args");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let spec = "spec/uav_case_study.mission";
    for (args, says) in [
        (vec!["vectors", spec, "--out", out, "--frac-bits", "7"], "--frac-bits must be 8 to 30"),
        (vec!["vectors", spec, "--out", out, "--frac-bits", "31"], "--frac-bits must be 8 to 30"),
        (vec!["fpga", spec, "--out", out, "--frac-bits", "0"], "--frac-bits must be 8 to 30"),
        (vec!["fpga", spec, "--out", out, "--frac-bits", "99999999999"], "invalid value"),
        (vec!["fpga", spec, "--out", out, "--dsp", "0"], "--dsp must be 1 to 16"),
        (vec!["fpga", spec, "--out", out, "--dsp", "17"], "--dsp must be 1 to 16"),
        (vec!["fpga", spec, "--out", out, "--dsp", "many"], "invalid value"),
        (vec!["vectors", spec, "--out", spec], "exists and is not a folder"),
        (vec!["fpga", spec, "--out", spec], "exists and is not a folder"),
    ] {
        let o = common::sortie(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    assert!(!Path::new(out).exists(), "nothing is written for refused arguments");
    // The spec sits where an output would go.
    let inside = dir.join("over");
    std::fs::create_dir_all(&inside).unwrap();
    let own = inside.join("README.md");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join(spec), &own).unwrap();
    let o = common::sortie(&["vectors", own.to_str().unwrap(), "--out", inside.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("holds the input"), "{err}");
    assert!(!inside.join("inputs.hex").exists(), "no output is written when one would overwrite the spec");
}

/// The vectors observe the MCDM's external factors (every combination over the set), and
/// every placement the fixed-point core chose is the one the host's decider (the MCDM
/// evaluated from the model, not the bundle's table) chooses for that scenario under those
/// factors: on the case study (whose placements the factors never move) and on the
/// family's specs with externals, where they do.
#[test]
fn placements_under_observed_external_factors_are_the_host_deciders() {
    let (combinations, _) = compare_placements(&common::case_study());
    // 3^4 combinations of the case study's four binary factors (each unobserved or in a state).
    assert_eq!(combinations, 81);
    let mut moved = 0;
    for shape in common::family::MEMBERS.into_iter().filter(|m| m.externals) {
        let model = sortie::pipeline::load_model(&common::family::spec(shape)).unwrap().0;
        let (combinations, m) = compare_placements(&model);
        assert_eq!(combinations, 3, "{shape:?}");
        moved += m;
    }
    assert!(moved > 0, "no vector's placement depends on the external factors");
}

/// Asserts the vectors' placements of `model` are its decider's; returns the number of
/// distinct external observations and of vectors whose placement they moved.
fn compare_placements(model: &sortie::model::Model) -> (usize, usize) {
    let v = sortie::vectors::generate_bits(model, 30).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&v.json).unwrap();
    let mcdm = model.mcdm.as_ref().unwrap();
    let mut decider = sortie::decide::Decider::new(model);
    let (mut combinations, mut moved) = (std::collections::BTreeSet::new(), 0);
    for (k, x) in doc["vectors"].as_array().unwrap().iter().enumerate() {
        let mut observed = vec![None; mcdm.vars.len()];
        for (name, state) in x["externals"].as_object().unwrap() {
            let var = mcdm.vars.iter().position(|w| w.name == *name).unwrap();
            let s = mcdm.vars[var].states.iter().position(|s| s == state.as_str().unwrap()).unwrap();
            observed[var] = Some(s as u16);
        }
        combinations.insert(observed.clone());
        let Some(s) = x["fixed"]["decision"].as_u64() else { continue };
        let want = decider.place(s as u16, &observed);
        let got = x["fixed"]["placement"].as_u64().map(|p| p as usize);
        assert_eq!(got, want, "{}: vector {k} ({})", model.mission.name, x["source"]);
        moved += usize::from(want != decider.place(s as u16, &vec![None; mcdm.vars.len()]));
    }
    (combinations.len(), moved)
}

/// A threshold rule's comparison bounds the margin too: on a small mission with `threshold
/// Su >= 0.5`, every vector's margin is at most twice the gap between its exact posterior
/// of Su and the threshold (less the threshold's rounding), so a vector whose posterior
/// sits at the threshold is never counted as proved. (With two scenarios the top-two gap
/// alone is exactly twice that gap, rounding not taken off.)
#[test]
fn the_margin_counts_the_threshold_comparison() {
    let src = common::small_mission(90, [80, 30], [90, 20], [90, 60, 10, 5], Some(50));
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let v = sortie::vectors::generate_bits(&model, 16).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&v.json).unwrap();
    let su = doc["scenarios"].as_array().unwrap().iter().position(|s| s == "Su").unwrap();
    let half = 2f64.powi(-17);
    for x in doc["vectors"].as_array().unwrap() {
        let p = x["exact"]["posterior"][su].as_f64().unwrap();
        let margin = x["margin"].as_f64().unwrap();
        assert!(margin <= 2.0 * ((p - 0.5).abs() - half) + 1e-15, "{}: margin {margin}, P(Su) {p}", x["source"]);
    }
}
