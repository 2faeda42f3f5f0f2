//! The cargo-fuzz target's body (`sortie::pipeline::fuzz_front_half`) on stable, for a
//! fixed budget: every spec under `spec/` and `fuzz/corpus/parse_spec/` as it is, then
//! seeded mutations of them (byte flips, insertions, deletions, splices).

use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn corpus() -> Vec<Vec<u8>> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "mission")
                || p.parent().is_some_and(|d| d.ends_with("parse_spec"))
            {
                out.push(p);
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    walk(&root.join("spec"), &mut files);
    walk(&root.join("fuzz/corpus/parse_spec"), &mut files);
    files.sort();
    // The 30-variable example is large; the mutations use the smaller seeds.
    files.into_iter().filter_map(|f| std::fs::read(f).ok()).filter(|b| b.len() < 200_000).collect()
}

#[test]
fn the_corpus_replays_without_a_panic() {
    let seeds = corpus();
    assert!(seeds.len() >= 40, "the corpus has {} seeds", seeds.len());
    for s in &seeds {
        sortie::pipeline::fuzz_front_half(s);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn mutated_seeds_never_panic(seed in any::<prop::sample::Index>(), edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..4), 1..12)) {
        let seeds = corpus();
        let mut data = seeds[seed.index(seeds.len())].clone();
        for (at, byte, op) in edits {
            if data.is_empty() {
                data.push(byte);
                continue;
            }
            let k = at.index(data.len());
            match op {
                0 => data[k] = byte,
                1 => data.insert(k, byte),
                2 => { data.remove(k); }
                _ => {
                    let other = &seeds[at.index(seeds.len())];
                    let j = at.index(other.len().max(1)).min(other.len());
                    data.splice(k.., other[j..].iter().copied());
                }
            }
        }
        sortie::pipeline::fuzz_front_half(&data);
    }
}
