//! Eq. 6 across frames: fuse a map into another through a rigid transform,
//! at any cell sizes.
//!
//! [`GridViewMut::merge`] and [`GridViewMut::merge_window`] need both maps
//! in one frame, with one cell size and a whole-cell offset. Robots without a
//! shared tracker each map in their own frame (from odometry), often with
//! other cell sizes. [`GridViewMut::merge_transformed`] fuses a *source* map
//! into this (*target*) map given the pose of the source's world frame in the
//! target's world frame, [`Pose`] `(x, y, θ)`: a source world point `s` lies
//! at `R(θ)·s + (x, y)` in the target's world.
//!
//! **Resampling: nearest source cell at each target cell's centre.** Each
//! target cell whose centre falls inside the source map takes the one source
//! cell containing that centre (mapped back into the source's frame), read
//! through the source's clamp (NaN as unknown), and fuses it with Eq. 6,
//! clamped into this map's bounds. It is the rule the paper uses to place a
//! sensor's pattern on the global grid (§3.3, nearest-neighbour
//! interpolation at the global cells' centres), for the same reason: Eq. 6
//! needs one piece of evidence per target cell, and a source cell's value is
//! evidence, not a quantity to average. An average of probabilities would
//! count nothing once and a sum of odds would count the source's readings
//! as many times as there are source cells under a target cell; the nearest
//! cell counts each source reading at most once per target cell it covers.
//! What it costs in accuracy against merging the same readings in one frame
//! (cells on the wrong side of a wall near edges, up to half a source cell
//! of placement error) is measured in `docs/FRAMES.md` and checked by
//! `tests/frames.rs`.
//!
//! **Exactness.** At heading 0 with equal cell sizes and an offset of whole
//! cells, every target centre lies half a cell inside its source cell, so
//! the result is [`GridViewMut::merge_window`]'s bit for bit (tested).
//!
//! **Cost.** Work proportional to the overlap: for each target row crossed by
//! the source's rotated rectangle, the span of columns whose centres fall
//! inside it is solved once (four half-planes), widened by one cell on each
//! side against rounding; each visited cell costs 4 multiplications, 2
//! divisions by the cell size, the index checks and Eq. 6 (one more
//! division). No allocation, a few dozen bytes of stack.

use crate::cell::{Cell, fuse_into};
use crate::grid::{AsGrid, GridViewMut, MAX_COORDINATE_CELLS};
use crate::pose::sincos;
use crate::{Error, Pose};

/// What [`GridViewMut::merge_transformed`] did. 16 bytes on a 64-bit host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Resampled {
    /// Target cells that took a source cell (the overlap, in target cells).
    pub fused: usize,
    /// Target cells visited whose centre fell just outside the source
    /// (the one-cell margin of each row's span): the work beyond the
    /// overlap, at most 2 per row crossed plus the rounding.
    pub missed: usize,
}

