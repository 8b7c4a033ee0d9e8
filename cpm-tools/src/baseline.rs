//! A ray-casting log-odds mapper, the textbook baseline that `cpm` is
//! compared with. It is **not** part of `cpm`: it treats a beam as a line,
//! walks the cells the line crosses with Bresenham's algorithm, adds
//! [`L_FREE`] to each cell before the echo and [`L_OCC`] to the echo's cell,
//! and clamps to `±`[`L_MAX`]. Cells are log-odds in this module's own
//! buffer (nothing here touches `cpm`'s cells).
//!
//! Cost per beam: one add per crossed cell, about `range / cell_size`.

use cpm::{Geometry, Pose};

use crate::mapio::Occupancy;

/// Log-odds added to a cell the beam passed through (p ≈ 0.40).
pub const L_FREE: f32 = -0.4;
/// Log-odds added to the cell of the echo (p ≈ 0.70).
pub const L_OCC: f32 = 0.85;
/// Clamp of the log-odds (p within about 0.0067 of 0 and 1).
pub const L_MAX: f32 = 5.0;

/// The baseline map.
#[derive(Debug, Clone)]
pub struct RayMap {
    width: usize,
    height: usize,
    geometry: Geometry,
    log_odds: Vec<f32>,
    free: f32,
    occupied: f32,
}

impl RayMap {
    /// An unknown map (all log-odds 0); `None` for a zero or overflowing
    /// size.
    pub fn new(width: usize, height: usize, geometry: Geometry) -> Option<Self> {
        Self::with_log_odds(width, height, geometry, L_FREE, L_OCC)
    }

    /// The same mapper with other increments: `free` added to each crossed
    /// cell, `occupied` to the echo's cell (still clamped to ±[`L_MAX`]).
    /// Not the baseline: for measuring how the baseline's constants matter
    /// (`docs/REALDATA.md`). `None` as [`RayMap::new`], or for a non-finite
    /// increment.
    pub fn with_log_odds(
        width: usize,
        height: usize,
        geometry: Geometry,
        free: f32,
        occupied: f32,
    ) -> Option<Self> {
        let len = width.checked_mul(height).filter(|&n| n > 0)?;
        (free.is_finite() && occupied.is_finite()).then(|| RayMap {
            width,
            height,
            geometry,
            log_odds: vec![0.0; len],
            free,
            occupied,
        })
    }

    /// The increments `(free, occupied)` this map adds.
    pub fn log_odds(&self) -> (f32, f32) {
        (self.free, self.occupied)
    }

    fn cell(&self, x: f32, y: f32) -> (i64, i64) {
        let g = self.geometry;
        let fx = ((x - g.origin_x()) / g.cell_size()).floor();
        let fy = ((y - g.origin_y()) / g.cell_size()).floor();
        // Saturating float-to-int casts: a far point is simply off the map.
        (fx as i64, fy as i64)
    }

    /// The cell holding world point `(x, y)`; `None` off the map or for
    /// NaN.
    pub fn cell_of(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        let (ix, iy) = self.cell(x, y);
        let (ix, iy) = (usize::try_from(ix).ok()?, usize::try_from(iy).ok()?);
        (ix < self.width && iy < self.height && x.is_finite() && y.is_finite()).then_some((ix, iy))
    }

    fn add(&mut self, ix: i64, iy: i64, l: f32) {
        let (Ok(ix), Ok(iy)) = (usize::try_from(ix), usize::try_from(iy)) else {
            return;
        };
        if ix >= self.width || iy >= self.height {
            return;
        }
        if let Some(c) = self.log_odds.get_mut(iy * self.width + ix) {
            *c = (*c + l).clamp(-L_MAX, L_MAX);
        }
    }

    /// Apply one beam from `sensor` along its heading, `range` metres long;
    /// `echo`: whether its end is an obstacle (else the whole ray is free).
    /// Non-finite input is ignored.
    pub fn update(&mut self, sensor: Pose, range: f32, echo: bool) {
        if !sensor.is_finite() || !range.is_finite() || range < 0.0 {
            return;
        }
        // No ray is longer than the map's perimeter: this bounds the walk.
        let range = range.min((self.width + self.height) as f32 * self.geometry.cell_size());
        let (x1, y1) = (
            sensor.x + range * sensor.theta.cos(),
            sensor.y + range * sensor.theta.sin(),
        );
        let (mut x, mut y) = self.cell(sensor.x, sensor.y);
        let (ex, ey) = self.cell(x1, y1);
        let (dx, dy) = ((ex - x).abs(), -(ey - y).abs());
        let (sx, sy) = (if x < ex { 1 } else { -1 }, if y < ey { 1 } else { -1 });
        let mut err = dx + dy;
        // Bounded by the line's length in cells.
        for _ in 0..=(dx - dy) {
            if x == ex && y == ey {
                break;
            }
            self.add(x, y, self.free);
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
        self.add(ex, ey, if echo { self.occupied } else { self.free });
    }
}

impl Occupancy for RayMap {
    fn width(&self) -> usize {
        self.width
    }
    fn height(&self) -> usize {
        self.height
    }
    fn geometry(&self) -> Geometry {
        self.geometry
    }
    fn probability(&self, ix: usize, iy: usize) -> Option<f32> {
        if ix >= self.width || iy >= self.height {
            return None;
        }
        let l = *self.log_odds.get(iy * self.width + ix)?;
        Some(1.0 / (1.0 + (-l).exp()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_beam_frees_its_path_and_marks_its_end() {
        let mut m = RayMap::new(40, 40, Geometry::new(0.1, 0.0, 0.0).unwrap()).unwrap();
        for _ in 0..3 {
            m.update(Pose::new(0.55, 0.55, 0.0), 2.0, true);
        }
        assert!(m.probability(5, 5).unwrap() < 0.3);
        assert!(m.probability(15, 5).unwrap() < 0.3);
        assert!(m.probability(25, 5).unwrap() > 0.8);
        assert_eq!(m.probability(30, 5), Some(0.5));
        // Diagonal, and a ray leaving the map, do not panic.
        m.update(Pose::new(0.05, 0.05, 0.785), 100.0, false);
        assert!(m.probability(20, 20).unwrap() < 0.5);
        m.update(Pose::new(0.05, 0.05, 0.0), f32::NAN, true);
        assert_eq!(m.log_odds(), (L_FREE, L_OCC));
        // Other increments: one echo at +0.6 stays below map_server's 0.65.
        let mut w = RayMap::with_log_odds(40, 40, Geometry::new(0.1, 0.0, 0.0).unwrap(), -0.2, 0.6)
            .unwrap();
        w.update(Pose::new(0.55, 0.55, 0.0), 2.0, true);
        let p = w.probability(25, 5).unwrap();
        assert!(p > 0.64 && p < 0.65, "{p}");
        assert!(
            RayMap::with_log_odds(4, 4, Geometry::new(0.1, 0.0, 0.0).unwrap(), f32::NAN, 1.0)
                .is_none()
        );
    }
}
