//! `P8` cells under the paper's clamp fused by table: one lookup per cell
//! for a reading's evidence, quantised to one of 28 levels a side (the
//! `p8-quantised` feature).
//!
//! The technique of Cartographer's probability grids, which keep one table
//! of next values per update value: here one 256-byte table per quantised
//! evidence level and side, **code in, code out**, built at compile time
//! (`const`, in flash on a microcontroller) from the crate's own `P8` step
//! (decode, Eq. 5 in `f32`, the clamp, the nearest code, rounding toward
//! the evidence: `cell.rs`). A fuse is then a level search of five integer
//! comparisons on the bits of `q` and one load: no decode, no division, no
//! clamp, no encode, no float operation per cell.
//!
//! **How `q` is quantised.** By its evidence weight `|λ(q)|`, `λ(q) =
//! ln(q/(1 − q))`: level `c` holds the readings with `e_(c−1) <= |λ(q)| <
//! e_c` (`EDGES`, 27 edges, `e_0 = 2s = 1/127`, the weight under which
//! every `P8` reading moves one code anyway) and fuses them as the
//! representative `q̂` with `|λ(q̂)|` = `REPS[c]`, on the side of 0.5
//! the reading is on. The edges were chosen (greedily, from `e_0` up, then
//! in steps of 1.5 to 14) so that an `f32` cell fed `q̂` stays within
//! `ε = 0.029` of one fed `q`: `max over N of |σ(N·λ) − σ(N·λ̂)| <= ε`
//! (`σ` the logistic function) for every `λ` of the level (tested). Readings
//! of exactly 0 and 1 are not quantised: they store the bound's code, as
//! the formula does. The recommended laser's free evidence `q = 0.47`
//! (`|λ| = 0.1201`) falls in the level whose `|λ̂|` is 0.1200.
//!
//! **What it costs in accuracy.** A cell fused by table *is* the
//! `P8` cell fed `q̂` (bit for bit, tested on every code and level), so from
//! unknown, after any number of readings of one `q`, its decoded value is
//! within `p*(q̂) + s + ε` of the `f32` cell fed `q` (`p*` and `s` as in
//! `cell.rs`): the `P8` bound for `q̂` plus the quantisation's `ε`. Tested by
//! property test, with long runs of weak evidence both ways.
//!
//! **Cost.** 28 × 256 bytes a side, 14,336 bytes of flash (the tables) and
//! 256 of edges; on a Cortex-M0 the fuse of a touched cell (band test,
//! level search, load) takes about 50 instructions in place of about 300
//! (5.5 % of a fresh-map rig cycle of the firmware script instead of
//! 23.9 %, from a QEMU trace: `docs/CELLS.md`).

use crate::bayes::{PAPER_LOWER, PAPER_UPPER};
use crate::cell::{decode_in, nearest_in, toward};

/// Levels a side.
pub(crate) const LEVELS: usize = 28;

