//! The `sortie` command line: the only place with files, colours and exit codes.

#[path = "cli/build.rs"]
mod build;
#[path = "cli/check.rs"]
mod check;
#[path = "cli/files.rs"]
mod files;
#[path = "cli/fly.rs"]
mod fly;
#[path = "cli/infer.rs"]
mod infer;
#[path = "cli/interop.rs"]
mod interop;
#[path = "cli/learn.rs"]
mod learn;
#[path = "cli/onboard.rs"]
mod onboard;
#[path = "cli/plot.rs"]
mod plot;
#[path = "cli/report.rs"]
mod report;
#[path = "cli/run.rs"]
mod run;
#[path = "cli/signals.rs"]
mod signals;
#[path = "cli/simulate.rs"]
mod simulate;
#[path = "cli/step_json.rs"]
mod step_json;
#[path = "cli/verdicts.rs"]
mod verdicts;
#[path = "cli/vision.rs"]
mod vision;

use anyhow::Result;
use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use sortie::obligations::{Choice, Options};
use sortie::pipeline::refutations;
use sortie::spec::print::print;
use sortie::spec::render::render_with;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "sortie", version = version_text(), about = "Verified UAV mission decision-making")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Check a spec again even when this build checked the same bytes clean before (the
    /// verdict cache: `SORTIE_CACHE_DIR`, else `$XDG_CACHE_HOME/sortie` or `~/.cache/sortie`).
    #[arg(long, global = true)]
    no_cache: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and validate a mission spec and discharge its obligations.
    /// Exit 0: every obligation proved; 1: an obligation is refuted; 2: the spec does not
    /// parse or validate; 3: none is refuted but one is unknown (not decided). With
    /// --uncertainty, the region verdicts count too.
    #[command(
        after_help = "Examples:\n  sortie check spec/uav_case_study.mission\n  sortie check spec/uav_case_study.mission --quiet --format junit > check.xml\n  sortie check spec/refuted/false_alarm.mission --witness witnesses/\n"
    )]
    Check {
        /// The `.mission` file.
        spec: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = CheckFormat::Text)]
        format: CheckFormat,
        /// Text: only diagnostics, refutations and the summary line, not every proved obligation.
        #[arg(long, short)]
        quiet: bool,
        /// Backend for the decision obligations (auto: structural where it applies, exact
        /// enumeration where it is complete, z3 otherwise).
        #[arg(long, value_enum, default_value_t = EngineArg::Auto)]
        engine: EngineArg,
        /// Write witness traces (a refuted su_on_failure, one per reachable scenario) as trace CSVs here.
        #[arg(long)]
        witness: Option<PathBuf>,
        /// Write every z3 query as SMT-LIB2 here, with the expected answer in a comment.
        #[arg(long)]
        emit_smt: Option<PathBuf>,
        /// Skip the robustness figures.
        #[arg(long)]
        no_robustness: bool,
        /// Reserve the generated FPGA core's synthesised figures (a `synth_report.txt` from
        /// `sortie fpga --synth`) instead of the spec's `decision_core` block.
        #[arg(long)]
        core_report: Option<PathBuf>,
        /// A `sortie learn --report` of this spec: every obligation also gets a verdict
        /// over the credible region (every table whose learned entries lie in their 95%
        /// intervals); the exit status then covers both verdicts.
        #[arg(long)]
        uncertainty: Option<PathBuf>,
    },
    /// Exact marginals and P(evidence) of a network (`.mission` slice 0, or `.bif`).
    #[command(
        after_help = "Examples:\n  sortie infer tests/reference/bnlearn/asia.bif --evidence smoke=yes\n  sortie infer spec/uav_case_study.mission --format json\n"
    )]
    Infer {
        /// A `.mission` spec or network file, a `.bif` or an `.xdsl` network (told apart by content).
        net: PathBuf,
        /// Hard evidence, `VAR=STATE,...`.
        #[arg(long, default_value = "")]
        evidence: String,
        /// Many queries, one JSON object `{"VAR": "STATE", ...}` per line; one JSON result per line out.
        #[arg(long, conflicts_with = "evidence")]
        evidence_file: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// The plan form: `auto` (a scalar circuit up to 65,536 clique entries, dense
        /// factor tables above), `circuit` or `factor`.
        #[arg(long, value_enum, default_value_t = PlanArg::Auto)]
        plan: PlanArg,
        /// Refuse a network whose elimination needs more clique entries than this (checked
        /// before anything is allocated).
        #[arg(long, default_value_t = sortie::infer::DEFAULT_MAX_ENTRIES as u64)]
        max_entries: u64,
        /// Threads answering an `--evidence-file`, each with its own engine (which compiles
        /// the network once): 0 uses as many as pay for their builds, up to every core.
        #[arg(long, default_value_t = 0, requires = "evidence_file")]
        threads: usize,
    },
    /// Convert a BIF or GeNIe XDSL network into the spec language: a network file, or with
    /// `--as-network` the `network`/`mcdm` blocks to paste into a mission.
    #[command(
        after_help = "Examples:\n  sortie import tests/reference/bnlearn/asia.bif -o asia.mission\n  sortie import tests/interop/umbrella_dbn.xdsl --as-network\n"
    )]
    Import {
        /// A `.bif` or `.xdsl` file (told apart by content).
        file: PathBuf,
        /// Write only the blocks, to paste into a mission (their `reads` then resolve).
        #[arg(long)]
        as_network: bool,
        /// The spec to write (default: standard output).
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
    /// Write a spec's networks in another tool's format: GeNIe XDSL (the DBN with its
    /// temporal arcs and the MCDM's decision and utility nodes) or BIF (the slice-0 network).
    #[command(
        after_help = "Examples:\n  sortie export spec/uav_case_study.mission --to xdsl -o case_study.xdsl\n  sortie export tests/reference/bnlearn/asia.bif --to xdsl\n"
    )]
    Export {
        /// A `.mission` spec or network file, or a `.bif`/`.xdsl` network.
        spec: PathBuf,
        /// The format.
        #[arg(long, value_enum)]
        to: interop::ExportFormat,
        /// The file to write (default: standard output).
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
    /// A picture of a spec's networks: the slice with its temporal arcs marked, sensors,
    /// sources, the decision, and the MCDM below it (SVG laid out here, or Graphviz DOT).
    #[command(
        after_help = "Examples:\n  sortie graph spec/uav_case_study.mission -o network.svg\n  sortie graph tests/reference/bnlearn/asia.bif --format dot | dot -Tpdf -o asia.pdf\n"
    )]
    Graph {
        /// A `.mission` spec or network file, or a `.bif`/`.xdsl` network.
        spec: PathBuf,
        /// The format.
        #[arg(long, value_enum, default_value_t = interop::GraphFormat::Svg)]
        format: interop::GraphFormat,
        /// The file to write (default: standard output).
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
    /// Build the mission bundle of a spec that checks clean: the one artifact the onboard
    /// core, `run` and the C firmware read (plans, prediction, rules, placement table).
    #[command(
        after_help = "Examples:\n  sortie build spec/uav_case_study.mission -o mission.bin\n  sortie build spec/uav_case_study.mission --emit-c mission.h\n"
    )]
    Build {
        /// The `.mission` file (it must check clean).
        spec: PathBuf,
        /// The bundle (binary, little-endian; layout in docs/FORMATS.md).
        #[arg(long, short)]
        output: Option<PathBuf>,
        /// Also (or only) write the bundle as a C header: a const array and the C API.
        #[arg(long)]
        emit_c: Option<PathBuf>,
        /// Leave the spec's text out of the bundle (`run` then cannot report from it).
        #[arg(long)]
        no_source: bool,
        /// Build a spec whose safety claims are unknown (not decided by `check`).
        #[arg(long)]
        allow_unknown: bool,
    },
    /// The FPGA decision core in Q1.N from the spec's bundle: HLS-ready C99 and its
    /// testbench (in OUT/hls/); with --simulate, compile it and run it on fresh vectors.
    #[command(
        after_help = "Examples:\n  sortie fpga spec/uav_case_study.mission --out core --simulate\n  sortie fpga spec/uav_case_study.mission --out core --dsp 2 --synth --format json\n"
    )]
    Fpga {
        /// The `.mission` file (it must check clean).
        spec: PathBuf,
        /// The folder to write.
        #[arg(long)]
        out: PathBuf,
        /// Fraction bits of the Q1.N format (8 to 30).
        #[arg(long, default_value_t = 30)]
        frac_bits: u32,
        /// Multipliers (lanes) of the Verilog datapath, 1 to 16: each level of the plans runs
        /// on K lanes at once.
        #[arg(long, default_value_t = sortie::fpga::DEFAULT_LANES)]
        dsp: usize,
        /// Compile the C testbench with `cc` and simulate the Verilog with iverilog on the
        /// vectors; exit 0 only when both pass.
        #[arg(long)]
        simulate: bool,
        /// Synthesise the Verilog with yosys (`synth_xilinx -family xc7`) and write
        /// OUT/synth_report.txt (LUT, FF, DSP48E1, BRAM18, cycles, microseconds a slice).
        #[arg(long)]
        synth: bool,
        /// `json`: print {"cycles", "clock_mhz", "us_per_slice", "error_bound", "frac_bits",
        /// "lanes", "word_bits"} and, with --synth, "lut", "ff", "dsp", "bram18".
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Golden test vectors for fixed-point decision cores: slices of the spec's bundle in
    /// Q1.N (inputs and outputs as `$readmemh` words, exact values and error bounds in JSON).
    #[command(
        after_help = "Examples:\n  sortie vectors spec/uav_case_study.mission --out vectors/uav_case_study\n  sortie vectors spec/uav_case_study.mission --out v20 --frac-bits 20\n"
    )]
    Vectors {
        /// The `.mission` file (it must check clean).
        spec: PathBuf,
        /// The folder to write (`inputs.hex`, `outputs.hex`, `vectors.json`, `README.md`).
        #[arg(long)]
        out: PathBuf,
        /// Fraction bits of the Q1.N format (8 to 30).
        #[arg(long, default_value_t = 30)]
        frac_bits: u32,
    },
    /// Filter an evidence trace slice by slice and decide: posterior, prediction, ranking, scenario and placement.
    #[command(
        after_help = "Examples:\n  sortie run spec/uav_case_study.mission --trace spec/traces/case_study.csv\n  sortie run spec/uav_case_study.mission --trace spec/traces/case_study.csv --explain --plot case.svg\n  sortie run mission.bin --trace spec/traces/case_study.csv --format csv\n"
    )]
    Run {
        /// The `.mission` file (it must check clean), or a bundle from `sortie build`.
        spec: PathBuf,
        /// CSV with a header `t,<observed variable>...`; an empty cell is unobserved.
        #[arg(long)]
        trace: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = run::RunFormat::Text)]
        format: run::RunFormat,
        /// With --format json: add every variable's filtered marginal per slice.
        #[arg(long)]
        marginals: bool,
        /// Text: per slice, the ranking, every placement alternative with its expected
        /// utility, resources and latency, and why each rejected one was rejected.
        #[arg(long)]
        explain: bool,
        /// Draw the scenario posterior over time with the placement per slice (`.svg` or `.png`).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Run a spec whose obligations are refuted (it must still parse and validate): to
        /// see the runtime rules (failure rule, fallback) act where the proofs fail.
        #[arg(long)]
        allow_refuted: bool,
        /// Run a spec whose safety claims are unknown (not decided by `check`; implied by
        /// --allow-refuted).
        #[arg(long)]
        allow_unknown: bool,
    },
    /// Fly the closed loop over camera frames: per slice, run the tasks of the scenario
    /// decided at the previous slice on that slice's frames, turn their measures into the
    /// sensors' evidence through the spec's `above`, filter, decide and place.
    #[command(
        after_help = "Examples:\n  sortie fly spec/uav_case_study.mission --camera front=sortie_frames/front --camera bottom=sortie_frames/bottom --sources sortie_frames/sources.csv\n  sortie fly spec/uav_case_study.mission --camera front=sortie_frames/front --camera bottom=sortie_frames/bottom --sources sortie_frames/sources.csv --format json --plot flight.svg\n(the frames: sortie vision synth --mission spec/uav_case_study.mission --timeline spec/traces/case_study_timeline.csv --out sortie_frames)\n"
    )]
    Fly {
        /// The `.mission` file (it must check clean).
        spec: PathBuf,
        /// A camera's frames: `NAME=DIR`, DIR holding numbered images (frame000000.png, ...),
        /// or `NAME=VIDEO` (a file) or `NAME=URL` (`udp://`, `rtsp://`, ...) that ffmpeg
        /// decodes at the camera's rate; slice t reads frames t*n .. t*n+n-1, n = the camera's
        /// rate x the slice.
        #[arg(long = "camera", value_name = "NAME=SRC")]
        cameras: Vec<String>,
        /// The non-vision sources (health monitor, camera link, MCDM external factors): a
        /// trace as `run` reads, without the sensors the frames give.
        #[arg(long)]
        sources: Option<PathBuf>,
        /// Slices to fly, 1 to 10^8 (default: the sources' rows, else as many as the frames
        /// cover).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
        slices: Option<u64>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = run::RunFormat::Text)]
        format: run::RunFormat,
        /// Text: the `run --explain` block per slice.
        #[arg(long)]
        explain: bool,
        /// Draw the scenario posterior over time with the placement per slice (`.svg` or `.png`).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Fly a spec whose obligations are refuted.
        #[arg(long)]
        allow_refuted: bool,
        /// Fly a spec whose safety claims are unknown (not decided by `check`; implied by
        /// --allow-refuted).
        #[arg(long)]
        allow_unknown: bool,
    },
    /// Fly a mission bundle in real time on the autopilot's MAVLink telemetry: per slice,
    /// the spec's `telemetry` rules turn what arrived into evidence, the bundle decides, the
    /// decision is published (NAMED_VALUE_INT, STATUSTEXT) and an entered scenario's
    /// `command` is sent (with --command) until its COMMAND_ACK.
    #[command(
        after_help = "Examples:\n  sortie onboard mission.bin --mavlink udpin:0.0.0.0:14550 --log flight.csv\n  sortie onboard mission.bin --mavlink udpout:127.0.0.1:14550 --command --slices 600\n  sortie onboard mission.bin --mavlink serial:/dev/ttyAMA0:921600 --command --camera front=udp://127.0.0.1:5000\n(the bundle: sortie build spec/uav_case_study.mission -o mission.bin; replay the log: sortie run mission.bin --trace flight.csv)\n"
    )]
    Onboard {
        /// The mission bundle (`sortie build`), the artifact `check` proved.
        bundle: PathBuf,
        /// The autopilot: udpin:HOST:PORT, udpout:HOST:PORT, tcpout:HOST:PORT or serial:PATH:BAUD.
        #[arg(long, value_name = "URL")]
        mavlink: String,
        /// Send the scenarios' commands (COMMAND_LONG); without it they are announced and logged.
        #[arg(long)]
        command: bool,
        /// A camera, as for `fly`: `NAME=DIR`, `NAME=VIDEO` or `NAME=URL`; the scenarios' vision
        /// tasks run on its frames each slice.
        #[arg(long = "camera", value_name = "NAME=SRC")]
        cameras: Vec<String>,
        /// A detector's measure: `TASK=udp:PORT` (a number per line), for a task without a vision kind.
        #[arg(long = "measure", value_name = "TASK=SRC")]
        measures: Vec<String>,
        /// Write the flight log here: a trace `run --trace` replays, with `@` note columns.
        #[arg(long)]
        log: Option<PathBuf>,
        /// Stop after this many slices, 1 to 10^8 (default: on SIGINT/SIGTERM, after the slice).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
        slices: Option<u64>,
        /// The slice length in ms, 0.1 to 3,600,000, instead of the spec's (a fast clock for tests).
        #[arg(long)]
        slice_ms: Option<f64>,
        /// Resends of a command without its COMMAND_ACK (one per slice) before it is logged as failed, 0 to 10.
        #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(0..=10))]
        retries: u32,
        /// The MAVLink system id sortie sends as (the vehicle's, usually).
        #[arg(long, default_value_t = 1)]
        system_id: u8,
    },
    /// Sample a seeded evidence trace from the spec's own DBN (CSV on stdout).
    #[command(
        after_help = "Examples:\n  sortie trace spec/uav_case_study.mission --slices 100 --seed 7 > sampled.csv\n"
    )]
    Trace {
        /// The `.mission` file.
        spec: PathBuf,
        /// Number of slices.
        #[arg(long)]
        slices: u64,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Probability that a cell is left unobserved.
        #[arg(long, default_value_t = 0.0)]
        missing: f64,
        /// Also write the hidden truth here: a CSV with `t` and every variable's sampled
        /// state (the observed ones before any cell is left out).
        #[arg(long)]
        truth: Option<PathBuf>,
        /// Write the trace here instead of stdout.
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
    /// Smooth a trace: every variable's posterior in every slice given the whole trace
    /// (fixed-interval smoothing), and with --viterbi the most probable history of the
    /// unobserved variables. A trace may hold labels of hidden variables and several
    /// flights (each from t = 0).
    #[command(
        after_help = "Examples:\n  sortie smooth spec/uav_case_study.mission --trace spec/traces/case_study.csv\n  sortie smooth spec/uav_case_study.mission --trace spec/traces/case_study.csv --viterbi --format json\n"
    )]
    Smooth {
        /// A `.mission` spec or network file, a `.bif` or an `.xdsl` network.
        spec: PathBuf,
        /// The evidence: `run`'s trace format.
        #[arg(long)]
        trace: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = run::RunFormat::Text)]
        format: run::RunFormat,
        /// Also the most probable joint history (max-product) and its log-probability.
        #[arg(long)]
        viterbi: bool,
        /// Draw the first flight's smoothed and filtered posterior of one variable (SVG or PNG).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// The variable `--plot` draws (default: the decision variable, else the first hidden one).
        #[arg(long)]
        variable: Option<String>,
    },
    /// Learn a spec's tables from flight logs: exact counts where a table is fully
    /// observed, EM over hidden and missing values elsewhere (the E-step is the exact
    /// smoother). Writes the spec with only its table numbers changed, each learned row
    /// commented with the data it rests on, and a report with 95% credible intervals.
    #[command(
        after_help = "Examples:\n  sortie learn spec/uav_case_study.mission --data labels.csv -o learned.mission --report learned.json\n  sortie learn spec/uav_case_study.mission --data log.csv -o learned.mission --prior dirichlet=1 --fix scenario\n  (sortie trace spec/uav_case_study.mission --slices 1000 --truth labels.csv -o log.csv writes both logs)\n"
    )]
    Learn {
        /// A `.mission` spec or network file, a `.bif` or an `.xdsl` network.
        spec: PathBuf,
        /// Flight logs in `run`'s trace format; columns may name hidden variables (labels);
        /// an empty cell is missing; `t` going back to 0 starts the next flight.
        #[arg(long, required = true, num_args = 1..)]
        data: Vec<PathBuf>,
        /// The learned spec.
        #[arg(long, short)]
        output: PathBuf,
        /// Write the report (JSON): the log-likelihood history and every learned row with
        /// its count and 95% credible interval.
        #[arg(long)]
        report: Option<PathBuf>,
        /// The prior of every learned row: `none` (maximum likelihood), `dirichlet=A` (A
        /// pseudo-counts per entry) or `bdeu=ESS`.
        #[arg(long, default_value = "none", value_parser = learn::parse_prior)]
        prior: sortie::learn::em::Prior,
        /// Largest number of EM iterations.
        #[arg(long, default_value_t = 100)]
        iterations: u32,
        /// Stop EM when an iteration gains less log-likelihood than this.
        #[arg(long, default_value_t = 1e-6)]
        tolerance: f64,
        /// Keep these variables' tables as written.
        #[arg(long, num_args = 1..)]
        fix: Vec<String>,
    },
    /// Print a compiled plan: the text dump, or the binary form with `--output FILE.bin`.
    #[command(
        after_help = "Examples:\n  sortie plan spec/uav_case_study.mission --slice initial\n  sortie plan tests/reference/bnlearn/asia.bif -o asia.bin\n"
    )]
    Plan {
        /// A `.mission` spec or network file, a `.bif` or an `.xdsl` network (told apart by content).
        net: PathBuf,
        /// Which plan (default: transition for a mission, static for a BIF).
        #[arg(long, value_enum)]
        slice: Option<run::PlanSlice>,
        /// Write here instead of stdout; a `.bin` name gets the binary form.
        #[arg(long, short)]
        output: Option<PathBuf>,
        /// Refuse a network whose elimination needs more clique entries than this (the
        /// circuit holds about one node per entry; checked before anything is built).
        #[arg(long, default_value_t = run::PLAN_MAX_ENTRIES as u64)]
        max_entries: u64,
    },
    /// The vision tasks on your own images.
    #[command(
        after_help = "Examples:\n  sortie vision synth --out seq --frames 40 --seed 1\n  sortie vision motion --frames seq --out masks\n"
    )]
    Vision {
        /// Refuse frames with more pixels than this (checked from the header, before decoding).
        #[arg(long, global = true, default_value_t = sortie::vision::frames::DEFAULT_MAX_PIXELS)]
        max_pixels: u64,
        #[command(subcommand)]
        command: vision::VisionCommand,
    },
    /// Print a spec in canonical form (to stdout, or in place with --write).
    #[command(
        after_help = "Examples:\n  sortie fmt spec/uav_case_study.mission\n  sortie fmt --check spec/*.mission\n"
    )]
    Fmt {
        /// The `.mission` files.
        #[arg(required = true)]
        specs: Vec<PathBuf>,
        /// Exit 1 if a file is not in canonical form; change nothing.
        #[arg(long)]
        check: bool,
        /// Rewrite the files in place.
        #[arg(long, conflicts_with = "check")]
        write: bool,
    },
    /// Mission statistics: N missions of T slices sampled from the spec's DBN (or from a
    /// WORLD spec with the same observed variables), flown by the engine and scored against
    /// the sampled truth, with 95% intervals; shards merge.
    #[command(
        after_help = "Examples:\n  sortie simulate spec/uav_case_study.mission --missions 10000 --slices 100 --failure health=failed\n  sortie simulate spec/uav_case_study.mission --missions 100000 --slices 100 --truth spec/worlds/false_alarm_2pct.mission\n  sortie simulate spec/uav_case_study.mission --missions 1000000 --slices 100 --shard 1/4 --format json > part1.json\n  sortie simulate --merge part1.json part2.json part3.json part4.json\n"
    )]
    Simulate(simulate::SimulateArgs),
    /// Shell completions for bash, zsh, fish, elvish or PowerShell, on stdout.
    #[command(
        after_help = "Examples:\n  sortie completions bash > /etc/bash_completion.d/sortie\n  sortie completions zsh > ~/.zfunc/_sortie\n"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Man pages: `sortie.1` and one page per subcommand (`sortie-check.1`, ...) in OUT, or
    /// the top-level page on stdout.
    #[command(after_help = "Examples:\n  sortie man --out man/\n  sortie man | man -l -\n")]
    Man {
        /// The folder to write the pages to.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// `infer --plan`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum PlanArg {
    Auto,
    Circuit,
    Factor,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Format {
    Text,
    Json,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum CheckFormat {
    Text,
    Json,
    /// JUnit XML: one testcase per obligation.
    Junit,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum EngineArg {
    Auto,
    Exact,
    Z3,
}

/// The version line: the crate's, and the formats it reads and writes.
fn version_text() -> &'static str {
    static TEXT: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
        format!(
            "{} (spec language {}, mission bundle format {}, plan format {})",
            env!("CARGO_PKG_VERSION"),
            sortie::spec::LANGUAGE_VERSION,
            sortie::compiled::bundle::VERSION,
            sortie::compile::dump::VERSION
        )
    });
    &TEXT
}

