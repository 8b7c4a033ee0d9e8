//! The C API of [`cpm`]: occupancy maps in memory the caller owns (a
//! `static` array in C), patterns built into caller memory or restored
//! from a prebuilt table, single-sensor and rig updates, merges, cell
//! queries, the `wire` packets and the `link` endpoints, all through
//! functions that return a status code and cannot panic.
//!
//! The header is `include/cpm.h`, generated from this crate by `cbindgen`
//! (`cbindgen --config cbindgen.toml --crate cpm-ffi --output include/cpm.h`
//! from `cpm-ffi/`); the guide is `docs/FFI.md` in the repository.
//!
//! Built as a `staticlib` (`libcpm_ffi.a`) for the firmware targets
//! (thumbv6m-none-eabi, thumbv7em-none-eabihf, riscv32imc-unknown-none-elf)
//! and the host, with `cargo build -p cpm-ffi --profile ffi --target ..`.
//! On bare-metal targets the crate brings its own panic handler, which
//! refers to a symbol that does not exist
//! (`cpm_ffi_error_a_panic_is_reachable`): a C firmware links only if no
//! panic is reachable from the functions it calls.
//!
//! # Where the `unsafe` is
//! Every exported function and every `unsafe` block is in one module,
//! `abi`: it checks each pointer (null, alignment), length and handle
//! (initialised, not moved) it can, turns them into references and slices
//! and calls the safe code of the other modules, which never see a raw
//! pointer. What it cannot check is the contract in `docs/FFI.md`.
#![no_std]
#![deny(unsafe_code, unsafe_op_in_unsafe_fn)]
#![deny(missing_docs)]
#![warn(rust_2018_idioms, unused_qualifications)]
#![allow(
    non_camel_case_types,
    reason = "the C names of the types are the Rust names (cbindgen copies them)"
)]

// Hosted targets (the host's test and tools): std's panic machinery, so the
// staticlib links into a C program on Linux. A panic there would abort at
// the `extern "C"` boundary; none is reachable (the bare-metal link check).
#[cfg(not(target_os = "none"))]
extern crate std;

#[allow(unsafe_code, reason = "the C boundary: the only module with unsafe")]
pub mod abi;
mod ops;
pub mod status;
pub mod types;

pub use status::*;
pub use types::*;
