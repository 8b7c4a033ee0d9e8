//! The C boundary: the handles, every exported function and every `unsafe`
//! block of the crate.
//!
//! Each function checks what it can before it touches anything: every
//! pointer for NULL and alignment, every length against what it must be,
//! every handle for the tag its init function wrote and for the address it
//! was initialised at (a copied or moved handle is `CPM_E_HANDLE`), and two
//! maps of one call for sharing memory (`CPM_E_ALIASED`). Outputs are
//! written only on `CPM_OK`. What it cannot check is the contract of
//! `docs/FFI.md`: a non-NULL pointer points to memory of the stated size
//! that stays valid, and is not written by anyone else, while the call
//! runs; memory a handle was given (cells, pattern values, the patterns of
//! a rig) stays valid and is not written by C while the handle is used;
//! the bytes of a handle are written only by this library.

use core::ffi::c_char;
use core::mem::{align_of, size_of};

#[cfg(feature = "p8")]
use cpm::P8;
#[cfg(feature = "p16")]
use cpm::P16;
use cpm::{GridView, GridViewMut, PatternSlice};

use crate::ops::{self, AnyMut, AnyRef, LeaderState, MapState, RigState, RobotState, Status};
use crate::status::{name, *};
use crate::types::*;

/// A map: the caller's cell buffer, its dimensions, cell type, place in the
/// world and clamp bounds. Declare it as a `static` (zeroed: not yet
/// placed) next to the cells and place it with `cpm_map_place`; its fields
/// are private to the library. 48 bytes on 32-bit targets.
#[repr(C)]
pub struct cpm_map {
    /// Private: the tag the init function wrote.
    pub private_tag: u32,
    /// Private: the handle's address when it was initialised.
    pub private_at: usize,
    /// Private: the state.
    pub private_state: [usize; 10],
}

/// A sensor occupancy pattern (Eq. 1) over the caller's buffer of `float`
/// values (built by `cpm_pattern_build` or restored from a prebuilt table
/// by `cpm_pattern_restore`). Private fields. 96 bytes on 32-bit targets.
#[repr(C)]
pub struct cpm_pattern {
    /// Private: the tag the init function wrote.
    pub private_tag: u32,
    /// Private: the handle's address when it was initialised.
    pub private_at: usize,
    /// Private: the state.
    pub private_state: [usize; 22],
}

/// A rig: up to `CPM_RIG_MAX_SENSORS` sensors at fixed mounting poses, each
/// with a `cpm_pattern` (borrowed: the patterns must stay valid and
/// unchanged while the rig is used). Private fields. 524 bytes on 32-bit
/// targets.
#[repr(C)]
pub struct cpm_rig {
    /// Private: the tag the init function wrote.
    pub private_tag: u32,
    /// Private: the handle's address when it was initialised.
    pub private_at: usize,
    /// Private: the state.
    pub private_state: [usize; 129],
}

/// A robot's link endpoint (`cpm::link::RobotLink`, stop-and-wait with one
/// update of at most `CPM_LINK_MAX_CELLS` cells in flight). Private fields.
/// 320 bytes on 32-bit targets.
#[repr(C)]
pub struct cpm_robot_link {
    /// Private: the tag the init function wrote.
    pub private_tag: u32,
    /// Private: the handle's address when it was initialised.
    pub private_at: usize,
    /// Private: the state.
    pub private_state: [usize; 78],
}

/// The leader's link endpoint for one robot (`cpm::link::LeaderLink`).
/// Private fields. 32 bytes on 32-bit targets.
#[repr(C)]
pub struct cpm_leader_link {
    /// Private: the tag the init function wrote.
    pub private_tag: u32,
    /// Private: the handle's address when it was initialised.
    pub private_at: usize,
    /// Private: the state.
    pub private_state: [usize; 6],
}

/// A handle: a tag, its own address, and room for its state.
trait Handle {
    type State;
    const TAG: u32;
    fn parts(&mut self) -> (&mut u32, &mut usize, *mut Self::State);
    fn tag(&self) -> (u32, usize);
    fn state(&self) -> *const Self::State;
}

