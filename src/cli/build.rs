//! `sortie build` (a checked spec -> its mission bundle, and optionally the C header) and
//! opening a bundle for `sortie run`.

use anyhow::{Context, Result, anyhow, bail, ensure};
use sortie::bundle::{AlignedBytes, spec_hash};
use sortie::compiled::bundle::{Bundle, MAGIC, MAX_BYTES};
use sortie::engine::Engine;
use sortie::model::Model;
use std::path::Path;
use std::process::ExitCode;

/// `sortie build SPEC [-o FILE.bin] [--emit-c FILE.h] [--no-source]`.
pub fn build(
    spec: &Path,
    output: Option<&Path>,
    emit_c: Option<&Path>,
    no_source: bool,
    gate: crate::Gate,
) -> Result<ExitCode> {
    if output.is_none() && emit_c.is_none() {
        bail!("nothing to write: give --output FILE.bin and/or --emit-c FILE.h");
    }
    // The spec first: a FIFO, a device or a directory is refused before anything else.
    let src = crate::read(spec)?;
    for out in [output, emit_c].into_iter().flatten() {
        crate::files::check_output(out, &[spec])?;
    }
    if let (Some(a), Some(b)) = (output, emit_c) {
        crate::files::check_distinct(a, b).context("--output and --emit-c name the same file")?;
    }
    let model = crate::load(spec, gate)?;
    let hash = spec_hash(&src);
    let with_source = (!no_source).then_some(src.as_str());
    let bytes = sortie::bundle::build(&model, with_source, hash).map_err(|e| anyhow!("{}: {e}", spec.display()))?;
    let bundle = Bundle::<f64>::from_bytes(bytes.as_bytes()).map_err(|e| anyhow!("internal: built {e}"))?;
    let ram = bundle.mission().ram();
    if let Some(out) = output {
        crate::files::write_atomic(out, bytes.as_bytes())?;
        let source = if with_source.is_some() { "with" } else { "without" };
        eprintln!(
            "{}: {} bytes ({source} the spec's text), RAM {} bytes",
            out.display(),
            bytes.len(),
            ram.bytes::<f64>()
        );
    }
    if let Some(h) = emit_c {
        // Firmware has no use for the source: the header carries the tables only.
        let stripped = sortie::bundle::build(&model, None, hash).map_err(|e| anyhow!("{}: {e}", spec.display()))?;
        let b = Bundle::<f64>::from_bytes(stripped.as_bytes()).map_err(|e| anyhow!("internal: built {e}"))?;
        let text = sortie::bundle::c::header(&b, &model.dbn, &spec.display().to_string());
        crate::files::write_atomic(h, text.as_bytes())?;
        eprintln!("{}: {} bytes of tables as C", h.display(), stripped.len());
    }
    Ok(ExitCode::SUCCESS)
}

/// The checked spec of a generator command, with its output folder and width checked.
fn generator_input(spec: &Path, out: &Path, frac_bits: u32) -> Result<Model> {
    crate::read(spec)?;
    let range = sortie::fpga::FRAC_BITS;
    anyhow::ensure!(
        range.contains(&frac_bits),
        "--frac-bits must be {} to {} (one 32-bit word a value), got {frac_bits}",
        range.start(),
        range.end()
    );
    crate::files::OutputDir::check(out, &[spec])?;
    let model = crate::load_checked(spec)?;
    anyhow::ensure!(model.dbn.decision().is_some(), "{}: the network has no decision variable", spec.display());
    Ok(model)
}

/// Writes `files` under `prefix` of the output folder.
fn write_files(out: &mut crate::files::OutputDir, prefix: &str, files: &[(&str, &String)]) -> Result<()> {
    for (name, text) in files {
        out.write(&format!("{prefix}{name}"), text.as_bytes())?;
    }
    Ok(())
}

/// `sortie vectors SPEC --out DIR [--frac-bits N]`.
pub fn vectors(spec: &Path, out: &Path, frac_bits: u32) -> Result<ExitCode> {
    let model = generator_input(spec, out, frac_bits)?;
    let v = sortie::vectors::generate_bits(&model, frac_bits).ok_or_else(|| anyhow!("unsupported --frac-bits"))?;
    let files =
        [("inputs.hex", &v.inputs), ("outputs.hex", &v.outputs), ("vectors.json", &v.json), ("README.md", &v.readme)];
    let mut dir = crate::files::OutputDir::begin(out, &[spec])?;
    write_files(&mut dir, "", &files)?;
    dir.finish()?;
    eprintln!("{}: {} vectors in Q1.{frac_bits}", out.display(), v.count);
    Ok(ExitCode::SUCCESS)
}

/// What `sortie fpga` does besides generating.
pub struct FpgaSteps {
    /// Lanes (multipliers) of the Verilog datapath.
    pub lanes: usize,
    /// Run both testbenches on fresh vectors.
    pub simulate: bool,
    /// Synthesise with yosys and write the report.
    pub synth: bool,
    /// Print the figures as JSON.
    pub json: bool,
}