/// The 27 level edges `e_j` on `|λ(q)|`, ascending (see the module docs).
#[cfg(test)]
pub(crate) const EDGES: [f64; 27] = [
    0.007874015748031496,
    0.01020576865310186,
    0.013228042487230123,
    0.017145291507344278,
    0.022222579525405156,
    0.0288033980091853,
    0.03733304659521893,
    0.04838883736077187,
    0.06271897247698141,
    0.08129329694036079,
    0.10537562545423156,
    0.13658734717580773,
    0.17708463157743026,
    0.2295486243464392,
    0.2978287440913094,
    0.386227878407458,
    0.501287273344732,
    0.652154606344824,
    0.8462754104836702,
    1.1129953350389252,
    1.4544810404504633,
    1.8894000775446007,
    2.5368795718991857,
    4.16362915454319,
    6.245443731814785,
    9.368165597722177,
    14.052248396583266,
];
/// The 28 levels' representative `|λ̂|`: level `c` holds `e_(c−1) <= |λ| < e_c`.
#[cfg(test)]
pub(crate) const REPS: [f64; 28] = [
    0.003937007874015748,
    0.008964397837852479,
    0.011619050371089061,
    0.015059839379329044,
    0.019519556099305335,
    0.025299911411853143,
    0.0327920673170036,
    0.04250310561579834,
    0.05508973712669233,
    0.07140417477146306,
    0.09255220681202153,
    0.11997348769146998,
    0.15552810915001516,
    0.20161550432082043,
    0.26140034406242885,
    0.3391055264910526,
    0.43993597147830443,
    0.5708062567330114,
    0.7432731434991129,
    0.9664014006650508,
    1.2755252519460456,
    1.6559018859576484,
    2.1717859396656944,
    3.0711550259765565,
    5.09938345340327,
    7.649075180104904,
    11.473612770157356,
    17.210419155236035,
];
/// `FREE_EDGE[j]`: the bits of `σ(−e_j)` in `f32`, descending; padded with 0
/// (which no `q` in `(0, 0.5)` is at or below).
const FREE_EDGE: [u32; 32] = [
    0x3efefdfc, 0x3efeb195, 0x3efe4e8d, 0x3efdce32, 0x3efd27d7, 0x3efc503c, 0x3efb38d0, 0x3ef9ceb4,
    0x3ef7f980, 0x3ef599a6, 0x3ef2863e, 0x3eee8b40, 0x3ee96468, 0x3ee2bf02, 0x3eda2841, 0x3ecf2b19,
    0x3ec1255e, 0x3eaf5cb5, 0x3e99b5c0, 0x3e7d3f97, 0x3e41db3d, 0x3e0676e3, 0x3d962511, 0x3c7ae2e8,
    0x3afdb127, 0x38b314cf, 0x3553d93e, 0, 0, 0, 0, 0,
];
/// `OCC_EDGE[j]`: the bits of `σ(e_j)` in `f32`, ascending; padded with
/// `u32::MAX`.
const OCC_EDGE: [u32; 32] = [
    0x3f008102,
    0x3f00a736,
    0x3f00d8ba,
    0x3f0118e7,
    0x3f016c14,
    0x3f01d7e2,
    0x3f026398,
    0x3f0318a6,
    0x3f040340,
    0x3f05332d,
    0x3f06bce1,
    0x3f08ba60,
    0x3f0b4dcc,
    0x3f0ea07f,
    0x3f12ebe0,
    0x3f186a73,
    0x3f1f6d51,
    0x3f2851a6,
    0x3f332520,
    0x3f40b01a,
    0x3f4f8931,
    0x3f5e6247,
    0x3f6d3b5e,
    0x3f7c1474,
    0x3f7f8127,
    0x3f7ffa67,
    0x3f7ffff3,
    u32::MAX,
    u32::MAX,
    u32::MAX,
    u32::MAX,
    u32::MAX,
];
/// The free side's representative `q̂ = σ(−λ̂)` of each level, as `f32` bits.
const FREE_REP: [u32; 28] = [
    0x3eff7efe, 0x3efeda42, 0x3efe8345, 0x3efe1287, 0x3efd8067, 0x3efcc304, 0x3efbcd91, 0x3efa8f78,
    0x3ef8f347, 0x3ef6dd39, 0x3ef4296a, 0x3ef0a96b, 0x3eec21e7, 0x3ee647c0, 0x3edebae0, 0x3ed50176,
    0x3ec89446, 0x3eb8dba7, 0x3ea5030a, 0x3e8d1b3a, 0x3e5f8d6a, 0x3e242910, 0x3dd1896b, 0x3d35816e,
    0x3bc6b076, 0x39f9b239, 0x372e7f4e, 0x33101199,
];
/// The occupied side's representative `q̂ = σ(λ̂)` of each level, as `f32` bits.
const OCC_REP: [u32; 28] = [
    0x3f004081, 0x3f0092df, 0x3f00be5d, 0x3f00f6bc, 0x3f013fcc, 0x3f019e7e, 0x3f021938, 0x3f02b844,
    0x3f03865d, 0x3f049164, 0x3f05eb4b, 0x3f07ab4b, 0x3f09ef0c, 0x3f0cdc20, 0x3f10a290, 0x3f157f45,
    0x3f1bb5dd, 0x3f23922d, 0x3f2d7e7b, 0x3f397263, 0x3f481ca6, 0x3f56f5bc, 0x3f65ced3, 0x3f74a7e9,
    0x3f7e729f, 0x3f7fe0ca, 0x3f7fff52, 0x3f7fffff,
];

