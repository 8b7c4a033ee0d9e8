//! Eq. 5 in integer arithmetic, bit for bit what IEEE 754 single precision
//! gives, for cores without an FPU (see [`super::SOFT_FLOAT`]).
//!
//! On such a core each `f32` operation of `p·q / (p·q + (1 − p)(1 − q))` is
//! a call into compiler-builtins' general routines, which handle every sign,
//! NaN, infinity, subnormal and rounding case. Eq. 5 on a probability needs
//! none of that: in the domain below every operand and every intermediate
//! is a positive normal number and the result lies in `(0, 1]`. The
//! multiplications, the subtractions from 1 and the addition here are those
//! operations for that case only, each rounded to nearest, ties to even,
//! exactly as the hardware (or the general routine) rounds; the division
//! stays with the library. The tests compare every routine, and Eq. 5 as a
//! whole, with the host's `f32` arithmetic over millions of operands.
//!
//! Domain ([`eq5`] returns `None` outside it and the caller computes in
//! `f32`): `p` in `[2^-30, 1)`, `q` in `[2^-30, 1)` or exactly 0 or 1.
//! Everything the update loop fuses lies there (the clamp's bounds of
//! `1e-6` are about `2^-20`).

/// Exponent field of `2^-30`, the least `p` and `q` handled.
const MIN_EXP: u32 = 127 - 30;
/// `1.0` as bits.
const ONE: u32 = 0x3f80_0000;
/// The implicit bit of a normal mantissa.
const HIDDEN: u32 = 1 << 23;

/// `x`'s exponent field and its 24-bit mantissa (implicit bit set), for a
/// positive normal `x`.
#[inline(always)]
fn parts(x: u32) -> (u32, u32) {
    (x >> 23, (x & (HIDDEN - 1)) | HIDDEN)
}

/// Round to nearest, ties to even, and pack: exponent field `e` (1..=254
/// after any carry), 24-bit mantissa `m` (implicit bit set), and whether the
/// discarded part is above half an ulp (`above`) or exactly half (`tie`).
/// A carry out of the mantissa moves into the exponent, as it should.
#[inline(always)]
fn pack(e: u32, m: u32, above: bool, tie: bool) -> u32 {
    let up = above | (tie & (m & 1 == 1));
    ((e << 23) | (m & (HIDDEN - 1))) + u32::from(up)
}

/// `x · y` for positive normal `x`, `y` whose product is normal: the 48-bit
/// product of the mantissas from four 12 × 12-bit products, so that no
/// 64-bit multiplication (a library call on a Cortex-M0) is needed. Out of
/// line, like [`one_minus`]: Eq. 5 calls each twice, and one copy keeps the
/// Cortex-M0's flash within its goal.
#[inline(never)]
fn mul(x: u32, y: u32) -> u32 {
    let (ex, mx) = parts(x);
    let (ey, my) = parts(y);
    let (carry, m, rest, half) = product(mx, my);
    pack(ex + ey - 127 + carry, m, rest > half, rest == half)
}

/// The product of two 24-bit mantissas (implicit bits set) as a 24-bit
/// mantissa `m` (implicit bit set), the part below it (`rest`, compared with
/// `half` to round) and `carry`, 1 if the product is in `[2^47, 2^48)` (the
/// exponent goes up by one) and 0 if it is in `[2^46, 2^47)`. From four
/// 12 × 12-bit products, so that no 64-bit multiplication (a library call
/// on a Cortex-M0) is needed.
#[inline(always)]
fn product(mx: u32, my: u32) -> (u32, u32, u32, u32) {
    let (xh, xl) = (mx >> 12, mx & 0xfff);
    let (yh, yl) = (my >> 12, my & 0xfff);
    let mid = xh * yl + xl * yh; // < 2^25
    let low = ((mid & 0xfff) << 12) + xl * yl; // < 2^25
    // The product is hi·2^24 + low24, hi in [2^22, 2^24).
    let hi = xh * yh + (mid >> 12) + (low >> 24);
    let low = low & 0xff_ffff;
    if hi >= HIDDEN {
        // Product in [2^47, 2^48): the mantissa is hi, the rest low.
        (1, hi, low, 1 << 23)
    } else {
        (0, (hi << 1) | (low >> 23), low & 0x7f_ffff, 1 << 22)
    }
}

