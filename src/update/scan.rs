//! The scan geometry of one reading: the grid's axes as the scan sees them
//! ([`Axis`]), the region the reading covers ([`Region`]), the clip of each
//! line to the map ([`Clip`]) and the per-reading state ([`Scan`]): set up
//! once per reading, then each line's run of cells is `Scan::run_range`.

use super::*;
use crate::bayes::SOFT_FLOAT;

/// One axis of the scan: the grid's x (columns) or y (rows), as seen by a
/// scan that walks runs of cells along one axis and lines along the other.
#[derive(Debug, Clone, Copy)]
pub(super) struct Axis {
    /// World coordinate of the map's edge and of the sensor on this axis.
    pub(super) origin: f32,
    pub(super) sensor: f32,
    /// Cells on this axis, and the index step in the cell buffer.
    pub(super) len: i32,
    pub(super) stride: i32,
    /// Global index of the cell under the sensor, and the fixed-point
    /// `(u, v)` change from one cell to the next along this axis.
    pub(super) at_sensor: i32,
    pub(super) step: (i32, i32),
}

impl Axis {
    /// The axis of a lattice whose cell 0 starts at `origin` (cells of
    /// `cs`), on which the map holds `len` cells `stride` apart from global
    /// index `lo` (0 for a fixed grid; see `Layout`), for a sensor at `at`
    /// on it, with the fixed-point `step` of one cell; the sensor's cell
    /// clamped to `slack` cells around the map. The map's offsets are not
    /// kept here: a larger `Scan` cost the x86 rig cycle about 1.5 % more
    /// instructions in the per-cell loop. Inlined: out of line, it (and the soft-float
    /// division it calls) would add its frame to the deepest stack.
    #[inline(always)]
    pub(super) fn new(
        origin: f32,
        at: f32,
        (len, stride): (i32, i32),
        lo: i32,
        step: (f32, f32),
        (cs, slack): (f32, i32),
        table: &Table<'_>,
    ) -> Self {
        Axis {
            origin,
            sensor: at,
            len,
            stride,
            at_sensor: floor_index(
                (at - origin) / cs,
                lo - slack - len,
                lo.wrapping_add(len + slack),
            ),
            step: (fixed_point(table, step.0), fixed_point(table, step.1)),
        }
    }
}

/// `p + k·a + m·b` in wrapping arithmetic, for `(k, m)` and steps `(a, b)`.
#[inline(always)]
pub(super) fn step_by(
    p: (i32, i32),
    (k, m): (i32, i32),
    (a, b): ((i32, i32), (i32, i32)),
) -> (i32, i32) {
    (
        p.0.wrapping_add(k.wrapping_mul(a.0))
            .wrapping_add(m.wrapping_mul(b.0)),
        p.1.wrapping_add(k.wrapping_mul(a.1))
            .wrapping_add(m.wrapping_mul(b.1)),
    )
}

/// The fixed-point coordinates of cell `(0, 0)` from those of the cell
/// under the sensor, `anchor` (see [`Scan::at`]).
#[inline(always)]
pub(super) fn back(anchor: (i32, i32), run: &Axis, line: &Axis) -> (i32, i32) {
    step_by(
        anchor,
        (line.at_sensor.wrapping_neg(), run.at_sensor.wrapping_neg()),
        (line.step, run.step),
    )
}

