//! The mission bundle: the one artifact built on the host from a checked spec
//! (`sortie build`) and read by every backend. This is its `core`-only reader:
//! `Bundle::from_bytes` validates a byte slice once and borrows typed views into it, no copy
//! and no allocation; `Bundle::mission` is the `Mission` that `step` runs.
//!
//! Layout (little-endian; every section starts at a multiple of 8 bytes, so the bytes must
//! be 8-byte aligned in memory):
//!
//! ```text
//! 0   magic "SRTMISN\0"          8 bytes
//! 8   version                    u32 (= VERSION)
//! 12  number format              u32 (`Real::FORMAT`; 0 = f64)
//! 16  total length in bytes      u32
//! 20  checksum                   u32, CRC-32 of the whole bundle with this field zeroed
//! 24  SHA-256 of the spec text   32 bytes
//! 56  number of sections         u32 (= N_SECTIONS)
//! 60  reserved                   u32 (= 0)
//! 64  directory                  N_SECTIONS x (offset u32, length in bytes u32)
//!     sections, in `Section` order, each padded with zeros to a multiple of 8
//! ```
//!
//! A section is an array of one element type: u32, the number type `T`, f64, `[u32; 2]`,
//! `Node` (12 bytes: tag u32, operands u32 u32, exactly `Node`'s `repr(u32)` layout) or
//! bytes. `SCALARS` holds the counts (see `Scalar`). `NAMES` is a string table: u32 count,
//! count u32 end offsets, UTF-8 bytes; the strings are the DBN variable names, the state
//! names (in indicator order), the alternatives' names (in `alt_base` order), then per MCDM
//! external its name and its state names. `SOURCE` is the spec text (empty when stripped).
//!
//! Validation checks the structure first (header, directory, section bounds and element
//! sizes), then the checksum, then every table: node tags and operands, input and output
//! indices, plan shapes against each other, probabilities finite and in [0, 1], rule and
//! failure indices, the placement table, the names. Every error carries the byte offset of
//! what was wrong. After it, nothing a `step` reads can be out of range.

use super::decide::{Holds, Thresholds};
use super::filter::{PlanRef, Prediction};
use super::mission::{Mission, Placement, Scenarios};
use super::{ABSENT, Node, Real};
use bytemuck::AnyBitPattern;

/// The bundle's first bytes.
pub const MAGIC: &[u8; 8] = b"SRTMISN\0";
/// The layout version this reader accepts.
pub const VERSION: u32 = 3;
/// Bytes before the directory.
pub const HEADER: usize = 64;
/// The largest bundle (offsets are u32).
pub const MAX_BYTES: usize = u32::MAX as usize;

/// The sections, in file order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Section {
    /// u32 counts, indexed by `Scalar`.
    Scalars,
    /// Slice 0's nodes.
    InitialNodes,
    /// Slice 0's parameters (`T`).
    InitialParams,
    /// Slice 0's output nodes (u32).
    InitialOutputs,
    /// Slice 0's node per indicator (u32, `ABSENT` when none).
    InitialIndicatorNode,
    /// The transition's nodes.
    TransitionNodes,
    /// The transition's parameters (`T`).
    TransitionParams,
    /// The transition's output nodes.
    TransitionOutputs,
    /// The transition's node per indicator.
    TransitionIndicatorNode,
    /// Per DBN variable, its first indicator (u32).
    IndicatorOffset,
    /// The prediction map (`T`, scenarios x interface states, row-major).
    Prediction,
    /// Per scenario, its priority (u32).
    Priority,
    /// Per threshold rule, its scenario (u32).
    ThresholdState,
    /// Per threshold rule, its threshold (`T`).
    ThresholdAt,
    /// Per threshold rule, 1 when it is `immediate` (u32).
    ThresholdImmediate,
    /// Per scenario, the hysteresis margin it needs (`T`; 0: none).
    HoldMargin,
    /// Per scenario, the dwell it needs in slices (u32; 0 or 1: none).
    HoldDwell,
    /// Declared failures ([u32; 2]: variable, state).
    Failures,
    /// MCDM externals ([u32; 2]: MCDM variable, states).
    Externals,
    /// Per scenario, its first alternative; one more entry for the end (u32).
    AltBase,
    /// The placement table (u32; see `mission::Placement`).
    Choice,
    /// Expected utilities (f64; see `mission::Placement`).
    Eu,
    /// Per configuration of the regions and alternative, the configuration after it (u32).
    NextConfig,
    /// Per configuration of the regions and alternative, its load time in ms (f64).
    LoadMs,
    /// The string table.
    Names,
    /// The spec's text.
    Source,
}

