//! The log domain: the same plan evaluated over the logarithms of its inputs, for the
//! slices whose probability is below what f64 carries linearly.
//!
//! Each slice is normalised, so the linear pass only underflows within one slice: many
//! observations that are each unlikely in every state (P(e) = 10^-360 is 0 in f64), or a
//! belief spread over entries near the subnormal range. The filter then re-runs that slice
//! here, on the same storage (a log value is an f64), and normalises by the root's
//! logarithm, so the belief, the marginals and the log-likelihood stay finite and exact to
//! rounding. Only a root of exactly zero (ln = -inf) is impossible evidence.

use super::{EvalError, Inputs, Node, Num, backward, forward_mapped};

/// The smallest P(e) the linear pass answers, 2^-966 (about 1.6e-291): below it a
/// subnormal term may have lost precision. Each node's rounding loses at most 2^-1074
/// absolutely, so above 2^-1074 x 2^53 x 2^55 a plan of up to 2^55 nodes stays within
/// 2^-53 relative error.
pub const LINEAR_FLOOR: f64 = f64::from_bits(57 << 52);

/// A logarithm as a `Num`: products add, sums are log-sum-exp, zero is -inf.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(transparent)]
pub struct Ln(pub f64);

impl Num for Ln {
    fn zero() -> Self {
        Ln(f64::NEG_INFINITY)
    }
    fn one() -> Self {
        Ln(0.0)
    }
    fn add(self, other: Self) -> Self {
        let (hi, lo) = if self.0 >= other.0 { (self.0, other.0) } else { (other.0, self.0) };
        if lo == f64::NEG_INFINITY {
            return Ln(hi);
        }
        Ln(hi + libm::log1p(libm::exp(lo - hi)))
    }
    fn mul(self, other: Self) -> Self {
        Ln(self.0 + other.0)
    }
}

/// Runs the forward and adjoint passes in the log domain over `values` and `adjoint`
/// (linear inputs, log outputs) and returns ln P(e), the root's log value.
pub fn passes(
    nodes: &[Node],
    root: u32,
    inputs: Inputs<'_, f64>,
    values: &mut [f64],
    adjoint: &mut [f64],
) -> Result<f64, EvalError> {
    let values: &mut [Ln] = bytemuck::cast_slice_mut(values);
    let adjoint: &mut [Ln] = bytemuck::cast_slice_mut(adjoint);
    forward_mapped(nodes, inputs, |x: f64| Ln(libm::log(x)), values)?;
    let root_ln = values.get(root as usize).ok_or(EvalError::MalformedPlan)?.0;
    backward(nodes, root, values, adjoint)?;
    Ok(root_ln)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_is_about_2_to_the_minus_966() {
        assert_eq!(LINEAR_FLOOR, 2f64.powi(-966));
    }

    #[test]
    fn sums_of_tiny_terms_keep_their_logarithm() {
        // 10^-200 * 10^-200 + 10^-400: ln = ln 2 - 400 ln 10, far below f64's range.
        let a = Ln(-200.0 * 10f64.ln());
        let p = a.mul(a).add(Ln(-400.0 * 10f64.ln()));
        assert!((p.0 - (2f64.ln() - 400.0 * 10f64.ln())).abs() < 1e-12);
        assert_eq!(Ln::zero().add(a), a);
        assert_eq!(Ln::zero().mul(a).0, f64::NEG_INFINITY);
    }
}
