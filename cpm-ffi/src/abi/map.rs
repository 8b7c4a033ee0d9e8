//! Placing a map over the caller's cells and reading it: dimensions,
//! probabilities, cell coordinates and counts.

use super::*;

/// Bytes of the cells of a `width` × `height` map of `cell_type`
/// (`width * height * 4`, `2` or `1`), or 0 for an unknown cell type or a
/// dimension that is 0 or above `CPM_MAX_DIMENSION`. O(1).
#[unsafe(no_mangle)]
pub extern "C" fn cpm_map_bytes(cell_type: u8, width: u32, height: u32) -> usize {
    ops::map_bytes(cell_type, width, height).unwrap_or(0)
}

/// Place a map over the caller's cells: `cells` holds `width * height`
/// cells of `cell_type` (`float`, `uint16_t` or `uint8_t`, row-major,
/// `cells_bytes` bytes exactly, aligned for the type), the map's lower-left
/// corner is at (`origin_x`, `origin_y`) metres, cells are `cell_size`
/// metres and kept in [`lower`, `upper`] (the paper's: 1e-6 and 1 - 1e-6).
/// Writes 0.5 (unknown) into every cell. The cells must stay valid, and
/// not be written by C, while the map is used; C may read them between
/// calls.
///
/// Cost: `width * height` stores.
///
/// Errors: `CPM_E_NULL`, `CPM_E_MISALIGNED` (the handle or the cells),
/// `CPM_E_CELL_TYPE`, `CPM_E_INVALID_DIMENSIONS`, `CPM_E_SIZE` (byte count),
/// the geometry's and clamp's (`CPM_E_NON_FINITE`,
/// `CPM_E_NON_POSITIVE_LENGTH`, `CPM_E_LENGTH_OUT_OF_RANGE`,
/// `CPM_E_COORDINATE_OUT_OF_RANGE`, `CPM_E_INVALID_PROBABILITY`). The handle
/// and the cells are unchanged on error.
///
/// # Safety
/// See the module docs and `docs/FFI.md`.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments, reason = "a C signature")]
pub unsafe extern "C" fn cpm_map_place(
    map: *mut cpm_map,
    cell_type: u8,
    cells: *mut core::ffi::c_void,
    cells_bytes: usize,
    width: u32,
    height: u32,
    cell_size: f32,
    origin_x: f32,
    origin_y: f32,
    lower: f32,
    upper: f32,
) -> i32 {
    code((|| {
        let map = target(map)?;
        let bytes = ops::map_bytes(cell_type, width, height)?;
        let cells = cells.cast::<u8>();
        if cells.is_null() {
            return Err(CPM_E_NULL);
        }
        if (cells as usize) & (ops::cell_align(cell_type)? - 1) != 0 {
            return Err(CPM_E_MISALIGNED);
        }
        if cells_bytes != bytes {
            return Err(CPM_E_SIZE);
        }
        span::<u8>(bytes)?;
        let (geometry, clamp) = ops::layout(cell_size, origin_x, origin_y, lower, upper)?;
        let (width, height) = (width as usize, height as usize);
        let st = MapState {
            cells,
            len: width * height,
            width,
            height,
            cell_type,
            geometry,
            clamp,
        };
        // The view checks the far corner too; only then is anything
        // written.
        // SAFETY: the buffer was checked above (non-NULL, aligned, its byte
        // count); valid and unaliased by the contract.
        let cells = unsafe { view_mut(&st) }?;
        ops::clear(cells);
        // SAFETY: `map` passed `target`; unaliased by the contract.
        unsafe { init(map, st) };
        Ok(())
    })())
}

/// Every cell of a placed map back to 0.5 (unknown). O(width * height).
/// Errors: `CPM_E_NULL`, `CPM_E_MISALIGNED`, `CPM_E_HANDLE`.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_clear(map: *mut cpm_map) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let st = get::<cpm_map>(map)?;
            ops::clear(view_mut(st)?);
            Ok(())
        })()
    })
}

/// A placed map's dimensions, cell type, geometry and clamp. O(1).
/// Errors: `CPM_E_NULL`, `CPM_E_MISALIGNED`, `CPM_E_HANDLE`.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_get_info(map: *const cpm_map, info: *mut cpm_map_info) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let info = out(info)?;
            let st = get::<cpm_map>(map)?;
            put(info, ops::info(st));
            Ok(())
        })()
    })
}

/// The occupancy probability of cell (`ix`, `iy`), held in the map's
/// bounds, into `p`. O(1). Errors: `CPM_E_OFF_MAP`, the handle's and
/// pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_probability(
    map: *const cpm_map,
    ix: u32,
    iy: u32,
    p: *mut f32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let p = out(p)?;
            let v = ops::probability(view(get::<cpm_map>(map)?)?, ix, iy)?;
            put(p, v);
            Ok(())
        })()
    })
}

/// The occupancy probability at world point (`x`, `y`) metres into `p`.
/// O(1). Errors: `CPM_E_OFF_MAP` (also for NaN), the handle's and
/// pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_probability_at(
    map: *const cpm_map,
    x: f32,
    y: f32,
    p: *mut f32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let p = out(p)?;
            let v = ops::probability_at(view(get::<cpm_map>(map)?)?, x, y)?;
            put(p, v);
            Ok(())
        })()
    })
}

/// The cell containing world point (`x`, `y`) into `ix`, `iy`. O(1).
/// Errors: `CPM_E_OFF_MAP`, the handle's and pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_cell_of(
    map: *const cpm_map,
    x: f32,
    y: f32,
    ix: *mut u32,
    iy: *mut u32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let (px, py) = (out(ix)?, out(iy)?);
            let (cx, cy) = ops::cell_of(view(get::<cpm_map>(map)?)?, x, y)?;
            put(px, cx);
            put(py, cy);
            Ok(())
        })()
    })
}

/// World coordinates of the centre of cell (`ix`, `iy`) into `x`, `y`.
/// O(1). Errors: `CPM_E_OFF_MAP`, the handle's and pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_cell_center(
    map: *const cpm_map,
    ix: u32,
    iy: u32,
    x: *mut f32,
    y: *mut f32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let (px, py) = (out(x)?, out(y)?);
            let (cx, cy) = ops::cell_center(view(get::<cpm_map>(map)?)?, ix, iy)?;
            put(px, cx);
            put(py, cy);
            Ok(())
        })()
    })
}

/// Counts of occupied (`p >= occupied_at`), free (`p <= free_at`) and other
/// cells into `counts`. O(width * height). Errors: `CPM_E_NON_FINITE`,
/// `CPM_E_INVALID_PROBABILITY` (unless `0 <= free_at < occupied_at <= 1`),
/// the handle's and pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_counts(
    map: *const cpm_map,
    occupied_at: f32,
    free_at: f32,
    counts: *mut cpm_counts,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let counts = out(counts)?;
            let c = ops::counts(view(get::<cpm_map>(map)?)?, occupied_at, free_at)?;
            put(counts, c);
            Ok(())
        })()
    })
}