/// `sortie fpga SPEC --out DIR [--frac-bits N] [--simulate] [--synth] [--format json]`.
pub fn fpga(spec: &Path, out: &Path, frac_bits: u32, steps: FpgaSteps) -> Result<ExitCode> {
    let lanes = sortie::fpga::LANES;
    ensure!(lanes.contains(&steps.lanes), "--dsp must be {} to {}, got {}", lanes.start(), lanes.end(), steps.lanes);
    let model = generator_input(spec, out, frac_bits)?;
    let mut command = format!("sortie fpga {} --out {}", spec.display(), out.display());
    if frac_bits != 30 {
        command.push_str(&format!(" --frac-bits {frac_bits}"));
    }
    if steps.lanes != sortie::fpga::DEFAULT_LANES {
        command.push_str(&format!(" --dsp {}", steps.lanes));
    }
    let sortie::fpga::Generated { hls, verilog: rtl } =
        sortie::fpga::generate(&model, frac_bits, steps.lanes, &command)
            .map_err(|e| anyhow!("{}: {e}", spec.display()))?
            .ok_or_else(|| anyhow!("unsupported --frac-bits"))?;
    let mut folder = crate::files::OutputDir::begin(out, &[spec])?;
    let dir = folder.path().join("hls");
    write_files(
        &mut folder,
        "hls/",
        &[("decision_core.h", &hls.header), ("decision_core.c", &hls.source), ("tb.c", &hls.testbench)],
    )?;
    let vdir = folder.path().join("verilog");
    let vfiles: Vec<(&str, &String)> = rtl.files.iter().map(|(n, t)| (n.as_str(), t)).collect();
    write_files(&mut folder, "verilog/", &vfiles)?;
    eprintln!(
        "{}: HLS C and Verilog in Q1.{frac_bits} ({} operations on {} lanes of {}-bit words, {} microinstructions)",
        out.display(),
        rtl.operations,
        rtl.lanes,
        rtl.word_bits,
        rtl.instructions
    );
    let v = sortie::vectors::generate_bits(&model, frac_bits).ok_or_else(|| anyhow!("unsupported --frac-bits"))?;
    let clock_mhz = sortie::model::num::to_f64(&model.platform.clock_hz) / 1e6;
    let us = rtl.cycles as f64 / clock_mhz;
    let mut figures = serde_json::json!({
        "cycles": rtl.cycles, "clock_mhz": clock_mhz, "us_per_slice": us,
        "error_bound": v.max_bound, "frac_bits": frac_bits, "lanes": rtl.lanes, "word_bits": rtl.word_bits,
    });
    if steps.synth {
        synth(&mut folder, out, &vdir, &command, (rtl.cycles as u64, clock_mhz), &mut figures)?;
    }
    if steps.json {
        println!("{figures}");
    }
    if !steps.simulate {
        folder.finish()?;
        return Ok(ExitCode::SUCCESS);
    }
    // Fresh vectors beside private builds of the testbenches, in a folder of their own.
    let sim = folder.path().join(".sim");
    std::fs::create_dir_all(&sim).with_context(|| format!("cannot create {}", sim.display()))?;
    let mut files = vec![("inputs.hex", &v.inputs), ("outputs.hex", &v.outputs)];
    files.extend(vfiles);
    for (name, text) in &files {
        std::fs::write(sim.join(name), text.as_bytes()).with_context(|| format!("cannot write {}", sim.display()))?;
    }
    let res = compile_and_run(&dir, &sim).and_then(|c| Ok((c, simulate_verilog(&sim)?)));
    let _ = std::fs::remove_dir_all(&sim);
    let (c, rtl) = res?;
    folder.finish()?;
    if !steps.json {
        print!("C testbench: {c}Verilog testbench: {rtl}");
    }
    let ok = c.starts_with("TESTBENCH OK") && rtl.starts_with("TESTBENCH OK");
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// `--synth`: yosys on the Verilog in `vdir`, its report written beside it (`synth_report.txt`)
/// and its resources added to `figures`.
fn synth(
    folder: &mut crate::files::OutputDir,
    out: &Path,
    vdir: &Path,
    command: &str,
    (cycles, clock_mhz): (u64, f64),
    figures: &mut serde_json::Value,
) -> Result<()> {
    let us = cycles as f64 / clock_mhz;
    let mut pid = None;
    let res = sortie::fpga::synth::synthesise_watched(vdir, |p| {
        crate::signals::kill_on_signal(p);
        pid = Some(p);
    });
    if let Some(p) = pid {
        crate::signals::release(p);
    }
    let (_, r) = res.map_err(|e| anyhow!("{e}"))?;
    let version = std::process::Command::new("yosys")
        .arg("-V")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let header = format!(
        "# Generated by `{command} --synth`; do not edit.\n# {version}, synth_xilinx -family xc7 -top decision_core\n"
    );
    let report = sortie::fpga::synth::Report { resources: r, cycles }.render(&header, clock_mhz);
    write_files(folder, "", &[("synth_report.txt", &report)])?;
    for (k, x) in [("lut", r.lut), ("ff", r.ff), ("dsp", r.dsp), ("bram18", r.bram18)] {
        figures[k] = serde_json::json!(x);
    }
    eprintln!(
        "{}: LUT {} FF {} DSP {} BRAM18 {}, {} cycles = {us:.2} us at {clock_mhz} MHz",
        out.display(),
        r.lut,
        r.ff,
        r.dsp,
        r.bram18,
        cycles
    );
    Ok(())
}

/// Compiles and runs the Verilog testbench in `sim` (with its vectors): its result line.
fn simulate_verilog(sim: &Path) -> Result<String> {
    let build = std::process::Command::new("iverilog")
        .args(["-g2005", "-o", "sim", "tb.v", "decision_core.v"])
        .current_dir(sim)
        .output()
        .context("cannot run `iverilog` (apt-get install iverilog)")?;
    if !build.status.success() {
        bail!("the generated Verilog does not compile:\n{}", String::from_utf8_lossy(&build.stderr));
    }
    let run =
        std::process::Command::new("vvp").args(["-n", "sim"]).current_dir(sim).output().context("cannot run `vvp`")?;
    let out = String::from_utf8_lossy(&run.stdout);
    let line = out.lines().find(|l| l.starts_with("TESTBENCH OK") || l.starts_with("FAILED"));
    Ok(format!("{}\n", line.unwrap_or("FAILED the testbench printed no result")))
}

/// Compiles `dir`'s testbench into `sim` and runs it on `sim`'s vectors: its output.
fn compile_and_run(dir: &Path, sim: &Path) -> Result<String> {
    let exe = sim.join("tb");
    let cc = std::process::Command::new("cc")
        .args(["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o"])
        .arg(&exe)
        .arg(dir.join("tb.c"))
        .arg(dir.join("decision_core.c"))
        .output()
        .context("cannot run the C compiler `cc`")?;
    if !cc.status.success() {
        bail!("the generated C does not compile:\n{}", String::from_utf8_lossy(&cc.stderr));
    }
    let run = std::process::Command::new(&exe).arg(sim.join("inputs.hex")).arg(sim.join("outputs.hex")).output()?;
    Ok(String::from_utf8_lossy(&run.stdout).into_owned())
}

/// Whether `path` is a regular file that starts with the bundle magic (so `run` takes it as
/// a bundle, whatever its name). Anything else (a FIFO, a device) is left to the spec
/// reader, which refuses it without opening it.
pub fn is_bundle(path: &Path) -> bool {
    if !std::fs::metadata(path).is_ok_and(|m| m.is_file()) {
        return false;
    }
    let mut head = [0u8; 8];
    std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head)).is_ok() && &head == MAGIC
}

