//! Applying one reading to the global map (paper §3.3): place the pattern at
//! the sensor's pose, classify each covered global cell (Eq. 2), take its
//! occupancy (Eq. 3) and fuse it (Eq. 5).
//!
//! **Which cells are visited.** A lattice entry is non-zero only if its
//! `Cs`-cell meets the cone, and a global cell takes the entry within `h/2`
//! of its centre along each sensor axis, so the centres that can change lie
//! in the cone dilated by a sensor-aligned square of half-side
//! `t = (Cs + h)/2`, and no farther than `S + Cs/2` from the sensor (beyond
//! that, Eq. 2 says unknown). The grid is scanned in runs of cells along the
//! grid axis closest to the cone's axis (rows for a cone pointing within 45°
//! of ±x, columns otherwise), so runs are as long as the cone; on hosted
//! targets a thin cone between an axis and a diagonal is scanned along a
//! lattice direction of the grid nearer its own, `(±1, 1)` or `(±2, 1)` and
//! `(±1, 2)`, when it crosses fewer lines that way (see `Scan::new_lattice`:
//! at 10 cm a 1°, 10 m beam at 45° is 5 lines instead of 74, at 30° 20
//! instead of 53, as the test `lattice_scans_cross_fewer_lines` prints,
//! and the same cells get the same bits); each run's
//! interval is cut by four half-planes, linear in the line number: the
//! cone's two edges, each moved out by the dilation, and the tangents that
//! close it within that circle (the line behind the sensor and the tangent
//! across the axis for a cone up to 30° either side, two tangents for a
//! wider one: see `bounds`): O(1) per run, no division and no square root.
//! The work per reading is therefore proportional to the cells the pattern
//! covers, never to the map size: over poses all over a map, 1.41 cells
//! visited per cell changed for the paper's sonar, 1.26–1.30 for cones of
//! 40° to 180°, 2.27 for a 1° beam (`cargo test --release --lib
//! visited_cells -- --nocapture`).
//!
//! **Per visited cell**: the centre's sensor-frame coordinates `(u, v)` in
//! fixed point (two integer adds from the previous cell), the nearest lattice
//! entry by two shifts, `Dc² = u² + v²` in `i64` against the reading's bands,
//! then Eq. 5 on the stored probability (two multiplications and one
//! division, see [`crate::bayes`]) and a clamp, except for a cell stored on
//! the bound the reading pushes against, which stays as it is. No square
//! root, logarithm or float-to-int conversion.
//!
//! **Classification uses the global cell's own centre.** Eq. 2 is evaluated
//! with `Dc` the distance from the sensor to the centre of the global cell
//! being updated; only `Occup0` comes from the pattern. This choice keeps the
//! obstacle arc where the echo put it whatever the sensor's heading, and the
//! interpolation error confined to the cone's edges.
//!
//! Cells of the region that lie outside the map are skipped, and counted
//! in [`Update::off_map`] by the length of each run's off-map part: the
//! off-map part of a cone costs nothing per cell (a count of the cells it
//! would have changed would have to walk them).

use crate::bayes::{SKIP_BOUND_CELLS, carries_evidence, max_nonnegative, mul};
use crate::cell::{Cell, fuse_evidence_unskipped};
use crate::classify::{Bands, FixedBands, Reading};
use crate::grid::GridViewMut;
use crate::grid::Layout;
use crate::pattern::AsPattern;
use crate::pattern::PatternRef;
use crate::pattern::Table;
use crate::pose::sincos;
use crate::{Clamp, Error, Measurement, Pose};

mod float;
use float::{ceil_index, floor_index, fmax, fmin, gt, le, wide_mul};

/// What one reading did to the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Update {
    /// Cells of the map that the reading changed the evidence of (free or
    /// occupied, inside the cone).
    pub updated: usize,
    /// Cells of the region the reading covers that lie off the map, counted
    /// by interval, at no cost per cell. An upper bound on the off-map cells
    /// the reading would have changed: the region is the cone dilated by
    /// about one cell (see the module docs), so the count also takes in
    /// unknown cells along the cone's edges, and it is 0 exactly when the
    /// whole region lies on the map. Counted within about one sensor range
    /// of the map's edges: a sensor mounted farther than that from the map
    /// cannot reach it, and its cells are not counted.
    pub off_map: usize,
    /// How the reading was read.
    pub outcome: Outcome,
}

/// How a reading was interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Outcome {
    /// An echo inside the sensor's range.
    #[default]
    Echo,
    /// No echo: the whole cone was marked free.
    NoEcho,
    /// No return, trusted up to a shorter range ([`crate::NoEcho::FreeUpTo`]).
    FreeUpTo,
    /// Below the minimum range and ignored: nothing changed.
    BelowMinRange,
    /// Skipped ([`crate::Measurement::Skip`], or a no return under
    /// [`crate::NoEcho::Ignore`]): nothing changed.
    Skipped,
}

impl<C: Cell> GridViewMut<'_, C> {
    /// Apply one reading `reading` (metres) of a sensor at world pose
    /// `sensor` whose pattern is `pattern`: Eq. 2, 3 and 5 on every global
    /// cell the cone covers.
    ///
    /// Work: proportional to the cells covered (see the module docs). No
    /// heap and no recursion; the per-reading state is one `Scan` value of
    /// under 232 bytes on a 64-bit host (232 with the tests' own fields,
    /// under 256, asserted in the tests) plus a few scalars.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN/∞ pose or reading,
    /// [`Error::NegativeRange`], [`Error::CellSizeMismatch`] if the pattern
    /// was built for another cell size, [`Error::CoordinateOutOfRange`] if the
    /// map reaches farther than `MAX_COORDINATE_CELLS` from zero,
    /// [`Error::PoseOffMap`] if the sensor is outside the map. The map is
    /// unchanged on error.
    pub fn update<P: AsPattern + ?Sized, M: Into<Measurement>>(
        &mut self,
        pattern: &P,
        sensor: Pose,
        reading: M,
    ) -> Result<Update, Error> {
        let pattern = pattern.pattern_ref();
        let reading = check(&pattern, self, &sensor, reading)?;
        Ok(apply(&pattern, self, &sensor, reading))
    }
}

/// A half-plane `nx·dx + ny·dy + off >= 0` in offsets `(dx, dy)` from the
/// sensor along the scan's (run, line) axes, with `1/nx` for cutting a run
/// without dividing.
#[derive(Debug, Clone, Copy)]
struct HalfPlane {
    nx: f32,
    ny: f32,
    off: f32,
    inv_nx: f32,
}

impl HalfPlane {
    /// The sensor-frame half-plane `n·(u, v) >= −t·(|n.u| + |n.v|)` (the
    /// half-plane `n·p >= 0` dilated by the sensor-aligned square of
    /// half-side `t`), in world offsets for a sensor heading `(sin, cos)`.
    #[inline(always)]
    fn new(n: (f32, f32), t: f32, (sin, cos): (f32, f32)) -> Self {
        let nx = cos * n.0 - sin * n.1;
        let ny = sin * n.0 + cos * n.1;
        HalfPlane {
            nx,
            ny,
            off: t * (n.0.abs() + n.1.abs()),
            inv_nx: if nx != 0.0 { 1.0 / nx } else { 0.0 },
        }
    }

    /// The sensor-frame half-plane `n·(u, v) >= −radius` for a unit `n`:
    /// the side of the scanned circle's tangent with normal `−n` that holds
    /// the circle (every point within `radius` of the sensor).
    #[inline(always)]
    fn tangent(n: (f32, f32), radius: f32, (sin, cos): (f32, f32)) -> Self {
        let nx = cos * n.0 - sin * n.1;
        let ny = sin * n.0 + cos * n.1;
        HalfPlane {
            nx,
            ny,
            // A hundred-thousandth outward: the bound stays conservative
            // through the rounding of the cut's coefficients.
            off: radius * TANGENT_SLACK,
            inv_nx: if nx != 0.0 { 1.0 / nx } else { 0.0 },
        }
    }

    /// Narrow the run interval `[lo, hi]` of `dx` on the line at offset `dy`.
    /// Returns `false` if the line misses the half-plane altogether.
    /// (The tests' reference for the run bounds.)
    #[cfg(test)]
    fn cut(&self, dy: f32, lo: &mut f32, hi: &mut f32) -> bool {
        // nx·dx >= rhs
        let rhs = -(self.ny * dy + self.off);
        if self.nx > 0.0 {
            *lo = fmax(*lo, rhs * self.inv_nx);
        } else if self.nx < 0.0 {
            *hi = fmin(*hi, rhs * self.inv_nx);
        } else if rhs > 0.0 {
            return false;
        }
        true
    }
}

/// Which bound a half-plane puts on a line's run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    /// The run starts at the cut's [`Lin`] or later.
    Lower,
    /// The run ends at the cut's [`Lin`] or earlier.
    Upper,
    /// The half-plane is parallel to the runs: the whole line is in it if
    /// the cut's [`Lin`] is `>= 0`, else none of it.
    Whole,
}

/// A value linear in the line number, `c0 + line·c1`: a run bound in run
/// cells (one multiply-add per line instead of cutting the run in metres
/// and converting).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Lin {
    c0: f32,
    c1: f32,
}

impl Lin {
    /// A lower bound below every run: a side of [`Sorted`] with fewer than
    /// three cuts fills its other slots with it.
    const NO_LOWER: Lin = Lin {
        c0: -UNBOUNDED,
        c1: 0.0,
    };
    /// An upper bound beyond every run.
    const NO_UPPER: Lin = Lin {
        c0: UNBOUNDED,
        c1: 0.0,
    };

    /// The value on line `lf`.
    #[inline(always)]
    fn at(&self, lf: f32) -> f32 {
        self.c0 + mul(lf, self.c1)
    }

    /// For a half-plane parallel to the runs ([`Side::Whole`]): whether
    /// line `lf` lies in it.
    #[inline(always)]
    fn holds(&self, lf: f32) -> bool {
        le(0.0, self.at(lf))
    }
}

/// A [`HalfPlane`] as a bound on the runs: its side and its value.
#[inline(always)]
fn cut(plane: &HalfPlane, (d0, centre, cs, inv_cs): (f32, f32, f32, f32)) -> (Side, Lin) {
    if plane.nx == 0.0 {
        // ny·d + off >= 0.
        return (
            Side::Whole,
            Lin {
                c0: plane.ny * d0 + plane.off,
                c1: plane.ny * cs,
            },
        );
    }
    // nx·dx >= −(ny·d + off): dx bounded by −(ny·d + off)/nx, which is a
    // lower bound for nx > 0 and an upper one for nx < 0.
    let k = plane.inv_nx * inv_cs;
    let side = if plane.nx > 0.0 {
        Side::Lower
    } else {
        Side::Upper
    };
    let lin = Lin {
        c0: centre - k * (plane.ny * d0 + plane.off),
        c1: -k * plane.ny * cs,
    };
    (side, lin)
}

