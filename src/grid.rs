//! The global occupancy grid: storage, geometry and read access.
//!
//! Storage and geometry are kept apart:
//!
//! - [`Geometry`] says where the map is in the world (origin, cell size);
//! - [`Grid<W, H>`] owns `W × H` cells plus a geometry and a [`Clamp`];
//! - [`GridView`] / [`GridViewMut`] are size-erased views (a slice, its
//!   dimensions and geometry) on which every algorithm is written, so the
//!   update and merge code is compiled once however many grid sizes a
//!   firmware holds, and so a map can live in any buffer, including a zeroed
//!   `static` in `.bss` ([`GridViewMut::from_rows`]).
//!
//! **Cell representation.** A cell is one `f32` holding its occupancy
//! probability `p` (the paper's Table 1: 0 free, 0.5 unknown, 1 occupied),
//! always inside the grid's [`Clamp`] `[lower, upper]`; 4 bytes per cell. An
//! update is Eq. 5 on that value (see [`crate::bayes`]). Cells are row-major: cell
//! `(ix, iy)` is at `iy * W + ix`, `ix` along world x, `iy` along world y, and
//! covers `[x0 + ix·Cs, x0 + (ix+1)·Cs) × [y0 + iy·Cs, y0 + (iy+1)·Cs)`.
//!
//! Queries clamp what they read into the grid's bounds (a NaN reads as
//! unknown), so even a buffer written by foreign code yields probabilities
//! in the clamp interval. Each query is O(1): an index check and a clamp.
//!
//! **All-zero memory is not an unknown map**: 0.0 is "certainly free". A
//! grid meant for `.bss` is made with [`Grid::unplaced`] (all zero bytes,
//! refused by updates and merges, read as 0.5) and [`Grid::place`]d at boot,
//! which writes 0.5 into every cell.

use crate::cell::Cell;
use crate::{Clamp, Error, bayes};

/// Smallest cell size a [`Geometry`] accepts, metres (1 mm).
pub const MIN_CELL_SIZE: f32 = 1.0e-3;

/// Largest cell size a [`Geometry`] accepts, metres.
pub const MAX_CELL_SIZE: f32 = 100.0;

/// How far from the world origin, in cells, a map, a pose or a mount may lie:
/// `2¹⁶` cells. Within it an f32 coordinate resolves `1/128` of a cell
/// (`2¹⁶ · Cs · 2⁻²³`), so the cells a reading changes do not depend on where
/// the map lies; beyond it the crate returns [`Error::CoordinateOutOfRange`]
/// instead of a map whose cells quietly move. For a UTM or other large frame,
/// subtract a local origin from the poses first.
pub const MAX_COORDINATE_CELLS: f32 = 65_536.0;

/// Largest width or height of a grid, in cells (2²⁴: cell indices stay exact
/// in f32).
pub const MAX_DIMENSION: usize = 1 << 24;

/// Where a map lies in the world: its lower-left corner `(origin_x,
/// origin_y)` in metres and its square cell size in metres. 12 bytes.
///
/// A constant geometry is written with [`geometry!`](crate::geometry), which
/// checks the numbers at compile time.
///
/// # Examples
/// ```
/// use cpm::Geometry;
/// const G: Geometry = cpm::geometry!(0.1, -3.2, -3.2);
/// assert_eq!(G.cell_size(), 0.1);
/// assert!(Geometry::new(0.0, 0.0, 0.0).is_err());
/// assert!(Geometry::new(2e38, 0.0, 0.0).is_err()); // absurd cells
/// assert!(Geometry::new(0.1, 5e5, 4.2e6).is_err()); // f32 cannot place cells there
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "crate::serialize::GeometryRaw"))]
pub struct Geometry {
    cell_size: f32,
    origin_x: f32,
    origin_y: f32,
}

impl Geometry {
    /// The all-zero geometry of an unplaced grid (cell size 0: no pattern
    /// matches it and no world point falls in it).
    pub(crate) const UNPLACED: Geometry = Geometry {
        cell_size: 0.0,
        origin_x: 0.0,
        origin_y: 0.0,
    };

    /// A geometry with cells of `cell_size` metres and the map's lower-left
    /// corner at `(origin_x, origin_y)`.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or ±∞, [`Error::NonPositiveLength`] for
    /// `cell_size <= 0`, [`Error::LengthOutOfRange`] for a cell size outside
    /// [`MIN_CELL_SIZE`]`..=`[`MAX_CELL_SIZE`],
    /// [`Error::CoordinateOutOfRange`] for an origin farther than
    /// [`MAX_COORDINATE_CELLS`] cells from zero.
    pub const fn new(cell_size: f32, origin_x: f32, origin_y: f32) -> Result<Self, Error> {
        if !cell_size.is_finite() || !origin_x.is_finite() || !origin_y.is_finite() {
            return Err(Error::NonFinite);
        }
        if cell_size <= 0.0 {
            return Err(Error::NonPositiveLength);
        }
        if cell_size < MIN_CELL_SIZE || cell_size > MAX_CELL_SIZE {
            return Err(Error::LengthOutOfRange);
        }
        let reach = MAX_COORDINATE_CELLS * cell_size;
        if origin_x.abs() > reach || origin_y.abs() > reach {
            return Err(Error::CoordinateOutOfRange);
        }
        Ok(Geometry {
            cell_size,
            origin_x,
            origin_y,
        })
    }

