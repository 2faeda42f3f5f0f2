//! The compiled plan as the engine sees it: a straight-line arithmetic circuit, and its
//! evaluator, generic over the number type. `core` only: no allocation, no IO, no panics.
//!
//! A plan is a list of nodes in topological order. Leaves are inputs of three kinds:
//! CPT parameters, evidence indicators (one per variable state, 1 or 0) and the incoming
//! belief (one per interface state). Inner nodes add or multiply two earlier nodes. The
//! circuit is the network polynomial: with indicators in {0, 1} and a belief in the
//! simplex, every node's value lies in [0, 1] (it is a sum of probabilities of disjoint
//! events), which is what justifies a Q1.n fixed-point format. Normalisation stays outside
//! the circuit: one division per output, after it.
//!
//! Marginals come from the backward (adjoint) pass: the partial derivative of the root
//! with respect to indicator (x, s), times that indicator, is P(x = s, e).

#![deny(missing_docs)]

pub mod bundle;
#[cfg(feature = "capi")]
pub mod capi;
pub mod decide;
pub mod filter;
pub mod fixed;
pub mod ln;
pub mod mission;
mod node;

pub use node::Node;

/// The arithmetic a backend evaluates in: f64 on the host, fixed point on the FPGA.
pub trait Num: Copy {
    /// Additive identity.
    fn zero() -> Self;
    /// Multiplicative identity.
    fn one() -> Self;
    /// Sum.
    fn add(self, other: Self) -> Self;
    /// Product.
    fn mul(self, other: Self) -> Self;
}

impl Num for f64 {
    fn zero() -> Self {
        0.0
    }
    fn one() -> Self {
        1.0
    }
    fn add(self, other: Self) -> Self {
        self + other
    }
    fn mul(self, other: Self) -> Self {
        self * other
    }
}

/// An absent index in a core table (no node for an indicator, no emergency scenario, ...).
pub const ABSENT: u32 = u32::MAX;

/// The numbers a filter runs in: a `Num` with division (normalisation) and a logarithm
/// (the log-likelihood, kept in f64 whatever the node arithmetic). f64 on the host; the
/// FPGA's fixed point implements it too.
pub trait Real: Num + PartialOrd {
    /// The bundle's number-format code for this type (0 = IEEE f64).
    const FORMAT: u32;
    /// Quotient; the filter only divides by a positive evidence mass.
    fn div(self, other: Self) -> Self;
    /// Natural logarithm, as f64.
    fn ln(self) -> f64;
    /// The nearest value to `x` (how the host writes tables in this format).
    fn from_f64(x: f64) -> Self;
    /// As f64 (for reports and the log-likelihood).
    fn to_f64(self) -> f64;
    /// Finite (never NaN or infinite).
    fn is_finite(self) -> bool;
    /// The value, or 1 where rounding took it above: what a posterior probability is
    /// stored as (never further from an exact probability than the value itself).
    fn at_most_one(self) -> Self {
        if self > Self::one() { Self::one() } else { self }
    }
    /// Not subnormal: a positive parameter a bundle may hold (f64 below 2^-1022 has lost
    /// digits; formats without subnormals are always normal).
    fn normal(self) -> bool {
        true
    }
    /// Whether a slice's P(e) is carried by the linear pass with full relative precision.
    /// Below it the filter re-runs the slice in the log domain, where the type has one.
    fn carried(self) -> bool {
        self > Self::zero()
    }
    /// `xs` as f64 when `Self` is f64: the storage the log-domain fallback reuses. Other
    /// formats have none (the fixed-point core's range is `fixed_point_sound`'s to prove).
    fn as_f64_mut(xs: &mut [Self]) -> Option<&mut [f64]> {
        let _ = xs;
        None
    }
    /// `xs` as f64 when `Self` is f64.
    fn as_f64(xs: &[Self]) -> Option<&[f64]> {
        let _ = xs;
        None
    }
}

impl Real for f64 {
    const FORMAT: u32 = 0;
    fn div(self, other: Self) -> Self {
        self / other
    }
    fn ln(self) -> f64 {
        libm::log(self)
    }
    fn from_f64(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    fn carried(self) -> bool {
        self >= ln::LINEAR_FLOOR
    }
    fn normal(self) -> bool {
        self.is_normal()
    }
    fn as_f64_mut(xs: &mut [Self]) -> Option<&mut [f64]> {
        Some(xs)
    }
    fn as_f64(xs: &[Self]) -> Option<&[f64]> {
        Some(xs)
    }
}

/// Why an evaluation could not run. Small and `Copy`: it crosses the no-alloc boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalError {
    /// A storage slice is shorter than the plan needs.
    StorageTooSmall,
    /// An input slice is shorter than the plan needs.
    InputTooShort,
    /// A node refers to a later node or an input out of range (a corrupt plan).
    MalformedPlan,
}

impl core::fmt::Display for EvalError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            EvalError::StorageTooSmall => "a storage slice is shorter than the plan needs",
            EvalError::InputTooShort => "an input slice is shorter than the plan needs",
            EvalError::MalformedPlan => "a node refers to a later node or an input out of range (a corrupt plan)",
        })
    }
}

impl core::error::Error for EvalError {}

/// The inputs of one evaluation.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a, T> {
    /// One value per parameter.
    pub params: &'a [T],
    /// One value per indicator.
    pub indicators: &'a [T],
    /// One value per interface state (empty for a static network or slice 0).
    pub belief: &'a [T],
}

fn get<T: Copy>(xs: &[T], k: u32) -> Result<T, EvalError> {
    xs.get(k as usize).copied().ok_or(EvalError::InputTooShort)
}