/// [`cut`] of each of the four half-planes, by a constant index (no
/// closure: LLVM would outline it).
#[inline(always)]
fn all_cuts(planes: &[HalfPlane; 4], line0: (f32, f32, f32, f32)) -> [(Side, Lin); 4] {
    [
        cut(&planes[0], line0),
        cut(&planes[1], line0),
        cut(&planes[2], line0),
        cut(&planes[3], line0),
    ]
}

/// A [`HalfPlane`] of [`bounds`] in world offsets from the sensor, as a
/// bound on the runs of a lattice scan ([`Scan::new_lattice`]) whose run
/// step is the world vector `r` (`Cs·d`) and line step `e` (`Cs·e`), with
/// `p0` the offset of the centre of its cell at line 0, run 0. The cell at
/// `(line, run)` is in the half-plane when `n₀ + run·(n·r) + line·(n·e)
/// >= 0`, `n₀ = n·p0 + off`: a bound on the run for `n·r ≠ 0`, a test of
/// the line for `n·r = 0`.
#[inline(always)]
fn cut_lattice(plane: &HalfPlane, p0: (f32, f32), r: (f32, f32), e: (f32, f32)) -> (Side, Lin) {
    let nr = plane.nx * r.0 + plane.ny * r.1;
    let ne = plane.nx * e.0 + plane.ny * e.1;
    let n0 = plane.nx * p0.0 + plane.ny * p0.1 + plane.off;
    if nr == 0.0 {
        return (Side::Whole, Lin { c0: n0, c1: ne });
    }
    let k = 1.0 / nr;
    let side = if nr > 0.0 { Side::Lower } else { Side::Upper };
    (
        side,
        Lin {
            c0: -n0 * k,
            c1: -ne * k,
        },
    )
}

/// The run bounds of this target: [`InOrder`] on a microcontroller or a
/// core without an FPU, [`Sorted`] on hosted targets with one.
#[cfg(not(any(
    target_os = "none",
    target_arch = "riscv32",
    target_arch = "riscv64",
    all(target_arch = "arm", not(target_abi = "eabihf"))
)))]
type Cuts = Sorted;
/// The run bounds of this target (see the other definition).
#[cfg(any(
    target_os = "none",
    target_arch = "riscv32",
    target_arch = "riscv64",
    all(target_arch = "arm", not(target_abi = "eabihf"))
))]
type Cuts = InOrder;

/// The scan's run bounds on hosted targets with an FPU, sorted by side at
/// set-up so that a line takes the largest of three lower bounds and the
/// smallest of three upper ones, with no test of a bound's side per line:
/// six multiply-adds and four `maxss`/`minss` on x86, no branch (x86
/// `rig_cycles` 49,121 → 45,731 instructions, `beam10_45` 28,264 →
/// 25,022). Not on microcontrollers: on a Cortex-M4F it saved 2.4–3.3 % of
/// a rig cycle but took 32–120 bytes more stack, and without an FPU the
/// unused slots' multiply-adds are library calls (the compiler turns the
/// test that would skip them into a select).
///
/// Three slots per side are enough for [`bounds`]' four half-planes: the
/// line behind the sensor and the tangent across the axis have exactly
/// opposite normals (so opposite sides: neither is parallel to the runs,
/// which go along the axis within 45° of the cone's); the two tangents of a
/// wider cone lie on one side (their normals are within 45° of the cone's
/// back, and the cone's axis within 45° of the runs' axis), and the cone's
/// two edges, whose normals sum to `2 sin(half-angle)` times the axis with
/// a sine of at least ½ there, not both on that side. A half-plane parallel
/// to the runs ([`Side::Whole`]) narrows the range of lines instead. (The
/// test `run_bounds_fit_their_slots` checks the count over headings and
/// angles, and that both kinds of bounds give the same runs; were a fourth
/// bound to come on one side, it would be dropped, which only widens the
/// runs.)
#[derive(Debug, Clone, Copy)]
// Each kind of bounds is used on its own targets, and both in the tests.
#[cfg_attr(not(test), allow(dead_code))]
struct Sorted {
    lower: [Lin; 3],
    upper: [Lin; 3],
}

// Each kind of bounds is used on its own targets, and both in the tests.
#[cfg_attr(not(test), allow(dead_code))]
impl Sorted {
    /// The cuts of `planes` for lines at offset `d0 + line·cs` from the
    /// sensor and a sensor at run cell `centre` (`line0`), into their sides'
    /// slots, and the lines `first..=last` (`lines`) narrowed to those
    /// inside the half-planes parallel to the runs; `counts` counts those
    /// half-planes and the bounds beyond a side's three slots (the tests
    /// read them).
    #[inline(always)]
    fn new(
        planes: &[HalfPlane; 4],
        line0: (f32, f32, f32, f32),
        lines: &mut (i32, i32),
        counts: &mut CutCounts,
    ) -> Self {
        let mut cuts = Sorted::EMPTY;
        let mut filled = (0, 0);
        for plane in planes {
            cuts.place(cut(plane, line0), &mut filled, lines, counts);
        }
        cuts
    }

    /// [`Sorted::new`] from the half-planes already cut.
    #[inline(always)]
    fn from_cuts(
        planes: &[(Side, Lin); 4],
        lines: &mut (i32, i32),
        counts: &mut CutCounts,
    ) -> Self {
        let mut cuts = Sorted::EMPTY;
        let mut filled = (0, 0);
        for &plane in planes {
            cuts.place(plane, &mut filled, lines, counts);
        }
        cuts
    }

    /// No bounds: every slot beyond every run.
    const EMPTY: Sorted = Sorted {
        lower: [Lin::NO_LOWER; 3],
        upper: [Lin::NO_UPPER; 3],
    };

    /// Put one cut in the next slot of its side (`filled` counts the slots
    /// taken on each side), or narrow the lines by it.
    #[inline(always)]
    fn place(
        &mut self,
        (side, lin): (Side, Lin),
        (lower, upper): &mut (usize, usize),
        lines: &mut (i32, i32),
        counts: &mut CutCounts,
    ) {
        let slot = match side {
            Side::Lower => {
                *lower += 1;
                self.lower.get_mut(*lower - 1)
            }
            Side::Upper => {
                *upper += 1;
                self.upper.get_mut(*upper - 1)
            }
            Side::Whole => {
                counts.whole += 1;
                whole_lines(&lin, lines);
                return;
            }
        };
        match slot {
            Some(slot) => *slot = lin,
            None => counts.dropped += 1,
        }
    }

    /// The run interval `[lo, hi]` (in run cells) on line `lf`: the
    /// largest lower bound and the smallest upper one. No test of `lo >
    /// hi`: the two roundings of [`Scan::run_range`] clamp into ranges one
    /// apart, so an empty interval comes out as `first > last` whatever its
    /// place (NaN, which the validated inputs never give, too: it rounds to
    /// the far end of either range).
    #[inline(always)]
    fn range(&self, lf: f32) -> Option<(f32, f32)> {
        let [l0, l1, l2] = &self.lower;
        let [u0, u1, u2] = &self.upper;
        Some((
            fmax(fmax(l0.at(lf), l1.at(lf)), l2.at(lf)),
            fmin(fmin(u0.at(lf), u1.at(lf)), u2.at(lf)),
        ))
    }
}

/// The scan's run bounds on microcontrollers and cores without an FPU: the
/// four cuts in the order of [`bounds`], each applied by its side.
#[derive(Debug, Clone, Copy)]
// Each kind of bounds is used on its own targets, and both in the tests.
#[cfg_attr(not(test), allow(dead_code))]
struct InOrder {
    cuts: [(Side, Lin); 4],
}

// Each kind of bounds is used on its own targets, and both in the tests.
#[cfg_attr(not(test), allow(dead_code))]
impl InOrder {
    /// The cuts of `planes`, as [`Sorted::new`] takes them, in their order
    /// (the lines stay: each line tests the half-planes parallel to the
    /// runs).
    #[inline(always)]
    fn new(
        planes: &[HalfPlane; 4],
        line0: (f32, f32, f32, f32),
        lines: &mut (i32, i32),
        counts: &mut CutCounts,
    ) -> Self {
        Self::from_cuts(&all_cuts(planes, line0), lines, counts)
    }

    /// [`InOrder::new`] from the half-planes already cut.
    #[inline(always)]
    fn from_cuts(cuts: &[(Side, Lin); 4], _: &mut (i32, i32), _: &mut CutCounts) -> Self {
        InOrder { cuts: *cuts }
    }

    /// The run interval `[lo, hi]` on line `lf`, `None` if a half-plane
    /// parallel to the runs leaves the line out or the interval is empty.
    #[inline(always)]
    fn range(&self, lf: f32) -> Option<(f32, f32)> {
        let (mut lo, mut hi) = (-UNBOUNDED, UNBOUNDED);
        // Each cut by a constant index, not by iterating the array: a loop
        // over it would keep the whole `Scan` in memory (and its fields in
        // registers and spill slots too).
        if !(narrow(&self.cuts[0], lf, &mut lo, &mut hi)
            && narrow(&self.cuts[1], lf, &mut lo, &mut hi)
            && narrow(&self.cuts[2], lf, &mut lo, &mut hi)
            && narrow(&self.cuts[3], lf, &mut lo, &mut hi))
        {
            return None;
        }
        if gt(lo, hi) {
            return None;
        }
        Some((lo, hi))
    }
}

/// Narrow the run interval `[lo, hi]` by `cut` on line `lf`; `false` if
/// the line misses the half-plane altogether.
#[inline(always)]
fn narrow((side, lin): &(Side, Lin), lf: f32, lo: &mut f32, hi: &mut f32) -> bool {
    match side {
        Side::Lower => *lo = fmax(*lo, lin.at(lf)),
        Side::Upper => *hi = fmin(*hi, lin.at(lf)),
        Side::Whole => return lin.holds(lf),
    }
    true
}

/// What [`Sorted::new`] did with a scan's half-planes, beyond filling the
/// slots: how many were parallel to the runs, and how many found their
/// side's slots full (none: see [`Sorted`]).
#[derive(Debug, Clone, Copy, Default)]
struct CutCounts {
    whole: usize,
    dropped: usize,
}

/// Narrow the lines `first..=last` to those where `lin >= 0` (a
/// half-plane parallel to the runs): `lin` is monotonic in the line (so is
/// its rounding), so those lines are one interval, found from both ends.
/// Only for a cone edge or tangent exactly parallel to the runs; at most
/// one step per line of the scan.
fn whole_lines(lin: &Lin, (first, last): &mut (i32, i32)) {
    while *first <= *last && !lin.holds(*first as f32) {
        *first += 1;
    }
    while *last >= *first && !lin.holds(*last as f32) {
        *last -= 1;
    }
}