    /// Cell size `Cs`, metres.
    pub const fn cell_size(&self) -> f32 {
        self.cell_size
    }

    /// World x of the map's lower-left corner, metres.
    pub const fn origin_x(&self) -> f32 {
        self.origin_x
    }

    /// World y of the map's lower-left corner, metres.
    pub const fn origin_y(&self) -> f32 {
        self.origin_y
    }
}

/// Counts of cells by class, for thresholds given to [`GridView::counts`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Counts {
    /// Cells with `p >= occupied_at`.
    pub occupied: usize,
    /// Cells with `p <= free_at`.
    pub free: usize,
    /// The rest.
    pub unknown: usize,
}

/// Dimensions, geometry and clamp of a grid: everything but the cells.
///
/// **Ring addressing.** `geometry` is the lattice the cells lie on (its
/// origin is the lower-left corner of global cell `(0, 0)`); the view's cell
/// `(ix, iy)` is global cell `window + (ix, iy)` and lives at buffer index
/// `((iy + ring.1) mod H)·W + (ix + ring.0) mod W`. A fixed grid has
/// `window = ring = (0, 0)` (plain row-major); a rolling map
/// ([`crate::rolling`]) keeps `ring = window mod (W, H)`, so that a global
/// cell keeps its slot while the window moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Layout {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) geometry: Geometry,
    pub(crate) clamp: Clamp,
    /// Global index of the view's cell `(0, 0)` on `geometry`'s lattice.
    pub(crate) window: (i32, i32),
    /// Buffer column and row of the view's cell `(0, 0)`: `< (width, height)`.
    pub(crate) ring: (usize, usize),
}

/// `a mod n` for `a < 2n`: one compare and a subtraction.
#[inline(always)]
pub(crate) fn wrap(a: usize, n: usize) -> usize {
    if a >= n { a - n } else { a }
}

impl Layout {
    /// A plain row-major layout (no ring offset).
    pub(crate) const fn fixed(
        width: usize,
        height: usize,
        geometry: Geometry,
        clamp: Clamp,
    ) -> Self {
        Layout {
            width,
            height,
            geometry,
            clamp,
            window: (0, 0),
            ring: (0, 0),
        }
    }

    /// Buffer index of the view's cell `(ix, iy)`.
    #[inline]
    pub(crate) fn index(&self, ix: usize, iy: usize) -> Option<usize> {
        if ix < self.width && iy < self.height {
            let (px, py) = (
                wrap(ix + self.ring.0, self.width),
                wrap(iy + self.ring.1, self.height),
            );
            Some(py * self.width + px)
        } else {
            None
        }
    }

    /// Whether the view is a plain row-major grid at global index `(0, 0)`.
    #[inline(always)]
    pub(crate) fn is_fixed(&self) -> bool {
        // Without the `rolling` feature no ring-addressed layout can be
        // made: every map is fixed, and the ring code is compiled out.
        !cfg!(feature = "rolling") || self.window == (0, 0)
    }

    /// The cell containing world point `(x, y)`.
    pub(crate) fn cell_of(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        if !self.is_fixed() {
            return self.cell_of_window(x, y);
        }
        let g = &self.geometry;
        let fx = (x - g.origin_x) / g.cell_size;
        let fy = (y - g.origin_y) / g.cell_size;
        // NaN fails both comparisons; the upper test keeps the cast exact.
        if fx >= 0.0 && fy >= 0.0 && fx < self.width as f32 && fy < self.height as f32 {
            let (ix, iy) = (fx as usize, fy as usize);
            // f32 rounding can put a point a hair below the top edge in the
            // last cell + 1; the index check catches it.
            self.index(ix, iy).map(|_| (ix, iy))
        } else {
            None
        }
    }

    /// [`Layout::cell_of`] for a view away from global `(0, 0)`: the global
    /// cell by a floor, then the window's.
    fn cell_of_window(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        let g = &self.geometry;
        let fx = (x - g.origin_x) / g.cell_size;
        let fy = (y - g.origin_y) / g.cell_size;
        let lim = 2.0 * MAX_COORDINATE_CELLS;
        let (gx, gy) = if bayes::SOFT_FLOAT {
            // Without an FPU each comparison and cast below is a library
            // call: `floorf` and one test each took the Cortex-M0 roaming
            // firmware's cycle 1,815 instructions fewer.
            let (fx, fy) = (libm::floorf(fx), libm::floorf(fy));
            // NaN fails the range test; within it the casts are exact.
            if !(fx.abs() <= lim && fy.abs() <= lim) {
                return None;
            }
            (fx as i32, fy as i32)
        } else {
            // `floor(f)` within ±lim exactly when `f` lies in `[−lim, lim +
            // 1)`; NaN fails the test.
            if !(fx >= -lim && fx < lim + 1.0 && fy >= -lim && fy < lim + 1.0) {
                return None;
            }
            (floor_cells(fx), floor_cells(fy))
        };
        let ix = gx.checked_sub(self.window.0)?;
        let iy = gy.checked_sub(self.window.1)?;
        let (ix, iy) = (usize::try_from(ix).ok()?, usize::try_from(iy).ok()?);
        self.index(ix, iy).map(|_| (ix, iy))
    }

