//! The lattice directions a thin cone may be scanned along on hosts
//! (`(±1, 1)`, `(±2, 1)`, `(±1, 2)`), and the choice of one for a reading
//! ([`lattice_scan`]): a cone between an axis and a diagonal crosses fewer
//! lines along the lattice direction nearer its own.

use super::*;

/// `|sin θ·cos θ|` from which a heading `θ` is more than `atan ⅓` (18.4°)
/// from both axes (`3/10 = sin 2θ / 2` there): only there can a scan along
/// a lattice direction have fewer lines than one along the nearer axis
/// ([`lattice_scan`]). Nearer the axis, a run along `(3, 1)` would be
/// needed, which is not done.
pub(super) const LATTICE_SIN_COS: f32 = 0.3;

/// A direction of runs across the grid other than an axis, and the step
/// from one line to the next: cell `(ix, iy) = base + run·d + line·e`
/// ([`Scan::new_lattice`] chooses `base` so that the runs on the map are
/// `0..len`). `d` and `e` span the grid's cells one to one (`d.0·e.1 −
/// d.1·e.0 = ±1`, the `det`), so each cell is in one line and one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Lattice {
    pub(super) d: (i32, i32),
    pub(super) e: (i32, i32),
    /// `|d|`: lines are `Cs/|d|` apart across the runs.
    pub(super) norm: f32,
}

impl Lattice {
    /// The lattice of run step `d`, line step `e` and `|d| = norm`.
    pub(super) const fn new(d: (i32, i32), e: (i32, i32), norm: f32) -> Self {
        Lattice { d, e, norm }
    }

    /// Whether the runs step two cells along one axis (`(±2, 1)`,
    /// `(±1, 2)`, `|d| = √5`; `√2` for a diagonal), so that the clip across
    /// it halves ([`Clip::at`]). Tested on `|d|`: the same test on `d`'s
    /// components took the x86 rig cycle, which never takes a lattice
    /// scan, 2 instructions more (the code around the dispatch).
    #[inline(always)]
    pub(super) fn halves(&self) -> bool {
        self.norm > 2.0
    }

    /// The line number's change per grid cell along x and y,
    /// `det·(−d.1, d.0)`: line `l = cx·(ix − bx) + cy·(iy − by)` for base
    /// cell `(bx, by)`.
    #[inline(always)]
    pub(super) const fn line_steps(&self) -> (i32, i32) {
        (-self.det() * self.d.1, self.det() * self.d.0)
    }

    /// The heading `(sin, cos)` in the frame whose y axis is the unit
    /// vector `ĝ = det·(−d.1, d.0)/|d|`, across the runs in the direction in
    /// which the line number grows (its x axis `ĝ` turned by −90°): the
    /// frame in which the sector's y extent gives the range of lines.
    #[inline(always)]
    pub(super) fn across(&self, (sin, cos): (f32, f32)) -> (f32, f32) {
        let (cx, cy) = self.line_steps();
        let k = 1.0 / self.norm;
        let g = (cx as f32 * k, cy as f32 * k);
        (cos * g.0 + sin * g.1, cos * g.1 - sin * g.0)
    }

    /// The line of the point `(px, py)` in continuous cell coordinates of
    /// the grid (cell centres at integers), for base cell `base`.
    #[inline(always)]
    pub(super) fn line_of(&self, (px, py): (f32, f32), base: (i32, i32)) -> f32 {
        let (cx, cy) = self.line_steps();
        cx as f32 * (px - base.0 as f32) + cy as f32 * (py - base.1 as f32)
    }

    /// The grid cell at `(line, run)`, `base + run·d + line·e` (the tests').
    #[cfg(test)]
    pub(super) fn cell(&self, (line, run): (i32, i32), base: (i32, i32)) -> (i32, i32) {
        (
            base.0 + run * self.d.0 + line * self.e.0,
            base.1 + run * self.d.1 + line * self.e.1,
        )
    }

    /// The line and run of grid cell `(ix, iy)`, for base cell `base` (the
    /// tests' inverse of [`Lattice::cell`]).
    #[cfg(test)]
    pub(super) fn line_run(&self, (ix, iy): (i32, i32), base: (i32, i32)) -> (i32, i32) {
        let (dx, dy) = (ix - base.0, iy - base.1);
        let (cx, cy) = self.line_steps();
        (
            cx * dx + cy * dy,
            self.det() * (self.e.1 * dx - self.e.0 * dy),
        )
    }

    /// The base cell for runs `len` cells long on the map: `(len − 1, 0)`
    /// where the run index counts x backwards (`d = (−1, 2)`), so that it
    /// counts from 0; `(0, 0)` otherwise.
    #[inline(always)]
    pub(super) const fn base(&self, len: i32) -> (i32, i32) {
        if self.e.0 == 0 && self.det() * self.e.1 < 0 {
            (len - 1, 0)
        } else {
            (0, 0)
        }
    }

    /// `d.0·e.1 − d.1·e.0`, `±1`.
    #[inline(always)]
    pub(super) const fn det(&self) -> i32 {
        self.d.0 * self.e.1 - self.d.1 * self.e.0
    }
}

/// `√5`, the length of a `(2, 1)` step.
pub(super) const SQRT_5: f32 = 2.236_068;