/// The four half-planes that bound a scan's runs, in the sensor frame
/// rotated by `rot` (`mirror` −1 when the scan's axes are swapped): the
/// cone's two edges (dilated by `t`), then, for a cone of half-angle
/// `(sin, cos) = half` up to 30°, the line behind the sensor (dilated) and
/// the scanned circle's tangent across the axis; for a wider cone, the
/// circle's tangents at ±half the half-angle (behind the sensor the two
/// dilated edges meet within `2.9·t` of it, and bound the runs there).
///
/// Together they contain the dilated cone within `radius`, with no square
/// root per line: the circle's chord, which bounded the runs before, took
/// one, a library routine on every Cortex-M and on RISC-V (about 80
/// instructions on a Cortex-M4F). For a cone of half-angle `a` they add
/// the region between the arc and the tangents: `tan a / a − 1` of the
/// sector up to 30° (1 % for the paper's sonar, 0.003 % for a 1° laser
/// beam, 10 % at 30°), `2 tan (a/2) / a − 1` beyond (2 % at 30°, 10 % at
/// 60°, 27 % for a half-disk). Those cells are visited and left unchanged:
/// they lie beyond the reading's reach, where Eq. 2 says unknown. Measured
/// (the test `visited_cells_per_touched_cell`), the cells visited per cell
/// changed went from 1.395 to 1.414 for the paper's sonar (20° in all),
/// 1.231 to 1.286 at 40°, 1.189 to 1.299 at 60°, 1.083 to 1.300 for a
/// half-disk, and stayed at 2.27–2.28 for a 1° beam.
#[inline(always)]
fn bounds(half: (f32, f32), mirror: f32, t: f32, radius: f32, rot: (f32, f32)) -> [HalfPlane; 4] {
    let (hs, hc) = half;
    let edges = [
        HalfPlane::new((hs, mirror * hc), t, rot),
        HalfPlane::new((hs, -mirror * hc), t, rot),
    ];
    if hc >= TANGENT_COS {
        [
            edges[0],
            edges[1],
            HalfPlane::new((1.0, 0.0), t, rot),
            HalfPlane::tangent((-1.0, 0.0), radius, rot),
        ]
    } else {
        // cos and sin of half the half-angle (at least 15°, so no
        // cancellation).
        let c = crate::pose::sqrt(0.5 * (1.0 + hc));
        let s = hs / (2.0 * c);
        [
            edges[0],
            edges[1],
            HalfPlane::tangent((-c, -s), radius, rot),
            HalfPlane::tangent((-c, s), radius, rot),
        ]
    }
}

/// Whether a scan may run along a lattice direction of the grid other than
/// an axis ([`Scan::new_lattice`]): on hosted targets. Not on
/// microcontrollers: with scans along the diagonals (before the `(2, 1)`
/// directions), the second set-up and line loop took the Cortex-M4F
/// footprint firmware's update + rig + merge from 7,428 to 12,108 bytes of
/// flash (`bash .ci/firmware` with this set for every target), over its
/// 10,240-byte goal, for the thin beams such robots seldom carry.
const LATTICE_RUNS: bool = !cfg!(target_os = "none");

/// `|sin θ·cos θ|` from which a heading `θ` is more than `atan ⅓` (18.4°)
/// from both axes (`3/10 = sin 2θ / 2` there): only there can a scan along
/// a lattice direction have fewer lines than one along the nearer axis
/// ([`lattice_scan`]). Nearer the axis, a run along `(3, 1)` would be
/// needed, which is not done.
const LATTICE_SIN_COS: f32 = 0.3;

/// A direction of runs across the grid other than an axis, and the step
/// from one line to the next: cell `(ix, iy) = base + run·d + line·e`
/// ([`Scan::new_lattice`] chooses `base` so that the runs on the map are
/// `0..len`). `d` and `e` span the grid's cells one to one (`d.0·e.1 −
/// d.1·e.0 = ±1`, the `det`), so each cell is in one line and one run.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Lattice {
    d: (i32, i32),
    e: (i32, i32),
    /// `|d|`: lines are `Cs/|d|` apart across the runs.
    norm: f32,
}

impl Lattice {
    /// The lattice of run step `d`, line step `e` and `|d| = norm`.
    const fn new(d: (i32, i32), e: (i32, i32), norm: f32) -> Self {
        Lattice { d, e, norm }
    }

    /// Whether the runs step two cells along one axis (`(±2, 1)`,
    /// `(±1, 2)`, `|d| = √5`; `√2` for a diagonal), so that the clip across
    /// it halves ([`Clip::at`]). Tested on `|d|`: the same test on `d`'s
    /// components took the x86 rig cycle, which never takes a lattice
    /// scan, 2 instructions more (the code around the dispatch).
    #[inline(always)]
    fn halves(&self) -> bool {
        self.norm > 2.0
    }

    /// The line number's change per grid cell along x and y,
    /// `det·(−d.1, d.0)`: line `l = cx·(ix − bx) + cy·(iy − by)` for base
    /// cell `(bx, by)`.
    #[inline(always)]
    const fn line_steps(&self) -> (i32, i32) {
        (-self.det() * self.d.1, self.det() * self.d.0)
    }

    /// The heading `(sin, cos)` in the frame whose y axis is the unit
    /// vector `ĝ = det·(−d.1, d.0)/|d|`, across the runs in the direction in
    /// which the line number grows (its x axis `ĝ` turned by −90°): the
    /// frame in which the sector's y extent gives the range of lines.
    #[inline(always)]
    fn across(&self, (sin, cos): (f32, f32)) -> (f32, f32) {
        let (cx, cy) = self.line_steps();
        let k = 1.0 / self.norm;
        let g = (cx as f32 * k, cy as f32 * k);
        (cos * g.0 + sin * g.1, cos * g.1 - sin * g.0)
    }

    /// The line of the point `(px, py)` in continuous cell coordinates of
    /// the grid (cell centres at integers), for base cell `base`.
    #[inline(always)]
    fn line_of(&self, (px, py): (f32, f32), base: (i32, i32)) -> f32 {
        let (cx, cy) = self.line_steps();
        cx as f32 * (px - base.0 as f32) + cy as f32 * (py - base.1 as f32)
    }

    /// The grid cell at `(line, run)`, `base + run·d + line·e` (the tests').
    #[cfg(test)]
    fn cell(&self, (line, run): (i32, i32), base: (i32, i32)) -> (i32, i32) {
        (
            base.0 + run * self.d.0 + line * self.e.0,
            base.1 + run * self.d.1 + line * self.e.1,
        )
    }

