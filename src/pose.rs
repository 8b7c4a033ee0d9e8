//! Poses and the frame transform between robot, sensor and world (paper §3.3:
//! "the cells in the grid around each sensor are mapped to cells in the global
//! map using the position and orientation information from the robot").

use crate::Error;
use crate::bayes::mul;

/// `(sin x, cos x)` in f32 arithmetic only, for the headings the update
/// turns by: `libm::sincosf` computes in f64, which a Cortex-M4F or M0 does in
/// software (about 2,400 and 7,400 instructions, and 4–5 KB of flash with
/// its f64 helpers). Here: Cody–Waite reduction by π/2 in three f32 parts
/// and the single-precision minimax polynomials of Cephes' `sinf`/`cosf` on
/// `[−π/4, π/4]`. Error: within 2e-7 of the true values for `|x| <= 8192`
/// (`tests/sincos.rs` compares against f64 over that range); beyond, `x` is
/// first reduced modulo 2π (`fmodf`, exact, but by 2π rounded to f32), which
/// is still far below the f32 rounding of such an angle itself (`ulp(8192) ≈
/// 1e-3` rad). Always finite and in `[−1, 1]` for finite `x`; NaN for NaN or
/// ±∞ (callers have checked their input).
pub fn sincos(x: f32) -> (f32, f32) {
    use core::f32::consts::FRAC_2_PI;
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    let x = if x.abs() > 8192.0 { rem_tau(x) } else { x };
    // π/2 = P1 + P2 + P3; P1 and P2 have few enough bits that k·P1 and k·P2
    // are exact for |k| < 2^13.
    const P1: f32 = 1.570_312_5;
    const P2: f32 = 4.837_513e-4;
    const P3: f32 = 7.549_79e-8;
    // Every product through `bayes::mul` (the same bits as `*`; on a
    // soft-float Arm core an integer routine 40 B deep, which keeps this
    // function's frame off the deepest stack of a rig cycle).
    let kf = mul(x, FRAC_2_PI);
    // Round half away from zero; |kf| <= 5216, so the cast is exact.
    let k = (kf + if kf < 0.0 { -0.5 } else { 0.5 }) as i32;
    let kf = k as f32;
    let r = ((x - mul(kf, P1)) - mul(kf, P2)) - mul(kf, P3);
    let r2 = mul(r, r);
    // r + r·r2·(S1 + r2·(S2 + r2·S3)) and 1 − r2/2 + r2²·(C1 + r2·(C2 + r2·C3)),
    // evaluated in that order.
    let s = r + mul(
        mul(r, r2),
        -1.666_665_5e-1 + mul(r2, 8.332_161e-3 + mul(r2, -1.951_529_6e-4)),
    );
    let c = (1.0 - mul(0.5, r2))
        + mul(
            mul(r2, r2),
            4.166_664_6e-2 + mul(r2, -1.388_731_6e-3 + mul(r2, 2.443_315_7e-5)),
        );
    let clip = |v: f32| {
        if v > 1.0 {
            1.0
        } else if v < -1.0 {
            -1.0
        } else {
            v
        }
    };
    let (s, c) = (clip(s), clip(c));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// The correctly rounded `√x`, as IEEE 754 defines it (and `libm::sqrtf`
/// computes it): on a core with an FPU `libm`'s, which is the hardware's
/// instruction on x86; on a soft-float Arm core (see `bayes::SOFT_FLOAT`)
/// a digit-by-digit square root in 32-bit integers (the algorithm of fdlibm's
/// `e_sqrtf.c`), about 150 bytes of code where `libm`'s soft routine and its
/// table are 520, and the same bits (tested against `libm` over every
/// exponent and millions of mantissas).
#[inline]
pub(crate) fn sqrt(x: f32) -> f32 {
    // Arm only: on RISC-V (32 × 32 → 64-bit multiplies in hardware)
    // `libm`'s table-driven routine is about 4% of a rig cycle faster.
    if crate::bayes::SOFT_FLOAT && cfg!(target_arch = "arm") {
        sqrt_digits(x)
    } else {
        libm::sqrtf(x)
    }
}

/// See [`sqrt`]: one result bit per step, then round to nearest (a square
/// root is never exactly half-way between two floats, so ties cannot
/// occur).
fn sqrt_digits(x: f32) -> f32 {
    let mut ix = x.to_bits() as i32;
    // NaN and ±∞: NaN stays NaN, +∞ stays +∞, −∞ becomes NaN.
    if ix & 0x7f80_0000 == 0x7f80_0000 {
        return if ix == 0x7f80_0000 { x } else { f32::NAN };
    }
    // ±0 stay as they are; negative numbers have no square root.
    if ix <= 0 {
        return if ix & 0x7fff_ffff == 0 { x } else { f32::NAN };
    }
    let mut m = ix >> 23;
    if m == 0 {
        // Subnormal: normalise.
        let mut i = 0;
        while ix & 0x0080_0000 == 0 {
            ix <<= 1;
            i += 1;
        }
        m -= i - 1;
    }
    m -= 127;
    ix = (ix & 0x007f_ffff) | 0x0080_0000;
    if m & 1 != 0 {
        ix += ix;
    }
    m >>= 1;
    ix += ix;
    let (mut q, mut s) = (0i32, 0i32);
    let mut r = 0x0100_0000i32;
    while r != 0 {
        let t = s + r;
        if t <= ix {
            s = t + r;
            ix -= t;
            q += r;
        }
        ix += ix;
        r >>= 1;
    }
    if ix != 0 {
        q += q & 1;
    }
    f32::from_bits(((q >> 1) + 0x3f00_0000 + (m << 23)) as u32)
}

/// `x % TAU` (the f32 2π) for a finite `x`, exactly as `fmodf` computes it,
/// by long division in f32: subtract the largest `TAU·2^k` not above the
/// remainder, for `k` from the top down to 0. Each subtraction is exact
/// (Sterbenz: the remainder is between `t` and `2t`) and so is each halving
/// of `t`, so the result is the exact remainder; at most 128 steps (for
/// `f32::MAX`), and no `fmodf`, whose code and helper cost 650 bytes of
/// flash on a Cortex-M for an input no robot heading reaches.
fn rem_tau(x: f32) -> f32 {
    use core::f32::consts::TAU;
    let a = x.abs();
    let mut t = TAU;
    // `t * 2.0` overflows to infinity before passing `a`: the loop ends.
    // Products through `bayes::mul`, as in `sincos`.
    while mul(t, 2.0) <= a {
        t = mul(t, 2.0);
    }
    let mut r = a;
    while t >= TAU {
        if r >= t {
            r -= t;
        }
        t = mul(t, 0.5);
    }
    if x < 0.0 { -r } else { r }
}

/// `(sin, cos)` of `a + b` from those of `a` and `b`: the rotation a rig
/// composes from the robot's and a mount's, and a scan steps by. Four
/// multiplications, no `sincos`.
#[inline]
pub(crate) fn add_angles((sa, ca): (f32, f32), (sb, cb): (f32, f32)) -> (f32, f32) {
    (sa * cb + ca * sb, ca * cb - sa * sb)
}

/// A position `(x, y)` in metres and a heading `theta` in radians
/// (counter-clockwise from the world's x axis). 12 bytes.
///
/// The same type is a robot's pose in the world and a sensor's mounting pose
/// on the robot (in the robot's frame: x forward, y to the left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pose {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// Heading, radians.
    pub theta: f32,
}

