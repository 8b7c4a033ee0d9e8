//! Applying one reading to the global map (paper §3.3): place the pattern at
//! the sensor's pose, classify each covered global cell (Eq. 2), take its
//! occupancy (Eq. 3) and fuse it (Eq. 5).
//!
//! **Which cells are visited.** The grid is scanned row by row; in each row
//! only the cells whose centre can take a non-zero pattern value are
//! visited: the cone, cut at `min(r, S + Cs/2)` (cells farther than
//! `S + Cs/2` are unknown and unchanged), dilated by `(Cs + h)/√2` (a
//! centre that far from the cone can still round to a lattice entry whose
//! cell overlaps it). That region is bounded by a convex polygon around the
//! cone, and its extent on each row is computed from the polygon's edges.
//! The work per reading is therefore proportional to the cells the pattern
//! covers (about `1.5×` for the paper's sonar at 10 cm; see the README),
//! never to the map size.
//!
//! **Per visited cell**: the centre's sensor-frame coordinates `(u, v)`
//! (two multiply-adds from the row's start), one table load (nearest lattice
//! entry), `Dc² = u² + v²` against the reading's bands, one add and a clamp.
//! No square root, logarithm, division or branch on memory contents.
//!
//! **Classification uses the global cell's own centre.** Eq. 2 is evaluated
//! with `Dc` the exact distance from the sensor to the centre of the global
//! cell being updated; only `Occup0` comes from the pattern. This choice keeps
//! the obstacle arc where the echo put it whatever the sensor's heading, and
//! the interpolation error confined to the cone's edges.
//!
//! Cells that would be changed but lie outside the map are skipped and
//! counted in [`Update::off_map`].

use crate::classify::{Bands, Reading};
use crate::grid::GridViewMut;
use crate::pattern::PatternRef;
use crate::{Error, Pattern, Pose};

/// What one reading did to the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Update {
    /// Cells of the map that the reading changed the evidence of (free or
    /// occupied, inside the cone).
    pub updated: usize,
    /// Cells the reading would have changed but that lie off the map.
    pub off_map: usize,
    /// How the reading was read.
    pub outcome: Outcome,
}

/// How a reading was interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Outcome {
    /// An echo inside the sensor's range.
    #[default]
    Echo,
    /// No echo: the whole cone was marked free.
    NoEcho,
    /// Below the minimum range and ignored: nothing changed.
    BelowMinRange,
}

impl GridViewMut<'_> {
    /// Apply one reading `reading` (metres) of a sensor at world pose
    /// `sensor` whose pattern is `pattern`: Eq. 2, 3 and 5 on every global
    /// cell the cone covers.
    ///
    /// Work: proportional to the cells covered (see the module docs); stack:
    /// under 300 bytes.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN/∞ pose or reading,
    /// [`Error::NegativeRange`], [`Error::CellSizeMismatch`] if the pattern
    /// was built for another cell size, [`Error::PoseOffMap`] if the sensor
    /// is outside the map. The map is unchanged on error.
    pub fn update<const N: usize>(
        &mut self,
        pattern: &Pattern<N>,
        sensor: Pose,
        reading: f32,
    ) -> Result<Update, Error> {
        let pattern = pattern.as_ref();
        let reading = check(&pattern, self, &sensor, reading)?;
        Ok(apply(&pattern, self, &sensor, reading))
    }
}

/// The largest number of arc vertices of the polygon bounding the cone.
const MAX_ARC: usize = 9;

/// The shape of a convex polygon containing a sector of unit radius on the
/// +x axis: arc vertices at angles `−half + k·step`, pushed out by
/// `1 / cos(step/2)` so that every chord is tangent to the arc. Computed once
/// per pattern; a reading only rotates and scales it (no trigonometry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FanShape {
    dirs: [(f32, f32); MAX_ARC],
    len: usize,
}

impl FanShape {
    pub(crate) const EMPTY: FanShape = FanShape {
        dirs: [(0.0, 0.0); MAX_ARC],
        len: 0,
    };

