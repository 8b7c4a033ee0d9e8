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
//!
//! This module holds the handles and the checks every function uses (the
//! pointer, size and handle helpers, each `unsafe` block with its SAFETY
//! comment); the functions are in rooms by what they work on, in the order
//! of the header: `map` (placing and reading), `update` (readings and rig
//! cycles), `merge`, `pattern`, `rig`, `wire`, `link`, and `panic` (the
//! bare-metal panic handlers).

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

// ----------------------------------------------------------------- rooms

mod map;
pub use map::*;
mod update;
pub use update::*;
mod merge;
pub use merge::*;
mod pattern;
pub use pattern::*;
mod rig;
pub use rig::*;
mod wire;
pub use wire::*;
mod link;
pub use link::*;
mod panic;
#[cfg(feature = "reachable-panic")]
pub use panic::cpm_ffi_reachable_panic;