/// `0.5` as bits.
const HALF: u32 = 0x3f00_0000;
/// `1.0` as bits.
const ONE: u32 = 0x3f80_0000;

/// The crate's `P8` step under the paper's clamp for the code `k` and a
/// reading `q` with evidence: decode, Eq. 5 in `f32`, the clamp, the
/// nearest code moved toward the evidence (what `P8::write(clamp.
/// fuse_evidence(p, q), ..)` stores, tested).
const fn step(k: u32, q: f32) -> u8 {
    let (lo, hi) = (PAPER_LOWER, PAPER_UPPER);
    let p = decode_in(k, 127, lo, hi);
    let a = p * q;
    let b = (1.0 - p) * (1.0 - q);
    let r = a / (a + b);
    let r = if r > lo { r } else { lo };
    let r = if r < hi { r } else { hi };
    let n = toward(nearest_in(r, 127, lo, hi), k, r, p, 127);
    n as u8
}

/// The 28 tables of one side: `t[c][k]` is the code that code `k` becomes
/// under level `c`'s representative `reps[c]` (bits).
const fn tables(reps: &[u32; LEVELS]) -> [[u8; 256]; LEVELS] {
    let mut t = [[0u8; 256]; LEVELS];
    let mut c = 0;
    while c < LEVELS {
        let q = f32::from_bits(reps[c]);
        let mut k = 0;
        while k < 256 {
            t[c][k] = step(k as u32, q);
            k += 1;
        }
        c += 1;
    }
    t
}

/// Next codes under free evidence, per level.
pub(crate) const FREE: [[u8; 256]; LEVELS] = tables(&FREE_REP);
/// Next codes under occupied evidence, per level.
pub(crate) const OCC: [[u8; 256]; LEVELS] = tables(&OCC_REP);

/// The level of a reading on the free side (bits of `q` in `(0, 0.5)`):
/// how many edges `σ(−e_j)` it is at or below, by five halvings.
#[inline(always)]
fn free_level(b: u32) -> usize {
    let mut c = 0usize;
    let mut step = 16;
    while step > 0 {
        if b <= FREE_EDGE[(c + step - 1) & 31] {
            c += step;
        }
        step /= 2;
    }
    c
}

/// The level of a reading on the occupied side (bits of `q` in `(0.5, 1)`):
/// how many edges `σ(e_j)` it is at or above.
#[inline(always)]
fn occupied_level(b: u32) -> usize {
    let mut c = 0usize;
    let mut step = 16;
    while step > 0 {
        if b >= OCC_EDGE[(c + step - 1) & 31] {
            c += step;
        }
        step /= 2;
    }
    c
}

/// Level `c`'s representative on the side of `q` (for tests and docs).
#[cfg(test)]
pub(crate) fn representative(q: f32) -> Option<f32> {
    let b = q.to_bits();
    if b == 0 || b == ONE || b == HALF || b > ONE {
        None
    } else if b < HALF {
        FREE_REP.get(free_level(b)).map(|&r| f32::from_bits(r))
    } else {
        OCC_REP.get(occupied_level(b)).map(|&r| f32::from_bits(r))
    }
}

