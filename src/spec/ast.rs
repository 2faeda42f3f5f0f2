//! The syntax tree of a `.mission` file: what was written, with a span on every node.
//!
//! Nothing here knows probability; names are unresolved and numbers are still literals.

use super::span::Span;

/// A name as written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ident {
    /// The text.
    pub name: String,
    /// Where.
    pub span: Span,
}

/// A numeric literal, kept as its text so that nothing is rounded before lowering.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Number {
    /// The literal, e.g. `0.995` or `1e-9`.
    pub text: String,
    /// Where.
    pub span: Span,
}

/// A string literal (quotes removed, escapes resolved).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Str {
    /// The value.
    pub value: String,
    /// Where, including the quotes.
    pub span: Span,
}

/// A whole spec.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Ast {
    /// The top-level items in source order.
    pub items: Vec<Item>,
}

/// A top-level item.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Item {
    /// `mission NAME { fields }`
    Mission(Block),
    /// `platform NAME { fields }`
    Platform(Block),
    /// `decision_core { fields }`
    DecisionCore(Block),
    /// `signal NAME ["title"]`
    Signal(Signal),
    /// `camera NAME ["title"] { rate .. }`
    Camera(Camera),
    /// `region NAME ["title"] { lut .. }`: a reconfigurable region of the fabric.
    Region(Region),
    /// `task NAME ["title"] { sw {..} hw {..} }`
    Task(Task),
    /// `scenario ID "title" { run .. priority N [emergency] }`
    Scenario(Scenario),
    /// `network { decls }`
    Network(NetBlock),
    /// `mcdm { decls }`
    Mcdm(NetBlock),
    /// `telemetry { rules }`: what the autopilot's MAVLink messages say to the DBN onboard.
    Telemetry(Telemetry),
}

impl Item {
    /// The item's whole span.
    pub fn span(&self) -> Span {
        match self {
            Item::Mission(b) | Item::Platform(b) | Item::DecisionCore(b) => b.span,
            Item::Signal(s) => s.span,
            Item::Camera(c) => c.span,
            Item::Region(r) => r.span,
            Item::Task(t) => t.span,
            Item::Scenario(s) => s.span,
            Item::Network(n) | Item::Mcdm(n) => n.span,
            Item::Telemetry(t) => t.span,
        }
    }
}

/// A keyword block of fields: `mission`, `platform`, `decision_core`, and a task's `sw`/`hw`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Block {
    /// The block's name, if the form has one.
    pub name: Option<Ident>,
    /// The fields in order.
    pub fields: Vec<Field>,
    /// `region NAME`: the reconfigurable region an `hw` block loads into (lowering refuses
    /// it elsewhere).
    pub region: Option<(Ident, Ident)>,
    /// The whole block.
    pub span: Span,
}

/// `key value [unit] [assumed]`, e.g. `latency 42 ms assumed` or `lut 13%`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    /// The field name.
    pub key: Ident,
    /// The value.
    pub value: Number,
    /// The unit word or `%`.
    pub unit: Option<Ident>,
    /// Marked `assumed`: not a measured figure.
    pub assumed: bool,
    /// The whole field.
    pub span: Span,
}

/// `signal NAME ["title"]`: a health-management signal a sensor may read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Signal {
    /// Its name.
    pub name: Ident,
    /// Optional description.
    pub title: Option<Str>,
    /// Where.
    pub span: Span,
}

/// `camera NAME ["title"] { rate 20 Hz }`: a camera the vision tasks read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Camera {
    /// Its name, as scenarios and sensors write it (`run motion_detection(front)`).
    pub name: Ident,
    /// Optional description.
    pub title: Option<Str>,
    /// Its fields (`rate`).
    pub fields: Block,
    /// Where.
    pub span: Span,
}

/// `region NAME ["title"] { lut 20% ff 10% dsp 0 bram18 35% }`: a reconfigurable
/// partition of the fabric, reserved in every placement, that holds one task's partial
/// bitstream at a time.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Region {
    /// Its name, as `hw` blocks write it (`region rp0`).
    pub name: Ident,
    /// Optional description.
    pub title: Option<Str>,
    /// Its fabric shares.
    pub fields: Block,
    /// Where.
    pub span: Span,
}

/// `task NAME ["title"] { [kind KIND] [period T] sw { .. } hw { .. } }`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Task {
    /// Its name.
    pub name: Ident,
    /// Optional description.
    pub title: Option<Str>,
    /// `kind KIND`: which vision routine it is, and so the measure its sensors read.
    pub kind: Option<Ident>,
    /// Task-level fields (`period`), in order.
    pub fields: Vec<Field>,
    /// The software implementation's figures.
    pub sw: Option<Block>,
    /// The hardware implementation's figures.
    pub hw: Option<Block>,
    /// Where.
    pub span: Span,
}