    fn same_as(&self, other: &Layout) -> bool {
        self.width == other.width
            && self.height == other.height
            && self.geometry == other.geometry
            && self.window == other.window
    }

    /// The view's own place in the world: the lattice's geometry moved to
    /// the window's lower-left corner (the lattice itself for a fixed grid).
    pub(crate) fn window_geometry(&self) -> Geometry {
        let g = self.geometry;
        if self.is_fixed() {
            return g;
        }
        Geometry {
            cell_size: g.cell_size,
            origin_x: g.origin_x + self.window.0 as f32 * g.cell_size,
            origin_y: g.origin_y + self.window.1 as f32 * g.cell_size,
        }
    }

    /// A stored cell as every read sees it: held in the clamp (NaN as
    /// unknown), and 0.5 for an unplaced grid.
    #[inline(always)]
    pub(crate) fn read<C: Cell>(&self, c: C) -> f32 {
        if self.clamp.is_none() {
            0.5
        } else {
            c.read(&self.clamp)
        }
    }

    /// Whether the far corner of the map also lies within
    /// [`MAX_COORDINATE_CELLS`] of zero (the origin is checked by
    /// [`Geometry::new`]).
    pub(crate) fn in_range(&self) -> bool {
        let g = &self.geometry;
        let reach = MAX_COORDINATE_CELLS * g.cell_size;
        let (wx, wy) = (self.window.0 as f32, self.window.1 as f32);
        let near_x = g.origin_x + wx * g.cell_size;
        let near_y = g.origin_y + wy * g.cell_size;
        let far_x = g.origin_x + (wx + self.width as f32) * g.cell_size;
        let far_y = g.origin_y + (wy + self.height as f32) * g.cell_size;
        near_x.abs() <= reach
            && near_y.abs() <= reach
            && far_x.abs() <= reach
            && far_y.abs() <= reach
    }
}

/// A read-only, size-erased view of a grid. 32 bytes on a 32-bit target.
#[derive(Debug, Clone, Copy)]
pub struct GridView<'a, C: Cell = f32> {
    layout: Layout,
    cells: &'a [C],
}

/// A mutable, size-erased view of a grid: what updates, rigs and merges
/// write through.
#[derive(Debug)]
pub struct GridViewMut<'a, C: Cell = f32> {
    layout: Layout,
    cells: &'a mut [C],
}

/// Anything that can lend a read-only grid view.
pub trait AsGrid<C: Cell = f32> {
    /// The view.
    fn as_grid(&self) -> GridView<'_, C>;
}

/// Anything that can lend a mutable grid view.
pub trait AsGridMut<C: Cell = f32>: AsGrid<C> {
    /// The view.
    fn as_grid_mut(&mut self) -> GridViewMut<'_, C>;
}

/// A `W × H` occupancy grid that owns its cells (`4·W·H + 20` bytes).
///
/// `Grid::new` is a `const fn`, so a grid can be a `static`. A
/// `static Grid::new(..)` is placed in `.data`: its initial bytes (every cell
/// 0.5) sit in flash, `4·W·H` bytes of it. For a map that costs RAM only,
/// make the static [`Grid::unplaced`] (all zero bytes, so `.bss`) and
/// [`Grid::place`] it at boot, or keep the cells in a zeroed
/// `static [[f32; W]; H]`, wrap it with [`GridViewMut::from_rows`] and
/// [`clear`](GridViewMut::clear) it once.
///
/// Building a large grid by value on a small stack (`let g = Grid::new(..)`)
/// needs `4·W·H` bytes of stack: firmware should use a `static`.
///
/// # Examples
/// ```
/// use cpm::{Geometry, Grid};
/// const G: Geometry = cpm::geometry!(0.1, 0.0, 0.0);
/// static EMPTY: Grid<16, 16> = Grid::new(G);
/// let mut map: Grid<64, 64> = Grid::new(G);
/// assert_eq!(map.probability(3, 4), Some(0.5));
/// assert_eq!(map.probability_at(6.39, 0.0), Some(0.5));
/// assert_eq!(map.probability_at(6.41, 0.0), None);
/// assert_eq!(EMPTY.counts(0.65, 0.35)?.unknown, 256);
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Grid<const W: usize, const H: usize, C: Cell = f32> {
    geometry: Geometry,
    clamp: Clamp,
    cells: [[C; W]; H],
}

impl<const W: usize, const H: usize, C: Cell> Grid<W, H, C> {
    const CHECK: () = assert!(
        W > 0 && H > 0 && W <= MAX_DIMENSION && H <= MAX_DIMENSION,
        "grid dimensions must be in 1..=MAX_DIMENSION"
    );