/// `x · y` for any `f32` bits: IEEE 754 single-precision multiplication,
/// rounded to nearest, ties to even, subnormals, zeros, infinities and NaN
/// included (a NaN operand comes back quieted, `∞ · 0` is the default NaN).
/// No 64-bit multiplication, and one call only: the leading-zero count that
/// normalises a subnormal operand (`__clzsi2` on a Cortex-M0, 8 bytes of
/// stack, calling nothing). So its stack is 40 bytes on a Cortex-M0 where the
/// library's goes three calls and 100 bytes deep (the point there, see
/// `crate::bayes::mul`).
#[inline(never)]
pub(crate) fn mul_any(x: u32, y: u32) -> u32 {
    let sign = (x ^ y) & 0x8000_0000;
    let (ax, ay) = (x & 0x7fff_ffff, y & 0x7fff_ffff);
    let inf = 0x7f80_0000;
    if ax >= inf || ay >= inf {
        return if ax > inf {
            x | 0x0040_0000
        } else if ay > inf {
            y | 0x0040_0000
        } else if ax == 0 || ay == 0 {
            0x7fc0_0000
        } else {
            sign | inf
        };
    }
    if ax == 0 || ay == 0 {
        return sign;
    }
    // Exponents (of the normalised mantissas, so below 1 for subnormals)
    // and 24-bit mantissas with the top bit set.
    let unpack = |a: u32| {
        let e = (a >> 23) as i32;
        if e == 0 {
            let s = a.leading_zeros() - 8;
            (1 - s as i32, a << s)
        } else {
            (e, (a & (HIDDEN - 1)) | HIDDEN)
        }
    };
    let (ex, mx) = unpack(ax);
    let (ey, my) = unpack(ay);
    let (carry, m, rest, half) = product(mx, my);
    let e = ex + ey - 127 + carry as i32;
    if e >= 255 {
        return sign | inf;
    }
    if e >= 1 {
        // A carry out of the rounding reaches the infinity's bits, as it
        // should.
        return sign | pack(e as u32, m, rest > half, rest == half);
    }
    // Subnormal (or zero): the mantissa moves right by 1 − e more bits.
    let shift = (1 - e) as u32;
    if shift >= 25 {
        // Below half the least subnormal (m < 2^24 <= 2^(shift − 1)).
        return sign;
    }
    let lost = m & ((1 << shift) - 1);
    let mid = 1 << (shift - 1);
    let above = lost > mid || (lost == mid && rest != 0);
    let tie = lost == mid && rest == 0;
    sign | pack(0, m >> shift, above, tie)
}

/// `x + y` for positive normal `x`, `y` (sum below 2^128): the smaller
/// aligned to the larger with three extra bits (guard, round, sticky).
#[inline(always)]
fn add(x: u32, y: u32) -> u32 {
    let (x, y) = if x >= y { (x, y) } else { (y, x) };
    let (ex, mx) = parts(x);
    let (ey, my) = parts(y);
    let d = ex - ey;
    let big = mx << 3;
    let small = my << 3;
    let small = if d >= 27 {
        // Below an eighth of x's ulp: only its stickiness is left.
        1
    } else {
        let lost = small & ((1 << d) - 1);
        (small >> d) | u32::from(lost != 0)
    };
    let mut s = big + small; // < 2^28
    let mut e = ex;
    if s >= 1 << 27 {
        s = (s >> 1) | (s & 1);
        e += 1;
    }
    let low = s & 7;
    pack(e, s >> 3, low > 4, low == 4)
}

/// `1 − x` for `x` in `[2^-30, 1)`: exact for `x >= 0.5` (Sterbenz), one
/// rounding otherwise (the result then lies in `(0.5, 1]`).
#[inline(never)]
fn one_minus(x: u32) -> u32 {
    let (ex, mx) = parts(x);
    if ex == 126 {
        // x in [0.5, 1): 1 − x = (2^24 − mx)·2^-24, exactly; normalise.
        let d = (1 << 24) - mx; // in [1, 2^23]
        let s = d.leading_zeros() - 8;
        ((126 - s) << 23) | ((d << s) & (HIDDEN - 1))
    } else {
        // x = mx·2^-k in units of 2^-24 (k >= 1): 1 − x = 2^24 − mx/2^k,
        // as a 24-bit mantissa in [2^23, 2^24) and the discarded fraction.
        let k = 126 - ex; // 1..=29
        let mask = (1 << k) - 1;
        let (whole, frac) = (mx >> k, mx & mask);
        let (m, rest) = if frac == 0 {
            ((1 << 24) - whole, 0)
        } else {
            ((1 << 24) - whole - 1, (1 << k) - frac)
        };
        let half = 1 << (k - 1);
        pack(126, m, rest > half, rest == half)
    }
}

