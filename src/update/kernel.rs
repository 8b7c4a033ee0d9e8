//! The run kernel: the line loops of each kind of scan ([`apply_axis`],
//! [`apply_on_lattice`]), the per-cell walk along a run (`Scan::walk`,
//! `Scan::step`, `Scan::fuse_run`) and the cell fuse, Eq. 2, 3 and 5 on
//! one cell ([`fuse_cell`], [`evidence`]). This is the hot loop: every
//! instruction here is paid per visited cell.

use super::*;
use core::convert::Infallible;

impl Scan<'_> {
    /// Eq. 2 and 3 for the cell at `(u, v)`: the reading's occupancy `q`
    /// (0.5 where the reading says nothing), computed directly: the
    /// reference of the tests.
    #[cfg(test)]
    pub(super) fn value(&self, (u, v): (i32, i32)) -> f32 {
        self.bands.occupancy(u, v, &self.table)
    }

    /// The run loop's state at its first cell, at coordinates `start`.
    #[inline(always)]
    pub(super) fn walk(&self, start: (i32, i32)) -> Walk {
        if DIRECT_D2 {
            return Walk {
                at: start,
                d2: 0,
                e: 0,
            };
        }
        let (du, dv) = self.run.step;
        let (u0, v0) = start;
        Walk {
            at: self.table.biased(start),
            // Dc² of the cell and its forward difference Dc²(m+1) − Dc²(m).
            d2: wide_mul(u0, u0) + wide_mul(v0, v0),
            e: 2 * (wide_mul(u0, du) + wide_mul(v0, dv)) + self.step2,
        }
    }

    /// The lattice entry `Occup0` and `Dc²` of the cell `w` is at, then
    /// step `w` to the next cell of the run: the entry by two shifts and a
    /// multiply-add (0.5 outside the table); `Dc²` from its first and
    /// second differences (two `i64` adds, exactly the next cell's
    /// `u² + v²`) or, with [`DIRECT_D2`], from the coordinates.
    #[inline(always)]
    pub(super) fn step(&self, w: &mut Walk) -> (f32, i64) {
        let t = &self.table;
        let (o0, d2) = if DIRECT_D2 {
            let (u, v) = w.at;
            (t.lookup(u, v), wide_mul(u, u) + wide_mul(v, v))
        } else {
            (t.lookup_biased(w.at.0, w.at.1), w.d2)
        };
        let (du, dv) = self.run.step;
        w.at = (w.at.0.wrapping_add(du), w.at.1.wrapping_add(dv));
        if !DIRECT_D2 {
            w.d2 = w.d2.wrapping_add(w.e);
            w.e = w.e.wrapping_add(2 * self.step2);
        }
        (o0, d2)
    }

    /// Fuse a run of cells, the first at coordinates `start`; returns how
    /// many changed evidence. Per cell, [`Scan::step`], then [`fuse_cell`].
    #[inline(always)]
    pub(super) fn fuse_run<'c, C: Cell + 'c>(
        &self,
        cells: impl Iterator<Item = &'c mut C>,
        start: (i32, i32),
        clamp: &Clamp,
    ) -> usize {
        let t = &self.table;
        let floors = (t.free_floor, t.occupied_floor);
        let mut w = self.walk(start);
        let mut updated = 0;
        for cell in cells {
            let (o0, d2) = self.step(&mut w);
            if fuse_cell::<C, SKIP_BOUND_CELLS>(cell, o0, d2, &self.bands, floors, clamp) {
                updated += 1;
            }
        }
        updated
    }
}

impl Scan<'_> {
    /// [`Scan::fuse_run`] over the cells `begin, begin + stride, …` up to
    /// `end` of `cells` (none if `begin > end`, 0 if `end` is past the
    /// slice), with [`COUNTED_RUNS`] by a counted index:
    /// with `end` checked once against the slice, the index needs no bounds
    /// check per cell, and the loop is an add and a compare where the
    /// slice's `step_by` iterator kept a byte count and a shift.
    #[inline(always)]
    pub(super) fn fuse_span<C: Cell>(
        &self,
        cells: &mut [C],
        (begin, end, stride): (usize, usize, u32),
        start: (i32, i32),
        clamp: &Clamp,
    ) -> usize {
        if !COUNTED_RUNS {
            let Some(span) = cells.get_mut(begin..=end) else {
                return 0;
            };
            // The stride is at least 1; max(1) tells the compiler so, which
            // removes step_by's panic on 0.
            return self.fuse_run(
                span.iter_mut().step_by((stride as usize).max(1)),
                start,
                clamp,
            );
        }
        if end >= cells.len() {
            return 0;
        }
        let t = &self.table;
        let floors = (t.free_floor, t.occupied_floor);
        let mut w = self.walk(start);
        let mut updated = 0;
        let mut k = begin;
        while k <= end {
            let (o0, d2) = self.step(&mut w);
            if let Some(cell) = cells.get_mut(k)
                && fuse_cell::<C, SKIP_BOUND_CELLS>(cell, o0, d2, &self.bands, floors, clamp)
            {
                updated += 1;
            }
            // `k <= end < len <= isize::MAX` and `stride < 2^32`: no wrap.
            k += stride as usize;
        }
        updated
    }
}

