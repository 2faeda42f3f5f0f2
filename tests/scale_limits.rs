//! A network too large to compile is refused from the elimination order's estimate, before
//! any table or circuit node is allocated, with the estimate and the limit in the message.
//! The network: an n x n grid of binary variables, each with its upper and left neighbours
//! as parents: CPTs of 8 entries, a junction tree with cliques of about 2^n entries.

mod common;

use approx::assert_abs_diff_eq;
use sortie::infer::{DEFAULT_MAX_ENTRIES, PlanForm, StaticEngine};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread, so tests running in parallel do not count each other's allocations:
    // the bytes live now and the most live since the last reset.
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn add(n: isize) {
    let _ = LIVE.try_with(|l| {
        l.set(l.get() + n);
        let _ = PEAK.try_with(|p| p.set(p.get().max(l.get())));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        add(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        add(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        add(new_size as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn grid(n: usize) -> String {
    let name = |r: usize, c: usize| format!("g{r}_{c}");
    let mut s = String::from("network grid {\n}\n");
    for r in 0..n {
        for c in 0..n {
            s += &format!("variable {} {{\n  type discrete [ 2 ] {{ lo, hi }};\n}}\n", name(r, c));
        }
    }
    for r in 0..n {
        for c in 0..n {
            let parents: Vec<String> =
                [(r > 0).then(|| name(r - 1, c)), (c > 0).then(|| name(r, c - 1))].into_iter().flatten().collect();
            if parents.is_empty() {
                s += &format!("probability ( {} ) {{\n  table 0.4, 0.6;\n}}\n", name(r, c));
            } else {
                s += &format!("probability ( {} | {} ) {{\n  default 0.3, 0.7;\n}}\n", name(r, c), parents.join(", "));
            }
        }
    }
    s
}

#[test]
fn a_network_over_the_entry_limit_is_refused_before_its_plan_is_allocated() {
    let net = sortie::bif::parse_bif(&grid(40)).expect("the grid reads").network;
    let before = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(before));
    let refused = StaticEngine::with_form(&net, PlanForm::Auto, DEFAULT_MAX_ENTRIES);
    let peak = PEAK.with(Cell::get) - before;
    let Err(e) = refused else { panic!("a 40 x 40 grid compiled") };
    assert!(e.estimate > DEFAULT_MAX_ENTRIES && e.limit == DEFAULT_MAX_ENTRIES, "{e}");
    // Orders are searched on scopes alone, each only until it passes the limit: a few
    // megabytes at most, against the 2^40 entries (8 TiB of f64) of the grid's cliques.
    assert!(peak < 16 << 20, "refusing held {peak} bytes at once");
    let text = e.to_string();
    assert!(text.contains(&e.estimate.to_string()) && text.contains("the limit is 2147483648"), "{text}");
    assert!(text.contains("--max-entries"), "{text}");
}

#[test]
fn the_cli_refuses_it_with_the_estimate_and_a_raised_limit_admits_a_smaller_grid() {
    let path = common::scratch("grid40.bif", &grid(40));
    let o = common::sortie(&["infer", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stdout));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("clique entries") && err.contains("the limit is 2147483648"), "{err}");
    // Raising the total limit past its cliques still refuses it: one clique of the factor
    // plan holds at most 2^32 entries.
    let o = common::sortie(&["infer", path.to_str().unwrap(), "--max-entries", "18446744073709551615"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("the factor plan's limit is 4294967296 entries a clique"), "{err}");
    // A 12 x 12 grid needs about 10^5 entries: refused under a limit of 1000, answered
    // under the default, on the factor plan, with P(e) = 1 and normalised marginals.
    let path = common::scratch("grid12.bif", &grid(12));
    let p = path.to_str().unwrap();
    let o = common::sortie(&["infer", p, "--max-entries", "1000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("the limit is 1000"));
    let o = common::sortie(&["infer", p, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_abs_diff_eq!(v["p_evidence"].as_f64().unwrap(), 1.0, epsilon = 1e-12);
    let m = &v["marginals"]["g11_11"];
    assert_abs_diff_eq!(m["lo"].as_f64().unwrap() + m["hi"].as_f64().unwrap(), 1.0, epsilon = 1e-12);
    // Every variable but the corner has the row 0.3 / 0.7 whatever its parents.
    assert_abs_diff_eq!(m["lo"].as_f64().unwrap(), 0.3, epsilon = 1e-12);
}

/// `sortie plan` builds the whole scalar circuit, so it checks the estimate first: a
/// 40 x 40 grid is refused with the estimate and the limit (2^24 by default), a 12 x 12
/// grid is refused under `--max-entries 1000` and dumped under the default.
#[test]
fn sortie_plan_refuses_a_circuit_over_the_limit() {
    let path = common::scratch("grid40_plan.bif", &grid(40));
    let o = common::sortie(&["plan", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("clique entries") && err.contains("the limit is 16777216"), "{err}");
    let path = common::scratch("grid12_plan.bif", &grid(12));
    let o = common::sortie(&["plan", path.to_str().unwrap(), "--max-entries", "1000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("the limit is 1000"));
    let o = common::sortie(&["plan", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("\nkind static\n"));
}

/// The size limits' diagnostics, rendered as in their golden files under tests/limits/
/// (the inputs are generated: megabytes no one should check in). `UPDATE_EXPECT=1 cargo
/// test --test scale_limits` rewrites them.
#[test]
fn the_size_limits_render_as_their_golden_files() {
    let minimal =
        std::fs::read_to_string(format!("{}/spec/examples/minimal.mission", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let too_large = format!("{minimal}//{}\n", "x".repeat(4 << 20));
    let vars: String = (0..4097).map(|i| format!("  chance v{i} {{a, b}}\n")).collect();
    let many = minimal.replacen("network {\n", &format!("network {{\n{vars}"), 1);
    let bif: String = std::iter::once("network big {\n}\n".to_string())
        .chain((0..4097).map(|i| format!("variable v{i} {{\n  type discrete [ 1 ] {{ s }};\n}}\n")))
        .collect();
    let spec = |name: &str, src: &str| {
        let c = sortie::pipeline::check_source(src);
        assert!(c.has_errors(), "{name}");
        sortie::spec::render::render(name, src, &c.diagnostics)
    };
    let cases = [
        ("too_large", spec("too_large.mission", &too_large)),
        ("too_many_variables", spec("too_many_variables.mission", &many)),
        ("too_many_bif_variables", {
            let d = sortie::bif::parse_bif(&bif).expect_err("refused");
            sortie::spec::render::render("too_many_variables.bif", &bif, &[d])
        }),
    ];
    for (name, got) in cases {
        let path = format!("{}/tests/limits/{name}.expect", env!("CARGO_MANIFEST_DIR"));
        if std::env::var_os("UPDATE_EXPECT").is_some() {
            std::fs::create_dir_all(format!("{}/tests/limits", env!("CARGO_MANIFEST_DIR"))).unwrap();
            std::fs::write(&path, &got).unwrap();
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap_or_default(), got, "{name} (UPDATE_EXPECT=1 rewrites it)");
    }
}
