//! Building mission bundles on the host: a model's DBN compiled into its slice plans, the
//! prediction tabulated, the scenario rules, and the placement table decided from the MCDM
//! for every scenario and external evidence code, written in the layout that
//! `compiled::bundle` reads (documented there). The host engine runs from these same
//! bytes, so every `sortie run` exercises the format.

#![deny(missing_docs)]

pub mod c;

use crate::compile::{Plan, SliceKind, compile, compile_prediction};
use crate::compiled::bundle::{
    HEADER, MAGIC, MAX_BYTES, MAX_CHOICES, N_SCALARS, N_SECTIONS, Scalar, Section, VERSION, flags,
};
use crate::compiled::mission::{Mission, Storage};
use crate::compiled::{ABSENT, Inputs, Node, Real, backward, forward};
use crate::decide::Decider;
use crate::model::num::to_f64;
use crate::model::{InterfaceTooLarge, Model, Network, VarKind};
use sha2::{Digest, Sha256};

/// Why a bundle could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum BuildError {
    /// The interface joint is larger than the limit.
    InterfaceTooLarge(InterfaceTooLarge),
    /// A temporal arc reaches back more than one slice.
    LagTooLong {
        /// The child variable.
        var: String,
    },
    /// The decision variable has more states than the ranking can hold.
    TooManyStates,
    /// Scenarios x MCDM external evidence codes exceed the placement table's limit.
    PlacementTableTooLarge {
        /// Entries the table would need (saturated).
        entries: usize,
    },
    /// The bundle would exceed 4 GiB (offsets are u32).
    TooLarge,
}

impl std::error::Error for BuildError {}

impl std::fmt::Display for BuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BuildError::InterfaceTooLarge(e) => e.fmt(f),
            BuildError::LagTooLong { var } => write!(f, "`{var}` depends on a slice before t-1"),
            BuildError::TooManyStates => write!(f, "the decision variable has more than 65535 states"),
            BuildError::PlacementTableTooLarge { entries } => write!(
                f,
                "the placement table needs {entries} entries (scenarios x MCDM external evidence combinations); the limit is {MAX_CHOICES}"
            ),
            BuildError::TooLarge => write!(f, "the bundle would exceed 4 GiB"),
        }
    }
}

/// Bytes that start at a multiple of 8 in memory, as the core reader requires.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AlignedBytes {
    words: Vec<u64>,
    len: usize,
}

impl AlignedBytes {
    /// A copy of `bytes`, aligned.
    pub fn new(bytes: &[u8]) -> AlignedBytes {
        let mut words = vec![0u64; bytes.len().div_ceil(8)];
        bytemuck::cast_slice_mut::<u64, u8>(&mut words)[..bytes.len()].copy_from_slice(bytes);
        AlignedBytes { words, len: bytes.len() }
    }

    /// Exactly `len` bytes from `reader`, read into aligned storage (no second copy).
    pub fn read_from(mut reader: impl std::io::Read, len: usize) -> std::io::Result<AlignedBytes> {
        let mut words = vec![0u64; len.div_ceil(8)];
        reader.read_exact(&mut bytemuck::cast_slice_mut::<u64, u8>(&mut words)[..len])?;
        Ok(AlignedBytes { words, len })
    }

    /// Number of bytes.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &bytemuck::cast_slice::<u64, u8>(&self.words)[..self.len]
    }
}

/// The storage `Mission::step` needs, owned on the host (the engine's, tests' and
/// benchmarks'; onboard it is static memory or `compiled::capi`'s block).
#[derive(Clone, Debug)]
pub struct OwnedStorage<T = f64> {
    numbers: [Vec<T>; 6],
    ranking: Vec<u16>,
    kept: Vec<Option<u16>>,
}

impl<T: Real> OwnedStorage<T> {
    /// Sized for `mission` (`Mission::ram`).
    pub fn new(mission: &Mission<'_, T>) -> OwnedStorage<T> {
        let r = mission.ram();
        let zeros = |n: usize| vec![T::zero(); n];
        OwnedStorage {
            numbers: [
                zeros(r.nodes),
                zeros(r.nodes),
                vec![T::one(); r.indicators],
                zeros(r.belief),
                zeros(r.indicators),
                zeros(r.states),
            ],
            ranking: vec![0; r.states],
            kept: vec![None; r.vars],
        }
    }

