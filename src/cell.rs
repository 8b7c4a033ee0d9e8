//! How a cell stores its occupancy probability: 4, 2 or 1 bytes.
//!
//! The default cell is an `f32` holding the probability itself. A firmware
//! short of RAM can store it in two bytes ([`P16`]) or one ([`P8`]),
//! quantized **linearly in `p`** on each side of 0.5 between the grid's clamp
//! bounds: code `0` is the lower bound, the middle code `M` is exactly 0.5
//! (unknown), the top code `2M` the upper bound,
//!
//! ```text
//! p(k) = lower + (0.5 − lower) · k / M            for k <= M
//! p(k) = 0.5 + (upper − 0.5) · (k − M) / M        for k >= M
//! ```
//!
//! with `M = 127` for [`P8`] (a step of `s = 0.5/127 ≈ 0.0039`) and
//! `M = 32767` for [`P16`] (`s = 1.5e-5`). The update computes Eq. 5 in f32
//! on the decoded value and stores the nearest code. **Rounding toward the
//! evidence**: a reading whose result rounds back to the cell's old code
//! while moving the probability moves the code one step toward the result
//! instead, so weak evidence is never dropped (a stream of weak free
//! readings walks a cell down one code per reading rather than leaving it
//! where it was forever). All-zero bytes are code 0; grids of compact cells
//! are made unknown by [`Grid::place`](crate::Grid::place) or
//! [`GridViewMut::clear`](crate::GridViewMut::clear) like f32 grids.
//!
//! **How closely a compact cell follows an `f32` cell fed the same
//! readings.** Where a reading of occupancy `q` moves a cell by at least
//! half a code, the code follows Eq. 5; where it moves it by less, that is
//! where `p(1 − p)·|λ(q)| < s/2` (`λ(q) = ln(q/(1 − q))`, the reading's
//! evidence weight), the code moves one step per reading, faster than the `f32`
//! cell. So from unknown, after any number `N` of readings of one `q`
//! (either side of 0.5), the decoded value is within `p*(q) + s` of the
//! `f32` value, where `p*` solves `p*(1 − p*) = s / (2|λ(q)|)` (`0.5` if
//! there is no solution): the width of the band next to the bound in which
//! a reading moves a cell by less than half a code. For `P8`: `q = 0.48`
//! (the recommended laser's free evidence) `p* = 0.025`, `q = 0.45`
//! `0.0099`, `q = 0.3` `0.0023`, `q = 0.1` `0.0009`; for `P16` `p*` is about
//! 1/258 of these (`9.5e-5` at `q = 0.48`). `tests/cells.rs` checks this bound for
//! random `q` and runs of up to 2,000 readings both ways.
//!
//! **Where it is far from `f32`** (measured, not hidden):
//! - very weak evidence, `|λ(q)| < 2s` (`q` within 0.002 of 0.5 for `P8`):
//!   every reading is a code, so 127 readings of `q = 0.499` take a `P8`
//!   cell from 0.5 to the lower bound, where an `f32` cell reads 0.376.
//!   Rounding to the nearest code instead leaves the `P8` cell at 0.5
//!   (error 0.124 there), but stops cells short of the bound everywhere
//!   else, and leaves a cell near a
//!   bound stuck against weak contrary evidence (a wall at 0.996 would
//!   never clear under the laser's free readings): it was not taken.
//! - contradicting a saturated cell: an `f32` cell on the paper's lower
//!   bound `1e-6` holds `|ln(p/(1 − p))|` = 13.8 that no code between 0 (`1e-6`)
//!   and 1 (`0.0039`) can hold, so occupied readings lift the compact cell
//!   sooner: from the bound, `q = 0.9` readings take an `f32` cell over 0.5
//!   in 7 readings and a `P8` cell in 4 (tested). The code has no room for
//!   that evidence; a clamp nearer 0.5 (`Clamp::new(0.01, 0.99)`) shrinks
//!   the gap.
//!
//! On the shared real logs none of this shows: a `P8` map keeps 99.98 % of
//! the `f32` map's free cells and 99.3–99.7 % of its occupied ones, at
//! the same F1 within 0.001 (`docs/CELLS.md`).
//!
//! **Quantised evidence by table** (the `p8-quantised` feature, every
//! target): a `P8` cell under the paper's clamp fuses a reading by one
//! lookup in a 256-byte table of next codes for the reading's evidence
//! weight quantised to one of 28 levels a side (14,336 bytes of flash).
//! It is the `P8` cell fed the level's representative `q̂`, so the bound
//! above holds for `q̂`, plus `0.029` for the quantisation: within
//! `p*(q̂) + s + 0.029` of the `f32` cell fed `q` (property-tested; on the
//! real logs 99.97 % of the free cells and 98.7–99.3 % of the occupied
//! ones kept, at the same F1 within 0.001; `docs/CELLS.md`). The
//! Cortex-M0's fresh-map rig cycle goes from 367,350 to 298,850
//! instructions.
//!
//! **Which clamps a compact cell can represent** ([`Cell::represents`]):
//! both bounds at least `M · 2⁻²³` from 0.5 (`1.5e-5` for `P8`, `3.9e-3`
//! for `P16`), so that every code decodes to its own value and encodes back
//! to itself in `f32` (tested on clamps at the limit). Maps of compact cells
//! under a narrower clamp refuse updates, scans, rig cycles and merges
//! with [`Error::UnrepresentableClamp`](crate::Error::UnrepresentableClamp),
//! and views of such cells refuse to be made over one.
//!
//! Costs: a decode is a multiply-add, an encode a multiply-add and a
//! rounding; both per visited cell of an update. With the `p8-tables`
//! feature, on a core without an FPU, a `P8` cell under the paper's clamp
//! decodes by one table load and encodes by eight integer comparisons
//! (`paper8`, 2,048 bytes of flash, the same bits).

