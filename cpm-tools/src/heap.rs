//! A `cpm` map whose size is known only at run time.

use cpm::{Cell, Clamp, Error, Geometry, GridView, GridViewMut};

/// A map of run-time size: a `Vec` of cells (`f32` by default, or
/// [`cpm::P16`] / [`cpm::P8`]) on the heap behind [`GridViewMut::from_slice`].
/// `C::BYTES · width · height` bytes of cells.
///
/// The buffer is opaque: it is only ever read and written through `cpm`'s
/// views, so it stays right whatever representation `cpm` keeps in a cell.
///
/// # Examples
/// ```
/// use cpm::Geometry;
/// use cpm_tools::HeapGrid;
/// let map = HeapGrid::new(300, 200, Geometry::new(0.1, -15.0, -10.0)?)?;
/// assert_eq!(map.view()?.probability(299, 199), Some(0.5));
/// assert_eq!(map.width(), 300);
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct HeapGrid<C: Cell = f32> {
    cells: Vec<C>,
    width: usize,
    height: usize,
    geometry: Geometry,
    clamp: Clamp,
}

impl HeapGrid {
    /// An unknown map of `width × height` `f32` cells with the paper's
    /// clamp.
    ///
    /// # Errors
    /// [`Error::InvalidDimensions`] for a zero or too large side.
    pub fn new(width: usize, height: usize, geometry: Geometry) -> Result<Self, Error> {
        Self::with_clamp(width, height, geometry, Clamp::PAPER)
    }
}

impl<C: Cell> HeapGrid<C> {
    /// An unknown map of `width × height` cells of type `C`, paper's clamp.
    ///
    /// # Errors
    /// [`Error::InvalidDimensions`] for a zero or too large side.
    pub fn with_cells(width: usize, height: usize, geometry: Geometry) -> Result<Self, Error> {
        Self::with_clamp(width, height, geometry, Clamp::PAPER)
    }

    /// An unknown map with the given clamp.
    ///
    /// # Errors
    /// As [`HeapGrid::new`].
    pub fn with_clamp(
        width: usize,
        height: usize,
        geometry: Geometry,
        clamp: Clamp,
    ) -> Result<Self, Error> {
        let len = width.checked_mul(height).ok_or(Error::InvalidDimensions)?;
        let mut map = HeapGrid {
            cells: vec![C::UNKNOWN; len],
            width,
            height,
            geometry,
            clamp,
        };
        map.view_mut()?.clear();
        Ok(map)
    }

    /// Width in cells.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Where the map lies in the world.
    pub fn geometry(&self) -> Geometry {
        self.geometry
    }

    /// The cells, row by row (cell `(ix, iy)` at `iy · width + ix`), as
    /// `cpm` stores them: to hand a cell over whole (a rolling map's
    /// page-out and page-in) without a round trip through `f32`.
    pub fn cells(&self) -> &[C] {
        &self.cells
    }

    /// The cells, mutable; see [`HeapGrid::cells`].
    pub fn cells_mut(&mut self) -> &mut [C] {
        &mut self.cells
    }

    /// A read-only view.
    ///
    /// # Errors
    /// None in practice: the layout was checked by [`HeapGrid::new`]; `cpm`'s
    /// constructor is fallible, so this is too.
    pub fn view(&self) -> Result<GridView<'_, C>, Error> {
        GridView::from_slice(
            &self.cells,
            self.width,
            self.height,
            self.geometry,
            self.clamp,
        )
    }

    /// A mutable view, to update or clear the map.
    ///
    /// # Errors
    /// As [`HeapGrid::view`].
    pub fn view_mut(&mut self) -> Result<GridViewMut<'_, C>, Error> {
        GridViewMut::from_slice(
            &mut self.cells,
            self.width,
            self.height,
            self.geometry,
            self.clamp,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_is_unknown_and_updates() {
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut map = HeapGrid::new(50, 40, g).unwrap();
        assert!(map.view().unwrap().iter().all(|(_, _, p)| p == 0.5));
        let fov = cpm::FieldOfView::new(2.0, 0.3, 0.1).unwrap();
        let p: Box<cpm::Pattern<{ 1 << 12 }>> = Box::new(cpm::Pattern::new(&fov, 0.1, 1).unwrap());
        let u = map
            .view_mut()
            .unwrap()
            .update(&*p, cpm::Pose::new(1.05, 2.05, 0.0), 1.5)
            .unwrap();
        assert!(u.updated > 0);
        let v = map.view().unwrap();
        let (ix, iy) = v.cell_of(2.55, 2.05).unwrap();
        assert!(v.probability(ix, iy).unwrap() > 0.65);
        let (ix, iy) = v.cell_of(1.85, 2.05).unwrap();
        assert!(v.probability(ix, iy).unwrap() < 0.35);
        assert!(HeapGrid::new(0, 3, g).is_err());
        assert!(HeapGrid::new(usize::MAX, 3, g).is_err());
    }
}
