//! The subset of Kani's API that `proofs/` uses (`any`, `assume`, `cover!`, `Arbitrary`,
//! `#[kani::proof]`, `#[kani::unwind]`), with Kani's signatures, so that
//! `RUSTFLAGS="--cfg kani" cargo build -p proofs --features kani-stub` type-checks every
//! harness driver on a machine without Kani: a driver that needs an impl Kani lacks fails
//! to build here too. Under real Kani the feature is off and Kani's own crate is used.

pub use kani_stub_macros::{proof, unwind};

/// Values Kani can make up (the stub gives the default, so harnesses also run).
pub trait Arbitrary: Sized {
    /// Some value.
    fn any() -> Self;
}

macro_rules! arbitrary_default {
    ($($t:ty),*) => {$(impl Arbitrary for $t { fn any() -> Self { <$t>::default() } })*};
}

arbitrary_default!(bool, u8, u16, u32, u64, usize, i8, i16, i32, i64, f32, f64);

impl<T: Arbitrary, const N: usize> Arbitrary for [T; N] {
    fn any() -> Self {
        std::array::from_fn(|_| T::any())
    }
}

impl<T: Arbitrary> Arbitrary for Option<T> {
    fn any() -> Self {
        None
    }
}

/// Any value of `T`.
pub fn any<T: Arbitrary>() -> T {
    T::any()
}

/// Restricts the inputs to those satisfying `cond`.
pub fn assume(cond: bool) {
    let _ = cond;
}

/// A property Kani checks is reachable.
#[macro_export]
macro_rules! cover {
    ($cond:expr) => {
        let _ = $cond;
    };
    ($cond:expr, $msg:literal) => {
        let _ = ($cond, $msg);
    };
}
