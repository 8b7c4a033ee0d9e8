//! The panic handlers of bare-metal builds (the link-time panic check)
//! and the test-only function that can panic.

/// For CI's test of the link-time panic check only (feature
/// `reachable-panic`): an index the compiler cannot prove in bounds. A
/// firmware that calls it must fail to link.
#[cfg(feature = "reachable-panic")]
#[unsafe(no_mangle)]
pub extern "C" fn cpm_ffi_reachable_panic(i: usize) -> u8 {
    let bytes = [b'!'; 4];
    bytes[i]
}

#[cfg(all(target_os = "none", not(test), not(debug_assertions)))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    unsafe extern "C" {
        /// Does not exist: a firmware that can reach a panic of this
        /// library fails to link with an undefined reference to it.
        fn cpm_ffi_error_a_panic_is_reachable() -> !;
    }
    // SAFETY: never linked; the link fails instead.
    unsafe { cpm_ffi_error_a_panic_is_reachable() }
}

/// Debug builds for bare metal: overflow checks make panics reachable, so
/// the link check is a release (`--profile ffi`) matter; a debug panic
/// stops here.
#[cfg(all(target_os = "none", not(test), debug_assertions))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    #[allow(clippy::empty_loop, reason = "nothing to return to")]
    loop {}
}