    /// The borrowed view `step` writes into.
    pub fn storage(&mut self) -> Storage<'_, T> {
        let [values, adjoint, indicators, belief, marginals, prediction] = &mut self.numbers;
        Storage {
            values,
            adjoint,
            indicators,
            belief,
            marginals,
            prediction,
            ranking: &mut self.ranking,
            kept: &mut self.kept,
        }
    }

    /// Filtered marginals after the last step, indexed like the indicators.
    pub fn marginals(&self) -> &[T] {
        &self.numbers[4]
    }

    /// The belief over the interface.
    pub fn belief(&self) -> &[T] {
        &self.numbers[3]
    }

    /// The decision variable's one-step prediction.
    pub fn prediction(&self) -> &[T] {
        &self.numbers[5]
    }

    /// The scenarios, best first.
    pub fn ranking(&self) -> &[u16] {
        &self.ranking
    }
}

/// The SHA-256 of a spec's text, as a bundle records it.
pub fn spec_hash(source: &str) -> [u8; 32] {
    Sha256::digest(source.as_bytes()).into()
}

/// A probability computed in f64: a sum of products of probabilities can round an ulp
/// past 1 (the bundle reader refuses anything outside [0, 1]); exactly it is within.
fn unit(p: f64) -> f64 {
    p.clamp(0.0, 1.0)
}

/// The prediction plan as a matrix: entry (d, i) is d output_d / d belief_i, exact because
/// the plan is linear in its belief (so the derivative does not depend on the belief, and
/// the forward values at any belief serve). One adjoint pass per output state, rather than
/// a forward pass per interface state.
pub fn tabulate(plan: &Plan) -> Vec<f64> {
    let n = (plan.n_belief as usize).max(1);
    let n_states = plan.outputs.len();
    let params = plan.param_values();
    let mut values = vec![0.0; plan.nodes.len()];
    let mut adjoint = vec![0.0; plan.nodes.len()];
    let belief = vec![0.0; plan.n_belief as usize];
    let inputs = Inputs { params: &params, indicators: &[], belief: &belief };
    forward(&plan.nodes, inputs, &mut values).expect("a compiled plan evaluates");
    let mut belief_node = vec![None; n];
    for (k, node) in plan.nodes.iter().enumerate() {
        if let Node::Belief(i) = *node {
            belief_node[i as usize] = Some(k);
        }
    }
    let mut matrix = vec![0.0; n_states * n];
    for d in 0..n_states {
        if plan.n_belief == 0 {
            // No belief: the output is a constant.
            matrix[d] = unit(values[plan.outputs[d] as usize]);
            continue;
        }
        backward(&plan.nodes, plan.outputs[d], &values, &mut adjoint).expect("a compiled plan evaluates");
        for (i, node) in belief_node.iter().enumerate() {
            matrix[d * n + i] = unit(node.map_or(0.0, |k| adjoint[k]));
        }
    }
    matrix
}

/// The sections as they are assembled, before layout.
struct Sections {
    data: Vec<Vec<u8>>,
}

impl Sections {
    fn new() -> Sections {
        Sections { data: vec![Vec::new(); N_SECTIONS] }
    }

    fn words(&mut self, s: Section, xs: impl IntoIterator<Item = u32>) {
        let d = &mut self.data[s as usize];
        xs.into_iter().for_each(|x| d.extend_from_slice(&x.to_le_bytes()));
    }

    fn numbers<T: Real + bytemuck::NoUninit>(&mut self, s: Section, xs: impl IntoIterator<Item = f64>) {
        let d = &mut self.data[s as usize];
        xs.into_iter().for_each(|x| d.extend_from_slice(bytemuck::bytes_of(&T::from_f64(x))));
    }

    fn plan<T: Real + bytemuck::NoUninit>(&mut self, p: &Plan, [nodes, params, outputs, ind]: [Section; 4]) {
        self.words(nodes, p.nodes.iter().flat_map(|n| n.words()));
        self.numbers::<T>(params, p.params.iter().map(|p| p.value));
        self.words(outputs, p.outputs.iter().copied());
        self.words(ind, p.indicator_node.iter().map(|n| n.unwrap_or(ABSENT)));
    }