use crate::Clamp;
use crate::bayes::{PAPER_LOWER, PAPER_UPPER, pushes_past};

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for super::P16 {}
    impl Sealed for super::P8 {}
}

/// A cell's storage: `f32` (the default), [`P16`] or [`P8`]. Sealed: the
/// crate's algorithms rely on the documented behaviour of these three.
pub trait Cell: Copy + PartialEq + core::fmt::Debug + sealed::Sealed {
    /// Bytes per cell.
    const BYTES: usize;
    /// The cell of a never-observed place: probability 0.5.
    const UNKNOWN: Self;
    /// The all-zero-bytes cell (what a `.bss` static holds before boot).
    const ZERO: Self;
    /// The stored probability as reads see it, held in `clamp`.
    fn read(self, clamp: &Clamp) -> f32;
    /// Store `p` (already held in `clamp`), replacing `old` which read as
    /// `was`: exactly for `f32`; for compact cells the nearest code, moved
    /// one step toward `p` if it would otherwise stay `old` although
    /// `p != was`.
    fn write(p: f32, old: Self, was: f32, clamp: &Clamp) -> Self;
    /// Whether this cell type can hold `clamp`: always for `f32`; for a
    /// compact cell with `M` codes a side, both bounds at least `M · 2⁻²³`
    /// from 0.5 (see the module docs). Two comparisons.
    fn represents(clamp: &Clamp) -> bool;
    /// Whether the cell is stored on `clamp`'s lower bound, on the stored
    /// form, before any read: the bound's own bits for `f32` (a value
    /// stored out of range is not on the bound, and the update writes the
    /// bound into it), code 0 for a compact cell. One comparison.
    fn on_lower(self, clamp: &Clamp) -> bool;
    /// Whether the cell is stored on `clamp`'s upper bound: the bound's
    /// bits for `f32`, code `2M` for a compact cell (not the spare top
    /// code). One comparison.
    fn on_upper(self, clamp: &Clamp) -> bool;
    /// Whether the cell is stored on the bound that `reading` (in `[0, 1]`)
    /// pushes against: the lower bound and `reading < 0.5`, or the upper
    /// one and `reading > 0.5`. Eq. 5 and the clamp then store the cell as
    /// it is, so the update loop of a microcontroller skips them (see
    /// `bayes::pushes_past`); it knows the side from the cell's band and
    /// tests [`Cell::on_lower`] or [`Cell::on_upper`] alone. Two
    /// comparisons of the cell and a test of `reading`.
    #[inline(always)]
    fn stays_on_bound(self, reading: f32, clamp: &Clamp) -> bool {
        pushes_past(self.on_lower(clamp), self.on_upper(clamp), reading)
    }
    /// The cell fused with a reading that carries evidence (`reading !=
    /// 0.5`, in `[0, 1]`): Eq. 5 and the clamp on the read value, written
    /// back ([`Cell::write`]). With the `p8-quantised` feature a [`P8`]
    /// cell under [`Clamp::PAPER`] takes it from a table instead, one
    /// lookup per cell for the reading's evidence quantised to one of 28
    /// levels (`evidence_tables`, 14,336 bytes of flash; accuracy in the
    /// module docs and `docs/CELLS.md`). The update loops' step; merges
    /// (Eq. 6) keep the formula.
    #[inline(always)]
    fn fused_evidence(self, reading: f32, clamp: &Clamp) -> Self {
        let was = self.read(clamp);
        Self::write(clamp.fuse_evidence(was, reading), self, was, clamp)
    }
}

