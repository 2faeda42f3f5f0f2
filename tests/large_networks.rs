//! Networks far larger than the bnlearn references: a 400-variable hidden chain with one
//! noisy sensor per link and evidence on all 200 sensors, so P(e) is about 1e-60. The
//! oracle is the forward-backward recursion on the chain, written out plainly.

use serde_json::Value;
use std::fmt::Write;
use std::process::Command;

const N: usize = 200;

/// Deterministic pseudo-random numbers in [0.05, 0.95), so the test needs no seed plumbing.
fn probs() -> impl FnMut() -> f64 {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        0.05 + 0.9 * ((x >> 11) as f64 / (1u64 << 53) as f64)
    }
}

struct Chain {
    prior: f64,
    stay: Vec<[f64; 2]>,
    emit: Vec<[f64; 2]>,
    seen: Vec<usize>,
}

fn chain() -> Chain {
    let mut r = probs();
    let prior = r();
    // The f64s are printed with 17 significant digits so the BIF holds them exactly.
    let stay = (0..N).map(|_| [r(), r()]).collect();
    let emit = (0..N).map(|_| [r(), r()]).collect();
    let seen = (0..N).map(|i| (i * 7 + i / 3) % 2).collect();
    Chain { prior, stay, emit, seen }
}

fn bif(c: &Chain) -> String {
    let mut s = String::from("network chain {\n}\n");
    for i in 0..N {
        for v in [format!("h{i}"), format!("y{i}")] {
            writeln!(s, "variable {v} {{\n  type discrete [ 2 ] {{ a, b }};\n}}").unwrap();
        }
    }
    writeln!(s, "probability ( h0 ) {{\n  table {:.17e}, {:.17e};\n}}", c.prior, 1.0 - c.prior).unwrap();
    for i in 0..N {
        if i > 0 {
            let [pa, pb] = c.stay[i];
            writeln!(s, "probability ( h{i} | h{} ) {{", i - 1).unwrap();
            writeln!(s, "  (a) {:.17e}, {:.17e};\n  (b) {:.17e}, {:.17e};\n}}", pa, 1.0 - pa, 1.0 - pb, pb).unwrap();
        }
        let [ea, eb] = c.emit[i];
        writeln!(s, "probability ( y{i} | h{i} ) {{").unwrap();
        writeln!(s, "  (a) {:.17e}, {:.17e};\n  (b) {:.17e}, {:.17e};\n}}", ea, 1.0 - ea, 1.0 - eb, eb).unwrap();
    }
    s
}

/// P(h_i | parent) and P(y_i = s | h_i) as the BIF states them.
fn trans(c: &Chain, i: usize, from: usize, to: usize) -> f64 {
    let [pa, pb] = c.stay[i];
    let row = if from == 0 { [pa, 1.0 - pa] } else { [1.0 - pb, pb] };
    row[to]
}

fn emit(c: &Chain, i: usize, h: usize) -> f64 {
    let [ea, eb] = c.emit[i];
    let row = if h == 0 { [ea, 1.0 - ea] } else { [1.0 - eb, eb] };
    row[c.seen[i]]
}

/// Forward-backward with per-step scaling: returns ln P(e) and P(h_i = a | e).
fn oracle(c: &Chain) -> (f64, Vec<f64>) {
    let mut alpha = vec![[0.0; 2]; N];
    let mut scale = vec![0.0; N];
    for i in 0..N {
        for h in 0..2 {
            let before = if i == 0 {
                [c.prior, 1.0 - c.prior][h]
            } else {
                (0..2).map(|g| alpha[i - 1][g] * trans(c, i, g, h)).sum()
            };
            alpha[i][h] = before * emit(c, i, h);
        }
        scale[i] = alpha[i][0] + alpha[i][1];
        alpha[i] = [alpha[i][0] / scale[i], alpha[i][1] / scale[i]];
    }
    let mut beta = vec![[1.0; 2]; N];
    for i in (0..N - 1).rev() {
        for g in 0..2 {
            beta[i][g] =
                (0..2).map(|h| trans(c, i + 1, g, h) * emit(c, i + 1, h) * beta[i + 1][h]).sum::<f64>() / scale[i + 1];
        }
    }
    let post =
        (0..N).map(|i| alpha[i][0] * beta[i][0] / (alpha[i][0] * beta[i][0] + alpha[i][1] * beta[i][1])).collect();
    (scale.iter().map(|s| s.ln()).sum(), post)
}

#[test]
fn a_400_variable_chain_with_p_e_near_1e_minus_60() {
    let c = chain();
    let dir = std::env::temp_dir().join(format!("sortie-large-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("chain.bif");
    std::fs::write(&file, bif(&c)).unwrap();
    let evidence: Vec<String> = (0..N).map(|i| format!("y{i}={}", ["a", "b"][c.seen[i]])).collect();
    let o = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["infer", file.to_str().unwrap(), "--format", "json", "--evidence", &evidence.join(",")])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let got: Value = serde_json::from_slice(&o.stdout).unwrap();
    let (ln_pe, post) = oracle(&c);
    let p_e = got["p_evidence"].as_f64().unwrap();
    assert!(p_e > 1e-75 && p_e < 1e-45, "P(e) = {p_e} is not in the range this test is about");
    assert!((p_e.ln() - ln_pe).abs() <= 1e-9 * ln_pe.abs(), "ln P(e) {} vs {ln_pe}", p_e.ln());
    for (i, want) in post.iter().enumerate() {
        let p = got["marginals"][format!("h{i}")]["a"].as_f64().unwrap();
        assert!((p - want).abs() <= 1e-9, "h{i}: {p} vs {want}");
    }
}