/// `scenario ID "title" { run a(front), b  priority 3  emergency }`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scenario {
    /// The id, e.g. `S0`.
    pub id: Ident,
    /// The description.
    pub title: Option<Str>,
    /// The tasks it runs.
    pub runs: Vec<Run>,
    /// `priority N`, 1 = most urgent.
    pub priority: Option<Number>,
    /// The `emergency` flag.
    pub emergency: Option<Span>,
    /// `pin task=hw, ...`: the sites some of its tasks are held to.
    pub pins: Vec<Pin>,
    /// `hysteresis P`: this scenario replaces the held one only when it beats it by P.
    pub hysteresis: Option<Number>,
    /// `dwell N`: this scenario replaces the held one only after N slices in a row.
    pub dwell: Option<Number>,
    /// `command land`: what `sortie onboard` asks the autopilot when the scenario is entered.
    pub command: Option<CommandClause>,
    /// Where.
    pub span: Span,
}

/// `command ACTION [MODE]` in a scenario: `land`, `return_to_launch`, `loiter`, `hold`,
/// `mode NAME|NUMBER` or `none`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CommandClause {
    /// The action word.
    pub action: Ident,
    /// `mode`'s argument: an ArduPilot mode name or a custom mode number.
    pub mode: Option<ModeArg>,
    /// Where.
    pub span: Span,
}

/// The argument of `command mode`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModeArg {
    /// A mode name (`guided`, `brake`).
    Name(Ident),
    /// The autopilot's custom mode number.
    Number(Number),
}

/// `telemetry { rule* }`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Telemetry {
    /// The rules in order.
    pub rules: Vec<TelemetryRule>,
    /// Where.
    pub span: Span,
}

/// One line of a `telemetry` block.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TelemetryRule {
    /// `VAR STATE when CONDITION [else STATE]`: an observed variable read from telemetry.
    State {
        /// The sensor or source.
        var: Ident,
        /// The state it reads while the condition holds.
        state: Ident,
        /// The condition.
        condition: Condition,
        /// The state it reads otherwise (a two-state variable's other state when absent).
        otherwise: Option<Ident>,
        /// Where.
        span: Span,
    },
    /// `measure TASK named "NAME"`: the `NAMED_VALUE_FLOAT` that carries a task's measure.
    Measure {
        /// The task (one without a vision kind).
        task: Ident,
        /// The MAVLink name (at most 10 bytes).
        name: Str,
        /// Where.
        span: Span,
    },
}

/// What a telemetry rule tests.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Condition {
    /// `sys_status unhealthy [{BIT, ...}]`: a present, enabled sensor (of those listed, or
    /// any) reports unhealthy.
    Unhealthy {
        /// The message (`sys_status`).
        message: Ident,
        /// The sensor bits, empty for any.
        bits: Vec<Ident>,
        /// Where.
        span: Span,
    },
    /// `MESSAGE.FIELD below|above VALUE`.
    Compare {
        /// The message.
        message: Ident,
        /// The field.
        field: Ident,
        /// `above` (else `below`).
        above: bool,
        /// The threshold.
        value: Number,
        /// Where.
        span: Span,
    },
    /// `heartbeat missing N`: no autopilot HEARTBEAT for N slices.
    HeartbeatMissing {
        /// The slices.
        slices: Number,
        /// Where.
        span: Span,
    },
}

/// `task=site` in a scenario's `pin` clause.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pin {
    /// The task.
    pub task: Ident,
    /// `hw` or `sw`.
    pub site: Ident,
    /// Where.
    pub span: Span,
}

/// One task a scenario runs, with its camera where relevant.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Run {
    /// The task.
    pub task: Ident,
    /// `front` or `bottom`.
    pub camera: Option<Ident>,
    /// Where.
    pub span: Span,
}

/// `network { .. }` or `mcdm { .. }`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NetBlock {
    /// The declarations in order.
    pub decls: Vec<Decl>,
    /// Where.
    pub span: Span,
}

/// A declaration inside `network` or `mcdm`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Decl {
    /// A variable with its kind and states.
    Var(VarDecl),
    /// A CPT.
    Cpt(CptDecl),
    /// `failure VAR = STATE`
    Failure(FailureDecl),
    /// `input VAR` (mcdm): the DBN variable the MCDM reads.
    Input(Ident, Span),
    /// `threshold STATE >= P`: decide STATE whenever its posterior reaches P.
    Threshold(ThresholdDecl),
    /// `fallback STATE`: the scenario flown when no placement is feasible.
    Fallback(Ident, Span),
    /// `hysteresis P`: a scenario replaces the held one only when its posterior beats the
    /// held one's by P.
    Hysteresis(Number, Span),
    /// `dwell N`: a scenario replaces the held one only after N slices in a row.
    Dwell(Number, Span),
    /// `switches K in W`: at most K scenario switches in any W slices (an obligation).
    Switches(Number, Number, Span),
}

