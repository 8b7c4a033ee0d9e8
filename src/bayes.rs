//! The iterative Bayes rule (Eq. 4–6) on stored probabilities, and its clamp.
//!
//! A cell holds its occupancy probability `p` (the paper's Table 1: 0 free,
//! 0.5 unknown, 1 occupied). A reading with occupancy `q` (Eq. 3) updates it
//! with Eq. 5, written in the form that needs no odds and no logarithm:
//!
//! ```text
//! p' = p·q / (p·q + (1 − p)(1 − q))        then  p' ← clamp(p', lower, upper)
//! ```
//!
//! This is the paper's `1 − (1 + o(q)·o(p))⁻¹` with `o(x) = x / (1 − x)`
//! multiplied through by `(1 − p)(1 − q)`. Merging two maps (Eq. 6) is the
//! same rule with `q` the other map's cell. `q = 0.5` is the identity (tested
//! for exactly, so unobserved cells keep their bits).
//!
//! **Why it cannot fail.** Cells are kept in `[lower, upper]` with
//! `0 < lower < 0.5 < upper < 1`, and `q ∈ [0, 1]`, so both products are
//! non-negative and at least one of them is at least `min(p, 1 − p) / 2 > 0`:
//! the denominator is never zero, the quotient is in `[0, 1]`, and no NaN or
//! infinity can be produced. A reading of exactly 0 or 1 (a cell wholly
//! inside the cone has `Occup0 = 0`) gives `p' = 0` or `1`, which the clamp
//! turns into the bound: one step to the bound, as the paper's Eq. 5 plus
//! clamp does.
//!
//! **Cost.** Two subtractions, two multiplications, an addition, one division
//! and a clamp per cell. The division is the expensive part: about 14 cycles
//! on a Cortex-M4F (`vdiv.f32`), 10–15 on x86, and a soft-float call of
//! about 100 instructions on a Cortex-M0. On a microcontroller, a cell
//! already on the bound that the reading pushes against (the lower bound
//! and a free reading, the upper one and an occupied reading) skips all of
//! it: Eq. 5 and the clamp would store the bound again
//! (`Cell::stays_on_bound`). In a map that has been observed for a while
//! most touched cells are such cells (66–97 % in the benchmark workloads,
//! 70 % in the firmware script).
//!
//! **Accuracy.** Each step rounds `p'` to f32. On the odds scale one reading
//! adds at most `ε(2 + 1/(1 − p'))` of relative error (`ε = 2⁻²³`), and
//! errors already in the cell carry through Eq. 5 unchanged. Near 0 an f32
//! resolves probabilities finely (down to `1e-38`), near 1 only to
//! `2⁻²⁴ ≈ 6e-8`: the paper's upper bound `1 − 1e-6` is stored as
//! `0.99999899`, and there `1 − p` carries about 4 significant bits, so a
//! cell that has been near the upper bound keeps that coarseness when later
//! readings bring it down. `tests/bayes.rs` checks the bound against an f64
//! evaluation of Eq. 4 for random sequences of up to 40 readings; for a cell
//! whose value stayed below 0.99 it means at most `1.4e-4` in probability
//! after 40 readings (`40 · 1.1 · 102ε / 4`).
//!
//! The crate does not store log-odds: a cell's value is the probability that
//! any planner, picture or ROS bridge can use as it is, and a one-byte or
//! two-byte cell can quantize it linearly.

use crate::Error;

mod soft;

/// The paper's lower clamp bound, `1e-6` (stored as the nearest f32,
/// `9.99999997e-7`).
pub const PAPER_LOWER: f32 = 1e-6;

/// The paper's upper clamp bound, `1 − 1e-6`, as the nearest f32:
/// `0.99999899` (f32 has a step of `6e-8` just below 1).
pub const PAPER_UPPER: f32 = 1.0 - 1e-6;

/// Eq. 5 on probabilities, no clamp: `p·q / (p·q + (1 − p)(1 − q))`.
///
/// For `p ∈ (0, 1)` and `q ∈ [0, 1]` the result is in `[0, 1]` and finite
/// (see the module docs); callers clamp it.
///
/// On a core without an FPU ([`SOFT_FLOAT`]) the same result, bit for bit,
/// comes from integer routines specialised to probabilities (`soft`),
/// instead of six calls into the general soft-float library.
#[inline(always)]
pub(crate) fn eq5(p: f32, q: f32) -> f32 {
    if SOFT_FLOAT && let Some(r) = soft::eq5(p, q) {
        return r;
    }
    let a = p * q;
    let b = (1.0 - p) * (1.0 - q);
    a / (a + b)
}