/// Eq. 2, 3 and 5 for one cell whose pattern entry is `o0` at `Dc² = d2`
/// (fixed point), with the trust floors `(free, occupied)`; whether the
/// reading carries evidence there.
///
/// A cell says nothing (`q = 0.5`) outside the cone (entry 0.5, tested
/// first: a fifth to a third of the visited cells, which then skip the band
/// test) or beyond the occupied band. The same as testing `q != 0.5` after
/// the fact, since entries lie in `[0, 0.5]` and floors in `[0, 0.5)` (both
/// checked where they are set): inside the cone `max(o0, floor) < 0.5`. For
/// the same reason the band tells which bound Eq. 5 pushes a cell toward:
/// the lower one in the free band (`q = max(o0, floor) < 0.5`), the upper
/// one in the occupied band (`q = 1 − max(o0, floor) > 0.5`). So with
/// `SKIP` (on a microcontroller, [`SKIP_BOUND_CELLS`]) a cell stored on
/// that one bound is left as it is before `q` is formed: the cells
/// `Cell::stays_on_bound` would skip, with one comparison of the stored
/// cell instead of two and no test of `q` or trust floor. Both forms store the same bits (tested). Without
/// `SKIP` the function is written as the host had it before: the one-sided
/// form with the skip compiled out took 5 % more instructions on x86.
#[inline(always)]
pub(super) fn fuse_cell<C: Cell, const SKIP: bool>(
    cell: &mut C,
    o0: f32,
    d2: i64,
    bands: &FixedBands,
    (free_floor, occupied_floor): (f32, f32),
    clamp: &Clamp,
) -> bool {
    if !SKIP {
        return match evidence(o0, d2, bands, (free_floor, occupied_floor)) {
            Some(q) => {
                fuse_evidence_unskipped(cell, q, clamp);
                true
            }
            None => false,
        };
    }
    if !carries_evidence(o0) {
        return false;
    }
    let q = if d2 <= bands.free {
        if cell.on_lower(clamp) {
            return true;
        }
        max_nonnegative(o0, free_floor)
    } else if d2 < bands.occupied {
        if cell.on_upper(clamp) {
            return true;
        }
        1.0 - max_nonnegative(o0, occupied_floor)
    } else {
        return false;
    };
    fuse_evidence_unskipped(cell, q, clamp);
    true
}

/// Eq. 2 and 3 for a cell whose entry is `o0` at `Dc² = d2`: the
/// reading's occupancy `q`, `None` where it says nothing (see
/// [`fuse_cell`]).
#[inline(always)]
pub(super) fn evidence(
    o0: f32,
    d2: i64,
    bands: &FixedBands,
    (free_floor, occupied_floor): (f32, f32),
) -> Option<f32> {
    if !carries_evidence(o0) {
        None
    } else if d2 <= bands.free {
        Some(max_nonnegative(o0, free_floor))
    } else if d2 < bands.occupied {
        Some(1.0 - max_nonnegative(o0, occupied_floor))
    } else {
        None
    }
}

/// The run loop's state: the cell's table coordinates (biased, see
/// `Table::biased`), its `Dc²` and the difference to the next cell's; with
/// [`DIRECT_D2`], the cell's plain coordinates and no differences.
pub(super) struct Walk {
    pub(super) at: (i32, i32),
    pub(super) d2: i64,
    pub(super) e: i64,
}

