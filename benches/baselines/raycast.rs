//! Baseline: ray-casting log-odds, the way OctoMap, Cartographer and
//! costmap_2d update an occupancy grid from a range reading.
//!
//! The cone of a reading is covered by a fan of rays from the sensor, evenly
//! spaced across the opening angle and dense enough that every cell whose
//! centre lies in the cone (up to the reading, or to the maximum range for no
//! echo) is crossed by at least one ray: with `n − 1` gaps of at most
//! `Cs / (L·√2)` radians, a cell centre at distance `d <= L` is within
//! `Cs/2` (measured along the ray's minor axis) of some ray, so that ray's
//! Bresenham walk puts the cell on its path. `tests/raycast.rs` checks this
//! against brute force.
//!
//! Each ray is walked with Bresenham's scheme (one cell per step along the
//! major axis, the minor coordinate carried incrementally from the exact
//! sub-cell start point, as OctoMap's `computeRayKeys` does, rather than from
//! the centre of the sensor's cell). The endpoint cell of an echo gets the
//! hit update `ln(0.7/0.3)`, every other cell on the ray the miss update
//! `ln(0.4/0.6)`, clamped to `[ln(0.12/0.88), ln(0.97/0.03)]` (OctoMap's
//! defaults). A reading at or beyond the maximum range is a free ray to the
//! maximum range with no hit (OctoMap's `maxrange` truncation).
//!
//! **Each cell is updated at most once per reading**, as OctoMap does with its
//! `KeySet`s (`computeUpdate` builds an occupied set and a free set, drops the
//! occupied cells from the free set, then updates each key once). Here the
//! sets are a *generation stamp* per cell: a `u32` array the size of the map
//! holding the number of the last reading that touched the cell. Pass 1
//! updates the endpoint cells and stamps them; pass 2 walks the rays and
//! updates each not-yet-stamped cell as free. Testing and setting a stamp is
//! one load, compare and store; nothing is cleared between readings (the
//! generation counter moves on; on its wrap after 2^32 readings the stamps
//! are cleared once). This is cheaper than a hash set and costs 4 bytes per
//! cell on top of the 4-byte log-odds.

use cpm::{FieldOfView, Pose};

/// Log-odds of a probability.
fn logit(p: f32) -> f32 {
    (p / (1.0 - p)).ln()
}

/// A ray-casting log-odds grid: `width × height` cells of `cell_size` metres,
/// cell `(0, 0)` with its lower-left corner at `origin`.
#[derive(Debug, Clone)]
pub struct RayGrid {
    pub width: usize,
    pub height: usize,
    pub cell_size: f32,
    pub origin: (f32, f32),
    /// Log-odds, row-major.
    pub cells: Vec<f32>,
    stamp: Vec<u32>,
    generation: u32,
    hit: f32,
    miss: f32,
    lo: f32,
    hi: f32,
}

/// One ray of a fan: its end in cell units and the cell it ends in.
#[derive(Debug, Clone, Copy)]
struct Ray {
    end: (f32, f32),
}

/// Rays in the fan for a cone of opening `angle` whose rays are `length`
/// metres long, on cells of `cell_size`: gaps of at most `Cs / (L·√2)`.
pub fn rays_for(angle: f32, length: f32, cell_size: f32) -> usize {
    let gaps = (angle * length * core::f32::consts::SQRT_2 / cell_size).ceil();
    (gaps as usize).max(1) + 1
}

/// `floor(x)` for `x > -1`; anything `<= -1` gives a negative result (off the
/// map). `f32::floor` is a libm call on baseline x86-64.
#[inline(always)]
fn floor_i(x: f32) -> i32 {
    (x + 1.0) as i32 - 1
}