    /// For a sector of half-angle `half` (`0 < half <= π/2`).
    pub(crate) fn new(half: f32) -> Self {
        // At most 8 arc steps of at most π/8 each.
        let steps = libm::ceilf(2.0 * half / (core::f32::consts::PI / 8.0))
            .max(1.0)
            .min(8.0);
        let step = 2.0 * half / steps;
        let outer = 1.0 / libm::cosf(0.5 * step);
        let mut dirs = [(0.0, 0.0); MAX_ARC];
        let n = steps as usize + 1;
        for (k, d) in dirs.iter_mut().take(n).enumerate() {
            let (s, c) = libm::sincosf(-half + k as f32 * step);
            *d = (outer * c, outer * s);
        }
        FanShape { dirs, len: n }
    }
}

/// `min` and `max` as single `minss` / `maxss`: NaN handling is not needed
/// here (the scan's inputs are validated) and `f32::min` costs five
/// instructions on x86.
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// One edge of the polygon, from its lower end `(x0, y0)` to `y1 >= y0`.
#[derive(Debug, Clone, Copy, Default)]
struct Edge {
    y0: f32,
    y1: f32,
    x0: f32,
    /// `dx/dy`, 0 for a horizontal edge (its ends are covered by the
    /// neighbouring edges).
    slope: f32,
}

/// The polygon of a [`FanShape`] placed in the world (apex, then the arc),
/// as edges ready for per-row intersection without divisions.
struct Fan {
    edges: [Edge; MAX_ARC + 1],
    len: usize,
    y_lo: f32,
    y_hi: f32,
}

impl Fan {
    fn new(shape: &FanShape, apex: (f32, f32), (sin, cos): (f32, f32), radius: f32) -> Self {
        let mut pts = [apex; MAX_ARC + 1];
        for (p, d) in pts
            .iter_mut()
            .skip(1)
            .zip(shape.dirs.iter().take(shape.len))
        {
            *p = (
                apex.0 + radius * (cos * d.0 - sin * d.1),
                apex.1 + radius * (sin * d.0 + cos * d.1),
            );
        }
        let len = shape.len + 1;
        let mut fan = Fan {
            edges: [Edge::default(); MAX_ARC + 1],
            len,
            y_lo: f32::INFINITY,
            y_hi: f32::NEG_INFINITY,
        };
        let pts = pts.get(..len).unwrap_or(&[]);
        let mut prev = pts.last().copied().unwrap_or_default();
        for (edge, &a) in fan.edges.iter_mut().zip(pts) {
            let (lo, hi) = if a.1 <= prev.1 { (a, prev) } else { (prev, a) };
            let dy = hi.1 - lo.1;
            *edge = Edge {
                y0: lo.1,
                y1: hi.1,
                x0: lo.0,
                slope: if dy > 0.0 { (hi.0 - lo.0) / dy } else { 0.0 },
            };
            fan.y_lo = fmin(fan.y_lo, a.1);
            fan.y_hi = fmax(fan.y_hi, a.1);
            prev = a;
        }
        fan
    }

    /// The x-extent of the polygon within the strip `y_lo <= y <= y_hi`:
    /// each edge's part inside the strip, evaluated at its two ends.
    #[inline]
    fn strip_extent(&self, y_lo: f32, y_hi: f32) -> Option<(f32, f32)> {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for e in self.edges.iter().take(self.len) {
            if e.y1 < y_lo || e.y0 > y_hi {
                continue;
            }
            let xa = e.x0 + (fmax(y_lo, e.y0) - e.y0) * e.slope;
            let xb = e.x0 + (fmin(y_hi, e.y1) - e.y0) * e.slope;
            lo = fmin(lo, fmin(xa, xb));
            hi = fmax(hi, fmax(xa, xb));
        }
        (lo <= hi).then_some((lo, hi))
    }
}

