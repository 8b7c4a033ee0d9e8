//! The rolling window's axis scan (see [`crate::rolling`]) on hosts,
//! ARMv7-M and RISC-V ([`FIXED_GRID_COPY`]): the ring wraps at most once
//! per axis, so the window is at most 2 × 2 rectangles, each contiguous in
//! the buffer. A reading whose lines lie in one rectangle walks each line
//! as the fixed grid does, at the rectangle's base ([`rect_pass`]); any
//! other takes the general loop ([`ring_passes`]). Both walk the same cells
//! in the same order as the fixed grid's loop on the window's global
//! indices, so the same bits. The Cortex-M0 keeps the ring arithmetic in
//! the fixed grid's line loop (`apply_axis_on::<C, true>`, for flash).

use super::*;

/// The axis scan of a rolling window on hosts and ARMv7-M
/// ([`FIXED_GRID_COPY`]): with `RECT`, by [`rect_pass`] where the scan's
/// lines lie in one rectangle of the window, and [`ring_passes`]
/// elsewhere; without (the tests' reference), by [`ring_passes`]
/// everywhere. `rect_pass` took x86 `rolling10` from 45,425 to 41,480
/// instructions per cycle, and [`ring_run`] (one source for both loops'
/// lines that leave a rectangle) to 41,379, and this room of its own
/// (codegen only) to 41,363 (`scripts/icount cpm --cases rolling10`): the
/// per-line clamps, off-window count and seam test go, and its run loop
/// keeps fewer values on the stack. A function of its own, not a branch
/// of [`apply_axis_on`]: in there, it took the fixed grid's copy to 46,196
/// x86 instructions per `rig_cycles` cycle instead of 44,125 (the same
/// source for that copy, compiled otherwise).
pub(super) fn apply_axis_ring<C: Cell, const RECT: bool>(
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
    let (scan, first, last) = Scan::new::<true>(pattern, &layout, sensor, rotation, &bands);
    let along_x = scan.run.stride == 1;
    let offsets = (
        axis_offsets(&layout, along_x),
        ring_offsets(&layout, along_x),
    );
    let rect = if RECT {
        Rect::of(&scan, (first, last), offsets)
    } else {
        None
    };
    if let Some(rect) = rect {
        rect_pass(
            &scan,
            grid.cells_mut(),
            &clamp,
            (first, last),
            offsets,
            rect,
            &mut update,
        );
    } else {
        ring_passes(
            &scan,
            grid.cells_mut(),
            &clamp,
            (first, last),
            offsets,
            &mut update,
        );
    }
    update
}

/// One of a rolling window's (at most four) rectangles that are each
/// contiguous in the buffer (see [`ring_passes`]): the global run indices
/// `run.0..=run.1` of every line of the scan lie in it, and a cell's
/// buffer index is `base + line·line_stride + run·run_stride`.
#[derive(Clone, Copy)]
pub(super) struct Rect {
    pub(super) run: (i32, i32),
    base: usize,
}

impl Rect {
    /// The rectangle that holds all of the scan's lines `first..=last` and
    /// the sensor's run index, if one does (else `None`: the scan takes
    /// [`ring_passes`]). Whether a line's run lies in it too is for
    /// [`rect_pass`] to test, line by line.
    #[inline(always)]
    pub(super) fn of(
        scan: &Scan<'_>,
        (first, last): (i32, i32),
        ((run_lo, line_lo), (run_ring, line_ring)): ((i32, i32), (i32, i32)),
    ) -> Option<Rect> {
        let (run_len, line_len) = (scan.run.len, scan.line.len);
        let (run_last, line_last) = (run_lo + run_len - 1, line_lo + line_len - 1);
        // The seams and shifts of `ring_passes`.
        let (run_seam, line_seam) = (run_last + 1 - run_ring, line_last + 1 - line_ring);
        let (run_shift, line_shift) = (run_ring - run_lo, line_ring - line_lo);
        let ls = if first >= line_lo && last < line_seam {
            line_shift
        } else if first >= line_seam && last <= line_last {
            line_shift - line_len
        } else {
            return None;
        };
        let at = scan.run.at_sensor;
        let (run, rs) = if at >= run_lo && at < run_seam {
            ((run_lo, run_seam - 1), run_shift)
        } else if at >= run_seam && at <= run_last {
            ((run_seam, run_last), run_shift - run_len)
        } else {
            return None;
        };
        let base = (ls as usize)
            .wrapping_mul(scan.line.stride as usize)
            .wrapping_add((rs as usize).wrapping_mul(scan.run.stride as usize));
        Some(Rect { run, base })
    }
}

