//! The trace reader never panics, whatever the text: arbitrary bytes, token soup built
//! from the case study's names, and mutations of a valid trace all end in rows or a
//! located error.

mod common;

use proptest::prelude::*;
use sortie::engine::trace::TraceReader;

const NOMINAL: &str = include_str!("../spec/traces/case_study.csv");

fn read_all(src: &str) -> Result<usize, String> {
    let model = common::case_study();
    let (net, mcdm) = (&model.dbn, model.mcdm.as_ref());
    let mut reader = TraceReader::new(net, mcdm, src).map_err(|d| d.message)?;
    let mut ev = vec![None; net.vars.len()];
    let mut mev = vec![None; mcdm.map_or(0, |m| m.vars.len())];
    let mut rows = 0;
    while let Some(row) = reader.next_row(net, mcdm, &mut ev, &mut mev) {
        let t = row.map_err(|d| {
            // A located error: its span lies inside the text.
            assert!(d.primary_span().end as usize <= src.len(), "span past the end");
            d.message
        })?;
        assert_eq!(t, rows as u64);
        rows += 1;
    }
    Ok(rows)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn arbitrary_text_never_panics(src in "\\PC{0,200}") {
        let _ = read_all(&src);
    }

    #[test]
    fn token_soup_never_panics(tokens in prop::collection::vec(prop::sample::select(vec![
        "t", ",", "\n", "\r\n", "0", "1", "2", "front_motion", "hm_alarm", "yes", "no", "on", "off",
        "fpga_load", "low", "health", "\"", " ", "", "-1", "99999999999999999999",
    ]), 0..60)) {
        let _ = read_all(&tokens.concat());
    }

    #[test]
    fn mutated_traces_never_panic(at in 0usize..NOMINAL.len(), len in 0usize..12, with in "[ a-z0-9,\\n\"]{0,6}") {
        let mut s = NOMINAL.to_string();
        let start = (0..=at).rev().find(|&k| s.is_char_boundary(k)).unwrap_or(0);
        let end = (start + len).min(s.len());
        let end = (end..=s.len()).find(|&k| s.is_char_boundary(k)).unwrap_or(s.len());
        s.replace_range(start..end, &with);
        let _ = read_all(&s);
    }
}

#[test]
fn the_case_study_trace_reads_whole() {
    assert_eq!(read_all(NOMINAL), Ok(10));
}
