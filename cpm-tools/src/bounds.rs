//! The map a log needs: the world rectangle its poses and beams cover.
//!
//! Give it every sensor pose and every beam's end point (the beam clipped to
//! the range that will be mapped), then ask [`Bounds::grid`] for the
//! geometry and size of a map that holds them with a margin. The map's
//! lower-left corner is snapped to a multiple of the cell size, so two maps
//! of the same log at the same cell size share a lattice.

use std::fmt;

use cpm::{Geometry, Pose};

/// Largest side, in cells, that [`Bounds::grid`] accepts (2¹⁴ = 16 384: a
/// 1 GiB map of `f32`). Larger is almost certainly a bad pose or a cell size
/// typed in the wrong unit.
pub const MAX_SIDE: usize = 1 << 14;

/// Why no map could be sized.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum BoundsError {
    /// No point was added.
    Empty,
    /// The cell size or margin is NaN, infinite, or not positive (margin:
    /// negative).
    BadArgument,
    /// The map would have more than [`MAX_SIDE`] (or the caller's limit)
    /// cells on a side.
    TooLarge {
        /// Cells along x.
        width: f64,
        /// Cells along y.
        height: f64,
        /// The limit, cells a side.
        limit: usize,
        /// The rectangle, `[min_x, min_y, max_x, max_y]` metres.
        rect: [f64; 4],
    },
    /// `cpm` refused the geometry.
    Geometry(cpm::Error),
}

impl fmt::Display for BoundsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BoundsError::Empty => f.write_str("no pose or beam to size the map from"),
            BoundsError::BadArgument => {
                f.write_str("the cell size must be positive and the margin non-negative")
            }
            BoundsError::TooLarge {
                width,
                height,
                limit,
                rect: [x0, y0, x1, y1],
            } => write!(
                f,
                "the map would be {width:.0} x {height:.0} cells (x {x0:.1} .. {x1:.1} m, y {y0:.1} .. {y1:.1} m), more than {limit} a side"
            ),
            BoundsError::Geometry(e) => write!(f, "invalid geometry: {e}"),
        }
    }
}

impl std::error::Error for BoundsError {}

/// An axis-aligned world rectangle, grown point by point. Non-finite points
/// are ignored.
///
/// # Examples
/// ```
/// use cpm::Pose;
/// use cpm_tools::Bounds;
/// let mut b = Bounds::new();
/// b.add_beam(Pose::new(1.0, 1.0, 0.0), 0.0, 4.0); // sensor and end point (5, 1)
/// let (g, w, h) = b.grid(0.5, 1.0)?;
/// assert_eq!((g.origin_x(), g.origin_y()), (0.0, 0.0));
/// assert_eq!((w, h), (13, 5));
/// # Ok::<(), cpm_tools::BoundsError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bounds {
    rect: Option<[f64; 4]>,
}

impl Bounds {
    /// Empty bounds.
    pub fn new() -> Self {
        Bounds { rect: None }
    }

    /// Grow to hold the point `(x, y)`.
    pub fn add_point(&mut self, x: f64, y: f64) {
        if !x.is_finite() || !y.is_finite() {
            return;
        }
        self.rect = Some(match self.rect {
            None => [x, y, x, y],
            Some([x0, y0, x1, y1]) => [x0.min(x), y0.min(y), x1.max(x), y1.max(y)],
        });
    }

    /// Grow to hold a sensor at `sensor` and the end of its beam at `angle`
    /// radians from its heading, `range` metres long.
    pub fn add_beam(&mut self, sensor: Pose, angle: f32, range: f32) {
        let (x, y) = (f64::from(sensor.x), f64::from(sensor.y));
        self.add_point(x, y);
        let a = f64::from(sensor.theta) + f64::from(angle);
        let r = f64::from(range);
        self.add_point(x + r * a.cos(), y + r * a.sin());
    }