/// Operands `a` and `b` of node `k` must both precede it.
#[inline(always)]
fn check_operands(k: usize, a: u32, b: u32) -> Result<(), EvalError> {
    if a as usize >= k || b as usize >= k { Err(EvalError::MalformedPlan) } else { Ok(()) }
}

/// The values of operands `a` and `b` of node `k`.
#[inline(always)]
fn operands<T: Copy>(values: &[T], k: usize, a: u32, b: u32) -> Result<(T, T), EvalError> {
    check_operands(k, a, b)?;
    Ok((values[a as usize], values[b as usize]))
}

/// Evaluates every node into `values` (which must hold at least `nodes.len()` entries).
pub fn forward<T: Num>(nodes: &[Node], inputs: Inputs<'_, T>, values: &mut [T]) -> Result<(), EvalError> {
    forward_mapped(nodes, inputs, |x| x, values)
}

/// `forward` with every input (parameter, indicator, belief) passed through `input` first:
/// the log-domain fallback evaluates the same plan over the inputs' logarithms.
pub fn forward_mapped<U: Copy, T: Num>(
    nodes: &[Node],
    inputs: Inputs<'_, U>,
    input: impl Fn(U) -> T,
    values: &mut [T],
) -> Result<(), EvalError> {
    if values.len() < nodes.len() {
        return Err(EvalError::StorageTooSmall);
    }
    // Compiled plans put products and sums in runs (see `compile::by_level`); an inner loop
    // per run keeps the dispatch on the node kind out of the hot path.
    let n = nodes.len();
    let mut k = 0;
    while k < n {
        match nodes[k] {
            Node::Add(..) => {
                while let Some(&Node::Add(a, b)) = nodes.get(k) {
                    let (x, y) = operands(values, k, a, b)?;
                    values[k] = x.add(y);
                    k += 1;
                }
            }
            Node::Mul(..) => {
                while let Some(&Node::Mul(a, b)) = nodes.get(k) {
                    let (x, y) = operands(values, k, a, b)?;
                    values[k] = x.mul(y);
                    k += 1;
                }
            }
            leaf => {
                values[k] = match leaf {
                    Node::Zero => T::zero(),
                    Node::One => T::one(),
                    Node::Param(i) => input(get(inputs.params, i)?),
                    Node::Indicator(i) => input(get(inputs.indicators, i)?),
                    Node::Belief(i) => input(get(inputs.belief, i)?),
                    Node::Add(..) | Node::Mul(..) => return Err(EvalError::MalformedPlan),
                };
                k += 1;
            }
        }
    }
    Ok(())
}

/// The adjoint pass: `adjoint[k]` = d root / d node k, given forward `values`.
/// Operands were validated by `forward`, which must have run on the same plan.
pub fn backward<T: Num>(nodes: &[Node], root: u32, values: &[T], adjoint: &mut [T]) -> Result<(), EvalError> {
    let n = nodes.len();
    if adjoint.len() < n || values.len() < n {
        return Err(EvalError::StorageTooSmall);
    }
    if root as usize >= n {
        return Err(EvalError::MalformedPlan);
    }
    for a in adjoint[..n].iter_mut() {
        *a = T::zero();
    }
    adjoint[root as usize] = T::one();
    propagate(nodes, root, values, adjoint)
}

/// The adjoint pass of sum_j weights[j] * outputs[j] rather than of the root: with the
/// backward message of a smoother as weights, the adjoints are the smoothed joints.
pub fn backward_weighted<T: Num>(
    nodes: &[Node],
    outputs: &[u32],
    weights: &[T],
    values: &[T],
    adjoint: &mut [T],
) -> Result<(), EvalError> {
    let n = nodes.len();
    if adjoint.len() < n || values.len() < n {
        return Err(EvalError::StorageTooSmall);
    }
    if weights.len() < outputs.len() {
        return Err(EvalError::InputTooShort);
    }
    for a in adjoint[..n].iter_mut() {
        *a = T::zero();
    }
    let mut top = 0;
    for (&k, &w) in outputs.iter().zip(weights) {
        let slot = adjoint.get_mut(k as usize).filter(|_| (k as usize) < n).ok_or(EvalError::MalformedPlan)?;
        *slot = slot.add(w);
        top = top.max(k);
    }
    if outputs.is_empty() {
        return Ok(());
    }
    propagate(nodes, top, values, adjoint)
}

/// Carries the adjoints seeded at `top` and below down to the inputs.
fn propagate<T: Num>(nodes: &[Node], top: u32, values: &[T], adjoint: &mut [T]) -> Result<(), EvalError> {
    // Runs of one kind, as in `forward`, walked from the top down.
    let mut k = top as usize + 1;
    while k > 0 {
        match nodes[k - 1] {
            Node::Add(..) => {
                while let Some(&Node::Add(a, b)) = k.checked_sub(1).and_then(|j| nodes.get(j)) {
                    k -= 1;
                    check_operands(k, a, b)?;
                    let d = adjoint[k];
                    adjoint[a as usize] = adjoint[a as usize].add(d);
                    adjoint[b as usize] = adjoint[b as usize].add(d);
                }
            }
            Node::Mul(..) => {
                while let Some(&Node::Mul(a, b)) = k.checked_sub(1).and_then(|j| nodes.get(j)) {
                    k -= 1;
                    check_operands(k, a, b)?;
                    let d = adjoint[k];
                    adjoint[a as usize] = adjoint[a as usize].add(d.mul(values[b as usize]));
                    adjoint[b as usize] = adjoint[b as usize].add(d.mul(values[a as usize]));
                }
            }
            _ => k -= 1,
        }
    }
    Ok(())
}