macro_rules! handle {
    ($name:ident, $state:ty, $tag:expr) => {
        impl Handle for $name {
            type State = $state;
            const TAG: u32 = $tag;
            fn parts(&mut self) -> (&mut u32, &mut usize, *mut $state) {
                let state = self.private_state.as_mut_ptr().cast::<$state>();
                (&mut self.private_tag, &mut self.private_at, state)
            }
            fn tag(&self) -> (u32, usize) {
                (self.private_tag, self.private_at)
            }
            fn state(&self) -> *const $state {
                self.private_state.as_ptr().cast::<$state>()
            }
        }
        // The state fits the handle's storage, at the storage's alignment,
        // on every target this builds for.
        const _: () = assert!(
            size_of::<$state>() <= size_of::<$name>() - 2 * size_of::<usize>()
                && align_of::<$state>() <= align_of::<usize>()
        );
    };
}

handle!(cpm_map, MapState, 0x4350_4d31);
handle!(cpm_pattern, PatternSlice<'static>, 0x4350_5031);
handle!(cpm_rig, RigState, 0x4350_5231);
handle!(cpm_robot_link, RobotState, 0x4350_4c31);
handle!(cpm_leader_link, LeaderState, 0x4350_4c32);

/// NULL and alignment of a pointer.
fn check<T>(p: *const T) -> Status {
    if p.is_null() {
        Err(CPM_E_NULL)
    } else if !p.is_aligned() {
        Err(CPM_E_MISALIGNED)
    } else {
        Ok(())
    }
}

/// An input struct.
///
/// # Safety
/// `p` is NULL or points to a valid `T` not written during the call.
unsafe fn arg<'a, T>(p: *const T) -> Status<&'a T> {
    check(p)?;
    // SAFETY: non-NULL and aligned (checked); valid by the contract.
    Ok(unsafe { &*p })
}

/// An output: checked now, written later with [`put`].
fn out<T>(p: *mut T) -> Status<*mut T> {
    check(p)?;
    Ok(p)
}

/// Write an output checked by [`out`].
///
/// # Safety
/// `p` passed [`out`] and points to writable memory of a `T`.
unsafe fn put<T>(p: *mut T, v: T) {
    // SAFETY: non-NULL, aligned (checked by `out`), writable by the
    // contract; `T` is a plain C struct or number (no drop).
    unsafe { p.write(v) }
}

/// Write an optional output (NULL: not wanted).
///
/// # Safety
/// As [`put`], or `p` is NULL.
unsafe fn put_opt<T>(p: *mut T, v: T) {
    if !p.is_null() {
        // SAFETY: as `put`; checked for alignment by the caller's `opt`.
        unsafe { put(p, v) }
    }
}

/// Check an optional output: NULL is fine, misaligned is not.
fn opt<T>(p: *mut T) -> Status {
    if !p.is_null() && !p.is_aligned() {
        return Err(CPM_E_MISALIGNED);
    }
    Ok(())
}

/// Bytes a slice of `n` `T`s spans, if it can be one.
fn span<T>(n: usize) -> Status<usize> {
    n.checked_mul(size_of::<T>())
        .filter(|&b| b <= isize::MAX as usize)
        .ok_or(CPM_E_SIZE)
}

/// An input array of `n` elements (`n == 0` may be NULL).
///
/// # Safety
/// `p` is NULL or points to `n` valid `T`s not written during the call.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Status<&'a [T]> {
    span::<T>(n)?;
    if n == 0 {
        return Ok(&[]);
    }
    check(p)?;
    // SAFETY: non-NULL, aligned, at most isize::MAX bytes (checked), valid
    // by the contract.
    Ok(unsafe { core::slice::from_raw_parts(p, n) })
}

/// An output array of `n` elements (`n == 0` may be NULL).
///
/// # Safety
/// `p` is NULL or points to `n` writable `T`s no one else uses during the
/// call.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Status<&'a mut [T]> {
    span::<T>(n)?;
    if n == 0 {
        return Ok(&mut []);
    }
    check(p)?;
    // SAFETY: as `slice`, and unaliased by the contract.
    Ok(unsafe { core::slice::from_raw_parts_mut(p, n) })
}