/// A bundle file's bytes, aligned. The header's declared length must be the file's before
/// anything is allocated, so a sparse file of gigabytes behind the magic costs nothing.
fn read_bundle(path: &Path) -> Result<AlignedBytes> {
    use std::io::Read;
    let meta = std::fs::metadata(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut file = std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut head = [0u8; 20];
    if file.read_exact(&mut head).is_err() {
        bail!("{}: invalid bundle at byte {}: the bundle is truncated", path.display(), meta.len());
    }
    let declared = u64::from(u32::from_le_bytes([head[16], head[17], head[18], head[19]]));
    // A file longer than its header says is refused unread; a shorter one is read (it is
    // smaller than the header's length) so the core reader says where it is truncated.
    if meta.len() > declared || meta.len() > MAX_BYTES as u64 {
        bail!(
            "{}: invalid bundle at byte 16: the bundle declares {declared} bytes but the file holds {}",
            path.display(),
            meta.len()
        );
    }
    let file = std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    AlignedBytes::read_from(file, meta.len() as usize).with_context(|| format!("cannot read {}", path.display()))
}

/// Opens a bundle for `run`: validated by the core reader (an invalid one is an error with
/// the byte offset), its embedded spec lowered for names and reports and checked against
/// the bundle's hash.
pub fn open(path: &Path) -> Result<(Model, Engine)> {
    let bytes = read_bundle(path)?;
    let bundle = Bundle::<f64>::from_bytes(bytes.as_bytes()).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let src = bundle.source();
    if src.is_empty() {
        bail!("{}: the bundle was built with --no-source; `run` needs the spec's text for its reports", path.display());
    }
    if spec_hash(src) != *bundle.spec_hash() {
        bail!("{}: the embedded spec does not match the bundle's spec hash", path.display());
    }
    let (model, _) = sortie::pipeline::load_model(src)
        .map_err(|_| anyhow!("{}: the embedded spec does not validate", path.display()))?;
    let engine = Engine::from_bundle(bytes, Some(&model)).with_context(|| format!("{}", path.display()))?;
    Ok((model, engine))
}