impl Cell for f32 {
    const BYTES: usize = 4;
    const UNKNOWN: Self = 0.5;
    const ZERO: Self = 0.0;

    #[inline(always)]
    fn read(self, clamp: &Clamp) -> f32 {
        clamp.held_stored(self)
    }

    #[inline(always)]
    fn write(p: f32, _old: Self, _was: f32, _clamp: &Clamp) -> Self {
        p
    }

    #[inline(always)]
    fn represents(_clamp: &Clamp) -> bool {
        true
    }

    #[inline(always)]
    fn on_lower(self, clamp: &Clamp) -> bool {
        self.to_bits() == clamp.lower().to_bits()
    }

    #[inline(always)]
    fn on_upper(self, clamp: &Clamp) -> bool {
        self.to_bits() == clamp.upper().to_bits()
    }
}

/// Eq. 5 into a stored cell: read it (held in `clamp`), fuse the reading's
/// occupancy `q` (in `[0, 1]`), write the result back. The one step every
/// update and merge loop takes per cell.
#[inline(always)]
pub(crate) fn fuse_into<C: Cell>(cell: &mut C, q: f32, clamp: &Clamp) {
    let was = cell.read(clamp);
    *cell = C::write(clamp.fuse_held(was, q), *cell, was, clamp);
}

/// [`fuse_into`] for a reading that carries evidence (`q != 0.5`, in
/// `[0, 1]`), the update loop's form: Eq. 5 then the clamp, without
/// [`Clamp::fuse_held`]'s branch for an unknown prior. Bit-identical to it:
/// with `p = 0.5`, `a = q/2` and `b = fl(1 − q)/2` are exact and
/// `fl(q + fl(1 − q)) = 1` for every `q` in `[0, 1]` (for `q >= 0.5`,
/// `1 − q` is exact; below, its rounding error of at most `2^-25` is lost
/// in rounding the sum to 1), so Eq. 5 returns `q` itself (a pattern's
/// `q` is 0 or at least `5e-6`, never subnormal, so `q/2` is exact).
#[cfg(test)]
#[inline(always)]
pub(crate) fn fuse_evidence<C: Cell>(cell: &mut C, q: f32, clamp: &Clamp) {
    // On a microcontroller (`bayes::SKIP_BOUND_CELLS`), a cell stored on
    // the bound the reading pushes against stays on it
    // (`Cell::stays_on_bound`): no read, no division, no write.
    if crate::bayes::SKIP_BOUND_CELLS && cell.stays_on_bound(q, clamp) {
        return;
    }
    fuse_evidence_unskipped(cell, q, clamp);
}

/// [`fuse_evidence`] without the skip: for a caller that has made the
/// bound test itself (the update loop, which knows from the band which
/// bound a reading pushes against).
#[inline(always)]
pub(crate) fn fuse_evidence_unskipped<C: Cell>(cell: &mut C, q: f32, clamp: &Clamp) {
    *cell = cell.fused_evidence(q, clamp);
}

/// Shared quantizer of the compact cells: `M` codes on each side of 0.5.
#[inline(always)]
fn decode(k: u32, m: u32, clamp: &Clamp) -> f32 {
    decode_in(k, m, clamp.lower(), clamp.upper())
}

/// [`decode`] with the bounds `lo`, `hi` given: a `const fn`, so that the
/// tables below come out of the same arithmetic.
#[inline(always)]
pub(crate) const fn decode_in(k: u32, m: u32, lo: f32, hi: f32) -> f32 {
    if k == m {
        0.5
    } else if k < m {
        lo + (0.5 - lo) * (k as f32 / m as f32)
    } else {
        let k = if k > 2 * m { 2 * m } else { k };
        0.5 + (hi - 0.5) * ((k - m) as f32 / m as f32)
    }
}

