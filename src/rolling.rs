//! A robot-centred map that scrolls in fixed RAM: [`RollingGrid`].
//!
//! A robot that roams a place larger than its RAM keeps a `W × H` window of
//! a world lattice of square cells anchored at a fixed point (the lattice
//! geometry's origin, usually the world origin): global cell `(i, j)` covers
//! `[x0 + i·Cs, x0 + (i+1)·Cs) × [y0 + j·Cs, y0 + (j+1)·Cs)`. The window's
//! lower-left cell is global cell [`RollingGrid::window_origin`];
//! [`RollingGrid::recenter`] moves it by whole cells so that the robot is
//! at its centre.
//!
//! **Ring addressing.** Global cell `(gx, gy)` lives in the buffer at
//! `(gy mod H)·W + gx mod W`, wherever the window is. Moving the window
//! therefore copies nothing: the cells that leave hand their slots to the
//! cells that enter, which are reset to 0.5 (unknown). A recentre touches
//! exactly the cells that leave (as many as enter): `|dx|·H + |dy|·W −
//! |dx|·|dy|` for a shift of `(dx, dy)` cells, `W·H` for a jump of a window
//! width or more; never the rest of the map.
//!
//! **Everything else works on it.** [`RollingGrid::view`] and
//! [`RollingGrid::view_mut`] are the crate's ordinary [`GridView`] /
//! [`GridViewMut`], whose cell `(ix, iy)` is global cell `window_origin() +
//! (ix, iy)`: the updates (`update`, `update_rig`, `update_scan`), merges,
//! queries ([`crate::query`]) and the cell types `f32`, [`crate::P16`],
//! [`crate::P8`] run on it unchanged. The update's line loop splits a run
//! that crosses the ring's seam into two spans (one compare per line, a
//! second span on at most one line in `W` or `H`); the per-cell loop is the
//! fixed grid's. Every reading is placed on the lattice by its global cell
//! indices, so a rolling map fed a moving robot's readings holds, on the
//! cells of its window, the same bits as a fixed grid on the same lattice
//! (same origin and cell size) fed the same readings, as long as no cell
//! left the window and came back (tested). On hosts a fixed grid scans thin
//! beams along a lattice diagonal; a rolling window always scans along the
//! axes, which gives the same bits (tested in `update`).
//!
//! **What leaves.** [`RollingGrid::recenter`] calls `leave(gx, gy, cell)` for
//! every cell that scrolls out of the window and holds evidence (its stored
//! value is not [`Cell::UNKNOWN`], i.e. not exactly 0.5), with the cell as
//! stored, *before* resetting it to 0.5. A robot hands those to its leader
//! (or a log) and forgets them.
//!
//! **Paging in.** [`RollingGrid::page_in`] gives a cell of the window back
//! its earlier evidence: the value is fused into the cell with Eq. 6
//! (read through the map's clamp), so a cell still unknown takes the value
//! exactly (0.5 is the identity of Eq. 6, bit for bit), and a cell that
//! gathered new evidence since it entered keeps both, each counted once
//! (Eq. 5 products of odds commute: to f32 rounding and the clamp, the
//! result is the cell the robot would hold had it never left). Paging in
//! the same value twice counts it twice: page a cell in once per entry.
//!
//! Size: `W·H·C::BYTES + 28` bytes (12 geometry, 8 clamp, 8 window); 4 KiB +
//! 28 B for 64 × 64 cells of [`crate::P8`].

use crate::cell::{Cell, fuse_into};
use crate::grid::{
    AsGrid, AsGridMut, GridView, GridViewMut, Layout, MAX_COORDINATE_CELLS, floor_cells,
};
use crate::{Clamp, Error, Geometry};

/// Largest width or height of a [`RollingGrid`], in cells (2¹⁶: a window
/// and its ring slots stay exact in `i32` and `f32` anywhere the lattice
/// reaches).
pub const MAX_ROLLING_DIMENSION: usize = 1 << 16;

