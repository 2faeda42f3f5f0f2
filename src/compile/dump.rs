//! The plan's two serial forms: a text dump for golden tests and review (one node per
//! line, inputs named after the spec's variables and states), and a compact binary form for
//! the onboard core. Both are deterministic: the same spec gives the same bytes.
//!
//! Binary layout, all integers little-endian u32 unless noted:
//! `b"SRTPLAN\0"`, version (= 1), kind (u8: 0 static, 1 initial, 2 transition,
//! 3 prediction), then the counts `n_nodes n_params n_vars n_indicators n_belief
//! n_output_vars n_outputs root`, then the params (f64 each, then its exact text as a
//! length-prefixed UTF-8 string), `indicator_offset` (n_vars), `indicator_node`
//! (n_indicators, `u32::MAX` = absent), `output_vars`, `outputs`, and the nodes, each a tag
//! byte (0 zero, 1 one, 2 param, 3 indicator, 4 belief, 5 add, 6 mul) and its operands.

use super::{Param, Plan, SliceKind};
use crate::compiled::Node;
use crate::model::Network;
use std::fmt::Write;

const MAGIC: &[u8; 8] = b"SRTPLAN\0";
/// The plan binary's format version.
pub const VERSION: u32 = 1;
const ABSENT: u32 = u32::MAX;

fn kind_name(kind: SliceKind) -> &'static str {
    match kind {
        SliceKind::Static => "static",
        SliceKind::Initial => "initial",
        SliceKind::Transition => "transition",
        SliceKind::Prediction => "prediction",
    }
}

/// Why a binary plan could not be read: where, and what was wrong there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DecodeError {
    /// Byte offset where reading failed.
    pub offset: usize,
    /// What was wrong there.
    pub problem: DecodeProblem,
}

/// What was wrong in a binary plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DecodeProblem {
    /// The first bytes are not the plan magic.
    Magic,
    /// A format version this build does not read.
    Version(u32),
    /// An unknown slice kind code.
    Kind(u8),
    /// A parameter's text is not UTF-8.
    ParameterText,
    /// Node `k` reads a node after it.
    ForwardReference(u32),
    /// An unknown node tag.
    NodeTag(u8),
    /// Bytes after the plan.
    Trailing,
    /// The bytes end inside the plan.
    Truncated,
    /// The plan read whole, but an index in it is out of range.
    Invalid(PlanError),
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid plan at byte {}: ", self.offset)?;
        match &self.problem {
            DecodeProblem::Magic => f.write_str("not a sortie plan (bad magic)"),
            DecodeProblem::Version(v) => write!(f, "version {v}, this build reads {VERSION}"),
            DecodeProblem::Kind(k) => write!(f, "unknown kind {k}"),
            DecodeProblem::ParameterText => f.write_str("parameter text is not UTF-8"),
            DecodeProblem::ForwardReference(k) => write!(f, "node {k} reads a later node"),
            DecodeProblem::NodeTag(t) => write!(f, "unknown node tag {t}"),
            DecodeProblem::Trailing => f.write_str("trailing bytes"),
            DecodeProblem::Truncated => f.write_str("truncated"),
            DecodeProblem::Invalid(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for DecodeError {}

/// An index of a plan out of range (`Plan::validate`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PlanError {
    /// Node `k` reads a parameter, indicator, belief entry or node that does not exist.
    NodeOutOfRange(usize),
    /// The root, an output or an indicator's node does not exist.
    DanglingOutput,
    /// The indicator offsets decrease or run past the indicators.
    IndicatorOffsets,
}

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlanError::NodeOutOfRange(k) => write!(f, "node {k} is out of range"),
            PlanError::DanglingOutput => f.write_str("an output refers to a node that does not exist"),
            PlanError::IndicatorOffsets => f.write_str("indicator offsets are not increasing"),
        }
    }
}

impl std::error::Error for PlanError {}