    fn names(&mut self, names: &[String]) {
        let mut ends = Vec::with_capacity(names.len());
        let mut text = Vec::new();
        for n in names {
            text.extend_from_slice(n.as_bytes());
            ends.push(text.len() as u32);
        }
        self.words(Section::Names, std::iter::once(names.len() as u32).chain(ends));
        self.data[Section::Names as usize].extend_from_slice(&text);
    }

    /// Lays the sections out after the header and directory, and seals the header.
    fn finish<T: Real>(self, hash: [u8; 32]) -> Result<AlignedBytes, BuildError> {
        let mut out = vec![0u8; HEADER + 8 * N_SECTIONS];
        out[..8].copy_from_slice(MAGIC);
        let put = |out: &mut Vec<u8>, at: usize, x: u32| out[at..at + 4].copy_from_slice(&x.to_le_bytes());
        put(&mut out, 8, VERSION);
        put(&mut out, 12, T::FORMAT);
        out[24..56].copy_from_slice(&hash);
        put(&mut out, 56, N_SECTIONS as u32);
        for (k, d) in self.data.iter().enumerate() {
            let (off, len) = (out.len(), d.len());
            if off + len > MAX_BYTES {
                return Err(BuildError::TooLarge);
            }
            put(&mut out, HEADER + 8 * k, off as u32);
            put(&mut out, HEADER + 8 * k + 4, len as u32);
            out.extend_from_slice(d);
            out.resize(out.len().next_multiple_of(8), 0);
        }
        let total = out.len();
        if total > MAX_BYTES {
            return Err(BuildError::TooLarge);
        }
        put(&mut out, 16, total as u32);
        let sum = crate::compiled::bundle::checksum(&out);
        put(&mut out, 20, sum);
        Ok(AlignedBytes::new(&out))
    }
}

/// The plans of a DBN, checked for what the filter supports.
fn plans(net: &Network, interface_limit: u64) -> Result<[Plan; 2], BuildError> {
    net.check_interface(interface_limit).map_err(BuildError::InterfaceTooLarge)?;
    if let Some((v, _, _)) = net.long_lag() {
        return Err(BuildError::LagTooLong { var: net.vars[v].name.clone() });
    }
    if net.decision().is_some_and(|d| net.vars[d].states.len() > u16::MAX as usize) {
        return Err(BuildError::TooManyStates);
    }
    Ok([compile(net, SliceKind::Initial), compile(net, SliceKind::Transition)])
}

/// The part every bundle has: plans, prediction, the decision variable's priorities.
fn network_sections<T: Real + bytemuck::NoUninit>(
    net: &Network,
    interface_limit: u64,
    priority: impl Fn(&str) -> u32,
) -> Result<(Sections, [u32; N_SCALARS]), BuildError> {
    let [initial, transition] = plans(net, interface_limit)?;
    let mut s = Sections::new();
    let mut scalars = [0u32; N_SCALARS];
    let set = |sc: &mut [u32; N_SCALARS], k: Scalar, x: u32| sc[k as usize] = x;
    set(&mut scalars, Scalar::Vars, net.vars.len() as u32);
    set(&mut scalars, Scalar::Indicators, transition.indicator_node.len() as u32);
    set(&mut scalars, Scalar::Interface, initial.outputs.len() as u32);
    set(&mut scalars, Scalar::InitialRoot, initial.root);
    set(&mut scalars, Scalar::TransitionRoot, transition.root);
    set(&mut scalars, Scalar::TransitionBelief, transition.n_belief);
    set(&mut scalars, Scalar::DecisionVar, ABSENT);
    set(&mut scalars, Scalar::Emergency, ABSENT);
    set(&mut scalars, Scalar::Fallback, ABSENT);
    set(&mut scalars, Scalar::Codes, 1);
    use Section::*;
    s.plan::<T>(&initial, [InitialNodes, InitialParams, InitialOutputs, InitialIndicatorNode]);
    s.plan::<T>(&transition, [TransitionNodes, TransitionParams, TransitionOutputs, TransitionIndicatorNode]);
    s.words(IndicatorOffset, transition.indicator_offset.iter().copied());
    if let Some(d) = net.decision() {
        let states = &net.vars[d].states;
        set(&mut scalars, Scalar::Flags, flags::SCENARIOS | flags::PREDICTION);
        set(&mut scalars, Scalar::DecisionVar, d as u32);
        set(&mut scalars, Scalar::States, states.len() as u32);
        s.numbers::<T>(Prediction, tabulate(&compile_prediction(net, d)));
        s.words(Priority, states.iter().map(|st| priority(st)));
    }
    Ok((s, scalars))
}