/// One reading placed on one grid: everything the scan needs, computed once
/// per reading.
///
/// The scan walks *lines* of cells across the cone and, in each line, one
/// *run* of consecutive cells. Runs go along the grid axis closer to the
/// cone's axis, so that they are as long as the cone: along x (rows of the
/// buffer, contiguous) for headings within 45° of ±x, along y (columns,
/// strided) otherwise. A cell's sensor-frame coordinates do not depend on
/// the orientation: they are the anchor cell's plus integer multiples of the
/// two axis steps.
pub(super) struct Scan<'p> {
    pub(super) table: Table<'p>,
    pub(super) bands: FixedBands,
    /// The half-planes of [`bounds`] as bounds on the run, in run cells,
    /// linear in the line number.
    pub(super) cuts: Cuts,
    pub(super) slack: i32,
    pub(super) run: Axis,
    pub(super) line: Axis,
    /// Fixed-point `(u, v)` of the centre of the cell at line 0, run 0
    /// (grid cell `(0, 0)`, or a lattice scan's base cell), carried back
    /// from the cell under the sensor in wrapping arithmetic (it may lie
    /// far off the map).
    pub(super) origin: (i32, i32),
    /// `|run step|²` in fixed point: the second difference of `Dc²` along
    /// a run.
    pub(super) step2: i64,
    /// For a lattice scan ([`Scan::new_lattice`]), the runs of each line
    /// that lie within the map across the grid axis the run index does not
    /// count (within the other, they are `0..run.len`), and the buffer index
    /// of the cell at line 0, run 0; unused by a scan along an axis.
    pub(super) clip: Clip,
    pub(super) row0: i32,
    /// The index of the lattice in [`LATTICES`], for the tests (`None`
    /// along an axis).
    #[cfg(test)]
    pub(super) lattice: Option<u8>,
    /// The lines that cross the map, for the tests.
    #[cfg(test)]
    pub(super) map_lines: (i32, i32),
    /// What the set-up did with the half-planes (for the tests).
    #[cfg(test)]
    pub(super) counts: CutCounts,
}

/// The region a reading's scan visits (module docs): the cone dilated by
/// the sensor-aligned square of half-side `t`, within `radius` of the
/// sensor; `support` is the farthest the pattern reaches, `reach` the
/// radius of the sector whose extent bounds the lines (a visited centre is
/// `p = s + e` with `s` in the cone, `e` in the square, `|e| <= t·√2`, and
/// `|p| <= radius`, so `s` lies within `min(r, radius + t·√2)`).
#[derive(Clone, Copy)]
pub(super) struct Region {
    pub(super) t: f32,
    pub(super) support: f32,
    pub(super) radius: f32,
    pub(super) reach: f32,
}

impl Region {
    #[inline(always)]
    pub(super) fn new(meta: &crate::pattern::Meta, bands: &Bands) -> Self {
        let t = 0.5 * (meta.cell_size + meta.spacing);
        let support = meta.fov.max_range() + t * core::f32::consts::SQRT_2;
        let radius = fmin(support, bands.reach());
        let reach = fmin(meta.fov.max_range(), radius + t * core::f32::consts::SQRT_2);
        Region {
            t,
            support,
            radius,
            reach,
        }
    }
}

/// The runs of a lattice scan's line that lie within one axis of the map
/// (the one `e` steps along, see [`Scan::clip`]): cell `base + run·d +
/// line·e` has coordinate `o + k·run + line` on it (`k = ±1` or `±2`),
/// within `0..n`, so the runs from `−((p + m·line) >> s)` to `(q − m·line)
/// >> s` with `m = ±1`, `s` 1 for `|k| = 2` (an arithmetic shift is the
/// floor of a division by 2, and `−⌊−x/2⌋` its ceiling).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Clip {
    pub(super) p: i32,
    pub(super) q: i32,
    pub(super) m: i32,
}

impl Clip {
    /// The clip of coordinate `o + k·run + line` to `0..n`.
    #[inline(always)]
    pub(super) fn new(o: i32, k: i32, n: i32) -> Self {
        // k·run ∈ [−(o + l), n − 1 − o − l].
        if k > 0 {
            Clip {
                p: o,
                q: n - 1 - o,
                m: 1,
            }
        } else {
            Clip {
                p: n - 1 - o,
                q: o,
                m: -1,
            }
        }
    }

    /// The runs of line `line` within this axis of the map, `(a, b)`, for
    /// `|k| = 2` (`HALF`) or 1.
    #[inline(always)]
    pub(super) fn at<const HALF: bool>(&self, line: i32) -> (i32, i32) {
        let s = i32::from(HALF);
        let ml = self.m.wrapping_mul(line);
        (
            -(self.p.wrapping_add(ml) >> s),
            self.q.wrapping_sub(ml) >> s,
        )
    }
}