/// Number of sections.
pub const N_SECTIONS: usize = 26;

const SECTION_NAMES: [&str; N_SECTIONS] = [
    "scalars",
    "initial nodes",
    "initial params",
    "initial outputs",
    "initial indicator nodes",
    "transition nodes",
    "transition params",
    "transition outputs",
    "transition indicator nodes",
    "indicator offsets",
    "prediction",
    "priority",
    "threshold states",
    "thresholds",
    "immediate rules",
    "hysteresis margins",
    "dwells",
    "failures",
    "externals",
    "alternative bases",
    "placement table",
    "expected utilities",
    "next configurations",
    "load times",
    "names",
    "source",
];

/// The entries of the `Scalars` section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Scalar {
    /// DBN variables.
    Vars,
    /// Indicators (all states of all variables).
    Indicators,
    /// Interface states (the belief's length).
    Interface,
    /// Slice 0's root node.
    InitialRoot,
    /// The transition's root node.
    TransitionRoot,
    /// The transition's belief inputs (0 when the interface is a single state).
    TransitionBelief,
    /// Bit 0: a prediction map; bit 1: scenarios; bit 2: a placement table.
    Flags,
    /// The decision variable (`ABSENT` without scenarios).
    DecisionVar,
    /// Scenarios (the decision variable's states).
    States,
    /// The emergency scenario or `ABSENT`.
    Emergency,
    /// The fallback scenario or `ABSENT`.
    Fallback,
    /// MCDM external evidence codes.
    Codes,
    /// MCDM variables.
    McdmVars,
    /// Configurations of the reconfigurable regions (1 without regions).
    Configs,
}

/// Number of scalars.
pub const N_SCALARS: usize = 14;

/// `Scalar::Flags` bits.
pub mod flags {
    /// The bundle has a prediction map.
    pub const PREDICTION: u32 = 1;
    /// The bundle has scenarios (a decision variable).
    pub const SCENARIOS: u32 = 2;
    /// The bundle has a placement table.
    pub const PLACEMENT: u32 = 4;
}

/// The largest placement table (entries): scenarios x external evidence codes.
pub const MAX_CHOICES: usize = 1 << 22;

/// What was wrong with a bundle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Problem {
    /// Shorter than its header or its declared length.
    Truncated,
    /// Not a sortie mission bundle.
    BadMagic,
    /// A layout version this reader does not know.
    Version(u32),
    /// Built for another number format.
    Format {
        /// In the bundle.
        found: u32,
        /// This reader's.
        expected: u32,
    },
    /// The declared length is not the slice's.
    Length {
        /// Declared.
        declared: u32,
        /// Given.
        actual: usize,
    },
    /// The bytes do not start at a multiple of 8 in memory.
    Misaligned,
    /// This reader runs on a big-endian machine; bundles are little-endian.
    BigEndianHost,
    /// The stored checksum does not match the bytes.
    Checksum {
        /// Stored.
        stored: u32,
        /// Computed.
        computed: u32,
    },
    /// The directory is malformed (count, reserved field).
    Directory,
    /// A section is out of bounds, overlaps another, is unaligned or is not a whole number
    /// of elements.
    SectionBounds(Section),
    /// A section has the wrong number of elements for the counts.
    SectionLength(Section),
    /// A node's tag is not a node kind.
    NodeTag,
    /// A node's operand does not precede it.
    Operand,
    /// An index (input, node, variable, state, scenario, alternative) is out of range.
    Index(Section),
    /// A number is NaN, infinite or outside [0, 1].
    Number(Section),
    /// The plans do not fit together (interface, indicators, flags).
    Shape,
    /// The string table is malformed or not UTF-8.
    Names,
}

