//! What a robot asks its local map to avoid collisions, on any map (a fixed
//! [`crate::Grid`], a [`crate::RollingGrid`]'s window, any [`GridView`]):
//!
//! - [`GridView::cast`]: walk the cells along a heading (exact grid
//!   traversal, Amanatides & Woo 1987) to the first cell at or above an
//!   occupied threshold, counting the free and unknown cells crossed on the
//!   way. Work: one visited cell per cell the ray crosses, at most
//!   `2 + max_range·(|cos θ| + |sin θ|)/Cs` of them; per cell one read, two
//!   comparisons and one addition.
//! - [`GridView::clearance`]: the nearest cell at or above an occupied
//!   threshold within a radius of a point, visiting the cells in square
//!   rings around the point's cell, nearest ring first, and stopping as soon
//!   as no farther ring can hold a nearer cell. Work: at most `(2k + 1)²`
//!   cells for `k = ⌈radius/Cs⌉ + 1`; per cell one read and a comparison,
//!   and for an occupied cell its distance (a square root).
//!
//! Both read cells as every query does (held in the map's clamp, NaN as
//! unknown) and use the map's own indices. Distances are in metres, f32;
//! within the map's reach (`MAX_COORDINATE_CELLS`) they are exact to a few
//! units in the last place of the coordinates (tested against brute force).

use crate::Error;
use crate::cell::Cell;
use crate::grid::GridView;
use crate::pose::Pose;
use crate::quality::Thresholds;

/// Why a [`GridView::cast`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CastEnd {
    /// At a cell at or above the occupied threshold ([`CastHit::cell`]).
    Occupied,
    /// At `max_range` without meeting one.
    MaxRange,
    /// At the map's edge (for a rolling map, the window's) before
    /// `max_range`.
    OffMap,
}

/// The result of [`GridView::cast`]. 28 bytes on a 32-bit target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CastHit {
    /// Distance along the ray from its origin, metres: to where it enters
    /// the occupied cell (0 if the origin's own cell is occupied), to
    /// `max_range`, or to the map's edge.
    pub distance: f32,
    /// The occupied cell, `(ix, iy)` of the map (`None` unless
    /// [`CastEnd::Occupied`]).
    pub cell: Option<(usize, usize)>,
    /// Cells crossed before the end with `p <= free_at`.
    pub crossed_free: usize,
    /// Cells crossed before the end that are neither free nor occupied.
    pub crossed_unknown: usize,
    /// Why the cast stopped.
    pub end: CastEnd,
}

/// The result of [`GridView::clearance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Distance from the point to the nearest point of the occupied cell,
    /// metres (0 if the point lies in it).
    pub distance: f32,
    /// The occupied cell, `(ix, iy)` of the map.
    pub cell: (usize, usize),
}

fn check_threshold(t: f32) -> Result<(), Error> {
    crate::bayes::check_probability(t)
}