/// An initialised handle's state.
///
/// # Safety
/// `p` is NULL or points to a handle of type `H` that only this library
/// writes.
unsafe fn get<'a, H: Handle>(p: *const H) -> Status<&'a H::State> {
    // SAFETY: by the contract.
    let h = unsafe { arg(p) }?;
    if h.tag() != (H::TAG, p as usize) {
        return Err(CPM_E_HANDLE);
    }
    // SAFETY: the tag and address say `init` wrote a `State` here and the
    // handle has not moved; it fits and is aligned (the handle's const
    // assertion).
    Ok(unsafe { &*h.state() })
}

/// An initialised handle's state, mutable.
///
/// # Safety
/// As [`get`], and no one else uses the handle during the call.
unsafe fn get_mut<'a, H: Handle>(p: *mut H) -> Status<&'a mut H::State> {
    // SAFETY: by the contract.
    unsafe { get::<H>(p) }?;
    // SAFETY: checked above (non-NULL, aligned, tagged, not moved);
    // unaliased by the contract.
    let h = unsafe { &mut *p };
    // SAFETY: as in `get`.
    Ok(unsafe { &mut *h.parts().2 })
}

/// A handle checked for [`init`] (non-NULL, aligned).
fn target<H>(p: *mut H) -> Status<*mut H> {
    out(p)
}

/// Initialise a handle with `state` (overwriting whatever it held).
///
/// # Safety
/// `p` passed [`target`] and points to a handle of type `H` no one else
/// uses during the call, and no state of it is borrowed (by a rig, for a
/// pattern) any more.
unsafe fn init<'a, H: Handle>(p: *mut H, state: H::State) -> &'a mut H::State {
    // SAFETY: checked by `target`; unaliased by the contract.
    let h = unsafe { &mut *p };
    let (tag, at, slot) = h.parts();
    // SAFETY: `slot` is the handle's storage, large and aligned enough for
    // a `State` (the handle's const assertion). The old state is
    // overwritten without being dropped: no state owns anything.
    unsafe { slot.write(state) };
    *tag = H::TAG;
    *at = p as usize;
    // SAFETY: just written.
    unsafe { &mut *slot }
}

/// The cells of a map state as a typed view.
///
/// # Safety
/// The state was made by `cpm_map_place` (its buffer checked), and by the
/// contract the buffer is valid and not written by C during the call.
unsafe fn view<'a>(st: &MapState) -> Status<AnyRef<'a>> {
    let (w, h, g, c) = (st.width, st.height, st.geometry, st.clamp);
    // SAFETY: `cells` was checked non-NULL and aligned for the cell type,
    // and `len` cells of it fit the buffer's byte count, by
    // `cpm_map_place`; the cell types are plain integers and floats, any
    // bits valid.
    let any = unsafe {
        match st.cell_type {
            CPM_CELL_F32 => AnyRef::F32(
                GridView::from_slice(
                    core::slice::from_raw_parts(st.cells.cast::<f32>(), st.len),
                    w,
                    h,
                    g,
                    c,
                )
                .map_err(ops::err)?,
            ),
            #[cfg(feature = "p16")]
            CPM_CELL_P16 => AnyRef::P16(
                GridView::from_slice(
                    core::slice::from_raw_parts(st.cells.cast::<P16>(), st.len),
                    w,
                    h,
                    g,
                    c,
                )
                .map_err(ops::err)?,
            ),
            #[cfg(feature = "p8")]
            CPM_CELL_P8 => AnyRef::P8(
                GridView::from_slice(
                    core::slice::from_raw_parts(st.cells.cast::<P8>(), st.len),
                    w,
                    h,
                    g,
                    c,
                )
                .map_err(ops::err)?,
            ),
            _ => return Err(CPM_E_CELL_TYPE),
        }
    };
    Ok(any)
}