    /// The line and run of grid cell `(ix, iy)`, for base cell `base` (the
    /// tests' inverse of [`Lattice::cell`]).
    #[cfg(test)]
    fn line_run(&self, (ix, iy): (i32, i32), base: (i32, i32)) -> (i32, i32) {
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
    const fn base(&self, len: i32) -> (i32, i32) {
        if self.e.0 == 0 && self.det() * self.e.1 < 0 {
            (len - 1, 0)
        } else {
            (0, 0)
        }
    }

    /// `d.0·e.1 − d.1·e.0`, `±1`.
    #[inline(always)]
    const fn det(&self) -> i32 {
        self.d.0 * self.e.1 - self.d.1 * self.e.0
    }
}

/// `√5`, the length of a `(2, 1)` step.
const SQRT_5: f32 = 2.236_068;

/// The six lattice directions: the two diagonals, then the four `(2, 1)`
/// ones. Each `e` is the unit step along the axis whose cells the run
/// index counts (`x` for `d = (1, 1)`, `(1, 2)` and `(−1, 2)`, `y` for the
/// others), so that every run step and line step has a positive or a
/// wrapping buffer stride on a map at least 3 cells wide.
const LATTICES: [Lattice; 6] = [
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
fn lattice_scan(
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
const DIAGONAL_SIN_COS: f32 = 0.461_538_47;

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
fn candidate((sin, cos): (f32, f32)) -> Lattice {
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
fn thin_enough_for_lattice(pattern: &PatternRef<'_>) -> bool {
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
const LATTICE_MIN_SAVING: f32 = 8.0;

/// `cos 30°`: cones up to this half-angle are closed by the line behind
/// the sensor and one tangent, wider ones by two tangents ([`bounds`]).
const TANGENT_COS: f32 = 0.866_025_4;

/// `1 + 10⁻⁵`: see [`HalfPlane::tangent`].
const TANGENT_SLACK: f32 = 1.000_01;

/// A run bound beyond every run's reach (the index clamps take it to the
/// map's slack): each line's run starts unbounded and the cuts bound it.
const UNBOUNDED: f32 = 1.0e9;

/// The y-extent `(min, max)` of offsets of the sector of radius `radius`,
/// half-angle with `(sin, cos) = half`, about heading `(sin, cos) = axis`:
/// the apex, the two arc ends, and the arc's top or bottom if it passes
/// through straight up or down.
#[inline(always)]
fn sector_y_extent(radius: f32, axis: (f32, f32), half: (f32, f32)) -> (f32, f32) {
    // Edge directions at heading ∓ half.
    let s0 = axis.0 * half.1 - axis.1 * half.0; // sin(θ − h)
    let s1 = axis.0 * half.1 + axis.1 * half.0; // sin(θ + h)
    let c0 = axis.1 * half.1 + axis.0 * half.0; // cos(θ − h)
    let c1 = axis.1 * half.1 - axis.0 * half.0; // cos(θ + h)
    let mut lo = fmin(0.0, radius * fmin(s0, s1));
    let mut hi = fmax(0.0, radius * fmax(s0, s1));
    // The arc sweeps counter-clockwise from edge 0 to edge 1 by at most π:
    // it passes (0, 1) if (0, 1) is left of edge 0 and right of edge 1.
    if c0 >= 0.0 && c1 <= 0.0 {
        hi = radius;
    }
    if c0 <= 0.0 && c1 >= 0.0 {
        lo = -radius;
    }
    (lo, hi)
}

/// Check a single-sensor update: finite pose on the map, matching cell size,
/// valid reading.
pub(crate) fn check<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &GridViewMut<'_, C>,
    sensor: &Pose,
    reading: impl Into<Measurement>,
) -> Result<Reading, Error> {
    sensor.check()?;
    check_cell_size(pattern, grid)?;
    check_extent(grid)?;
    let reading = Reading::new(reading, &pattern.meta.fov)?;
    grid.layout()
        .cell_of(sensor.x, sensor.y)
        .ok_or(Error::PoseOffMap)?;
    Ok(reading)
}

/// `Ok` if the whole map lies within `MAX_COORDINATE_CELLS` of zero.
pub(crate) fn check_extent<C: Cell>(grid: &GridViewMut<'_, C>) -> Result<(), Error> {
    if grid.layout().in_range() {
        Ok(())
    } else {
        Err(Error::CoordinateOutOfRange)
    }
}

pub(crate) fn check_cell_size<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &GridViewMut<'_, C>,
) -> Result<(), Error> {
    // An empty pattern and an unplaced grid both have cell size 0: they
    // match each other but nothing else, and must not scan.
    let cs = pattern.meta.cell_size;
    if cs == grid.layout().geometry.cell_size() && cs > 0.0 {
        Ok(())
    } else {
        Err(Error::CellSizeMismatch)
    }
}

/// One axis of the scan: the grid's x (columns) or y (rows), as seen by a
/// scan that walks runs of cells along one axis and lines along the other.
#[derive(Debug, Clone, Copy)]
struct Axis {
    /// World coordinate of the map's edge and of the sensor on this axis.
    origin: f32,
    sensor: f32,
    /// Cells on this axis, and the index step in the cell buffer.
    len: i32,
    stride: i32,
    /// Index of the cell under the sensor, and the fixed-point `(u, v)`
    /// change from one cell to the next along this axis.
    at_sensor: i32,
    step: (i32, i32),
}

impl Axis {
    /// The axis of a map edge at `origin` (cells of `cs`, `len` of them,
    /// `stride` apart) for a sensor at `at` on it, with the fixed-point
    /// `step` of one cell; the sensor's cell clamped to `slack` cells
    /// around the map. Inlined: out of line, it (and the soft-float
    /// division it calls) would add its frame to the deepest stack.
    #[inline(always)]
    fn new(
        origin: f32,
        at: f32,
        (len, stride): (i32, i32),
        step: (f32, f32),
        (cs, slack): (f32, i32),
        table: &Table<'_>,
    ) -> Self {
        Axis {
            origin,
            sensor: at,
            len,
            stride,
            at_sensor: floor_index((at - origin) / cs, -slack - len, len + slack),
            step: (table.fixed_point(step.0), table.fixed_point(step.1)),
        }
    }
}

/// `p + k·a + m·b` in wrapping arithmetic, for `(k, m)` and steps `(a, b)`.
#[inline(always)]
fn step_by(p: (i32, i32), (k, m): (i32, i32), (a, b): ((i32, i32), (i32, i32))) -> (i32, i32) {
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
fn back(anchor: (i32, i32), run: &Axis, line: &Axis) -> (i32, i32) {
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
struct Scan<'p> {
    table: Table<'p>,
    bands: FixedBands,
    /// The half-planes of [`bounds`] as bounds on the run, in run cells,
    /// linear in the line number.
    cuts: Cuts,
    slack: i32,
    run: Axis,
    line: Axis,
    /// Fixed-point `(u, v)` of the centre of the cell at line 0, run 0
    /// (grid cell `(0, 0)`, or a lattice scan's base cell), carried back
    /// from the cell under the sensor in wrapping arithmetic (it may lie
    /// far off the map).
    origin: (i32, i32),
    /// `|run step|²` in fixed point: the second difference of `Dc²` along
    /// a run.
    step2: i64,
    /// For a lattice scan ([`Scan::new_lattice`]), the runs of each line
    /// that lie within the map across the grid axis the run index does not
    /// count (within the other, they are `0..run.len`), and the buffer index
    /// of the cell at line 0, run 0; unused by a scan along an axis.
    clip: Clip,
    row0: i32,
    /// The index of the lattice in [`LATTICES`], for the tests (`None`
    /// along an axis).
    #[cfg(test)]
    lattice: Option<u8>,
    /// The lines that cross the map, for the tests.
    #[cfg(test)]
    map_lines: (i32, i32),
    /// What the set-up did with the half-planes (for the tests).
    #[cfg(test)]
    counts: CutCounts,
}

/// The region a reading's scan visits (module docs): the cone dilated by
/// the sensor-aligned square of half-side `t`, within `radius` of the
/// sensor; `support` is the farthest the pattern reaches, `reach` the
/// radius of the sector whose extent bounds the lines (a visited centre is
/// `p = s + e` with `s` in the cone, `e` in the square, `|e| <= t·√2`, and
/// `|p| <= radius`, so `s` lies within `min(r, radius + t·√2)`).
#[derive(Clone, Copy)]
struct Region {
    t: f32,
    support: f32,
    radius: f32,
    reach: f32,
}

impl Region {
    #[inline(always)]
    fn new(meta: &crate::pattern::Meta, bands: &Bands) -> Self {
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
struct Clip {
    p: i32,
    q: i32,
    m: i32,
}

impl Clip {
    /// The clip of coordinate `o + k·run + line` to `0..n`.
    #[inline(always)]
    fn new(o: i32, k: i32, n: i32) -> Self {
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
    fn at<const HALF: bool>(&self, line: i32) -> (i32, i32) {
        let s = i32::from(HALF);
        let ml = self.m.wrapping_mul(line);
        (
            -(self.p.wrapping_add(ml) >> s),
            self.q.wrapping_sub(ml) >> s,
        )
    }
}

/// The grid's x and y axes for a sensor at `sensor` heading `(sin, cos)`
/// (see [`Axis::new`]), and the fixed-point sensor-frame coordinates of
/// the centre of the cell under the sensor (the anchor of [`Scan::at`]).
#[inline(always)]
fn grid_axes(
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
    let x = Axis::new(x0, sensor.x, (w, 1), (cs * cos, -cs * sin), scale, table);
    let y = Axis::new(y0, sensor.y, (h, w), (cs * sin, cs * cos), scale, table);
    let dx = x0 + (x.at_sensor as f32 + 0.5) * cs - sensor.x;
    let dy = y0 + (y.at_sensor as f32 + 0.5) * cs - sensor.y;
    let anchor = (
        table.fixed_point(dx * cos + dy * sin),
        table.fixed_point(-dx * sin + dy * cos),
    );
    (x, y, anchor)
}

impl<'p> Scan<'p> {
    /// The scan and its range of lines.
    #[inline(always)]
    fn new(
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
        let slack = fmin((support + margin) / cs + 2.0, 1.0e7) as i32;
        let table = pattern.table();
        // No closures here: LLVM outlines them, and their frames (and the
        // soft-float calls below them) add to the deepest stack.
        let (x, y, anchor) = grid_axes(layout, sensor, (sin, cos), (cs, slack), &table);
        let (run, line) = if along_x { (x, y) } else { (y, x) };
        let to_cell = |c: f32| (c - line.origin) / cs - 0.5;
        let first = ceil_index(
            to_cell(line.sensor + e_lo - margin),
            -slack,
            line.len + slack + 1,
        );
        let last = floor_index(
            to_cell(line.sensor + e_hi + margin),
            -slack - 1,
            line.len + slack,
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
    fn new_lattice(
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
        let (x, y, anchor) = grid_axes(layout, sensor, (sin, cos), (cs, slack), &table);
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
    fn clip_at<const HALF: bool>(&self, line: i32) -> (i32, i32) {
        let (a, b) = self.clip.at::<HALF>(line);
        (a.max(0), b.min(self.run.len - 1))
    }

    /// The cells `[lo, hi]` to visit in line `line` (`None` if none),
    /// clamped to `slack` cells around the map.
    #[inline(always)]
    fn run_range(&self, line: i32) -> Option<(i32, i32)> {
        let (lo, hi) = self.cuts.range(line as f32)?;
        let len = self.run.len;
        let first = ceil_index(lo, -self.slack, len + self.slack + 1);
        let last = floor_index(hi, -self.slack - 1, len + self.slack);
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
    fn at(&self, line: i32, run: i32) -> (i32, i32) {
        step_by(self.origin, (line, run), (self.line.step, self.run.step))
    }

    /// The scan [`apply_rotated`] makes of `reading` (along a lattice
    /// direction or an axis), and its lines.
    #[cfg(test)]
    fn as_applied(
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
            Self::new(pattern, layout, sensor, rotation, &bands)
        }
    }

    /// The line and run of grid cell `(ix, iy)` in this scan.
    #[cfg(test)]
    fn line_run(&self, ix: i32, iy: i32) -> (i32, i32) {
        match self.lattice.and_then(|i| LATTICES.get(usize::from(i))) {
            Some(lattice) => lattice.line_run((ix, iy), lattice.base(self.run.len)),
            None if self.run.stride == 1 => (iy, ix),
            None => (ix, iy),
        }
    }

    /// The cells of line `line` on the map, `(a, b)` (empty if `a > b`).
    #[cfg(test)]
    fn on_map(&self, line: i32) -> (i32, i32) {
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

    /// Eq. 2 and 3 for the cell at `(u, v)`: the reading's occupancy `q`
    /// (0.5 where the reading says nothing), computed directly: the
    /// reference of the tests.
    #[cfg(test)]
    fn value(&self, (u, v): (i32, i32)) -> f32 {
        self.bands.occupancy(u, v, &self.table)
    }

    /// The run loop's state at its first cell, at coordinates `start`.
    #[inline(always)]
    fn walk(&self, start: (i32, i32)) -> Walk {
        if DIRECT_D2 {
            return Walk {
                at: start,
                d2: 0,
                e: 0,
            };
        }
        let (du, dv) = self.run.step;
        let (u0, v0) = start;
        Walk {
            at: self.table.biased(start),
            // Dc² of the cell and its forward difference Dc²(m+1) − Dc²(m).
            d2: wide_mul(u0, u0) + wide_mul(v0, v0),
            e: 2 * (wide_mul(u0, du) + wide_mul(v0, dv)) + self.step2,
        }
    }

    /// The lattice entry `Occup0` and `Dc²` of the cell `w` is at, then
    /// step `w` to the next cell of the run: the entry by two shifts and a
    /// multiply-add (0.5 outside the table); `Dc²` from its first and
    /// second differences (two `i64` adds, exactly the next cell's
    /// `u² + v²`) or, with [`DIRECT_D2`], from the coordinates.
    #[inline(always)]
    fn step(&self, w: &mut Walk) -> (f32, i64) {
        let t = &self.table;
        let (o0, d2) = if DIRECT_D2 {
            let (u, v) = w.at;
            (t.lookup(u, v), wide_mul(u, u) + wide_mul(v, v))
        } else {
            (t.lookup_biased(w.at.0, w.at.1), w.d2)
        };
        let (du, dv) = self.run.step;
        w.at = (w.at.0.wrapping_add(du), w.at.1.wrapping_add(dv));
        if !DIRECT_D2 {
            w.d2 = w.d2.wrapping_add(w.e);
            w.e = w.e.wrapping_add(2 * self.step2);
        }
        (o0, d2)
    }

    /// Fuse a run of cells, the first at coordinates `start`; returns how
    /// many changed evidence. Per cell, [`Scan::step`], then [`fuse_cell`].
    #[inline(always)]
    fn fuse_run<'c, C: Cell + 'c>(
        &self,
        cells: impl Iterator<Item = &'c mut C>,
        start: (i32, i32),
        clamp: &Clamp,
    ) -> usize {
        let t = &self.table;
        let floors = (t.free_floor, t.occupied_floor);
        let mut w = self.walk(start);
        let mut updated = 0;
        for cell in cells {
            let (o0, d2) = self.step(&mut w);
            if fuse_cell::<C, SKIP_BOUND_CELLS>(cell, o0, d2, &self.bands, floors, clamp) {
                updated += 1;
            }
        }
        updated
    }
}

/// Eq. 2, 3 and 5 for one cell whose pattern entry is `o0` at `Dc² = d2`
/// (fixed point), with the trust floors `(free, occupied)`; whether the
/// reading carries evidence there.
///
/// A cell says nothing (`q = 0.5`) outside the cone (entry 0.5, tested
/// first: a fifth to a third of the visited cells, which then skip the band
/// test) or beyond the occupied band. The same as testing `q != 0.5` after
/// the fact, since entries lie in `[0, 0.5]` and floors in `[0, 0.5)` (both
/// checked where they are set): inside the cone `max(o0, floor) < 0.5`. For
/// the same reason the band tells which bound Eq. 5 pushes a cell toward:
/// the lower one in the free band (`q = max(o0, floor) < 0.5`), the upper
/// one in the occupied band (`q = 1 − max(o0, floor) > 0.5`). So with
/// `SKIP` (on a microcontroller, [`SKIP_BOUND_CELLS`]) a cell stored on
/// that one bound is left as it is before `q` is formed: the cells
/// `Cell::stays_on_bound` would skip, with one comparison of the stored
/// cell instead of two and no test of `q` or trust floor. Both forms store the same bits (tested). Without
/// `SKIP` the function is written as the host had it before: the one-sided
/// form with the skip compiled out took 5 % more instructions on x86.
#[inline(always)]
fn fuse_cell<C: Cell, const SKIP: bool>(
    cell: &mut C,
    o0: f32,
    d2: i64,
    bands: &FixedBands,
    (free_floor, occupied_floor): (f32, f32),
    clamp: &Clamp,
) -> bool {
    if !SKIP {
        return match evidence(o0, d2, bands, (free_floor, occupied_floor)) {
            Some(q) => {
                fuse_evidence_unskipped(cell, q, clamp);
                true
            }
            None => false,
        };
    }
    if !carries_evidence(o0) {
        return false;
    }
    let q = if d2 <= bands.free {
        if cell.on_lower(clamp) {
            return true;
        }
        max_nonnegative(o0, free_floor)
    } else if d2 < bands.occupied {
        if cell.on_upper(clamp) {
            return true;
        }
        1.0 - max_nonnegative(o0, occupied_floor)
    } else {
        return false;
    };
    fuse_evidence_unskipped(cell, q, clamp);
    true
}

/// Eq. 2 and 3 for a cell whose entry is `o0` at `Dc² = d2`: the
/// reading's occupancy `q`, `None` where it says nothing (see
/// [`fuse_cell`]).
#[inline(always)]
fn evidence(
    o0: f32,
    d2: i64,
    bands: &FixedBands,
    (free_floor, occupied_floor): (f32, f32),
) -> Option<f32> {
    if !carries_evidence(o0) {
        None
    } else if d2 <= bands.free {
        Some(max_nonnegative(o0, free_floor))
    } else if d2 < bands.occupied {
        Some(1.0 - max_nonnegative(o0, occupied_floor))
    } else {
        None
    }
}

/// Whether the run loop takes each cell's `Dc² = u² + v²` from its
/// coordinates (two 32 × 32 → 64-bit products and an add: `smull` and
/// `smlal` on ARMv7-M, `mul` and `mulh` pairs on RISC-V) rather than from
/// its first and second differences (two 64-bit adds). On ARMv7-M
/// (Cortex-M3/M4/M7, recognised as the Arm profile with 32-bit atomics) the
/// differences' four 32-bit halves and the steps' two do not fit in the 13
/// registers beside the rest of the loop: a 10 cm rig cycle on the
/// Cortex-M4F went from 48,453 to 44,406 instructions; on RV32 with the M
/// extension from 176,122 to 173,198. Not on x86-64, where it measured
/// 2.8 % more (50,504 → 51,922 on `rig_cycles`), nor on ARMv6-M, whose
/// 64-bit products are four 16-bit ones each. The same integers either way.
const DIRECT_D2: bool = cfg!(any(
    all(target_arch = "arm", target_has_atomic = "32"),
    all(target_arch = "riscv32", target_feature = "m")
));

/// The run loop's state: the cell's table coordinates (biased, see
/// `Table::biased`), its `Dc²` and the difference to the next cell's; with
/// [`DIRECT_D2`], the cell's plain coordinates and no differences.
struct Walk {
    at: (i32, i32),
    d2: i64,
    e: i64,
}

/// Apply a validated reading. Infallible; visits only cells near the cone.
pub(crate) fn apply<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    reading: Reading,
) -> Update {
    apply_rotated(pattern, grid, sensor, sincos(sensor.theta), reading)
}

/// [`apply`] with the sensor's heading given as `(sin θ, cos θ)` (a rig or
/// a scan composes it without a `sincos` per sensor). On hosts a thin cone
/// between an axis and a diagonal of the grid is scanned along a lattice
/// direction ([`Scan::new_lattice`]); each kind of scan is a function of
/// its own, so that neither's code and registers depend on the other's.
#[inline(always)]
pub(crate) fn apply_rotated<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
) -> Update {
    if let Some(lattice) = use_lattice(pattern, grid.layout(), rotation, reading) {
        return apply_on_lattice(pattern, grid, sensor, rotation, reading, lattice);
    }
    apply_axis(pattern, grid, sensor, rotation, reading)
}

/// The lattice direction [`apply_rotated`] scans this reading along, if
/// any: on a host ([`LATTICE_RUNS`]) and a map at least 3 cells wide and
/// high, for a heading more than 18.4° from both axes
/// ([`LATTICE_SIN_COS`]), a cone thin enough ([`thin_enough_for_lattice`])
/// and a reading whose scan it shortens by enough lines ([`lattice_scan`]).
#[inline(always)]
fn use_lattice(
    pattern: &PatternRef<'_>,
    layout: &Layout,
    rotation: (f32, f32),
    reading: Reading,
) -> Option<Lattice> {
    if LATTICE_RUNS
        && libm::fabsf(rotation.0 * rotation.1) >= LATTICE_SIN_COS
        && layout.width >= 3
        && layout.height >= 3
        && thin_enough_for_lattice(pattern)
    {
        lattice_scan(pattern, rotation, reading)
    } else {
        None
    }
}

/// What a reading says before any cell is visited: its [`Outcome`] in an
/// otherwise empty [`Update`], and its bands (`None`: nothing to do).
#[inline(always)]
fn start(pattern: &PatternRef<'_>, reading: Reading) -> (Update, Option<Bands>) {
    let outcome = match reading {
        Reading::Echo(_) => Outcome::Echo,
        Reading::NoEcho => Outcome::NoEcho,
        Reading::FreeTo(_) => Outcome::FreeUpTo,
        Reading::Ignored => Outcome::BelowMinRange,
        Reading::Skipped => Outcome::Skipped,
    };
    let update = Update {
        outcome,
        ..Update::default()
    };
    (update, Bands::new(reading, pattern.meta.cell_size))
}

/// [`apply_rotated`] with runs along the grid axis closer to the cone's.
fn apply_axis<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
) -> Update {
    let (mut update, bands) = start(pattern, reading);
    let Some(bands) = bands else {
        return update;
    };
    let layout = *grid.layout();
    let clamp = layout.clamp;
    let (scan, first, last) = Scan::new(pattern, &layout, sensor, rotation, &bands);
    let (run_len, line_len) = (scan.run.len, scan.line.len);
    let (run_stride, line_stride) = (scan.run.stride, scan.line.stride);
    let cells = grid.cells_mut();

    for line in first..=last {
        let Some((lo, hi)) = scan.run_range(line) else {
            continue;
        };
        let (a, b) = if line >= 0 && line < line_len {
            (lo.max(0), hi.min(run_len - 1))
        } else {
            (hi + 1, hi)
        };
        // Off-map parts of the line: counted by their length, not walked.
        // `lo..=hi` lies within `slack` cells of the map, so no sum
        // overflows.
        if lo < a || hi > b {
            let on_map = if a <= b { b - a + 1 } else { 0 };
            update.off_map += (hi - lo + 1 - on_map) as usize;
        }
        if a > b {
            continue;
        }
        // On the map: line, a and b are non-negative.
        let row = (line as usize).wrapping_mul(line_stride as usize);
        let begin = row.wrapping_add((a as usize).wrapping_mul(run_stride as usize));
        let end = row.wrapping_add((b as usize).wrapping_mul(run_stride as usize));
        let Some(span) = cells.get_mut(begin..=end) else {
            continue;
        };
        let first_cell = scan.at(line, a);
        // One loop for rows (stride 1) and columns (stride the width): a
        // second copy for rows saves about 1 % of the instructions and costs
        // 0.7–1 KB of flash. The stride is at least 1; max(1) tells the
        // compiler so, which removes step_by's panic on 0.
        update.updated += scan.fuse_run(
            span.iter_mut().step_by((run_stride as usize).max(1)),
            first_cell,
            &clamp,
        );
    }
    update
}

/// [`apply_lattice`] for `lattice`: one copy for the diagonals and one for
/// the `(2, 1)` directions, whose clips halve ([`Clip::at`]). With one copy
/// and the shift read from the clip, x86 `beam10_45` took 15,663
/// instructions instead of 15,359 and `beam10_30` 17,614 instead of 17,327
/// (measured before `Lattice::halves`, which took them to 15,357 and
/// 17,324).
#[inline(always)]
fn apply_on_lattice<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
    lattice: Lattice,
) -> Update {
    if lattice.halves() {
        apply_lattice::<C, true>(pattern, grid, sensor, rotation, reading, lattice)
    } else {
        apply_lattice::<C, false>(pattern, grid, sensor, rotation, reading, lattice)
    }
}

/// [`apply_rotated`] along a lattice direction (see [`Scan::new_lattice`]):
/// the same line loop as [`apply_axis`], with each line's run clipped to
/// the map by [`Scan::clip_at`]. A copy, not a shared generic loop: with one
/// loop for both (a `const` parameter for the clip) the x86 rig cycle,
/// which scans along the axes, took 45,821 instructions instead of 44,140.
#[inline(never)]
fn apply_lattice<C: Cell, const KNIGHT: bool>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
    lattice: Lattice,
) -> Update {
    let (mut update, bands) = start(pattern, reading);
    let Some(bands) = bands else {
        return update;
    };
    let layout = *grid.layout();
    let clamp = layout.clamp;
    let (scan, first, last) =
        Scan::new_lattice(pattern, &layout, sensor, rotation, &bands, lattice);
    let (run_stride, line_stride) = (scan.run.stride, scan.line.stride);
    let cells = grid.cells_mut();

    for line in first..=last {
        let Some((lo, hi)) = scan.run_range(line) else {
            continue;
        };
        // `line` is within `3·slack` lines of the map: no overflow.
        let (ca, cb) = scan.clip_at::<KNIGHT>(line);
        let (a, b) = (lo.max(ca), hi.min(cb));
        if lo < a || hi > b {
            let on_map = if a <= b { b - a + 1 } else { 0 };
            update.off_map += (hi - lo + 1 - on_map) as usize;
        }
        if a > b {
            continue;
        }
        // Cells a..=b of the line are on the map, so their indices are in
        // the buffer (the line and the row offset may be negative: they
        // wrap).
        let row =
            (scan.row0 as usize).wrapping_add((line as usize).wrapping_mul(line_stride as usize));
        let begin = row.wrapping_add((a as usize).wrapping_mul(run_stride as usize));
        let end = row.wrapping_add((b as usize).wrapping_mul(run_stride as usize));
        let Some(span) = cells.get_mut(begin..=end) else {
            continue;
        };
        let first_cell = scan.at(line, a);
        update.updated += scan.fuse_run(
            span.iter_mut().step_by((run_stride as usize).max(1)),
            first_cell,
            &clamp,
        );
    }
    update
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-sided bound test of the microcontrollers' loop (`SKIP`)
    /// stores the same bits and counts the same cells as the host's form,
    /// for every cell type, cells on and off the bounds (out-of-range and
    /// NaN `f32` cells, compact cells' spare top codes), entries inside and
    /// outside the cone, trust floors, and `Dc²` in each band of an echo, a
    /// free-to and a no-echo reading.
    #[test]
    fn one_sided_skip_stores_what_the_full_step_stores() {
        use crate::cell::{P8, P16};
        fn check<C: Cell>(cells: &[C], clamp: &Clamp, bits: impl Fn(C) -> u32) {
            let entries = [0.0f32, -0.0, 5e-6, 0.1, 0.25, 0.4999, 0.499_999_97, 0.5];
            let floors = [(0.0f32, 0.0f32), (0.1, 0.2), (0.4999, 0.3), (-0.0, 0.0)];
            // An echo's bands (free ≤ 100, occupied < 400), a free-to
            // reading's (equal) and a no-echo reading's (unbounded).
            let bands = [
                (100i64, 400i64),
                (100, 100),
                (-1, 400),
                (i64::MAX, i64::MAX),
            ];
            let mut skipped = 0;
            for &cell in cells {
                for &o0 in &entries {
                    for &fl in &floors {
                        for &(free, occupied) in &bands {
                            let b = FixedBands { free, occupied };
                            for d2 in [0i64, 99, 100, 101, 399, 400, 401, i64::MAX] {
                                let (mut a, mut h) = (cell, cell);
                                let ea = fuse_cell::<C, true>(&mut a, o0, d2, &b, fl, clamp);
                                let eh = fuse_cell::<C, false>(&mut h, o0, d2, &b, fl, clamp);
                                assert_eq!(ea, eh, "{cell:?} {o0} {fl:?} {free} {occupied} {d2}");
                                assert_eq!(
                                    bits(a),
                                    bits(h),
                                    "{cell:?} {o0} {fl:?} {free} {occupied} {d2}"
                                );
                                let on_bound = cell.on_lower(clamp) || cell.on_upper(clamp);
                                skipped += usize::from(ea && on_bound && bits(a) == bits(cell));
                            }
                        }
                    }
                }
            }
            // Cells on a bound are among them, so the skip was taken.
            assert!(skipped > 0);
        }
        for clamp in [Clamp::PAPER, Clamp::new(0.02, 0.97).unwrap_or(Clamp::PAPER)] {
            let (lo, hi) = (clamp.lower(), clamp.upper());
            let floats = [
                lo,
                hi,
                0.5,
                0.3,
                0.9,
                0.0,
                1.0,
                -2.0,
                7.0,
                f32::NAN,
                f32::from_bits(lo.to_bits() + 1),
                f32::from_bits(hi.to_bits() - 1),
            ];
            check(&floats, &clamp, f32::to_bits);
            let p8 = [0u8, 1, 100, 127, 128, 253, 254, 255].map(P8);
            check(&p8, &clamp, |c| u32::from(c.0));
            let p16 = [0u16, 1, 32_767, 65_533, 65_534, 65_535].map(P16);
            check(&p16, &clamp, |c| u32::from(c.0));
        }
    }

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

    /// Every point of the dilated cone lies inside the scanned row interval
    /// and row range.
    #[test]
    fn scan_region_contains_the_dilated_cone() {
        for (theta, half_deg) in [
            (0.0f32, 10.0f32),
            (1.0, 0.5),
            (2.5, 90.0),
            (-2.0, 40.0),
            (3.1, 10.0),
        ] {
            let half = half_deg.to_radians();
            let (hs, hc) = libm::sincosf(half);
            let rot = libm::sincosf(theta);
            let t = 0.07;
            // The range plus the dilation's diagonal, as the scan's radius.
            let planes = bounds((hs, hc), 1.0, t, 2.0 + t * core::f32::consts::SQRT_2, rot);
            let (y_lo, y_hi) = sector_y_extent(2.0, rot, (hs, hc));
            let margin = t * (rot.0.abs() + rot.1.abs());
            for k in 0..=40 {
                let a = -half + 2.0 * half * k as f32 / 40.0;
                for rr in [0.0f32, 0.5, 1.0, 1.999] {
                    for (du, dv) in [(0.0, 0.0), (t, t), (-t, t), (t, -t), (-t, -t)] {
                        // Sensor frame point of the dilated cone, to world.
                        let (u, v) = (rr * libm::cosf(a) + du, rr * libm::sinf(a) + dv);
                        let (x, y) = (rot.1 * u - rot.0 * v, rot.0 * u + rot.1 * v);
                        assert!(
                            y >= y_lo - margin - 1e-5 && y <= y_hi + margin + 1e-5,
                            "row {theta} {half_deg} ({u}, {v})"
                        );
                        let (mut lo, mut hi) = (-10.0f32, 10.0f32);
                        assert!(
                            planes.iter().all(|p| p.cut(y, &mut lo, &mut hi)),
                            "plane {theta} {half_deg} ({u}, {v})"
                        );
                        assert!(
                            x >= lo - 1e-5 && x <= hi + 1e-5,
                            "col {theta} {half_deg} ({u}, {v}): {x} not in [{lo}, {hi}]"
                        );
                    }
                }
            }
        }
    }

    /// Brute force: every cell of the map whose centre gets a non-zero value
    /// (computed directly at that centre) is changed by the scan, and no
    /// other cell is; `updated` and `off_map` count them.
    #[test]
    fn scan_misses_no_cell() {
        use crate::{Clamp, FieldOfView, Geometry, Pattern};
        let fovs = [
            FieldOfView::POLAROID_6500,
            FieldOfView::new(3.0, 1.0f32.to_radians(), 0.0).unwrap(),
            FieldOfView::new(1.0, core::f32::consts::PI, 0.0).unwrap(),
        ];
        let (mut parallel, mut lattice) = (0, 0);
        for fov in fovs {
            for (cs, k) in [(0.1f32, 1u32), (0.05, 2), (0.07, 3)] {
                let p: Pattern<8000> = Pattern::new(&fov, cs, k).unwrap();
                let pr = p.as_ref();
                let geo = Geometry::new(cs, -0.3, 0.2).unwrap();
                for n in 0..32 {
                    let f = n as f32;
                    // Some sensors near the map's edges, some headings exact,
                    // some along the half-angle (a cone edge exactly along
                    // the runs: a half-plane parallel to them).
                    let sensor = Pose::new(
                        -0.3 + cs * (3.0 + 37.0 * libm::fabsf(libm::sinf(1.7 * f))),
                        0.2 + cs * (2.0 + 30.0 * libm::fabsf(libm::cosf(2.3 * f))),
                        match n % 8 {
                            0 | 4 => f * core::f32::consts::FRAC_PI_2,
                            1 => 0.5 * fov.angle(),
                            5 => -0.5 * fov.angle(),
                            _ => f * 0.77,
                        },
                    );
                    for reading in [Reading::NoEcho, Reading::Echo(0.6 * fov.max_range())] {
                        let mut cells = [0.5f32; 48 * 40];
                        let mut grid =
                            GridViewMut::from_slice(&mut cells, 48, 40, geo, Clamp::PAPER).unwrap();
                        let up = apply(&pr, &mut grid, &sensor, reading);
                        let (scan, _, _) = Scan::as_applied(&pr, grid.layout(), &sensor, reading);
                        parallel += scan.counts.whole;
                        lattice += usize::from(scan.lattice.is_some());
                        let mut want = 0;
                        for iy in 0..40i32 {
                            for ix in 0..48i32 {
                                let (line, run) = scan.line_run(ix, iy);
                                let l = scan.value(scan.at(line, run));
                                let changed =
                                    grid.view().cells()[iy as usize * 48 + ix as usize] != 0.5;
                                assert_eq!(
                                    l != 0.5,
                                    changed,
                                    "{fov:?} cs={cs} K={k} {sensor:?} {reading:?} cell ({ix}, {iy})"
                                );
                                want += usize::from(l != 0.5);
                            }
                        }
                        assert_eq!(up.updated, want);
                    }
                }
            }
        }
        // The headings along the half-angle did give half-planes parallel
        // to the runs (so the line narrowing was checked above), and on a
        // host some scans ran along lattice directions.
        assert!(parallel > 0, "no half-plane parallel to the runs");
        assert_eq!(lattice > 0, LATTICE_RUNS, "{lattice} lattice scans");
    }

    /// Both kinds of run bounds from the same cuts: no bound dropped from
    /// the sorted bounds' slots, and the same runs on each of the lines
    /// `-n..=n` once rounded as [`Scan::run_range`] rounds them (the
    /// lines the sorted bounds narrow away count as no run); returns how
    /// many half-planes were parallel to the runs.
    fn bounds_agree(cuts: &[(Side, Lin); 4], n: i32, case: &str) -> usize {
        let mut counts = CutCounts::default();
        let mut sorted_lines = (-n, n);
        let sorted = Sorted::from_cuts(cuts, &mut sorted_lines, &mut counts);
        assert_eq!(counts.dropped, 0, "{case}");
        let in_order = InOrder::from_cuts(cuts, &mut (-n, n), &mut counts);
        let slack = 4 * n / 3;
        let runs = |range: Option<(f32, f32)>| {
            let (lo, hi) = range?;
            let (first, last) = (
                ceil_index(lo, -slack, 2 * n + 5),
                floor_index(hi, -slack - 1, 2 * n + 4),
            );
            (first <= last).then_some((first, last))
        };
        for line in -n..=n {
            let lf = line as f32;
            let kept = (sorted_lines.0..=sorted_lines.1).contains(&line);
            assert_eq!(
                runs(sorted.range(lf).filter(|_| kept)),
                runs(in_order.range(lf)),
                "{case}, line {line}"
            );
        }
        counts.whole
    }

    /// Each side of the run bounds needs at most its three slots, over
    /// headings (exact quarter and eighth turns and the half-angle among
    /// them) and cones from 0.02° to 180°, on both scan orientations.
    #[test]
    fn run_bounds_fit_their_slots() {
        extern crate std;
        use core::f32::consts::{FRAC_PI_4, PI};
        let line0 = (0.35f32, 12.25, 0.1, 10.0);
        let mut parallel = 0;
        for deg in [
            0.02f32, 1.0, 20.0, 59.9, 60.0, 60.1, 90.0, 120.0, 179.9, 180.0,
        ] {
            let half = 0.5 * deg.to_radians();
            let (hs, hc) = sincos(half);
            let mut headings: [f32; 1016] = [0.0; 1016];
            for (k, h) in headings.iter_mut().enumerate() {
                *h = match k {
                    0..1000 => -PI + 2.0 * PI * k as f32 / 1000.0,
                    1000..1008 => (k as f32 - 1004.0) * FRAC_PI_4,
                    1008..1012 => (k as f32 - 1010.0) * FRAC_PI_4 + half,
                    _ => (k as f32 - 1014.0) * FRAC_PI_4 - half,
                };
            }
            for theta in headings {
                let (sin, cos) = sincos(theta);
                // As `Scan::new`.
                let along_x = cos.abs() >= sin.abs();
                let rot = if along_x { (sin, cos) } else { (cos, sin) };
                let mirror = if along_x { 1.0 } else { -1.0 };
                let planes = bounds((hs, hc), mirror, 0.075, 2.2, rot);
                let case = std::format!("{deg}° at {theta}");
                let cuts = all_cuts(&planes, line0);
                // The in-order bounds are the cuts as they come.
                let in_order =
                    InOrder::new(&planes, line0, &mut (-30, 30), &mut Default::default());
                assert_eq!(in_order.cuts, cuts, "{case}");
                parallel += bounds_agree(&cuts, 30, &case);
            }
        }
        assert!(parallel > 0, "no half-plane parallel to the runs");
    }

    /// A lattice scan's cuts fit the sorted bounds' slots too, and both
    /// kinds of bounds give the same runs from them (soft-float hosts scan
    /// along lattice directions with the in-order bounds, x86 with the
    /// sorted ones), over headings within 22.5° of each direction of each
    /// lattice (more than [`lattice_scan`] takes) and cones from 0.02° to
    /// 180°.
    #[test]
    fn lattice_cuts_fit_both_kinds_of_bounds() {
        extern crate std;
        let (cs, t, radius) = (0.1f32, 0.1f32, 2.2f32);
        let mut parallel = 0;
        for lattice in LATTICES {
            let towards = libm::atan2f(lattice.d.1 as f32, lattice.d.0 as f32);
            let r = (lattice.d.0 as f32 * cs, lattice.d.1 as f32 * cs);
            let e = (lattice.e.0 as f32 * cs, lattice.e.1 as f32 * cs);
            for deg in [
                0.02f32, 1.0, 20.0, 59.9, 60.0, 60.1, 90.0, 120.0, 179.9, 180.0,
            ] {
                let half = 0.5 * deg.to_radians();
                let (hs, hc) = sincos(half);
                for k in 0..=200 {
                    // Both ways along the direction, the half-angle off it
                    // either side, and headings up to 22.5° off it.
                    let theta = towards
                        + (k % 2) as f32 * core::f32::consts::PI
                        + match k / 2 {
                            0 => 0.0,
                            1 => half,
                            2 => -half,
                            3 => core::f32::consts::PI / 8.0,
                            4 => -core::f32::consts::PI / 8.0,
                            j => (j as f32 / 50.0 - 1.0) * core::f32::consts::PI / 8.0,
                        };
                    let rot = sincos(theta);
                    let planes = bounds((hs, hc), 1.0, t, radius, rot);
                    let p0 = (-1.237f32, 0.581f32);
                    let cuts = [0, 1, 2, 3].map(|i| cut_lattice(&planes[i], p0, r, e));
                    let case = std::format!("{lattice:?} {deg}° at {theta}");
                    parallel += bounds_agree(&cuts, 60, &case);
                }
            }
        }
        // A cone edge along a lattice direction gave a half-plane parallel
        // to the runs.
        assert!(parallel > 0, "no half-plane parallel to the runs");
    }

    /// The clip of a lattice scan's lines to the map gives exactly the runs
    /// whose cells lie on it, and the lines from `l_min` to `l_max` are those
    /// that cross it, for each lattice on maps from 3 × 3 cells up.
    #[test]
    fn lattice_clips_are_the_map() {
        extern crate std;
        use crate::{Clamp, FieldOfView, Geometry, Pattern};
        let fov = FieldOfView::new(3.0, 1.0f32.to_radians(), 0.0).unwrap();
        let p: Pattern<4000> = Pattern::new(&fov, 0.1, 1).unwrap();
        let pr = p.as_ref();
        for (w, h) in [(3usize, 3usize), (7, 5), (4, 9), (12, 12)] {
            let mut cells = [0.5f32; 144];
            let geo = Geometry::new(0.1, 0.0, 0.0).unwrap();
            let grid =
                GridViewMut::from_slice(&mut cells[..w * h], w, h, geo, Clamp::PAPER).unwrap();
            let sensor = Pose::new(0.11, 0.12, 0.3);
            let bands = Bands::new(Reading::NoEcho, 0.1).unwrap();
            for (k, lattice) in LATTICES.iter().enumerate() {
                let (scan, _, _) =
                    Scan::new_lattice(&pr, grid.layout(), &sensor, sincos(0.3), &bands, *lattice);
                assert_eq!(scan.lattice, Some(k as u8));
                let base = lattice.base(scan.run.len);
                let (mut lines, mut cells_seen) = ((i32::MAX, i32::MIN), 0);
                for line in -40..40 {
                    let on: std::vec::Vec<i32> = (-40..40)
                        .filter(|&r| {
                            let (ix, iy) = lattice.cell((line, r), base);
                            (0..w as i32).contains(&ix) && (0..h as i32).contains(&iy)
                        })
                        .collect();
                    let (a, b) = scan.on_map(line);
                    match (on.first(), on.last()) {
                        (Some(&first), Some(&last)) => {
                            assert_eq!((a, b), (first, last), "{lattice:?} {w}x{h} line {line}");
                            assert_eq!(on.len() as i32, last - first + 1);
                            lines = (lines.0.min(line), lines.1.max(line));
                            cells_seen += on.len();
                        }
                        _ => assert!(a > b, "{lattice:?} {w}x{h} line {line}: {a}..={b}"),
                    }
                }
                assert_eq!(cells_seen, w * h, "{lattice:?} {w}x{h}");
                assert_eq!(lines, scan.map_lines, "{lattice:?} {w}x{h}");
            }
        }
    }

    /// Each lattice spans the grid one to one, its run index counts the
    /// cells of one axis from 0 (see [`Scan::new_lattice`]), and
    /// [`Lattice::line_run`] inverts `base + run·d + line·e`.
    #[test]
    fn lattices_span_the_grid() {
        for lattice in LATTICES {
            assert_eq!(lattice.det().abs(), 1, "{lattice:?}");
            let (d, e) = (lattice.d, lattice.e);
            let norm = libm::sqrtf((d.0 * d.0 + d.1 * d.1) as f32);
            assert!((norm - lattice.norm).abs() < 1e-6, "{lattice:?}");
            assert_eq!(
                lattice.halves(),
                d.0.abs() == 2 || d.1.abs() == 2,
                "{lattice:?}"
            );
            // The run index counts x or y, as `Scan::new_lattice` assumes.
            assert!(e == (0, 1) || e == (1, 0), "{lattice:?}");
            if e.1 == 0 {
                assert!(-lattice.det() * e.0 > 0, "{lattice:?}");
            }
            let base = (5, 0);
            for iy in -4..9 {
                for ix in -4..9 {
                    let (line, run) = lattice.line_run((ix, iy), base);
                    assert_eq!(lattice.cell((line, run), base), (ix, iy), "{lattice:?}");
                    let centre = lattice.line_of((ix as f32, iy as f32), base);
                    assert_eq!(centre, line as f32, "{lattice:?}");
                }
            }
        }
    }

    /// The cells a scan visits (its runs clipped to the map), counted as
    /// `apply` walks them.
    fn visited<C: Cell>(
        pattern: &PatternRef<'_>,
        grid: &GridViewMut<'_, C>,
        sensor: &Pose,
        reading: Reading,
    ) -> usize {
        let (scan, first, last) = Scan::as_applied(pattern, grid.layout(), sensor, reading);
        let mut n = 0;
        for line in first..=last {
            if let Some((lo, hi)) = scan.run_range(line) {
                let (a, b) = scan.on_map(line);
                let (a, b) = (lo.max(a), hi.min(b));
                n += usize::try_from(b - a + 1).unwrap_or(0);
            }
        }
        n
    }

    /// How many cells a scan visits per cell it changes, over poses all
    /// over a map, for narrow and wide cones (both kinds of bounds): the
    /// tangents must not loosen the region much beyond the cone (run with
    /// `--nocapture` for the figures).
    #[test]
    fn visited_cells_per_touched_cell() {
        extern crate std;
        use crate::{Clamp, FieldOfView, Geometry, Pattern};
        // (full angle in degrees, the most visited per touched cell).
        for (deg, most) in [
            (1.0f32, 2.4),
            (20.0, 1.5),
            (40.0, 1.35),
            (60.0, 1.35),
            (90.0, 1.35),
            (120.0, 1.3),
            (180.0, 1.35),
        ] {
            let fov = FieldOfView::new(2.0, deg.to_radians(), 0.0).unwrap();
            let p: std::boxed::Box<Pattern<20_000>> =
                std::boxed::Box::new(Pattern::new(&fov, 0.1, 1).unwrap());
            let pr = Pattern::as_ref(&p);
            let mut cells = std::vec![0.5f32; 128 * 128];
            let geo = Geometry::new(0.1, 0.0, 0.0).unwrap();
            let mut grid =
                GridViewMut::from_slice(&mut cells, 128, 128, geo, Clamp::PAPER).unwrap();
            let (mut seen, mut touched) = (0, 0);
            for k in 0..500 {
                let t = k as f32;
                let sensor = Pose::new(
                    6.4 + 2.0 * libm::sinf(0.37 * t),
                    6.4 + 2.0 * libm::cosf(0.53 * t),
                    0.71 * t,
                );
                for reading in [Reading::NoEcho, Reading::Echo(1.3)] {
                    seen += visited(&pr, &grid, &sensor, reading);
                    touched += apply(&pr, &mut grid, &sensor, reading).updated;
                }
            }
            let ratio = seen as f32 / touched as f32;
            std::println!(
                "{deg:5}°: {seen} visited, {touched} changed, {ratio:.3} per changed cell"
            );
            assert!(
                ratio <= most,
                "{deg}°: {ratio} visited per changed cell > {most}"
            );
        }
    }

    /// A thin beam between an axis and a diagonal is scanned along the
    /// lattice direction nearer it, in at least [`LATTICE_MIN_SAVING`]
    /// lines fewer than along the axis, on the map of the thin-beam
    /// benchmarks, and one nearer the axis than `atan ⅓` along the axis
    /// (run with `--nocapture` for the counts).
    #[test]
    fn lattice_scans_cross_fewer_lines() {
        extern crate std;
        use crate::{Clamp, FieldOfView, Geometry, Pattern};
        let fov = FieldOfView::new(10.0, 1f32.to_radians(), 0.05).unwrap();
        for cs in [0.1f32, 0.05] {
            let p: std::boxed::Box<Pattern<40_000>> =
                std::boxed::Box::new(Pattern::new(&fov, cs, 1).unwrap());
            let pr = Pattern::as_ref(&p);
            let geo = Geometry::new(cs, 0.0, 0.0).unwrap();
            let mut cells = std::vec![0.5f32; 512 * 512];
            let grid = GridViewMut::from_slice(&mut cells, 512, 512, geo, Clamp::PAPER).unwrap();
            let bands = Bands::new(Reading::NoEcho, cs).unwrap();
            // Lines with a run on the map.
            let lines = |(scan, first, last): (Scan<'_>, i32, i32)| {
                (first..=last)
                    .filter(|&l| {
                        scan.run_range(l).is_some_and(|(lo, hi)| {
                            let (a, b) = scan.on_map(l);
                            lo.max(a) <= hi.min(b)
                        })
                    })
                    .count()
            };
            // 15° is nearer the axis than `atan ⅓`: scanned along the axis.
            for deg in [15.0f32, 22.0, 26.6, 30.0, 37.5, 45.0, 60.0, 120.0, 150.0] {
                let expected = LATTICE_RUNS && deg != 15.0;
                // As the benchmarks place the beam (one from the map's
                // corner, headings into the map).
                let at = if deg > 90.0 {
                    512.0 * cs - 0.12 - 2.0 * cs
                } else {
                    0.12 + 2.0 * cs
                };
                let sensor = Pose::new(at + 0.013, 0.12 + 2.0 * cs + 0.007, deg.to_radians());
                let rot = sincos(sensor.theta);
                let axis = lines(Scan::new(&pr, grid.layout(), &sensor, rot, &bands));
                let lattice = use_lattice(&pr, grid.layout(), rot, Reading::NoEcho);
                let (along, kind) = match lattice {
                    Some(l) => (
                        lines(Scan::new_lattice(
                            &pr,
                            grid.layout(),
                            &sensor,
                            rot,
                            &bands,
                            l,
                        )),
                        l.d,
                    ),
                    None => (axis, (1, 0)),
                };
                std::println!(
                    "{cs} m cells, {deg}°: {axis} lines along the axis, {along} along {kind:?}"
                );
                assert_eq!(lattice.is_some(), expected, "{cs} {deg}°");
                if expected {
                    assert!(along + 8 <= axis, "{cs} {deg}°: {along} against {axis}");
                }
            }
        }
    }

    /// The two ways of the run loop's `Dc²` ([`DIRECT_D2`]) give the same
    /// integers: the first and second differences stay exactly `u² + v²`
    /// along runs of coordinates up to the table's fixed-point limit.
    #[test]
    fn dc2_differences_are_the_squares() {
        let mut x = 0x2545_f491u32;
        let mut next = |limit: i32| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x % (2 * limit as u32)) as i32 - limit
        };
        for _ in 0..2000 {
            // Starts within 2^28 and steps within 2^20: 200 steps stay
            // inside the 2^29 the table allows.
            let (u0, v0) = (next(1 << 28), next(1 << 28));
            let (du, dv) = (next(1 << 20), next(1 << 20));
            let step2 = wide_mul(du, du) + wide_mul(dv, dv);
            let mut d2 = wide_mul(u0, u0) + wide_mul(v0, v0);
            let mut e = 2 * (wide_mul(u0, du) + wide_mul(v0, dv)) + step2;
            let (mut u, mut v) = (u0, v0);
            for _ in 0..200 {
                assert_eq!(
                    d2,
                    wide_mul(u, u) + wide_mul(v, v),
                    "({u0}, {v0}) + k·({du}, {dv})"
                );
                (u, v) = (u + du, v + dv);
                d2 += e;
                e += 2 * step2;
            }
        }
    }

    /// A scan along each lattice direction changes the same cells to the
    /// same bits, and counts the same cells changed and off the map, as the
    /// scan along the axis: for thin and wide cones, at headings all round
    /// (each scanned every way, whatever `apply` would choose), cell sizes
    /// with oversampling, echo, free-to and no-echo readings, and sensors
    /// near the map's edges and corners.
    #[test]
    fn lattice_scans_change_what_axis_scans_change() {
        extern crate std;
        use crate::{Clamp, FieldOfView, Geometry, Pattern};
        let fovs = [
            FieldOfView::new(3.0, 1.0f32.to_radians(), 0.0).unwrap(),
            FieldOfView::new(2.5, 0.02, 0.0).unwrap(),
            FieldOfView::POLAROID_6500,
            FieldOfView::new(1.0, core::f32::consts::PI, 0.0).unwrap(),
        ];
        let (mut compared, mut off, mut worst) = (0, 0, 0);
        for fov in fovs {
            for (cs, k) in [(0.1f32, 1u32), (0.05, 2), (0.07, 3)] {
                let p: std::boxed::Box<Pattern<20_000>> =
                    std::boxed::Box::new(Pattern::new(&fov, cs, k).unwrap());
                let pr = Pattern::as_ref(&p);
                let geo = Geometry::new(cs, -0.3, 0.2).unwrap();
                let (w, h) = (56usize, 44usize);
                for n in 0..48 {
                    let f = n as f32;
                    let sensor = Pose::new(
                        -0.3 + cs * (1.0 + 54.0 * libm::fabsf(libm::sinf(1.3 * f))),
                        0.2 + cs * (1.0 + 42.0 * libm::fabsf(libm::cosf(0.7 * f))),
                        f * 0.131 + if n % 6 == 0 { 0.0 } else { 0.5 * fov.angle() },
                    );
                    let rotation = sincos(sensor.theta);
                    for reading in [
                        Reading::NoEcho,
                        Reading::Echo(0.6 * fov.max_range()),
                        Reading::FreeTo(0.4 * fov.max_range()),
                    ] {
                        // Cells already known, so that Eq. 5 is not an identity.
                        let known = || {
                            (0..w * h)
                                .map(|i| 0.05 + 0.9 * ((i * 37 % 101) as f32 / 101.0))
                                .collect::<std::vec::Vec<f32>>()
                        };
                        let mut a = known();
                        let mut ga =
                            GridViewMut::from_slice(&mut a, w, h, geo, Clamp::PAPER).unwrap();
                        let ua = apply_axis(&pr, &mut ga, &sensor, rotation, reading);
                        for lattice in LATTICES {
                            let mut b = known();
                            let mut gb =
                                GridViewMut::from_slice(&mut b, w, h, geo, Clamp::PAPER).unwrap();
                            let ub =
                                apply_on_lattice(&pr, &mut gb, &sensor, rotation, reading, lattice);
                            let case = std::format!(
                                "{lattice:?} {fov:?} cs={cs} K={k} {sensor:?} {reading:?}"
                            );
                            assert_eq!(
                                (ua.updated, ua.outcome),
                                (ub.updated, ub.outcome),
                                "{case}"
                            );
                            let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
                            assert!(same, "{case}");
                            // The off-map count is the region's. Up to 60° the
                            // cuts close the region, whose edges the two scans
                            // round differently (a cell of the edge may be in
                            // one region and not the other): a few apart. A
                            // wider cone's region is closed across the runs by
                            // the range of lines, which lies across different
                            // axes in the two scans, so the regions, and the
                            // off-map cells they take in beyond the cone,
                            // differ.
                            // Compared for the lattice `lattice_scan` weighs at
                            // this heading, whose runs go within 22.5° of the
                            // cone's axis as the axis scan's do within 45°: the
                            // far end of the region is the tangent in both.
                            // (Across the cone, the lines' range closes it,
                            // short of the tangent.)
                            if fov.angle() <= 60f32.to_radians() && candidate(rotation) == lattice {
                                worst = worst.max(ua.off_map.abs_diff(ub.off_map));
                            }
                        }
                        compared += 1;
                        off += usize::from(ua.off_map > 0);
                    }
                }
            }
        }
        // Some of the cones ran off the map.
        std::println!(
            "{compared} compared, {off} off the map, off-map counts at most {worst} apart"
        );
        assert!(off > compared / 10, "{off} of {compared} off the map");
        assert!(worst <= 4, "off-map counts {worst} apart");
    }

    #[test]
    fn scan_state_is_small() {
        let size = size_of::<Scan<'static>>();
        extern crate std;
        std::println!("Scan: {size} bytes");
        assert!(size < 256, "{size}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 96, failure_persistence: None, ..Default::default() })]

        /// The brute-force comparison of [`scan_misses_no_cell`] for random
        /// sensors, cell sizes, oversampling, poses and readings.
        #[test]
        fn scan_misses_no_cell_anywhere(
            r in 0.1f32..4.0,
            deg in 0.5f32..180.0,
            cs_frac in 0.01f32..0.4,
            k in 1u32..=4,
            (fx, fy) in (-0.2f32..1.2, -0.2f32..1.2),
            theta in -7.0f32..7.0,
            echo in proptest::option::of(0.0f32..1.0),
        ) {
            extern crate std;
            use crate::{Clamp, FieldOfView, Geometry, Pattern};
            let fov = FieldOfView::new(r, deg.to_radians().min(core::f32::consts::PI), 0.0).unwrap();
            let cs = (r * cs_frac).max(0.01);
            let mut p: std::boxed::Box<Pattern<20_000>> = std::boxed::Box::new(Pattern::empty());
            proptest::prop_assume!(p.build(&fov, cs, k).is_ok());
            let pr = Pattern::as_ref(&p);
            const W: usize = 72;
            const H: usize = 64;
            let geo = Geometry::new(cs, -1.0, 0.5).unwrap();
            // Poses from a little off the map to a little beyond it.
            let sensor = Pose::new(-1.0 + fx * W as f32 * cs, 0.5 + fy * H as f32 * cs, theta);
            let reading = match echo {
                Some(e) => Reading::Echo(e * r),
                None => Reading::NoEcho,
            };
            let mut cells = std::vec![0.5f32; W * H];
            let mut grid = GridViewMut::from_slice(&mut cells, W, H, geo, Clamp::PAPER).unwrap();
            let up = apply(&pr, &mut grid, &sensor, reading);
            let (scan, _, _) = Scan::as_applied(&pr, grid.layout(), &sensor, reading);
            let mut want = 0;
            for iy in 0..H as i32 {
                for ix in 0..W as i32 {
                    let (line, run) = scan.line_run(ix, iy);
                    let l = scan.value(scan.at(line, run));
                    let changed = grid.view().cells()[iy as usize * W + ix as usize] != 0.5;
                    proptest::prop_assert_eq!(l != 0.5, changed, "cell ({}, {})", ix, iy);
                    want += usize::from(l != 0.5);
                }
            }
            proptest::prop_assert_eq!(up.updated, want);
        }
    }
}