/// [`ring_passes`] for a scan whose lines lie in one rectangle of the
/// window ([`Rect::of`]): a line whose run lies in the rectangle too (all
/// of them, unless the cone reaches past the window or across the run
/// axis's seam) is one span at `base` plus the fixed grid's index, with no
/// clamp, no off-window count and no seam test; any other line takes
/// [`ring_line`]. The same cells in the same order, so the same bits.
#[inline(always)]
fn rect_pass<C: Cell>(
    scan: &Scan<'_>,
    cells: &mut [C],
    clamp: &Clamp,
    (first, last): (i32, i32),
    offsets: ((i32, i32), (i32, i32)),
    rect: Rect,
    update: &mut Update,
) {
    let run_lo = (offsets.0).0;
    let (line_stride, run_stride) = (scan.line.stride as usize, scan.run.stride as usize);
    // Half-open, as the fixed grid's line loop (`last` is within `slack`
    // lines of the window, far below `i32::MAX`).
    for line in first..last + 1 {
        let Some((lo, hi)) = scan.run_range::<true>(line, run_lo) else {
            continue;
        };
        if lo >= rect.run.0 && hi <= rect.run.1 {
            let row = rect
                .base
                .wrapping_add((line as usize).wrapping_mul(line_stride));
            let begin = row.wrapping_add((lo as usize).wrapping_mul(run_stride));
            let end = row.wrapping_add((hi as usize).wrapping_mul(run_stride));
            update.updated += scan.fuse_span(
                cells,
                (begin, end, scan.run.stride as u32),
                scan.at(line, lo),
                clamp,
            );
        } else {
            ring_line(scan, cells, clamp, line, offsets, update);
        }
    }
}

/// One line of [`ring_passes`], for [`rect_pass`]'s lines that leave its
/// rectangle: off the window, counted; on it, a span on each side of the
/// run axis's seam.
#[inline(never)]
fn ring_line<C: Cell>(
    scan: &Scan<'_>,
    cells: &mut [C],
    clamp: &Clamp,
    line: i32,
    ((run_lo, line_lo), (run_ring, line_ring)): ((i32, i32), (i32, i32)),
    update: &mut Update,
) {
    let Some((lo, hi)) = scan.run_range::<true>(line, run_lo) else {
        return;
    };
    let line_len = scan.line.len;
    let line_last = line_lo + line_len - 1;
    let mut off = 0usize;
    if line >= line_lo && line <= line_last {
        let seam = RunSeam::new(run_lo, run_ring, scan.run.len);
        // The line's slot before or from the line axis's seam.
        let line_shift = line_ring - line_lo;
        let ls = if line <= line_last - line_ring {
            line_shift
        } else {
            line_shift - line_len
        };
        let row = (line.wrapping_add(ls) as usize).wrapping_mul(scan.line.stride as usize);
        update.updated += ring_run(scan, cells, clamp, (line, row), (lo, hi), &seam, &mut off);
    } else {
        // `lo..=hi` lies within `slack` cells of the window.
        off = (hi - lo + 1) as usize;
    }
    update.off_map = update.off_map.wrapping_add(off);
}