/// A `W × H` window, centred on the robot, over a world lattice of cells:
/// a rolling map (see the [module docs](self)). `W·H·C::BYTES + 28` bytes,
/// `const fn` constructors, so it can be a `static`.
///
/// # Examples
/// ```
/// use cpm::{P8, RollingGrid};
/// const LATTICE: cpm::Geometry = cpm::geometry!(0.1, 0.0, 0.0);
/// static MAP: RollingGrid<64, 64, P8> = RollingGrid::new(LATTICE);
/// let mut map: RollingGrid<8, 8> = RollingGrid::new(LATTICE);
/// map.recenter(10.05, 2.05, |_, _, _| {})?; // the robot is in global cell (100, 20)
/// assert_eq!(map.window_origin(), (96, 16));
/// assert_eq!(map.probability_global(100, 20), Some(0.5));
/// assert_eq!(map.probability_global(0, 0), None); // not in the window
/// assert_eq!(MAP.window_origin(), (0, 0));
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct RollingGrid<const W: usize, const H: usize, C: Cell = f32> {
    geometry: Geometry,
    clamp: Clamp,
    window: (i32, i32),
    cells: [[C; W]; H],
}

impl<const W: usize, const H: usize, C: Cell> RollingGrid<W, H, C> {
    const CHECK: () = assert!(
        W >= 2 && H >= 2 && W <= MAX_ROLLING_DIMENSION && H <= MAX_ROLLING_DIMENSION,
        "rolling grid dimensions must be in 2..=MAX_ROLLING_DIMENSION"
    );

    /// An unknown map (every cell 0.5) with the paper's clamp on the
    /// lattice `lattice` (its origin is the corner of global cell `(0, 0)`),
    /// the window's lower-left cell at global `(0, 0)`. Call
    /// [`RollingGrid::recenter`] with the robot's first pose.
    ///
    /// Fails to compile for `W` or `H` below 2 (the update tells a scan's
    /// axis by its buffer stride) or above [`MAX_ROLLING_DIMENSION`].
    pub const fn new(lattice: Geometry) -> Self {
        Self::with_clamp(lattice, Clamp::PAPER)
    }

    /// [`RollingGrid::new`] with the given clamp bounds.
    pub const fn with_clamp(lattice: Geometry, clamp: Clamp) -> Self {
        let () = Self::CHECK;
        RollingGrid {
            geometry: lattice,
            clamp,
            window: (0, 0),
            cells: [[C::UNKNOWN; W]; H],
        }
    }

    /// A map that is not placed on a lattice yet: every byte is zero, so a
    /// `static` of it goes to `.bss` (RAM, no flash). [`RollingGrid::place`]
    /// it at boot; until then updates fail with [`Error::CellSizeMismatch`],
    /// recentres with the same error, and cells read 0.5.
    pub const fn unplaced() -> Self {
        let () = Self::CHECK;
        RollingGrid {
            geometry: Geometry::UNPLACED,
            clamp: Clamp::NONE,
            window: (0, 0),
            cells: [[C::ZERO; W]; H],
        }
    }

    /// Put the map on `lattice` with `clamp`, every cell unknown, the
    /// window's lower-left cell at global `(0, 0)`: `W·H` stores.
    pub fn place(&mut self, lattice: Geometry, clamp: Clamp) {
        self.geometry = lattice;
        self.clamp = clamp;
        self.window = (0, 0);
        self.cells.as_flattened_mut().fill(C::UNKNOWN);
    }

    /// The lattice: cell size, and the corner of global cell `(0, 0)`.
    pub const fn lattice(&self) -> Geometry {
        self.geometry
    }

    /// The bounds cells are kept in.
    pub const fn clamp(&self) -> Clamp {
        self.clamp
    }