impl<C: Cell> GridViewMut<'_, C> {
    /// Fuse `source` into this map with Eq. 6 through the rigid transform
    /// `source_frame`, the pose of the source's world frame in this map's
    /// world frame. Cell sizes may differ; only the overlap is touched (a
    /// source wholly off this map fuses nothing and is not an error). See
    /// the [module docs](crate::transform) for the resampling and its cost.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN or infinite transform,
    /// [`Error::CoordinateOutOfRange`] for a translation farther than
    /// [`MAX_COORDINATE_CELLS`] of this map's cells from zero,
    /// [`Error::GeometryMismatch`] if either map is unplaced
    /// ([`Grid::unplaced`](crate::Grid::unplaced)). This map is unchanged
    /// on error.
    ///
    /// # Examples
    /// ```
    /// use cpm::{Clamp, Geometry, Grid, GridView, Pose};
    /// // A robot's 20 cm map, in its own frame: one occupied cell.
    /// let mut cells = [0.5f32; 16];
    /// cells[5] = 0.9; // cell (1, 1): [0.2, 0.4) × [0.2, 0.4)
    /// let robot = GridView::from_slice(&cells, 4, 4, Geometry::new(0.2, 0.0, 0.0)?, Clamp::PAPER)?;
    /// // The team's 10 cm map; the robot's frame is turned by 90° and
    /// // lies at (1, 0) in the team's frame.
    /// let mut team: Grid<16, 16> = Grid::new(Geometry::new(0.1, 0.0, 0.0)?);
    /// let frame = Pose::new(1.0, 0.0, core::f32::consts::FRAC_PI_2);
    /// let done = team.view_mut().merge_transformed(&robot, frame)?;
    /// assert_eq!(done.fused, 64); // 0.8 m × 0.8 m of 10 cm cells
    /// // (0.3, 0.3) in the robot's frame is (1 − 0.3, 0.3) in the team's.
    /// assert_eq!(team.probability_at(0.65, 0.25), Some(0.9));
    /// assert_eq!(team.probability_at(0.75, 0.25), Some(0.9));
    /// assert_eq!(team.probability_at(0.85, 0.25), Some(0.5));
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn merge_transformed<C2: Cell, G: AsGrid<C2> + ?Sized>(
        &mut self,
        source: &G,
        source_frame: Pose,
    ) -> Result<Resampled, Error> {
        let source = source.as_grid();
        let target = *self.layout();
        let theirs = *source.layout();
        if !source_frame.is_finite() {
            return Err(Error::NonFinite);
        }
        let (tg, sg) = (target.geometry, theirs.geometry);
        if target.clamp.is_none()
            || theirs.clamp.is_none()
            || tg.cell_size() <= 0.0
            || sg.cell_size() <= 0.0
        {
            return Err(Error::GeometryMismatch);
        }
        let reach = MAX_COORDINATE_CELLS * tg.cell_size();
        if source_frame.x.abs() > reach || source_frame.y.abs() > reach {
            return Err(Error::CoordinateOutOfRange);
        }
        // Exactly (0, 1) at heading 0, so that the axis-aligned case is
        // merge_window's arithmetic.
        let (s, c) = sincos(source_frame.theta);
        let (tcs, scs) = (tg.cell_size(), sg.cell_size());
        let (sw, sh) = (theirs.width, theirs.height);
        let (sw_m, sh_m) = (sw as f32 * scs, sh as f32 * scs);
        // The source rectangle in this map's world, as a bounding box of
        // its four corners, then in this map's cell rows.
        let corner = |u: f32, v: f32| {
            let (px, py) = (sg.origin_x() + u, sg.origin_y() + v);
            (
                c * px - s * py + source_frame.x,
                s * px + c * py + source_frame.y,
            )
        };
        let corners = [
            corner(0.0, 0.0),
            corner(sw_m, 0.0),
            corner(0.0, sh_m),
            corner(sw_m, sh_m),
        ];
        let (mut y_lo, mut y_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for &(_, y) in &corners {
            y_lo = y_lo.min(y);
            y_hi = y_hi.max(y);
        }
        let (tw, th) = (target.width, target.height);
        let rows = span(
            (y_lo - tg.origin_y()) / tcs,
            (y_hi - tg.origin_y()) / tcs,
            th,
        );
        // A target point (x, y) in the source's cell units:
        // u = (c·(x − tx) + s·(y − ty) − sox) / scs,
        // v = (−s·(x − tx) + c·(y − ty) − soy) / scs.
        let (tx, ty) = (source_frame.x, source_frame.y);
        let clamp = target.clamp;
        let cells = self.cells_mut();
        let mut done = Resampled::default();
        for iy in rows.0..rows.1 {
            let y = tg.origin_y() + (iy as f32 + 0.5) * tcs;
            let dy = y - ty;
            // Columns whose centres can map inside the source, from
            // 0 <= u·scs < sw_m and 0 <= v·scs < sh_m, each linear in x.
            let mut lo = f32::NEG_INFINITY;
            let mut hi = f32::INFINITY;
            let mut empty = false;
            // u·scs + sox = c·(x − tx) + s·dy, v·scs + soy = −s·(x − tx) + c·dy.
            for (slope, offset, start, len) in [
                (c, s * dy, sg.origin_x(), sw_m),
                (-s, c * dy, sg.origin_y(), sh_m),
            ] {
                // start <= slope·dx + offset < start + len
                let (a, b) = (start - offset, start + len - offset);
                if slope == 0.0 {
                    if !(a <= 0.0 && 0.0 < b) {
                        empty = true;
                    }
                } else {
                    let (p, q) = (a / slope, b / slope);
                    lo = lo.max(p.min(q));
                    hi = hi.min(p.max(q));
                }
            }
            if empty
                || lo
                    .partial_cmp(&hi)
                    .is_none_or(|o| o == core::cmp::Ordering::Greater)
            {
                continue;
            }
            let to_col = |dx: f32| (dx + tx - tg.origin_x()) / tcs - 0.5;
            let cols = span(to_col(lo), to_col(hi) + 1.0, tw);
            let row = iy * tw;
            for ix in cols.0..cols.1 {
                let x = tg.origin_x() + (ix as f32 + 0.5) * tcs;
                let dx = x - tx;
                let fu = (c * dx + s * dy - sg.origin_x()) / scs;
                let fv = (c * dy - s * dx - sg.origin_y()) / scs;
                // NaN fails every comparison; the upper test keeps the
                // casts exact.
                let inside = fu >= 0.0 && fv >= 0.0 && fu < sw as f32 && fv < sh as f32;
                let (ux, uy) = (fu as usize, fv as usize);
                let q = if inside && ux < sw && uy < sh {
                    source.cells().get(uy * sw + ux).copied()
                } else {
                    None
                };
                match (q, cells.get_mut(row + ix)) {
                    (Some(q), Some(cell)) => {
                        fuse_into(cell, theirs.read(q), &clamp);
                        done.fused += 1;
                    }
                    _ => done.missed += 1,
                }
            }
        }
        Ok(done)
    }
}

