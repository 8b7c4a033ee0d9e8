//! Sensor occupancy patterns (Eq. 1): built into caller memory or
//! restored from a prebuilt table.

use super::*;

/// The paper's sonar (Polaroid 6500): 2 m, 20 degrees, reliable from
/// 0.5 m, no echo frees the whole cone, readings below 0.5 m ignored.
#[unsafe(no_mangle)]
pub extern "C" fn cpm_fov_polaroid_6500() -> cpm_fov {
    ops::polaroid_6500()
}

/// Entries (`float`s) the pattern of `fov` on cells of `cell_size` metres
/// with oversampling `oversample` (1 = the paper's) needs, or 0 if the
/// parameters are invalid (or `fov` is NULL or misaligned). O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_pattern_capacity(
    fov: *const cpm_fov,
    cell_size: f32,
    oversample: u32,
) -> usize {
    // SAFETY: pointer under the contract; checked by `arg`.
    match unsafe { arg(fov) } {
        Ok(f) => ops::capacity(f, cell_size, oversample),
        Err(_) => 0,
    }
}

/// Build the pattern of `fov` (Eq. 1) into the caller's buffer `values` of
/// `capacity` floats (at least `cpm_pattern_capacity`; the rest is set to
/// 0). The values must stay valid and unwritten while the pattern (or a
/// rig holding it) is used. Do not re-initialise a pattern a rig holds.
///
/// Cost: the exact area of each entry's cell inside the sector (the Rust
/// firmware's boot, three maps placed and the 10 cm sonar's 84 entries
/// built, takes 1.33 M instructions on a Cortex-M0: docs/FIRMWARE.md).
///
/// Errors: the field of view's (`CPM_E_NON_FINITE`,
/// `CPM_E_NON_POSITIVE_LENGTH`, `CPM_E_LENGTH_OUT_OF_RANGE`,
/// `CPM_E_INVALID_ANGLE`, `CPM_E_INVALID_MIN_RANGE`, `CPM_E_ARGUMENT` for a
/// policy code), `CPM_E_INVALID_OVERSAMPLE`, `CPM_E_CAPACITY_TOO_SMALL`, the
/// handle's and pointers'. Nothing is written on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_pattern_build(
    pattern: *mut cpm_pattern,
    fov: *const cpm_fov,
    cell_size: f32,
    oversample: u32,
    values: *mut f32,
    capacity: usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let pattern = target(pattern)?;
            let spec = ops::spec(arg(fov)?, cell_size, oversample)?;
            let buf = slice_mut(values, capacity)?;
            let built = ops::build(&spec, buf)?;
            init(pattern, built);
            Ok(())
        })()
    })
}

/// Take prebuilt values (`cpm_pattern_build`'s or `cpm::Pattern::values`
/// of the same parameters, typically a `const` table in flash) as the
/// pattern: no area geometry runs or is linked. `count` must be
/// `cpm_pattern_capacity`; every value is checked to be in `[0, 0.5]`. The
/// values must stay valid and unwritten while the pattern is used.
///
/// Cost: one pass over the values.
///
/// Errors: as `cpm_pattern_build` (`CPM_E_CAPACITY_TOO_SMALL` for a
/// `count` below the capacity), `CPM_E_INVALID_DIMENSIONS` for one above
/// it, `CPM_E_NON_FINITE` / `CPM_E_INVALID_PROBABILITY` for a value.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_pattern_restore(
    pattern: *mut cpm_pattern,
    fov: *const cpm_fov,
    cell_size: f32,
    oversample: u32,
    values: *const f32,
    count: usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let pattern = target(pattern)?;
            let spec = ops::spec(arg(fov)?, cell_size, oversample)?;
            let values = slice(values, count)?;
            let restored = ops::restore(&spec, values)?;
            init(pattern, restored);
            Ok(())
        })()
    })
}

/// The pattern's values (`Occup0` of each entry) and their number, into
/// `values` and `count` (either may be NULL). O(1). Errors: the handle's.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_pattern_values(
    pattern: *const cpm_pattern,
    values: *mut *const f32,
    count: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            opt(values)?;
            opt(count)?;
            let p = get::<cpm_pattern>(pattern)?;
            put_opt(values, p.values().as_ptr());
            put_opt(count, p.len());
            Ok(())
        })()
    })
}

/// Cap what one reading can say (opt-in, not in the paper;
/// `cpm::PatternSlice::limit_trust`): a free reading puts a cell at no less
/// than `free`, an occupied one at no more than `1 - occupied`. O(1).
/// Errors: `CPM_E_NON_FINITE`, `CPM_E_INVALID_PROBABILITY`, the handle's.
///
/// # Safety
/// See `docs/FFI.md`; not on a pattern a rig holds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_pattern_limit_trust(
    pattern: *mut cpm_pattern,
    free: f32,
    occupied: f32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let p = get_mut::<cpm_pattern>(pattern)?;
            p.limit_trust(free, occupied).map_err(ops::err)
        })()
    })
}
