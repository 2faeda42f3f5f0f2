//! The hostile-input suite (hostile-input issue): every reproduction of the issue and more
//! of each kind, one section per family (spec numbers, counts, files, traces, BIF, JSONL,
//! images, CLI paths, pipes, scale, small ones). Every command runs under
//! `ulimit -v 4000000` and must end within 30 s without a panic (exit 101) or an abort;
//! each case asserts its documented outcome.

mod common;

use common::bounded::{bounded, bounded_with};
use common::scratch;
use std::path::{Path, PathBuf};
use std::process::Command;

fn case_study() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap()
}

fn minimal() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/examples/minimal.mission")).unwrap()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `check` refuses the spec with a located error containing `code`; `run`, `infer`,
/// `trace` and `plan` refuse it too (exit 2), none of them panics.
fn refused(name: &str, src: &str, code: &str) {
    let spec = scratch(name, src);
    let o = bounded(&["check", path(&spec)]);
    assert_eq!(o.code, Some(2), "{name}: {}", o.stderr);
    assert!(o.stderr.contains(code), "{name}: expected {code}:\n{}", o.stderr);
    assert!(o.stderr.contains(&format!("{}:", path(&spec))), "{name}: no file:line:col\n{}", o.stderr);
    let trace = scratch("quiet_trace.csv", "t,hm_alarm\n0,off\n");
    for args in [
        vec!["run", path(&spec), "--trace", path(&trace)],
        vec!["infer", path(&spec)],
        vec!["trace", path(&spec), "--slices", "2"],
        vec!["plan", path(&spec)],
    ] {
        let o = bounded(&args);
        assert_eq!(o.code, Some(2), "{name}: {args:?}: {}", o.stderr);
    }
}

// --- Spec numbers: every field has a range; nothing silently becomes 0 or inf. -------

#[test]
fn spec_numbers_outside_their_meaning_are_located_errors() {
    let cs = case_study();
    let cases: &[(&str, &str, &str, &str)] = &[
        ("core_latency", "latency 42 ms", "latency -100000 ms", "E0162"),
        ("core_lut", "  lut 32172", "  lut -1000000", "E0162"),
        ("task_lut_pct", "lut 13%", "lut -300%", "E0162"),
        ("task_lut_pct_high", "lut 13%", "lut 300%", "E0162"),
        ("deadline", "deadline 1000 ms", "deadline -1 ms", "E0162"),
        ("deadline_zero", "deadline 1000 ms", "deadline 0 ms", "E0162"),
        ("slice", "slice 1 s", "slice -1 s", "E0162"),
        ("clock", "clock 100 MHz", "clock 0 MHz", "E0162"),
        ("energy", "energy 70 mJ", "energy -1 mJ", "E0162"),
        ("utility_inf", "utility {low 1 high 0}", "utility {low 1e400 high 0}", "E0160"),
        ("utility_huge", "utility {low 1 high 0}", "utility {low 1e15 high 0}", "E0162"),
        ("weight_negative", "weight 0.25", "weight -0.25", "E0162"),
        ("prob_underflow", "ok 0.999 failed 0.001", "ok 0.999 failed 1e-400", "E0161"),
        ("prob_subnormal", "ok 0.999 failed 0.001", "ok 0.999 failed 1e-310", "E0161"),
        ("above_huge", "above 400", "above 1e300", "E0162"),
        ("tolerance", "horizon 20", "horizon 20\n  tolerance 2", "E0162"),
    ];
    for (name, from, to, code) in cases {
        assert!(cs.contains(from), "{name}: `{from}` not in the case study");
        refused(&format!("num_{name}.mission"), &cs.replacen(from, to, 1), code);
    }
}

// --- Counts: within what the engine can allocate. --------------------------------------

