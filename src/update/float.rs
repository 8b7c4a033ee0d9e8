//! The scan's float comparisons and floors, as integer arithmetic on the
//! bits on cores without an FPU ([`SOFT_FLOAT`]), where each `f32`
//! comparison or conversion is otherwise a library call, and its 32 × 32 →
//! 64-bit products on ARMv6-M. The results are those of the `f32` (and
//! `i64`) operations, NaN, infinities and signed zeros included; the tests
//! compare both over every class of value.

use crate::bayes::SOFT_FLOAT;

/// Whether `x` is NaN, from its bits.
#[inline(always)]
fn nan(x: u32) -> bool {
    x & 0x7fff_ffff > 0x7f80_0000
}

/// The bits of a non-NaN `x` as an `i32` in the order of the values, with
/// `−0` and `+0` both 0.
#[inline(always)]
fn key(x: u32) -> i32 {
    let b = x as i32;
    let m = b >> 31;
    (b ^ (m & 0x7fff_ffff)).wrapping_sub(m)
}

/// `a > b` on the bits: false if either is NaN, else by the order keys.
#[inline(always)]
fn gt_bits(a: u32, b: u32) -> bool {
    !nan(a) & !nan(b) & (key(a) > key(b))
}

/// `a <= b` on the bits, likewise.
#[inline(always)]
fn le_bits(a: u32, b: u32) -> bool {
    !nan(a) & !nan(b) & (key(a) <= key(b))
}

/// `a > b`.
#[inline(always)]
pub(super) fn gt(a: f32, b: f32) -> bool {
    if SOFT_FLOAT {
        gt_bits(a.to_bits(), b.to_bits())
    } else {
        a > b
    }
}

/// `a <= b`.
#[inline(always)]
pub(super) fn le(a: f32, b: f32) -> bool {
    if SOFT_FLOAT {
        le_bits(a.to_bits(), b.to_bits())
    } else {
        a <= b
    }
}

/// `min(a, b)` as `if a < b { a } else { b }`: a single `minss` on x86
/// (`f32::min` costs five instructions there); NaN handling is not needed
/// here (the scan's inputs are validated), but it is the same on every core.
#[inline(always)]
pub(super) fn fmin(a: f32, b: f32) -> f32 {
    if gt(b, a) { a } else { b }
}

/// `max(a, b)` as `if a > b { a } else { b }`.
#[inline(always)]
pub(super) fn fmax(a: f32, b: f32) -> f32 {
    if gt(a, b) { a } else { b }
}

/// `floor(f)` as an integer, clamped into `[lo, hi]` (NaN becomes `lo`);
/// `|lo|` and `|hi|` below 2^24, so that they are exact in `f32`. With an
/// FPU: clamp in `f32` (so that the cast is exact), truncate, correct.
/// Without one: from the exponent and mantissa directly, a few integer
/// instructions instead of five calls.
#[inline(always)]
pub(super) fn floor_index(f: f32, lo: i32, hi: i32) -> i32 {
    if SOFT_FLOAT {
        floor_bits(f.to_bits(), lo, hi)
    } else {
        floor_f32(f, lo, hi)
    }
}

/// [`floor_index`] in `f32`: clamp (so that the value is exact as an
/// integer's neighbour and not NaN), round to an integer, correct. On x86
/// ([`ROUND_BY_ADDING`]) by [`round_by_adding`], elsewhere by the cast.
#[inline(always)]
fn floor_f32(f: f32, lo: i32, hi: i32) -> i32 {
    let f = if f > lo as f32 { f } else { lo as f32 };
    let f = if f < hi as f32 { f } else { hi as f32 };
    let t = if ROUND_BY_ADDING {
        round_by_adding(f)
    } else {
        f as i32
    };
    if (t as f32) > f { t - 1 } else { t }
}

/// Whether [`floor_f32`] rounds by [`round_by_adding`] instead of the
/// cast: on x86, where `f as i32` is `cvttss2si` plus five instructions
/// for its saturation (NaN to 0, overflow to the limits), which the clamp
/// before it has made moot, and the sum is three (`cvtss2sd`, `addsd`,
/// `movq`). Each line's run bounds take two floors: x86 `rig_cycles`
/// 39,808 → 38,805 instructions per cycle, `moving5` 105,404 → 103,862
/// and `rolling10` 41,363 → 41,229, whose two floors LLVM had already
/// computed together in vector registers (`scripts/icount cpm --cases
/// rig_cycles,moving5,rolling10`). Not on Arm or RISC-V, whose
/// conversions saturate in the instruction itself.
const ROUND_BY_ADDING: bool = cfg!(any(target_arch = "x86_64", target_arch = "x86"));

