//! `sortie infer`: loads a `.mission` or `.bif` network, parses evidence, prints posteriors.

use anyhow::{Context, Result, anyhow, bail, ensure};
use serde_json::{Map, Value, json};
use sortie::infer::{PlanForm, Posterior, StaticEngine};
use sortie::model::Network;
use sortie::model::num::to_f64;
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

pub fn load(path: &Path) -> Result<Network> {
    Ok(load_with_kind(path)?.0)
}

/// The network `infer` and `plan` read, and whether it came from a mission.
pub fn load_with_kind(path: &Path) -> Result<(Network, bool)> {
    let loaded = crate::interop::load(path, true)?;
    // A network file with only an `mcdm` block (an influence diagram) is queried as one.
    let net = match (&loaded, loaded.mcdm()) {
        (crate::interop::Loaded::Networks(n), Some(m)) if n.dbn.vars.is_empty() => m.clone(),
        _ => loaded.dbn().clone(),
    };
    if matches!(loaded, crate::interop::Loaded::Networks(_)) {
        warn_unnormalised(&path.display().to_string(), &net);
    }
    Ok((net, matches!(loaded, crate::interop::Loaded::Mission(_))))
}

/// Rows are used as written; say which do not sum to exactly 1.
fn warn_unnormalised(name: &str, net: &Network) {
    let mut worst = 0.0f64;
    let mut n = 0;
    let exact = sortie::model::Q::from_integer(0.into());
    for cpt in net.cpt.iter().flatten() {
        for sum in cpt.rows.iter().filter_map(|row| row.off_one(&exact)) {
            n += 1;
            worst = worst.max((to_f64(&sum) - 1.0).abs());
        }
    }
    if n > 0 {
        eprintln!(
            "warning: {name}: {n} CPT row(s) do not sum to exactly 1 (largest deviation {worst:.3e}); used as written"
        );
    }
}

fn parse_pairs<'a>(net: &Network, pairs: impl Iterator<Item = (&'a str, &'a str)>) -> Result<Vec<Option<usize>>> {
    let mut ev = vec![None; net.vars.len()];
    for (var, state) in pairs {
        let v = net.var_named(var).ok_or_else(|| anyhow!("unknown variable `{var}`"))?;
        let s = net.vars[v].state_named(state).ok_or_else(|| {
            anyhow!("`{state}` is not a state of `{var}` (states: {})", net.vars[v].states.join(", "))
        })?;
        if ev[v].is_some_and(|old| old != s) {
            bail!("`{var}` is given two different states");
        }
        ev[v] = Some(s);
    }
    Ok(ev)
}

/// The answer under the names of the file the network came from (the spec's where they are
/// the same); `renamed` gives the spec's name of each that differs.
fn to_json(net: &Network, post: &Posterior) -> Value {
    let mut marg = Map::new();
    let mut renamed = Map::new();
    for (v, ps) in net.vars.iter().zip(&post.marginals) {
        let m: Map<String, Value> =
            (0..v.states.len()).zip(ps).map(|(k, p)| (v.file_state(k).to_string(), json!(p))).collect();
        marg.insert(v.file_name().to_string(), Value::Object(m));
        let states: Map<String, Value> = (0..v.states.len())
            .filter(|&k| v.file_state(k) != v.states[k])
            .map(|k| (v.file_state(k).to_string(), json!(v.states[k])))
            .collect();
        if v.file_name() != v.name || !states.is_empty() {
            renamed.insert(v.file_name().to_string(), json!({"spec": v.name, "states": states}));
        }
    }
    let mut doc = json!({"p_evidence": post.p_evidence, "marginals": marg});
    if !renamed.is_empty() {
        doc["renamed"] = Value::Object(renamed);
    }
    doc
}

/// `NAME` as the file has it, with the spec's name after it where they differ, padded.
fn shown_name(file: &str, spec: &str) -> String {
    padded(&if file == spec { file.to_string() } else { format!("{file} ({spec})") })
}

fn padded(text: &str) -> String {
    crate::report::padded(text, 24)
}

/// The largest `--evidence-file`.
const MAX_EVIDENCE_FILE: u64 = 1 << 30;

/// A JSON object's entries in order, duplicates kept (a `Map` would keep the last one
/// silently).
struct Entries(Vec<(String, Value)>);

impl<'de> serde::Deserialize<'de> for Entries {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Entries, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Entries;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Entries, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry::<String, Value>()? {
                    out.push(entry);
                }
                Ok(Entries(out))
            }
        }
        d.deserialize_map(V)
    }
}