/// A rolling window's axis scan (see [`crate::rolling`]): the ring wraps
/// at most once on each axis, so the window is at most four rectangles
/// (2 × 2), each contiguous in the buffer (slot = global index + a
/// constant). The lines are taken in at most two bands, each with its own
/// row base (no ring arithmetic per line); within a line, the run is cut
/// at the run axis's seam, one compare, and only a run across it pays a
/// second span. Each line's run bounds are formed once. The lines off the
/// window are counted, not walked. The same cells in the same order as the
/// fixed grid's loop on the window's global indices, so the same bits.
#[inline(always)]
fn ring_passes<C: Cell>(
    scan: &Scan<'_>,
    cells: &mut [C],
    clamp: &Clamp,
    (first, last): (i32, i32),
    ((run_lo, line_lo), (run_ring, line_ring)): ((i32, i32), (i32, i32)),
    update: &mut Update,
) {
    let (run_len, line_len) = (scan.run.len, scan.line.len);
    let line_stride = scan.line.stride;
    let line_last = line_lo + line_len - 1;
    // Lines off the window: counted by the length of their runs. `lo..=hi`
    // lies within `slack` cells of the window, so no sum overflows.
    let mut off = 0usize;
    for (la, lb) in [
        (first, last.min(line_lo - 1)),
        (first.max(line_last + 1), last),
    ] {
        let mut line = la;
        while line <= lb {
            if let Some((lo, hi)) = scan.run_range::<true>(line, run_lo) {
                off += (hi - lo + 1) as usize;
            }
            line += 1;
        }
    }
    // The seams: the first global index whose slot wraps to 0 (past the
    // window's end if the ring is not turned on that axis), and the shift
    // from a global index to its slot before and after the seam.
    let line_seam = line_last + 1 - line_ring;
    let line_shift = line_ring - line_lo;
    let seam = RunSeam::new(run_lo, run_ring, run_len);
    let bands = [
        (first.max(line_lo), last.min(line_seam - 1), line_shift),
        (
            first.max(line_seam),
            last.min(line_last),
            line_shift - line_len,
        ),
    ];
    for (la, lb, ls) in bands {
        let base = (ls as usize).wrapping_mul(line_stride as usize);
        // Half-open, as the fixed grid's line loop (`lb` is at most a line
        // of the window, far below `i32::MAX`).
        for line in la..lb + 1 {
            let Some(run) = scan.run_range::<true>(line, run_lo) else {
                continue;
            };
            let row = base.wrapping_add((line as usize).wrapping_mul(line_stride as usize));
            update.updated += ring_run(scan, cells, clamp, (line, row), run, &seam, &mut off);
        }
    }
    update.off_map = update.off_map.wrapping_add(off);
}

/// A rolling window's run axis: the window's global run indices
/// `run_lo..=run_last`, the seam (the first index whose slot wraps to 0)
/// and the shift from a global run index to its slot before and from the
/// seam (see [`ring_passes`]).
struct RunSeam {
    run_lo: i32,
    run_last: i32,
    run_seam: i32,
    rs: (i32, i32),
}

impl RunSeam {
    /// The run axis of `run_len` cells whose first cell is global index
    /// `run_lo` at ring slot `run_ring`: one derivation for
    /// [`ring_passes`] and [`ring_line`]. ([`Rect::of`] derives the same
    /// values for both axes itself: taking them from here there, with a
    /// line-axis twin of this type, took x86 `rolling10` from 40,195 to
    /// 41,167 instructions per cycle through the codegen of the whole
    /// rolling scan.)
    #[inline(always)]
    fn new(run_lo: i32, run_ring: i32, run_len: i32) -> Self {
        let run_last = run_lo + run_len - 1;
        let run_shift = run_ring - run_lo;
        Self {
            run_lo,
            run_last,
            run_seam: run_last + 1 - run_ring,
            rs: (run_shift, run_shift - run_len),
        }
    }
}

/// The run `lo..=hi` (global run indices) of line `line` of a rolling
/// window, whose row starts at buffer index `row`: its cells off the
/// window counted into `off`, those on it fused in one span, or two for a
/// run across the seam (the span before the seam and the rest); the cells
/// given evidence. One source for [`ring_passes`] and [`ring_line`].
#[inline(always)]
fn ring_run<C: Cell>(
    scan: &Scan<'_>,
    cells: &mut [C],
    clamp: &Clamp,
    (line, row): (i32, usize),
    (lo, hi): (i32, i32),
    seam: &RunSeam,
    off: &mut usize,
) -> usize {
    let (a, b) = (lo.max(seam.run_lo), hi.min(seam.run_last));
    if !count_off_map((lo, hi), (a, b), off) {
        return 0;
    }
    let (run_seam, (rs_lo, rs_hi)) = (seam.run_seam, seam.rs);
    if a >= run_seam || b < run_seam {
        let rs = if a < run_seam { rs_lo } else { rs_hi };
        ring_span(scan, cells, clamp, (line, row), (a, b), rs)
    } else {
        ring_span(scan, cells, clamp, (line, row), (a, run_seam - 1), rs_lo)
            + ring_span(scan, cells, clamp, (line, row), (run_seam, b), rs_hi)
    }
}