/// [`apply_rotated`] with runs along the grid axis closer to the cone's:
/// [`apply_axis_on`] for a fixed grid or a rolling window's ring.
#[inline(always)]
pub(super) fn apply_axis<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
) -> Update {
    if FIXED_GRID_COPY && grid.layout().is_fixed() {
        apply_axis_on::<C, false>(pattern, grid, sensor, rotation, reading)
    } else if FIXED_GRID_COPY {
        apply_axis_ring::<C, true>(pattern, grid, sensor, rotation, reading)
    } else {
        apply_axis_on::<C, true>(pattern, grid, sensor, rotation, reading)
    }
}

/// The axis scan's line loop. With `RING` (a rolling window, see
/// [`crate::rolling`]) the map's first cell on each axis is at a global
/// index and a ring slot, and a run that crosses the ring's seam is fused
/// in two passes; without, the index arithmetic of a plain row-major grid.
/// One source, two copies on hosts ([`FIXED_GRID_COPY`]).
pub(super) fn apply_axis_on<C: Cell, const RING: bool>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
) -> Update {
    let (mut update, bands) = start(pattern, reading);
    let Some(bands) = bands else {
        return update;
    };
    let layout = *grid.layout();
    let clamp = layout.clamp;
    let (scan, first, last) = Scan::new::<RING>(pattern, &layout, sensor, rotation, &bands);
    let (run_len, line_len) = (scan.run.len, scan.line.len);
    let (run_stride, line_stride) = (scan.run.stride, scan.line.stride);
    // Global index of the map's first cell on each axis, and its ring slot
    // (all 0 for a fixed grid; see `Layout`).
    // Runs along x step 1 cell in the buffer; along y, the width (at least
    // 2 on a rolling map, see `RollingGrid`).
    let along_x = run_stride == 1;
    let ((run_lo, line_lo), (run_ring, line_ring)) = if RING {
        (
            axis_offsets(&layout, along_x),
            ring_offsets(&layout, along_x),
        )
    } else {
        ((0, 0), (0, 0))
    };
    let cells = grid.cells_mut();
    // Per reading: the map's global index range on each axis, and the
    // shift from a global index to its ring slot (before the wrap).
    let (line_end, run_last) = (line_lo + line_len, run_lo + run_len - 1);
    let (line_shift, run_shift) = (line_ring - line_lo, run_ring - run_lo);

    if FIXED_GRID_COPY && COUNTED_RUNS {
        // Hosts. A rolling window there is scanned by `apply_axis_ring`,
        // so with `RING` this copy is not reached; it kept the run across
        // the seam in a second pass of the run loop inside its line (x86
        // `rolling10` 48,319 instructions per cycle, `apply_axis_ring`
        // 48,125 in the same build). One loop for rows (stride 1) and
        // columns (stride the width): a second copy for rows saves about
        // 1 % of the instructions and costs 0.7–1 KB of flash.
        let stride = run_stride as u32;
        let Ok(()) = axis_lines::<RING, Infallible>(
            &scan,
            &layout,
            (first, last),
            &mut update,
            |(begin, end, _), start| Ok(scan.fuse_span(cells, (begin, end, stride), start, &clamp)),
        );
    } else if FIXED_GRID_COPY && !RING {
        // The microcontrollers with a fixed grid's copy (Cortex-M4F, RISC-V;
        // a rolling window there is scanned by `apply_axis_ring`): the loop
        // as it was before the counted runs, whose line-loop changes (a
        // half-open range, the unsigned on-map test, no `begin > end` test)
        // took the Cortex-M4F script's rig cycle from 37,729 to 42,452
        // instructions (`bash .ci/firmware`).
        for line in first..=last {
            let Some((lo, hi)) = scan.run_range::<false>(line, 0) else {
                continue;
            };
            let (a, b) = if line >= 0 && line < line_len {
                (lo.max(0), hi.min(run_len - 1))
            } else {
                (hi + 1, hi)
            };
            // Off-map parts of the line: counted by their length, not walked.
            // `lo..=hi` lies within `slack` cells of the map, so no sum
            // overflows. Written out here, not by `count_off_map`: with it,
            // the Cortex-M4F script's rig cycle took 38,598 instructions
            // instead of 36,781 (`cd examples/firmware && cargo run
            // --release`).
            if lo < a || hi > b {
                let on_map = if a <= b { b - a + 1 } else { 0 };
                update.off_map += (hi - lo + 1 - on_map) as usize;
            }
            if a > b {
                continue;
            }
            let row = (line as usize).wrapping_mul(line_stride as usize);
            let begin = row.wrapping_add((a as usize).wrapping_mul(run_stride as usize));
            let end = row.wrapping_add((b as usize).wrapping_mul(run_stride as usize));
            let Some(span) = cells.get_mut(begin..=end) else {
                continue;
            };
            // One loop for rows (stride 1) and columns (stride the width): a
            // second copy for rows saves about 1 % of the instructions and costs
            // 0.7–1 KB of flash. The stride is at least 1; max(1) tells the
            // compiler so, which removes step_by's panic on 0.
            update.updated += scan.fuse_run(
                span.iter_mut().step_by((run_stride as usize).max(1)),
                scan.at(line, a),
                &clamp,
            );
        }
    } else {
        // ARMv6-M, where fixed grids share this loop (and a ring-addressed
        // call on the other microcontrollers, which `apply_axis` does not
        // make): the run across the seam resumed in a second visit of its
        // line.
        // A run that crosses a rolling window's ring seam is fused in two
        // visits of its line: the second resumes at run index `resume`, slot 0
        // (one value kept through the run loop: a second pass inside the line,
        // which kept three, took the Cortex-M0 footprint's rig cycle from 500
        // to 540 bytes of stack).
        let mut line = first;
        // i32::MIN: none (global run indices lie within 2^25 of zero).
        let mut resume = i32::MIN;
        while line <= last {
            let Some((lo, hi)) = scan.run_range::<RING>(line, run_lo) else {
                line += 1;
                continue;
            };
            let (a, b) = if line >= line_lo && line < line_end {
                (lo.max(run_lo), hi.min(run_last))
            } else {
                (hi + 1, hi)
            };
            // Off-map parts of the line: counted by their length, not walked
            // (once per line). `lo..=hi` lies within `slack` cells of the map,
            // so no sum overflows.
            if resume == i32::MIN && (lo < a || hi > b) {
                let on_map = if a <= b { b - a + 1 } else { 0 };
                update.off_map += (hi - lo + 1 - on_map) as usize;
            }
            if a > b {
                line += 1;
                continue;
            }
            // On the map: the line and the run's cells are in the map; their
            // slots in the buffer's ring are one addition and a wrap away.
            let pl = if RING {
                wrap_slot(line + line_shift, line_len)
            } else {
                line
            };
            let row = (pl as usize).wrapping_mul(line_stride as usize);
            // Cells a..=b are the slots pa..=pa + (b − a); past the ring's end
            // (only on a rolling map) the rest starts over at slot 0.
            let (a, pa) = if !RING {
                (a, a)
            } else if resume != i32::MIN {
                (resume, 0)
            } else {
                (a, wrap_slot(a + run_shift, run_len))
            };
            let split = RING && pa + (b - a) >= run_len;
            let last_slot = if split { run_len - 1 } else { pa + (b - a) };
            let begin = row.wrapping_add((pa as usize).wrapping_mul(run_stride as usize));
            let end = row.wrapping_add((last_slot as usize).wrapping_mul(run_stride as usize));
            if let Some(span) = cells.get_mut(begin..=end) {
                // One loop for rows (stride 1) and columns (stride the width): a
                // second copy for rows saves about 1 % of the instructions and costs
                // 0.7–1 KB of flash. The stride is at least 1; max(1) tells the
                // compiler so, which removes step_by's panic on 0.
                update.updated += scan.fuse_run(
                    span.iter_mut().step_by((run_stride as usize).max(1)),
                    scan.at(line, a),
                    &clamp,
                );
            }
            if split {
                resume = a + (run_len - pa);
            } else {
                resume = i32::MIN;
                line += 1;
            }
        }
    }
    update
}