    /// An unknown map (every cell 0.5) with the paper's clamp.
    ///
    /// Fails to compile for `W` or `H` of 0 or above [`MAX_DIMENSION`]. A
    /// map whose far corner lies beyond [`MAX_COORDINATE_CELLS`] is accepted
    /// here (a `const fn` cannot report it) but refuses every update with
    /// [`Error::CoordinateOutOfRange`].
    pub const fn new(geometry: Geometry) -> Self {
        Self::with_clamp(geometry, Clamp::PAPER)
    }

    /// An unknown map with the given clamp bounds.
    ///
    /// A compact cell type that cannot hold `clamp` ([`Cell::represents`]:
    /// bounds within `1.5e-5` of 0.5 for `P8`, `3.9e-3` for `P16`) gives a
    /// map that refuses updates, scans, rig cycles and merges with
    /// [`Error::UnrepresentableClamp`] (a `const fn` cannot report it).
    pub const fn with_clamp(geometry: Geometry, clamp: Clamp) -> Self {
        let () = Self::CHECK;
        Grid {
            geometry,
            clamp,
            cells: [[C::UNKNOWN; W]; H],
        }
    }

    /// An unknown map that is not placed in the world yet: every byte is
    /// zero, so a `static` of it goes to `.bss` and costs RAM but no flash.
    /// [`Grid::place`] it at boot before use. Until then it holds no
    /// evidence: updates fail with [`Error::NotPlaced`], merges with
    /// [`Error::GeometryMismatch`], world-point queries return `None`, and
    /// cells read 0.5 (their bytes are 0.0, which [`Grid::cells`] shows).
    ///
    /// # Examples
    /// ```
    /// use cpm::{Clamp, Geometry, Grid};
    /// static EMPTY: Grid<32, 32> = Grid::unplaced(); // in .bss
    /// let mut map: Grid<32, 32> = Grid::unplaced();
    /// assert_eq!(map.probability_at(0.05, 0.05), None);
    /// map.place(Geometry::new(0.1, 0.0, 0.0)?, Clamp::PAPER);
    /// assert_eq!(map.probability_at(0.05, 0.05), Some(0.5));
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub const fn unplaced() -> Self {
        let () = Self::CHECK;
        Grid {
            geometry: Geometry::UNPLACED,
            clamp: Clamp::NONE,
            cells: [[C::ZERO; W]; H],
        }
    }

    /// Put the map in the world with its geometry and clamp bounds, every
    /// cell unknown: writes 0.5 into each of the `W·H` cells (a `memset`-like
    /// loop; measured by `.ci/firmware` under QEMU at about 4 instructions
    /// per `f32` cell on a Cortex-M4F, 16,480 for 4,096 cells, and 5 on a
    /// Cortex-M0, 5,188 for 1,024; `docs/FIRMWARE.md`). A clamp the cell type cannot hold
    /// gives a map that refuses updates and merges, as [`Grid::with_clamp`].
    pub fn place(&mut self, geometry: Geometry, clamp: Clamp) {
        self.geometry = geometry;
        self.clamp = clamp;
        self.cells.as_flattened_mut().fill(C::UNKNOWN);
    }

    /// A read-only view.
    pub fn view(&self) -> GridView<'_, C> {
        GridView {
            layout: self.layout(),
            cells: self.cells.as_flattened(),
        }
    }

    /// A mutable view.
    pub fn view_mut(&mut self) -> GridViewMut<'_, C> {
        GridViewMut {
            layout: self.layout(),
            cells: self.cells.as_flattened_mut(),
        }
    }

    fn layout(&self) -> Layout {
        Layout::fixed(W, H, self.geometry, self.clamp)
    }

    /// See [`GridView::geometry`].
    pub const fn geometry(&self) -> Geometry {
        self.geometry
    }

    /// See [`GridView::clamp`].
    pub const fn clamp(&self) -> Clamp {
        self.clamp
    }

    /// See [`GridView::probability`].
    pub fn probability(&self, ix: usize, iy: usize) -> Option<f32> {
        self.view().probability(ix, iy)
    }

    /// See [`GridView::probability_at`].
    pub fn probability_at(&self, x: f32, y: f32) -> Option<f32> {
        self.view().probability_at(x, y)
    }

    /// See [`GridView::cell_of`].
    pub fn cell_of(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        self.layout().cell_of(x, y)
    }

    /// See [`GridView::cell_center`].
    pub fn cell_center(&self, ix: usize, iy: usize) -> Option<(f32, f32)> {
        self.view().cell_center(ix, iy)
    }

    /// See [`GridView::counts`].
    pub fn counts(&self, occupied_at: f32, free_at: f32) -> Result<Counts, Error> {
        self.view().counts(occupied_at, free_at)
    }

    /// The cells' probabilities, row-major, `W·H` values. See
    /// [`GridView::cells`].
    pub fn cells(&self) -> &[C] {
        self.cells.as_flattened()
    }

    /// Apply one reading; see [`GridViewMut::update`].
    ///
    /// # Errors
    /// As [`GridViewMut::update`]; the map is unchanged on error.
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

    /// Eq. 6; see [`GridViewMut::merge`].
    ///
    /// # Errors
    /// As [`GridViewMut::merge`]; the map is unchanged on error.
    pub fn merge<C2: Cell, G: AsGrid<C2> + ?Sized>(&mut self, other: &G) -> Result<(), Error> {
        self.view_mut().merge(other)
    }

    /// Eq. 6 on a window; see [`GridViewMut::merge_window`].
    ///
    /// # Errors
    /// As [`GridViewMut::merge_window`]; the map is unchanged on error.
    pub fn merge_window<C2: Cell, G: AsGrid<C2> + ?Sized>(
        &mut self,
        window: &G,
        offset_x: usize,
        offset_y: usize,
    ) -> Result<(), Error> {
        self.view_mut().merge_window(window, offset_x, offset_y)
    }

    /// Every cell back to unknown.
    pub fn clear(&mut self) {
        self.view_mut().clear();
    }

    /// See [`GridView::iter`].
    pub fn iter(&self) -> impl Iterator<Item = (usize, usize, f32)> + '_ {
        self.view().into_iter_cells()
    }
}