/// The world end points of the fan a reading casts, in the order and with
/// the directions [`RayGrid::insert`] uses: at the reading for an echo, just
/// beyond the maximum range `r` for no echo (so that a tree truncating rays
/// at `r`, as OctoMap's `maxrange` does, records no hit). Empty below the
/// minimum range. For feeding the same fans to OctoMap.
pub fn fan_points(
    fov: &FieldOfView,
    sensor: Pose,
    reading: f32,
    cell_size: f32,
) -> Vec<(f32, f32)> {
    let mut out = Vec::new();
    if reading < fov.min_range() {
        return out;
    }
    let echo = reading < fov.max_range();
    let length = if echo { reading } else { fov.max_range() };
    let beyond = if echo { 1.0 } else { 1.0 + 1e-3 };
    RayGrid::fan(sensor, fov.angle(), length, cell_size, (0.0, 0.0), |ray| {
        out.push((
            sensor.x + ray.end.0 * cell_size * beyond,
            sensor.y + ray.end.1 * cell_size * beyond,
        ));
    });
    out
}

impl RayGrid {
    /// A grid of unknown cells (log-odds 0) with OctoMap's default sensor
    /// model: hit 0.7, miss 0.4, clamp 0.12 / 0.97.
    pub fn new(width: usize, height: usize, cell_size: f32, origin: (f32, f32)) -> Self {
        RayGrid {
            width,
            height,
            cell_size,
            origin,
            cells: vec![0.0; width * height],
            stamp: vec![0; width * height],
            generation: 0,
            hit: logit(0.7),
            miss: logit(0.4),
            lo: logit(0.12),
            hi: logit(0.97),
        }
    }

    /// The cell index of a point in cell units, `None` off the map.
    #[inline(always)]
    fn index(&self, x: f32, y: f32) -> Option<usize> {
        let (ix, iy) = (floor_i(x), floor_i(y));
        if (ix as u32) < self.width as u32 && (iy as u32) < self.height as u32 {
            Some(iy as usize * self.width + ix as usize)
        } else {
            None
        }
    }

    /// Update cell `idx` by `delta` unless this reading already did;
    /// returns 1 if it was updated.
    #[inline(always)]
    fn touch(&mut self, idx: usize, delta: f32) -> usize {
        let generation = self.generation;
        let (Some(stamp), Some(cell)) = (self.stamp.get_mut(idx), self.cells.get_mut(idx)) else {
            return 0;
        };
        if *stamp == generation {
            return 0;
        }
        *stamp = generation;
        *cell = (*cell + delta).max(self.lo).min(self.hi);
        1
    }

    /// The rays of a fan, by rotation of the first direction (no `sincos`
    /// per ray). Calls `f(ray)` for each; both passes see identical rays.
    #[inline(always)]
    fn fan(
        sensor: Pose,
        angle: f32,
        length: f32,
        cs: f32,
        start: (f32, f32),
        mut f: impl FnMut(Ray),
    ) {
        let n = rays_for(angle, length, cs);
        let step = angle / (n - 1) as f32;
        let (mut s, mut c) = (sensor.theta - 0.5 * angle).sin_cos();
        let (ss, cc) = step.sin_cos();
        let len = length / cs;
        for _ in 0..n {
            f(Ray {
                end: (start.0 + len * c, start.1 + len * s),
            });
            (s, c) = (s * cc + c * ss, c * cc - s * ss);
        }
    }

    /// Apply one reading `reading` (metres) of a sensor with field of view
    /// `fov` at world pose `sensor`. Returns the number of cells updated.
    pub fn insert(&mut self, fov: &FieldOfView, sensor: Pose, reading: f32) -> usize {
        if reading < fov.min_range() {
            return 0;
        }
        let echo = reading < fov.max_range();
        let length = if echo { reading } else { fov.max_range() };
        self.next_generation();
        let cs = self.cell_size;
        let start = (
            (sensor.x - self.origin.0) / cs,
            (sensor.y - self.origin.1) / cs,
        );
        let angle = fov.angle();
        let mut touched = 0;
        // Pass 1: the occupied set (endpoints), which wins over free.
        if echo {
            let hit = self.hit;
            Self::fan(sensor, angle, length, cs, start, |ray| {
                if let Some(idx) = self.index(ray.end.0, ray.end.1) {
                    touched += self.touch(idx, hit);
                }
            });
        }
        // Pass 2: the free cells along each ray.
        let miss = self.miss;
        Self::fan(sensor, angle, length, cs, start, |ray| {
            touched += self.walk(start, ray.end, !echo, miss);
        });
        touched
    }

    /// A new reading: a generation number no stamp holds yet.
    #[inline(always)]
    fn next_generation(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
    }