/// An axis scan's map frame: the global index of the map's first cell
/// along the runs and the lines (0 on a fixed grid, see `Layout`), the
/// end of the lines and the last run index on the map, and the shift from
/// a global index to its ring slot before the wrap.
struct AxisFrame {
    run_lo: i32,
    line_lo: i32,
    line_end: i32,
    run_last: i32,
    line_shift: i32,
    run_shift: i32,
}

impl AxisFrame {
    #[inline(always)]
    fn new<const RING: bool>(scan: &Scan<'_>, layout: &Layout) -> Self {
        // Runs along x step 1 cell in the buffer; along y, the width (at
        // least 2 on a rolling map, see `RollingGrid`).
        let along_x = scan.run.stride == 1;
        let ((run_lo, line_lo), (run_ring, line_ring)) = if RING {
            (axis_offsets(layout, along_x), ring_offsets(layout, along_x))
        } else {
            ((0, 0), (0, 0))
        };
        Self {
            run_lo,
            line_lo,
            line_end: line_lo + scan.line.len,
            run_last: run_lo + scan.run.len - 1,
            line_shift: line_ring - line_lo,
            run_shift: run_ring - run_lo,
        }
    }
}

/// The axis scan's line loop, one source for the hosts' fuse
/// ([`apply_axis_on`] with [`COUNTED_RUNS`]) and the once-per-cell scan's
/// collection (`onepass`, every target): for each line `first..=last`,
/// its run bounds, the run's off-map cells counted into `update.off_map`
/// (by their length, not walked), and each span of the run that is
/// contiguous in the buffer (two for a run across a rolling map's ring
/// seam) handed to `span` as `((begin, end, count), start)`: the buffer
/// indices of its first and last cells, its number of cells and the
/// coordinates of its first cell; `span` returns the cells it gave
/// evidence, added to `update.updated`. An error of `span` ends the scan.
///
/// With [`COUNTED_RUNS`] (hosts) the lines are a half-open range and a
/// fixed grid's on-map test one unsigned compare. The Cortex-M4F and
/// RISC-V fuse keep their own copy of this loop in [`apply_axis_on`]
/// (inclusive range, range test): this function in its place took the
/// Cortex-M4F script's rig cycle from 36,781 to 39,644 instructions
/// (`cd examples/firmware && cargo run --release`), as the half-open form
/// there had taken it from 37,729 to 42,452 (`bash .ci/firmware`).
#[inline(always)]
pub(super) fn axis_lines<const RING: bool, E>(
    scan: &Scan<'_>,
    layout: &Layout,
    (first, last): (i32, i32),
    update: &mut Update,
    mut span: impl FnMut((usize, usize, usize), (i32, i32)) -> Result<usize, E>,
) -> Result<(), E> {
    let f = AxisFrame::new::<RING>(scan, layout);
    if COUNTED_RUNS {
        // `last` is within `slack` lines of the map (`Scan::new`), far
        // below `i32::MAX`: a half-open range, whose loop is an add and a
        // compare where `first..=last` kept an exhausted flag.
        for line in first..last + 1 {
            axis_line::<RING, E>(scan, &f, line, update, &mut span)?;
        }
    } else {
        for line in first..=last {
            axis_line::<RING, E>(scan, &f, line, update, &mut span)?;
        }
    }
    Ok(())
}