    /// Global index of the window's lower-left cell: the view's cell
    /// `(ix, iy)` is global cell `window_origin() + (ix, iy)`.
    pub const fn window_origin(&self) -> (i32, i32) {
        self.window
    }

    /// Whether global cell `(gx, gy)` is in the window.
    pub fn contains(&self, gx: i32, gy: i32) -> bool {
        self.local(gx, gy).is_some()
    }

    fn local(&self, gx: i32, gy: i32) -> Option<(usize, usize)> {
        let ix = usize::try_from(gx.checked_sub(self.window.0)?).ok()?;
        let iy = usize::try_from(gy.checked_sub(self.window.1)?).ok()?;
        (ix < W && iy < H).then_some((ix, iy))
    }

    /// The buffer slot of global cell `(gx, gy)`: `(gy mod H, gx mod W)`.
    fn slot(gx: i32, gy: i32) -> (usize, usize) {
        // rem_euclid by a positive divisor below 2^17 is in 0..W: exact
        // casts, no panic (the divisor is not 0 or −1).
        let w = W as i32;
        let h = H as i32;
        (gy.rem_euclid(h) as usize, gx.rem_euclid(w) as usize)
    }

    fn layout(&self) -> Layout {
        let (row, col) = Self::slot(self.window.0, self.window.1);
        Layout {
            width: W,
            height: H,
            geometry: self.geometry,
            clamp: self.clamp,
            window: self.window,
            ring: (col, row),
        }
    }