// Kept whole (tests/architecture.rs, CLEARER_WHOLE): one arm per subcommand, each only
// turning its arguments into a library call, so the command grammar reads in one place.
fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so a closed stdout becomes a panic in `println!`. Like other
    // Unix tools, a `sortie ... | head` should just end (killed by SIGPIPE, status 141).
    // Safety: called first thing in main, before any thread exists; SIG_DFL is a valid
    // disposition for SIGPIPE.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let cache = !cli.no_cache;
    let res = match cli.command {
        Command::Check { spec, format, quiet, engine, witness, emit_smt, no_robustness, core_report, uncertainty } => {
            let backend = match engine {
                EngineArg::Auto => Choice::Auto,
                EngineArg::Exact => Choice::Exact,
                EngineArg::Z3 => Choice::Z3,
            };
            let opts = Options {
                backend,
                robustness: !no_robustness,
                emit_smt: emit_smt.is_some(),
                decisions: true,
                core_report: None,
            };
            check::core_report(core_report.as_deref(), opts).and_then(|opts| {
                let outputs = (witness.as_deref(), emit_smt.as_deref());
                check::check(&spec, format, quiet, &opts, outputs.0, outputs.1, uncertainty.as_deref())
            })
        }
        Command::Fmt { specs, check, write } => fmt(&specs, check, write),
        Command::Run { format, marginals, .. } if marginals && format != run::RunFormat::Json => {
            Err(anyhow::anyhow!("--marginals needs --format json"))
        }
        Command::Run { format, explain, .. } if explain && format != run::RunFormat::Text => {
            Err(anyhow::anyhow!("--explain is a text report; drop --format or use --format text"))
        }
        Command::Run { spec, trace, format, marginals, explain, plot, allow_refuted, allow_unknown } => {
            let gate = Gate { refuted: allow_refuted, unknown: allow_unknown, cache };
            run::run(&spec, &trace, &run::RunOptions { format, marginals, explain, plot, gate })
        }
        Command::Fpga { spec, out, frac_bits, dsp, simulate, synth, format } => build::fpga(
            &spec,
            &out,
            frac_bits,
            build::FpgaSteps { lanes: dsp, simulate, synth, json: format == Format::Json },
        ),
        Command::Vectors { spec, out, frac_bits } => build::vectors(&spec, &out, frac_bits),
        Command::Build { spec, output, emit_c, no_source, allow_unknown } => {
            let gate = Gate { refuted: false, unknown: allow_unknown, cache };
            build::build(&spec, output.as_deref(), emit_c.as_deref(), no_source, gate)
        }
        Command::Trace { spec, slices, seed, missing, truth, output } => {
            run::trace(&spec, slices, seed, missing, truth.as_deref(), output.as_deref())
        }
        Command::Plan { net, slice, output, max_entries } => {
            run::plan(&net, slice, output.as_deref(), max_entries.into())
        }
        Command::Simulate(args) => simulate::simulate(&args, cache),
        Command::Smooth { spec, trace, format, viterbi, plot, variable } => learn::smooth(&learn::SmoothArgs {
            spec: &spec,
            trace: &trace,
            format,
            viterbi,
            plot: plot.as_deref(),
            variable: variable.as_deref(),
        }),
        Command::Learn { spec, data, output, report, prior, iterations, tolerance, fix } => {
            learn::learn(&learn::LearnArgs {
                spec: &spec,
                data: &data,
                output: &output,
                report: report.as_deref(),
                prior,
                iterations,
                tolerance,
                fix: &fix,
            })
        }
        Command::Fly { format, explain, .. } if explain && format != run::RunFormat::Text => {
            Err(anyhow::anyhow!("--explain is a text report; drop --format or use --format text"))
        }
        Command::Fly { spec, cameras, sources, slices, format, explain, plot, allow_refuted, allow_unknown } => {
            let gate = Gate { refuted: allow_refuted, unknown: allow_unknown, cache };
            fly::fly(&spec, &fly::FlyOptions { cameras, sources, slices, format, explain, plot, gate })
        }
        Command::Onboard { bundle, mavlink, command, cameras, measures, log, slices, slice_ms, retries, system_id } => {
            let args =
                onboard::OnboardArgs { mavlink, command, cameras, measures, log, slices, slice_ms, retries, system_id };
            onboard::run(&bundle, args)
        }
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "sortie", &mut std::io::stdout());
            Ok(ExitCode::SUCCESS)
        }
        Command::Man { out } => man(out.as_deref()),
        Command::Vision { max_pixels, command } => {
            sortie::vision::frames::set_max_pixels(max_pixels);
            vision::run(command)
        }
        Command::Graph { spec, format, output } => interop::run_graph(&spec, format, output.as_deref()),
        Command::Import { file, as_network, output } => interop::run_import(&file, as_network, output.as_deref()),
        Command::Export { spec, to, output } => interop::run_export(&spec, to, output.as_deref()),
        Command::Infer { net, evidence, evidence_file, format, plan, max_entries, threads } => {
            let form = match plan {
                PlanArg::Auto => sortie::infer::PlanForm::Auto,
                PlanArg::Circuit => sortie::infer::PlanForm::Circuit,
                PlanArg::Factor => sortie::infer::PlanForm::Factor,
            };
            let batch = infer::Batch { file: evidence_file.as_deref(), threads };
            infer::run(&net, &evidence, batch, format == Format::Json, form, max_entries.into())
        }
    };
    match res {
        Ok(code) => code,
        Err(e) => {
            match e.downcast_ref::<Rendered>() {
                Some(r) => eprintln!("{}", r.0),
                None => eprintln!("error: {e:#}"),
            }
            ExitCode::from(2)
        }
    }
}