/// `a · b` in `f32`, bit for bit. On a soft-float Arm core (Cortex-M0,
/// M3) from `soft::mul_any`, an integer routine (400 bytes of a Cortex-M0's
/// flash, 40 bytes of stack with the leading-zero count it calls) instead
/// of the library's, which goes three calls deep (`__aeabi_fmul`,
/// `__mulsf3`, `__aeabi_lmul`: 100 bytes of stack) and is slower. `sincos` and the fixed-point conversion use it, so that
/// neither's frame adds to that chain under a rig cycle's deepest frame, and
/// so do the scan's per-line products (on the Cortex-M0 1.1 % of a rig
/// cycle's instructions). Elsewhere the plain product.
#[inline(always)]
pub(crate) fn mul(a: f32, b: f32) -> f32 {
    if SOFT_FLOAT && cfg!(target_arch = "arm") {
        f32::from_bits(soft::mul_any(a.to_bits(), b.to_bits()))
    } else {
        a * b
    }
}

/// Whether a reading pushes a cell on a bound further against it: the cell
/// on the lower bound (`at_lower`) and `reading < 0.5`, or on the upper
/// one (`at_upper`) and `reading > 0.5`; on the bits (`-0.0` is neither
/// side). Eq. 5 then moves the cell toward the reading's side and the clamp
/// stops it on the bound, so Eq. 5 and the clamp store the bound again: in
/// exact arithmetic by construction, and in `f32` bit for bit in every case
/// tested (24 million random bounds and readings, readings next to 0.5
/// included, while this was written; a sample of them in the tests). The
/// test behind [`crate::Cell::stays_on_bound`], with which the update loop
/// of a microcontroller skips such cells (about 400 instructions fewer per
/// cell on a Cortex-M0).
#[inline(always)]
pub(crate) fn pushes_past(at_lower: bool, at_upper: bool, reading: f32) -> bool {
    const HALF: i32 = 0x3f00_0000;
    let q = reading.to_bits() as i32;
    (at_lower && (0..HALF).contains(&q)) || (at_upper && q > HALF)
}

/// Eq. 5 evaluated on probabilities, then clamped: the function form of
/// [`Clamp::fuse`] with its inputs checked.
///
/// `Occup(c | S¹..Sᵀ) = p·q / (p·q + (1 − p)(1 − q))` for the prior `p`
/// (first clamped into `clamp`) and the reading's occupancy `q`, clamped
/// into `clamp`'s bounds. A reading of exactly 0 or 1 is fine and drives
/// the result to a bound.
///
/// # Errors
/// [`Error::NonFinite`] for NaN, [`Error::InvalidProbability`] outside
/// `[0, 1]`, for either argument.
///
/// # Examples
/// ```
/// use cpm::{bayes_update, Clamp};
/// let c = Clamp::PAPER;
/// // Two independent 0.75 readings: odds 3 · 3 = 9, p = 0.9.
/// assert!((bayes_update(0.75, 0.75, c)? - 0.9).abs() < 1e-6);
/// // 0.5 is the identity.
/// assert_eq!(bayes_update(0.3, 0.5, c)?, 0.3);
/// // A certain reading reaches the bound, never 0 or 1.
/// assert_eq!(bayes_update(0.3, 0.0, c)?, c.lower());
/// assert_eq!(bayes_update(0.3, 1.0, c)?, c.upper());
/// # Ok::<(), cpm::Error>(())
/// ```
pub fn bayes_update(prior: f32, reading: f32, clamp: Clamp) -> Result<f32, Error> {
    check_probability(prior)?;
    check_probability(reading)?;
    Ok(clamp.fuse(prior, reading))
}

/// `Ok` for a probability in `[0, 1]`.
pub(crate) fn check_probability(p: f32) -> Result<(), Error> {
    if p.is_nan() {
        Err(Error::NonFinite)
    } else if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(Error::InvalidProbability)
    }
}