/// One line of [`axis_lines`].
#[inline(always)]
fn axis_line<const RING: bool, E>(
    scan: &Scan<'_>,
    f: &AxisFrame,
    line: i32,
    update: &mut Update,
    span: &mut impl FnMut((usize, usize, usize), (i32, i32)) -> Result<usize, E>,
) -> Result<(), E> {
    let (run_len, line_len) = (scan.run.len, scan.line.len);
    let (run_stride, line_stride) = (scan.run.stride, scan.line.stride);
    let Some((lo, hi)) = scan.run_range::<RING>(line, f.run_lo) else {
        return Ok(());
    };
    // On a fixed grid (`line_lo` 0) the line is on the map when it
    // is below `line_len` as unsigned: one compare.
    let on_map = if RING || !COUNTED_RUNS {
        line >= f.line_lo && line < f.line_end
    } else {
        (line as u32) < (line_len as u32)
    };
    let (a, b) = if !RING && COUNTED_RUNS && on_map && lo >= 0 && hi <= f.run_last {
        // The whole run on the map (`lo <= hi`, see `Scan::run_range`),
        // tested first: no clamp and no off-map count (x86 `rig_cycles`
        // 38,805 → 38,371 instructions per cycle).
        (lo, hi)
    } else {
        let (a, b) = if on_map {
            (lo.max(f.run_lo), hi.min(f.run_last))
        } else {
            (hi + 1, hi)
        };
        if !count_off_map((lo, hi), (a, b), &mut update.off_map) {
            return Ok(());
        }
        (a, b)
    };
    // On the map: the line and the run's cells are in the map; their
    // slots in the buffer's ring are one addition and a wrap away.
    let pl = if RING {
        wrap_slot(line + f.line_shift, line_len)
    } else {
        line
    };
    let row = (pl as usize).wrapping_mul(line_stride as usize);
    let pa = if RING {
        wrap_slot(a + f.run_shift, run_len)
    } else {
        a
    };
    // Cells a..=b are the slots pa..=pa + (b − a); past the ring's end
    // (only on a rolling map) the rest starts over at slot 0, in a
    // second pass of the same loop (one copy of the run loop).
    let (mut at, mut slot) = (a, pa);
    loop {
        let last_slot = if RING {
            (slot + (b - at)).min(run_len - 1)
        } else {
            b
        };
        let begin = row.wrapping_add((slot as usize).wrapping_mul(run_stride as usize));
        let end = row.wrapping_add((last_slot as usize).wrapping_mul(run_stride as usize));
        // `slot <= last_slot`: at least one cell.
        let count = (last_slot - slot + 1) as usize;
        update.updated += span((begin, end, count), scan.at(line, at))?;
        at += last_slot - slot + 1;
        if !RING || at > b {
            return Ok(());
        }
        slot = 0;
    }
}