/// The six lattice directions: the two diagonals, then the four `(2, 1)`
/// ones. Each `e` is the unit step along the axis whose cells the run
/// index counts (`x` for `d = (1, 1)`, `(1, 2)` and `(−1, 2)`, `y` for the
/// others), so that every run step and line step has a positive or a
/// wrapping buffer stride on a map at least 3 cells wide.
pub(super) const LATTICES: [Lattice; 6] = [
    Lattice::new((1, 1), (0, 1), core::f32::consts::SQRT_2),
    Lattice::new((-1, 1), (1, 0), core::f32::consts::SQRT_2),
    Lattice::new((2, 1), (1, 0), SQRT_5),
    Lattice::new((-2, 1), (1, 0), SQRT_5),
    Lattice::new((1, 2), (0, 1), SQRT_5),
    Lattice::new((-1, 2), (0, 1), SQRT_5),
];

/// The lattice scan of this reading, if its lattice direction
/// ([`candidate`]) crosses the dilated cone in [`LATTICE_MIN_SAVING`] lines
/// fewer than the scan along the nearer axis: the cone's extent across the
/// runs, over the lines' spacing (`Cs` along an axis, `Cs/√2` along a
/// diagonal, `Cs/√5` along a `(2, 1)` direction). The cells visited are the
/// same either way; each line costs its run's set-up. About 160
/// instructions on x86 (callgrind, `beam10_45`), for the readings
/// [`thin_enough_for_lattice`] lets through.
#[inline(never)]
pub(super) fn lattice_scan(
    pattern: &PatternRef<'_>,
    (sin, cos): (f32, f32),
    reading: Reading,
) -> Option<Lattice> {
    let meta = pattern.meta;
    let bands = Bands::new(reading, meta.cell_size)?;
    let Region { t, reach, .. } = Region::new(meta, &bands);
    let width = |rot: (f32, f32)| {
        let (lo, hi) = sector_y_extent(reach, rot, meta.half_angle);
        hi - lo + 2.0 * t * (rot.0.abs() + rot.1.abs())
    };
    let axis = if cos.abs() >= sin.abs() {
        (sin, cos)
    } else {
        (cos, sin)
    };
    let lattice = candidate((sin, cos));
    let fewer = width(axis) - width(lattice.across((sin, cos))) * lattice.norm;
    (fewer > LATTICE_MIN_SAVING * meta.cell_size).then_some(lattice)
}

/// `|sin θ·cos θ|` from which a heading `θ` is nearer a diagonal than
/// `atan ⅔` (33.7°) from the axes is (`6/13 = sin 2θ / 2` there).
pub(super) const DIAGONAL_SIN_COS: f32 = 0.461_538_47;

/// The lattice direction [`lattice_scan`] weighs against the axis for a
/// heading `(sin, cos)`: the diagonal of its quadrant within 11.3° of it
/// ([`DIAGONAL_SIN_COS`]), else the `(2, 1)` direction of its octant. For
/// a beam of no width, the one that crosses the fewest lines: along a
/// direction at `φ` from the heading over a length `L`, the beam crosses
/// `L·|sin φ|·|d|/Cs` lines, and the diagonal's equals the `(2, 1)`
/// direction's at `tan θ = ⅔`; the axis's equals the `(2, 1)` direction's at
/// `tan θ = ⅓` ([`LATTICE_SIN_COS`]). (A wider cone's own width favours the
/// sparser lines a little; one candidate keeps the choice at one width
/// against the axis's.)
#[inline(always)]
pub(super) fn candidate((sin, cos): (f32, f32)) -> Lattice {
    let same_signs = sin * cos > 0.0;
    let k = if libm::fabsf(sin * cos) >= DIAGONAL_SIN_COS {
        usize::from(!same_signs)
    } else {
        match (cos.abs() >= sin.abs(), same_signs) {
            (true, true) => 2,
            (true, false) => 3,
            (false, true) => 4,
            (false, false) => 5,
        }
    };
    LATTICES[k]
}

/// Whether a lattice scan could save [`LATTICE_MIN_SAVING`] lines at any
/// heading: at 45°, where the diagonal saves the most (more than a `(2, 1)`
/// direction does at 26.6° for any cone), a sector of range `r` and
/// half-angle `a` is `r·sin(45° + a)` wide across an axis's lines and
/// `2·r·sin a` across a diagonal's, whose lines are `Cs/√2` apart (the
/// dilations' margins are the same at 45°). False for the paper's sonar at
/// 10 cm (6.6 lines), so that its readings skip [`lattice_scan`]; true
/// only for half-angles below `atan ⅓` (18.4°).
#[inline(always)]
pub(super) fn thin_enough_for_lattice(pattern: &PatternRef<'_>) -> bool {
    use core::f32::consts::{FRAC_1_SQRT_2, SQRT_2};
    let meta = pattern.meta;
    let (hs, hc) = meta.half_angle;
    let saving = meta.fov.max_range() * ((hc + hs) * FRAC_1_SQRT_2 - 2.0 * SQRT_2 * hs);
    saving > LATTICE_MIN_SAVING * meta.cell_size
}

/// Lines a lattice scan must save over a scan along the axis to be taken:
/// its set-up, out-of-line call, clip per line and run loop cost some of
/// what the lines save. Measured on x86 (callgrind) with the paper's sonar
/// at 10 cm, which saves at most seven lines (at 45°), scanned along the
/// diagonal against along the axis: 9,176 against 9,708 instructions per
/// reading at 45° without an echo, 5,380 against 5,489 with one at 1.2 m;
/// 9,386 against 9,349 and 5,443 against 5,334 at 35°. Over the rig and
/// moving-robot cases of `scripts/icount`, thresholds of 0, 4 and 8 lines
/// came within 0.6 % of each other, 8 the lowest on the rig cycles.
pub(super) const LATTICE_MIN_SAVING: f32 = 8.0;