/// The global index of the map's first cell along the runs and along the
/// lines of a scan along x (`along_x`) or y: `(run, line)`, `(0, 0)` for a
/// fixed grid.
#[inline(always)]
pub(super) fn axis_offsets(layout: &Layout, along_x: bool) -> (i32, i32) {
    let (wx, wy) = layout.window;
    if along_x { (wx, wy) } else { (wy, wx) }
}

/// The ring slots of the map's first cell along the runs and the lines, as
/// [`axis_offsets`].
#[inline(always)]
pub(super) fn ring_offsets(layout: &Layout, along_x: bool) -> (i32, i32) {
    // Below the map's dimensions (`Layout`): exact casts.
    let (rx, ry) = (layout.ring.0 as i32, layout.ring.1 as i32);
    if along_x { (rx, ry) } else { (ry, rx) }
}

/// The grid's x and y axes for a sensor at `sensor` heading `(sin, cos)`
/// (see [`Axis::new`]), and the fixed-point sensor-frame coordinates of
/// the centre of the cell under the sensor (the anchor of [`Scan::at`]).
#[inline(always)]
pub(super) fn grid_axes<const RING: bool>(
    layout: &Layout,
    sensor: &Pose,
    (sin, cos): (f32, f32),
    scale: (f32, i32),
    table: &Table<'_>,
) -> (Axis, Axis, (i32, i32)) {
    let cs = scale.0;
    let (x0, y0) = (layout.geometry.origin_x(), layout.geometry.origin_y());
    // `check_extent` holds both sides below 2^18 cells.
    let (w, h) = (layout.width as i32, layout.height as i32);
    // A rolling map's window lies within 2^17 cells of zero (`Layout`); a
    // fixed grid's is (0, 0), and the compiler is told so.
    let (wx, wy) = if RING { layout.window } else { (0, 0) };
    let x = Axis::new(
        x0,
        sensor.x,
        (w, 1),
        wx,
        (cs * cos, -cs * sin),
        scale,
        table,
    );
    let y = Axis::new(y0, sensor.y, (h, w), wy, (cs * sin, cs * cos), scale, table);
    let dx = x0 + (x.at_sensor as f32 + 0.5) * cs - sensor.x;
    let dy = y0 + (y.at_sensor as f32 + 0.5) * cs - sensor.y;
    let anchor = (
        fixed_point(table, dx * cos + dy * sin),
        fixed_point(table, -dx * sin + dy * cos),
    );
    (x, y, anchor)
}

