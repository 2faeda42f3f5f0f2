//! Learning from flight logs: smoothing, the most probable history, and tables estimated
//! from data (exact counts where a table is fully observed, EM over hidden and missing
//! values elsewhere), with the credible interval of every learned entry.
//!
//! Everything runs on the slice plans the filter runs (`compile::compile_learning` gives
//! each learned entry a parameter of its own), so a learned table means in `check` and in
//! flight exactly what it meant while it was estimated.

pub mod data;
pub mod em;
pub mod smooth;
pub mod write;
