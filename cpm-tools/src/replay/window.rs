//! `--window N`: the log mapped by a robot-centred [`cpm::RollingGrid`] of
//! `N × N` cells, recentred on every scan's pose, whose leaving cells are
//! paged out to a global map and paged back in when they re-enter.
//!
//! **The global map** is the replay's own output map: a [`HeapGrid`] with
//! the fixed replay's size and lattice (same cell size, same corner), so
//! global cell `(gx, gy)` of the rolling map is cell `(gx, gy)` of the
//! output. It lives in this process, not in `cpm-leader`'s tile store:
//! `cpm-leader` depends on `cpm-tools`, so `cpm-tools` cannot use it, and
//! one robot replaying one log in one process needs neither the per-robot
//! slots nor the database: the leader's job reduces to "keep what left,
//! give it back". A cell that leaves is written into the global map as
//! stored (its whole evidence: it was paged in when it entered); a cell that
//! enters is paged in from it with [`cpm::RollingGrid::page_in`], which
//! takes the value exactly into a cell still unknown. At the end the window
//! is written back.
//!
//! **Why it is the fixed replay, bit for bit.** The rolling map scans in
//! global lattice indices, so an update puts into its cells the same bits
//! as into the fixed map's; a cell that re-enters holds, after its page-in,
//! the bits it left with. Every scan is applied after its recentre and
//! page-in, to a window holding exactly the fixed map's cells there. What a
//! window cannot hold is what lies outside it: a beam reaching beyond the
//! window changes only the cells inside, so the two maps agree bit for bit
//! when every mapped cone fits the window (`N / 2` cells of margin beyond
//! the pattern's range: `N ≥ 2·⌈range / cell⌉ + 2`), and otherwise differ in
//! the cells a scan reached from farther than the window's half-width.
//!
//! Cost beyond the fixed replay: per scan one recentre (one read and
//! compare per leaving cell, a store into the global map per leaving cell
//! with evidence) and one look-up per entering cell (a page-in for each that
//! holds evidence); memory `N²` cells more.

use cpm::{Cell, Clamp, Error, Geometry, GridView, GridViewMut, RollingGrid};

use crate::HeapGrid;

/// The window sizes `--window` accepts (a `RollingGrid`'s size is a type
/// parameter, so each is compiled in).
pub const WINDOW_SIZES: [usize; 8] = [16, 32, 64, 128, 256, 512, 640, 1024];

/// What the paging did over a replay.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Paging {
    /// The window's side, cells.
    pub window: usize,
    /// Recentres that moved the window.
    pub moves: usize,
    /// Cells that left the window (with evidence or not).
    pub cells_left: usize,
    /// Cells that left holding evidence: paged out to the global map.
    pub paged_out: usize,
    /// Cells that entered and found evidence in the global map: paged in.
    pub paged_in: usize,
    /// Cells with evidence that left the window outside the global map's
    /// rectangle (a beam reached past the map's margin): dropped, as the
    /// fixed map drops them.
    pub dropped: usize,
}

/// A rolling window of any compiled size, paging to a global [`HeapGrid`].
pub(super) trait Window<C: Cell> {
    /// Recentre on `(x, y)`: page out the leaving cells to `global`, page
    /// in the entering ones from it.
    fn recenter(
        &mut self,
        x: f32,
        y: f32,
        global: &mut HeapGrid<C>,
        paging: &mut Paging,
    ) -> Result<(), Error>;
    /// The window, for the updates.
    fn view_mut(&mut self) -> GridViewMut<'_, C>;
    /// The window, read-only.
    fn view(&self) -> GridView<'_, C>;
    /// Occupancy of global cell `(gx, gy)`, `None` outside the window.
    fn probability_global(&self, gx: i32, gy: i32) -> Option<f32>;
    /// Write every window cell back into `global`.
    fn flush(&self, global: &mut HeapGrid<C>);
}

/// The index of global cell `(gx, gy)` in `global`'s buffer, if inside.
fn index<C: Cell>(global: &HeapGrid<C>, gx: i32, gy: i32) -> Option<usize> {
    let x = usize::try_from(gx).ok()?;
    let y = usize::try_from(gy).ok()?;
    (x < global.width() && y < global.height()).then(|| y * global.width() + x)
}

