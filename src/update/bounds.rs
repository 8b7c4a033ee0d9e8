//! The scan's run bounds: the four half-planes that close the dilated cone
//! ([`bounds`]), each cut into a line-linear bound on a run ([`cut`],
//! [`cut_lattice`]), and the two ways a line takes them ([`Sorted`] on
//! hosts with an FPU, [`InOrder`] elsewhere; see `target`). O(1) per line,
//! no division and no square root.

use super::*;
use crate::bayes::SOFT_FLOAT;

/// A half-plane `nx·dx + ny·dy + off >= 0` in offsets `(dx, dy)` from the
/// sensor along the scan's (run, line) axes, with `1/nx` for cutting a run
/// without dividing.
#[derive(Debug, Clone, Copy)]
pub(super) struct HalfPlane {
    pub(super) nx: f32,
    pub(super) ny: f32,
    pub(super) off: f32,
    pub(super) inv_nx: f32,
}

impl HalfPlane {
    /// The sensor-frame half-plane `n·(u, v) >= −t·(|n.u| + |n.v|)` (the
    /// half-plane `n·p >= 0` dilated by the sensor-aligned square of
    /// half-side `t`), in world offsets for a sensor heading `(sin, cos)`.
    #[inline(always)]
    pub(super) fn new(n: (f32, f32), t: f32, (sin, cos): (f32, f32)) -> Self {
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
    pub(super) fn tangent(n: (f32, f32), radius: f32, (sin, cos): (f32, f32)) -> Self {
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
    pub(super) fn cut(&self, dy: f32, lo: &mut f32, hi: &mut f32) -> bool {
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
pub(super) enum Side {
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
pub(super) struct Lin {
    pub(super) c0: f32,
    pub(super) c1: f32,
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
    pub(super) fn at(&self, lf: f32) -> f32 {
        self.c0 + mul(lf, self.c1)
    }

    /// The value on line `line` (`lf`) as far as the run bounds look at
    /// it ([`InOrder::range_at`]): on a core without an FPU
    /// ([`SOFT_FLOAT`]) [`soft_at`]; elsewhere [`Lin::at`].
    #[inline(always)]
    pub(super) fn bound_at(&self, line: i32, lf: f32) -> f32 {
        if SOFT_FLOAT {
            soft_at(self, line)
        } else {
            self.at(lf)
        }
    }

    /// For a half-plane parallel to the runs ([`Side::Whole`]): whether
    /// line `lf` lies in it.
    #[inline(always)]
    pub(super) fn holds(&self, lf: f32) -> bool {
        le(0.0, self.at(lf))
    }
}

/// A [`HalfPlane`] as a bound on the runs: its side and its value.
#[inline(always)]
pub(super) fn cut(
    plane: &HalfPlane,
    (d0, centre, cs, inv_cs): (f32, f32, f32, f32),
) -> (Side, Lin) {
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
pub(super) fn all_cuts(planes: &[HalfPlane; 4], line0: (f32, f32, f32, f32)) -> [(Side, Lin); 4] {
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
pub(super) fn cut_lattice(
    plane: &HalfPlane,
    p0: (f32, f32),
    r: (f32, f32),
    e: (f32, f32),
) -> (Side, Lin) {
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
pub(super) struct Sorted {
    pub(super) lower: [Lin; 3],
    pub(super) upper: [Lin; 3],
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
    pub(super) fn new(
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
    pub(super) fn from_cuts(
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
    pub(super) fn place(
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
    pub(super) fn range(&self, lf: f32) -> Option<(f32, f32)> {
        let [l0, l1, l2] = &self.lower;
        let [u0, u1, u2] = &self.upper;
        Some((
            fmax(fmax(l0.at(lf), l1.at(lf)), l2.at(lf)),
            fmin(fmin(u0.at(lf), u1.at(lf)), u2.at(lf)),
        ))
    }

    /// [`Sorted::range`] on line `line` (`lf`), as [`Scan::run_range`]
    /// takes it.
    #[inline(always)]
    pub(super) fn range_at(&self, _: i32, lf: f32) -> Option<(f32, f32)> {
        self.range(lf)
    }
}

/// [`Lin::at`] for the run bounds on a core without an FPU: where
/// [`open_floor`] tells that the value lies strictly between the integers
/// `k` and `k + 1`, `k + ½` ([`half_above`]) instead, with a few integer
/// instructions instead of a soft-float multiply and add (about 200
/// instructions on a Cortex-M0). The run bounds only round the values to
/// integers, compare them with each other and with 0, and take the
/// largest or smallest ([`InOrder::range_at`], [`Scan::run_range`]), so
/// the runs come out the same: the floor and ceiling of `k + ½` are those
/// of the value, its sign too, and a maximum or minimum rounds as its
/// largest or smallest operand does (rounding is monotonic); an interval
/// that the stand-ins no longer show empty rounds to `first > last`, no
/// run. Tested line by line against the `f32` form. Out of line: one copy
/// for the four cuts. (Deciding the whole line in here, with the rounding
/// and the clamps, took the Cortex-M0 footprint firmware's rig cycle stack
/// from 492 to 596–732 bytes, over its 512-byte goal: LLVM then gave the
/// line loop a larger frame.)
#[inline(never)]
// Used on cores without an FPU and in the tests.
#[cfg_attr(not(test), allow(dead_code))]
pub(super) fn soft_at(lin: &Lin, line: i32) -> f32 {
    match open_floor(lin, line) {
        Some(k) => half_above(k),
        None => lin.at(line as f32),
    }
}

/// `k + ½` for `|k| < 2^22`, exactly: the odd `2k + 1` converted (exact
/// below 2^24) and halved by its exponent (it is at least 1 in magnitude,
/// so normal).
#[inline(always)]
pub(super) fn half_above(k: i32) -> f32 {
    f32::from_bits(((2 * k + 1) as f32).to_bits() - (1 << 23))
}

/// Fractional bits of [`open_floor`]'s fixed point.
const OPEN_FRAC: u32 = 16;

/// The integer `k` with `lin`'s `f32` value on line `line`, `r =
/// RN(c0 + RN(line·c1))` (as [`Lin::at`] rounds it), strictly between `k`
/// and `k + 1`, when integer arithmetic on the bits of `c0` and `c1` can
/// tell; `None` when it cannot (the value is within about `2⁻¹²` of an
/// integer, or `|line| >= 2^8`, `|c0| >= 2^13` or `|c1| >= 2^5`, or either
/// is not finite).
///
/// `|line|·m1` (the 24-bit mantissa of `c1`) is exact in `u32`; it and
/// `c0` are shifted to 16 fractional bits, each truncated by less than one
/// unit, and summed to `x`. Both roundings of the `f32` form are within
/// `2⁻²⁴` of their result, so `|r − (c0 + line·c1)| <= 2⁻²³·(|line·c1| +
/// |c0|)·(1 + 2⁻²⁴)`, less than `(a0 + p) >> 22` plus 2 units (`a0`, `p`
/// the magnitudes in units); with the two truncations, `r·2¹⁶` lies
/// strictly within `M = ((a0 + p) >> 22) + 4` units of `x`. If `x − M`
/// and `x + M` have the same floor `k` in cells, `k < r < k + 1`.
/// Magnitudes stay below `2^30` units: no sum overflows.
#[inline(always)]
pub(super) fn open_floor(lin: &Lin, line: i32) -> Option<i32> {
    let (b0, b1) = (lin.c0.to_bits(), lin.c1.to_bits());
    let (e0, e1) = ((b0 >> 23) & 0xff, (b1 >> 23) & 0xff);
    let l = line.unsigned_abs();
    if (l > 255) | (e0 > 127 + 12) | (e1 > 127 + 4) {
        return None;
    }
    // A value m·2^(e − 150) in units of 2^-16 is m·2^(e − 134): right
    // shifts only (e0 <= 139 and m0·2^7 < 2^31; zero and subnormal
    // values, e = 0, come out below a unit).
    let mantissa = |b: u32| (b & 0x7f_ffff) | 0x80_0000;
    // A shift of 31 for the rest leaves 0 or 1 where the value is below 1
    // unit: still less than a unit off.
    let a0 = (mantissa(b0) << 7) >> (141 - e0).min(31);
    // l < 2^8 and m1 < 2^24: exact; e1 <= 131.
    let p = (l * mantissa(b1)) >> (134 - e1).min(31);
    let margin = ((a0 + p) >> 22) + 4;
    // The signs as masks: −1 for negative, 0 otherwise.
    let (s0, s1) = ((b0 as i32) >> 31, ((b1 ^ line as u32) as i32) >> 31);
    let x = ((a0 as i32 ^ s0) - s0) + ((p as i32 ^ s1) - s1);
    let m = margin as i32;
    let k = (x - m) >> OPEN_FRAC;
    (k == (x + m) >> OPEN_FRAC).then_some(k)
}

/// The scan's run bounds on microcontrollers and cores without an FPU: the
/// four cuts in the order of [`bounds`], each applied by its side.
#[derive(Debug, Clone, Copy)]
// Each kind of bounds is used on its own targets, and both in the tests.
#[cfg_attr(not(test), allow(dead_code))]
pub(super) struct InOrder {
    pub(super) cuts: [(Side, Lin); 4],
}

// Each kind of bounds is used on its own targets, and both in the tests.
#[cfg_attr(not(test), allow(dead_code))]
impl InOrder {
    /// The cuts of `planes`, as [`Sorted::new`] takes them, in their order
    /// (the lines stay: each line tests the half-planes parallel to the
    /// runs).
    #[inline(always)]
    pub(super) fn new(
        planes: &[HalfPlane; 4],
        line0: (f32, f32, f32, f32),
        lines: &mut (i32, i32),
        counts: &mut CutCounts,
    ) -> Self {
        Self::from_cuts(&all_cuts(planes, line0), lines, counts)
    }

    /// [`InOrder::new`] from the half-planes already cut.
    #[inline(always)]
    pub(super) fn from_cuts(
        cuts: &[(Side, Lin); 4],
        _: &mut (i32, i32),
        _: &mut CutCounts,
    ) -> Self {
        InOrder { cuts: *cuts }
    }

    /// The run interval `[lo, hi]` on line `lf`, `None` if a half-plane
    /// parallel to the runs leaves the line out or the interval is empty.
    #[inline(always)]
    pub(super) fn range(&self, lf: f32) -> Option<(f32, f32)> {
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

    /// [`InOrder::range`] as [`Scan::run_range`] takes it, on line `line`
    /// (`lf`): each cut's value by [`Lin::bound_at`], which on a core
    /// without an FPU may be a stand-in that rounds as the value does (so
    /// the interval's ends round as the `f32` ones). No test of `lo > hi`
    /// (see [`Sorted::range`]): an empty interval rounds to `first > last`,
    /// no run.
    #[inline(always)]
    pub(super) fn range_at(&self, line: i32, lf: f32) -> Option<(f32, f32)> {
        let (mut lo, mut hi) = (-UNBOUNDED, UNBOUNDED);
        // Each cut by a constant index (see `InOrder::range`).
        if !(narrow_at(line, &self.cuts[0], lf, &mut lo, &mut hi)
            && narrow_at(line, &self.cuts[1], lf, &mut lo, &mut hi)
            && narrow_at(line, &self.cuts[2], lf, &mut lo, &mut hi)
            && narrow_at(line, &self.cuts[3], lf, &mut lo, &mut hi))
        {
            return None;
        }
        Some((lo, hi))
    }
}

/// Narrow the run interval `[lo, hi]` by `cut` on line `lf`; `false` if
/// the line misses the half-plane altogether.
#[inline(always)]
pub(super) fn narrow((side, lin): &(Side, Lin), lf: f32, lo: &mut f32, hi: &mut f32) -> bool {
    match side {
        Side::Lower => *lo = fmax(*lo, lin.at(lf)),
        Side::Upper => *hi = fmin(*hi, lin.at(lf)),
        Side::Whole => return lin.holds(lf),
    }
    true
}

/// [`narrow`] with each cut's value by [`Lin::bound_at`].
#[inline(always)]
// Used by the in-order bounds, on their targets and in the tests.
#[cfg_attr(not(test), allow(dead_code))]
pub(super) fn narrow_at(
    line: i32,
    (side, lin): &(Side, Lin),
    lf: f32,
    lo: &mut f32,
    hi: &mut f32,
) -> bool {
    match side {
        Side::Lower => *lo = fmax(*lo, lin.bound_at(line, lf)),
        Side::Upper => *hi = fmin(*hi, lin.bound_at(line, lf)),
        Side::Whole => return le(0.0, lin.bound_at(line, lf)),
    }
    true
}

/// What [`Sorted::new`] did with a scan's half-planes, beyond filling the
/// slots: how many were parallel to the runs, and how many found their
/// side's slots full (none: see [`Sorted`]).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct CutCounts {
    pub(super) whole: usize,
    pub(super) dropped: usize,
}

/// Narrow the lines `first..=last` to those where `lin >= 0` (a
/// half-plane parallel to the runs): `lin` is monotonic in the line (so is
/// its rounding), so those lines are one interval, found from both ends.
/// Only for a cone edge or tangent exactly parallel to the runs; at most
/// one step per line of the scan.
pub(super) fn whole_lines(lin: &Lin, (first, last): &mut (i32, i32)) {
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
pub(super) fn bounds(
    half: (f32, f32),
    mirror: f32,
    t: f32,
    radius: f32,
    rot: (f32, f32),
) -> [HalfPlane; 4] {
    let (hs, hc) = half;
    // `mirror` is ±1: `mirror·hc` is `hc` or `−hc`, exactly; on a core
    // without an FPU by select, not a soft-float multiply.
    let mhc = if !SOFT_FLOAT {
        mirror * hc
    } else if mirror < 0.0 {
        -hc
    } else {
        hc
    };
    let edges = [
        HalfPlane::new((hs, mhc), t, rot),
        HalfPlane::new((hs, -mhc), t, rot),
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

/// `cos 30°`: cones up to this half-angle are closed by the line behind
/// the sensor and one tangent, wider ones by two tangents ([`bounds`]).
pub(super) const TANGENT_COS: f32 = 0.866_025_4;

/// `1 + 10⁻⁵`: see [`HalfPlane::tangent`].
pub(super) const TANGENT_SLACK: f32 = 1.000_01;

/// A run bound beyond every run's reach (the index clamps take it to the
/// map's slack): each line's run starts unbounded and the cuts bound it.
pub(super) const UNBOUNDED: f32 = 1.0e9;

/// The y-extent `(min, max)` of offsets of the sector of radius `radius`,
/// half-angle with `(sin, cos) = half`, about heading `(sin, cos) = axis`:
/// the apex, the two arc ends, and the arc's top or bottom if it passes
/// through straight up or down.
#[inline(always)]
pub(super) fn sector_y_extent(radius: f32, axis: (f32, f32), half: (f32, f32)) -> (f32, f32) {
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

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// xorshift64: a deterministic stream (also the soft-float tests').
    pub(in crate::update) fn stream(mut s: u64) -> impl Iterator<Item = u64> {
        core::iter::repeat_with(move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        })
    }

    #[test]
    fn half_above_is_k_and_a_half() {
        for k in -(1 << 14)..(1 << 14) {
            assert_eq!(half_above(k).to_bits(), (k as f32 + 0.5).to_bits(), "{k}");
        }
    }

    /// [`soft_at`]'s value rounds as [`Lin::at`]'s does (floor, ceiling,
    /// and the sign test of a cut parallel to the runs), over random cuts
    /// of every magnitude class the fast path takes and beyond, values
    /// exactly on and next to integers, and every line in `-300..=300`;
    /// and the fixed point decides almost every line.
    #[test]
    fn soft_values_round_as_the_f32_values() {
        let mut rng = stream(0x9e37_79b9_7f4a_7c15);
        let mut next = move || rng.next().unwrap_or(0);
        let (mut decided, mut all) = (0u64, 0u64);
        let check = |lin: Lin, decided: &mut u64, all: &mut u64| {
            for line in -300..=300 {
                let exact = lin.at(line as f32);
                let soft = soft_at(&lin, line);
                *all += 1;
                if let Some(k) = open_floor(&lin, line) {
                    *decided += 1;
                    assert!(
                        (k as f32) < exact && exact < (k + 1) as f32,
                        "{lin:?} line {line}: {exact} not in ({k}, {})",
                        k + 1
                    );
                }
                assert_eq!(
                    floor_index(soft, -1_000_000, 1_000_000),
                    floor_index(exact, -1_000_000, 1_000_000),
                    "floor {lin:?} line {line}"
                );
                assert_eq!(
                    ceil_index(soft, -1_000_000, 1_000_000),
                    ceil_index(exact, -1_000_000, 1_000_000),
                    "ceil {lin:?} line {line}"
                );
                assert_eq!(le(0.0, soft), le(0.0, exact), "sign {lin:?} line {line}");
            }
        };
        for n in 0..20_000 {
            let (a, b) = (next(), next());
            let unit = |x: u64| (x >> 40) as f32 / (1u64 << 24) as f32;
            let (c0, c1) = match n % 5 {
                // Run cells and slopes as scans make them.
                0 => (400.0 * unit(a) - 200.0, 8.0 * unit(b) - 4.0),
                // Integers and half-integers, steps of simple fractions.
                1 => (
                    ((a % 401) as f32 - 200.0) * 0.5,
                    ((b % 65) as f32 - 32.0) / 16.0,
                ),
                // Zero slope, and tiny ones.
                2 => (
                    (a % 200) as f32 - 100.0 + unit(b),
                    if b % 2 == 0 { 0.0 } else { unit(a) * 1e-6 },
                ),
                // Magnitudes around the fast path's limits and beyond.
                3 => (
                    (unit(a) - 0.5) * 2.0 * (1u32 << (a % 16)) as f32,
                    (unit(b) - 0.5) * 2.0 * (1u32 << (b % 8)) as f32,
                ),
                // Any bits.
                _ => (f32::from_bits(a as u32), f32::from_bits(b as u32)),
            };
            check(Lin { c0, c1 }, &mut decided, &mut all);
        }
        // Values next to an integer on some line: c0 a few ulps off an
        // integer, or c0 + l·c1 landing on one.
        for n in 0..2_000 {
            let (a, b) = (next(), next());
            let base = (a % 300) as f32 - 150.0;
            let ulps = (b % 9) as i32 - 4;
            let c0 = f32::from_bits((base.to_bits() as i32 + ulps) as u32);
            let c1 = [0.0, 0.25, -0.5, 0.1, 1.0 / 3.0][n % 5];
            check(Lin { c0, c1 }, &mut decided, &mut all);
        }
        assert!(decided * 100 > all * 60, "{decided} of {all} decided");
    }

    /// The in-order bounds' runs by [`InOrder::range_at`] are those of
    /// [`InOrder::range`] once rounded as [`Scan::run_range`] rounds them,
    /// for random cuts of each side, and with every cut's value by
    /// [`soft_at`] (what a core without an FPU takes) too.
    #[test]
    fn runs_are_the_same_with_soft_values() {
        let mut rng = stream(0x2545_f491_4f6c_dd1d);
        let mut next = move || rng.next().unwrap_or(0);
        let round = |r: Option<(f32, f32)>| {
            let (lo, hi) = r?;
            let (first, last) = (ceil_index(lo, -150, 151), floor_index(hi, -151, 150));
            (first <= last).then_some((first, last))
        };
        let sides = [Side::Lower, Side::Upper, Side::Whole];
        for _ in 0..20_000 {
            let cuts: [(Side, Lin); 4] = core::array::from_fn(|_| {
                let (a, b) = (next(), next());
                let side = sides[(a % 7).min(2) as usize % 3];
                let unit = |x: u64| (x >> 40) as f32 / (1u64 << 24) as f32;
                let lin = Lin {
                    c0: 300.0 * unit(a) - 150.0,
                    c1: if b % 4 == 0 { 0.0 } else { 6.0 * unit(b) - 3.0 },
                };
                (side, lin)
            });
            let in_order = InOrder { cuts };
            for line in -120..=120 {
                let lf = line as f32;
                let want = round(in_order.range(lf));
                assert_eq!(round(in_order.range_at(line, lf)), want, "{cuts:?} {line}");
                // The soft values, as narrow_at takes them on such a core.
                let (mut lo, mut hi) = (-UNBOUNDED, UNBOUNDED);
                let mut kept = true;
                for (side, lin) in &cuts {
                    let v = soft_at(lin, line);
                    match side {
                        Side::Lower => lo = fmax(lo, v),
                        Side::Upper => hi = fmin(hi, v),
                        Side::Whole => kept &= le(0.0, v),
                    }
                }
                let soft = round(kept.then_some((lo, hi)));
                assert_eq!(soft, want, "soft {cuts:?} {line}");
                let mut lo2 = -UNBOUNDED;
                let mut hi2 = UNBOUNDED;
                let kept2 = cuts
                    .iter()
                    .all(|c| narrow_at(line, c, lf, &mut lo2, &mut hi2));
                assert_eq!(round(kept2.then_some((lo2, hi2))), want, "{cuts:?} {line}");
            }
        }
    }
}