/// The interval every cell is kept in, so that a changing world can still
/// change the map (paper §3.3, "implementational considerations").
///
/// Stored as the two probabilities themselves; 8 bytes. Narrower bounds make
/// the map forget faster: a cell at the upper bound `u` returns below 0.5
/// after `⌈ln(o(u)) / ln(1/o(q))⌉` free readings of occupancy `q`
/// (`o(x) = x/(1−x)`), for example 3 readings of `q = 0.01` from the paper's
/// bound.
///
/// # Examples
/// ```
/// use cpm::Clamp;
/// let c = Clamp::PAPER;
/// assert_eq!(c.lower(), 1e-6);
/// assert_eq!(c.upper(), 1.0 - 1e-6);
/// assert_eq!(c.fuse(0.5, 1.0), c.upper());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "crate::serialize::ClampRaw"))]
pub struct Clamp {
    lower: f32,
    upper: f32,
}

impl Clamp {
    /// The all-zero clamp of an unplaced grid (every byte zero, so that an
    /// unplaced `static` grid lives in `.bss`). Never used to clamp: reads of
    /// an unplaced grid return 0.5, updates and merges are refused.
    pub(crate) const NONE: Clamp = Clamp {
        lower: 0.0,
        upper: 0.0,
    };

    /// The paper's bounds, `[1e-6, 1 − 1e-6]` ([`PAPER_LOWER`],
    /// [`PAPER_UPPER`]).
    pub const PAPER: Clamp = Clamp {
        lower: PAPER_LOWER,
        upper: PAPER_UPPER,
    };

    /// Bounds `[lower, upper]`, stored as given.
    ///
    /// A `const fn`: a clamp can be a `const`.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN, [`Error::InvalidProbability`] unless
    /// `0 < lower < 0.5 < upper < 1` as f32 values (so `1.0 - 1e-9`, which
    /// is `1.0` in f32, is refused: a cell could reach exactly 1 and never
    /// change again).
    ///
    /// # Examples
    /// ```
    /// let fast = cpm::Clamp::new(0.01, 0.99)?;
    /// assert_eq!(fast.upper(), 0.99);
    /// assert!(cpm::Clamp::new(0.6, 0.9).is_err());
    /// assert!(cpm::Clamp::new(1e-40, 0.9).is_ok()); // a subnormal, but not 0
    /// assert!(cpm::Clamp::new(0.01, 0.99999999).is_err()); // rounds to 1.0
    /// assert!(cpm::Clamp::new(0.01, 0.99999994).is_ok()); // the last f32 below 1
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub const fn new(lower: f32, upper: f32) -> Result<Self, Error> {
        if lower.is_nan() || upper.is_nan() {
            return Err(Error::NonFinite);
        }
        if !(lower > 0.0 && lower < 0.5 && upper > 0.5 && upper < 1.0) {
            return Err(Error::InvalidProbability);
        }
        Ok(Clamp { lower, upper })
    }

    /// The symmetric bounds `[lower, 1 − lower]` (the upper bound rounded to
    /// f32).
    ///
    /// # Errors
    /// As [`Clamp::new`].
    pub const fn symmetric(lower: f32) -> Result<Self, Error> {
        Self::new(lower, 1.0 - lower)
    }

    /// The lower bound.
    pub const fn lower(&self) -> f32 {
        self.lower
    }

    /// The upper bound.
    pub const fn upper(&self) -> f32 {
        self.upper
    }

    /// Whether this is the all-zero clamp of an unplaced grid.
    pub(crate) fn is_none(&self) -> bool {
        self.upper <= 0.0
    }

    /// Eq. 5 (or Eq. 6) and the clamp: the cell `prior` fused with the
    /// occupancy `reading`.
    ///
    /// Total and never NaN: a NaN on either side counts as no evidence
    /// (0.5), so a corrupt cell reads as unknown rather than as certainly
    /// free or occupied, and a corrupt cell of another map leaves this one as
    /// it was; `prior` is first held in the bounds and `reading` in `[0, 1]`.
    /// `reading == 0.5` returns the held prior exactly, and a prior of 0.5
    /// returns the clamped reading exactly.
    ///
    /// # Examples
    /// ```
    /// let c = cpm::Clamp::PAPER;
    /// assert!((c.fuse(0.75, 0.75) - 0.9).abs() < 1e-6);
    /// assert_eq!(c.fuse(c.upper(), 1.0), c.upper());
    /// assert_eq!(c.fuse(c.upper(), 0.0), c.lower());
    /// assert_eq!(c.fuse(f32::NAN, 0.3), 0.3);
    /// assert_eq!(c.fuse(0.3, f32::NAN), 0.3);
    /// assert_eq!(c.fuse(0.3, 0.5), 0.3);
    /// ```
    #[inline]
    pub fn fuse(&self, prior: f32, reading: f32) -> f32 {
        let q = if reading.is_nan() { 0.5 } else { unit(reading) };
        self.fuse_held(self.held(prior), q)
    }