impl<C: Cell> GridView<'_, C> {
    /// Cast a ray from `from` (its position and heading `theta`) for at most
    /// `max_range` metres; see the [module docs](crate::query). A cell is
    /// occupied if `p >= thresholds.occupied_at`, free if `p <=
    /// thresholds.free_at`, unknown otherwise. The origin's own cell is the
    /// first visited.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN or infinite pose or range,
    /// [`Error::NegativeRange`] for `max_range < 0`,
    /// [`Error::InvalidProbability`] for thresholds not in `[0, 1]` or not
    /// `free_at < occupied_at`, [`Error::PoseOffMap`] if `from` is outside
    /// the map.
    ///
    /// # Examples
    /// ```
    /// use cpm::{Geometry, Grid, Pose, query::CastEnd, quality::Thresholds};
    /// let mut cells = [0.5f32; 16 * 4];
    /// cells[16 + 10] = 0.9; // cell (10, 1)
    /// let g = Geometry::new(0.1, 0.0, 0.0)?;
    /// let map = cpm::GridView::from_slice(&cells, 16, 4, g, cpm::Clamp::PAPER)?;
    /// let hit = map.cast(Pose::new(0.15, 0.15, 0.0), 5.0, Thresholds::DEFAULT)?;
    /// assert_eq!(hit.end, CastEnd::Occupied);
    /// assert_eq!(hit.cell, Some((10, 1)));
    /// assert!((hit.distance - 0.85).abs() < 1e-5);
    /// assert_eq!(hit.crossed_unknown, 9);
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn cast(
        &self,
        from: Pose,
        max_range: f32,
        thresholds: Thresholds,
    ) -> Result<CastHit, Error> {
        from.check()?;
        if !max_range.is_finite() {
            return Err(Error::NonFinite);
        }
        if max_range < 0.0 {
            return Err(Error::NegativeRange);
        }
        let (occupied_at, free_at) = (thresholds.occupied_at, thresholds.free_at);
        check_threshold(occupied_at)?;
        check_threshold(free_at)?;
        if free_at >= occupied_at {
            return Err(Error::InvalidProbability);
        }
        let (ix, iy) = self.cell_of(from.x, from.y).ok_or(Error::PoseOffMap)?;
        let g = self.geometry();
        let cs = g.cell_size();
        // The origin within its cell, in cells (in [0, 1] up to rounding).
        let fx = (from.x - g.origin_x()) / cs - ix as f32;
        let fy = (from.y - g.origin_y()) / cs - iy as f32;
        let (s, c) = crate::pose::sincos(from.theta);
        // Per axis: the step, the distance to the first boundary and the
        // distance between boundaries, in metres along the ray.
        let axis = |d: f32, f: f32| -> (i64, f32, f32) {
            if d > 0.0 {
                (1, (1.0 - f).max(0.0) * cs / d, cs / d)
            } else if d < 0.0 {
                (-1, f.max(0.0) * cs / -d, cs / -d)
            } else {
                (0, f32::INFINITY, f32::INFINITY)
            }
        };
        let (sx, mut tx, dx) = axis(c, fx);
        let (sy, mut ty, dy) = axis(s, fy);
        let (w, h) = (self.width() as i64, self.height() as i64);
        let (mut cx, mut cy) = (ix as i64, iy as i64);
        let mut t_enter = 0.0f32;
        let mut hit = CastHit {
            distance: 0.0,
            cell: None,
            crossed_free: 0,
            crossed_unknown: 0,
            end: CastEnd::MaxRange,
        };
        // At most this many cells: the ray crosses one boundary per step.
        let bound = 2.0 + max_range * (libm::fabsf(c) + libm::fabsf(s)) / cs;
        let steps = if bound < 1.0e9 {
            bound as usize
        } else {
            1_000_000_000
        };
        for _ in 0..=steps {
            // (cx, cy) is on the map here.
            let p = self.probability(cx as usize, cy as usize).unwrap_or(0.5);
            if p >= occupied_at {
                hit.distance = t_enter;
                hit.cell = Some((cx as usize, cy as usize));
                hit.end = CastEnd::Occupied;
                return Ok(hit);
            }
            if p <= free_at {
                hit.crossed_free += 1;
            } else {
                hit.crossed_unknown += 1;
            }
            // The next cell: across the nearer boundary.
            if tx < ty {
                t_enter = tx;
                tx += dx;
                cx += sx;
            } else {
                t_enter = ty;
                ty += dy;
                cy += sy;
            }
            if t_enter > max_range {
                break;
            }
            if cx < 0 || cy < 0 || cx >= w || cy >= h {
                hit.distance = t_enter;
                hit.end = CastEnd::OffMap;
                return Ok(hit);
            }
        }
        hit.distance = max_range;
        hit.end = CastEnd::MaxRange;
        Ok(hit)
    }

    /// The nearest cell with `p >= occupied_at` whose square lies within
    /// `radius` metres of world point `(x, y)`, and its distance (to the
    /// nearest point of the cell); `None` if there is none within the
    /// radius on the map. See the [module docs](crate::query) for the cost.
    /// Of cells at the same distance, the first in ring order.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or ∞, [`Error::NegativeRange`] for
    /// `radius < 0`, [`Error::InvalidProbability`] for a threshold outside
    /// `[0, 1]`, [`Error::PoseOffMap`] if the point is outside the map.
    ///
    /// # Examples
    /// ```
    /// use cpm::{Geometry, GridView};
    /// let mut cells = [0.5f32; 8 * 8];
    /// cells[3 * 8 + 6] = 0.9; // cell (6, 3)
    /// let map = GridView::from_slice(&cells, 8, 8, Geometry::new(0.1, 0.0, 0.0)?, cpm::Clamp::PAPER)?;
    /// let near = map.clearance(0.35, 0.35, 1.0, 0.65)?.unwrap();
    /// assert_eq!(near.cell, (6, 3));
    /// assert!((near.distance - 0.25).abs() < 1e-6);
    /// assert_eq!(map.clearance(0.35, 0.35, 0.2, 0.65)?, None);
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn clearance(
        &self,
        x: f32,
        y: f32,
        radius: f32,
        occupied_at: f32,
    ) -> Result<Option<Clearance>, Error> {
        if !x.is_finite() || !y.is_finite() || !radius.is_finite() {
            return Err(Error::NonFinite);
        }
        if radius < 0.0 {
            return Err(Error::NegativeRange);
        }
        check_threshold(occupied_at)?;
        let (ix, iy) = self.cell_of(x, y).ok_or(Error::PoseOffMap)?;
        let g = self.geometry();
        let cs = g.cell_size();
        // The point in the map's cell units.
        let px = (x - g.origin_x()) / cs;
        let py = (y - g.origin_y()) / cs;
        let (w, h) = (self.width() as i64, self.height() as i64);
        let (ix, iy) = (ix as i64, iy as i64);
        let rings = libm::ceilf(radius / cs) as i64 + 1;
        let reach = w.max(h);
        let mut best: Option<Clearance> = None;
        let visit = |cx: i64, cy: i64, best: &mut Option<Clearance>| {
            if cx < 0 || cy < 0 || cx >= w || cy >= h {
                return;
            }
            let p = self.probability(cx as usize, cy as usize).unwrap_or(0.5);
            if p < occupied_at {
                return;
            }
            let ex = gap(px, cx as f32);
            let ey = gap(py, cy as f32);
            let d = libm::sqrtf(ex * ex + ey * ey) * cs;
            if d <= radius && best.is_none_or(|b| d < b.distance) {
                *best = Some(Clearance {
                    distance: d,
                    cell: (cx as usize, cy as usize),
                });
            }
        };
        for k in 0..=rings.min(reach) {
            // Every cell of ring k is at least (k − 1)·Cs from the point.
            if best.is_some_and(|b| (k - 1) as f32 * cs > b.distance) {
                break;
            }
            if k == 0 {
                visit(ix, iy, &mut best);
                continue;
            }
            for d in -k..=k {
                visit(ix + d, iy - k, &mut best);
                visit(ix + d, iy + k, &mut best);
            }
            for d in (1 - k)..k {
                visit(ix - k, iy + d, &mut best);
                visit(ix + k, iy + d, &mut best);
            }
        }
        Ok(best)
    }
}

/// Distance, in cells, from coordinate `p` to the cell `[c, c + 1)`.
fn gap(p: f32, c: f32) -> f32 {
    if p < c {
        c - p
    } else if p > c + 1.0 {
        p - (c + 1.0)
    } else {
        0.0
    }
}