    /// A laser scan cast **one ray per beam** (the usual ray-casting mapper
    /// for a laser: a beam is a line, not a cone). Beam `k` points along
    /// `sensor.theta + start + k · increment`, its direction stepped by one
    /// rotation per beam (no `sin_cos` per beam, as the fan). `None` beams
    /// are skipped; a range below `fov.min_range()` is ignored; a range at
    /// or above `fov.max_range()` is a free ray to the maximum range with no
    /// hit; otherwise the end cell gets the hit and the cells before it the
    /// miss. Each beam is its own reading (a cell two beams cross is updated
    /// twice, as `cpm`'s `update_scan` does with overlapping cones). Returns
    /// the cells updated.
    pub fn insert_scan(
        &mut self,
        fov: &FieldOfView,
        sensor: Pose,
        start: f32,
        increment: f32,
        readings: &[Option<f32>],
    ) -> usize {
        let cs = self.cell_size;
        let origin = (
            (sensor.x - self.origin.0) / cs,
            (sensor.y - self.origin.1) / cs,
        );
        let (mut s, mut c) = (sensor.theta + start).sin_cos();
        let (ss, cc) = increment.sin_cos();
        let (hit, miss) = (self.hit, self.miss);
        let mut touched = 0;
        for &reading in readings {
            if let Some(r) = reading.filter(|&r| r >= fov.min_range()) {
                let echo = r < fov.max_range();
                let len = if echo { r } else { fov.max_range() } / cs;
                let end = (origin.0 + len * c, origin.1 + len * s);
                self.next_generation();
                if let Some(idx) = self.index(end.0, end.1).filter(|_| echo) {
                    touched += self.touch(idx, hit);
                }
                touched += self.walk(origin, end, !echo, miss);
            }
            (s, c) = (s * cc + c * ss, c * cc - s * ss);
        }
        touched
    }

    /// Walk the Bresenham ray from `start` to `end` (cell units), updating
    /// each cell by `delta`, the end cell only if `with_end`.
    #[inline(always)]
    fn walk(&mut self, start: (f32, f32), end: (f32, f32), with_end: bool, delta: f32) -> usize {
        let mut touched = 0;
        if let Some(idx) = self.index(start.0, start.1) {
            touched += self.touch(idx, delta);
        }
        let (dx, dy) = (end.0 - start.0, end.1 - start.1);
        // Major axis: x (stride 1) or y (stride width).
        let (
            s_major,
            s_minor,
            e_major,
            d_major,
            d_minor,
            major_len,
            minor_len,
            major_stride,
            minor_stride,
        ) = if dx.abs() >= dy.abs() {
            (
                start.0,
                start.1,
                end.0,
                dx,
                dy,
                self.width,
                self.height,
                1,
                self.width,
            )
        } else {
            (
                start.1,
                start.0,
                end.1,
                dy,
                dx,
                self.height,
                self.width,
                self.width,
                1,
            )
        };
        let (i0, i1) = (floor_i(s_major), floor_i(e_major));
        if i0 != i1 {
            let step: i32 = if i1 > i0 { 1 } else { -1 };
            let slope = d_minor / d_major;
            let mut i = i0 + step;
            // Minor coordinate where the ray crosses the centre of column i.
            let mut m = s_minor + ((i as f32 + 0.5) - s_major) * slope;
            let dm = slope * step as f32;
            // The last column too if the ray crosses its centre before it
            // ends (the end cell itself is handled below).
            let last = if (i1 as f32 + 0.5 - e_major) * step as f32 <= 0.0 {
                i1 + step
            } else {
                i1
            };
            while i != last {
                let j = floor_i(m);
                if (i as u32) < major_len as u32 && (j as u32) < minor_len as u32 {
                    let idx = i as usize * major_stride + j as usize * minor_stride;
                    if !(i == i1 && Some(idx) == self.index(end.0, end.1)) {
                        touched += self.touch(idx, delta);
                    }
                }
                i += step;
                m += dm;
            }
        }
        if let Some(idx) = self.index(end.0, end.1).filter(|_| with_end) {
            touched += self.touch(idx, delta);
        }
        touched
    }
}