impl<'p> Scan<'p> {
    /// The scan and its range of lines.
    #[inline(always)]
    pub(super) fn new<const RING: bool>(
        pattern: &PatternRef<'p>,
        layout: &Layout,
        sensor: &Pose,
        (sin, cos): (f32, f32),
        bands: &Bands,
    ) -> (Self, i32, i32) {
        let meta = pattern.meta;
        let cs = meta.cell_size;
        // Runs along x unless the cone points closer to ±y.
        let along_x = cos.abs() >= sin.abs();
        let Region {
            t,
            support,
            radius,
            reach,
        } = Region::new(meta, bands);
        let (hs, hc) = meta.half_angle;
        // In (run, line) coordinates the sensor's heading is (sin, cos) or,
        // with the axes swapped, the mirror image (cos, sin).
        let rot = if along_x { (sin, cos) } else { (cos, sin) };
        let mirror = if along_x { 1.0 } else { -1.0 };
        // Lines: the sector's extent across the runs, widened by the
        // square's world bounding box.
        let margin = t * (cos.abs() + sin.abs());
        let (e_lo, e_hi) = sector_y_extent(reach, rot, (hs, hc));
        // Lines and cells beyond this many cells from the map are never
        // visited, which bounds the work for a sensor mounted far off a robot
        // at the edge (ranges beyond them come out empty).
        // The quotient is at least 2, so on a core without an FPU its floor
        // from the bits is the truncation an `as` cast takes (the cast is
        // four soft-float calls on the Cortex-M0).
        let cells = fmin((support + margin) / cs + 2.0, 1.0e7);
        let slack = if SOFT_FLOAT {
            floor_index(cells, 0, 10_000_000)
        } else {
            cells as i32
        };
        let table = pattern.table();
        // No closures here: LLVM outlines them, and their frames (and the
        // soft-float calls below them) add to the deepest stack.
        let (x, y, anchor) = grid_axes::<RING>(layout, sensor, (sin, cos), (cs, slack), &table);
        let (run, line) = if along_x { (x, y) } else { (y, x) };
        // With `RING` (a rolling window) the lines are global indices from
        // the window's; otherwise from 0, which the compiler then knows:
        // the fixed grid's line bounds shifted by an unknown 0 cost the x86
        // rig cycle 532 instructions (1.2 %).
        let line_lo = if RING {
            axis_offsets(layout, along_x).1
        } else {
            0
        };
        let to_cell = |c: f32| (c - line.origin) / cs - 0.5;
        let first = ceil_index(
            to_cell(line.sensor + e_lo - margin),
            line_lo - slack,
            line_lo + line.len + slack + 1,
        );
        let last = floor_index(
            to_cell(line.sensor + e_hi + margin),
            line_lo - slack - 1,
            line_lo + line.len + slack,
        );
        let inv_cs = 1.0 / cs;
        let d0 = line.origin + 0.5 * cs - line.sensor;
        let centre = (run.sensor - run.origin) * inv_cs - 0.5;
        // Left of the right edge, right of the left edge, ahead of the back
        // (mirrored with the axes: left and right swap).
        let line0 = (d0, centre, cs, inv_cs);
        let planes = bounds((hs, hc), mirror, t, radius, rot);
        let mut lines = (first, last);
        let mut counts = CutCounts::default();
        let cuts = Cuts::new(&planes, line0, &mut lines, &mut counts);
        let step2 = wide_mul(run.step.0, run.step.0) + wide_mul(run.step.1, run.step.1);
        let scan = Scan {
            #[cfg(test)]
            counts,
            step2,
            clip: Clip::default(),
            row0: 0,
            #[cfg(test)]
            lattice: None,
            #[cfg(test)]
            map_lines: (0, line.len - 1),
            table,
            bands: bands.fixed(table.scale),
            cuts,
            slack,
            run,
            line,
            origin: back(anchor, &run, &line),
        };
        (scan, lines.0, lines.1)
    }