/// `f` rounded to the nearest integer (ties to even), for `|f| < 2^31`:
/// `f` is exact in `f64`, where adding `1.5·2^52` leaves a sum whose unit
/// in the last place is 1, so the sum is rounded to an integer, and its
/// low 32 bits are that integer in two's complement. The floor then
/// differs from it by at most 1, which [`floor_f32`] corrects.
#[inline(always)]
fn round_by_adding(f: f32) -> i32 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0; // 1.5·2^52
    (f64::from(f) + SHIFTER).to_bits() as u32 as i32
}

/// [`floor_index`] on the bits of `f`. Out of line: one copy for the six
/// uses (inlined, they cost the Cortex-M0 about 700 bytes of flash).
#[inline(never)]
fn floor_bits(b: u32, lo: i32, hi: i32) -> i32 {
    let neg = (b as i32) < 0;
    let exp = (b >> 23) & 0xff;
    let v = if nan(b) {
        lo
    } else if exp >= 127 + 30 {
        // |f| >= 2^30 (or infinite): beyond either bound.
        if neg { i32::MIN } else { i32::MAX }
    } else if exp < 127 {
        // |f| < 1: floor is 0, or −1 for a negative non-zero value.
        if neg && b & 0x7fff_ffff != 0 { -1 } else { 0 }
    } else {
        let e = exp - 127; // 0..=29
        let m = (b & 0x7f_ffff) | 0x80_0000;
        let (whole, frac) = if e >= 23 {
            (m << (e - 23), 0)
        } else {
            (m >> (23 - e), m & ((1 << (23 - e)) - 1))
        };
        // whole < 2^30.
        let whole = whole as i32;
        if neg {
            -whole - i32::from(frac != 0)
        } else {
            whole
        }
    };
    // As the f32 version: max with lo first, then min with hi.
    v.max(lo).min(hi)
}

/// `a · b` exactly, as `i64`: on an ARMv6-M core (Cortex-M0/M0+/M1), which
/// has no 32 × 32 → 64-bit multiply, from four 16 × 16-bit products
/// instead of a call to the 64 × 64-bit library routine; elsewhere the
/// plain product (one instruction, or `mul` and `mulh` on RISC-V). ARMv6-M
/// is recognised as the Arm profile without 32-bit atomics (Rust has no
/// `cfg` for Arm architecture versions).
#[inline(always)]
pub(super) fn wide_mul(a: i32, b: i32) -> i64 {
    if cfg!(all(target_arch = "arm", not(target_has_atomic = "32"))) {
        wide_mul_halves(a, b)
    } else {
        i64::from(a) * i64::from(b)
    }
}

/// [`wide_mul`] from 16-bit halves of the magnitudes. Out of line: one
/// copy for the update's ten uses (inlined, 400 bytes of a Cortex-M0's
/// flash).
#[inline(never)]
fn wide_mul_halves(a: i32, b: i32) -> i64 {
    let (x, y) = (a.unsigned_abs(), b.unsigned_abs());
    let (x0, x1) = (x & 0xffff, x >> 16);
    let (y0, y1) = (y & 0xffff, y >> 16);
    // x1, y1 <= 2^15: the middle sum stays below 2^32.
    let mid = u64::from(x0 * y1 + x1 * y0);
    let p = (u64::from(x1 * y1) << 32) + (mid << 16) + u64::from(x0 * y0);
    if (a ^ b) < 0 {
        (p as i64).wrapping_neg()
    } else {
        p as i64
    }
}

/// [`crate::pattern::Table::fixed_point`] of `x` for a table of scale
/// `scale` (metres to fixed-point units: the product rounded half away
/// from zero, saturated at `±2^29`, NaN at `−2^29`), bit for bit, for the
/// scan's set-up: on a core without an FPU ([`SOFT_FLOAT`]) the rounding
/// from the product's bits ([`half_away_bits`]) instead of five soft-float
/// comparisons, an addition and a conversion (about 300 instructions a
/// call on the Cortex-M0, six calls a reading); elsewhere the table's.
#[inline(always)]
pub(super) fn fixed_point(table: &crate::pattern::Table<'_>, x: f32) -> i32 {
    if SOFT_FLOAT {
        half_away_bits(crate::bayes::mul(x, table.scale).to_bits())
    } else {
        table.fixed_point(x)
    }
}