impl<const N: usize, C: Cell> Window<C> for RollingGrid<N, N, C> {
    fn recenter(
        &mut self,
        x: f32,
        y: f32,
        global: &mut HeapGrid<C>,
        paging: &mut Paging,
    ) -> Result<(), Error> {
        let old = self.window_origin();
        let (mut out, mut dropped) = (0, 0);
        let left = RollingGrid::recenter(self, x, y, |gx, gy, c| {
            match index(global, gx, gy).and_then(|i| global.cells_mut().get_mut(i)) {
                Some(slot) => {
                    *slot = c;
                    out += 1;
                }
                None => dropped += 1,
            }
        })?;
        paging.paged_out += out;
        paging.dropped += dropped;
        if left == 0 {
            return Ok(());
        }
        paging.moves += 1;
        paging.cells_left += left;
        let new = self.window_origin();
        // N <= 1024 and both windows within ±2^16 cells: no overflow.
        let n = N as i32;
        let mut page = |map: &mut Self, gx: i32, gy: i32| {
            let Some(&c) = index(global, gx, gy).and_then(|i| global.cells().get(i)) else {
                return;
            };
            if c != C::UNKNOWN && map.page_in(gx, gy, c).is_ok() {
                paging.paged_in += 1;
            }
        };
        for gy in new.1..new.1 + n {
            if gy < old.1 || gy >= old.1 + n {
                for gx in new.0..new.0 + n {
                    page(self, gx, gy);
                }
            } else {
                // The row was in the old window: only the columns outside it.
                for gx in new.0..(new.0 + n).min(old.0) {
                    page(self, gx, gy);
                }
                for gx in (old.0 + n).max(new.0)..new.0 + n {
                    page(self, gx, gy);
                }
            }
        }
        Ok(())
    }

    fn view_mut(&mut self) -> GridViewMut<'_, C> {
        RollingGrid::view_mut(self)
    }

    fn view(&self) -> GridView<'_, C> {
        RollingGrid::view(self)
    }

    fn probability_global(&self, gx: i32, gy: i32) -> Option<f32> {
        RollingGrid::probability_global(self, gx, gy)
    }

    fn flush(&self, global: &mut HeapGrid<C>) {
        for (gx, gy, c) in self.known() {
            if let Some(slot) = index(global, gx, gy).and_then(|i| global.cells_mut().get_mut(i)) {
                *slot = c;
            }
        }
    }
}

/// A window of `n × n` cells on `lattice`, or `None` if `n` is not one of
/// [`WINDOW_SIZES`].
pub(super) fn window<'a, C: Cell + 'a>(
    n: usize,
    lattice: Geometry,
    clamp: Clamp,
) -> Option<Box<dyn Window<C> + 'a>> {
    // Out of line: inlined, every size's window would share this
    // function's stack frame (megabytes), and a size not compiled in
    // overflowed a 2 MiB test thread in release builds before returning.
    #[inline(never)]
    fn make<'a, const N: usize, C: Cell + 'a>(
        lattice: Geometry,
        clamp: Clamp,
    ) -> Box<dyn Window<C> + 'a> {
        Box::new(RollingGrid::<N, N, C>::with_clamp(lattice, clamp))
    }
    Some(match n {
        16 => make::<16, C>(lattice, clamp),
        32 => make::<32, C>(lattice, clamp),
        64 => make::<64, C>(lattice, clamp),
        128 => make::<128, C>(lattice, clamp),
        256 => make::<256, C>(lattice, clamp),
        512 => make::<512, C>(lattice, clamp),
        640 => make::<640, C>(lattice, clamp),
        1024 => make::<1024, C>(lattice, clamp),
        _ => return None,
    })
}

/// How two maps of the same size differ, cell by cell.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Difference {
    /// Cells compared (`width · height`).
    pub cells: usize,
    /// Cells whose stored bits differ.
    pub differing: usize,
    /// Cells whose probabilities differ by more than the tolerance asked.
    pub beyond: usize,
    /// The largest difference in probability.
    pub max: f32,
}

/// Compare `a` and `b` cell by cell, counting the cells more than
/// `tolerance` apart in probability.
///
/// # Errors
/// [`Error::InvalidDimensions`] if their sizes differ.
pub fn compare<C: Cell>(
    a: &HeapGrid<C>,
    b: &HeapGrid<C>,
    tolerance: f32,
) -> Result<Difference, Error> {
    if a.width() != b.width() || a.height() != b.height() {
        return Err(Error::InvalidDimensions);
    }
    let (va, vb) = (a.view()?, b.view()?);
    let mut d = Difference {
        cells: a.cells().len(),
        ..Difference::default()
    };
    for ((x, y, p), (ca, cb)) in va.iter().zip(a.cells().iter().zip(b.cells())) {
        if ca != cb {
            d.differing += 1;
        }
        let q = vb.probability(x, y).unwrap_or(0.5);
        let e = (p - q).abs();
        if e > tolerance {
            d.beyond += 1;
        }
        d.max = d.max.max(e);
    }
    Ok(d)
}