/// Eq. 5, `p·q / (p·q + (1 − p)(1 − q))`, as `f32` arithmetic computes it,
/// for `p` in `[2^-30, 1)` and `q` in `[2^-30, 1)` or exactly 0 or 1;
/// `None` outside that domain. The terms come from one out-of-line routine
/// (one copy serves the update loop and the merge); the division is the
/// library's, called from the caller's frame. Called from [`terms`]
/// instead, the division's three calls (100 bytes of a Cortex-M0's stack)
/// would hang below `terms`' own 32-byte frame, at the deepest point of a
/// rig cycle.
#[inline(always)]
pub(crate) fn eq5(p: f32, q: f32) -> Option<f32> {
    let t = terms(p.to_bits(), q.to_bits());
    let (num, den) = (t as u32, (t >> 32) as u32);
    if den != 0 {
        // The division stays with the library: its reciprocal iteration is
        // cheaper than restoring division (measured on the Cortex-M0:
        // 463,011 instructions per rig cycle against 488,297 with a 24-step
        // loop).
        Some(f32::from_bits(num) / f32::from_bits(den))
    } else if num != OUTSIDE {
        Some(f32::from_bits(num))
    } else {
        None
    }
}

/// What [`terms`] returns outside Eq. 5's domain (a NaN's bits: no result).
const OUTSIDE: u32 = u32::MAX;