impl Plan {
    /// The text dump, with the names of `net` (the network the plan was compiled from).
    pub fn dump_text(&self, net: &Network) -> String {
        let mut out = String::new();
        let ind_name = |k: u32| {
            let v = self.indicator_offset.partition_point(|&o| o <= k) - 1;
            let s = (k - self.indicator_offset[v]) as usize;
            format!("{}={}", net.vars[v].name, net.vars[v].states[s])
        };
        let prev: Vec<&str> = if self.n_belief > 0 {
            net.interface().iter().map(|&v| net.vars[v].name.as_str()).collect()
        } else {
            Vec::new()
        };
        let _ = writeln!(out, "# sortie plan v{VERSION}");
        let _ = writeln!(out, "kind {}", kind_name(self.kind));
        let _ = writeln!(
            out,
            "nodes {} ops {} params {} indicators {} belief {} outputs {} depth {}",
            self.nodes.len(),
            self.n_ops(),
            self.params.len(),
            self.indicator_node.len(),
            self.n_belief,
            self.outputs.len(),
            self.levels().iter().max().copied().unwrap_or(0)
        );
        if !prev.is_empty() {
            let _ = writeln!(out, "belief over {}[t-1]", prev.join("[t-1], "));
        }
        let names: Vec<&str> = self.output_vars.iter().map(|&v| net.vars[v].name.as_str()).collect();
        let _ = writeln!(out, "outputs over {}", if names.is_empty() { "()".into() } else { names.join(", ") });
        for (k, p) in self.params.iter().enumerate() {
            let _ = writeln!(out, "p{k} = {}", p.exact);
        }
        for (k, node) in self.nodes.iter().enumerate() {
            let rhs = match *node {
                Node::Zero => "0".to_string(),
                Node::One => "1".to_string(),
                Node::Param(i) => format!("p{i}"),
                Node::Indicator(i) => format!("[{}]", ind_name(i)),
                Node::Belief(i) => format!("b{i}"),
                Node::Add(a, b) => format!("n{a} + n{b}"),
                Node::Mul(a, b) => format!("n{a} * n{b}"),
            };
            let _ = writeln!(out, "n{k} = {rhs}");
        }
        for (k, o) in self.outputs.iter().enumerate() {
            let _ = writeln!(out, "out{k} = n{o}");
        }
        let _ = writeln!(out, "root = n{}", self.root);
        out
    }