/// The cells of a map state as a typed mutable view.
///
/// # Safety
/// As [`view`], and no one else reads or writes the cells during the call.
unsafe fn view_mut<'a>(st: &MapState) -> Status<AnyMut<'a>> {
    let (w, h, g, c) = (st.width, st.height, st.geometry, st.clamp);
    // SAFETY: as in `view`; unaliased by the contract (and by the
    // `CPM_E_ALIASED` checks of the calls that take two maps).
    let any = unsafe {
        match st.cell_type {
            CPM_CELL_F32 => AnyMut::F32(
                GridViewMut::from_slice(
                    core::slice::from_raw_parts_mut(st.cells.cast::<f32>(), st.len),
                    w,
                    h,
                    g,
                    c,
                )
                .map_err(ops::err)?,
            ),
            #[cfg(feature = "p16")]
            CPM_CELL_P16 => AnyMut::P16(
                GridViewMut::from_slice(
                    core::slice::from_raw_parts_mut(st.cells.cast::<P16>(), st.len),
                    w,
                    h,
                    g,
                    c,
                )
                .map_err(ops::err)?,
            ),
            #[cfg(feature = "p8")]
            CPM_CELL_P8 => AnyMut::P8(
                GridViewMut::from_slice(
                    core::slice::from_raw_parts_mut(st.cells.cast::<P8>(), st.len),
                    w,
                    h,
                    g,
                    c,
                )
                .map_err(ops::err)?,
            ),
            _ => return Err(CPM_E_CELL_TYPE),
        }
    };
    Ok(any)
}

/// Byte range of a map's cells.
fn range(st: &MapState) -> (usize, usize) {
    let bytes = ops::cell_bytes(st.cell_type).unwrap_or(1);
    let start = st.cells as usize;
    (start, start.saturating_add(st.len.saturating_mul(bytes)))
}

/// `CPM_E_ALIASED` if two maps share cells.
fn distinct(a: &MapState, b: &MapState) -> Status {
    let ((a0, a1), (b0, b1)) = (range(a), range(b));
    if a0 < b1 && b0 < a1 {
        return Err(CPM_E_ALIASED);
    }
    Ok(())
}

/// The status of a result.
fn code(r: Status) -> i32 {
    match r {
        Ok(()) => CPM_OK,
        Err(c) => c,
    }
}

// ---------------------------------------------------------------- status

/// The name of a status code as a NUL-terminated string in flash
/// (`"CPM_OK"`, `"CPM_E_POSE_OFF_MAP"`, ...; `"unknown"` for other codes).
/// Never NULL.
#[unsafe(no_mangle)]
pub extern "C" fn cpm_status_name(code: i32) -> *const c_char {
    name(code).as_ptr().cast::<c_char>()
}

// ------------------------------------------------------------------- map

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

/// One reading of one sensor at pose `sensor` (world frame) with `pattern`
/// (Eq. 2, 3, 5): `reading` metres (at or above the no-return range: no
/// echo). `report` may be NULL.
///
/// Cost: proportional to the cells the sensor covers, never to the map.
///
/// Errors: `CPM_E_NON_FINITE`, `CPM_E_NEGATIVE_RANGE`, `CPM_E_POSE_OFF_MAP`,
/// `CPM_E_CELL_SIZE_MISMATCH`, `CPM_E_COORDINATE_OUT_OF_RANGE`, the
/// handles' and pointers'. The map is unchanged on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_update(
    map: *mut cpm_map,
    pattern: *const cpm_pattern,
    sensor: cpm_pose,
    reading: f32,
    report: *mut cpm_update,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            opt(report)?;
            let pattern = get::<cpm_pattern>(pattern)?;
            let st = get::<cpm_map>(map)?;
            let values = pattern.values().as_ptr_range();
            let (v0, v1) = (values.start as usize, values.end as usize);
            let (c0, c1) = range(st);
            if v0 < c1 && c0 < v1 {
                return Err(CPM_E_ALIASED);
            }
            let u = ops::update(view_mut(st)?, pattern, sensor, reading)?;
            put_opt(report, u);
            Ok(())
        })()
    })
}