/// Whether a quantizer of `m` codes a side holds `clamp`: both bounds at
/// least `m · 2⁻²³` from 0.5. Then the code step is at least `2⁻²³` (two
/// f32 steps just below 0.5, one above), and the f32 error of a decode then
/// encode, about half an f32 step over the step `(0.5 − lower)/m` or
/// `(upper − 0.5)/m`, stays under a quarter code: every code round-trips.
///
/// On the bits, with no float operation (a soft-float call each on a
/// Cortex-M0, whose frames deepened the rig cycle's stack): `0.5 ∓ m·2⁻²³`
/// are exact in f32 (multiples of the f32 step on each side of 0.5), so
/// `0.5 − lower >= m·2⁻²³` (exact by Sterbenz's lemma where it matters) is
/// `lower <= 0.5 − m·2⁻²³`, and the bounds, not negative, order as their
/// bits.
#[inline(always)]
fn holds(m: u32, clamp: &Clamp) -> bool {
    let (below, above) = limits(m);
    clamp.lower().to_bits() <= below && clamp.upper().to_bits() >= above
}

/// The bits of `0.5 − m·2⁻²³` and `0.5 + m·2⁻²³` (for `m < 2^22`): the
/// step below 0.5 is 2⁻²⁵ and above it 2⁻²⁴, so these are 0.5's bits
/// minus `4m` and plus `2m`.
#[inline(always)]
const fn limits(m: u32) -> (u32, u32) {
    let half = 0x3f00_0000u32;
    (half - 4 * m, half + 2 * m)
}

/// The nearest code of `p` (NaN as 0.5), moved one step toward `p` when it
/// would stay `old` although `p != was`.
#[inline(always)]
fn encode(p: f32, old: u32, was: f32, m: u32, clamp: &Clamp) -> u32 {
    let k = nearest_in(p, m, clamp.lower(), clamp.upper());
    toward(k, old, p, was, m)
}

/// The nearest code of `p` (NaN as 0.5) for the bounds `lo`, `hi`: the
/// encoder's arithmetic, a `const fn` for the tables below. Monotone in
/// `p` (each operation is), which the threshold table relies on.
#[inline(always)]
pub(crate) const fn nearest_in(p: f32, m: u32, lo: f32, hi: f32) -> u32 {
    let mf = m as f32;
    let x = if p.is_nan() {
        mf
    } else if p < 0.5 {
        let t = (p - lo) / (0.5 - lo) * mf;
        if t > 0.0 { t } else { 0.0 }
    } else {
        let t = mf + (p - 0.5) / (hi - 0.5) * mf;
        if t < 2.0 * mf { t } else { 2.0 * mf }
    };
    // In [0, 2M]: the cast is exact after rounding half up.
    let k = (x + 0.5) as u32;
    if k > 2 * m { 2 * m } else { k }
}

/// Rounding toward the evidence: the nearest code `k` moved one step
/// toward `p` when it is the old code although `p != was`.
#[inline(always)]
pub(crate) const fn toward(k: u32, old: u32, p: f32, was: f32, m: u32) -> u32 {
    if k == old && p != was {
        if p > was && k < 2 * m {
            k + 1
        } else if p < was && k > 0 {
            k - 1
        } else {
            k
        }
    } else {
        k
    }
}

/// A probability in two bytes (see the module docs): 32,767 codes on each
/// side of 0.5, a step of about `1.5e-5`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct P16(pub u16);

/// A probability in one byte (see the module docs): 127 codes on each side
/// of 0.5, a step of about `0.0039`; code 255 reads as the upper bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct P8(pub u8);

impl Cell for P16 {
    const BYTES: usize = 2;
    const UNKNOWN: Self = P16(32_767);
    const ZERO: Self = P16(0);

    #[inline(always)]
    fn read(self, clamp: &Clamp) -> f32 {
        decode(u32::from(self.0), 32_767, clamp)
    }

    #[inline(always)]
    fn write(p: f32, old: Self, was: f32, clamp: &Clamp) -> Self {
        let k = encode(p, u32::from(old.0), was, 32_767, clamp);
        P16(u16::try_from(k).unwrap_or(u16::MAX))
    }

    #[inline(always)]
    fn represents(clamp: &Clamp) -> bool {
        holds(32_767, clamp)
    }

    #[inline(always)]
    fn on_lower(self, _clamp: &Clamp) -> bool {
        self.0 == 0
    }

    #[inline(always)]
    fn on_upper(self, _clamp: &Clamp) -> bool {
        self.0 == 2 * 32_767
    }
}

impl Cell for P8 {
    const BYTES: usize = 1;
    const UNKNOWN: Self = P8(127);
    const ZERO: Self = P8(0);