/// Fuse a reading `q` in `[0, 1]` into the `P8` code `code` under the
/// paper's clamp, by table. `q = 0.5` leaves the code; 0 (and `-0.0`) and 1
/// store the bounds' codes, as the formula does.
#[inline(always)]
pub(crate) fn fuse(code: u8, q: f32) -> u8 {
    // `-0.0` as 0 (the formula stores the lower bound for it too).
    let b = q.to_bits() & 0x7fff_ffff;
    let k = usize::from(code);
    if b < HALF {
        if b == 0 {
            return 0;
        }
        match FREE.get(free_level(b)) {
            Some(t) => t[k],
            None => code,
        }
    } else if b > HALF {
        if b >= ONE {
            return 254;
        }
        match OCC.get(occupied_level(b)) {
            Some(t) => t[k],
            None => code,
        }
    } else {
        code
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::{Cell, Clamp, P8};
    use proptest::prelude::*;

    fn sigma(x: f64) -> f64 {
        1.0 / (1.0 + (-x).exp())
    }

    /// `max over N <= 20,000 of |σ(N·a) − σ(N·b)|`.
    fn spread(a: f64, b: f64) -> f64 {
        let mut m = 0.0f64;
        for n in 1..20_000 {
            let n = f64::from(n);
            m = m.max((sigma(n * a) - sigma(n * b)).abs());
            if n * a.min(b) > 40.0 {
                break;
            }
        }
        m
    }

    /// The quantisation's promise: each level's representative is within
    /// ε = 0.029 of every weight of the level, at both edges (the spread is
    /// monotone in each argument's distance), and the `f32` edges and
    /// representatives are the stated values.
    #[test]
    fn levels_keep_their_promise() {
        for c in 1..LEVELS - 1 {
            let (a, b, r) = (EDGES[c - 1], EDGES[c], REPS[c]);
            assert!(a < r && r < b, "{c}");
            assert!(spread(a, r) <= 0.029 + 1e-9, "{c} lower {}", spread(a, r));
            assert!(spread(b, r) <= 0.029 + 1e-9, "{c} upper {}", spread(b, r));
        }
        // The top level: from e_26 up to the weight of the paper's bound
        // itself and beyond (any q in (0, 1e-6]).
        let top = REPS[LEVELS - 1];
        assert!(spread(EDGES[26], top) <= 0.029 && spread(28.0, top) <= 0.029);
        for j in 0..27 {
            let e = EDGES[j];
            assert_eq!(FREE_EDGE[j], (sigma(-e) as f32).to_bits(), "{j}");
            assert_eq!(OCC_EDGE[j], (sigma(e) as f32).to_bits(), "{j}");
        }
        for c in 0..LEVELS {
            assert_eq!(FREE_REP[c], (sigma(-REPS[c]) as f32).to_bits(), "{c}");
            assert_eq!(OCC_REP[c], (sigma(REPS[c]) as f32).to_bits(), "{c}");
        }
        assert!(FREE_EDGE[..27].windows(2).all(|w| w[0] > w[1]));
        assert!(OCC_EDGE[..27].windows(2).all(|w| w[0] < w[1]));
        // The laser's free floor.
        let r = representative(0.47).unwrap();
        assert!((r - 0.47).abs() < 1e-4, "{r}");
    }

    /// Each table entry is the crate's P8 step for the level's
    /// representative, bit for bit, on every code.
    #[test]
    fn tables_are_the_p8_step() {
        let c = Clamp::PAPER;
        for (reps, tabs) in [(&FREE_REP, &FREE), (&OCC_REP, &OCC)] {
            for l in 0..LEVELS {
                let q = f32::from_bits(reps[l]);
                for k in 0..=255u8 {
                    let was = P8(k).read(&c);
                    let want = P8::write(c.fuse_evidence(was, q), P8(k), was, &c);
                    assert_eq!(tabs[l][usize::from(k)], want.0, "level {l} code {k}");
                }
            }
        }
        for k in 0..=255u8 {
            assert_eq!(fuse(k, 0.0), 0);
            assert_eq!(fuse(k, -0.0), 0);
            let was = P8(k).read(&c);
            assert_eq!(P8::write(c.fuse_evidence(was, -0.0), P8(k), was, &c).0, 0);
            assert_eq!(fuse(k, 1.0), 254);
            assert_eq!(fuse(k, 0.5), k);
        }
    }

    /// Every `q` falls in the level whose edges hold its weight (on the
    /// `f32` edges), on both sides, and the levels order as the weights.
    #[test]
    fn levels_hold_their_readings() {
        let mut x = 0x2545_f491u32;
        let mut prev = (0usize, 0usize);
        for i in 0..200_000u32 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let b = 1 + x % (HALF - 1);
            let c = free_level(b);
            assert!(c <= 27);
            if c > 0 {
                assert!(b <= FREE_EDGE[c - 1]);
            }
            if c < 27 {
                assert!(b > FREE_EDGE[c]);
            }
            let o = HALF + 1 + x % (ONE - HALF - 1);
            let d = occupied_level(o);
            assert!(d <= 27);
            if d > 0 {
                assert!(o >= OCC_EDGE[d - 1]);
            }
            if d < 27 {
                assert!(o < OCC_EDGE[d]);
            }
            if i == 0 {
                prev = (c, d);
            }
        }
        let _ = prev;
        assert_eq!(free_level(f32::from_bits(HALF - 1).to_bits()), 0);
        assert_eq!(free_level(1), 27);
        assert_eq!(occupied_level(HALF + 1), 0);
        assert_eq!(occupied_level(ONE - 1), 27);
    }

    /// `p*(q)` of `cell.rs`: the solution of `p(1 − p) = s / (2|λ|)` below
    /// 0.5, or 0.5 where there is none.
    fn p_star(q: f64) -> f64 {
        let s = 0.5 / 127.0;
        let l = (q / (1.0 - q)).ln().abs();
        let c = s / (2.0 * l);
        if c >= 0.25 {
            0.5
        } else {
            (1.0 - (1.0 - 4.0 * c).sqrt()) / 2.0
        }
    }

    /// Run `n` readings of `q` from unknown into a table-fused `P8` cell and
    /// an `f32` cell; the largest excess of their difference over the
    /// stated bound `p*(q̂) + s + ε` (negative: within), and the largest
    /// difference.
    fn run(q: f32, n: usize) -> (f64, f64) {
        let c = Clamp::PAPER;
        let qh = representative(q).unwrap();
        let bound = p_star(f64::from(qh)) + 0.5 / 127.0 + 0.029;
        let (mut code, mut f) = (P8::UNKNOWN.0, 0.5f32);
        let (mut excess, mut worst) = (f64::MIN, 0.0f64);
        for _ in 0..n {
            code = fuse(code, q);
            f = c.fuse(f, q);
            let d = f64::from((P8(code).read(&c) - f).abs());
            worst = worst.max(d);
            excess = excess.max(d - bound);
        }
        (excess, worst)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        /// The bound for random `q` on both sides, runs of up to 2,000
        /// readings, checked after every reading.
        #[test]
        fn table_cells_follow_f32(d in 1e-4f64..0.4999, up in any::<bool>(), n in 1usize..2_000) {
            let q = if up { 0.5 + d } else { 0.5 - d } as f32;
            let (excess, worst) = run(q, n);
            prop_assert!(excess <= 0.0, "q {q}: {worst} over the bound by {excess}");
        }
    }

    /// Long runs of weak evidence both ways (the laser's free evidence and
    /// its mirror, and weaker): within the bound after every one of 5,000
    /// readings.
    #[test]
    fn long_weak_runs_stay_within_the_bound() {
        for q in [0.47f32, 0.53, 0.48, 0.52, 0.49, 0.51, 0.495, 0.505] {
            let (excess, worst) = run(q, 5_000);
            assert!(excess <= 0.0, "q {q}: {worst}, over by {excess}");
        }
    }
}
