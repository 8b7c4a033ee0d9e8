//! The matching grids: a map resampled to one resolution as a *likelihood
//! field* (how well a wall point fits there), its occupied cells as points,
//! and the max-pyramid of the branch-and-bound search.

use cpm::Geometry;

use crate::mapio::{Class, Occupancy};

/// Likelihood of a wall point one cell (`d` cells in general) from the
/// nearest occupied cell: `exp(−d²/2)` (a Gaussian of one cell), cut off
/// beyond `√5` cells. Index: `d²`.
const KERNEL: [f32; 6] = [1.0, 0.606_530_7, 0.367_879_4, 0.0, 0.135_335_3, 0.082_085];

/// A map at resolution `cell`: per cell, the likelihood of a wall point
/// there (`1` on an occupied cell, falling as `exp(−d²/2)` with the distance
/// `d` in cells to the nearest occupied cell, cut off beyond `√5` cells),
/// `−penalty` on known-free cells farther than that from any wall, `0` on
/// unknown cells. 4 bytes per cell.
#[derive(Debug, Clone)]
pub(crate) struct Raster {
    pub(crate) origin: (f32, f32),
    pub(crate) cell: f32,
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) value: Vec<f32>,
    /// `−penalty` on occupied cells, 0 elsewhere: the field of the other
    /// map's *free* cells (a free cell where this map has a wall is a
    /// contradiction, as a wall on far free space is).
    pub(crate) conflict: Vec<f32>,
    /// Centres of the occupied cells, in the map's world frame.
    pub(crate) points: Vec<(f32, f32)>,
    /// Centres of the free cells (free and no occupied map cell in them).
    pub(crate) free: Vec<(f32, f32)>,
}

impl Raster {
    /// Resample `map` to cells of `cell` metres (a coarse cell is occupied
    /// if any map cell whose centre lies in it is, free if one is free and
    /// none occupied, `map_server`'s classes), then build the field.
    pub(crate) fn new<M: Occupancy + ?Sized>(map: &M, cell: f32, penalty: f32) -> Raster {
        let g: Geometry = map.geometry();
        let cs = g.cell_size();
        let ratio = cs / cell;
        let width = ((map.width() as f32 * ratio).ceil() as usize).max(1);
        let height = ((map.height() as f32 * ratio).ceil() as usize).max(1);
        // 0 unknown, 1 free, 2 occupied.
        let mut class = vec![0u8; width * height];
        for iy in 0..map.height() {
            let cy = (((iy as f32 + 0.5) * ratio) as usize).min(height - 1);
            for ix in 0..map.width() {
                let cx = (((ix as f32 + 0.5) * ratio) as usize).min(width - 1);
                let k = match map.probability(ix, iy).map(Class::of_probability) {
                    Some(Class::Occupied) => 2,
                    Some(Class::Free) => 1,
                    _ => 0,
                };
                if let Some(c) = class.get_mut(cy * width + cx) {
                    *c = (*c).max(k);
                }
            }
        }
        let mut value = vec![f32::NEG_INFINITY; width * height];
        let mut points = Vec::new();
        let mut free = Vec::new();
        let origin = (g.origin_x(), g.origin_y());
        for cy in 0..height {
            for cx in 0..width {
                let k = class.get(cy * width + cx).copied().unwrap_or(0);
                if k == 1 {
                    free.push((
                        origin.0 + (cx as f32 + 0.5) * cell,
                        origin.1 + (cy as f32 + 0.5) * cell,
                    ));
                }
                if k != 2 {
                    continue;
                }
                points.push((
                    origin.0 + (cx as f32 + 0.5) * cell,
                    origin.1 + (cy as f32 + 0.5) * cell,
                ));
                for dy in -2i64..=2 {
                    for dx in -2i64..=2 {
                        let d2 = (dx * dx + dy * dy) as usize;
                        let Some(&k) = KERNEL.get(d2) else { continue };
                        let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                        if x < 0 || y < 0 || x >= width as i64 || y >= height as i64 || k == 0.0 {
                            continue;
                        }
                        if let Some(v) = value.get_mut(y as usize * width + x as usize) {
                            *v = v.max(k);
                        }
                    }
                }
            }
        }
        for (v, &c) in value.iter_mut().zip(&class) {
            if *v == f32::NEG_INFINITY {
                *v = if c == 1 { -penalty } else { 0.0 };
            }
        }
        let conflict = class
            .iter()
            .map(|&c| if c == 2 { -penalty } else { 0.0 })
            .collect();
        Raster {
            origin,
            cell,
            width,
            height,
            value,
            conflict,
            points,
            free,
        }
    }

    /// The field at world point `(x, y)` of the raster's frame; 0 off it.
    #[inline]
    pub(crate) fn at(&self, x: f32, y: f32) -> f32 {
        let fx = (x - self.origin.0) / self.cell;
        let fy = (y - self.origin.1) / self.cell;
        if fx >= 0.0 && fy >= 0.0 && fx < self.width as f32 && fy < self.height as f32 {
            let (ix, iy) = (fx as usize, fy as usize);
            self.value.get(iy * self.width + ix).copied().unwrap_or(0.0)
        } else {
            0.0
        }
    }