/// The table's rounding of a product `y` (its bits): `y` clamped into
/// `[−2^29, 2^29]` (NaN to `−2^29`), then `(y ± 0.5) as i32` with the
/// `f32` addition's round to nearest even, from the exponent and
/// mantissa. Out of line: one copy for the six calls.
#[inline(never)]
fn half_away_bits(b: u32) -> i32 {
    const LIMIT: i32 = 1 << 29;
    let a = b & 0x7fff_ffff;
    if a > 0x7f80_0000 {
        return -LIMIT;
    }
    // 2^29 and beyond (infinities too) saturate: 2^29 ± 0.5 rounds back.
    if a >= 0x4e00_0000 {
        return if b >> 31 != 0 { -LIMIT } else { LIMIT };
    }
    let e = (a >> 23) as i32;
    let m = (a & 0x7f_ffff) | 0x80_0000;
    // |y| = m·2^q.
    let q = e - 150;
    let n = if e == 0 || q < -26 {
        // |y| < 2^-2 (or zero, or subnormal): |y| + 0.5 rounds below 1.
        0
    } else if q >= 0 {
        // An integer of at least 2^23: + 0.5 is a tie to even (ulp 1) or
        // rounds back (ulp 2 and more).
        let a = m << q;
        if q == 0 { a + (a & 1) } else { a }
    } else {
        // |y| + 0.5 = t·2^q exactly, t = m + 2^(−1−q) < 2^26, rounded to
        // 24 significant bits (to nearest, ties to even), then floored.
        let t = m + (1 << (-1 - q));
        let shift = if t >= 1 << 25 {
            2
        } else if t >= 1 << 24 {
            1
        } else {
            0
        };
        let t = if shift == 0 {
            t
        } else {
            let (kept, rest, half) = (t >> shift, t & ((1 << shift) - 1), 1 << (shift - 1));
            let up = rest > half || (rest == half && kept & 1 == 1);
            (kept + u32::from(up)) << shift
        };
        t >> -q
    };
    // n <= 2^29: exact. `y < 0` (not −0) takes −0.5.
    let n = n as i32;
    if b >> 31 != 0 && a != 0 { -n } else { n }
}

/// `ceil(f)` as an integer, clamped like [`floor_index`] but with NaN
/// becoming `hi`, so that a NaN range `ceil_index..=floor_index` is empty.
#[inline(always)]
pub(super) fn ceil_index(f: f32, lo: i32, hi: i32) -> i32 {
    -floor_index(-f, -hi, -lo)
}

#[cfg(test)]
mod tests {
    use super::super::bounds::tests::stream;
    use super::*;

    /// Values of every class: zeros, subnormals, small and large normals,
    /// integers and half-integers, the limits, infinities, NaNs.
    fn values() -> impl Iterator<Item = f32> {
        let special = [
            0.0f32,
            -0.0,
            f32::from_bits(1),
            -f32::from_bits(1),
            f32::MIN_POSITIVE,
            0.5,
            -0.5,
            0.999_999_94,
            1.0,
            -1.0,
            1.5,
            -1.5,
            2.0,
            -2.0,
            3.0,
            -3.0,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            16_777_215.0,
            -16_777_217.0,
            1.0e7,
            -1.0e7,
            1_073_741_824.0,
            -1_073_741_824.0,
            1.0e20,
            -1.0e20,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            f32::from_bits(0x7fc0_0001),
        ];
        let random = stream(0x2545_f491_4f6c_dd1d)
            .take(200_000)
            .enumerate()
            .map(|(k, s)| {
                let bits = (s >> 32) as u32;
                if k % 2 == 0 {
                    f32::from_bits(bits)
                } else {
                    // Mostly the magnitudes a scan sees: ±2^24 cells.
                    (bits as i32 as f32) / 256.0
                }
            });
        special.into_iter().chain(random)
    }

    #[test]
    fn comparisons_are_the_f32_ones() {
        let vals: [f32; 64] = {
            let mut v = values();
            core::array::from_fn(|_| v.next().unwrap_or(0.0))
        };
        let check = |a: f32, b: f32| {
            let (x, y) = (a.to_bits(), b.to_bits());
            assert_eq!(gt_bits(x, y), a > b, "{a} > {b}");
            assert_eq!(le_bits(x, y), a <= b, "{a} <= {b}");
        };
        for &a in &vals {
            for &b in &vals {
                check(a, b);
            }
        }
        let mut prev = 0.0f32;
        for a in values() {
            check(a, prev);
            check(prev, a);
            check(a, 0.0);
            check(a, -0.0);
            prev = a;
        }
    }

    #[test]
    fn wide_products_are_exact() {
        let edge = [
            0,
            1,
            -1,
            65_535,
            65_536,
            -65_536,
            i32::MAX,
            i32::MIN,
            i32::MIN + 1,
            1 << 29,
        ];
        for &a in &edge {
            for &b in &edge {
                assert_eq!(
                    wide_mul_halves(a, b),
                    i64::from(a) * i64::from(b),
                    "{a} * {b}"
                );
            }
        }
        for s in stream(0x9e37_79b9_7f4a_7c15).take(1_000_000) {
            let (a, b) = ((s >> 32) as i32, s as i32);
            assert_eq!(
                wide_mul_halves(a, b),
                i64::from(a) * i64::from(b),
                "{a} * {b}"
            );
            assert_eq!(wide_mul(a, b), i64::from(a) * i64::from(b));
        }
    }