    #[inline(always)]
    fn read(self, clamp: &Clamp) -> f32 {
        if P8_TABLES && is_paper(clamp) {
            return paper8::decode(self.0);
        }
        decode(u32::from(self.0), 127, clamp)
    }

    #[inline(always)]
    fn write(p: f32, old: Self, was: f32, clamp: &Clamp) -> Self {
        if P8_TABLES
            && is_paper(clamp)
            && let Some(k) = paper8::encode(p, old.0, was)
        {
            return P8(k);
        }
        let k = encode(p, u32::from(old.0), was, 127, clamp);
        P8(u8::try_from(k).unwrap_or(u8::MAX))
    }

    #[inline(always)]
    fn represents(clamp: &Clamp) -> bool {
        holds(127, clamp)
    }

    #[inline(always)]
    fn fused_evidence(self, reading: f32, clamp: &Clamp) -> Self {
        // With `p8-quantised`, on every target (it changes the maps' bits,
        // so hosts and microcontrollers must agree): the quantised
        // evidence's table (`evidence_tables`).
        #[cfg(feature = "p8-quantised")]
        if is_paper(clamp) {
            return P8(crate::evidence_tables::fuse(self.0, reading));
        }
        let was = self.read(clamp);
        Self::write(clamp.fuse_evidence(was, reading), self, was, clamp)
    }

    #[inline(always)]
    fn on_lower(self, _clamp: &Clamp) -> bool {
        self.0 == 0
    }

    #[inline(always)]
    fn on_upper(self, _clamp: &Clamp) -> bool {
        self.0 == 2 * 127
    }
}

/// Whether [`P8`] cells under the paper's clamp read and write through
/// the tables of [`paper8`]: with the `p8-tables` feature, on cores without
/// an FPU ([`crate::bayes::SOFT_FLOAT`]), where the decode's division and
/// the encode's division, multiplication and comparisons are soft-float
/// calls. The same bits either way (tested): only the work and the flash
/// differ. Measured with the firmware under QEMU (`.ci/firmware`'s
/// `m0-64-p8` and `rv-64-p8` runs, 64 × 64 maps of `P8`): the script's
/// first five rig cycles on a fresh map 491,212 → 366,937 instructions
/// each on average on the Cortex-M0, 293,442 → 223,154 on RISC-V; the 38
/// rig cycles on the script's map 339,588 → 296,677 and 197,377 →
/// 173,340; the stack of a rig cycle 660 → 668 and 500 → 516 bytes; flash
/// of update + rig + merge (the footprint firmware) 12,084 → 14,476 bytes
/// on the M0 (the tables' 2,048 and 344 of code), over its 12,288-byte
/// goal, hence a feature (RISC-V 14,972 → 17,532).
const P8_TABLES: bool = crate::bayes::SOFT_FLOAT && cfg!(feature = "p8-tables");

/// Whether `clamp` is [`Clamp::PAPER`], on the bits: two integer
/// comparisons.
#[inline(always)]
fn is_paper(clamp: &Clamp) -> bool {
    clamp.lower().to_bits() == PAPER_LOWER.to_bits()
        && clamp.upper().to_bits() == PAPER_UPPER.to_bits()
}

/// [`P8`] under the paper's clamp by table, bit for bit what the formulas
/// give: a decode is one load from [`paper8::DECODE`] (256 `f32`, 1,024
/// bytes of flash), an encode a binary search of eight integer comparisons
/// in [`paper8::THRESHOLDS`] (256 `u32`, 1,024 bytes), both built at
/// compile time from the formulas' own arithmetic (`decode_in`,
/// `nearest_in`). In place of a decode's conversion, division,
/// multiplication and addition and an encode's subtraction, division,
/// multiplication, addition, conversion and comparisons, which on a
/// Cortex-M0 are soft-float calls.
pub(crate) mod paper8 {
    use super::{decode_in, nearest_in};
    use crate::bayes::{PAPER_LOWER, PAPER_UPPER};

    /// `DECODE[k]`: the value code `k` reads as (code 255 as the upper
    /// bound, as the formula has it).
    pub(crate) const DECODE: [f32; 256] = {
        let mut t = [0.0f32; 256];
        let mut k = 0;
        while k < 256 {
            t[k] = decode_in(k as u32, 127, PAPER_LOWER, PAPER_UPPER);
            k += 1;
        }
        t
    };