impl<const W: usize, const H: usize, C: Cell> AsGrid<C> for Grid<W, H, C> {
    fn as_grid(&self) -> GridView<'_, C> {
        self.view()
    }
}

impl<const W: usize, const H: usize, C: Cell> AsGridMut<C> for Grid<W, H, C> {
    fn as_grid_mut(&mut self) -> GridViewMut<'_, C> {
        self.view_mut()
    }
}

impl<C: Cell> AsGrid<C> for GridView<'_, C> {
    fn as_grid(&self) -> GridView<'_, C> {
        *self
    }
}

impl<C: Cell> AsGrid<C> for GridViewMut<'_, C> {
    fn as_grid(&self) -> GridView<'_, C> {
        self.view()
    }
}

impl<C: Cell> AsGridMut<C> for GridViewMut<'_, C> {
    fn as_grid_mut(&mut self) -> GridViewMut<'_, C> {
        GridViewMut {
            layout: self.layout,
            cells: self.cells,
        }
    }
}

impl<'a, C: Cell> GridView<'a, C> {
    /// A ring-addressed view (see [`GridViewMut::ring`]).
    #[cfg(feature = "rolling")]
    pub(crate) fn ring(cells: &'a [C], layout: Layout) -> Self {
        GridView { layout, cells }
    }

    /// A view of a row-major buffer of probability `cells`, `width` per row.
    ///
    /// # Errors
    /// [`Error::InvalidDimensions`] unless `cells.len() == width · height`
    /// with both in `1..=MAX_DIMENSION`; [`Error::UnrepresentableClamp`] if
    /// the cell type cannot hold `clamp` ([`Cell::represents`]).
    pub fn from_slice(
        cells: &'a [C],
        width: usize,
        height: usize,
        geometry: Geometry,
        clamp: Clamp,
    ) -> Result<Self, Error> {
        let layout = checked_layout::<C>(cells.len(), width, height, geometry, clamp)?;
        Ok(GridView { layout, cells })
    }

    /// Width in cells.
    pub fn width(&self) -> usize {
        self.layout.width
    }

    /// Height in cells.
    pub fn height(&self) -> usize {
        self.layout.height
    }

    /// The map's place in the world: for a rolling map's view
    /// ([`crate::RollingGrid::view`]), the window's lower-left corner.
    pub fn geometry(&self) -> Geometry {
        self.layout.window_geometry()
    }

    /// The bounds cells are kept in.
    pub fn clamp(&self) -> Clamp {
        self.layout.clamp
    }