/// Eq. 5's numerator `p·q` and denominator `p·q + (1 − p)(1 − q)` as the
/// bits `den << 32 | num`, both rounded as `f32` rounds them; for `q` of 0
/// or 1 the exact result as `num` with `den` 0, and outside the domain
/// `OUTSIDE` with `den` 0. A `u64` comes back in two registers, where a
/// pair would go through memory.
#[inline(never)]
fn terms(p: u32, q: u32) -> u64 {
    let normal = |x: u32| (MIN_EXP << 23..ONE).contains(&x);
    if !normal(p) {
        return u64::from(OUTSIDE);
    }
    if q == 0 {
        // 0 / (0 + (1 − p)): +0.
        return 0;
    }
    if q == ONE {
        // p / (p + 0): exactly 1.
        return u64::from(ONE);
    }
    if !normal(q) {
        return u64::from(OUTSIDE);
    }
    let a = mul(p, q);
    let b = mul(one_minus(p), one_minus(q));
    (u64::from(add(a, b)) << 32) | u64::from(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64*: a deterministic stream of operands.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u32 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 32) as u32
        }
        /// A value in the domain, bits uniform in `[2^-30, 1)`: every
        /// exponent equally often, so the small ones are tested too.
        fn unit(&mut self) -> u32 {
            let lo = MIN_EXP << 23;
            lo + self.next() % (ONE - lo)
        }
    }

    /// Values that sit on the edges: the domain's ends, 0.5 and its
    /// neighbours, values with long runs of ones or zeros.
    fn edges() -> impl Iterator<Item = u32> {
        let lo = MIN_EXP << 23;
        [
            lo,
            lo + 1,
            0x3eff_ffff,
            0x3f00_0000,
            0x3f00_0001,
            ONE - 1,
            ONE - 2,
            0x3f7f_fff0,
            0x3400_0000,
            0x3380_0001,
            0x3e80_0000,
            (1e-6f32).to_bits(),
            (1.0f32 - 1e-6).to_bits(),
            (0.1f32).to_bits(),
            (0.9f32).to_bits(),
        ]
        .into_iter()
    }

    fn f(x: u32) -> f32 {
        f32::from_bits(x)
    }

    /// Every pair of edge values, then `n` random pairs in the domain.
    fn pairs(seed: u64, n: usize) -> impl Iterator<Item = (u32, u32)> {
        let edge: [u32; 15] = core::array::from_fn(|k| edges().nth(k).unwrap_or(ONE - 1));
        let mut rng = Rng(seed);
        let n_edges = edge.len();
        let all_edges = (0..n_edges * n_edges).map(move |k| (edge[k / n_edges], edge[k % n_edges]));
        all_edges.chain((0..n).map(move |_| (rng.unit(), rng.unit())))
    }

    #[test]
    fn one_minus_is_the_f32_subtraction() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let all = edges().chain((0..2_000_000).map(|_| rng.unit()));
        for x in all {
            assert_eq!(one_minus(x), (1.0 - f(x)).to_bits(), "1 - {}", f(x));
        }
    }

    #[test]
    fn mul_and_add_are_the_f32_operations() {
        for (x, y) in pairs(0x0123_4567_89ab_cdef, 1_500_000) {
            assert_eq!(mul(x, y), (f(x) * f(y)).to_bits(), "{} * {}", f(x), f(y));
            assert_eq!(add(x, y), (f(x) + f(y)).to_bits(), "{} + {}", f(x), f(y));
        }
        // Sums that carry into the next exponent and that round to it.
        for (x, y) in [
            (ONE - 1, ONE - 1),
            (0x3f7f_ffff, 0x3380_0000),
            (0x3f00_0000, 0x3f00_0000),
        ] {
            assert_eq!(add(x, y), (f(x) + f(y)).to_bits());
        }
    }

    /// `mul_any` against the host's multiplication: every pair of special
    /// values (zeros, subnormals, the normal range's ends, infinities, NaN),
    /// then random bit patterns of every class, then random pairs whose
    /// product lands around the subnormal range and around overflow, where
    /// the rounding is hardest.
    #[test]
    fn mul_any_is_the_f32_multiplication() {
        let check = |x: u32, y: u32| {
            let (got, want) = (f(mul_any(x, y)), f(x) * f(y));
            if want.is_nan() {
                assert!(got.is_nan(), "{:e} * {:e}: {got:e}", f(x), f(y));
            } else {
                assert_eq!(got.to_bits(), want.to_bits(), "{:e} * {:e}", f(x), f(y));
            }
        };
        let special = [
            0u32,
            1,
            2,
            3,
            0x7f_ffff,
            0x40_0000,
            0x80_0000,
            0x80_0001,
            0x7f7f_ffff,
            0x7f00_0000,
            0x7f80_0000,
            0x7fc0_0000,
            0x7f80_0001,
            ONE,
            ONE - 1,
            0x3f00_0000,
            0x3400_0000,
            0x0c00_0000,
            0x3fc0_0000,
        ];
        for &x in &special {
            for &y in &special {
                for s in [0, 0x8000_0000] {
                    check(x ^ s, y);
                    check(x, y ^ s);
                }
            }
        }
        // A NaN operand comes back quieted, payload and sign kept (what
        // x86 and compiler-builtins do; other hosts may differ, so the
        // comparison above only asks for a NaN).
        assert_eq!(mul_any(0x7f80_0001, ONE), 0x7fc0_0001);
        assert_eq!(mul_any(ONE, 0xff80_0005), 0xffc0_0005);
        let mut rng = Rng(0x5851_f42d_4c95_7f2d);
        for _ in 0..2_000_000 {
            check(rng.next(), rng.next());
        }
        // Exponent fields summing to about 127 ± 25 (products near the
        // least normal and below it) and to about 127 + 254 (near overflow).
        for target in [127 - 24, 127, 127 + 1, 127 + 253, 127 + 254] {
            for _ in 0..500_000 {
                let (a, b) = (rng.next(), rng.next());
                let ex = 1 + (a >> 23) % 254;
                let ey = (target as u32).saturating_sub(ex).clamp(0, 254) + (b >> 30);
                let ey = ey.min(254);
                let x = (a & 0x807f_ffff) | (ex << 23);
                let y = (b & 0x807f_ffff) | (ey << 23);
                check(x, y);
            }
        }
    }

    #[test]
    fn eq5_is_the_f32_formula() {
        let float = |p: f32, q: f32| {
            let a = p * q;
            let b = (1.0 - p) * (1.0 - q);
            a / (a + b)
        };
        for (p, q) in pairs(0xdead_beef_cafe_f00d, 1_000_000) {
            let (p, q) = (f(p), f(q));
            assert_eq!(
                eq5(p, q).map(f32::to_bits),
                Some(float(p, q).to_bits()),
                "{p} {q}"
            );
            for q in [0.0, 1.0] {
                assert_eq!(
                    eq5(p, q).map(f32::to_bits),
                    Some(float(p, q).to_bits()),
                    "{p} {q}"
                );
            }
        }
        // Outside the domain: left to f32.
        for (p, q) in [
            (0.0, 0.3),
            (1.0, 0.3),
            (0.3, -0.0),
            (0.3, 1.5),
            (1e-10, 0.3),
            (0.3, 1e-10),
            (f32::NAN, 0.3),
            (-0.3, 0.3),
        ] {
            assert_eq!(eq5(p, q), None, "{p} {q}");
        }
    }
}