    /// `THRESHOLDS[k]`, `1 <= k <= 254`: the bits of the least `f32` in
    /// the clamp whose nearest code is at least `k` (positive floats order
    /// as their bits, and the nearest code is monotone in `p`). `[0]` is 0
    /// and `[255]` `u32::MAX`, so that a search over eight halvings stays
    /// in the table and ends on a code of `0..=254`.
    pub(crate) const THRESHOLDS: [u32; 256] = {
        let (lo, hi) = (PAPER_LOWER.to_bits(), PAPER_UPPER.to_bits());
        let mut t = [0u32; 256];
        let mut k = 1;
        while k < 255 {
            // The least bits b in [lo, hi] with nearest(b) >= k: nearest(lo)
            // is 0 and nearest(hi) is 254.
            let (mut a, mut b) = (lo, hi);
            while a < b {
                let mid = a + (b - a) / 2;
                if nearest_in(f32::from_bits(mid), 127, PAPER_LOWER, PAPER_UPPER) >= k as u32 {
                    b = mid;
                } else {
                    a = mid + 1;
                }
            }
            t[k] = a;
            k += 1;
        }
        t[255] = u32::MAX;
        t
    };

    /// The value code `k` reads as.
    #[inline(always)]
    pub(crate) fn decode(k: u8) -> f32 {
        DECODE[usize::from(k)]
    }