impl Pose {
    /// A pose. Not validated: every call that uses a pose checks it first.
    pub const fn new(x: f32, y: f32, theta: f32) -> Self {
        Pose { x, y, theta }
    }

    /// Whether all three numbers are finite.
    pub const fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    /// [`Error::NonFinite`] unless [`Pose::is_finite`].
    pub(crate) fn check(&self) -> Result<(), Error> {
        if self.is_finite() {
            Ok(())
        } else {
            Err(Error::NonFinite)
        }
    }

    /// The pose `local`, given in this pose's frame, expressed in the frame
    /// this pose is given in: the world pose of a sensor mounted at `local`
    /// on a robot at `self`. One [`sincos`].
    ///
    /// # Examples
    /// ```
    /// use cpm::Pose;
    /// use core::f32::consts::FRAC_PI_2;
    /// let robot = Pose::new(1.0, 2.0, FRAC_PI_2);
    /// let sensor = robot.compose(Pose::new(0.25, 0.0, 0.0)); // 25 cm ahead
    /// assert!((sensor.x - 1.0).abs() < 1e-6 && (sensor.y - 2.25).abs() < 1e-6);
    /// assert_eq!(sensor.theta, FRAC_PI_2);
    /// ```
    pub fn compose(&self, local: Pose) -> Pose {
        self.compose_with(sincos(self.theta), local)
    }