/// Check a single-sensor update: finite pose on the map, matching cell size,
/// valid reading.
pub(crate) fn check(
    pattern: &PatternRef<'_>,
    grid: &GridViewMut<'_>,
    sensor: &Pose,
    reading: f32,
) -> Result<Reading, Error> {
    sensor.check()?;
    check_cell_size(pattern, grid)?;
    let reading = Reading::new(reading, &pattern.meta.fov)?;
    grid.layout()
        .cell_of(sensor.x, sensor.y)
        .ok_or(Error::PoseOffMap)?;
    Ok(reading)
}

pub(crate) fn check_cell_size(
    pattern: &PatternRef<'_>,
    grid: &GridViewMut<'_>,
) -> Result<(), Error> {
    if pattern.meta.cell_size == grid.layout().geometry.cell_size() {
        Ok(())
    } else {
        Err(Error::CellSizeMismatch)
    }
}

/// `floor(f)` as an integer, `f` clamped into `[lo, hi]` first (NaN becomes
/// `lo`), so the cast is exact. Inline integer arithmetic: `libm::floorf` is
/// a software routine and this runs twice per row.
#[inline(always)]
fn floor_index(f: f32, lo: i64, hi: i64) -> i64 {
    let f = if f > lo as f32 { f } else { lo as f32 };
    let f = if f < hi as f32 { f } else { hi as f32 };
    let t = f as i64;
    if (t as f32) > f { t - 1 } else { t }
}

/// `ceil(f)` as an integer, clamped like [`floor_index`] but with NaN
/// becoming `hi`, so that a NaN range `ceil_index..=floor_index` is empty.
#[inline(always)]
fn ceil_index(f: f32, lo: i64, hi: i64) -> i64 {
    -floor_index(-f, -hi, -lo)
}