impl core::fmt::Display for Problem {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let name = |s: &Section| SECTION_NAMES[*s as usize];
        match self {
            Problem::Truncated => write!(f, "the bundle is truncated"),
            Problem::BadMagic => write!(f, "not a sortie mission bundle (no SRTMISN magic)"),
            Problem::Version(v) => write!(f, "bundle layout version {v}; this reader knows version {VERSION}"),
            Problem::Format { found, expected } => {
                write!(f, "the bundle's numbers are format {found}; this reader runs format {expected}")
            }
            Problem::Length { declared, actual } => {
                write!(f, "the bundle declares {declared} bytes but {actual} were given")
            }
            Problem::Misaligned => write!(f, "the bundle's bytes are not 8-byte aligned in memory"),
            Problem::BigEndianHost => write!(f, "bundles are little-endian and this machine is big-endian"),
            Problem::Checksum { stored, computed } => {
                write!(f, "checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")
            }
            Problem::Directory => write!(f, "malformed section directory"),
            Problem::SectionBounds(s) => write!(f, "section `{}` is out of bounds or misaligned", name(s)),
            Problem::SectionLength(s) => write!(f, "section `{}` has the wrong length", name(s)),
            Problem::NodeTag => write!(f, "a node has an unknown tag"),
            Problem::Operand => write!(f, "a node's operand does not precede it"),
            Problem::Index(s) => write!(f, "an index in `{}` is out of range", name(s)),
            Problem::Number(s) => write!(f, "a number in `{}` is not finite, not in [0, 1] or subnormal", name(s)),
            Problem::Shape => write!(f, "the plans and tables do not fit together"),
            Problem::Names => write!(f, "the string table is malformed"),
        }
    }
}

/// A bundle that could not be read: what, and at which byte.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BundleError {
    /// Byte offset of the first problem.
    pub offset: usize,
    /// The problem.
    pub problem: Problem,
}

impl core::error::Error for BundleError {}

impl core::fmt::Display for BundleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "invalid bundle at byte {}: {}", self.offset, self.problem)
    }
}

fn err<X>(offset: usize, problem: Problem) -> Result<X, BundleError> {
    Err(BundleError { offset, problem })
}

fn word(bytes: &[u8], at: usize) -> Result<u32, BundleError> {
    match bytes.get(at..at + 4) {
        Some(w) => Ok(u32::from_le_bytes([w[0], w[1], w[2], w[3]])),
        None => err(at, Problem::Truncated),
    }
}

/// The CRC-32 of `bytes` with the checksum field (bytes 20..24) read as zero.
pub fn checksum(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(bytes.get(..20).unwrap_or(bytes));
    if bytes.len() >= 24 {
        h.update(&[0; 4]);
        h.update(&bytes[24..]);
    }
    h.finalize()
}

/// A validated bundle: typed views into its bytes.
#[derive(Clone, Copy, Debug)]
pub struct Bundle<'a, T = f64> {
    bytes: &'a [u8],
    sections: [(usize, usize); N_SECTIONS],
    mission: Mission<'a, T>,
    names: Names<'a>,
}

/// The string table.
#[derive(Clone, Copy, Debug)]
pub struct Names<'a> {
    ends: &'a [u32],
    text: &'a [u8],
}

impl<'a> Names<'a> {
    /// Number of strings.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// String `k` (empty when out of range; validated UTF-8).
    pub fn get(&self, k: usize) -> &'a str {
        let start = if k == 0 { 0 } else { self.ends.get(k - 1).map_or(0, |&e| e as usize) };
        let end = self.ends.get(k).map_or(start, |&e| e as usize);
        self.text.get(start..end).and_then(|b| core::str::from_utf8(b).ok()).unwrap_or("")
    }
}

/// Reads one section as elements of `X`.
struct Reader<'a> {
    bytes: &'a [u8],
    sections: [(usize, usize); N_SECTIONS],
}

impl<'a> Reader<'a> {
    fn raw(&self, s: Section) -> (usize, &'a [u8]) {
        let (off, len) = self.sections[s as usize];
        (off, &self.bytes[off..off + len])
    }

    fn array<X: AnyBitPattern>(&self, s: Section) -> Result<(usize, &'a [X]), BundleError> {
        let (off, raw) = self.raw(s);
        match bytemuck::try_cast_slice(raw) {
            Ok(xs) => Ok((off, xs)),
            Err(_) => err(off, Problem::SectionBounds(s)),
        }
    }

    /// Section `s` with exactly `n` elements.
    fn exact<X: AnyBitPattern>(&self, s: Section, n: usize) -> Result<(usize, &'a [X]), BundleError> {
        let (off, xs) = self.array::<X>(s)?;
        if xs.len() != n {
            return err(off, Problem::SectionLength(s));
        }
        Ok((off, xs))
    }