/// The index range `[lo, hi)` of cells `0..n` covering the real interval
/// `[a, b]` of cell coordinates, widened by one cell on each side (against
/// the rounding of the transform), empty for NaN.
fn span(a: f32, b: f32, n: usize) -> (usize, usize) {
    let nf = n as f32;
    let lo = libm::floorf(a) - 1.0;
    let hi = libm::floorf(b) + 2.0;
    // NaN fails the comparisons and gives an empty range.
    if !(lo < nf && hi > 0.0) {
        return (0, 0);
    }
    let lo = if lo > 0.0 { lo as usize } else { 0 };
    let hi = if hi < nf { hi as usize } else { n };
    (lo.min(n), hi.min(n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Clamp, Geometry, GridView};

    /// A deterministic map with every kind of value (a xorshift stream).
    fn noisy(cells: &mut [f32], mut seed: u32) {
        for c in cells.iter_mut() {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            *c = match seed % 5 {
                0 => 0.5,
                1 => Clamp::PAPER.lower(),
                2 => Clamp::PAPER.upper(),
                _ => (seed >> 8) as f32 / (1u32 << 24) as f32,
            };
        }
    }

    /// Heading 0, equal cells, whole-cell offsets: merge_window's bits, for
    /// several cell sizes, origins and offsets (including the far corner).
    #[test]
    fn axis_aligned_is_merge_window_bit_for_bit() {
        for (k, &(cs, ox, oy)) in [
            (0.1f32, 0.0f32, 0.0f32),
            (0.05, -3.2, 1.7),
            (0.3, 12.9, -40.1),
        ]
        .iter()
        .enumerate()
        {
            let tg = Geometry::new(cs, ox, oy).unwrap();
            let mut small = [0.5f32; 7 * 5];
            noisy(&mut small, 7 + k as u32);
            for &(dx, dy) in &[(0usize, 0usize), (3, 2), (13, 15), (6, 11)] {
                let mut a = [0.5f32; 20 * 20];
                noisy(&mut a, 99 + k as u32);
                let mut b = a;
                // The window in its own frame at the origin; its frame lies
                // at the target cell (dx, dy)'s corner.
                let sg = Geometry::new(cs, 0.0, 0.0).unwrap();
                let w = GridView::from_slice(&small, 7, 5, sg, Clamp::PAPER).unwrap();
                let frame = Pose::new(ox + dx as f32 * cs, oy + dy as f32 * cs, 0.0);
                let mut ma = GridViewMut::from_slice(&mut a, 20, 20, tg, Clamp::PAPER).unwrap();
                ma.merge_window(&w, dx, dy).unwrap();
                let mut mb = GridViewMut::from_slice(&mut b, 20, 20, tg, Clamp::PAPER).unwrap();
                let r = mb.merge_transformed(&w, frame).unwrap();
                assert_eq!(r.fused, 35, "{cs} {dx} {dy}");
                for (i, (p, q)) in a.iter().zip(&b).enumerate() {
                    assert_eq!(p.to_bits(), q.to_bits(), "{cs} ({dx}, {dy}) cell {i}");
                }
            }
        }
    }

    /// A 90° turn and a coarser source: every target cell under the
    /// rotated source takes the source cell it lies in, exactly.
    #[test]
    fn quarter_turn_and_coarser_cells_land_where_they_should() {
        let sg = Geometry::new(0.2, 0.0, 0.0).unwrap();
        let mut src = [0.5f32; 3 * 2];
        for (i, c) in src.iter_mut().enumerate() {
            *c = 0.1 + 0.1 * i as f32;
        }
        let s = GridView::from_slice(&src, 3, 2, sg, Clamp::PAPER).unwrap();
        let tg = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut t = [0.5f32; 10 * 10];
        let mut map = GridViewMut::from_slice(&mut t, 10, 10, tg, Clamp::PAPER).unwrap();
        // Source (u, v) -> target (0.5 − v, u + 0.2).
        let frame = Pose::new(0.5, 0.2, core::f32::consts::FRAC_PI_2);
        let r = map.merge_transformed(&s, frame).unwrap();
        assert_eq!(r.fused, 24);
        let v = map.view();
        for iy in 0..10 {
            for ix in 0..10 {
                let (x, y) = v.cell_center(ix, iy).unwrap();
                let (u, w) = (y - 0.2, 0.5 - x);
                let want = if (0.0..0.6).contains(&u) && (0.0..0.4).contains(&w) {
                    src[(w / 0.2) as usize * 3 + (u / 0.2) as usize]
                } else {
                    0.5
                };
                assert_eq!(v.probability(ix, iy), Some(want), "({ix}, {iy})");
            }
        }
    }

    /// Work proportional to the overlap: at 45°, the cells visited are the
    /// rotated square's area plus a margin of a few cells per row, not its
    /// bounding box (twice the area).
    #[test]
    fn work_follows_the_overlap() {
        let sg = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let src = [0.7f32; 40 * 40];
        let s = GridView::from_slice(&src, 40, 40, sg, Clamp::PAPER).unwrap();
        let tg = Geometry::new(0.1, -5.0, -5.0).unwrap();
        let mut t = [0.5f32; 100 * 100];
        let mut map = GridViewMut::from_slice(&mut t, 100, 100, tg, Clamp::PAPER).unwrap();
        let r = map
            .merge_transformed(&s, Pose::new(0.0, 0.0, core::f32::consts::FRAC_PI_4))
            .unwrap();
        // 1,600 source cells of the same size: about 1,600 target centres.
        assert!((1_540..=1_660).contains(&r.fused), "{r:?}");
        let rows = 4 * 40 * 71 / 100 + 3; // 2·40·cos 45° + margin
        assert!(r.missed <= 3 * rows, "{r:?}");
        // Nothing outside the overlap changed.
        let changed = t.iter().filter(|&&p| p != 0.5).count();
        assert_eq!(changed, r.fused);
        // Off the map: nothing visited, nothing changed.
        let mut map = GridViewMut::from_slice(&mut t, 100, 100, tg, Clamp::PAPER).unwrap();
        let r = map
            .merge_transformed(&s, Pose::new(50.0, 0.0, 1.0))
            .unwrap();
        assert_eq!(r, Resampled::default());
    }

    #[test]
    fn bad_transforms_change_nothing() {
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let src = [0.9f32; 4];
        let s = GridView::from_slice(&src, 2, 2, g, Clamp::PAPER).unwrap();
        let mut t = [0.5f32; 4];
        let mut map = GridViewMut::from_slice(&mut t, 2, 2, g, Clamp::PAPER).unwrap();
        for (pose, e) in [
            (Pose::new(f32::NAN, 0.0, 0.0), Error::NonFinite),
            (Pose::new(0.0, 0.0, f32::INFINITY), Error::NonFinite),
            (Pose::new(1e6, 0.0, 0.0), Error::CoordinateOutOfRange),
        ] {
            assert_eq!(map.merge_transformed(&s, pose), Err(e));
        }
        let unplaced: crate::Grid<2, 2> = crate::Grid::unplaced();
        assert_eq!(
            map.merge_transformed(&unplaced, Pose::new(0.0, 0.0, 0.0)),
            Err(Error::GeometryMismatch)
        );
        assert!(t.iter().all(|&p| p == 0.5));
    }

    #[test]
    fn span_clips_and_refuses_nan() {
        assert_eq!(span(2.3, 4.1, 10), (1, 6));
        assert_eq!(span(-5.0, 40.0, 10), (0, 10));
        assert_eq!(span(20.0, 40.0, 10), (0, 0));
        assert_eq!(span(f32::NAN, 4.0, 10), (0, 0));
        assert_eq!(span(-9.0, -3.0, 10), (0, 0));
    }
}