pub fn run(
    path: &Path,
    evidence: &str,
    batch: Batch<'_>,
    json_out: bool,
    form: PlanForm,
    max_entries: u128,
) -> Result<ExitCode> {
    let net = load(path)?;
    let started = Instant::now();
    let mut engine =
        StaticEngine::with_form(&net, form, max_entries).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let compile = started.elapsed();
    if let Some(file) = batch.file {
        ensure!(
            batch.threads <= MAX_THREADS,
            "--threads must be 0 (as many as pay for their builds) to {MAX_THREADS}, got {}",
            batch.threads
        );
        let queries = read_queries(&net, file)?;
        answer_all(&net, (engine, compile), &queries, batch.threads, (form, max_entries))?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut pairs = Vec::new();
    for item in evidence.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (v, s) = item.split_once('=').ok_or_else(|| anyhow!("evidence `{item}` is not VAR=STATE"))?;
        pairs.push((v.trim(), s.trim()));
    }
    let ev = parse_pairs(&net, pairs.into_iter())?;
    let post = engine.query(&ev).map_err(|e| anyhow!("{e}"))?;
    let utilities = sortie::decide::mcdm::decision_utilities(&net, &ev).transpose().map_err(|e| anyhow!("{e}"))?;
    if json_out {
        let mut doc = to_json(&net, &post);
        if let (Some(eu), Some(d)) = (&utilities, net.decision()) {
            let v = &net.vars[d];
            let m: Map<String, Value> =
                (0..v.states.len()).zip(eu).map(|(k, u)| (v.file_state(k).into(), json!(u))).collect();
            doc["expected_utility"] = json!({"decision": v.file_name(), "by_state": m});
        }
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("P(e) = {:.12e}", post.p_evidence);
        for (v, ps) in net.vars.iter().zip(&post.marginals) {
            let cells: Vec<String> =
                (0..v.states.len()).zip(ps).map(|(k, p)| format!("{} {p:.9}", v.file_state(k))).collect();
            println!("{} {}", shown_name(v.file_name(), &v.name), cells.join("  "));
        }
        if let (Some(eu), Some(d)) = (&utilities, net.decision()) {
            let v = &net.vars[d];
            let cells: Vec<String> =
                (0..v.states.len()).zip(eu).map(|(k, u)| format!("{} {u:.9}", v.file_state(k))).collect();
            println!("{} {}", padded(&format!("EU({})", v.file_name())), cells.join("  "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The queries of an evidence file, each checked (located by line) before any is answered.
fn read_queries(net: &Network, file: &Path) -> Result<Vec<Vec<Option<usize>>>> {
    let bytes = crate::files::read_bytes(file, MAX_EVIDENCE_FILE)?;
    let mut queries = Vec::new();
    for (k, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let at = format!("{}:{}", file.display(), k + 1);
        let line = std::str::from_utf8(line).map_err(|e| anyhow!("{at}: not UTF-8 ({e})"))?;
        if line.trim().is_empty() {
            continue;
        }
        let obj: Entries = serde_json::from_str(line).with_context(|| format!("{at}: not a JSON object"))?;
        let mut pairs = Vec::new();
        for (n, (var, st)) in obj.0.iter().enumerate() {
            if obj.0[..n].iter().any(|(v, _)| v == var) {
                anyhow::bail!("{at}: `{var}` is given twice");
            }
            let st = st.as_str().ok_or_else(|| anyhow!("{at}: the state of `{var}` must be a string"))?;
            pairs.push((var.as_str(), st));
        }
        queries.push(parse_pairs(net, pairs.into_iter()).with_context(|| at.clone())?);
    }
    Ok(queries)
}

/// Variable and state names as JSON strings, escaped once.
struct Names(Vec<(String, Vec<String>)>);

impl Names {
    fn new(net: &Network) -> Names {
        let quote = |s: &str| serde_json::to_string(s).unwrap_or_else(|_| "\"?\"".into());
        let states = |v: &sortie::model::Var| (0..v.states.len()).map(|k| quote(v.file_state(k))).collect();
        Names(net.vars.iter().map(|v| (quote(v.file_name()), states(v))).collect())
    }
}

/// One answer as a JSON line, written straight from the engine's storage: no value tree,
/// no per-number allocation.
fn write_answer(buf: &mut Vec<u8>, names: &Names, engine: &mut StaticEngine, ev: &[Option<usize>]) -> Result<()> {
    match engine.evaluate(ev) {
        Ok(p_e) => {
            buf.extend_from_slice(b"{\"p_evidence\": ");
            serde_json::to_writer(&mut *buf, &p_e)?;
            buf.extend_from_slice(b", \"marginals\": {");
            for (v, (var, states)) in names.0.iter().enumerate() {
                if v > 0 {
                    buf.extend_from_slice(b", ");
                }
                buf.extend_from_slice(var.as_bytes());
                buf.extend_from_slice(b": {");
                for (s, (state, p)) in states.iter().zip(engine.marginal(v)).enumerate() {
                    if s > 0 {
                        buf.extend_from_slice(b", ");
                    }
                    buf.extend_from_slice(state.as_bytes());
                    buf.extend_from_slice(b": ");
                    serde_json::to_writer(&mut *buf, p)?;
                }
                buf.push(b'}');
            }
            buf.extend_from_slice(b"}}\n");
        }
        Err(e) => {
            serde_json::to_writer(&mut *buf, &json!({"error": e.to_string()}))?;
            buf.push(b'\n');
        }
    }
    Ok(())
}

/// An `--evidence-file` and how many threads answer it (0: `threads_for`).
pub struct Batch<'a> {
    pub file: Option<&'a Path>,
    pub threads: usize,
}

/// The most threads `--threads` asks for.
const MAX_THREADS: usize = 256;

/// How many threads answer `rest` more queries of `query` each, when another thread's
/// engine takes `compile` to build: each one more must save at least twice its build.
fn threads_for(rest: usize, query: Duration, compile: Duration, cores: usize) -> usize {
    let work = query.as_secs_f64() * rest as f64;
    let mut threads = 1;
    while threads < cores && work / threads as f64 - work / (threads + 1) as f64 > 2.0 * compile.as_secs_f64() {
        threads += 1;
    }
    threads
}

/// Answers every query in input order: the first on the engine given (built in the time
/// given), then the rest on as many threads as pay for their engines' builds (`threads_for`,
/// from the first query's time), each over a consecutive chunk, written in order once each
/// chunk is done.
fn answer_all(
    net: &Network,
    (mut first, compile): (StaticEngine, Duration),
    queries: &[Vec<Option<usize>>],
    threads: usize,
    (form, max_entries): (PlanForm, u128),
) -> Result<()> {
    let names = Names::new(net);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let Some((head, queries)) = queries.split_first() else { return Ok(()) };
    let started = Instant::now();
    let mut buf = Vec::new();
    write_answer(&mut buf, &names, &mut first, head)?;
    out.write_all(&buf)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = match threads {
        0 => threads_for(queries.len(), started.elapsed(), compile, cores),
        n => n,
    };
    let chunk = queries.len().div_ceil(threads).max(1);
    let mut first = Some(first);
    let results: Vec<Result<Vec<u8>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = queries
            .chunks(chunk)
            .map(|qs| {
                let engine = first.take();
                let names = &names;
                scope.spawn(move || -> Result<Vec<u8>> {
                    let mut engine = match engine {
                        Some(e) => e,
                        None => StaticEngine::with_form(net, form, max_entries).map_err(|e| anyhow!("{e}"))?,
                    };
                    let mut buf = Vec::new();
                    for ev in qs {
                        write_answer(&mut buf, names, &mut engine, ev)?;
                    }
                    Ok(buf)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err(anyhow!("a query thread panicked")))).collect()
    });
    for r in results {
        out.write_all(&r?)?;
    }
    out.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::threads_for;
    use std::time::Duration;

    #[test]
    fn a_thread_is_added_only_when_it_saves_twice_its_build() {
        let ms = Duration::from_millis;
        // 200 more queries of 4 ms: a second thread saves 400 ms against a 10 ms build.
        assert_eq!(threads_for(200, ms(4), ms(10), 2), 2);
        assert_eq!(threads_for(200, ms(4), ms(10), 1), 1);
        // Alarm-like: 600 queries of 5 us save 1.5 ms, less than twice a 1 ms build.
        assert_eq!(threads_for(600, Duration::from_micros(5), ms(1), 2), 1);
        // A third thread saves work/2 - work/3: 800 ms x 1/6 = 133 ms, against 2 x 60 ms.
        assert_eq!(threads_for(200, ms(4), ms(60), 8), 3);
        assert_eq!(threads_for(0, ms(4), ms(0), 8), 1);
    }
}