    /// `[min_x, min_y, max_x, max_y]`, or `None` if nothing was added.
    pub fn rect(&self) -> Option<[f64; 4]> {
        self.rect
    }

    /// Geometry, width and height of a map with cells of `cell_size` metres
    /// that holds the rectangle grown by `margin` metres on every side.
    ///
    /// # Errors
    /// [`BoundsError::Empty`], [`BoundsError::BadArgument`],
    /// [`BoundsError::TooLarge`] beyond [`MAX_SIDE`] cells a side.
    pub fn grid(
        &self,
        cell_size: f32,
        margin: f32,
    ) -> Result<(Geometry, usize, usize), BoundsError> {
        self.grid_within(cell_size, margin, MAX_SIDE)
    }

    /// [`Bounds::grid`] with at most `max_side` cells a side (and never more
    /// than [`MAX_SIDE`]).
    ///
    /// # Errors
    /// As [`Bounds::grid`], [`BoundsError::TooLarge`] beyond `max_side`.
    pub fn grid_within(
        &self,
        cell_size: f32,
        margin: f32,
        max_side: usize,
    ) -> Result<(Geometry, usize, usize), BoundsError> {
        let [x0, y0, x1, y1] = self.rect.ok_or(BoundsError::Empty)?;
        let cs = f64::from(cell_size);
        let m = f64::from(margin);
        if !(cs.is_finite() && cs > 0.0 && m.is_finite() && m >= 0.0) {
            return Err(BoundsError::BadArgument);
        }
        let ox = ((x0 - m) / cs).floor() * cs;
        let oy = ((y0 - m) / cs).floor() * cs;
        // floor + 1: a point exactly on the far edge still falls in a cell.
        let w = ((x1 + m - ox) / cs).floor() + 1.0;
        let h = ((y1 + m - oy) / cs).floor() + 1.0;
        let max_side = max_side.min(MAX_SIDE);
        let limit = max_side as f64;
        if !(w <= limit && h <= limit) {
            return Err(BoundsError::TooLarge {
                width: w,
                height: h,
                limit: max_side,
                rect: [x0, y0, x1, y1],
            });
        }
        let g = Geometry::new(cell_size, ox as f32, oy as f32).map_err(BoundsError::Geometry)?;
        Ok((g, w as usize, h as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors() {
        assert_eq!(Bounds::new().grid(0.1, 1.0), Err(BoundsError::Empty));
        let mut b = Bounds::new();
        b.add_point(f64::NAN, 0.0);
        assert_eq!(b.rect(), None);
        b.add_point(0.0, 0.0);
        b.add_point(2000.0, 1.0);
        assert_eq!(b.grid(0.0, 1.0), Err(BoundsError::BadArgument));
        assert_eq!(b.grid(0.1, -1.0), Err(BoundsError::BadArgument));
        assert!(matches!(
            b.grid(0.1, 1.0),
            Err(BoundsError::TooLarge { .. })
        ));
        let (_, w, h) = b.grid(0.5, 0.0).unwrap();
        assert_eq!((w, h), (4001, 3));
        assert!(matches!(
            b.grid_within(0.5, 0.0, 4000),
            Err(BoundsError::TooLarge { limit: 4000, .. })
        ));
        assert!(b.grid_within(0.5, 0.0, 4001).is_ok());
    }

    #[test]
    fn every_added_point_is_on_the_map() {
        let mut b = Bounds::new();
        let pts = [(-3.3, 7.1), (12.25, -4.0), (0.0, 0.0), (5.5, 5.5)];
        for (x, y) in pts {
            b.add_point(x, y);
        }
        let (g, w, h) = b.grid(0.3, 0.0).unwrap();
        let map = crate::HeapGrid::new(w, h, g).unwrap();
        let v = map.view().unwrap();
        for (x, y) in pts {
            assert!(v.cell_of(x as f32, y as f32).is_some(), "{x} {y}");
        }
    }
}