    /// [`Scan::new`] for a thin cone between an axis and a diagonal of the
    /// grid ([`LATTICE_RUNS`], [`lattice_scan`]): runs along the lattice
    /// direction `d` of `lattice` nearer the cone's axis, so that a thin
    /// beam at 45° or 26.6° is a few long runs instead of a line per cell or
    /// two. Cell `(ix, iy) = base + run·d + line·e`: along `(1, 1)` line `l
    /// = iy − ix` and run `r = ix`; along `(2, 1)` line `l = ix − 2·iy` and
    /// run `r = iy`; along `(−1, 2)` the base is the map's last column, so
    /// that `r = w − 1 − ix` counts from 0. A cell's fixed-point coordinates
    /// are the same integers as in a scan along an axis (the run and line
    /// steps are integer sums of the two axis steps), so every cell gets the
    /// same value either way: only the order and number of runs differ. The
    /// region visited is the same dilated cone, its half-planes expressed
    /// in the lattice's run and line steps ([`cut_lattice`]), and each
    /// line's runs are clipped to the map on both axes ([`Clip`]). Needs a
    /// map at least 3 cells wide and high (the buffer strides).
    #[inline(never)]
    pub(super) fn new_lattice(
        pattern: &PatternRef<'p>,
        layout: &Layout,
        sensor: &Pose,
        (sin, cos): (f32, f32),
        bands: &Bands,
        lattice: Lattice,
    ) -> (Self, i32, i32) {
        let meta = pattern.meta;
        let cs = meta.cell_size;
        let Region {
            t,
            support,
            radius,
            reach,
        } = Region::new(meta, bands);
        let (hs, hc) = meta.half_angle;
        let rot_e = lattice.across((sin, cos));
        let margin = t * (rot_e.0.abs() + rot_e.1.abs());
        let (e_lo, e_hi) = sector_y_extent(reach, rot_e, (hs, hc));
        let slack = fmin((support + margin) / cs + 2.0, 1.0e7) as i32;
        let table = pattern.table();
        let (w, ht) = (layout.width as i32, layout.height as i32);
        let (x, y, anchor) = grid_axes::<false>(layout, sensor, (sin, cos), (cs, slack), &table);
        let Lattice { d, e, .. } = lattice;
        // The runs' length on the map: the run index counts the cells of x
        // (e along y) or of y (e along x).
        let len = if e.0 == 0 { w } else { ht };
        let base = lattice.base(len);
        let steps = (x.step, y.step);
        let origin = step_by(back(anchor, &x, &y), base, steps);
        let run = Axis {
            len,
            stride: d.1 * w + d.0,
            step: step_by((0, 0), d, steps),
            ..x
        };
        let line = Axis {
            stride: e.1 * w + e.0,
            step: step_by((0, 0), e, steps),
            ..y
        };
        let (x0, y0) = (layout.geometry.origin_x(), layout.geometry.origin_y());
        let inv_cs = 1.0 / cs;
        let sensor_cell = (
            (sensor.x - x0) * inv_cs - 0.5,
            (sensor.y - y0) * inv_cs - 0.5,
        );
        let l_sensor = lattice.line_of(sensor_cell, base);
        // The lines that cross the map: the line is `cx·ix + cy·iy` less
        // the base cell's, extreme at the map's corners.
        let (cx, cy) = lattice.line_steps();
        let at_base = cx * base.0 + cy * base.1;
        let (xw, yh) = (cx * (w - 1), cy * (ht - 1));
        let l_min = xw.min(0) + yh.min(0) - at_base;
        let l_max = xw.max(0) + yh.max(0) - at_base;
        // Lines are Cs/|d| apart: the slack in lines is up to |d| < 3 times
        // that in cells.
        let line_slack = 3 * slack;
        let scale = lattice.norm * inv_cs;
        let first = ceil_index(
            l_sensor + (e_lo - margin) * scale,
            l_min - line_slack,
            l_max + line_slack + 1,
        );
        let last = floor_index(
            l_sensor + (e_hi + margin) * scale,
            l_min - line_slack - 1,
            l_max + line_slack,
        );
        // Offset of the base cell's centre from the sensor, and the run and
        // line steps, in world metres.
        let p0 = (
            x0 + (base.0 as f32 + 0.5) * cs - sensor.x,
            y0 + (base.1 as f32 + 0.5) * cs - sensor.y,
        );
        let r_world = (d.0 as f32 * cs, d.1 as f32 * cs);
        let e_world = (e.0 as f32 * cs, e.1 as f32 * cs);
        let planes = bounds((hs, hc), 1.0, t, radius, (sin, cos));
        let cut = |k: usize| cut_lattice(&planes[k], p0, r_world, e_world);
        let mut lines = (first, last);
        let mut counts = CutCounts::default();
        let cuts = Cuts::from_cuts(&[cut(0), cut(1), cut(2), cut(3)], &mut lines, &mut counts);
        let step2 = wide_mul(run.step.0, run.step.0) + wide_mul(run.step.1, run.step.1);
        let scan = Scan {
            #[cfg(test)]
            counts,
            step2,
            // Across the axis that e steps along.
            clip: if e.0 == 0 {
                Clip::new(base.1, d.1, ht)
            } else {
                Clip::new(base.0, d.0, w)
            },
            row0: base.1 * w + base.0,
            #[cfg(test)]
            lattice: LATTICES
                .iter()
                .position(|l| *l == lattice)
                .and_then(|i| u8::try_from(i).ok()),
            #[cfg(test)]
            map_lines: (l_min, l_max),
            table,
            bands: bands.fixed(table.scale),
            cuts,
            slack,
            run,
            line,
            origin,
        };
        (scan, lines.0, lines.1)
    }

