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
//! with `M = 127` for [`P8`] (a step of `0.5/127 ≈ 0.0039`) and `M = 32767`
//! for [`P16`] (`1.5e-5`). The update computes Eq. 5 in f32 on the decoded
//! value and stores the nearest code. **Rounding toward the evidence**: a
//! reading whose result rounds back to the cell's old code while moving the
//! probability moves the code one step toward the result instead, so weak
//! evidence is never dropped (a stream of weak free readings walks a cell
//! down one code per reading rather than leaving it where it was forever).
//! The cost is that a very weak reading counts as at least one step; the
//! accuracy this costs on the paper's experiment and on real logs is
//! measured in the README. All-zero bytes are code 0; grids of compact cells
//! are made unknown by [`Grid::place`](crate::Grid::place) or
//! [`GridViewMut::clear`](crate::GridViewMut::clear) like f32 grids.
//!
//! Costs: a decode is a multiply-add, an encode a multiply-add and a
//! rounding; both per visited cell of an update.

use crate::Clamp;
use crate::bayes::pushes_past;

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
}

impl Cell for f32 {
    const BYTES: usize = 4;
    const UNKNOWN: Self = 0.5;
    const ZERO: Self = 0.0;

    #[inline(always)]
    fn read(self, clamp: &Clamp) -> f32 {
        clamp.held(self)
    }

    #[inline(always)]
    fn write(p: f32, _old: Self, _was: f32, _clamp: &Clamp) -> Self {
        p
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
    let was = cell.read(clamp);
    *cell = C::write(clamp.fuse_evidence(was, q), *cell, was, clamp);
}

/// Shared quantizer of the compact cells: `M` codes on each side of 0.5.
#[inline(always)]
fn decode(k: u32, m: u32, clamp: &Clamp) -> f32 {
    let (lo, hi) = (clamp.lower(), clamp.upper());
    if k == m {
        0.5
    } else if k < m {
        lo + (0.5 - lo) * (k as f32 / m as f32)
    } else {
        let k = if k > 2 * m { 2 * m } else { k };
        0.5 + (hi - 0.5) * ((k - m) as f32 / m as f32)
    }
}

/// The nearest code of `p` (NaN as 0.5), moved one step toward `p` when it
/// would stay `old` although `p != was`.
#[inline(always)]
fn encode(p: f32, old: u32, was: f32, m: u32, clamp: &Clamp) -> u32 {
    let (lo, hi) = (clamp.lower(), clamp.upper());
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
    let k = if k > 2 * m { 2 * m } else { k };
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
        decode(u32::from(self.0), 127, clamp)
    }

    #[inline(always)]
    fn write(p: f32, old: Self, was: f32, clamp: &Clamp) -> Self {
        let k = encode(p, u32::from(old.0), was, 127, clamp);
        P8(u8::try_from(k).unwrap_or(u8::MAX))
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

#[cfg(test)]
mod tests {
    use super::*;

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
            assert_eq!(step, full, "{cell:?} {q}");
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