    /// The same cells read through other bounds. O(1), nothing is copied:
    /// every read clamps the stored value into `clamp`.
    ///
    /// # Examples
    /// ```
    /// use cpm::{Clamp, Geometry, GridView};
    /// let cells = [0.999f32, 0.3];
    /// let g = Geometry::new(0.1, 0.0, 0.0)?;
    /// let map = GridView::from_slice(&cells, 2, 1, g, Clamp::PAPER)?;
    /// let cautious = map.with_clamp(Clamp::new(0.1, 0.9)?);
    /// assert_eq!(cautious.probability(0, 0), Some(0.9));
    /// assert_eq!(cautious.probability(1, 0), Some(0.3));
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn with_clamp(self, clamp: Clamp) -> GridView<'a, C> {
        GridView {
            layout: Layout {
                clamp,
                ..self.layout
            },
            cells: self.cells,
        }
    }

    pub(crate) fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Occupancy probability of cell `(ix, iy)`, held in the bounds (a NaN
    /// written by foreign code reads 0.5); `None` off the map.
    pub fn probability(&self, ix: usize, iy: usize) -> Option<f32> {
        let i = self.layout.index(ix, iy)?;
        self.cells.get(i).map(|&c| self.layout.read(c))
    }

    /// The cell containing world point `(x, y)` metres; `None` off the map or
    /// for NaN.
    pub fn cell_of(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        self.layout.cell_of(x, y)
    }

    /// World coordinates of the centre of cell `(ix, iy)`; `None` off the map.
    pub fn cell_center(&self, ix: usize, iy: usize) -> Option<(f32, f32)> {
        self.layout.index(ix, iy)?;
        let g = &self.layout.geometry;
        let (wx, wy) = self.layout.window;
        // Global indices (within 2^17 of zero): exact in f32.
        let (gx, gy) = (ix as f32 + wx as f32, iy as f32 + wy as f32);
        Some((
            g.origin_x + (gx + 0.5) * g.cell_size,
            g.origin_y + (gy + 0.5) * g.cell_size,
        ))
    }

    /// Occupancy probability at world point `(x, y)`; `None` off the map.
    pub fn probability_at(&self, x: f32, y: f32) -> Option<f32> {
        let (ix, iy) = self.cell_of(x, y)?;
        self.probability(ix, iy)
    }

    /// The stored cells: each cell's occupancy probability, row-major,
    /// `width · height` values, 0.5 unknown. A rolling map's view holds them
    /// in ring order (global cell `(gx, gy)` at `(gy mod H)·W + gx mod W`):
    /// use [`GridView::iter`] or [`GridView::probability`] for the window's
    /// order. Cells the crate wrote are always
    /// inside the clamp; a buffer handed in by other code is shown as it is
    /// (use [`GridView::iter`] or [`GridView::probability`] for values held
    /// in the bounds).
    pub fn cells(&self) -> &'a [C] {
        self.cells
    }

    /// Every cell as `(ix, iy, probability)`, row by row from `(0, 0)`,
    /// held in the bounds. O(1) per item.
    pub fn iter(&self) -> impl Iterator<Item = (usize, usize, f32)> + 'a {
        self.into_iter_cells()
    }

    fn into_iter_cells(self) -> impl Iterator<Item = (usize, usize, f32)> + 'a {
        let layout = self.layout;
        let cells = self.cells;
        // In the view's order (row by row from its cell (0, 0)), whatever
        // the ring offset: two compares and a multiply-add per cell.
        (0..layout.height).flat_map(move |iy| {
            (0..layout.width).map(move |ix| {
                let c = layout.index(ix, iy).and_then(|i| cells.get(i));
                (ix, iy, c.map_or(0.5, |&c| layout.read(c)))
            })
        })
    }

    /// Counts of occupied (`p >= occupied_at`), free (`p <= free_at`) and
    /// other cells. O(W·H) compares.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN, [`Error::InvalidProbability`] unless
    /// `0 <= free_at < occupied_at <= 1`.
    pub fn counts(&self, occupied_at: f32, free_at: f32) -> Result<Counts, Error> {
        bayes::check_probability(occupied_at)?;
        bayes::check_probability(free_at)?;
        if free_at >= occupied_at {
            return Err(Error::InvalidProbability);
        }
        let layout = self.layout;
        let mut c = Counts::default();
        for &cell in self.cells {
            let p = layout.read(cell);
            if p >= occupied_at {
                c.occupied += 1;
            } else if p <= free_at {
                c.free += 1;
            } else {
                c.unknown += 1;
            }
        }
        Ok(c)
    }
}

impl<'a, C: Cell> GridViewMut<'a, C> {
    /// A mutable view of `W × H` cells held elsewhere, typically a zeroed
    /// `static [[f32; W]; H]` (which the linker puts in `.bss`: RAM, no
    /// flash). O(1): the contents are not scanned; whatever they are, reads
    /// and updates hold them in the bounds. A zeroed buffer reads as
    /// "certainly free": call [`GridViewMut::clear`] once to make it an
    /// unknown map.
    ///
    /// # Examples
    /// ```
    /// use cpm::{Clamp, Geometry, GridViewMut};
    /// let mut cells = [[0.0f32; 32]; 32];
    /// let g = Geometry::new(0.1, 0.0, 0.0)?;
    /// let mut map = GridViewMut::from_rows(&mut cells, g, Clamp::PAPER);
    /// assert_eq!(map.view().probability(31, 31), Some(Clamp::PAPER.lower()));
    /// map.clear();
    /// assert_eq!(map.view().probability(31, 31), Some(0.5));
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn from_rows<const W: usize, const H: usize>(
        rows: &'a mut [[C; W]; H],
        geometry: Geometry,
        clamp: Clamp,
    ) -> Self {
        let () = Grid::<W, H>::CHECK;
        GridViewMut {
            layout: Layout::fixed(W, H, geometry, clamp),
            cells: rows.as_flattened_mut(),
        }
    }

    /// A mutable view of a row-major buffer, as [`GridView::from_slice`].
    ///
    /// # Errors
    /// [`Error::InvalidDimensions`] unless `cells.len() == width · height`;
    /// [`Error::UnrepresentableClamp`] if the cell type cannot hold `clamp`.
    pub fn from_slice(
        cells: &'a mut [C],
        width: usize,
        height: usize,
        geometry: Geometry,
        clamp: Clamp,
    ) -> Result<Self, Error> {
        let layout = checked_layout::<C>(cells.len(), width, height, geometry, clamp)?;
        Ok(GridViewMut { layout, cells })
    }