    /// [`Clamp::fuse`] for a prior already held in the bounds (a cell's
    /// [`Cell::read`](crate::Cell::read)) and a `reading` in `[0, 1]`: the
    /// form every update and merge loop uses ([`crate::cell::fuse_into`]).
    #[inline(always)]
    pub(crate) fn fuse_held(&self, p: f32, reading: f32) -> f32 {
        if reading == 0.5 {
            p
        } else if p == 0.5 {
            // Eq. 5 with an unknown prior is the reading itself; written out
            // so that 0.5 is the identity on either side, bit for bit.
            self.clamp(reading)
        } else {
            self.clamp(eq5(p, reading))
        }
    }

    /// [`Clamp::fuse_held`] for a reading with evidence (`reading != 0.5`):
    /// Eq. 5 and the clamp, no branch (see [`crate::cell::fuse_evidence`]
    /// for why an unknown prior needs none).
    #[inline(always)]
    pub(crate) fn fuse_evidence(&self, p: f32, reading: f32) -> f32 {
        self.clamp(eq5(p, reading))
    }

    /// [`Clamp::held`] for a stored `f32` cell, with the common case first:
    /// a value already within the bounds is itself, found by one unsigned
    /// comparison of its bits (positive floats order as their bits; NaN
    /// and negative values lie outside the range), and only the rest go
    /// through the NaN test and the clamp. The same result, bit for bit.
    #[inline(always)]
    pub(crate) fn held_stored(&self, p: f32) -> f32 {
        if !IN_BOUNDS_READ_FIRST {
            return self.held(p);
        }
        let (lo, hi) = (self.lower.to_bits(), self.upper.to_bits());
        if p.to_bits().wrapping_sub(lo) <= hi.wrapping_sub(lo) {
            p
        } else {
            self.held(p)
        }
    }

    /// A stored value as reads see it: NaN as unknown (0.5), the rest
    /// clamped into the bounds.
    ///
    /// # Examples
    /// ```
    /// let c = cpm::Clamp::PAPER;
    /// assert_eq!(c.held(0.0), c.lower());
    /// assert_eq!(c.held(7.0), c.upper());
    /// assert_eq!(c.held(f32::NAN), 0.5);
    /// assert_eq!(c.held(0.25), 0.25);
    /// ```
    #[inline(always)]
    pub fn held(&self, p: f32) -> f32 {
        if SOFT_FLOAT {
            // NaN: exponent all ones and a non-zero fraction.
            if p.to_bits() & 0x7fff_ffff > 0x7f80_0000 {
                0.5
            } else {
                self.clamp_bits(p)
            }
        } else if p.is_nan() {
            0.5
        } else {
            self.clamp(p)
        }
    }

    /// Clamp a non-NaN value into the bounds. Written as comparisons rather
    /// than `f32::max/min` so that it compiles to one `maxss` and one `minss`;
    /// on a core without an FPU, as integer comparisons of the bits.
    #[inline(always)]
    fn clamp(&self, x: f32) -> f32 {
        if SOFT_FLOAT {
            return self.clamp_bits(x);
        }
        let x = if x > self.lower { x } else { self.lower };
        if x < self.upper { x } else { self.upper }
    }

    /// [`Clamp::clamp`] by integer comparisons: the bounds are positive, so
    /// for a non-NaN `x` comparing the bits as `i32` orders as the floats do
    /// (a negative `x`, `-0.0` included, has its sign bit set and is below
    /// both). The same result as the float comparisons, bit for bit (tested),
    /// without a soft-float compare call per comparison.
    #[inline(always)]
    fn clamp_bits(&self, x: f32) -> f32 {
        let b = x.to_bits() as i32;
        if b <= self.lower.to_bits() as i32 {
            self.lower
        } else if b >= self.upper.to_bits() as i32 {
            self.upper
        } else {
            x
        }
    }
}