#[test]
fn counts_beyond_what_the_engine_can_allocate_are_located_errors() {
    let cs = case_study();
    refused("horizon.mission", &cs.replace("horizon 20", "horizon 4294967296"), "E0162");
    refused("horizon0.mission", &cs.replace("horizon 20", "horizon 0"), "E0162");
    refused("cores.mission", &cs.replace("cpu_cores 2", "cpu_cores 100000000"), "E0162");
    refused("cores0.mission", &cs.replace("cpu_cores 2", "cpu_cores 0"), "E0162");
    refused("limit.mission", &cs.replace("horizon 20", "horizon 20\n  interface_limit 1e15"), "E0162");
    refused("limit7.mission", &cs.replace("horizon 20", "horizon 20\n  interface_limit 10000000"), "E0162");
    refused("lut_huge.mission", &cs.replace("lut 53200", "lut 1000000000000"), "E0162");
}

#[test]
fn forty_persistent_variables_are_refused_by_the_interface_obligation() {
    let vars: String = (0..40).map(|k| format!("  chance p{k} {{a, b}}\n")).collect();
    let cpts: String = (0..40)
        .map(|k| format!("  initial p{k} {{ a 0.5 b 0.5 }}\n  p{k} | p{k}[t-1] {{\n    a: a 0.9 b 0.1\n    b: a 0.2 b 0.8\n  }}\n"))
        .collect();
    let src = minimal().replace("network {\n", &format!("network {{\n{vars}{cpts}"));
    let spec = scratch("persist40.mission", &src);
    let o = bounded(&["check", path(&spec), "--quiet"]);
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    assert!(o.stdout.contains("refuted  interface_bounded"), "{}", o.stdout);
    let trace = scratch("quiet_trace.csv", "t,hm_alarm\n0,off\n");
    assert_eq!(bounded(&["run", path(&spec), "--trace", path(&trace)]).code, Some(2));
}

// --- Files: regular files only, bounded. ------------------------------------------------

#[test]
fn devices_fifos_and_directories_are_refused_without_reading_them() {
    let fifo = std::env::temp_dir().join(format!("sortie-fifo-{}", std::process::id()));
    let _ = std::fs::remove_file(&fifo);
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let good = scratch("good.mission", &minimal());
    let trace = scratch("good.csv", "t,hm_alarm\n0,off\n");
    let out_bin = std::env::temp_dir().join(format!("sortie-hostile-{}.bin", std::process::id()));
    let bif = scratch(
        "good.bif",
        "network n {}\nvariable a { type discrete [2] { x, y }; }\nprobability ( a ) { table 0.5, 0.5; }\n",
    );
    for bad in ["/dev/zero", "/dev/urandom", path(&fifo), "/tmp"] {
        for args in [
            vec!["check", bad],
            vec!["check", bad, "--format", "json"],
            vec!["fmt", bad],
            vec!["infer", bad],
            vec!["run", bad, "--trace", path(&trace)],
            vec!["run", path(&good), "--trace", bad],
            vec!["build", bad, "-o", path(&out_bin)],
            vec!["infer", path(&bif), "--evidence-file", bad],
            vec!["vision", "labels", bad, "--threshold", "10"],
        ] {
            let o = bounded(&args);
            assert_eq!(o.code, Some(2), "{args:?}: {}", o.stderr);
            let said = format!("{}{}", o.stderr, o.stdout);
            assert!(said.contains("not a regular file") || said.contains("cannot read"), "{args:?}: {said}");
        }
    }
    let _ = std::fs::remove_file(&fifo);
}

#[test]
fn check_json_reports_an_unreadable_file_as_json() {
    let o = bounded(&["check", "/no/such/file.mission", "--format", "json"]);
    assert_eq!(o.code, Some(2));
    let v: serde_json::Value = serde_json::from_str(&o.stdout).expect("JSON on stdout");
    assert_eq!(v["errors"][0]["severity"], "error");
}

// --- Traces. ------------------------------------------------------------------------------