    fn nodes(&self, s: Section) -> Result<(usize, &'a [Node]), BundleError> {
        let (off, raw) = self.raw(s);
        if !raw.len().is_multiple_of(12) {
            return err(off, Problem::SectionBounds(s));
        }
        // The tags are checked one by one first, so the error names the node.
        for (k, chunk) in raw.chunks_exact(12).enumerate() {
            let tag = u32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
            if tag > 6 {
                return err(off + 12 * k, Problem::NodeTag);
            }
        }
        match bytemuck::checked::try_cast_slice::<u8, Node>(raw) {
            Ok(nodes) => Ok((off, nodes)),
            Err(_) => err(off, Problem::SectionBounds(s)),
        }
    }
}

/// Indices in `xs` (at byte `off`, `size` bytes each) must be below `bound` (or `ABSENT`
/// where `absent_ok`).
fn indices(off: usize, xs: &[u32], bound: usize, absent_ok: bool, s: Section) -> Result<(), BundleError> {
    match xs.iter().position(|&x| !(absent_ok && x == ABSENT) && x as usize >= bound) {
        Some(k) => err(off + 4 * k, Problem::Index(s)),
        None => Ok(()),
    }
}

/// Whether node `k` is the balanced sum of `outs` as `compile::builder::Builder::sum`
/// makes it (zeros folded away, an addition's operands in either order), within `budget`
/// visits (a compiled plan needs about two per output; a forged one cannot loop).
fn is_sum(nodes: &[Node], k: u32, outs: &[u32], budget: &mut u64) -> bool {
    if *budget == 0 {
        return false;
    }
    *budget -= 1;
    let node = |k: u32| nodes.get(k as usize).copied();
    let zeros = |xs: &[u32]| xs.iter().all(|&o| node(o) == Some(Node::Zero));
    match outs {
        [] => node(k) == Some(Node::Zero),
        [o] => k == *o,
        _ => {
            let (l, r) = outs.split_at(outs.len() / 2);
            match (zeros(l), zeros(r)) {
                (true, true) => node(k) == Some(Node::Zero),
                (true, false) => is_sum(nodes, k, r, budget),
                (false, true) => is_sum(nodes, k, l, budget),
                (false, false) => match node(k) {
                    Some(Node::Add(a, b)) => {
                        (is_sum(nodes, a, l, budget) && is_sum(nodes, b, r, budget))
                            || (is_sum(nodes, a, r, budget) && is_sum(nodes, b, l, budget))
                    }
                    _ => false,
                },
            }
        }
    }
}

/// Probabilities in [0, 1].
fn probabilities<T: Real>(off: usize, xs: &[T], s: Section) -> Result<(), BundleError> {
    let bad = |x: &T| !x.is_finite() || *x < T::zero() || *x > T::one();
    match xs.iter().position(bad) {
        Some(k) => err(off + k * core::mem::size_of::<T>(), Problem::Number(s)),
        None => Ok(()),
    }
}

/// A plan's parameters: probabilities, and a positive one at least the format's smallest
/// normal value (a subnormal f64 parameter has lost its digits; `unit_interval` refutes
/// the spec). Tabulated tables such as the prediction may hold products that small.
fn parameters<T: Real>(off: usize, xs: &[T], s: Section) -> Result<(), BundleError> {
    probabilities(off, xs, s)?;
    let bad = |x: &T| *x > T::zero() && !x.normal();
    match xs.iter().position(bad) {
        Some(k) => err(off + k * core::mem::size_of::<T>(), Problem::Number(s)),
        None => Ok(()),
    }
}

struct PlanSections {
    nodes: Section,
    params: Section,
    outputs: Section,
    indicator_node: Section,
    root: Scalar,
}

const INITIAL_PLAN: PlanSections = PlanSections {
    nodes: Section::InitialNodes,
    params: Section::InitialParams,
    outputs: Section::InitialOutputs,
    indicator_node: Section::InitialIndicatorNode,
    root: Scalar::InitialRoot,
};

const TRANSITION_PLAN: PlanSections = PlanSections {
    nodes: Section::TransitionNodes,
    params: Section::TransitionParams,
    outputs: Section::TransitionOutputs,
    indicator_node: Section::TransitionIndicatorNode,
    root: Scalar::TransitionRoot,
};