/// One rig cycle: the robot at `robot` (world frame), one reading per
/// sensor of `rig`, in the order they were added (`count` must be the rig's
/// number of sensors). Every reading is checked before any cell changes.
/// `report` may be NULL.
///
/// Cost: one `sincos` of the robot's heading and, per sensor, a single
/// reading's work.
///
/// Errors: `CPM_E_READING_COUNT`, those of `cpm_map_update`. The map is
/// unchanged on error. The index of a refused sensor:
/// `cpm_map_update_rig_sensor`.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_update_rig(
    map: *mut cpm_map,
    rig: *const cpm_rig,
    robot: cpm_pose,
    readings: *const f32,
    count: usize,
    report: *mut cpm_rig_update,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            opt(report)?;
            let rig = get::<cpm_rig>(rig)?;
            let readings = slice(readings, count)?;
            let st = get::<cpm_map>(map)?;
            let u = ops::update_rig(view_mut(st)?, rig, robot, readings)?;
            put_opt(report, u);
            Ok(())
        })()
    })
}

/// `cpm_map_update_rig` that also says which sensor was refused: on every
/// return `sensor` (may be NULL; not overlapping the other arguments)
/// receives the index (the order of `cpm_rig_add`) of the sensor the status
/// is about (a NaN or negative reading, a pattern of another cell size), or
/// `CPM_NO_SENSOR` for `CPM_OK` and for an error about no one sensor. The
/// one output of this API written on an error.
///
/// Cost: that of `cpm_map_update_rig` and one store.
///
/// Errors: those of `cpm_map_update_rig`; `CPM_E_MISALIGNED` for a
/// misaligned `sensor` (then not written). The map is unchanged on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_update_rig_sensor(
    map: *mut cpm_map,
    rig: *const cpm_rig,
    robot: cpm_pose,
    readings: *const f32,
    count: usize,
    report: *mut cpm_rig_update,
    sensor: *mut usize,
) -> i32 {
    if let Err(c) = opt(sensor) {
        return c;
    }
    let mut failed = CPM_NO_SENSOR;
    // SAFETY: pointers under the contract; checked by the helpers.
    let status = code(unsafe {
        (|| {
            opt(report)?;
            let rig = get::<cpm_rig>(rig)?;
            let readings = slice(readings, count)?;
            let st = get::<cpm_map>(map)?;
            let u = ops::update_rig_at(view_mut(st)?, rig, robot, readings).map_err(|(c, i)| {
                failed = i;
                c
            })?;
            put_opt(report, u);
            Ok(())
        })()
    });
    // SAFETY: `sensor` passed `opt`; writable and unaliased by the contract.
    unsafe { put_opt(sensor, failed) };
    status
}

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

// --------------------------------------------------------------- pattern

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

// ------------------------------------------------------------------- rig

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

// ------------------------------------------------------------------ wire

/// Write an update packet (robot to leader) into `buf` (`buf_len` bytes)
/// carrying as many of `changes` (strictly increasing indices, values in
/// (0, 1); at most `CPM_LINK_MAX_CELLS` per call) as fit, and what it wrote
/// into `encoded`. No changes: a keep-alive.
///
/// Cost: 5 to 9 bytes per change and a CRC-32 of the packet.
///
/// Errors: `CPM_E_SIZE` (the buffer cannot hold the 13-byte overhead and
/// the first change), `CPM_E_ENCODE_NOT_INCREASING`, `CPM_E_ENCODE_VALUE`,
/// the pointers'. `buf` holds nothing to send on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_encode_update(
    header: *const cpm_update_header,
    changes: *const cpm_change,
    count: usize,
    buf: *mut u8,
    buf_len: usize,
    encoded: *mut cpm_encoded,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let encoded = out(encoded)?;
            let header = arg(header)?;
            let changes = slice(changes, count)?;
            let buf = slice_mut(buf, buf_len)?;
            let e = ops::encode_update(header, changes, buf)?;
            put(encoded, e);
            Ok(())
        })()
    })
}

/// Write an ack (leader to robot) into `buf`; its length, always
/// `CPM_LEADER_PACKET_LEN` (17), into `written`. Errors: `CPM_E_SIZE`, the
/// pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_encode_ack(
    ack: *const cpm_leader_packet,
    buf: *mut u8,
    buf_len: usize,
    written: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let written = out(written)?;
            let n = ops::encode_ack(arg(ack)?, slice_mut(buf, buf_len)?)?;
            put(written, n);
            Ok(())
        })()
    })
}

