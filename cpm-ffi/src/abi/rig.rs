//! Rigs: sensors at fixed mounting poses, each with a pattern.

use super::*;

/// An empty rig. O(1). Errors: `CPM_E_NULL`, `CPM_E_MISALIGNED`.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_rig_init(rig: *mut cpm_rig) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let rig = target(rig)?;
            init(rig, RigState::new());
            Ok(())
        })()
    })
}

/// Add a sensor mounted at `mount` (robot frame: x forward, y left) with
/// `pattern`, and write its index (its reading's place in
/// `cpm_map_update_rig`) into `index` (may be NULL). The pattern handle
/// must stay where it is, valid and unchanged, while the rig is used.
/// O(1) (one `sincos`). Errors: `CPM_E_RIG_FULL`, `CPM_E_NON_FINITE`,
/// `CPM_E_LENGTH_OUT_OF_RANGE`, the handles' and pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_rig_add(
    rig: *mut cpm_rig,
    mount: cpm_pose,
    pattern: *const cpm_pattern,
    index: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers. The
    // pattern's state is borrowed for as long as the rig is used, which
    // the contract asks the caller to keep valid.
    code(unsafe {
        (|| {
            opt(index)?;
            let pattern: &'static PatternSlice<'static> = get::<cpm_pattern>(pattern)?;
            let rig = get_mut::<cpm_rig>(rig)?;
            let i = ops::add(rig, mount, pattern)?;
            put_opt(index, i);
            Ok(())
        })()
    })
}

/// The paper's RC tank (8 sonars: 5 in front, one left, one right, one
/// behind; `cpm::RC_TANK_MOUNTS`), every sensor with `pattern`, replacing
/// whatever `rig` held. Errors: the handles' and pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_rig_rc_tank(rig: *mut cpm_rig, pattern: *const cpm_pattern) -> i32 {
    // SAFETY: as `cpm_rig_add`.
    code(unsafe {
        (|| {
            let rig = target(rig)?;
            let pattern: &'static PatternSlice<'static> = get::<cpm_pattern>(pattern)?;
            let built = ops::rc_tank(pattern)?;
            init(rig, built);
            Ok(())
        })()
    })
}

/// The number of sensors on the rig into `count`. O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_rig_len(rig: *const cpm_rig, count: *mut usize) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let count = out(count)?;
            let n = get::<cpm_rig>(rig)?.len();
            put(count, n);
            Ok(())
        })()
    })
}
