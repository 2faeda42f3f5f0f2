//! `#[kani::proof]` and `#[kani::unwind(N)]` as attributes that keep the item as it is: the
//! stub only has to make the harnesses type-check, not verify them.

use proc_macro::TokenStream;

/// Marks a proof harness; the stub keeps the function (which nothing calls, so it is
/// allowed to be dead).
#[proc_macro_attribute]
pub fn proof(_attr: TokenStream, item: TokenStream) -> TokenStream {
    let mut out: TokenStream = "#[allow(dead_code)]".parse().expect("an attribute");
    out.extend(item);
    out
}

/// A loop unwinding bound; the stub ignores it.
#[proc_macro_attribute]
pub fn unwind(_attr: TokenStream, item: TokenStream) -> TokenStream {
    item
}