fn names_of(net: &Network) -> Vec<String> {
    let vars = net.vars.iter().map(|v| v.name.clone());
    vars.chain(net.vars.iter().flat_map(|v| v.states.iter().cloned())).collect()
}

/// A bundle of a bare network: filtering and the argmax (every state one priority), no
/// rules, no placement. For tests and `infer`-style runs of a DBN without a mission.
pub fn build_network(net: &Network, interface_limit: u64) -> Result<AlignedBytes, BuildError> {
    let (mut s, scalars) = network_sections::<f64>(net, interface_limit, |_| 0)?;
    // Nothing waits in a bare network.
    let n_states = net.decision().map_or(0, |d| net.vars[d].states.len());
    s.numbers::<f64>(Section::HoldMargin, (0..n_states).map(|_| 0.0));
    s.words(Section::HoldDwell, (0..n_states).map(|_| 0));
    s.words(Section::Scalars, scalars);
    s.names(&names_of(net));
    s.finish::<f64>([0; 32])
}

/// The bundle of a mission, with the spec's text embedded (so host tools can explain a
/// run from the bundle alone) unless `source` is `None`; `hash` is the SHA-256 of the
/// spec's text either way.
pub fn build(model: &Model, source: Option<&str>, hash: [u8; 32]) -> Result<AlignedBytes, BuildError> {
    build_as::<f64>(model, source, hash)
}

/// `build` with the tables in number type `T` (the fixed-point core's `Q<N>`, or the
/// error analysis' `Tracked<N>`); read back with `Bundle::<T>::from_bytes`.
pub fn build_as<T: Real + bytemuck::NoUninit>(
    model: &Model,
    source: Option<&str>,
    hash: [u8; 32],
) -> Result<AlignedBytes, BuildError> {
    let net = &model.dbn;
    let limit = model.mission.interface_limit();
    let by_name = |st: &str| model.scenarios.iter().find(|sc| sc.id == st);
    let (mut s, mut scalars) = network_sections::<T>(net, limit, |st| by_name(st).map_or(u32::MAX, |sc| sc.priority))?;
    let mut names = names_of(net);
    if let Some(d) = net.decision() {
        let n_states = net.vars[d].states.len();
        let mut decider = Decider::new(model);
        scalars[Scalar::Flags as usize] |= flags::PLACEMENT;
        scalars[Scalar::Emergency as usize] = decider.emergency().map_or(ABSENT, u32::from);
        scalars[Scalar::Fallback as usize] = decider.fallback().map_or(ABSENT, u32::from);
        rule_sections::<T>(&mut s, model, n_states);
        let mcdm = model.mcdm.as_ref();
        let externals: Vec<[u32; 2]> = mcdm.map_or_else(Vec::new, |m| {
            (0..m.vars.len())
                .filter(|&v| m.vars[v].kind == VarKind::External)
                .map(|v| [v as u32, m.vars[v].states.len() as u32])
                .collect()
        });
        let codes = externals.iter().try_fold(1usize, |acc, &[_, c]| acc.checked_mul(c as usize + 1));
        let entries = codes.and_then(|c| c.checked_mul(n_states));
        let codes = match (codes, entries) {
            (Some(c), Some(e)) if e <= MAX_CHOICES => c,
            _ => return Err(BuildError::PlacementTableTooLarge { entries: entries.unwrap_or(usize::MAX) }),
        };
        scalars[Scalar::Codes as usize] = codes as u32;
        scalars[Scalar::McdmVars as usize] = mcdm.map_or(0, |m| m.vars.len() as u32);
        s.words(Section::Externals, externals.iter().flatten().copied());
        let alt_counts: Vec<usize> = (0..n_states).map(|st| decider.alternatives(st as u16).len()).collect();
        let mut base = vec![0u32];
        for n in &alt_counts {
            base.push(base.last().copied().unwrap_or(0) + *n as u32);
        }
        let n_mcdm = mcdm.map_or(0, |m| m.vars.len());
        placement_table(&mut s, &mut scalars, &mut decider, (&externals, codes, n_mcdm), &base)?;
        for st in 0..n_states {
            names.extend(decider.alternatives(st as u16).iter().map(|a| a.name.clone()));
        }
        if let Some(m) = mcdm {
            for &[v, _] in &externals {
                let var = &m.vars[v as usize];
                names.push(var.name.clone());
                names.extend(var.states.iter().cloned());
            }
        }
    }
    s.words(Section::Scalars, scalars);
    s.names(&names);
    if let Some(src) = source {
        s.data[Section::Source as usize] = src.as_bytes().to_vec();
    }
    s.finish::<T>(hash)
}