    /// `encode(p, old, was)` of the formulas for a `p` in the clamp, by
    /// table; `None` for a `p` outside it (NaN, negative, beyond a bound),
    /// which the formula handles. `was` is `old`'s value, so in the clamp
    /// too: both compare as their bits.
    #[inline(always)]
    pub(crate) fn encode(p: f32, old: u8, was: f32) -> Option<u8> {
        let b = p.to_bits();
        if !(PAPER_LOWER.to_bits()..=PAPER_UPPER.to_bits()).contains(&b) {
            return None;
        }
        let mut k = 0usize;
        let mut step = 128;
        while step > 0 {
            // k + step <= 255: the table's last index.
            if THRESHOLDS[(k + step) & 255] <= b {
                k += step;
            }
            step /= 2;
        }
        // k <= 254, as THRESHOLDS[255] is above every bit pattern in the
        // clamp.
        let k = k as u8;
        let (w, o) = (was.to_bits(), old);
        Some(if k == o && b != w {
            if b > w && k < 254 {
                k + 1
            } else if b < w && k > 0 {
                k - 1
            } else {
                k
            }
        } else {
            k
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The P8 tables give the formulas' bits: every code's value, and the
    /// code of every 427th `f32` in the paper's clamp (390,000 values; every
    /// one of its 167 million with `CPM_EXHAUSTIVE=1`), of each threshold
    /// and its neighbours, for several old codes.
    #[test]
    fn paper8_tables_match_the_formulas() {
        let c = Clamp::PAPER;
        for k in 0..=255u8 {
            assert_eq!(
                paper8::decode(k).to_bits(),
                decode(u32::from(k), 127, &c).to_bits(),
                "{k}"
            );
        }
        let check = |p: f32| {
            for old in [0u8, 1, 126, 127, 128, 253, 254, 255] {
                let was = decode(u32::from(old), 127, &c);
                let want = encode(p, u32::from(old), was, 127, &c);
                assert_eq!(
                    paper8::encode(p, old, was).map(u32::from),
                    Some(want),
                    "{p:e} {old}"
                );
            }
            // And the code itself (old is the code: the step rule).
            let k = nearest_in(p, 127, c.lower(), c.upper());
            let old = k as u8;
            let was = decode(k, 127, &c);
            assert_eq!(
                paper8::encode(p, old, was).map(u32::from),
                Some(encode(p, k, was, 127, &c)),
                "{p:e}"
            );
        };
        let (lo, hi) = (c.lower().to_bits(), c.upper().to_bits());
        extern crate std;
        let stride = if std::env::var_os("CPM_EXHAUSTIVE").is_some() {
            1
        } else {
            427
        };
        let mut b = lo;
        while b <= hi {
            check(f32::from_bits(b));
            b += stride;
        }
        for &t in &paper8::THRESHOLDS[1..255] {
            for d in 0..4 {
                check(f32::from_bits((t - d).max(lo)));
                check(f32::from_bits((t + d).min(hi)));
            }
        }
        for k in 0..=255u8 {
            check(paper8::decode(k));
        }
        check(c.lower());
        check(c.upper());
        check(0.5);
        // Outside the clamp the formula decides.
        for p in [f32::NAN, -0.0, 0.0, -1.0, 2.0, 1.0, 5e-7] {
            assert_eq!(paper8::encode(p, 3, paper8::decode(3)), None, "{p}");
        }
        // The thresholds ascend (the search needs it).
        assert!(paper8::THRESHOLDS.windows(2).all(|w| w[0] <= w[1]));
    }

    fn codes<C: Cell>(n: u32, make: impl Fn(u32) -> C) {
        let c = Clamp::PAPER;
        let mut prev = -1.0f32;
        for k in 0..n {
            let cell = make(k);
            let p = cell.read(&c);
            assert!(p > prev, "monotone at {k}");
            assert!((c.lower()..=c.upper()).contains(&p));
            // Decode then encode is the identity.
            assert_eq!(C::write(p, C::UNKNOWN, 0.5, &c), cell, "code {k}");
            prev = p;
        }
        assert_eq!(make(0).read(&c), c.lower());
        assert_eq!(make(n - 1).read(&c), c.upper());
        assert_eq!(C::UNKNOWN.read(&c), 0.5);
    }

    #[test]
    fn codes_round_trip_and_cover_the_clamp() {
        codes(255, |k| P8(k as u8));
        codes(65_535, |k| P16(k as u16));
        assert_eq!(P8(255).read(&Clamp::PAPER), Clamp::PAPER.upper());
        // The spare top codes read as the upper bound but are not on it:
        // an update writes the bound's own code into them.
        let c = Clamp::PAPER;
        assert!(!P8(255).stays_on_bound(0.9, &c) && P8(254).stays_on_bound(0.9, &c));
        assert!(!P16(65_535).stays_on_bound(0.9, &c) && P16(65_534).stays_on_bound(0.9, &c));
        assert!(P8(0).stays_on_bound(0.1, &c) && !P8(0).stays_on_bound(0.9, &c));
        // f32: only the bounds' own bits, not values read as them.
        for v in [0.0f32, -1.0, 2.0, f32::NAN, 0.5, 0.25] {
            assert!(
                !v.stays_on_bound(0.1, &c) && !v.stays_on_bound(0.9, &c),
                "{v}"
            );
        }
        assert!(c.lower().stays_on_bound(0.1, &c) && c.upper().stays_on_bound(0.9, &c));
    }

    /// Weak evidence is never dropped: repeated weak free readings walk a
    /// P8 cell all the way down, where nearest rounding would leave it.
    #[test]
    fn weak_evidence_moves_the_code() {
        let c = Clamp::PAPER;
        let mut cell = P8::UNKNOWN;
        let q = 0.499; // far below one code step per reading
        for _ in 0..127 {
            let was = cell.read(&c);
            let p = c.fuse(was, q);
            cell = P8::write(p, cell, was, &c);
        }
        assert_eq!(cell, P8(0));
        // No evidence never moves it.
        let was = P8(200).read(&c);
        assert_eq!(P8::write(c.fuse(was, 0.5), P8(200), was, &c), P8(200));
        // Nearest rounding alone would have dropped the first reading.
        let p = c.fuse(0.5, q);
        let nearest = ((p - c.lower()) / (0.5 - c.lower()) * 127.0 + 0.5) as u8;
        assert_eq!(nearest, 127);
    }

    /// The representable clamps: every code round-trips at the limit, and
    /// the limit is where round trips start to fail for `P16`.
    #[test]
    fn clamps_at_the_limit_round_trip() {
        fn trips<C: Cell>(n: u32, make: impl Fn(u32) -> C, c: &Clamp) -> bool {
            let mut prev = -1.0f32;
            (0..n).all(|k| {
                let cell = make(k);
                let p = cell.read(c);
                let ok = p > prev && C::write(p, C::UNKNOWN, 0.5, c) == cell;
                prev = p;
                ok
            })
        }
        for (m, n) in [(127u32, 255u32), (32_767, 65_535)] {
            let min = m as f32 * f32::EPSILON;
            let (below, above) = limits(m);
            assert_eq!(below, (0.5 - min).to_bits());
            assert_eq!(above, (0.5 + min).to_bits());
            assert_eq!(f64::from(f32::from_bits(below)), 0.5 - f64::from(min));
            assert_eq!(f64::from(f32::from_bits(above)), 0.5 + f64::from(min));
            // At the limit and a few f32 steps beyond it, on both sides.
            for k in 0..8u32 {
                let lo = f32::from_bits((0.5 - min).to_bits() - k);
                let hi = f32::from_bits((0.5 + min).to_bits() + k);
                let c = Clamp::new(lo, hi).unwrap();
                assert!(holds(m, &c), "{m} {lo} {hi}");
                if m == 127 {
                    assert!(trips(n, |k| P8(k as u8), &c), "P8 {lo} {hi}");
                } else {
                    assert!(trips(n, |k| P16(k as u16), &c), "P16 {lo} {hi}");
                }
            }
            let narrow = Clamp::new(0.5 - min / 2.0, 0.5 + min).unwrap();
            assert!(!holds(m, &narrow));
        }
        // Where P16 round trips fail, P16 does not claim the clamp.
        let c = Clamp::new(0.499, 0.501).unwrap();
        assert!(!trips(65_535, |k| P16(k as u16), &c));
        assert!(!P16::represents(&c) && P8::represents(&c) && f32::represents(&c));
        assert!(P16::represents(&Clamp::PAPER) && P8::represents(&Clamp::PAPER));
    }

    /// A cell stored on a bound that the reading pushes against is left
    /// alone, which is what Eq. 5 and the clamp would store; a cell stored
    /// out of range is still written onto the bound.
    #[test]
    fn fuse_evidence_at_the_bounds() {
        let c = Clamp::PAPER;
        for (start, q, want) in [
            (c.lower(), 0.1, c.lower()),
            (c.upper(), 0.9, c.upper()),
            (0.0, 0.1, c.lower()),
            (-3.0, 0.0, c.lower()),
            (7.0, 1.0, c.upper()),
            (c.lower(), 0.9, c.fuse(c.lower(), 0.9)),
            (c.upper(), 0.1, c.fuse(c.upper(), 0.1)),
        ] {
            let mut cell = start;
            fuse_evidence(&mut cell, q, &c);
            assert_eq!(cell.to_bits(), want.to_bits(), "{start} {q}");
        }
        for (start, q, want) in [
            (P8(255), 0.9, P8(254)),
            (P8(254), 0.9, P8(254)),
            (P8(0), 0.2, P8(0)),
        ] {
            let mut cell = start;
            fuse_evidence(&mut cell, q, &c);
            assert_eq!(cell, want, "{start:?} {q}");
        }
        // Where `stays_on_bound` says so, the full step (`fuse_into`)
        // stores the cell as it was; and the update's step, which skips
        // those cells on a microcontroller, stores what the full step does
        // (on the host it does not skip: this checks the property the skip
        // relies on, on every target).
        fn agree<C: Cell>(cell: C, q: f32, c: &Clamp) {
            let mut full = cell;
            fuse_into(&mut full, q, c);
            if cell.stays_on_bound(q, c) {
                assert_eq!(full, cell, "{cell:?} {q}");
            }
            let mut step = cell;
            fuse_evidence(&mut step, q, c);
            // The skip stores what the unskipped step stores, on every
            // build; the unskipped step is the full step's formula except
            // for `P8` under `p8-quantised`, where it is the table of the
            // quantised evidence (tested against the formula for each
            // level's representative in `evidence_tables`).
            if cell.stays_on_bound(q, c) {
                assert_eq!(step, cell, "{cell:?} {q}");
            }
            let mut unskipped = cell;
            fuse_evidence_unskipped(&mut unskipped, q, c);
            assert_eq!(step, unskipped, "{cell:?} {q}");
            if C::BYTES != 1 || !cfg!(feature = "p8-quantised") {
                assert_eq!(step, full, "{cell:?} {q}");
            }
        }
        let mut on_bound = 0;
        for q in [0.0f32, 0.2, 0.4999, 0.5001, 0.8, 1.0] {
            for code in [0u8, 1, 127, 253, 254, 255] {
                agree(P8(code), q, &c);
                on_bound += usize::from(P8(code).stays_on_bound(q, &c));
            }
            for code in [0u16, 1, 32_767, 65_533, 65_534, 65_535] {
                agree(P16(code), q, &c);
            }
            for v in [c.lower(), c.upper(), 0.0, 2.0, 0.3, 0.5] {
                agree(v, q, &c);
            }
        }
        assert_eq!(
            on_bound, 6,
            "three readings on each side reach a bound code"
        );
    }

    #[test]
    fn nan_and_out_of_range_encode_safely() {
        let c = Clamp::PAPER;
        assert_eq!(P8::write(f32::NAN, P8(3), f32::NAN, &c), P8(127));
        assert_eq!(P8::write(7.0, P8(3), 0.1, &c), P8(254));
        assert_eq!(P8::write(-7.0, P8(3), 0.1, &c), P8(0));
    }
}