    /// A read-only view of the window (cell `(ix, iy)` is global cell
    /// `window_origin() + (ix, iy)`; its geometry is the window's place).
    pub fn view(&self) -> GridView<'_, C> {
        GridView::ring(self.cells.as_flattened(), self.layout())
    }

    /// A mutable view of the window, for every update, merge and query.
    pub fn view_mut(&mut self) -> GridViewMut<'_, C> {
        let layout = self.layout();
        GridViewMut::ring(self.cells.as_flattened_mut(), layout)
    }

    /// The global cell containing world point `(x, y)`, whether or not it
    /// is in the window.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or ±∞, [`Error::CoordinateOutOfRange`]
    /// for a point farther than [`MAX_COORDINATE_CELLS`] cells from the
    /// lattice's origin.
    pub fn global_cell_of(&self, x: f32, y: f32) -> Result<(i32, i32), Error> {
        if !x.is_finite() || !y.is_finite() {
            return Err(Error::NonFinite);
        }
        let g = &self.geometry;
        if g.cell_size() <= 0.0 {
            return Err(Error::CellSizeMismatch);
        }
        let fx = (x - g.origin_x()) / g.cell_size();
        let fy = (y - g.origin_y()) / g.cell_size();
        // `floor(f)` within ±MAX_COORDINATE_CELLS exactly when `f` lies in
        // `[−M, M + 1)` (NaN does not).
        let m = MAX_COORDINATE_CELLS;
        if !(fx >= -m && fx < m + 1.0 && fy >= -m && fy < m + 1.0) {
            return Err(Error::CoordinateOutOfRange);
        }
        Ok((floor_cells(fx), floor_cells(fy)))
    }

    /// Move the window by whole cells so that world point `(x, y)` (the
    /// robot) lies in its centre cell, `(W/2, H/2)` of the view. Every cell
    /// that leaves the window and holds evidence (stored value not
    /// [`Cell::UNKNOWN`]) is handed to `leave(gx, gy, cell)` with its global
    /// index, then reset to 0.5; the cells that enter read 0.5. Returns how
    /// many cells left (= entered): `|dx|·H + |dy|·W − |dx|·|dy|` for a
    /// shift of `(dx, dy)` cells, `W·H` if the window jumps by its width or
    /// height or more, 0 if it stays.
    ///
    /// Work: one read, one compare and one store per leaving cell, plus a
    /// `leave` call per leaving cell with evidence; none for the cells that
    /// stay.
    ///
    /// # Errors
    /// As [`RollingGrid::global_cell_of`], and
    /// [`Error::CoordinateOutOfRange`] if the new window would reach
    /// farther than [`MAX_COORDINATE_CELLS`] from the lattice's origin.
    /// The map is unchanged (and `leave` not called) on error.
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, Pattern, Pose, RollingGrid};
    /// let lattice = cpm::geometry!(0.1, 0.0, 0.0);
    /// let sonar: Pattern<512> = Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1)?;
    /// let mut map: RollingGrid<64, 64> = RollingGrid::new(lattice);
    /// map.recenter(20.0, 20.0, |_, _, _| {})?;
    /// map.view_mut().update(&sonar, Pose::new(20.0, 20.0, 0.0), 1.0)?;
    /// let mut left = 0;
    /// let moved = map.recenter(30.0, 20.0, |_gx, _gy, _p| left += 1)?; // a jump: every cell leaves
    /// assert_eq!(moved, 64 * 64);
    /// assert!(left > 0); // the cells the reading changed were handed over
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn recenter(
        &mut self,
        x: f32,
        y: f32,
        leave: impl FnMut(i32, i32, C),
    ) -> Result<usize, Error> {
        let (gx, gy) = self.global_cell_of(x, y)?;
        // W/2, H/2 <= 2^15: no overflow.
        self.move_window(gx - (W / 2) as i32, gy - (H / 2) as i32, leave)
    }

    /// Move the window so that its lower-left cell is global cell
    /// `(ox, oy)`; otherwise as [`RollingGrid::recenter`].
    ///
    /// # Errors
    /// [`Error::CoordinateOutOfRange`] if the window would reach farther
    /// than [`MAX_COORDINATE_CELLS`] cells from the lattice's origin; the
    /// map is unchanged.
    pub fn move_window(
        &mut self,
        ox: i32,
        oy: i32,
        mut leave: impl FnMut(i32, i32, C),
    ) -> Result<usize, Error> {
        let lim = MAX_COORDINATE_CELLS as i64;
        let within = |o: i32, n: usize| {
            let o = i64::from(o);
            o >= -lim && o + n as i64 <= lim
        };
        if !within(ox, W) || !within(oy, H) {
            return Err(Error::CoordinateOutOfRange);
        }
        let (x0, y0) = self.window;
        // Both windows lie within ±2^16: differences fit in i32.
        let (dx, dy) = (ox - x0, oy - y0);
        if dx == 0 && dy == 0 {
            return Ok(0);
        }
        let (w, h) = (W as i32, H as i32);
        let mut moved = 0;
        if dx.abs() >= w || dy.abs() >= h {
            // A jump: every cell of the old window leaves.
            moved += self.drop_cells((x0, x0 + w), (y0, y0 + h), &mut leave);
        } else {
            // Columns that leave, over the old window's rows.
            let cols = if dx > 0 {
                (x0, x0 + dx)
            } else {
                (x0 + w + dx, x0 + w)
            };
            moved += self.drop_cells(cols, (y0, y0 + h), &mut leave);
            // Rows that leave, over the columns that stay.
            let stay = (x0.max(ox), (x0 + w).min(ox + w));
            let rows = if dy > 0 {
                (y0, y0 + dy)
            } else {
                (y0 + h + dy, y0 + h)
            };
            moved += self.drop_cells(stay, rows, &mut leave);
        }
        self.window = (ox, oy);
        Ok(moved)
    }

    /// Hand over and reset the global cells `xs.0..xs.1 × ys.0..ys.1` (all
    /// in the window); how many.
    fn drop_cells(
        &mut self,
        xs: (i32, i32),
        ys: (i32, i32),
        leave: &mut impl FnMut(i32, i32, C),
    ) -> usize {
        if xs.1 == xs.0 + 1 {
            // One column (a move by one cell along x, the common step): its
            // slot once, then one cell per row.
            let (_, col) = Self::slot(xs.0, 0);
            let mut n = 0;
            for gy in ys.0..ys.1 {
                let (row, _) = Self::slot(0, gy);
                if let Some(c) = self.cells.get_mut(row).and_then(|r| r.get_mut(col)) {
                    if *c != C::UNKNOWN {
                        leave(xs.0, gy, *c);
                        *c = C::UNKNOWN;
                    }
                    n += 1;
                }
            }
            return n;
        }
        let mut n = 0;
        for gy in ys.0..ys.1 {
            let (row, _) = Self::slot(0, gy);
            let Some(cells) = self.cells.get_mut(row) else {
                continue;
            };
            for gx in xs.0..xs.1 {
                let (_, col) = Self::slot(gx, 0);
                if let Some(c) = cells.get_mut(col) {
                    if *c != C::UNKNOWN {
                        leave(gx, gy, *c);
                        *c = C::UNKNOWN;
                    }
                    n += 1;
                }
            }
        }
        n
    }

    /// Give global cell `(gx, gy)` of the window back its earlier evidence
    /// `value` (as [`RollingGrid::recenter`] handed it over): fused with
    /// Eq. 6, read through the map's clamp. A cell still unknown takes
    /// `value` exactly; a cell with new evidence since it entered keeps
    /// both, each counted once. One Eq. 6 (a division) and a clamp.
    ///
    /// # Errors
    /// [`Error::CellOffWindow`] if the cell is not in the window; the map
    /// is unchanged.
    ///
    /// # Examples
    /// ```
    /// use cpm::RollingGrid;
    /// let mut map: RollingGrid<16, 16> = RollingGrid::new(cpm::geometry!(0.1, 0.0, 0.0));
    /// map.page_in(3, 4, 0.9)?;
    /// assert_eq!(map.probability_global(3, 4), Some(0.9));
    /// map.page_in(3, 4, 0.9)?; // a second page-in counts it again
    /// assert!(map.probability_global(3, 4).unwrap() > 0.98);
    /// assert!(map.page_in(16, 0, 0.9).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn page_in(&mut self, gx: i32, gy: i32, value: C) -> Result<(), Error> {
        if self.local(gx, gy).is_none() {
            return Err(Error::CellOffWindow);
        }
        let (row, col) = Self::slot(gx, gy);
        let clamp = self.clamp;
        let q = value.read(&clamp);
        if let Some(c) = self.cells.get_mut(row).and_then(|r| r.get_mut(col)) {
            fuse_into(c, q, &clamp);
        }
        Ok(())
    }

    /// Occupancy probability of global cell `(gx, gy)`, held in the bounds;
    /// `None` outside the window. O(1).
    pub fn probability_global(&self, gx: i32, gy: i32) -> Option<f32> {
        let (ix, iy) = self.local(gx, gy)?;
        self.view().probability(ix, iy)
    }

    /// Occupancy probability at world point `(x, y)`; `None` outside the
    /// window.
    pub fn probability_at(&self, x: f32, y: f32) -> Option<f32> {
        self.view().probability_at(x, y)
    }

    /// Every cell of the window that holds evidence, as `(gx, gy, cell)`
    /// with global indices, in the window's order. O(W·H).
    pub fn known(&self) -> impl Iterator<Item = (i32, i32, C)> + '_ {
        let (x0, y0) = self.window;
        (0..H as i32).flat_map(move |iy| {
            (0..W as i32).filter_map(move |ix| {
                let (gx, gy) = (x0 + ix, y0 + iy);
                let (row, col) = Self::slot(gx, gy);
                let c = *self.cells.get(row)?.get(col)?;
                (c != C::UNKNOWN).then_some((gx, gy, c))
            })
        })
    }

    /// Every cell back to unknown, the window where it is. O(W·H) stores.
    pub fn clear(&mut self) {
        self.cells.as_flattened_mut().fill(C::UNKNOWN);
    }

    /// Apply one reading; see [`GridViewMut::update`].
    ///
    /// # Errors
    /// As [`GridViewMut::update`] ([`Error::PoseOffMap`] for a sensor
    /// outside the window); the map is unchanged on error.
    pub fn update<P: crate::AsPattern + ?Sized, M: Into<crate::Measurement>>(
        &mut self,
        pattern: &P,
        sensor: crate::Pose,
        reading: M,
    ) -> Result<crate::Update, Error> {
        self.view_mut().update(pattern, sensor, reading)
    }

    /// One rig cycle; see [`GridViewMut::update_rig`].
    ///
    /// # Errors
    /// As [`GridViewMut::update_rig`]; the map is unchanged on error.
    pub fn update_rig<const N: usize, M: Into<crate::Measurement> + Copy>(
        &mut self,
        rig: &crate::Rig<'_, N>,
        robot: crate::Pose,
        readings: &[M],
    ) -> Result<crate::RigUpdate, Error> {
        self.view_mut().update_rig(rig, robot, readings)
    }
}