    /// The compact binary form.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Vec::new();
        let u32s = |w: &mut Vec<u8>, xs: &mut dyn Iterator<Item = u32>| xs.for_each(|x| w.extend(x.to_le_bytes()));
        w.extend(MAGIC);
        w.extend(VERSION.to_le_bytes());
        w.push(match self.kind {
            SliceKind::Static => 0,
            SliceKind::Initial => 1,
            SliceKind::Transition => 2,
            SliceKind::Prediction => 3,
        });
        let counts = [
            self.nodes.len(),
            self.params.len(),
            self.indicator_offset.len(),
            self.indicator_node.len(),
            self.n_belief as usize,
            self.output_vars.len(),
            self.outputs.len(),
            self.root as usize,
        ];
        u32s(&mut w, &mut counts.iter().map(|&c| c as u32));
        for p in &self.params {
            w.extend(p.value.to_le_bytes());
            w.extend((p.exact.len() as u32).to_le_bytes());
            w.extend(p.exact.as_bytes());
        }
        u32s(&mut w, &mut self.indicator_offset.iter().copied());
        u32s(&mut w, &mut self.indicator_node.iter().map(|n| n.unwrap_or(ABSENT)));
        u32s(&mut w, &mut self.output_vars.iter().map(|&v| v as u32));
        u32s(&mut w, &mut self.outputs.iter().copied());
        for node in &self.nodes {
            let (tag, ops): (u8, &[u32]) = match node {
                Node::Zero => (0, &[]),
                Node::One => (1, &[]),
                Node::Param(i) => (2, std::slice::from_ref(i)),
                Node::Indicator(i) => (3, std::slice::from_ref(i)),
                Node::Belief(i) => (4, std::slice::from_ref(i)),
                Node::Add(a, b) => {
                    w.push(5);
                    w.extend(a.to_le_bytes());
                    w.extend(b.to_le_bytes());
                    continue;
                }
                Node::Mul(a, b) => {
                    w.push(6);
                    w.extend(a.to_le_bytes());
                    w.extend(b.to_le_bytes());
                    continue;
                }
            };
            w.push(tag);
            u32s(&mut w, &mut ops.iter().copied());
        }
        w
    }

    /// Reads the binary form back, validating every index.
    pub fn from_bytes(bytes: &[u8]) -> Result<Plan, DecodeError> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return r.fail(0, DecodeProblem::Magic);
        }
        let version = r.u32()?;
        if version != VERSION {
            return r.fail(8, DecodeProblem::Version(version));
        }
        let kind = match r.take(1)?[0] {
            0 => SliceKind::Static,
            1 => SliceKind::Initial,
            2 => SliceKind::Transition,
            3 => SliceKind::Prediction,
            k => return r.fail(12, DecodeProblem::Kind(k)),
        };
        let mut c = [0usize; 8];
        for x in &mut c {
            *x = r.u32()? as usize;
        }
        let [n_nodes, n_params, n_vars, n_ind, n_belief, n_output_vars, n_outputs, root] = c;
        let mut params = Vec::new();
        for _ in 0..n_params {
            let value = f64::from_le_bytes(r.take(8)?.try_into().expect("8 bytes"));
            let len = r.u32()? as usize;
            let at = r.at;
            let exact = std::str::from_utf8(r.take(len)?)
                .map_err(|_| DecodeError { offset: at, problem: DecodeProblem::ParameterText })?;
            params.push(Param { value, exact: exact.to_string() });
        }
        let indicator_offset = r.u32s(n_vars)?;
        let indicator_node = r.u32s(n_ind)?.into_iter().map(|k| (k != ABSENT).then_some(k)).collect();
        let output_vars = r.u32s(n_output_vars)?.into_iter().map(|v| v as usize).collect();
        let outputs = r.u32s(n_outputs)?;
        let mut nodes = Vec::new();
        for k in 0..n_nodes as u32 {
            let at = r.at;
            let node = match r.take(1)?[0] {
                0 => Node::Zero,
                1 => Node::One,
                2 => Node::Param(r.u32()?),
                3 => Node::Indicator(r.u32()?),
                4 => Node::Belief(r.u32()?),
                t @ (5 | 6) => {
                    let (a, b) = (r.u32()?, r.u32()?);
                    if a >= k || b >= k {
                        return r.fail(at, DecodeProblem::ForwardReference(k));
                    }
                    if t == 5 { Node::Add(a, b) } else { Node::Mul(a, b) }
                }
                t => return r.fail(at, DecodeProblem::NodeTag(t)),
            };
            nodes.push(node);
        }
        if r.at != bytes.len() {
            return r.fail(r.at, DecodeProblem::Trailing);
        }
        let plan = Plan {
            kind,
            nodes,
            params,
            indicator_offset,
            indicator_node,
            n_belief: n_belief as u32,
            output_vars,
            outputs,
            root: root as u32,
        };
        plan.validate().map_err(|e| DecodeError { offset: bytes.len(), problem: DecodeProblem::Invalid(e) })?;
        Ok(plan)
    }

    /// Every index in range: what the core evaluator relies on to report rather than panic.
    pub fn validate(&self) -> Result<(), PlanError> {
        let n = self.nodes.len() as u32;
        for (k, node) in self.nodes.iter().enumerate() {
            let ok = match *node {
                Node::Param(i) => (i as usize) < self.params.len(),
                Node::Indicator(i) => (i as usize) < self.indicator_node.len(),
                Node::Belief(i) => i < self.n_belief,
                Node::Add(a, b) | Node::Mul(a, b) => (a as usize) < k && (b as usize) < k,
                Node::Zero | Node::One => true,
            };
            if !ok {
                return Err(PlanError::NodeOutOfRange(k));
            }
        }
        if self.root >= n || self.outputs.iter().chain(self.indicator_node.iter().flatten()).any(|&o| o >= n) {
            return Err(PlanError::DanglingOutput);
        }
        if self.indicator_offset.windows(2).any(|w| w[0] > w[1])
            || self.indicator_offset.last().is_some_and(|&o| o as usize > self.indicator_node.len())
        {
            return Err(PlanError::IndicatorOffsets);
        }
        Ok(())
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn fail<T>(&self, offset: usize, problem: DecodeProblem) -> Result<T, DecodeError> {
        Err(DecodeError { offset, problem })
    }

    fn take(&mut self, len: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.at.checked_add(len).filter(|&e| e <= self.bytes.len());
        match end {
            Some(end) => {
                let s = &self.bytes[self.at..end];
                self.at = end;
                Ok(s)
            }
            None => self.fail(self.at, DecodeProblem::Truncated),
        }
    }

    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }

    fn u32s(&mut self, n: usize) -> Result<Vec<u32>, DecodeError> {
        // Bound the allocation by what the input can hold, so a corrupt count cannot exhaust memory.
        if n > (self.bytes.len() - self.at) / 4 {
            return self.fail(self.at, DecodeProblem::Truncated);
        }
        (0..n).map(|_| self.u32()).collect()
    }
}