    /// The conflict field at world point `(x, y)`; 0 off the raster.
    #[inline]
    pub(crate) fn conflict_at(&self, x: f32, y: f32) -> f32 {
        let fx = (x - self.origin.0) / self.cell;
        let fy = (y - self.origin.1) / self.cell;
        if fx >= 0.0 && fy >= 0.0 && fx < self.width as f32 && fy < self.height as f32 {
            let (ix, iy) = (fx as usize, fy as usize);
            self.conflict
                .get(iy * self.width + ix)
                .copied()
                .unwrap_or(0.0)
        } else {
            0.0
        }
    }

    /// The field at integer cell `(x, y)`; 0 off the raster.
    #[cfg(test)]
    pub(crate) fn cell_value(&self, x: i32, y: i32) -> f32 {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return 0.0;
        }
        self.value[y as usize * self.width + x as usize]
    }

    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        8 * self.value.len() + 8 * (self.points.len() + self.free.len())
    }
}

/// Field values in the pyramid are integers, `SCALE` per unit: integer sums
/// have no rounding and a one-cycle latency (a float sum's is four).
pub(crate) const SCALE: f32 = 1000.0;

/// One level of the max-pyramid: `P_h(x, y)` is the largest field value in
/// the `2^h × 2^h` block of cells `[x, x + 2^h) × [y, y + 2^h)`, for every
/// `x` in `[1 − 2^h, width)` (blocks that overlap the raster; any other
/// block holds only off-map cells, whose value is 0).
#[derive(Debug, Clone)]
pub(crate) struct Level {
    /// `1 − 2^h`, the first `x` and `y` stored.
    low: i32,
    width: usize,
    height: usize,
    value: Vec<i16>,
}

impl Level {
    /// Level 0: the field itself, `SCALE` per unit.
    pub(crate) fn base(r: &Raster) -> Level {
        Level {
            low: 0,
            width: r.width,
            height: r.height,
            value: r.value.iter().map(|&v| scaled(v)).collect(),
        }
    }

    /// The conflict field, `SCALE` per unit.
    pub(crate) fn conflict(r: &Raster) -> Level {
        Level {
            low: 0,
            width: r.width,
            height: r.height,
            value: r.conflict.iter().map(|&v| scaled(v)).collect(),
        }
    }

    /// The next level up: blocks of twice the side, from four blocks of
    /// this level.
    pub(crate) fn up(&self) -> Level {
        let half = 1 - self.low; // 2^h of this level
        let low = self.low - half;
        let width = self.width + half as usize;
        let height = self.height + half as usize;
        let mut value = vec![0i16; width * height];
        for (k, v) in value.iter_mut().enumerate() {
            let x = low + (k % width) as i32;
            let y = low + (k / width) as i32;
            *v = self
                .get(x, y)
                .max(self.get(x + half, y))
                .max(self.get(x, y + half))
                .max(self.get(x + half, y + half));
        }
        Level {
            low,
            width,
            height,
            value,
        }
    }

    /// `P_h(x, y)`, `SCALE` per unit; 0 for blocks wholly off the raster.
    #[inline]
    pub(crate) fn get(&self, x: i32, y: i32) -> i16 {
        let (i, j) = (x - self.low, y - self.low);
        if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
            return 0;
        }
        self.value
            .get(j as usize * self.width + i as usize)
            .copied()
            .unwrap_or(0)
    }

    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        2 * self.value.len()
    }
}

/// `v` in `[−1, 1]` as an integer of `SCALE` per unit.
fn scaled(v: f32) -> i16 {
    (v.clamp(-1.0, 1.0) * SCALE).round() as i16
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpm::{Clamp, GridView};

    #[test]
    fn field_and_pyramid() {
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut cells = vec![0.1f32; 20 * 10];
        cells[5 * 20 + 10] = 0.9;
        cells[0] = 0.5;
        let map = GridView::from_slice(&cells, 20, 10, g, Clamp::PAPER).unwrap();
        let r = Raster::new(&map, 0.1, 0.5);
        assert_eq!(r.points.len(), 1);
        let (x, y) = r.points[0];
        assert!(
            (x - 1.05).abs() < 1e-6 && (y - 0.55).abs() < 1e-6,
            "{x} {y}"
        );
        assert_eq!(r.free.len(), 20 * 10 - 2);
        assert_eq!(r.cell_value(10, 5), 1.0);
        assert!((r.cell_value(11, 5) - 0.606_530_7).abs() < 1e-6);
        assert!((r.cell_value(12, 6) - 0.082_085).abs() < 1e-6);
        assert_eq!(r.cell_value(13, 5), -0.5); // free, beyond the kernel
        assert_eq!(r.cell_value(0, 0), 0.0); // unknown
        assert_eq!(r.cell_value(-1, 3), 0.0); // off the map
        assert_eq!(r.at(1.05, 0.55), 1.0);
        // Coarser: 2 × 2 cells in one, the occupied one wins.
        let c = Raster::new(&map, 0.2, 0.5);
        assert_eq!((c.width, c.height), (10, 5));
        assert_eq!(c.cell_value(5, 2), 1.0);
        // The pyramid bounds every block from above and is tight.
        let mut level = Level::base(&r);
        for h in 1..=3 {
            level = level.up();
            let side = 1i32 << h;
            for y in (1 - side)..10 {
                for x in (1 - side)..20 {
                    let mut m = f32::NEG_INFINITY;
                    for dy in 0..side {
                        for dx in 0..side {
                            m = m.max(r.cell_value(x + dx, y + dy));
                        }
                    }
                    assert_eq!(level.get(x, y), scaled(m), "h {h} ({x}, {y})");
                }
            }
            assert_eq!(level.get(-side, 0), 0);
        }
    }
}