impl<const W: usize, const H: usize, C: Cell> AsGrid<C> for RollingGrid<W, H, C> {
    fn as_grid(&self) -> GridView<'_, C> {
        self.view()
    }
}

impl<const W: usize, const H: usize, C: Cell> AsGridMut<C> for RollingGrid<W, H, C> {
    fn as_grid_mut(&mut self) -> GridViewMut<'_, C> {
        self.view_mut()
    }
}

/// `global_cell_of` against `libm::floorf` and the range test it replaced,
/// over points near cell edges, the limits and every class of value.
#[cfg(test)]
#[test]
fn global_cell_matches_floorf() {
    let reference = |g: &Geometry, x: f32, y: f32| -> Result<(i32, i32), Error> {
        if !x.is_finite() || !y.is_finite() {
            return Err(Error::NonFinite);
        }
        let fx = libm::floorf((x - g.origin_x()) / g.cell_size());
        let fy = libm::floorf((y - g.origin_y()) / g.cell_size());
        if !(fx.abs() <= MAX_COORDINATE_CELLS && fy.abs() <= MAX_COORDINATE_CELLS) {
            return Err(Error::CoordinateOutOfRange);
        }
        Ok((fx as i32, fy as i32))
    };
    let mut s: u32 = 0x1234_5678;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s
    };
    let m = MAX_COORDINATE_CELLS;
    let mut special = [
        0.0f32,
        -0.0,
        1e-30,
        -1e-30,
        0.5,
        -0.5,
        1.0,
        -1.0,
        m,
        -m,
        m + 1.0,
        -m - 1.0,
        m + 0.5,
        -m - 0.5,
        f32::MAX,
        f32::MIN,
        f32::INFINITY,
        f32::NAN,
    ];
    for g in [
        Geometry::new(0.1, 0.0, 0.0).unwrap(),
        Geometry::new(0.05, -0.3, 0.2).unwrap(),
        Geometry::new(1.0, 0.0, 0.0).unwrap(),
    ] {
        let map: RollingGrid<4, 4> = RollingGrid::new(g);
        for k in 0..20_000u32 {
            let pick = |r: u32, special: &[f32]| match r % 4 {
                0 => special[(r / 4) as usize % special.len()] * g.cell_size(),
                1 => f32::from_bits(r),
                2 => ((r >> 2) as i32 % 140_000) as f32 * g.cell_size(),
                _ => ((r >> 2) as i32 % 140_000) as f32 * 0.013,
            };
            let (x, y) = (pick(next(), &special), pick(next(), &special));
            assert_eq!(map.global_cell_of(x, y), reference(&g, x, y), "{x} {y} {k}");
            let edge = f32::from_bits(next() % 0x4800_0000);
            special[0] = edge;
            special[1] = -edge;
        }
    }
}
