//! A `#![no_std]` staticlib of the onboard core: the C API over a mission bundle, with no
//! allocator and a panic handler that never runs (the core returns errors, never panics).

#![no_std]

pub use sortie::compiled::capi::*;

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