/// Whether the update loop skips the cells stored on the bound a reading
/// pushes against (`Cell::stays_on_bound`): on bare-metal targets
/// (`target_os = "none"`: the Cortex-M and RISC-V microcontrollers), whose
/// in-order pipelines pay a cycle or two for the branch where Eq. 5 costs
/// a `vdiv.f32` of 14 cycles (Cortex-M4F) or about 400 instructions of
/// soft float (Cortex-M0). Not on hosted targets: there the branch, taken
/// for 66–97 % of the touched cells in no predictable order, costs more time
/// than the division it saves (measured on x86, the moving-robot rig
/// cycle at 10 cm: 7.50 and 7.69 µs without the skip, 8.61 and 8.05 µs
/// with it, in alternating criterion runs). Either way the cells come out
/// the same, bit for bit.
pub(crate) const SKIP_BOUND_CELLS: bool = cfg!(target_os = "none");

/// Whether an `f32` cell's read tests "within the bounds" on its bits
/// first ([`Clamp::held_stored`]): on hosted targets. x86 `rig_cycles`
/// 42,768 → 41,297 instructions (`scripts/icount cpm --cases rig_cycles`).
/// Not on the microcontrollers: on the Cortex-M4F it took the firmware
/// script's rig cycle from 37,871 to 42,180 instructions, over its 40,000
/// target (`bash .ci/firmware`, `m4-64`); the soft-float cores compare
/// the bits already.
pub(crate) const IN_BOUNDS_READ_FIRST: bool = !cfg!(target_os = "none");

/// Whether this target computes `f32` in software (Cortex-M0/M0+/M3 and
/// soft-float Arm, RISC-V): there the update loop compares probabilities
/// as integers (see [`Clamp::clamp_bits`]), Eq. 5 runs through integer
/// routines for probabilities (`soft`), and the scan compares and floors
/// its floats on their bits (`update::float`): the same results as the
/// `f32` operations, bit for bit, at a fraction of the soft-float calls.
/// (A RISC-V core with the F extension takes this path too; it is only
/// slower, not different.)
pub(crate) const SOFT_FLOAT: bool = cfg!(any(
    target_arch = "riscv32",
    target_arch = "riscv64",
    all(target_arch = "arm", not(target_abi = "eabihf"))
));

/// `q != 0.5` for a reading's occupancy (never NaN or `-0.0`): on a
/// soft-float core an integer comparison of the bits.
#[inline(always)]
pub(crate) fn carries_evidence(q: f32) -> bool {
    if SOFT_FLOAT {
        q.to_bits() != 0x3f00_0000
    } else {
        q != 0.5
    }
}

/// `max(a, b)` for two non-negative, non-NaN values (a pattern value and a
/// trust floor): a `maxss`, or an integer comparison of the bits on a
/// soft-float core (non-negative floats order as their bits).
#[inline(always)]
pub(crate) fn max_nonnegative(a: f32, b: f32) -> f32 {
    if SOFT_FLOAT {
        if a.to_bits() > b.to_bits() { a } else { b }
    } else if a > b {
        a
    } else {
        b
    }
}

/// A non-NaN value clamped into `[0, 1]`.
#[inline(always)]
fn unit(x: f32) -> f32 {
    let x = if x > 0.0 { x } else { 0.0 };
    if x < 1.0 { x } else { 1.0 }
}