    /// The runs of line `line` that lie on the map in a lattice scan,
    /// `(a, b)` (empty if `a > b`).
    #[inline(always)]
    pub(super) fn clip_at<const HALF: bool>(&self, line: i32) -> (i32, i32) {
        let (a, b) = self.clip.at::<HALF>(line);
        (a.max(0), b.min(self.run.len - 1))
    }

    /// The cells `[lo, hi]` to visit in line `line` (`None` if none),
    /// clamped to `slack` cells around the map (whose first cell is at
    /// global index 0, or `run_lo` with `RING`).
    #[inline(always)]
    pub(super) fn run_range<const RING: bool>(&self, line: i32, run_lo: i32) -> Option<(i32, i32)> {
        let (lo, hi) = self.cuts.range_at(line, line as f32)?;
        let (len, at) = (self.run.len, if RING { run_lo } else { 0 });
        let first = ceil_index(lo, at - self.slack, at + len + self.slack + 1);
        let last = floor_index(hi, at - self.slack - 1, at + len + self.slack);
        (first <= last).then_some((first, last))
    }

    /// Fixed-point sensor-frame coordinates of the centre of the cell at
    /// `(line, run)`: those of the cell under the sensor (the anchor) plus
    /// integer multiples of the axis steps, so they do not depend on where
    /// or in which direction a scan reaches the cell; the steps' rounding
    /// (under 2^-frac·h each) adds up to less than a thousandth of a lattice
    /// step across the cone. Computed from `origin`: in wrapping arithmetic
    /// `origin + line·ls + run·rs` is exactly `anchor + (line − line₀)·ls +
    /// (run − run₀)·rs`, with two subtractions and two live values fewer.
    #[inline(always)]
    pub(super) fn at(&self, line: i32, run: i32) -> (i32, i32) {
        step_by(self.origin, (line, run), (self.line.step, self.run.step))
    }

    /// The scan [`apply_rotated`] makes of `reading` (along a lattice
    /// direction or an axis), and its lines.
    #[cfg(test)]
    pub(super) fn as_applied(
        pattern: &PatternRef<'p>,
        layout: &Layout,
        sensor: &Pose,
        reading: Reading,
    ) -> (Self, i32, i32) {
        let rotation = sincos(sensor.theta);
        let bands = Bands::new(reading, pattern.meta.cell_size).unwrap();
        if let Some(lattice) = use_lattice(pattern, layout, rotation, reading) {
            Self::new_lattice(pattern, layout, sensor, rotation, &bands, lattice)
        } else {
            Self::new::<false>(pattern, layout, sensor, rotation, &bands)
        }
    }

    /// The line and run of grid cell `(ix, iy)` in this scan.
    #[cfg(test)]
    pub(super) fn line_run(&self, ix: i32, iy: i32) -> (i32, i32) {
        match self.lattice.and_then(|i| LATTICES.get(usize::from(i))) {
            Some(lattice) => lattice.line_run((ix, iy), lattice.base(self.run.len)),
            None if self.run.stride == 1 => (iy, ix),
            None => (ix, iy),
        }
    }

    /// The cells of line `line` on the map, `(a, b)` (empty if `a > b`).
    #[cfg(test)]
    pub(super) fn on_map(&self, line: i32) -> (i32, i32) {
        if let Some(i) = self.lattice {
            if LATTICES.get(usize::from(i)).is_some_and(Lattice::halves) {
                self.clip_at::<true>(line)
            } else {
                self.clip_at::<false>(line)
            }
        } else if line >= 0 && line < self.line.len {
            (0, self.run.len - 1)
        } else {
            (1, 0)
        }
    }
}