impl Decl {
    /// The declaration's whole span.
    pub fn span(&self) -> Span {
        match self {
            Decl::Var(v) => v.span,
            Decl::Cpt(c) => c.span,
            Decl::Failure(f) => f.span,
            Decl::Input(_, s) | Decl::Fallback(_, s) | Decl::Hysteresis(_, s) | Decl::Dwell(_, s) => *s,
            Decl::Switches(_, _, s) => *s,
            Decl::Threshold(t) => t.span,
        }
    }
}

/// `KIND NAME { s1, s2 } [reads SOURCE[(camera)]] [weight W utility { .. }]`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VarDecl {
    /// The kind keyword as written (`chance`, `sensor`, `criterion`, ...).
    pub kind: Ident,
    /// The variable.
    pub name: Ident,
    /// `"title"`: a display name (GeNIe's `<name>`), shown where titles are shown (boxed:
    /// most variables have none, and `Decl` stays small).
    pub title: Option<Box<Str>>,
    /// Its states in order.
    pub states: Vec<Ident>,
    /// `[KEY = "VALUE", STATE.KEY = "VALUE", ...]`: properties other tools give the variable
    /// or its states, kept through import and export.
    pub attributes: Vec<Attribute>,
    /// What a sensor or external factor reads.
    pub reads: Option<Run>,
    /// `above X`: the measure at which a task sensor reads its last state.
    pub above: Option<Number>,
    /// A criterion's weight.
    pub weight: Option<Number>,
    /// A criterion's utility per state.
    pub utility: Vec<(Ident, Number)>,
    /// `from FIGURE {STATE AT_LEAST ...}`: the state computed from a placement's figure.
    pub from: Option<Box<FromClause>>,
    /// Where.
    pub span: Span,
}

/// `KEY = "VALUE"` or `STATE.KEY = "VALUE"` in a variable's attribute list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Attribute {
    /// The state it belongs to, or none for the variable's own.
    pub state: Option<Ident>,
    /// The key (`id`, `diagtype`, `fault`, ...).
    pub key: Ident,
    /// The value.
    pub value: Str,
}

/// `from FIGURE {STATE AT_LEAST ...}` on an MCDM criterion or subcriterion.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FromClause {
    /// The figure (`speedup`, `area`, ...).
    pub figure: Ident,
    /// Per listed state, the least figure at which it holds (first met wins).
    pub cuts: Vec<(Ident, Number)>,
    /// Where.
    pub span: Span,
}

/// A parent reference, `x` or `x[t-1]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParentRef {
    /// The parent.
    pub name: Ident,
    /// Slices back: 0 = same slice.
    pub lag: u32,
    /// Where.
    pub span: Span,
}

/// `[initial] CHILD [| parents] { body }`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CptDecl {
    /// Slice-0 table rather than the transition table.
    pub initial: bool,
    /// The child variable.
    pub child: Ident,
    /// Its parents in order.
    pub parents: Vec<ParentRef>,
    /// The rows; a parentless CPT has one row with an empty key.
    pub rows: Vec<Row>,
    /// Where.
    pub span: Span,
}

/// One CPT row: `key: distribution`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Row {
    /// Parent states or wildcards, or `otherwise`.
    pub key: RowKey,
    /// The distribution over the child's states.
    pub dist: Dist,
    /// Where.
    pub span: Span,
}

/// Which parent configurations a row covers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RowKey {
    /// One pattern per parent.
    Pattern(Vec<Pat>),
    /// Every configuration no earlier row covers.
    Otherwise(Span),
    /// The single row of a parentless CPT.
    Unconditional,
}

/// A parent-state pattern.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Pat {
    /// `*`
    Any(Span),
    /// A state name.
    State(Ident),
}

/// A distribution over the child's states.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Dist {
    /// `a 0.9 b 0.1`: every state named.
    Named(Vec<(Ident, Number)>, Span),
    /// `{a 1}`: the named states, all others 0.
    Sparse(Vec<(Ident, Number)>, Span),
    /// `[0.9 0.1]`: in declaration order.
    Positional(Vec<Number>, Span),
}

impl Dist {
    /// Where.
    pub fn span(&self) -> Span {
        match self {
            Dist::Named(_, s) | Dist::Sparse(_, s) | Dist::Positional(_, s) => *s,
        }
    }
}

/// `failure VAR = STATE`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FailureDecl {
    /// The observed variable.
    pub var: Ident,
    /// The state that counts as a failure.
    pub state: Ident,
    /// Where.
    pub span: Span,
}

/// `threshold STATE >= P`
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ThresholdDecl {
    /// A state of the decision variable.
    pub state: Ident,
    /// The posterior at which it is chosen.
    pub at_least: Number,
    /// `immediate`: the rule's scenario is flown at once, past hysteresis and dwell.
    pub immediate: Option<Span>,
    /// Where.
    pub span: Span,
}

/// A comment, kept for the formatter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Comment {
    /// The text including `//` or `/* */`.
    pub text: String,
    /// Where.
    pub span: Span,
}