/// Diagnostics already rendered with file, line, column and caret: printed as they are.
#[derive(Debug)]
pub(crate) struct Rendered(pub String);

impl std::fmt::Display for Rendered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Rendered {}

/// An error made of rendered diagnostics.
pub(crate) fn rendered(text: String) -> anyhow::Error {
    anyhow::Error::new(Rendered(text.trim_end().to_string()))
}

/// Loads a spec that checks clean: the engine runs only what `check` accepts.
pub(crate) fn load_checked(path: &Path) -> Result<sortie::model::Model> {
    load(path, Gate::default())
}

/// What a command lets through of a spec whose claims do not all hold.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Gate {
    /// Run a spec with refuted obligations (`--allow-refuted`).
    pub refuted: bool,
    /// Run a spec whose safety claims are unknown (`--allow-unknown`; `--allow-refuted`
    /// implies it).
    pub unknown: bool,
    /// Reuse a clean verdict of the same spec by the same build (off with `--no-cache`).
    pub cache: bool,
}

/// Loads a spec that validates; refuted obligations and unknown safety claims are an error
/// unless the gate lets them through (then they are printed as warnings on stderr).
pub(crate) fn load(path: &Path, gate: Gate) -> Result<sortie::model::Model> {
    let src = crate::read(path)?;
    let name = path.display().to_string();
    let kind = sortie::interop::FileKind::sniff(&src);
    if kind != sortie::interop::FileKind::Mission {
        anyhow::bail!(
            "{name} is {kind}, not a mission spec; this command needs a mission \
             (`sortie import {name} --as-network` gives the blocks to paste into one)"
        );
    }
    // A clean verdict of these bytes by this build is not re-checked (`cli/verdicts.rs`).
    let cache = verdicts::dir(gate.cache);
    let key = verdicts::key(&src, "load: default options, no robustness");
    if let Some(dir) = &cache
        && verdicts::is_clean_in(dir, &key)
        && let Some(model) = sortie::pipeline::lower_source(&src)
    {
        return Ok(model);
    }
    let opts = Options { robustness: false, ..Options::default() };
    let checked = sortie::pipeline::check_source_with(&src, &opts);
    if checked.has_errors() {
        return Err(crate::rendered(render_with(&name, &src, &checked.diagnostics, crate::color())));
    }
    if checked.model.is_none() {
        return Err(crate::rendered(render_with(&name, &src, &[sortie::pipeline::no_mission()], crate::color())));
    }
    let report = checked.report.as_ref().expect("no errors, so a report");
    if report.refuted() && gate.refuted {
        eprint!("{}", render_with(&name, &src, &refutations(report), crate::color()));
        eprintln!("{name}: refuted obligations, running anyway (--allow-refuted)");
    } else if report.refuted() {
        let shown = render_with(&name, &src, &refutations(report), crate::color());
        let why = format!("{name}: refuted obligations; the engine runs only specs that check clean");
        return Err(crate::rendered(format!("{shown}{why}")));
    }
    let unknown: Vec<String> = report
        .unknown_safety()
        .map(|o| {
            let (line, col) = sortie::spec::span::line_col(&src, o.span.start);
            format!("{name}:{line}:{col}: unknown: {}: {}", o.id, o.message)
        })
        .collect();
    if !unknown.is_empty() {
        let list = unknown.join("\n");
        // `--allow-refuted` already runs a spec whose claims do not all hold.
        if !gate.unknown && !gate.refuted {
            let why = format!(
                "{name}: safety claims are unknown (not proved); the engine runs only specs whose safety claims \
                 are proved (--allow-unknown runs it anyway)"
            );
            return Err(crate::rendered(format!("{list}\n{why}")));
        }
        if !gate.refuted {
            eprintln!("{list}\n{name}: safety claims unknown, running anyway (--allow-unknown)");
        }
    }
    if let Some(dir) = &cache
        && !report.refuted()
        && report.unknown_safety().next().is_none()
    {
        verdicts::remember_in(dir, &key);
    }
    Ok(checked.model.expect("checked clean").0)
}

