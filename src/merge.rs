//! Merging maps of different robots (Eq. 6).
//!
//! Eq. 6 is Eq. 5 applied to two maps, cell by cell: with `p` this map's
//! cell and `q` the other map's cell *as the other map reads it* (held in the
//! other map's clamp, NaN as unknown), `p' = p·q / (p·q + (1 − p)(1 − q))`,
//! clamped into this map's bounds. Unknown (`0.5`) is the identity, exactly.
//! The merge is commutative exactly (the formula is symmetric in `p` and `q`
//! and f32 multiplication commutes) and associative to f32 rounding (a few
//! units in the last place of `p` and `1 − p`, see [`crate::bayes`]); at
//! the bounds, clamping after each merge makes the order matter (a cell
//! saturated by one robot is pulled back by the next), exactly as with
//! clamped Eq. 5 updates.
//!
//! Cost: Eq. 5 (one division) and a clamp per cell of the smaller grid
//! (`W·H` for a full merge).
//!
//! Each merge counts the other map's evidence once more: merging the same
//! robot map twice counts its readings twice. A team that exchanges maps
//! repeatedly must merge only what is new (see the README).

use crate::Error;
use crate::cell::{Cell, fuse_into};
use crate::grid::{AsGrid, GridViewMut};

impl<C: Cell> GridViewMut<'_, C> {
    /// Fuse `other` into this map with Eq. 6. Both must have the same width,
    /// height, cell size and origin (their clamps may differ: `other` is read
    /// through its own). The result is clamped to this map's bounds.
    ///
    /// # Errors
    /// [`Error::GeometryMismatch`] if the grids differ; this map is unchanged.
    ///
    /// # Examples
    /// ```
    /// use cpm::{Geometry, Grid};
    /// let g = Geometry::new(0.1, 0.0, 0.0)?;
    /// let mut team: Grid<8, 8> = Grid::new(g);
    /// let robot: Grid<8, 8> = Grid::new(g);
    /// team.merge(&robot)?; // unknown is the identity
    /// assert_eq!(team.probability(2, 2), Some(0.5));
    /// let other: Grid<8, 4> = Grid::new(g);
    /// assert!(team.merge(&other).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn merge<C2: Cell, G: AsGrid<C2> + ?Sized>(&mut self, other: &G) -> Result<(), Error> {
        let other = other.as_grid();
        if !self.same_layout(&other) {
            return Err(Error::GeometryMismatch);
        }
        let clamp = self.layout().clamp;
        let theirs = *other.layout();
        for (cell, &q) in self.cells_mut().iter_mut().zip(other.cells()) {
            fuse_into(cell, theirs.read(q), &clamp);
        }
        Ok(())
    }

    /// Fuse a smaller `window` (a robot's local map) into this map with its
    /// cell `(0, 0)` on this map's cell `(offset_x, offset_y)`. The cell
    /// sizes must match; the window must lie wholly inside this map.
    ///
    /// # Errors
    /// [`Error::CellSizeMismatch`] for different cell sizes,
    /// [`Error::WindowOffMap`] if the window does not fit at that offset.
    /// This map is unchanged on error.
    ///
    /// # Examples
    /// ```
    /// use cpm::{Geometry, Grid};
    /// let g = Geometry::new(0.1, 0.0, 0.0)?;
    /// let mut team: Grid<16, 16> = Grid::new(g);
    /// let local: Grid<4, 4> = Grid::new(g);
    /// assert!(team.merge_window(&local, 12, 0).is_ok());
    /// assert!(team.merge_window(&local, 13, 0).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn merge_window<C2: Cell, G: AsGrid<C2> + ?Sized>(
        &mut self,
        window: &G,
        offset_x: usize,
        offset_y: usize,
    ) -> Result<(), Error> {
        let window = window.as_grid();
        let layout = *self.layout();
        if window.geometry().cell_size() != layout.geometry.cell_size() {
            return Err(Error::CellSizeMismatch);
        }
        let fits = |offset: usize, len: usize, room: usize| {
            offset.checked_add(len).is_some_and(|end| end <= room)
        };
        if !fits(offset_x, window.width(), layout.width)
            || !fits(offset_y, window.height(), layout.height)
        {
            return Err(Error::WindowOffMap);
        }
        let clamp = layout.clamp;
        let theirs = *window.layout();
        let src = window.cells();
        let cells = self.cells_mut();
        if layout.is_fixed() && theirs.is_fixed() {
            for (wy, src) in src.chunks_exact(window.width()).enumerate() {
                let start = (offset_y + wy) * layout.width + offset_x;
                if let Some(dst) = cells.get_mut(start..start + src.len()) {
                    for (cell, &q) in dst.iter_mut().zip(src) {
                        fuse_into(cell, theirs.read(q), &clamp);
                    }
                }
            }
            return Ok(());
        }
        // A ring-addressed map on either side (a rolling window): cell by
        // cell through the layouts' indices, in the views' order.
        for wy in 0..theirs.height {
            for wx in 0..theirs.width {
                let q = theirs.index(wx, wy).and_then(|i| src.get(i));
                let to = layout.index(offset_x + wx, offset_y + wy);
                if let (Some(&q), Some(cell)) = (q, to.and_then(|i| cells.get_mut(i))) {
                    fuse_into(cell, theirs.read(q), &clamp);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::{Clamp, Error, Geometry, GridViewMut};

    fn geo() -> Geometry {
        Geometry::new(0.1, 0.0, 0.0).unwrap()
    }

    /// Eq. 6 cell by cell: (robot 1, robot 2, merged).
    #[test]
    fn eq6_table() {
        let table: [(f32, f32, f32); 6] = [
            (0.5, 0.5, 0.5),
            (0.5, 0.8, 0.8),
            (0.75, 0.75, 0.9),
            (0.75, 0.25, 0.5),
            (0.9, 0.1, 0.5),
            (0.2, 0.2, 1.0 / 17.0), // odds 1/4 · 1/4
        ];
        let mut a: [f32; 6] = [0.0; 6];
        let mut b: [f32; 6] = [0.0; 6];
        for (k, (p, q, _)) in table.iter().enumerate() {
            a[k] = *p;
            b[k] = *q;
        }
        let other = GridViewMut::from_slice(&mut b, 3, 2, geo(), Clamp::PAPER).unwrap();
        let mut map = GridViewMut::from_slice(&mut a, 3, 2, geo(), Clamp::PAPER).unwrap();
        map.merge(&other).unwrap();
        for (k, (_, _, want)) in table.iter().enumerate() {
            let got = map.view().cells()[k];
            assert!((got - want).abs() < 1e-6, "{k}: {got} != {want}");
        }
    }

    #[test]
    fn merge_clamps_and_checks_geometry() {
        let hi = Clamp::PAPER.upper();
        let mut a = [hi; 4];
        let mut b = [hi; 4];
        let mut map = GridViewMut::from_slice(&mut a, 2, 2, geo(), Clamp::PAPER).unwrap();
        let other = GridViewMut::from_slice(&mut b, 2, 2, geo(), Clamp::PAPER).unwrap();
        map.merge(&other).unwrap();
        assert!(map.view().cells().iter().all(|&p| p == hi));
        let moved = Geometry::new(0.1, 0.05, 0.0).unwrap();
        let mut c = [0.5; 4];
        let shifted = GridViewMut::from_slice(&mut c, 2, 2, moved, Clamp::PAPER).unwrap();
        assert_eq!(map.merge(&shifted), Err(Error::GeometryMismatch));
    }

    /// The other map is read through its own clamp: a foreign value beyond
    /// the bounds fuses as its clamped read, a NaN as unknown.
    #[test]
    fn other_map_is_read_through_its_clamp() {
        let lo = Clamp::PAPER.lower();
        let hi = Clamp::PAPER.upper();
        let mut a = [lo, 0.3, 0.3, 0.3];
        let mut b = [1.0f32, 7.0, f32::NAN, -3.0];
        let other = GridViewMut::from_slice(&mut b, 2, 2, geo(), Clamp::PAPER).unwrap();
        let mut map = GridViewMut::from_slice(&mut a, 2, 2, geo(), Clamp::PAPER).unwrap();
        map.merge(&other).unwrap();
        let c = map.view().cells();
        // 1e-6 with (1.0 read as 1 − 1e-6): Eq. 6 gives odds ≈ 1, p ≈ 0.5.
        assert!((c[0] - 0.5).abs() < 0.05, "{}", c[0]);
        assert!(c[1] > 0.999 && c[1] <= hi);
        assert_eq!(c[2], 0.3);
        assert!(c[3] < 1e-5 && c[3] >= lo);
    }

    #[test]
    fn window_lands_at_its_offset() {
        let mut big = [0.5f32; 5 * 4];
        let mut small = [0.125f32, 0.25, 0.75, 0.875];
        let window = GridViewMut::from_slice(&mut small, 2, 2, geo(), Clamp::PAPER).unwrap();
        let mut map = GridViewMut::from_slice(&mut big, 5, 4, geo(), Clamp::PAPER).unwrap();
        map.merge_window(&window, 3, 2).unwrap();
        let cells = map.view().cells();
        let known: heapless::Vec<(usize, f32), 20> = cells
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, p)| p != 0.5)
            .collect();
        assert_eq!(
            &known[..],
            &[(13, 0.125), (14, 0.25), (18, 0.75), (19, 0.875)]
        );
        assert_eq!(map.merge_window(&window, 4, 0), Err(Error::WindowOffMap));
        assert_eq!(map.merge_window(&window, 0, 3), Err(Error::WindowOffMap));
        assert_eq!(
            map.merge_window(&window, usize::MAX, 0),
            Err(Error::WindowOffMap)
        );
        let coarse = Geometry::new(0.2, 0.0, 0.0).unwrap();
        let mut d = [0.5f32; 4];
        let w2 = GridViewMut::from_slice(&mut d, 2, 2, coarse, Clamp::PAPER).unwrap();
        assert_eq!(map.merge_window(&w2, 0, 0), Err(Error::CellSizeMismatch));
    }
}