    /// The table's fixed-point rounding, as `pattern::to_fixed_point`
    /// writes it in `f32`.
    fn half_away_f32(y: f32) -> i32 {
        const L: f32 = 536_870_912.0;
        let y = if y > -L { y } else { -L };
        let y = if y < L { y } else { L };
        (y + if y < 0.0 { -0.5 } else { 0.5 }) as i32
    }

    #[test]
    fn fixed_point_rounding_is_the_f32_one() {
        let check = |y: f32| {
            assert_eq!(
                half_away_bits(y.to_bits()),
                half_away_f32(y),
                "{y:e} ({:#x})",
                y.to_bits()
            );
        };
        for y in values() {
            check(y);
            check(y * 1e-3);
            check(y * 64.0);
        }
        // Every half-integer and its neighbours up to 2^25, every binade's
        // edges, and values next to k ± 0.5.
        for k in 0..(1u32 << 25) {
            if k % 7 == 0 || !((1 << 12)..=(1 << 25) - (1 << 12)).contains(&k) {
                let h = k as f32 + 0.5;
                for d in [-2i32, -1, 0, 1, 2] {
                    let v = f32::from_bits((h.to_bits() as i32 + d) as u32);
                    check(v);
                    check(-v);
                }
            }
        }
        for e in 0..255u32 {
            for m in [
                0u32, 1, 2, 0x3f_ffff, 0x40_0000, 0x40_0001, 0x7f_fffe, 0x7f_ffff,
            ] {
                let v = f32::from_bits((e << 23) | m);
                check(v);
                check(-v);
            }
        }
    }

    /// [`fixed_point`] is the table's, on a real pattern's table.
    #[test]
    fn fixed_points_are_the_tables() {
        extern crate std;
        use crate::{FieldOfView, Pattern, pattern::AsPattern};
        let p: std::boxed::Box<Pattern<8000>> =
            std::boxed::Box::new(Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1).unwrap());
        let pr = p.pattern_ref();
        let t = pr.table();
        for x in values() {
            assert_eq!(
                half_away_bits(crate::bayes::mul(x, t.scale).to_bits()),
                t.fixed_point(x),
                "{x:e}"
            );
        }
    }

    /// The floor as the cast and its correction write it, whatever
    /// [`ROUND_BY_ADDING`] says: the reference of [`floor_f32`].
    fn floor_cast(f: f32, lo: i32, hi: i32) -> i32 {
        let f = if f > lo as f32 { f } else { lo as f32 };
        let f = if f < hi as f32 { f } else { hi as f32 };
        let t = f as i32;
        if (t as f32) > f { t - 1 } else { t }
    }

    #[test]
    fn rounding_by_adding_is_the_cast() {
        for f in values() {
            for (lo, hi) in [(-16_777_216, 16_777_216), (-5, 5), (7, 5)] {
                let f = f.clamp(-16_777_216.0, 16_777_216.0);
                assert_eq!(floor_f32(f, lo, hi), floor_cast(f, lo, hi), "{f}");
                assert_eq!(floor_f32(-f, -hi, -lo), floor_cast(-f, -hi, -lo), "{f}");
            }
            let g = f.clamp(-2.0e9, 2.0e9);
            if !g.is_nan() {
                let r = round_by_adding(g);
                assert!((r as f32 - g).abs() <= 0.5, "{g} rounds to {r}");
            }
        }
        for k in -70_000..70_000i32 {
            for d in [-0.75f32, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75] {
                let f = k as f32 + d;
                assert_eq!(
                    floor_f32(f, -100_000, 100_000),
                    libm::floorf(f) as i32,
                    "{f}"
                );
            }
        }
    }

    #[test]
    fn floors_are_the_f32_ones() {
        let float = floor_f32;
        // (7, 5): bounds the wrong way round, as f32 clamps them (max
        // first, then min), NaN included.
        let bounds = [
            (7, 5),
            (-100, 100),
            (-1, 0),
            (0, 0),
            (5, 7),
            (-10_262_144, 10_262_144),
            (-16_000_000, -3),
        ];
        for f in values() {
            for (lo, hi) in bounds {
                assert_eq!(
                    floor_bits(f.to_bits(), lo, hi),
                    float(f, lo, hi),
                    "floor {f} in [{lo}, {hi}]"
                );
                let c = -floor_bits((-f).to_bits(), -hi, -lo);
                assert_eq!(c, -float(-f, -hi, -lo), "ceil {f} in [{lo}, {hi}]");
            }
        }
    }
}