/// The placement table and what goes with it, per configuration of the regions: the best
/// alternative per (configuration, scenario, external code), the EUs, each alternative's
/// next configuration and load time.
fn placement_table(
    s: &mut Sections,
    scalars: &mut [u32],
    decider: &mut Decider,
    (externals, codes, n_mcdm): (&[[u32; 2]], usize, usize),
    base: &[u32],
) -> Result<(), BuildError> {
    let n_states = base.len() - 1;
    let n_alts = *base.last().unwrap_or(&0) as usize;
    let configs = decider.n_configs();
    if configs.saturating_mul(n_states).saturating_mul(codes) > MAX_CHOICES {
        return Err(BuildError::PlacementTableTooLarge { entries: configs * n_states * codes });
    }
    scalars[Scalar::Configs as usize] = configs as u32;
    let mut choice = vec![ABSENT; configs * n_states * codes];
    let mut eu = vec![f64::NAN; configs * n_alts * codes];
    let (mut next, mut load_ms) = (vec![0u32; configs * n_alts], vec![0f64; configs * n_alts]);
    let mut observed = vec![None; n_mcdm];
    for c in 0..configs {
        decider.set_config(c);
        for code in 0..codes {
            decode(code, externals, &mut observed);
            for st in 0..n_states {
                if let Some(k) = decider.place(st as u16, &observed) {
                    choice[(c * n_states + st) * codes + code] = k as u32;
                }
                for (k, alt) in decider.alternatives(st as u16).iter().enumerate() {
                    let slot = c * n_alts + base[st] as usize + k;
                    eu[slot * codes + code] = alt.eu.unwrap_or(f64::NAN);
                    (next[slot], load_ms[slot]) = (alt.next as u32, to_f64(&alt.fit.load_ms));
                }
            }
        }
    }
    decider.set_config(0);
    s.words(Section::AltBase, base.iter().copied());
    s.words(Section::Choice, choice);
    s.data[Section::Eu as usize] = eu.iter().flat_map(|x| x.to_le_bytes()).collect();
    s.words(Section::NextConfig, next);
    s.data[Section::LoadMs as usize] = load_ms.iter().flat_map(|x| x.to_le_bytes()).collect();
    Ok(())
}

/// The decision rules: threshold rules, hysteresis and dwell per scenario, failures.
fn rule_sections<T: Real + bytemuck::NoUninit>(s: &mut Sections, model: &Model, n_states: usize) {
    let net = &model.dbn;
    s.words(Section::ThresholdState, net.thresholds.iter().map(|t| t.state as u32));
    s.numbers::<T>(Section::ThresholdAt, net.thresholds.iter().map(|t| to_f64(&t.at_least)));
    s.words(Section::ThresholdImmediate, net.thresholds.iter().map(|t| u32::from(t.immediate)));
    let holds: Vec<_> = (0..n_states).map(|st| model.hold_of(st)).collect();
    s.numbers::<T>(Section::HoldMargin, holds.iter().map(|h| h.margin.as_ref().map_or(0.0, to_f64)));
    s.words(Section::HoldDwell, holds.iter().map(|h| h.dwell.unwrap_or(0)));
    s.words(Section::Failures, net.failures.iter().flat_map(|&(v, st)| [v as u32, st as u32]));
}

/// The MCDM evidence of external evidence `code` (the inverse of `decide::evidence_code`).
pub fn decode(code: usize, externals: &[[u32; 2]], observed: &mut [Option<u16>]) {
    let mut rest = code;
    for &[v, card] in externals.iter().rev() {
        let radix = card as usize + 1;
        let digit = rest % radix;
        rest /= radix;
        if let Some(o) = observed.get_mut(v as usize) {
            *o = digit.checked_sub(1).map(|s| s as u16);
        }
    }
}