#[test]
fn slice_numbers_are_written_exactly() {
    let spec = scratch("tmin.mission", &minimal());
    for t in ["+1", "01", "1.0", "0x1", "1e0"] {
        let trace = scratch("badt.csv", &format!("t,hm_alarm\n0,off\n{t},off\n"));
        let o = bounded(&["run", path(&spec), "--trace", path(&trace)]);
        assert_eq!(o.code, Some(2), "t = `{t}`: {}", o.stderr);
        assert!(o.stderr.contains("badt.csv:3:1"), "{}", o.stderr);
    }
}

#[test]
fn an_error_at_the_end_of_a_long_trace_is_located_in_bounded_memory() {
    let mut text = String::from("t,hm_alarm\n");
    for t in 0..2_000_000 {
        text.push_str(&format!("{t},off\n"));
    }
    text.push_str("2000000,maybe\n");
    let trace = scratch("long_bad.csv", &text);
    let spec = scratch("tmin.mission", &minimal());
    let o = bounded(&["run", path(&spec), "--trace", path(&trace)]);
    assert_eq!(o.code, Some(2));
    assert!(o.stderr.contains("long_bad.csv:2000002:9"), "{}", o.stderr);
    assert!(o.stdout.is_empty(), "nothing is printed before the trace validates");
}

#[test]
fn a_failure_in_an_impossible_slice_is_kept_through_the_cli() {
    let src = minimal()
        .replace(
            "  decision scenario {S0, Su}\n",
            "  sensor link {up, down} reads health_monitor\n  decision scenario {S0, Su}\n",
        )
        .replace("  scenario | health {", "  link | health {\n    *: {up 1}\n  }\n  scenario | health {");
    let spec = scratch("link.mission", &src);
    let trace = scratch("link.csv", "t,hm_alarm,link\n0,on,down\n1,,\n2,,\n");
    let o = bounded(&["run", path(&spec), "--trace", path(&trace), "--format", "json"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let steps = v["steps"].as_array().unwrap();
    assert!(steps[0]["fail_safe"].is_string());
    for s in steps {
        assert_eq!(s["decision"], "Su", "{s}");
    }
    assert_eq!(steps[2]["argmax"], "Su");
}

// --- BIF. ---------------------------------------------------------------------------------

#[test]
fn bif_entries_parents_and_empty_networks() {
    let var = |n: &str| format!("variable {n} {{ type discrete [2] {{ x, y }}; }}\n");
    let cases: Vec<(&str, String, &str)> = vec![
        ("negative", format!("network n {{}}\n{}probability ( a ) {{ table -0.5, 1.5; }}\n", var("a")), "B0017"),
        ("above_one", format!("network n {{}}\n{}probability ( a ) {{ table 2, 0.99; }}\n", var("a")), "B0017"),
        (
            "dup_parent",
            format!(
                "network n {{}}\n{}{}probability ( a ) {{ table 0.5, 0.5; }}\nprobability ( b | a, a ) {{ default 0.5, 0.5; }}\n",
                var("a"),
                var("b")
            ),
            "B0015",
        ),
        ("empty", String::new(), "B0018"),
        ("only_network", "network n {}\n".into(), "B0018"),
    ];
    for (name, text, code) in &cases {
        let f = scratch(&format!("{name}.bif"), text);
        let o = bounded(&["infer", path(&f)]);
        assert_eq!(o.code, Some(2), "{name}: {}", o.stderr);
        assert!(o.stderr.contains(code), "{name}: expected {code}\n{}", o.stderr);
    }
    // 200 one-state parents: refused at the parent limit, at once.
    let mut text = String::from("network n {}\n");
    for k in 0..201 {
        text.push_str(&format!("variable v{k} {{ type discrete [1] {{ s }}; }}\n"));
    }
    let parents: Vec<String> = (1..201).map(|k| format!("v{k}")).collect();
    text.push_str(&format!("probability ( v0 | {} ) {{ default 1; }}\n", parents.join(", ")));
    let f = scratch("many_parents.bif", &text);
    let o = bounded(&["infer", path(&f)]);
    assert_eq!(o.code, Some(2));
    assert!(o.stderr.contains("B0016"), "{}", o.stderr);
}

// --- JSONL evidence files. ----------------------------------------------------------------

#[test]
fn jsonl_duplicate_keys_and_bad_bytes_are_located() {
    let bif = scratch(
        "j.bif",
        "network n {}\nvariable a { type discrete [2] { x, y }; }\nprobability ( a ) { table 0.5, 0.5; }\n",
    );
    let dup = scratch("dup.jsonl", "{\"a\": \"x\"}\n{\"a\": \"x\", \"a\": \"y\"}\n");
    let o = bounded(&["infer", path(&bif), "--evidence-file", path(&dup)]);
    assert_eq!(o.code, Some(2));
    assert!(o.stderr.contains("dup.jsonl:2") && o.stderr.contains("twice"), "{}", o.stderr);
    let bad = std::env::temp_dir().join(format!("sortie-bad-{}.jsonl", std::process::id()));
    std::fs::write(&bad, b"{\"a\": \"x\"}\n{\"a\": \"\xff\"}\n").unwrap();
    let o = bounded(&["infer", path(&bif), "--evidence-file", path(&bad)]);
    assert_eq!(o.code, Some(2));
    assert!(o.stderr.contains(&format!("{}:2", path(&bad))) && o.stderr.contains("UTF-8"), "{}", o.stderr);
}

// --- Images. ------------------------------------------------------------------------------

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A PNG whose header says `w` x `h` gray pixels (the data after it is not needed: the
/// size is refused from the header).
fn png_header(w: u32, h: u32) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 0, 0, 0, 0]);
    out.extend(13u32.to_be_bytes());
    out.extend(&ihdr);
    out.extend(crc32(&ihdr).to_be_bytes());
    // An empty IDAT: the header is complete, the pixel data absent.
    out.extend(0u32.to_be_bytes());
    out.extend(b"IDAT");
    out.extend(crc32(b"IDAT").to_be_bytes());
    out
}