    /// A read-only view of the same cells.
    pub fn view(&self) -> GridView<'_, C> {
        GridView {
            layout: self.layout,
            cells: self.cells,
        }
    }

    pub(crate) fn layout(&self) -> &Layout {
        &self.layout
    }

    pub(crate) fn cells_mut(&mut self) -> &mut [C] {
        self.cells
    }

    /// A ring-addressed view of `cells` (see [`crate::rolling`]); the caller
    /// keeps `layout.ring == layout.window mod (width, height)` and
    /// `cells.len() == width · height`.
    #[cfg(feature = "rolling")]
    pub(crate) fn ring(cells: &'a mut [C], layout: Layout) -> Self {
        GridViewMut { layout, cells }
    }

    /// Forget everything: every cell back to 0.5. O(W·H) stores.
    pub fn clear(&mut self) {
        self.cells.fill(C::UNKNOWN);
    }

    pub(crate) fn same_layout<C2: Cell>(&self, other: &GridView<'_, C2>) -> bool {
        self.layout.same_as(other.layout())
    }
}

fn checked_layout<C: Cell>(
    len: usize,
    width: usize,
    height: usize,
    geometry: Geometry,
    clamp: Clamp,
) -> Result<Layout, Error> {
    let ok = (1..=MAX_DIMENSION).contains(&width)
        && (1..=MAX_DIMENSION).contains(&height)
        && width.checked_mul(height) == Some(len);
    if !ok {
        Err(Error::InvalidDimensions)
    } else if !C::represents(&clamp) {
        Err(Error::UnrepresentableClamp)
    } else {
        Ok(Layout::fixed(width, height, geometry, clamp))
    }
}