impl<'a, T: Real + AnyBitPattern> Bundle<'a, T> {
    /// Validates `bytes` and borrows the mission from them.
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Bundle<'a, T>, BundleError> {
        Self::header(bytes)?;
        let sections = Self::directory(bytes)?;
        let stored = word(bytes, 20)?;
        let computed = checksum(bytes);
        if stored != computed {
            return err(20, Problem::Checksum { stored, computed });
        }
        let r = Reader { bytes, sections };
        let (scalar_off, scalars) = r.exact::<u32>(Section::Scalars, N_SCALARS)?;
        let sc = |k: Scalar| scalars[k as usize];
        let at = |k: Scalar| scalar_off + 4 * k as usize;
        let (n_vars, n_ind, n_interface) =
            (sc(Scalar::Vars) as usize, sc(Scalar::Indicators) as usize, sc(Scalar::Interface) as usize);
        let indicator_offset = Self::indicator_offsets(&r, n_vars, n_ind)?;
        if n_vars == 0 && n_ind != 0 {
            return err(at(Scalar::Indicators), Problem::Shape);
        }
        let initial = Self::plan(&r, &INITIAL_PLAN, scalars, scalar_off, indicator_offset, 0)?;
        let n_belief = sc(Scalar::TransitionBelief);
        if !(n_belief as usize == n_interface || (n_belief == 0 && n_interface == 1)) {
            return err(at(Scalar::TransitionBelief), Problem::Shape);
        }
        let transition = Self::plan(&r, &TRANSITION_PLAN, scalars, scalar_off, indicator_offset, n_belief)?;
        for (p, s) in [(&initial, Section::InitialOutputs), (&transition, Section::TransitionOutputs)] {
            if p.outputs.len() != n_interface || n_interface == 0 {
                return err(sections[s as usize].0, Problem::SectionLength(s));
            }
        }
        let flag = sc(Scalar::Flags);
        if flag & !(flags::PREDICTION | flags::SCENARIOS | flags::PLACEMENT) != 0 {
            return err(at(Scalar::Flags), Problem::Shape);
        }
        let has = |f: u32| flag & f != 0;
        let n_states = sc(Scalar::States) as usize;
        let scenarios = if has(flags::SCENARIOS) {
            Some(Self::scenarios(&r, scalars, scalar_off, indicator_offset, has(flags::PLACEMENT))?)
        } else if has(flags::PLACEMENT) || has(flags::PREDICTION) {
            return err(at(Scalar::Flags), Problem::Shape);
        } else {
            None
        };
        let prediction = if has(flags::PREDICTION) {
            let n = n_states
                .checked_mul(n_interface)
                .ok_or(BundleError { offset: at(Scalar::States), problem: Problem::Shape })?;
            let (p_off, matrix) = r.exact::<T>(Section::Prediction, n)?;
            probabilities(p_off, matrix, Section::Prediction)?;
            Some(Prediction { matrix, n_states })
        } else {
            None
        };
        let mission = Mission { initial, transition, prediction, scenarios };
        let n_alts =
            scenarios.and_then(|s| s.placement).map_or(0, |p| p.alt_base.last().copied().unwrap_or(0) as usize);
        let externals = scenarios.and_then(|s| s.placement).map_or(&[][..], |p| p.externals);
        let n_names = n_vars + n_ind + n_alts + externals.iter().map(|&[_, c]| 1 + c as usize).sum::<usize>();
        let names = Self::string_table(&r, n_names)?;
        let (src_off, src) = r.raw(Section::Source);
        if core::str::from_utf8(src).is_err() {
            return err(src_off, Problem::Names);
        }
        Ok(Bundle { bytes, sections, mission, names })
    }

    /// The fixed header: magic, version, number format, length, alignment, directory size.
    fn header(bytes: &[u8]) -> Result<(), BundleError> {
        if cfg!(target_endian = "big") {
            return err(0, Problem::BigEndianHost);
        }
        if bytes.len() < HEADER {
            return err(bytes.len(), Problem::Truncated);
        }
        if &bytes[..8] != MAGIC {
            return err(0, Problem::BadMagic);
        }
        match word(bytes, 8)? {
            VERSION => {}
            v => return err(8, Problem::Version(v)),
        }
        let format = word(bytes, 12)?;
        if format != T::FORMAT {
            return err(12, Problem::Format { found: format, expected: T::FORMAT });
        }
        let declared = word(bytes, 16)?;
        if declared as usize != bytes.len() {
            return err(16, Problem::Length { declared, actual: bytes.len() });
        }
        if !(bytes.as_ptr() as usize).is_multiple_of(8) {
            return err(0, Problem::Misaligned);
        }
        if word(bytes, 56)? as usize != N_SECTIONS || word(bytes, 60)? != 0 {
            return err(56, Problem::Directory);
        }
        Ok(())
    }

    /// Each variable's first indicator: they start at 0, rise strictly (every variable has a
    /// state) and stay within the indicators.
    fn indicator_offsets(r: &Reader<'a>, n_vars: usize, n_ind: usize) -> Result<&'a [u32], BundleError> {
        let (off_at, indicator_offset) = r.exact::<u32>(Section::IndicatorOffset, n_vars)?;
        for (v, &o) in indicator_offset.iter().enumerate() {
            let next = indicator_offset.get(v + 1).map_or(n_ind, |&x| x as usize);
            if (v == 0 && o != 0) || o as usize >= next {
                return err(off_at + 4 * v, Problem::Index(Section::IndicatorOffset));
            }
        }
        Ok(indicator_offset)
    }

    /// The decision tables: the decision variable, priorities, thresholds, failures, the
    /// emergency and fallback scenarios, and the placement tables when `placement`.
    fn scenarios(
        r: &Reader<'a>,
        scalars: &'a [u32],
        scalar_off: usize,
        indicator_offset: &'a [u32],
        placement: bool,
    ) -> Result<Scenarios<'a, T>, BundleError> {
        let sc = |k: Scalar| scalars[k as usize];
        let at = |k: Scalar| scalar_off + 4 * k as usize;
        let (n_vars, n_ind, n_states) =
            (indicator_offset.len(), sc(Scalar::Indicators) as usize, sc(Scalar::States) as usize);
        let card = |v: usize| {
            let start = indicator_offset[v] as usize;
            indicator_offset.get(v + 1).map_or(n_ind, |&x| x as usize) - start
        };
        let var = sc(Scalar::DecisionVar);
        if var as usize >= n_vars {
            return err(at(Scalar::DecisionVar), Problem::Index(Section::Scalars));
        }
        if n_states != card(var as usize) || n_states > u16::MAX as usize {
            return err(at(Scalar::States), Problem::Shape);
        }
        let (_, priority) = r.exact::<u32>(Section::Priority, n_states)?;
        let (ts_off, state) = r.array::<u32>(Section::ThresholdState)?;
        indices(ts_off, state, n_states, false, Section::ThresholdState)?;
        let (ta_off, at_least) = r.exact::<T>(Section::ThresholdAt, state.len())?;
        probabilities(ta_off, at_least, Section::ThresholdAt)?;
        let (im_off, immediate) = r.exact::<u32>(Section::ThresholdImmediate, state.len())?;
        indices(im_off, immediate, 2, false, Section::ThresholdImmediate)?;
        let (hm_off, margin) = r.exact::<T>(Section::HoldMargin, n_states)?;
        probabilities(hm_off, margin, Section::HoldMargin)?;
        let (_, dwell) = r.exact::<u32>(Section::HoldDwell, n_states)?;
        let (f_off, failures) = r.array::<[u32; 2]>(Section::Failures)?;
        for (k, &[v, s]) in failures.iter().enumerate() {
            if v as usize >= n_vars || s as usize >= card(v as usize) {
                return err(f_off + 8 * k, Problem::Index(Section::Failures));
            }
        }
        for k in [Scalar::Emergency, Scalar::Fallback] {
            if sc(k) != ABSENT && sc(k) as usize >= n_states {
                return err(at(k), Problem::Index(Section::Scalars));
            }
        }
        let placement = if placement { Some(Self::placement(r, scalars, scalar_off, n_states)?) } else { None };
        Ok(Scenarios {
            var,
            priority,
            thresholds: Thresholds { state, at_least, immediate },
            failures,
            emergency: sc(Scalar::Emergency),
            fallback: sc(Scalar::Fallback),
            holds: Holds { margin, dwell },
            placement,
        })
    }

    fn directory(bytes: &[u8]) -> Result<[(usize, usize); N_SECTIONS], BundleError> {
        let mut sections = [(0usize, 0usize); N_SECTIONS];
        let mut end = HEADER + 8 * N_SECTIONS;
        if bytes.len() < end {
            return err(bytes.len(), Problem::Truncated);
        }
        for (k, slot) in sections.iter_mut().enumerate() {
            let at = HEADER + 8 * k;
            let (off, len) = (word(bytes, at)? as usize, word(bytes, at + 4)? as usize);
            let s = SECTIONS[k];
            if !off.is_multiple_of(8) || off < end || off.checked_add(len).is_none_or(|e| e > bytes.len()) {
                return err(at, Problem::SectionBounds(s));
            }
            *slot = (off, len);
            end = off + len;
        }
        Ok(sections)
    }

    fn plan(
        r: &Reader<'a>,
        s: &PlanSections,
        scalars: &[u32],
        scalar_off: usize,
        indicator_offset: &'a [u32],
        n_belief: u32,
    ) -> Result<PlanRef<'a, T>, BundleError> {
        let n_ind = scalars[Scalar::Indicators as usize] as usize;
        let (n_off, nodes) = r.nodes(s.nodes)?;
        let (p_off, params) = r.array::<T>(s.params)?;
        parameters(p_off, params, s.params)?;
        for (k, node) in nodes.iter().enumerate() {
            let at = n_off + 12 * k;
            let in_range = match *node {
                Node::Zero | Node::One => true,
                Node::Param(i) => (i as usize) < params.len(),
                Node::Indicator(i) => (i as usize) < n_ind,
                Node::Belief(i) => i < n_belief,
                Node::Add(a, b) | Node::Mul(a, b) => {
                    if a as usize >= k || b as usize >= k {
                        return err(at, Problem::Operand);
                    }
                    true
                }
            };
            if !in_range {
                return err(at, Problem::Index(s.nodes));
            }
        }
        let (o_off, outputs) = r.array::<u32>(s.outputs)?;
        indices(o_off, outputs, nodes.len(), false, s.outputs)?;
        let (i_off, indicator_node) = r.exact::<u32>(s.indicator_node, n_ind)?;
        indices(i_off, indicator_node, nodes.len(), true, s.indicator_node)?;
        for (k, &n) in indicator_node.iter().enumerate() {
            if n != ABSENT && nodes[n as usize] != Node::Indicator(k as u32) {
                return err(i_off + 4 * k, Problem::Index(s.indicator_node));
            }
        }
        let root = scalars[s.root as usize];
        if root as usize >= nodes.len() {
            return err(scalar_off + 4 * s.root as usize, Problem::Index(Section::Scalars));
        }
        // The root is P(e): the sum of the outputs, as the compiler builds it. A root or an
        // output moved elsewhere would give a P(e) above 1 or a belief that is not one.
        let mut budget = 16 * (outputs.len() as u64 + 4);
        if !is_sum(nodes, root, outputs, &mut budget) {
            return err(scalar_off + 4 * s.root as usize, Problem::Shape);
        }
        Ok(PlanRef { nodes, params, indicator_offset, indicator_node, n_belief, outputs, root })
    }

    fn placement(
        r: &Reader<'a>,
        scalars: &[u32],
        scalar_off: usize,
        n_states: usize,
    ) -> Result<Placement<'a>, BundleError> {
        let n_mcdm_vars = scalars[Scalar::McdmVars as usize];
        let n_codes = scalars[Scalar::Codes as usize];
        let (e_off, externals) = r.array::<[u32; 2]>(Section::Externals)?;
        let mut codes = 1usize;
        for (k, &[v, card]) in externals.iter().enumerate() {
            codes = codes.saturating_mul(card as usize + 1);
            if v >= n_mcdm_vars || card == 0 || card > u16::MAX as u32 {
                return err(e_off + 8 * k, Problem::Index(Section::Externals));
            }
        }
        let n_configs = scalars[Scalar::Configs as usize];
        if codes != n_codes as usize || codes.saturating_mul(n_states).saturating_mul(n_configs as usize) > MAX_CHOICES
        {
            return err(scalar_off + 4 * Scalar::Codes as usize, Problem::Shape);
        }
        if n_configs == 0 {
            return err(scalar_off + 4 * Scalar::Configs as usize, Problem::Shape);
        }
        let configs = n_configs as usize;
        let (b_off, alt_base) = r.exact::<u32>(Section::AltBase, n_states + 1)?;
        for (k, pair) in alt_base.windows(2).enumerate() {
            if pair[1] < pair[0] || (k == 0 && pair[0] != 0) {
                return err(b_off + 4 * (k + 1), Problem::Index(Section::AltBase));
            }
        }
        let n_alts = alt_base[n_states] as usize;
        let (c_off, choice) = r.exact::<u32>(Section::Choice, configs * n_states * codes)?;
        for (slot, &k) in choice.iter().enumerate() {
            let s = slot / codes % n_states;
            if k != ABSENT && k >= alt_base[s + 1] - alt_base[s] {
                return err(c_off + 4 * slot, Problem::Index(Section::Choice));
            }
        }
        let (_, eu) = r.exact::<f64>(Section::Eu, configs * n_alts * codes)?;
        let (n_off, next_config) = r.exact::<u32>(Section::NextConfig, configs * n_alts)?;
        indices(n_off, next_config, configs, false, Section::NextConfig)?;
        let (l_off, load_ms) = r.exact::<f64>(Section::LoadMs, configs * n_alts)?;
        if let Some(k) = load_ms.iter().position(|x| !x.is_finite() || *x < 0.0) {
            return err(l_off + 8 * k, Problem::Number(Section::LoadMs));
        }
        Ok(Placement { externals, n_mcdm_vars, n_codes, n_configs, alt_base, choice, eu, next_config, load_ms })
    }

    fn string_table(r: &Reader<'a>, n: usize) -> Result<Names<'a>, BundleError> {
        let (off, raw) = r.raw(Section::Names);
        let count = word(raw, 0).map_err(|_| BundleError { offset: off, problem: Problem::Names })? as usize;
        let table = 4 + 4 * count;
        if count != n || raw.len() < table {
            return err(off, Problem::Names);
        }
        let Ok(ends) = bytemuck::try_cast_slice::<u8, u32>(&raw[4..table]) else {
            return err(off, Problem::Names);
        };
        let text = &raw[table..];
        let mut start = 0usize;
        for (k, &e) in ends.iter().enumerate() {
            let e = e as usize;
            if e < start || e > text.len() || core::str::from_utf8(&text[start..e]).is_err() {
                return err(off + 4 + 4 * k, Problem::Names);
            }
            start = e;
        }
        Ok(Names { ends, text })
    }

    /// The mission `step` runs.
    pub fn mission(&self) -> Mission<'a, T> {
        self.mission
    }

    /// The string table (variable, state, alternative and MCDM names).
    pub fn names(&self) -> Names<'a> {
        self.names
    }

    /// The SHA-256 of the spec the bundle was built from.
    pub fn spec_hash(&self) -> &'a [u8; 32] {
        self.bytes[24..56].try_into().unwrap_or(&[0; 32])
    }

    /// The spec's text (empty when the bundle was built without it).
    pub fn source(&self) -> &'a str {
        let (off, len) = self.sections[Section::Source as usize];
        core::str::from_utf8(&self.bytes[off..off + len]).unwrap_or("")
    }

    /// Byte range of section `s` (for reports and the C header's map).
    pub fn section(&self, s: Section) -> (usize, usize) {
        self.sections[s as usize]
    }

    /// The whole bundle.
    pub fn bytes(&self) -> &'a [u8] {
        self.bytes
    }
}

/// The sections in file order.
pub const SECTIONS: [Section; N_SECTIONS] = [
    Section::Scalars,
    Section::InitialNodes,
    Section::InitialParams,
    Section::InitialOutputs,
    Section::InitialIndicatorNode,
    Section::TransitionNodes,
    Section::TransitionParams,
    Section::TransitionOutputs,
    Section::TransitionIndicatorNode,
    Section::IndicatorOffset,
    Section::Prediction,
    Section::Priority,
    Section::ThresholdState,
    Section::ThresholdAt,
    Section::ThresholdImmediate,
    Section::HoldMargin,
    Section::HoldDwell,
    Section::Failures,
    Section::Externals,
    Section::AltBase,
    Section::Choice,
    Section::Eu,
    Section::NextConfig,
    Section::LoadMs,
    Section::Names,
    Section::Source,
];

impl Section {
    /// The section's name in reports.
    pub fn name(self) -> &'static str {
        SECTION_NAMES[self as usize]
    }
}