/// Write a resync (leader to robot) into `buf`; its length (17) into
/// `written`. Errors: `CPM_E_SIZE`, the pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_encode_resync(
    resync: *const cpm_leader_packet,
    buf: *mut u8,
    buf_len: usize,
    written: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let written = out(written)?;
            let n = ops::encode_resync(arg(resync)?, slice_mut(buf, buf_len)?)?;
            put(written, n);
            Ok(())
        })()
    })
}

/// Validate `bytes` (`len` of them) as one whole packet for the map
/// `expect` describes and describe it in `packet`; an update's cells are
/// copied into `cells` (room for `cells_cap`; may be NULL with 0 for acks
/// and resyncs). Everything is checked before anything is written.
///
/// Cost: a CRC-32 of the packet and one pass over its cells.
///
/// Errors: `CPM_E_DECODE_*` (the first problem found, in the order of
/// `cpm::wire::decode`), `CPM_E_SIZE` if `cells_cap` is below the update's
/// cells, the pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_decode(
    bytes: *const u8,
    len: usize,
    expect: *const cpm_expect,
    packet: *mut cpm_packet,
    cells: *mut cpm_change,
    cells_cap: usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let packet = out(packet)?;
            let bytes = slice(bytes, len)?;
            let expect = arg(expect)?;
            let cells = slice_mut(cells, cells_cap)?;
            let p = ops::decode(bytes, expect, cells)?;
            put(packet, p);
            Ok(())
        })()
    })
}

// ------------------------------------------------------------------ link

/// A robot's link endpoint for robot `robot` and its `float` map `map`
/// (only its layout is read), numbering packets from `first_sequence`,
/// resending after `timeout_ms` without an answer and sending a keep-alive
/// every `keepalive_ms` when synced and idle. Starts unsynced. O(1).
/// Errors: `CPM_E_CELL_TYPE` (not a `float` map), the handles' and
/// pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_init(
    link: *mut cpm_robot_link,
    robot: u8,
    map: *const cpm_map,
    first_sequence: u16,
    timeout_ms: u32,
    keepalive_ms: u32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let link = target(link)?;
            let map = view(get::<cpm_map>(map)?)?;
            let st = ops::robot_link(robot, map, first_sequence, timeout_ms, keepalive_ms)?;
            init(link, st);
            Ok(())
        })()
    })
}

/// Call often: writes the next packet to send into `buf` (at least
/// `CPM_MIN_PACKET` bytes) and its length into `written` (0: nothing to
/// send now). `now_ms` is the caller's clock (may wrap). `map` is the
/// robot's map, `sent` a `float` map of the same layout, all unknown at the
/// start, written only by the link.
///
/// Cost: when synced and sending, one pass over the map and the encoding of
/// at most `CPM_LINK_MAX_CELLS` cells; otherwise O(1).
///
/// Errors: `CPM_E_SIZE`, `CPM_E_GEOMETRY_MISMATCH`, `CPM_E_CELL_TYPE`,
/// `CPM_E_ALIASED`, the handles' and pointers'. Nothing changes on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_poll(
    link: *mut cpm_robot_link,
    now_ms: u32,
    map: *const cpm_map,
    sent: *mut cpm_map,
    buf: *mut u8,
    buf_len: usize,
    written: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let written = out(written)?;
            if core::ptr::eq(map, sent.cast_const()) {
                return Err(CPM_E_ALIASED);
            }
            let (m, s) = (get::<cpm_map>(map)?, get::<cpm_map>(sent)?);
            distinct(m, s)?;
            let buf = slice_mut(buf, buf_len)?;
            let link = get_mut::<cpm_robot_link>(link)?;
            let n = ops::robot_poll(link, now_ms, view(m)?, view_mut(s)?, buf)?;
            put(written, n);
            Ok(())
        })()
    })
}