/// Count the off-map part of run `lo..=hi`, whose cells `a..=b` are on
/// the map (none if `a > b`), into `off` by its length (not walked); and
/// whether any cell is on the map. `lo..=hi` lies within `slack` cells of
/// the map (`Scan::new`), so no sum overflows.
#[inline(always)]
pub(super) fn count_off_map((lo, hi): (i32, i32), (a, b): (i32, i32), off: &mut usize) -> bool {
    if lo < a || hi > b {
        let on_map = if a <= b { b - a + 1 } else { 0 };
        *off += (hi - lo + 1 - on_map) as usize;
    }
    a <= b
}

/// `s mod len` for `s` in `0..2·len`: a ring slot from a global index
/// plus the ring's shift.
#[inline(always)]
fn wrap_slot(s: i32, len: i32) -> i32 {
    if s >= len { s - len } else { s }
}

/// [`apply_lattice`] for `lattice`: one copy for the diagonals and one for
/// the `(2, 1)` directions, whose clips halve ([`Clip::at`]). With one copy
/// and the shift read from the clip, x86 `beam10_45` took 15,663
/// instructions instead of 15,359 and `beam10_30` 17,614 instead of 17,327
/// (measured before `Lattice::halves`, which took them to 15,357 and
/// 17,324).
#[inline(always)]
pub(super) fn apply_on_lattice<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
    lattice: Lattice,
) -> Update {
    if lattice.halves() {
        apply_lattice::<C, true>(pattern, grid, sensor, rotation, reading, lattice)
    } else {
        apply_lattice::<C, false>(pattern, grid, sensor, rotation, reading, lattice)
    }
}

/// [`apply_rotated`] along a lattice direction (see [`Scan::new_lattice`]):
/// the same line loop as [`apply_axis`], with each line's run clipped to
/// the map by [`Scan::clip_at`]. A copy, not a shared generic loop: with one
/// loop for both (a `const` parameter for the clip) the x86 rig cycle,
/// which scans along the axes, took 45,821 instructions instead of 44,140.
#[inline(never)]
pub(super) fn apply_lattice<C: Cell, const KNIGHT: bool>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
    lattice: Lattice,
) -> Update {
    let (mut update, bands) = start(pattern, reading);
    let Some(bands) = bands else {
        return update;
    };
    let layout = *grid.layout();
    let clamp = layout.clamp;
    let (scan, first, last) =
        Scan::new_lattice(pattern, &layout, sensor, rotation, &bands, lattice);
    let (run_stride, line_stride) = (scan.run.stride, scan.line.stride);
    let cells = grid.cells_mut();

    for line in first..=last {
        let Some((lo, hi)) = scan.run_range::<false>(line, 0) else {
            continue;
        };
        // `line` is within `3·slack` lines of the map: no overflow.
        let (ca, cb) = scan.clip_at::<KNIGHT>(line);
        let (a, b) = (lo.max(ca), hi.min(cb));
        if !count_off_map((lo, hi), (a, b), &mut update.off_map) {
            continue;
        }
        // Cells a..=b of the line are on the map, so their indices are in
        // the buffer (the line and the row offset may be negative: they
        // wrap).
        let row =
            (scan.row0 as usize).wrapping_add((line as usize).wrapping_mul(line_stride as usize));
        let begin = row.wrapping_add((a as usize).wrapping_mul(run_stride as usize));
        let end = row.wrapping_add((b as usize).wrapping_mul(run_stride as usize));
        let Some(span) = cells.get_mut(begin..=end) else {
            continue;
        };
        let first_cell = scan.at(line, a);
        update.updated += scan.fuse_run(
            span.iter_mut().step_by((run_stride as usize).max(1)),
            first_cell,
            &clamp,
        );
    }
    update
}