/// Fuse cells `a..=b` of line `line` of a rolling window, whose row
/// starts at buffer index `row` and whose run slots are the global run
/// indices plus `rs` (see [`ring_passes`]).
#[inline(always)]
fn ring_span<C: Cell>(
    scan: &Scan<'_>,
    cells: &mut [C],
    clamp: &Clamp,
    (line, row): (i32, usize),
    (a, b): (i32, i32),
    rs: i32,
) -> usize {
    let run_stride = scan.run.stride as usize;
    let begin = row.wrapping_add((a.wrapping_add(rs) as usize).wrapping_mul(run_stride));
    let end = row.wrapping_add((b.wrapping_add(rs) as usize).wrapping_mul(run_stride));
    // `Scan::fuse_span`, as the fixed grid's runs: a counted index where
    // `COUNTED_RUNS`, the span's `step_by` elsewhere; a span past the
    // buffer (never, for cells on the window) or empty fuses nothing.
    scan.fuse_span(
        cells,
        (begin, end, scan.run.stride as u32),
        scan.at(line, a),
        clamp,
    )
}

/// The rolling window's loop ([`apply_axis_ring`]) against the ring
/// arithmetic in the line loop it replaced on hosts
/// (`apply_axis_on::<C, true>`, still the Cortex-M0's): the same
/// [`Update`] (cells given evidence and off-map counts) and the same bits,
/// on windows at many offsets and ring turns, for sensors inside, near and
/// beyond the window's edges.
#[cfg(all(test, feature = "rolling"))]
#[test]
fn ring_loop_matches_the_seam_split_loop() {
    use crate::{FieldOfView, Geometry, Pattern, RollingGrid};
    extern crate std;
    use std::boxed::Box;
    let fovs = [
        FieldOfView::POLAROID_6500,
        FieldOfView::new(3.0, 1.0f32.to_radians(), 0.0).unwrap(),
        FieldOfView::new(1.0, core::f32::consts::PI, 0.0).unwrap(),
    ];
    let cs = 0.1f32;
    let geo = Geometry::new(cs, -0.3, 0.2).unwrap();
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move |n: u64| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s % n
    };
    // Readings that fused cells, that counted off-map cells, and windows
    // whose ring was turned on both axes.
    let (mut fused, mut off, mut turned) = (0, 0, 0);
    for fov in fovs {
        let p: Box<Pattern<8000>> = Box::new(Pattern::new(&fov, cs, 1).unwrap());
        let pr = p.pattern_ref();
        for _ in 0..40 {
            let mut a: Box<RollingGrid<48, 40, f32>> = Box::new(RollingGrid::new(geo));
            let mut b: Box<RollingGrid<48, 40, f32>> = Box::new(RollingGrid::new(geo));
            let start = (next(400) as i32 - 200, next(400) as i32 - 200);
            let shift = (next(96) as i32 - 48, next(80) as i32 - 40);
            let end = (start.0 + shift.0, start.1 + shift.1);
            for g in [&mut a, &mut b] {
                g.move_window(start.0, start.1, |_, _, _| {}).unwrap();
                g.move_window(end.0, end.1, |_, _, _| {}).unwrap();
            }
            if shift.0 % 48 != 0 && shift.1 % 40 != 0 {
                turned += 1;
            }
            for _ in 0..12 {
                // Sensor within about a quarter window beyond each edge.
                let fx = next(72) as f32 - 12.0;
                let fy = next(60) as f32 - 10.0;
                let sensor = Pose::new(
                    -0.3 + cs * (end.0 as f32 + fx + 0.37),
                    0.2 + cs * (end.1 as f32 + fy + 0.61),
                    next(6283) as f32 * 1e-3,
                );
                let range = fov.max_range() * next(130) as f32 / 100.0;
                let reading = Reading::new(range, &pr.meta.fov).unwrap();
                let rotation = sincos(sensor.theta);
                let ua = apply_axis_ring::<f32, true>(
                    &pr,
                    &mut a.view_mut(),
                    &sensor,
                    rotation,
                    reading,
                );
                let ub =
                    apply_axis_on::<f32, true>(&pr, &mut b.view_mut(), &sensor, rotation, reading);
                assert_eq!(ua, ub, "{sensor:?} range {range} window {end:?}");
                fused += usize::from(ua.updated > 0);
                off += usize::from(ua.off_map > 0);
            }
            let (va, vb) = (a.view(), b.view());
            for ((x, y, pa), (_, _, pb)) in va.iter().zip(vb.iter()) {
                assert_eq!(pa.to_bits(), pb.to_bits(), "cell ({x}, {y})");
            }
        }
    }
    assert!(
        fused > 600 && off > 200 && turned > 60,
        "{fused} {off} {turned}"
    );
}
