//! Fusing maps (Eq. 6) and what a packet for a map is checked against.

use super::*;

/// Fuse `src` into `dst` with the paper's Eq. 6 (the same rule as a
/// reading), cell by cell: both maps have the same width, height, cell
/// size and origin (their cell types may differ). O(width * height).
/// Errors: `CPM_E_GEOMETRY_MISMATCH`, `CPM_E_ALIASED` (the same map or
/// overlapping cells), the handles' and pointers'. `dst` is unchanged on
/// error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_merge(dst: *mut cpm_map, src: *const cpm_map) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe { merge(dst, src, None) })
}

/// Fuse the smaller map `src` into `dst` with its cell (0, 0) on `dst`'s
/// cell (`offset_x`, `offset_y`) (Eq. 6); both have the same cell size.
/// O(cells of `src`). Errors: `CPM_E_WINDOW_OFF_MAP`,
/// `CPM_E_CELL_SIZE_MISMATCH`, `CPM_E_ALIASED`, the handles' and pointers'.
/// `dst` is unchanged on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_merge_window(
    dst: *mut cpm_map,
    src: *const cpm_map,
    offset_x: u32,
    offset_y: u32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe { merge(dst, src, Some((offset_x, offset_y))) })
}

/// # Safety
/// As the callers'.
unsafe fn merge(dst: *mut cpm_map, src: *const cpm_map, offset: Option<(u32, u32)>) -> Status {
    if core::ptr::eq(dst.cast_const(), src) {
        check(src)?;
        return Err(CPM_E_ALIASED);
    }
    // SAFETY: pointers under the contract; the two handles differ.
    unsafe {
        let (d, s) = (get::<cpm_map>(dst)?, get::<cpm_map>(src)?);
        distinct(d, s)?;
        ops::merge(view_mut(d)?, view(s)?, offset)
    }
}

/// What a packet for this map is checked against (`cpm::wire::Expect`):
/// its fingerprint and number of cells, into `expect`. O(1) (a CRC of 20
/// bytes). Errors: the handle's and pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_expect(map: *const cpm_map, expect: *mut cpm_expect) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let expect = out(expect)?;
            let e = ops::expect(view(get::<cpm_map>(map)?)?);
            put(expect, e);
            Ok(())
        })()
    })
}