pub(crate) fn read(path: &Path) -> Result<String> {
    files::read_text(path, sortie::spec::parse::MAX_FILE as u64)
}

pub(crate) fn color() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

fn fmt(paths: &[PathBuf], check: bool, write: bool) -> Result<ExitCode> {
    let mut code = 0;
    for path in paths {
        let src = read(path)?;
        let name = path.display().to_string();
        let parsed = sortie::spec::parse(&src);
        if !parsed.diagnostics.is_empty() {
            eprint!("{}", render_with(&name, &src, &parsed.diagnostics, color()));
            code = 2;
            continue;
        }
        let out = print(&parsed.ast, &src, &parsed.comments);
        if check {
            if out != src {
                eprintln!("{name}: not in canonical form (run `sortie fmt --write {name}`)");
                code = code.max(1);
            }
        } else if write {
            if out != src {
                files::write_atomic(path, out.as_bytes())?;
            }
        } else {
            print!("{out}");
        }
    }
    Ok(ExitCode::from(code))
}

/// `sortie man [--out DIR]`.
fn man(out: Option<&std::path::Path>) -> anyhow::Result<ExitCode> {
    let cmd = Cli::command();
    let Some(dir) = out else {
        clap_mangen::Man::new(cmd).render(&mut std::io::stdout())?;
        return Ok(ExitCode::SUCCESS);
    };
    std::fs::create_dir_all(dir)?;
    let mut pages = vec![("sortie".to_string(), cmd.clone())];
    for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
        // clap names are 'static; a page name lives until the process ends anyway.
        let name: &'static str = Box::leak(format!("sortie-{}", sub.get_name()).into_boxed_str());
        pages.push((name.to_string(), sub.clone().name(name)));
    }
    for (name, page) in pages {
        let mut text = Vec::new();
        clap_mangen::Man::new(page).render(&mut text)?;
        let path = dir.join(format!("{name}.1"));
        crate::files::check_output(&path, &[])?;
        std::fs::write(&path, text)?;
    }
    eprintln!("{}: man pages written", dir.display());
    Ok(ExitCode::SUCCESS)
}