/// Hand the robot a packet from its leader (`len` raw bytes: decoded and
/// checked here against the robot's map) and say what it did in `event`.
/// An honoured resync clears `sent`.
///
/// Errors: `CPM_E_DECODE_*`, `CPM_E_LINK_OTHER_ROBOT`,
/// `CPM_E_LINK_OTHER_MAP`, `CPM_E_LINK_WRONG_KIND`,
/// `CPM_E_GEOMETRY_MISMATCH`, the handles' and pointers'. Nothing changes
/// on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_receive(
    link: *mut cpm_robot_link,
    bytes: *const u8,
    len: usize,
    sent: *mut cpm_map,
    event: *mut cpm_robot_event,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let event = out(event)?;
            let bytes = slice(bytes, len)?;
            let s = get::<cpm_map>(sent)?;
            let link = get_mut::<cpm_robot_link>(link)?;
            let e = ops::robot_receive(link, bytes, view_mut(s)?)?;
            put(event, e);
            Ok(())
        })()
    })
}

/// Where the robot link is in the protocol, into `phase`. O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_phase(
    link: *const cpm_robot_link,
    phase: *mut cpm_robot_phase,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let phase = out(phase)?;
            let p = ops::robot_phase(get::<cpm_robot_link>(link)?);
            put(phase, p);
            Ok(())
        })()
    })
}

/// The leader's endpoint for robot `robot`, whose map (and so `slot`, a
/// `float` map all unknown when the leader starts) has the layout of
/// `slot`; `epoch` is picked at start (a boot counter). O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_leader_link_init(
    link: *mut cpm_leader_link,
    robot: u8,
    slot: *const cpm_map,
    epoch: u32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let link = target(link)?;
            let st = ops::leader_link(robot, view(get::<cpm_map>(slot)?)?, epoch)?;
            init(link, st);
            Ok(())
        })()
    })
}

/// Hand the leader a packet from its robot (`len` raw bytes, decoded and
/// checked here): applies it to `slot` when the protocol says so, copies
/// the applied cells into `changed` (room for `changed_cap`, at most
/// `CPM_LINK_MAX_CELLS` used) and writes the reply into `reply`
/// (`reply_len` >= `CPM_LEADER_PACKET_LEN`); `received` says how many cells
/// were applied and whether `reply` is to be sent.
///
/// Errors: `CPM_E_DECODE_*`, `CPM_E_LINK_WRONG_KIND`,
/// `CPM_E_LINK_OTHER_ROBOT`, `CPM_E_LINK_OTHER_MAP`,
/// `CPM_E_LINK_TOO_MANY_CHANGES`, `CPM_E_SIZE` (reply), the handles' and
/// pointers'. Nothing changes and no reply is written on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments, reason = "a C signature")]
pub unsafe extern "C" fn cpm_leader_link_receive(
    link: *mut cpm_leader_link,
    bytes: *const u8,
    len: usize,
    slot: *mut cpm_map,
    changed: *mut cpm_change,
    changed_cap: usize,
    reply: *mut u8,
    reply_len: usize,
    received: *mut cpm_received,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let received = out(received)?;
            let bytes = slice(bytes, len)?;
            let s = get::<cpm_map>(slot)?;
            let changed = slice_mut(changed, changed_cap)?;
            if reply_len < CPM_LEADER_PACKET_LEN {
                return Err(CPM_E_SIZE);
            }
            let reply = slice_mut(reply, CPM_LEADER_PACKET_LEN)?;
            let reply: &mut [u8; CPM_LEADER_PACKET_LEN] =
                reply.try_into().map_err(|_| CPM_E_SIZE)?;
            let link = get_mut::<cpm_leader_link>(link)?;
            let r = ops::leader_receive(link, bytes, view_mut(s)?, changed, reply)?;
            put(received, r);
            Ok(())
        })()
    })
}

/// Forget the robot (it restarted with an empty map): its next packet is
/// answered with a resync. The caller clears the slot too. O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_leader_link_forget(link: *mut cpm_leader_link) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            get_mut::<cpm_leader_link>(link)?.link.forget();
            Ok(())
        })()
    })
}

// ----------------------------------------------------------------- panic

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