impl Default for Clamp {
    fn default() -> Self {
        Clamp::PAPER
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Cell;

    /// xorshift32: a deterministic stream of test values.
    fn xorshift(x: &mut u32) -> u32 {
        *x ^= *x << 13;
        *x ^= *x >> 17;
        *x ^= *x << 5;
        *x
    }

    #[test]
    fn paper_bounds_are_the_nearest_f32() {
        let c = Clamp::PAPER;
        assert_eq!(f64::from(c.lower()), f64::from(1e-6f32));
        assert!((f64::from(c.lower()) - 1e-6).abs() < 1e-13);
        // The nearest f32 to 1 − 1e-6.
        let up = f64::from(c.upper());
        let step = f64::from(f32::EPSILON) / 2.0;
        assert!((up - (1.0 - 1e-6)).abs() <= step / 2.0, "{up}");
    }

    /// The clamp and the trust-floor maximum on the bits give the float
    /// comparisons' results, and a NaN is held as 0.5.
    #[test]
    fn integer_comparisons_match_the_float_ones() {
        extern crate std;
        let clamps = [
            Clamp::PAPER,
            Clamp::new(0.01, 0.99).unwrap(),
            Clamp::new(f32::from_bits(1), 1.0 - f32::EPSILON / 2.0).unwrap(),
        ];
        let mut values = std::vec![
            0.0f32,
            -0.0,
            1.0,
            0.5,
            -1.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            7.0,
        ];
        let mut x = 0x1234_5678u32;
        for _ in 0..20_000 {
            let f = f32::from_bits(xorshift(&mut x));
            if !f.is_nan() {
                values.push(f);
            }
            values.push(f % 1.0);
        }
        for c in clamps {
            for &v in &values {
                if v.is_nan() {
                    continue;
                }
                let float = {
                    let x = if v > c.lower { v } else { c.lower };
                    if x < c.upper { x } else { c.upper }
                };
                assert_eq!(c.clamp_bits(v).to_bits(), float.to_bits(), "{v:e}");
                if v.is_sign_positive() {
                    for &w in &[0.0f32, 0.1, 0.45, v] {
                        let m = if v > w { v } else { w };
                        let bits = if v.to_bits() > w.to_bits() { v } else { w };
                        assert_eq!(bits.to_bits(), m.to_bits(), "{v:e} {w}");
                    }
                }
            }
            for nan in [f32::NAN, -f32::NAN, f32::from_bits(0x7f80_0001)] {
                assert_eq!(c.held(nan), 0.5);
                assert_eq!(c.held_stored(nan), 0.5);
            }
            // The stored cell's read, in-range test first: the same bits as
            // `held` for every value (NaN, negative, subnormal, the bounds
            // and their neighbours included).
            let (lo, hi) = (c.lower.to_bits(), c.upper.to_bits());
            let edges = [
                lo - 1,
                lo,
                lo + 1,
                hi - 1,
                hi,
                hi + 1,
                0x7f80_0000,
                0xff80_0000,
            ];
            for v in values.iter().copied().chain(edges.map(f32::from_bits)) {
                assert_eq!(c.held_stored(v).to_bits(), c.held(v).to_bits(), "{v:e}");
            }
        }
    }

    #[test]
    fn eq5_table() {
        let c = Clamp::PAPER;
        let table: [(f32, f32, f32); 9] = [
            (0.5, 0.5, 0.5),
            (0.5, 0.8, 0.8),
            (0.8, 0.5, 0.8),
            (0.75, 0.75, 0.9),      // odds 3·3 = 9
            (0.25, 0.75, 0.5),      // odds 1/3·3 = 1
            (0.2, 0.1, 1.0 / 37.0), // odds 1/4·1/9 = 1/36
            (0.9, 0.0, 1e-6),       // certain free → lower bound
            (0.1, 1.0, 1.0 - 1e-6), // certain occupied → upper bound
            (0.6, 0.4, 0.5),        // odds 1.5·(2/3) = 1
        ];
        for (prior, reading, want) in table {
            let got = bayes_update(prior, reading, c).unwrap();
            assert!((got - want).abs() < 1e-6, "Eq.5 {prior} {reading}: {got}");
            // The same through the fuse used by grids.
            assert_eq!(c.fuse(prior, reading), got);
        }
    }

    /// Certain readings against cells sitting on either bound: the bound,
    /// never NaN, never 0 or 1.
    #[test]
    fn certain_readings_at_the_bounds() {
        for c in [
            Clamp::PAPER,
            Clamp::new(0.01, 0.99).unwrap(),
            Clamp::new(f32::from_bits(1), 1.0 - f32::EPSILON / 2.0).unwrap(),
        ] {
            for prior in [c.lower(), c.upper(), 0.5, 0.0, 1.0] {
                assert_eq!(c.fuse(prior, 0.0), c.lower(), "{c:?} {prior}");
                assert_eq!(c.fuse(prior, 1.0), c.upper(), "{c:?} {prior}");
                for q in [f32::NAN, f32::INFINITY, -f32::INFINITY, 2.0, -1.0, 0.3] {
                    let p = c.fuse(prior, q);
                    assert!(p >= c.lower() && p <= c.upper(), "{prior} {q} -> {p}");
                }
            }
        }
    }

    /// `pushes_past` (through `f32::stays_on_bound`) says "the bound"
    /// exactly where Eq. 5 and the clamp, in `f32`, give the bound: random
    /// bounds, readings on both sides and next to 0.5; and it is false off
    /// the bounds, at 0.5 and for `-0.0`.
    #[test]
    fn a_bound_pushed_against_stays() {
        let mut x = 0x9e37_79b9u32;
        let mut next = move || xorshift(&mut x);
        let mut clamps = [Clamp::PAPER; 400];
        clamps[1] = Clamp::new(f32::from_bits(1), 1.0 - f32::EPSILON / 2.0).unwrap();
        for c in clamps.iter_mut().skip(2) {
            let lo = f32::from_bits(1 + next() % 0x3eff_ffff);
            let hi = f32::from_bits(0x3f00_0001 + next() % (0x3f7f_ffff - 0x3f00_0001));
            *c = Clamp::new(lo, hi).unwrap();
        }
        let mut pushed = 0;
        for c in clamps {
            for k in 0..500u32 {
                let near = k % 64;
                for q in [
                    f32::from_bits(0x3f00_0000 - 1 - near),
                    f32::from_bits(0x3f00_0001 + near),
                    f32::from_bits(next() % 0x3f00_0000),
                    f32::from_bits(0x3f00_0001 + next() % 0x0080_0000),
                    0.0,
                    1.0,
                ] {
                    for p in [c.lower(), c.upper()] {
                        let want = (p == c.lower() && q < 0.5) || (p == c.upper() && q > 0.5);
                        assert_eq!(p.stays_on_bound(q, &c), want, "{c:?} {p:e} {q:e}");
                        if want {
                            pushed += 1;
                            let fused = c.fuse_evidence(p, q);
                            assert_eq!(fused.to_bits(), p.to_bits(), "{c:?} {p:e} {q:e}");
                        }
                    }
                }
            }
            for p in [0.5, 0.3, 0.9, c.lower(), c.upper()] {
                assert!(!p.stays_on_bound(0.5, &c));
                assert!(!p.stays_on_bound(-0.0, &c));
            }
            assert!(!0.3f32.stays_on_bound(0.1, &c) && !0.7f32.stays_on_bound(0.9, &c));
        }
        assert!(pushed > 1_000_000, "{pushed}");
    }

    #[test]
    fn nan_is_no_evidence() {
        let c = Clamp::PAPER;
        for p in [c.lower(), 0.2, 0.5, 0.7, c.upper()] {
            assert_eq!(c.fuse(p, f32::NAN), p);
            assert_eq!(c.fuse(f32::NAN, p), p);
            assert_eq!(c.fuse(p, 0.5), p);
        }
        assert_eq!(c.fuse(f32::NAN, f32::NAN), 0.5);
    }

    #[test]
    fn clamp_validation() {
        assert_eq!(Clamp::new(0.0, 0.9), Err(Error::InvalidProbability));
        assert_eq!(Clamp::new(0.1, 1.0), Err(Error::InvalidProbability));
        assert_eq!(Clamp::new(0.5, 0.9), Err(Error::InvalidProbability));
        assert_eq!(Clamp::new(0.1, 0.5), Err(Error::InvalidProbability));
        assert_eq!(Clamp::new(f32::NAN, 0.9), Err(Error::NonFinite));
        assert_eq!(Clamp::new(0.1, f32::NAN), Err(Error::NonFinite));
        // Bounds read back exactly as stored.
        let c = Clamp::new(1e-40, 0.9).unwrap();
        assert_eq!(c.lower(), 1e-40);
        assert!(c.lower() > 0.0);
        assert_eq!(
            Clamp::new(0.01, 0.999_999_99),
            Err(Error::InvalidProbability)
        );
        let c = Clamp::new(0.01, 0.999_999_94).unwrap();
        assert!(c.upper() < 1.0);
        assert_eq!(Clamp::symmetric(0.2).unwrap().upper(), 0.8);
        assert_eq!(
            bayes_update(1.5, 0.5, Clamp::PAPER),
            Err(Error::InvalidProbability)
        );
        assert_eq!(
            bayes_update(0.5, f32::NAN, Clamp::PAPER),
            Err(Error::NonFinite)
        );
    }
}