/// `floor(f)` for `f` in `[−2^17, 2^17 + 1)` (callers check the range): the
/// truncation, less one below a negative non-integer; the same integer as
/// `libm::floorf`, in a few instructions instead of a call.
#[inline(always)]
pub(crate) fn floor_cells(f: f32) -> i32 {
    // |f| <= 2^17 + 1: exact casts both ways.
    let t = f as i32;
    if (t as f32) > f { t - 1 } else { t }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A window's `cell_of` against the `libm::floorf` form it replaced,
    /// over points near cell edges and the limits, and every class of value.
    #[cfg(feature = "rolling")]
    #[test]
    fn window_cell_of_matches_floorf() {
        let reference = |l: &Layout, x: f32, y: f32| -> Option<(usize, usize)> {
            let g = &l.geometry;
            let fx = libm::floorf((x - g.origin_x) / g.cell_size);
            let fy = libm::floorf((y - g.origin_y) / g.cell_size);
            let lim = 2.0 * MAX_COORDINATE_CELLS;
            if !(fx.abs() <= lim && fy.abs() <= lim) {
                return None;
            }
            let ix = (fx as i32).checked_sub(l.window.0)?;
            let iy = (fy as i32).checked_sub(l.window.1)?;
            let (ix, iy) = (usize::try_from(ix).ok()?, usize::try_from(iy).ok()?);
            l.index(ix, iy).map(|_| (ix, iy))
        };
        let mut s: u32 = 0x2545_f491;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s
        };
        let lim = 2.0 * MAX_COORDINATE_CELLS;
        let special = [
            0.0f32,
            -0.0,
            1e-30,
            -1e-30,
            0.5,
            -0.5,
            lim,
            -lim,
            lim + 1.0,
            -lim - 1.0,
            lim + 0.5,
            -lim - 0.5,
            f32::MAX,
            f32::INFINITY,
            f32::NAN,
        ];
        for (cs, window) in [(0.1, (-5, 7)), (1.0, (131_060, -131_072)), (0.05, (-3, -4))] {
            let geometry = Geometry::new(cs, -0.3, 0.2).unwrap();
            let l = Layout {
                width: 16,
                height: 12,
                geometry,
                clamp: Clamp::PAPER,
                window,
                ring: (3, 5),
            };
            let mut hits = 0;
            for _ in 0..20_000 {
                let mut pick = |axis: i32| {
                    let r = next();
                    let cell = match r % 4 {
                        0 => special[(r / 4) as usize % special.len()],
                        1 => return f32::from_bits(r),
                        2 => (axis + (r >> 2) as i32 % 20 - 2) as f32,
                        _ => {
                            (axis + (r >> 2) as i32 % 20 - 2) as f32
                                + ((r >> 8) % 1000) as f32 * 1e-3
                        }
                    };
                    0.2 + cell * cs
                };
                let (x, y) = (pick(window.0), pick(window.1));
                let got = l.cell_of(x, y);
                assert_eq!(got, reference(&l, x, y), "{x} {y} {window:?}");
                hits += usize::from(got.is_some());
            }
            assert!(hits > 1000, "{hits}");
        }
    }

    fn geo() -> Geometry {
        Geometry::new(0.1, -1.0, 2.0).unwrap()
    }

    #[test]
    fn world_cell_round_trip() {
        let g: Grid<20, 10> = Grid::new(geo());
        // (world point, expected cell)
        let table = [
            ((-1.0, 2.0), Some((0, 0))),
            ((-0.95, 2.05), Some((0, 0))),
            ((0.95, 2.95), Some((19, 9))),
            ((1.0, 2.5), None),
            ((0.0, 3.0), None),
            ((-1.01, 2.5), None),
            ((f32::NAN, 2.5), None),
            ((f32::INFINITY, 2.5), None),
        ];
        for ((x, y), want) in table {
            assert_eq!(g.cell_of(x, y), want, "({x}, {y})");
        }
        for (ix, iy) in [(0, 0), (7, 3), (19, 9)] {
            let (x, y) = g.cell_center(ix, iy).unwrap();
            assert_eq!(g.cell_of(x, y), Some((ix, iy)));
        }
        assert_eq!(g.cell_center(20, 0), None);
    }

    #[test]
    fn new_grid_is_unknown_and_iter_covers_all() {
        let g: Grid<4, 3> = Grid::new(geo());
        assert!(g.cells().iter().all(|&c| c == 0.5));
        let cells: heapless::Vec<_, 12> = g.iter().collect();
        assert_eq!(cells.len(), 12);
        assert_eq!(cells[5], (1, 1, 0.5));
        assert_eq!(
            g.counts(0.65, 0.35),
            Ok(Counts {
                occupied: 0,
                free: 0,
                unknown: 12
            })
        );
        assert_eq!(g.counts(0.3, 0.6), Err(Error::InvalidProbability));
        assert_eq!(g.counts(f32::NAN, 0.6), Err(Error::NonFinite));
    }

    #[test]
    fn counts_by_threshold() {
        let mut cells = [0.5f32, 0.99, 0.01, 0.55, 100.0, f32::NAN];
        let v = GridViewMut::from_slice(&mut cells, 3, 2, geo(), Clamp::PAPER).unwrap();
        let c = v.view().counts(0.65, 0.35).unwrap();
        // 0.99 and 100 (clamped) are occupied; 0.01 is free; 0.5, 0.55 and
        // NaN (no evidence) are unknown.
        assert_eq!(
            c,
            Counts {
                occupied: 2,
                free: 1,
                unknown: 3
            }
        );
        assert_eq!(v.view().probability(2, 1), Some(0.5));
        let p = v.view().probability(1, 1).unwrap();
        assert!((p - Clamp::PAPER.upper()).abs() < 1e-7);
        assert_eq!(v.view().probability(2, 0), Some(0.01));
    }

    #[test]
    fn unplaced_grid_holds_no_evidence_until_placed() {
        use crate::{FieldOfView, Pattern, Pose};
        let sonar: Pattern<512> = Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1).unwrap();
        let empty: Pattern<8> = Pattern::empty();
        let mut g: Grid<16, 16> = Grid::unplaced();
        assert_eq!(g.geometry().cell_size(), 0.0);
        let at = Pose::new(0.5, 0.5, 0.0);
        assert_eq!(g.update(&sonar, at, 1.0), Err(Error::NotPlaced));
        assert_eq!(g.update(&empty, at, 1.0), Err(Error::NotPlaced));
        let placed: Grid<16, 16> = Grid::new(geo());
        assert_eq!(g.merge(&placed), Err(Error::GeometryMismatch));
        assert_eq!(g.cell_of(0.0, 0.0), None);
        assert_eq!(g.probability(3, 3), Some(0.5));
        assert_eq!(g.counts(0.65, 0.35).unwrap().unknown, 256);
        assert!(g.iter().all(|(_, _, p)| p == 0.5));
        assert!(g.cells().iter().all(|&c| c.to_bits() == 0));
        g.place(Geometry::new(0.1, 0.0, 0.0).unwrap(), Clamp::PAPER);
        assert!(g.cells().iter().all(|&c| c == 0.5));
        assert!(g.update(&sonar, at, 1.0).unwrap().updated > 0);
        // An empty pattern matches no placed grid either.
        assert_eq!(g.update(&empty, at, 1.0), Err(Error::CellSizeMismatch));
    }

    #[test]
    fn geometry_bounds() {
        assert_eq!(Geometry::new(2e38, 0.0, 0.0), Err(Error::LengthOutOfRange));
        assert_eq!(Geometry::new(1e-4, 0.0, 0.0), Err(Error::LengthOutOfRange));
        assert!(Geometry::new(MIN_CELL_SIZE, 0.0, 0.0).is_ok());
        assert!(Geometry::new(MAX_CELL_SIZE, 0.0, 0.0).is_ok());
        assert_eq!(
            Geometry::new(0.1, 5e5, 4.2e6),
            Err(Error::CoordinateOutOfRange)
        );
        assert!(Geometry::new(0.1, -6553.0, 6553.0).is_ok());
        assert_eq!(
            Geometry::new(0.1, 0.0, 6554.0),
            Err(Error::CoordinateOutOfRange)
        );
        assert_eq!(Geometry::new(f32::NAN, 0.0, 0.0), Err(Error::NonFinite));
        assert_eq!(Geometry::new(-0.1, 0.0, 0.0), Err(Error::NonPositiveLength));
    }

    #[test]
    fn slice_dimensions_are_checked() {
        let mut cells = [0.5f32; 6];
        assert!(GridViewMut::from_slice(&mut cells, 3, 2, geo(), Clamp::PAPER).is_ok());
        assert_eq!(
            GridView::from_slice(&cells, 4, 2, geo(), Clamp::PAPER).map(|_| ()),
            Err(Error::InvalidDimensions)
        );
        assert_eq!(
            GridView::<f32>::from_slice(&[], 0, 0, geo(), Clamp::PAPER).map(|_| ()),
            Err(Error::InvalidDimensions)
        );
    }
}
