//! The third hostile round (the hostile-input issue, round 3): one or more generated inputs
//! per root cause the round found, in the order of the issue, each run under `ulimit -v
//! 4000000` and 30 s, asserting the documented outcome. Every case here fails on b345738,
//! the tree before the round's fixes.

mod common;

use common::bounded::{Out, bounded};
use common::scratch;
use sortie::compiled::bundle::{Bundle, Section, checksum};
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> &'static str {
    env!("CARGO_MANIFEST_DIR")
}

fn file(rel: &str) -> String {
    format!("{}/{rel}", root())
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(file(rel)).unwrap()
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A folder of its own for one test.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sortie-round3-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn refused(o: &Out, what: &str, needle: &str) {
    assert_eq!(o.code, Some(2), "{what}: {}{}", o.stdout, o.stderr);
    assert!(o.stderr.contains(needle), "{what}: expected `{needle}` in:\n{}", o.stderr);
}

// --- 1. Outputs never replace a device, and compare with inputs by inode. ----------------

#[test]
fn outputs_write_through_character_devices_and_refuse_other_non_files() {
    let d = dir("devices");
    let spec = file("spec/uav_case_study.mission");
    let trace = file("spec/traces/case_study.csv");
    let asia = file("tests/reference/bnlearn/asia.bif");
    let fifo = d.join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let commands: Vec<Vec<&str>> = vec![
        vec!["graph", &asia, "-o"],
        vec!["export", &asia, "--to", "xdsl", "-o"],
        vec!["import", &asia, "-o"],
        vec!["build", &spec, "-o"],
        vec!["build", &spec, "--emit-c"],
        vec!["run", &spec, "--trace", &trace, "--plot"],
        vec!["plan", &asia, "-o"],
    ];
    for args in &commands {
        // /dev/full: written through (the write fails with ENOSPC), never replaced.
        let mut a = args.clone();
        let plotted = a[0] == "run";
        a.push(if plotted { "/dev/full.svg" } else { "/dev/full" });
        if !plotted {
            let o = bounded(&a);
            assert_eq!(o.code, Some(2), "{a:?}: {}", o.stderr);
            assert!(o.stderr.contains("No space left on device"), "{a:?}: {}", o.stderr);
            let kind = std::fs::metadata("/dev/full").unwrap().file_type();
            assert!(kind.is_char_device(), "{a:?} replaced /dev/full");
        }
        // /dev/null: written through, exit 0, still a device.
        let mut a = args.clone();
        a.push("/dev/null");
        if !plotted {
            let o = bounded(&a);
            assert_eq!(o.code, Some(0), "{a:?}: {}", o.stderr);
            assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        }
        // A FIFO is refused before anything blocks on it.
        let mut a = args.clone();
        let f = if plotted { d.join("fifo.svg") } else { fifo.clone() };
        if plotted {
            assert!(Command::new("mkfifo").arg(&f).status().unwrap().success());
        }
        a.push(p(&f));
        let o = bounded(&a);
        refused(&o, &format!("{a:?}"), "it is a FIFO");
        assert!(std::fs::metadata(&f).unwrap().file_type().is_fifo());
    }
}

#[test]
fn an_output_that_is_an_input_through_a_hard_link_or_another_spelling_is_refused() {
    let d = dir("links");
    let spec = d.join("m.mission");
    std::fs::copy(file("spec/uav_case_study.mission"), &spec).unwrap();
    let link = d.join("hard.mission");
    std::fs::hard_link(&spec, &link).unwrap();
    let o = bounded(&["import", &file("tests/reference/bnlearn/asia.bif"), "-o", p(&link)]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    // Import has no input under that inode; fmt --write of a hard link rewrites its file.
    let before = read("spec/uav_case_study.mission");
    std::fs::copy(file("spec/uav_case_study.mission"), &spec).unwrap();
    std::fs::remove_file(&link).unwrap();
    std::fs::hard_link(&spec, &link).unwrap();
    let trace = d.join("t.csv");
    std::fs::copy(file("spec/traces/case_study.csv"), &trace).unwrap();
    let o = bounded(&["graph", p(&spec), "-o", p(&link)]);
    refused(&o, "graph over a hard link to its input", "is the input");
    assert_eq!(std::fs::read_to_string(&spec).unwrap(), before);
    // The same header spelt two ways.
    std::fs::create_dir_all(d.join("sub")).unwrap();
    let a = d.join("x.h");
    let b = d.join("sub/../x.h");
    let o = bounded(&["build", p(&spec), "-o", p(&a), "--emit-c", p(&b)]);
    refused(&o, "build -o x.h --emit-c sub/../x.h", "the same file");
    assert!(!a.exists());
}

// --- 2. A spec that checks clean flies its own numbers. -----------------------------------

/// The minimal mission with `n` sensors that report `lo` with probability 10^-12 in every
/// state: evidence that says nothing, whose P(e) is 10^-12n.
fn tiny_likelihoods(n: usize) -> (String, String) {
    let mut src = read("spec/examples/minimal.mission");
    let signals: String = (0..n).map(|k| format!("signal sig{k}\n")).collect();
    src = src
        .replace("signal health_monitor \"HM verdict\"\n", &format!("signal health_monitor \"HM verdict\"\n{signals}"));
    let sensors: String = (0..n).map(|k| format!("  sensor s{k} {{lo, hi}} reads sig{k}\n")).collect();
    src = src.replace("  decision scenario {S0, Su}\n", &format!("{sensors}  decision scenario {{S0, Su}}\n"));
    let row = "lo 0.000000000001 hi 0.999999999999";
    let cpts: String =
        (0..n).map(|k| format!("  s{k} | health {{\n    ok: {row}\n    failed: {row}\n  }}\n")).collect();
    src = src.replace("  failure hm_alarm = on\n", &format!("{cpts}  failure hm_alarm = on\n"));
    let header: Vec<String> = (0..n).map(|k| format!("s{k}")).collect();
    let mut trace = format!("t,hm_alarm,{}\n", header.join(","));
    for t in 0..4 {
        trace += &format!("{t},off,{}\n", vec!["lo"; n].join(","));
    }
    (src, trace)
}

#[test]
fn evidence_unlikely_in_every_state_is_filtered_exactly_not_failed_safe() {
    let (src, trace) = tiny_likelihoods(30);
    let spec = scratch("r3_tiny.mission", &src);
    let tr = scratch("r3_tiny.csv", &trace);
    let o = bounded(&["check", p(&spec), "--quiet", "--no-robustness"]);
    assert_eq!(o.code, Some(0), "{}{}", o.stdout, o.stderr);
    // The oracle: the same mission without the uninformative sensors, whose posteriors must
    // be unchanged, and a log-likelihood lower by 30 ln(10^-12) a slice.
    let plain = scratch("r3_plain.csv", "t,hm_alarm\n0,off\n1,off\n2,off\n3,off\n");
    let reference = bounded(&["run", &file("spec/examples/minimal.mission"), "--trace", p(&plain), "--format", "json"]);
    let bin = scratch("r3_tiny.bin", "");
    assert_eq!(bounded(&["build", p(&spec), "-o", p(&bin)]).code, Some(0));
    for input in [p(&spec), p(&bin)] {
        let o = bounded(&["run", input, "--trace", p(&tr), "--format", "json"]);
        assert_eq!(o.code, Some(0), "{input}: {}", o.stderr);
        let got: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
        let want: serde_json::Value = serde_json::from_str(&reference.stdout).unwrap();
        for (t, (g, w)) in got["steps"].as_array().unwrap().iter().zip(want["steps"].as_array().unwrap()).enumerate() {
            assert!(g.get("fail_safe").is_none(), "{input} t={t} failed safe: {g}");
            for s in ["S0", "Su"] {
                let (a, b) = (g["posterior"][s].as_f64().unwrap(), w["posterior"][s].as_f64().unwrap());
                assert!((a - b).abs() < 1e-12, "{input} t={t} {s}: {a} vs {b}");
            }
            let shift = 30.0 * (t as f64 + 1.0) * 1e-12f64.ln();
            let (a, b) = (g["log_likelihood"].as_f64().unwrap(), w["log_likelihood"].as_f64().unwrap() + shift);
            assert!((a - b).abs() < 1e-9 * b.abs(), "{input} t={t}: loglik {a} vs {b}");
            assert!(g["prediction"]["S0"].as_f64().unwrap().is_finite());
        }
    }
}

#[test]
fn a_renormalised_row_that_holds_a_subnormal_entry_is_refuted_with_its_location() {
    // Each literal is in range, but the row is divided by its sum, 1.0009.
    let src = read("spec/examples/minimal.mission")
        .replace(
            "initial health { ok 0.99 failed 0.01 }",
            "initial health { ok 1.0009 failed 2.2250738585072014e-308 }",
        )
        .replace("  horizon 10\n", "  horizon 10\n  tolerance 0.001\n");
    let spec = scratch("r3_subnormal.mission", &src);
    let o = bounded(&["check", p(&spec), "--format", "json", "--no-robustness"]);
    assert_eq!(o.code, Some(1), "{}{}", o.stdout, o.stderr);
    let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    let refuted: Vec<&serde_json::Value> =
        v["obligations"].as_array().unwrap().iter().filter(|o| o["status"] == "refuted").collect();
    assert_eq!(refuted.len(), 1, "{refuted:?}");
    assert_eq!(refuted[0]["id"], "unit_interval:dbn.health@initial");
    assert_eq!(refuted[0]["counterexample"]["state"], "failed");
    assert!(refuted[0]["message"].as_str().unwrap().contains("smallest normal f64"));
    let trace = scratch("r3_sub.csv", "t,hm_alarm\n0,on\n");
    refused(&bounded(&["run", p(&spec), "--trace", p(&trace)]), "run", "refuted obligations");
}

// --- 3. Unknown is its own verdict. ---------------------------------------------------------

#[test]
fn an_unknown_safety_claim_is_exit_3_and_the_flying_commands_refuse_it() {
    let spec = file("spec/examples/patrol_30.mission");
    let o = bounded(&["check", &spec, "--quiet", "--no-robustness"]);
    assert_eq!(o.code, Some(3), "{}", o.stdout);
    assert!(o.stdout.contains("unknown  su_on_failure:dbn"), "{}", o.stdout);
    let junit = bounded(&["check", &spec, "--format", "junit", "--no-robustness"]);
    assert_eq!(junit.code, Some(3));
    let doc = roxmltree::Document::parse(&junit.stdout).unwrap();
    let case = doc.descendants().find(|n| n.attribute("name") == Some("su_on_failure:dbn")).unwrap();
    let failure = case.children().find(|n| n.has_tag_name("failure")).expect("a failure element");
    assert_eq!(failure.attribute("type"), Some("unknown"));
    let bin = scratch("r3_patrol.bin", "");
    let trace = scratch("r3_patrol.csv", "t\n0\n");
    for args in [vec!["build", &spec, "-o", p(&bin)], vec!["run", &spec, "--trace", p(&trace)]] {
        let o = bounded(&args);
        refused(&o, &format!("{args:?}"), "safety claims are unknown");
        assert!(o.stderr.contains("su_on_failure:dbn"), "{}", o.stderr);
        let mut allowed = args.clone();
        allowed.push("--allow-unknown");
        let o = bounded(&allowed);
        assert_eq!(o.code, Some(0), "{allowed:?}: {}", o.stderr);
    }
}

// --- 4. One well-formedness gate for every input language. ---------------------------------

#[test]
fn infer_refuses_cyclic_negative_and_duplicate_state_networks_in_every_language() {
    // XDSL: asia's `tub` made a parent of `asia`, which is its own parent's parent.
    let xdsl = read("tests/interop/asia_pgmpy.xdsl");
    let at = xdsl.find("<cpt id=\"asia\">").unwrap();
    let end = at + xdsl[at..].find("<probabilities>").unwrap();
    let mut cyclic = xdsl.clone();
    cyclic.replace_range(end..end, "<parents>tub</parents>\n            ");
    let table = "0.0100000000000000 0.9900000000000000</probabilities>";
    let t = end + cyclic[end..].find(table).unwrap();
    cyclic.replace_range(t..t + table.len(), "0.01 0.99 0.01 0.99</probabilities>");
    let cyc = scratch("r3_cyclic.xdsl", &cyclic);
    refused(&bounded(&["infer", p(&cyc)]), "cyclic XDSL", "cycle");
    let neg = scratch(
        "r3_negative.mission",
        "network {\n  chance a {x, y}\n  chance b {x, y}\n  a { x -0.5 y 1.5 }\n  b | a {\n    x: x 0.5 y 0.5\n    y: x 0.5 y 0.5\n  }\n}\n",
    );
    for cmd in ["infer", "graph", "export"] {
        let mut args = vec![cmd, p(&neg)];
        if cmd == "export" {
            args.extend(["--to", "bif"]);
        }
        refused(&bounded(&args), &format!("{cmd} negative"), "outside [0, 1]");
    }
    let dup = scratch(
        "r3_dup.bif",
        "network x { }\nvariable A { type discrete [ 2 ] { a, a }; }\nprobability ( A ) { table 0.5, 0.5; }\n",
    );
    for cmd in ["infer", "export"] {
        let mut args = vec![cmd, p(&dup)];
        if cmd == "export" {
            args.extend(["--to", "xdsl"]);
        }
        refused(&bounded(&args), &format!("{cmd} duplicate states"), "B0019");
    }
}

// --- 5. One number reader. -------------------------------------------------------------------

#[test]
fn numbers_outside_the_grammar_are_errors_in_all_three_languages() {
    let bif = |p0: &str| {
        format!(
            "network x {{ }}\nvariable A {{ type discrete [ 2 ] {{ a, b }}; }}\nprobability ( A ) {{ table {p0}, 0.5; }}\n"
        )
    };
    for bad in ["0.5_", "1_0e-1", "5e-9223372036854775808"] {
        let f = scratch("r3_num.bif", &bif(bad));
        refused(&bounded(&["infer", p(&f)]), bad, "B0007");
    }
    let spec = read("spec/examples/minimal.mission").replace("failed 0.01 }", "failed 1e-9223372036854775808 }");
    let f = scratch("r3_num.mission", &spec);
    refused(&bounded(&["check", p(&f)]), "spec exponent", "E0100");
    let xdsl = read("tests/interop/asia_pgmpy.xdsl");
    let at = xdsl.find("<probabilities>").unwrap() + "<probabilities>".len();
    let mut x = xdsl.clone();
    x.replace_range(at..at + 4, "0.0_1");
    let f = scratch("r3_num.xdsl", &x);
    refused(&bounded(&["infer", p(&f)]), "XDSL underscore", "X0005");
}

// --- 6. XDSL text cannot become spec text. --------------------------------------------------

#[test]
fn xdsl_names_and_properties_cannot_inject_into_the_imported_spec() {
    let xdsl = read("tests/interop/asia_pgmpy.xdsl")
        .replace("<name>asia</name>", "<name>asia /* x</name>")
        .replace("<name>smoke</name>", "<name>y */ smoke&#10;chance EVIL {e}</name>")
        .replace("<name>tub</name>", "<name>t\r\nchance EVIL2 {e}</name>");
    let f = scratch("r3_evil.xdsl", &xdsl);
    let o = bounded(&["import", p(&f)]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert!(!o.stdout.lines().any(|l| l.trim_start().starts_with("chance EVIL")), "{}", o.stdout);
    let inf = bounded(&["infer", p(&f), "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&inf.stdout).unwrap();
    assert_eq!(v["marginals"].as_object().unwrap().len(), 8, "{}", inf.stdout);
    // A `sortie_reads` property, as `export` writes them, holding spec text.
    let with_reads = bounded(&["export", &file("spec/uav_case_study.mission"), "--to", "xdsl"]).stdout;
    let at = with_reads.find("id=\"sortie_reads\">").map(|k| k + "id=\"sortie_reads\">".len());
    let Some(at) = at else { panic!("the exported case study has a sortie_reads property") };
    let end = at + with_reads[at..].find('<').unwrap();
    let mut forged = with_reads.clone();
    forged.replace_range(at..end, "task\n  chance EVIL {e}");
    let f = scratch("r3_reads.xdsl", &forged);
    refused(&bounded(&["import", p(&f), "--as-network"]), "sortie_reads injection", "X0010");
}

// --- 7. Deep XML. ------------------------------------------------------------------------------

#[test]
fn deeply_nested_xml_is_refused_before_it_is_parsed() {
    let deep = format!(
        "<?xml version=\"1.0\"?><smile><nodes>{}{}</nodes></smile>",
        "<a>".repeat(20_000),
        "</a>".repeat(20_000)
    );
    let f = scratch("r3_deep.xdsl", &deep);
    for args in
        [vec!["import", p(&f)], vec!["infer", p(&f)], vec!["graph", p(&f)], vec!["export", p(&f), "--to", "bif"]]
    {
        refused(&bounded(&args), &format!("{args:?}"), "nested deeper than 256");
    }
}

// --- 8. Small inputs that took minutes. ------------------------------------------------------

#[test]
fn small_inputs_with_huge_expansions_end_quickly() {
    let start = Instant::now();
    let digits = format!("0.{}", "3".repeat(20_000_000));
    let f = scratch(
        "r3_digits.bif",
        &format!(
            "network x {{ }}\nvariable A {{ type discrete [ 2 ] {{ a, b }}; }}\nprobability ( A ) {{ table {digits}, 0.5; }}\n"
        ),
    );
    refused(&bounded(&["infer", p(&f)]), "20M digits", "the limit is 1000");
    // 4,000 tables of 16 parents, each one `default` row: 2^26 expanded entries is the limit.
    let mut bif = String::from("network big { }\n");
    for i in 0..4000 {
        bif += &format!("variable v{i} {{ type discrete [ 2 ] {{ a, b }}; }}\n");
    }
    for i in 0..16 {
        bif += &format!("probability ( v{i} ) {{ table 0.5, 0.5; }}\n");
    }
    for i in 16..4000 {
        let ps: Vec<String> = (i - 16..i).map(|j| format!("v{j}")).collect();
        bif += &format!("probability ( v{i} | {} ) {{ default 0.5, 0.5; }}\n", ps.join(", "));
    }
    let f = scratch("r3_default.bif", &bif);
    for args in [vec!["infer", p(&f)], vec!["import", p(&f)], vec!["export", p(&f), "--to", "xdsl"]] {
        refused(&bounded(&args), &format!("{args:?}"), "entries in all");
    }
    // 4,000 ids that collide after renaming (a network holds at most 4,096 variables;
    // the library test collides 30,000); renaming is linear and stays within 128 bytes.
    let mut x = String::from("<?xml version=\"1.0\"?>\n<smile version=\"1.0\" id=\"n\">\n<nodes>\n");
    let long = "x".repeat(125);
    for k in 0..4_000u32 {
        let code: String = (0..12).map(|b| if k >> b & 1 == 1 { '-' } else { '+' }).collect();
        let id = if k % 2 == 0 { format!("{long}{code}") } else { format!("n{code}") };
        x += &format!(
            "<cpt id=\"{id}\"><state id=\"a\" /><state id=\"b\" /><probabilities>0.5 0.5</probabilities></cpt>\n"
        );
    }
    x += "</nodes>\n</smile>\n";
    let f = scratch("r3_collide.xdsl", &x);
    let o = bounded(&["import", p(&f)]);
    assert_eq!(o.code, Some(0), "{}", o.stderr.lines().take(5).collect::<Vec<_>>().join("\n"));
    for line in o.stdout.lines().filter(|l| l.starts_with("  chance ")) {
        let name = line["  chance ".len()..].split_whitespace().next().unwrap();
        assert!(name.len() <= 128, "{} bytes", name.len());
    }
    assert!(start.elapsed() < Duration::from_secs(90));
}

#[test]
fn a_stray_frame_number_and_a_day_long_timeline_are_refused_not_flown() {
    let d = dir("frames");
    let cam = d.join("front");
    std::fs::create_dir_all(&cam).unwrap();
    let frame = image::GrayImage::new(64, 48);
    frame.save(cam.join("frame000000000000000000.png")).unwrap();
    frame.save(cam.join("frame999999999999999999.png")).unwrap();
    let spec = file("spec/uav_case_study.mission");
    let arg = format!("front={}", p(&cam));
    refused(&bounded(&["fly", &spec, "--camera", &arg]), "a stray frame number", "pass --slices N");
    let tl = scratch("r3_day.csv", "start,end,event,what\n0,86400,flight,\n");
    let out = d.join("synth");
    let o = bounded(&["vision", "synth", "--mission", &spec, "--timeline", p(&tl), "--out", p(&out)]);
    refused(&o, "a day of frames", "more than the limit");
    assert!(!out.exists(), "nothing is written");
}

// --- 9. Names that would break other formats. ------------------------------------------------

/// Whether every `"` that opens a DOT string has its closing `"` (an escaped `\"` does not
/// close; `\\` is one backslash).
fn dot_balanced(text: &str) -> bool {
    let mut inside = false;
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        match (inside, c) {
            (true, '\\') => {
                chars.next();
            }
            (_, '"') => inside = !inside,
            (true, '\n') => return false,
            _ => {}
        }
    }
    !inside
}

#[test]
fn names_with_quotes_backslashes_and_control_characters_stay_inside_their_format() {
    let bif = "network x { }\nvariable A\\\"b\u{1} { type discrete [ 2 ] { a, b }; }\nvariable C { type discrete [ 2 ] { a, b }; }\nprobability ( A\\\"b\u{1} ) { table 0.5, 0.5; }\nprobability ( C | A\\\"b\u{1} ) { (a) 0.5, 0.5; (b) 0.5, 0.5; }\n";
    let f = scratch("r3_names.bif", bif);
    let dot = bounded(&["graph", p(&f), "--format", "dot"]);
    assert_eq!(dot.code, Some(0), "{}", dot.stderr);
    assert!(dot_balanced(&dot.stdout), "{}", dot.stdout);
    let svg = bounded(&["graph", p(&f)]);
    assert_eq!(svg.code, Some(0), "{}", svg.stderr);
    roxmltree::Document::parse(&svg.stdout).expect("valid SVG");
    let xdsl = bounded(&["export", p(&f), "--to", "xdsl"]);
    assert_eq!(xdsl.code, Some(0), "{}", xdsl.stderr);
    roxmltree::Document::parse(&xdsl.stdout).expect("valid XDSL");
    // A path with a control character in JUnit, and one with `*/` in the C header comment.
    let d = dir("paths");
    let odd = d.join("a\u{1}b */ int injected;");
    std::fs::create_dir_all(&odd).unwrap();
    let spec = odd.join("m.mission");
    std::fs::copy(file("spec/examples/minimal.mission"), &spec).unwrap();
    let junit = bounded(&["check", p(&spec), "--format", "junit", "--no-robustness"]);
    roxmltree::Document::parse(&junit.stdout).expect("valid JUnit");
    let header = d.join("m.h");
    assert_eq!(bounded(&["build", p(&spec), "--emit-c", p(&header)]).code, Some(0));
    let cc = Command::new("gcc")
        .args(["-fsyntax-only", "-Wall", "-Werror", "-x", "c", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn();
    if let Ok(mut cc) = cc {
        use std::io::Write;
        let text = format!("#include \"{}\"\nint main(void) {{ return (int)sortie_mission[0] - 'S'; }}\n", p(&header));
        cc.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
        let out = cc.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
}

// --- 10. Encodings. ------------------------------------------------------------------------------

#[test]
fn latin1_xml_utf16_with_a_mark_and_a_utf8_mark_read_as_their_text() {
    let utf8 = read("tests/interop/asia_pgmpy.xdsl");
    let want = bounded(&["infer", &file("tests/interop/asia_pgmpy.xdsl"), "--format", "json"]).stdout;
    // ISO-8859-1, as GeNIe writes it, with a display name outside ASCII.
    let latin: String = utf8
        .replacen("<?xml version=\"1.0\" encoding=\"utf-8\"?>", "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>", 1)
        .replace("<name>asia</name>", "<name>asia \u{e9}t\u{e9}</name>");
    assert!(latin.contains("ISO-8859-1"), "the fixture's declaration changed");
    let bytes: Vec<u8> = latin.chars().map(|c| u8::try_from(u32::from(c)).unwrap()).collect();
    let f1 = scratch("r3_latin.xdsl", "");
    std::fs::write(&f1, &bytes).unwrap();
    let mut utf16 = vec![0xFF, 0xFE];
    utf16.extend(utf8.encode_utf16().flat_map(u16::to_le_bytes));
    let f2 = scratch("r3_utf16.xdsl", "");
    std::fs::write(&f2, &utf16).unwrap();
    for f in [&f1, &f2] {
        let o = bounded(&["infer", p(f), "--format", "json"]);
        assert_eq!(o.code, Some(0), "{}", o.stderr);
        assert_eq!(o.stdout, want);
    }
    let mut bom = vec![0xEF, 0xBB, 0xBF];
    bom.extend(read("tests/reference/bnlearn/asia.bif").bytes());
    let f3 = scratch("r3_bom.bif", "");
    std::fs::write(&f3, &bom).unwrap();
    let o = bounded(&["infer", p(&f3), "--format", "json"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert_eq!(o.stdout, bounded(&["infer", &file("tests/reference/bnlearn/asia.bif"), "--format", "json"]).stdout);
}

// --- 11. simulate --merge checks its shards. ----------------------------------------------------

#[test]
fn merging_refuses_repeated_missing_and_edited_shards() {
    let spec = file("tests/simulate/hmm.mission");
    let mut shards = Vec::new();
    for k in 1..=3 {
        let o = bounded(&[
            "simulate",
            &spec,
            "--missions",
            "300",
            "--slices",
            "20",
            "--shard",
            &format!("{k}/3"),
            "--format",
            "json",
        ]);
        assert_eq!(o.code, Some(0), "{}", o.stderr);
        shards.push(scratch(&format!("r3_shard{k}.json"), &o.stdout));
    }
    let [a, b, c] = [p(&shards[0]), p(&shards[1]), p(&shards[2])];
    let whole = bounded(&["simulate", &spec, "--missions", "300", "--slices", "20", "--format", "json"]);
    let merged = bounded(&["simulate", "--merge", a, b, c, "--format", "json"]);
    assert_eq!(merged.code, Some(0), "{}", merged.stderr);
    let (m, w): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(&merged.stdout).unwrap(), serde_json::from_str(&whole.stdout).unwrap());
    assert_eq!(m["summary"], w["summary"]);
    refused(&bounded(&["simulate", "--merge", a, a, b, c]), "a shard twice", "overlap");
    refused(&bounded(&["simulate", "--merge", a, c]), "a missing shard", "a shard is missing");
    let mut edited: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(a).unwrap()).unwrap();
    edited["summary"]["never"] = serde_json::json!(5000);
    let e = scratch("r3_edited.json", &edited.to_string());
    refused(&bounded(&["simulate", "--merge", p(&e), b, c]), "edited counts", "inconsistent counts");
    edited["summary"]["slices"] = serde_json::json!(u64::MAX);
    let e = scratch("r3_wrapped.json", &edited.to_string());
    refused(&bounded(&["simulate", "--merge", p(&e), b, c]), "wrapping counts", "inconsistent counts");
}

// --- 12. Overwrites, partial files and interrupted runs. ----------------------------------------

#[test]
fn generators_never_replace_a_users_files_or_frames() {
    let d = dir("overwrites");
    let spec = d.join("m.mission");
    std::fs::copy(file("spec/uav_case_study.mission"), &spec).unwrap();
    std::fs::write(d.join("README.md"), "mine").unwrap();
    for cmd in ["vectors", "fpga"] {
        refused(&bounded(&[cmd, p(&spec), "--out", p(&d)]), cmd, "holds the input");
        let user = d.join("user");
        std::fs::create_dir_all(&user).unwrap();
        std::fs::write(user.join("README.md"), "mine").unwrap();
        refused(&bounded(&[cmd, p(&spec), "--out", p(&user)]), cmd, "sortie did not write");
        assert_eq!(std::fs::read_to_string(user.join("README.md")).unwrap(), "mine");
    }
    // A second run replaces sortie's own output whole.
    let v = d.join("v");
    for _ in 0..2 {
        assert_eq!(bounded(&["vectors", p(&spec), "--out", p(&v)]).code, Some(0));
    }
    assert!(v.join(".sortie-output").is_file() && v.join("vectors.json").is_file());
    // fly --plot among the frames it reads.
    let frames = d.join("frames");
    let tl = file("spec/traces/case_study_timeline.csv");
    let o = bounded(&[
        "vision",
        "synth",
        "--mission",
        p(&spec),
        "--timeline",
        &tl,
        "--out",
        p(&frames),
        "--width",
        "64",
        "--height",
        "48",
    ]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let plot = frames.join("front/frame000000.png");
    let before = std::fs::read(&plot).unwrap();
    let cam = format!("front={}", p(&frames.join("front")));
    refused(
        &bounded(&["fly", p(&spec), "--camera", &cam, "--plot", p(&plot)]),
        "plot over a frame",
        "inside the input directory",
    );
    assert_eq!(std::fs::read(&plot).unwrap(), before);
}

/// Starts `sortie args`, waits `after`, sends `signal`, and waits for it to end.
fn interrupt(args: &[&str], after: Duration, signal: i32) -> std::process::ExitStatus {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    // Safety: kill(2) on the child we spawned.
    unsafe {
        libc::kill(child.id() as libc::pid_t, signal);
    }
    child.wait().unwrap()
}

#[test]
fn interrupted_runs_leave_no_partial_outputs() {
    let d = dir("signals");
    let spec = file("spec/uav_case_study.mission");
    let tl = scratch("r3_long.csv", "start,end,event,what\n0,300,flight,\n");
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGKILL] {
        let out = d.join(format!("synth{signal}"));
        interrupt(
            &["vision", "synth", "--mission", &spec, "--timeline", p(&tl), "--out", p(&out)],
            Duration::from_millis(700),
            signal,
        );
        assert!(!out.exists(), "signal {signal}: a partial {} was left", out.display());
    }
    // The truth of a long trace: absent, or whole (every line complete).
    let truth = d.join("truth.csv");
    let status = interrupt(
        &["trace", &spec, "--slices", "100000000", "--truth", p(&truth)],
        Duration::from_millis(1500),
        libc::SIGTERM,
    );
    assert!(!status.success());
    assert!(!truth.exists(), "a cut truth file was left");
    let leftovers: Vec<_> =
        std::fs::read_dir(&d).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().contains(".tmp")).collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

// --- 13. Forged bundles with a recomputed checksum. ----------------------------------------------

#[test]
fn forged_bundles_are_refused_with_an_offset_even_with_a_valid_checksum() {
    let d = dir("bundles");
    let bin = d.join("m.bin");
    assert_eq!(bounded(&["build", &file("spec/uav_case_study.mission"), "-o", p(&bin)]).code, Some(0));
    let good = std::fs::read(&bin).unwrap();
    let aligned = sortie::bundle::AlignedBytes::new(&good);
    let bundle = Bundle::<f64>::from_bytes(aligned.as_bytes()).unwrap();
    let (scalars, _) = bundle.section(Section::Scalars);
    let (outputs, _) = bundle.section(Section::TransitionOutputs);
    let (params, _) = bundle.section(Section::TransitionParams);
    let trace = file("spec/traces/case_study.csv");
    let word = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
    let forge = |edit: &dyn Fn(&mut Vec<u8>), name: &str| {
        let mut b = good.clone();
        edit(&mut b);
        let crc = checksum(&b);
        b[20..24].copy_from_slice(&crc.to_le_bytes());
        let f = d.join(name);
        std::fs::write(&f, &b).unwrap();
        let o = bounded(&["run", p(&f), "--trace", &trace]);
        refused(&o, name, "invalid bundle at byte");
    };
    // Scalars 3 and 4 are the roots of the two plans.
    for (k, name) in [(3usize, "root_initial.bin"), (4, "root_transition.bin")] {
        forge(
            &|b: &mut Vec<u8>| {
                let at = scalars + 4 * k;
                let r = word(b, at);
                b[at..at + 4].copy_from_slice(&(r - 1).to_le_bytes());
            },
            name,
        );
    }
    forge(
        &|b: &mut Vec<u8>| {
            let (x, y) = (word(b, outputs), word(b, outputs + 4));
            b[outputs..outputs + 4].copy_from_slice(&y.to_le_bytes());
            b[outputs + 4..outputs + 8].copy_from_slice(&x.wrapping_add(1).to_le_bytes());
        },
        "output.bin",
    );
    forge(&|b: &mut Vec<u8>| b[params..params + 8].copy_from_slice(&f64::from_bits(1).to_le_bytes()), "subnormal.bin");
    // A sparse file of 3 GB behind the magic: refused from its header, nothing allocated.
    let sparse = d.join("sparse.bin");
    let f = std::fs::File::create(&sparse).unwrap();
    f.set_len(3 << 30).unwrap();
    use std::io::Write;
    (&f).write_all(b"SRTMISN\0").unwrap();
    refused(
        &bounded(&["run", p(&sparse), "--trace", &trace]),
        "a sparse 3 GB bundle",
        "invalid bundle at byte 16: the bundle declares 0 bytes",
    );
    std::fs::remove_file(&sparse).unwrap();
}

// --- 14. check time grows gently with scenarios. -------------------------------------------------

#[test]
fn a_mission_of_128_scenarios_checks_within_the_time_limit() {
    let spec = scratch("r3_scenarios.mission", &common::scenarios::mission(128));
    let o = bounded(&["check", p(&spec), "--quiet"]);
    assert_eq!(o.code, Some(0), "{}{}", o.stdout, o.stderr);
    assert!(o.stdout.contains("0 refuted, 0 unknown"), "{}", o.stdout);
}
