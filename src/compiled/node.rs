//! The circuit's node type, in the layout a mission bundle stores.

// The `CheckedBitPattern` derive adds an undocumented bits type beside `Node`.
#![allow(missing_docs)]

/// One node of the circuit. Operands always refer to earlier nodes.
///
/// `repr(u32)` fixes the layout (a u32 tag, then the operands as u32s, 12 bytes), so a
/// mission bundle stores nodes as they are in memory and the core borrows them in place
/// (`bundle`); the tags are the discriminants below.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, bytemuck::CheckedBitPattern)]
#[repr(u32)]
pub enum Node {
    /// The constant 0.
    Zero = 0,
    /// The constant 1.
    One = 1,
    /// CPT parameter `k` (an index into the parameter table).
    Param(u32) = 2,
    /// Evidence indicator `k` (an index into the indicator table).
    Indicator(u32) = 3,
    /// Incoming belief entry `k` (an index into the interface states).
    Belief(u32) = 4,
    /// Sum of two earlier nodes.
    Add(u32, u32) = 5,
    /// Product of two earlier nodes.
    Mul(u32, u32) = 6,
}

impl Node {
    /// The node as the bundle stores it: tag, first operand, second operand (0 when absent).
    pub fn words(self) -> [u32; 3] {
        match self {
            Node::Zero => [0, 0, 0],
            Node::One => [1, 0, 0],
            Node::Param(k) => [2, k, 0],
            Node::Indicator(k) => [3, k, 0],
            Node::Belief(k) => [4, k, 0],
            Node::Add(a, b) => [5, a, b],
            Node::Mul(a, b) => [6, a, b],
        }
    }
}