#[test]
fn a_huge_image_is_refused_from_its_header() {
    let dir = std::env::temp_dir().join(format!("sortie-huge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let img = dir.join("huge.png");
    std::fs::write(&img, png_header(16000, 16000)).unwrap();
    let out = std::env::temp_dir().join(format!("sortie-huge-masks-{}", std::process::id()));
    for args in [
        vec!["vision", "saliency", path(&img)],
        vec!["vision", "homography", path(&img), path(&img)],
        vec!["vision", "labels", path(&img), "--threshold", "1"],
        vec!["vision", "motion", "--frames", path(&dir), "--out", path(&out)],
        vec!["vision", "track", "--frames", path(&dir)],
    ] {
        let o = bounded(&args);
        assert_eq!(o.code, Some(2), "{args:?}: {}", o.stderr);
        assert!(o.stderr.contains("above the limit"), "{args:?}: {}", o.stderr);
    }
    // The limit can be raised: then the (truncated) file fails to decode, still exit 2.
    let o = bounded(&["vision", "--max-pixels", "300000000", "saliency", path(&img)]);
    assert_eq!(o.code, Some(2));
    assert!(!o.stderr.contains("above the limit"), "{}", o.stderr);
}

fn synth(dir: &Path, frames: &str) {
    let o = bounded(&["vision", "synth", "--out", path(dir), "--frames", frames, "--seed", "3"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
}

#[test]
fn motion_leaves_no_partial_masks_when_a_later_frame_has_the_wrong_size() {
    let root = std::env::temp_dir().join(format!("sortie-partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let seq = root.join("seq");
    synth(&seq, "4");
    image::GrayImage::new(8, 8).save(seq.join("frame9999.png")).unwrap();
    let out = root.join("masks");
    let o = bounded(&["vision", "motion", "--frames", path(&seq), "--out", path(&out)]);
    assert_eq!(o.code, Some(2));
    assert!(o.stderr.contains("frame9999.png"), "{}", o.stderr);
    assert!(!out.join("frame0000.png").exists(), "no mask before every frame is known good");
}

#[test]
fn a_template_that_fits_nowhere_is_no_match_and_a_tiny_track_stays_in_the_frame() {
    let dir = std::env::temp_dir().join(format!("sortie-tpl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut img = image::GrayImage::new(32, 32);
    img.put_pixel(10, 10, image::Luma([255]));
    img.save(dir.join("img.png")).unwrap();
    let mut tpl = image::GrayImage::new(64, 64);
    tpl.put_pixel(3, 3, image::Luma([200]));
    tpl.save(dir.join("tpl.png")).unwrap();
    let o = bounded(&["vision", "saliency", path(&dir.join("img.png")), "--template", path(&dir.join("tpl.png"))]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(o.stdout.contains("no match"), "{}", o.stdout);
    assert!(!o.stdout.contains("NCC -1"), "{}", o.stdout);
    let frames = dir.join("tiny");
    std::fs::create_dir_all(&frames).unwrap();
    for k in 0..6 {
        let mut f = image::GrayImage::new(4, 4);
        f.put_pixel((k % 4) as u32, 1, image::Luma([255]));
        f.save(frames.join(format!("f{k}.png"))).unwrap();
    }
    let o = bounded(&["vision", "track", "--frames", path(&frames), "--format", "json"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    for f in v.as_array().or_else(|| v["frames"].as_array()).expect("frames") {
        let p = &f["peak"];
        let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        assert!((0.0..4.0).contains(&x) && (0.0..4.0).contains(&y), "peak {p} outside the 4x4 frame");
    }
}

#[test]
fn synth_refuses_non_finite_figures() {
    let dir = std::env::temp_dir().join(format!("sortie-nan-{}", std::process::id()));
    for bad in [["--jitter", "NaN"], ["--jitter", "inf"], ["--noise", "-1"]] {
        let o = bounded(&["vision", "synth", "--out", path(&dir), bad[0], bad[1]]);
        assert_eq!(o.code, Some(2), "{bad:?}: {}", o.stderr);
    }
}

// --- CLI paths: no output over an input. --------------------------------------------------

fn digest(p: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<PathBuf> = if p.is_dir() {
        std::fs::read_dir(p).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect()
    } else {
        vec![p.to_path_buf()]
    };
    files.sort();
    files.into_iter().map(|f| (f.clone(), std::fs::read(&f).unwrap())).collect()
}

#[test]
fn outputs_never_replace_inputs() {
    let root = std::env::temp_dir().join(format!("sortie-over-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let seq = root.join("seq");
    synth(&seq, "3");
    let before = digest(&seq);
    // Masks into the frames directory, or into a directory inside it.
    for out in [seq.clone(), seq.join("masks")] {
        let o = bounded(&["vision", "motion", "--frames", path(&seq), "--out", path(&out)]);
        assert_eq!(o.code, Some(2), "{}", o.stderr);
    }
    // A new sequence over the existing one.
    let o = bounded(&["vision", "synth", "--out", path(&seq), "--frames", "2"]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert_eq!(digest(&seq), before, "the frames are untouched");
    // A plan over its spec, a plot over its trace, witnesses over the spec.
    let spec = root.join("m.mission");
    std::fs::write(&spec, minimal()).unwrap();
    let trace = root.join("t.svg");
    std::fs::write(&trace, "t,hm_alarm\n0,off\n").unwrap();
    let spec_before = digest(&spec);
    let trace_before = digest(&trace);
    assert_eq!(bounded(&["plan", path(&spec), "-o", path(&spec)]).code, Some(2));
    assert_eq!(bounded(&["plan", path(&spec), "-o", &format!("{}/seq/../m.mission", path(&root))]).code, Some(2));
    assert_eq!(bounded(&["run", path(&spec), "--trace", path(&trace), "--plot", path(&trace)]).code, Some(2));
    assert_eq!(bounded(&["check", path(&spec), "--witness", path(&root)]).code, Some(2));
    assert_eq!(digest(&spec), spec_before);
    assert_eq!(digest(&trace), trace_before);
}

// --- Broken pipes end quietly. ------------------------------------------------------------

#[test]
fn a_closed_stdout_ends_quietly() {
    let root = std::env::temp_dir().join(format!("sortie-pipe-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let seq = root.join("seq");
    synth(&seq, "2");
    let frame = seq.join("frame0000.png");
    let bif = scratch(
        "p.bif",
        "network n {}\nvariable a { type discrete [2] { x, y }; }\nprobability ( a ) { table 0.5, 0.5; }\n",
    );
    let out = root.join("m");
    for args in [
        vec!["check", "spec/uav_case_study.mission"],
        vec!["fmt", "spec/uav_case_study.mission"],
        vec!["infer", path(&bif)],
        vec!["run", "spec/uav_case_study.mission", "--trace", "spec/traces/case_study.csv", "--explain"],
        vec!["trace", "spec/uav_case_study.mission", "--slices", "100000"],
        vec!["plan", "spec/uav_case_study.mission"],
        vec!["vision", "labels", path(&frame), "--threshold", "10"],
        vec!["vision", "saliency", path(&frame)],
        vec!["vision", "motion", "--frames", path(&seq), "--out", path(&out)],
        vec!["vision", "track", "--frames", path(&seq)],
    ] {
        let o = bounded_with(&args, |child| drop(child.stdout.take()));
        assert!(o.code == Some(0) || o.signal == Some(13), "{args:?}: {:?} {:?}\n{}", o.code, o.signal, o.stderr);
        assert!(!o.stderr.contains("Broken pipe"), "{args:?}: {}", o.stderr);
    }
}

// --- Scale: the super-linear paths. -------------------------------------------------------

#[test]
fn thousands_of_variables_and_a_long_spec_finish_quickly() {
    let independent: String =
        (0..4090).map(|k| format!("  chance x{k} {{a, b}}\n  x{k} {{ a 0.5 b 0.5 }}\n")).collect();
    let mut chain = String::from("  chance c0 {a, b}\n  c0 { a 0.5 b 0.5 }\n");
    for k in 1..4000 {
        chain.push_str(&format!(
            "  chance c{k} {{a, b}}\n  c{k} | c{} {{\n    a: a 0.9 b 0.1\n    b: a 0.2 b 0.8\n  }}\n",
            k - 1
        ));
    }
    let trace = scratch("scale.csv", "t,hm_alarm\n0,off\n1,on\n");
    for (name, body) in [("independent", independent), ("chain", chain)] {
        let spec =
            scratch(&format!("{name}.mission"), &minimal().replace("network {\n", &format!("network {{\n{body}")));
        for args in [
            vec!["check", path(&spec), "--quiet"],
            vec!["infer", path(&spec)],
            vec!["run", path(&spec), "--trace", path(&trace)],
        ] {
            let o = bounded(&args);
            assert_eq!(o.code, Some(0), "{name} {args:?}: {}", o.stderr);
        }
    }
    let signals: String = (0..200_000).map(|k| format!("signal s{k} \"x\"\n")).collect();
    let spec = scratch(
        "signals.mission",
        &minimal().replace("signal health_monitor", &format!("{signals}signal health_monitor")),
    );
    let o = bounded(&["check", path(&spec), "--quiet"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
}

// --- Flags that would be silently ignored. ------------------------------------------------

#[test]
fn flags_that_do_nothing_in_a_format_are_errors() {
    for args in [
        vec![
            "run",
            "spec/uav_case_study.mission",
            "--trace",
            "spec/traces/case_study.csv",
            "--explain",
            "--format",
            "json",
        ],
        vec!["run", "spec/uav_case_study.mission", "--trace", "spec/traces/case_study.csv", "--marginals"],
    ] {
        let o = bounded(&args);
        assert_eq!(o.code, Some(2), "{args:?}");
        assert!(o.stdout.is_empty());
    }
}