/// Apply a validated reading. Infallible; visits only cells near the cone.
pub(crate) fn apply(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_>,
    sensor: &Pose,
    reading: Reading,
) -> Update {
    let outcome = match reading {
        Reading::Echo(_) => Outcome::Echo,
        Reading::NoEcho => Outcome::NoEcho,
        Reading::Ignored => Outcome::BelowMinRange,
    };
    let mut update = Update {
        outcome,
        ..Update::default()
    };
    let meta = pattern.meta;
    let cs = meta.cell_size;
    let Some(bands) = Bands::new(reading, cs) else {
        return update;
    };
    let layout = *grid.layout();
    let (width, height) = (layout.width as i64, layout.height as i64);
    let (x0, y0) = (layout.geometry.origin_x(), layout.geometry.origin_y());
    let clamp = layout.clamp;
    let (sin, cos) = libm::sincosf(sensor.theta);

    // A lattice entry is non-zero only if its Cs-cell meets the cone, and a
    // global centre takes the entry within h/2 of it (per sensor axis): the
    // centres to visit lie within the cone dilated by the sensor-aligned
    // square of half-side t = (Cs + h)/2, whose world bounding box has
    // half-side `margin`. Radially, nothing beyond `radius` can change.
    let t = 0.5 * (cs + meta.spacing);
    let margin = t * (cos.abs() + sin.abs());
    let support = meta.fov.max_range() + t * core::f32::consts::SQRT_2;
    let radius = support.min(bands.reach());
    let radius2 = radius * radius;
    let fan = Fan::new(
        &meta.fan,
        (sensor.x, sensor.y),
        (sin, cos),
        meta.fov.max_range(),
    );
    let (fy_lo, fy_hi) = (fan.y_lo, fan.y_hi);
    // Rows and columns beyond this many cells from the map are never visited,
    // which bounds the work for a sensor mounted far off a robot at the edge.
    let slack = ((support + margin) / cs + 2.0).min(1.0e7) as i64;
    let iy_lo = ceil_index((fy_lo - margin - y0) / cs - 0.5, -slack, height + slack);
    let iy_hi = floor_index((fy_hi + margin - y0) / cs - 0.5, -slack - 1, height + slack);

    let (du, dv) = (cs * cos, -cs * sin);
    let dx0 = x0 + 0.5 * cs - sensor.x;
    let table = pattern.table();
    let cells = grid.cells_mut();

    for iy in iy_lo..=iy_hi {
        let yc = y0 + (iy as f32 + 0.5) * cs;
        let dy = yc - sensor.y;
        let chord2 = radius2 - dy * dy;
        if chord2 <= 0.0 {
            continue;
        }
        let Some((xa, xb)) = fan.strip_extent(yc - margin, yc + margin) else {
            continue;
        };
        let chord = libm::sqrtf(chord2);
        let xa = fmax(xa - margin, sensor.x - chord);
        let xb = fmin(xb + margin, sensor.x + chord);
        let ix_lo = ceil_index((xa - x0) / cs - 0.5, -slack, width + slack);
        let ix_hi = floor_index((xb - x0) / cs - 0.5, -slack - 1, width + slack);
        if ix_lo > ix_hi {
            continue;
        }
        // Sensor-frame coordinates of the centre of cell ix of this row are
        // (u0 + ix·du, v0 + ix·dv): exact products, no accumulated drift.
        let u0 = dx0 * cos + dy * sin;
        let v0 = -dx0 * sin + dy * cos;
        let cell_value = |fx: f32| {
            let (u, v) = (u0 + fx * du, v0 + fx * dv);
            bands.log_odds(u * u + v * v, table.lookup(u, v))
        };
        let row_on_map = iy >= 0 && iy < height;
        let (a, b) = if row_on_map {
            (ix_lo.max(0), ix_hi.min(width - 1))
        } else {
            (ix_hi + 1, ix_hi)
        };
        // Off-map parts of the row: count only.
        for ix in (ix_lo..a.min(ix_hi + 1)).chain((b + 1).max(ix_lo)..=ix_hi) {
            update.off_map += usize::from(cell_value(ix as f32) != 0.0);
        }
        if a > b {
            continue;
        }
        let start = (iy * width + a) as usize;
        let end = (iy * width + b) as usize;
        let Some(row) = cells.get_mut(start..=end) else {
            continue;
        };
        let mut fx = a as f32;
        for cell in row {
            let l = cell_value(fx);
            *cell = clamp.fuse(*cell, l);
            update.updated += usize::from(l != 0.0);
            fx += 1.0;
        }
    }
    update
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_rounding() {
        for (f, fl, ce) in [
            (0.0f32, 0, 0),
            (0.5, 0, 1),
            (-0.5, -1, 0),
            (-1.0, -1, -1),
            (3.0, 3, 3),
            (1e20, 100, 100),
            (f32::NAN, -100, 100),
        ] {
            assert_eq!(floor_index(f, -100, 100), fl, "floor {f}");
            assert_eq!(ceil_index(f, -100, 100), ce, "ceil {f}");
        }
    }

    #[test]
    fn fan_contains_the_sector() {
        for (theta, half) in [
            (0.0f32, 0.1745f32),
            (1.0, 0.01),
            (2.5, core::f32::consts::FRAC_PI_2),
            (-2.0, 0.7),
        ] {
            let fan = Fan::new(&FanShape::new(half), (1.0, 2.0), libm::sincosf(theta), 2.0);
            for k in 0..=20 {
                let a = theta - half + 2.0 * half * k as f32 / 20.0;
                for rr in [0.0f32, 0.5, 1.0, 1.999] {
                    let p = (1.0 + rr * libm::cosf(a), 2.0 + rr * libm::sinf(a));
                    let (lo, hi) = fan.strip_extent(p.1 - 1e-4, p.1 + 1e-4).unwrap();
                    assert!(
                        p.0 >= lo - 1e-4 && p.0 <= hi + 1e-4,
                        "{theta} {half} {p:?} {lo} {hi}"
                    );
                }
            }
        }
    }
}