    /// [`Pose::compose`] with `(sin θ, cos θ)` of this pose already known,
    /// so a rig computes them once per cycle, not once per sensor.
    pub(crate) fn compose_with(&self, (s, c): (f32, f32), local: Pose) -> Pose {
        Pose {
            x: self.x + c * local.x - s * local.y,
            y: self.y + s * local.x + c * local.y,
            theta: self.theta + local.theta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    #[test]
    fn compose_table() {
        // (robot, mount, expected sensor pose)
        let table = [
            (
                Pose::new(0.0, 0.0, 0.0),
                Pose::new(1.0, 0.0, 0.5),
                Pose::new(1.0, 0.0, 0.5),
            ),
            (
                Pose::new(1.0, 1.0, PI),
                Pose::new(0.5, 0.2, 0.0),
                Pose::new(0.5, 0.8, PI),
            ),
            (
                Pose::new(0.0, 0.0, PI / 2.0),
                Pose::new(0.0, 1.0, PI / 2.0),
                Pose::new(-1.0, 0.0, PI),
            ),
        ];
        for (robot, mount, want) in table {
            let got = robot.compose(mount);
            assert!((got.x - want.x).abs() < 1e-6, "{got:?}");
            assert!((got.y - want.y).abs() < 1e-6, "{got:?}");
            assert!((got.theta - want.theta).abs() < 1e-6, "{got:?}");
        }
    }

    #[test]
    fn finiteness() {
        assert!(Pose::new(1.0, 2.0, 3.0).check().is_ok());
        assert_eq!(Pose::new(f32::NAN, 0.0, 0.0).check(), Err(Error::NonFinite));
        assert_eq!(
            Pose::new(0.0, 0.0, f32::INFINITY).check(),
            Err(Error::NonFinite)
        );
    }

    /// The digit-by-digit square root is `libm`'s (x86's `sqrtss`), bit
    /// for bit: every exponent with edge and random mantissas, subnormals,
    /// zeros, infinities, NaN and negative numbers.
    #[test]
    fn sqrt_digits_is_correctly_rounded() {
        let mut x = 0x9e37_79b9u32;
        let check = |bits: u32| {
            let v = f32::from_bits(bits);
            let (got, want) = (sqrt_digits(v), libm::sqrtf(v));
            assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                "sqrt({v:e}) = {got:e}, want {want:e}"
            );
        };
        for e in 0u32..256 {
            for m in [0u32, 1, 2, 0x3f_ffff, 0x40_0000, 0x7f_fffe, 0x7f_ffff] {
                check(e << 23 | m);
                check(0x8000_0000 | e << 23 | m);
            }
        }
        for _ in 0..3_000_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            check(x & 0x7fff_ffff);
            check(x);
        }
    }

    /// The long division gives `fmodf`'s exact remainder, bit for bit.
    #[test]
    fn rem_tau_is_fmod() {
        use core::f32::consts::TAU;
        let mut x = 0x2545_f491u32;
        let values = [
            8192.5f32,
            -8192.5,
            1e5,
            -3.3e7,
            1e30,
            f32::MAX,
            -f32::MAX,
            12_868.0,
        ];
        for &v in &values {
            assert_eq!(rem_tau(v).to_bits(), (v % TAU).to_bits(), "{v:e}");
        }
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let v = f32::from_bits(x);
            if v.is_finite() && v.abs() > 8192.0 {
                assert_eq!(rem_tau(v).to_bits(), (v % TAU).to_bits(), "{v:e}");
            }
        }
    }
}
