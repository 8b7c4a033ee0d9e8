//! Property tests of the Bayes update (paper Eq. 4–6) and its clamp.
//!
//! - (a) whatever finite readings are applied, every cell stays finite and
//!   inside the clamp bounds, raw log-odds and probabilities alike;
//! - (b) away from the bounds, iterating Eq. 5 (in log-odds, and literally
//!   on probabilities) agrees with the product form Eq. 4 evaluated in f64,
//!   within bounds derived from f32 rounding;
//! - (c) merging (Eq. 6) is commutative, associative up to rounding, has the
//!   unknown map as identity, and a window merge is a full merge of a map
//!   that is unknown outside the window.
//!
//! `ε` below is `f32::EPSILON = 2⁻²³` (one ulp at 1; a correctly rounded f32
//! operation errs by at most `ε/2` relative, `logf`/`log1pf`/`expf` by at most
//! one ulp, i.e. `ε` relative).

use cpm::{
    BelowMinRange, Clamp, FieldOfView, Geometry, Grid, GridViewMut, Pattern, Pose, Rig,
    bayes_update, log_odds, probability,
};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::Config;

const EPS: f64 = f32::EPSILON as f64;

fn config(cases: u32) -> Config {
    Config {
        cases,
        // Only the three test files may be created: no regression files.
        failure_persistence: None,
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------
// (a) Cells stay inside the clamp bounds.
// ---------------------------------------------------------------------------

const W: usize = 24;
const H: usize = 20;
/// Generous: the largest pattern used below (120°, 1.5 m, 5 cm, K = 3) has
/// about 7400 entries; cases that would not fit are rejected explicitly.
const N: usize = 8192;

fn fov_of(kind: u8) -> FieldOfView {
    let sonar = FieldOfView::POLAROID_6500;
    match kind {
        0 => sonar,
        1 => sonar.with_below_min_range(BelowMinRange::Echo),
        2 => FieldOfView::new(1.5, 120f32.to_radians(), 0.1)
            .unwrap()
            .with_below_min_range(BelowMinRange::Echo),
        _ => FieldOfView::new(1.0, core::f32::consts::PI, 0.0).unwrap(),
    }
}

/// Finite, non-negative readings: zero, below the minimum range, echoes,
/// exactly the maximum range, beyond it, huge, subnormal, and `-0.0` (which
/// is not negative).
fn reading() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        Just(-0.0f32),
        Just(1e-40f32),
        0.0f32..0.5,
        0.5f32..2.0,
        0.5f32..2.0,
        Just(2.0f32),
        Just(1.5f32),
        2.0f32..100.0,
        Just(f32::MAX),
    ]
}

fn clamp() -> impl Strategy<Value = Clamp> {
    prop_oneof![
        Just(Clamp::PAPER),
        // Narrow bounds are reached after a reading or two.
        (0.2f32..0.49, 0.51f32..0.8).prop_map(|(lo, hi)| Clamp::new(lo, hi).unwrap()),
        (1e-7f32..0.49, 0.51f32..0.999_999_9).prop_map(|(lo, hi)| Clamp::new(lo, hi).unwrap()),
    ]
}

#[derive(Debug, Clone)]
enum Op {
    /// One sensor at pose `poses[i]`.
    Update(usize, f32),
    /// The RC-tank rig, robot at pose `poses[i]`.
    Rig(usize, [f32; 8]),
    /// Merge a copy of the map into itself: its evidence counts twice.
    MergeCopy,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        6 => (0usize..4, reading()).prop_map(|(i, s)| Op::Update(i, s)),
        2 => (0usize..4, proptest::array::uniform8(reading())).prop_map(|(i, s)| Op::Rig(i, s)),
        1 => Just(Op::MergeCopy),
    ]
}

/// Fractions of the map's extent (kept below 1 so the pose is on the map)
/// and a heading.
fn pose_frac() -> impl Strategy<Value = (f32, f32, f32)> {
    (0.0f32..0.999, 0.0f32..0.999, -10.0f32..10.0)
}

fn assert_in_bounds<const A: usize, const B: usize>(
    grid: &Grid<A, B>,
    when: &str,
) -> Result<(), TestCaseError> {
    let c = grid.clamp();
    let (lo, hi) = (c.lower_log_odds(), c.upper_log_odds());
    for (k, &l) in grid.cells().iter().enumerate() {
        prop_assert!(
            l.is_finite() && (lo..=hi).contains(&l),
            "{when}: cell {k} log-odds {l} outside [{lo}, {hi}]"
        );
    }
    let (plo, phi) = (c.lower(), c.upper());
    for (ix, iy, p) in grid.iter() {
        prop_assert!(
            p.is_finite() && (plo..=phi).contains(&p),
            "{when}: cell ({ix}, {iy}) probability {p} outside [{plo}, {phi}]"
        );
        prop_assert_eq!(grid.probability(ix, iy), Some(p));
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(96))]

    #[test]
    fn cells_stay_inside_the_clamp(
        fov_kind in 0u8..4,
        cs in 0.05f32..0.3,
        k in 1u32..=3,
        origin in (-10.0f32..10.0, -10.0f32..10.0),
        clamp in clamp(),
        poses in proptest::array::uniform4(pose_frac()),
        ops in vec(op(), 1..40),
    ) {
        let fov = fov_of(fov_kind);
        prop_assume!(cpm::pattern_capacity(&fov, cs, k) <= N);
        let pattern = Box::new(Pattern::<N>::new(&fov, cs, k).unwrap());
        let geometry = Geometry::new(cs, origin.0, origin.1).unwrap();
        let mut grid: Grid<W, H> = Grid::with_clamp(geometry, clamp);
        let rig = Rig::rc_tank(&*pattern);
        let pose = |i: usize| {
            let (fx, fy, th) = poses[i];
            Pose::new(
                origin.0 + fx * W as f32 * cs,
                origin.1 + fy * H as f32 * cs,
                th,
            )
        };
        for (step, op) in ops.iter().enumerate() {
            match *op {
                Op::Update(i, s) => {
                    let r = grid.update(&*pattern, pose(i), s);
                    prop_assert!(r.is_ok(), "step {step}: {op:?} -> {r:?}");
                }
                Op::Rig(i, ref s) => {
                    let r = rig.update(&mut grid, pose(i), s);
                    prop_assert!(r.is_ok(), "step {step}: {op:?} -> {r:?}");
                }
                Op::MergeCopy => {
                    let copy = grid.clone();
                    prop_assert_eq!(grid.merge(&copy), Ok(()));
                }
            }
            assert_in_bounds(&grid, &format!("after step {step} ({op:?})"))?;
        }
    }
}

// ---------------------------------------------------------------------------
// (b) Eq. 5 iterated equals Eq. 4 away from the bounds.
// ---------------------------------------------------------------------------

/// Reading probabilities, with every partial product of odds (Eq. 4's
/// running product) kept within `e^±12`, i.e. `p` in `[6e-6, 1 − 6e-6]`,
/// away from the paper's bounds `1e-6`, `1 − 1e-6` (`|L| = 13.8`).
fn away_from_bounds() -> impl Strategy<Value = Vec<f32>> {
    vec(0.05f32..0.95, 1..=20).prop_filter("partial product near a bound", |qs| {
        let mut s = 0.0f64;
        qs.iter().all(|&q| {
            let q = f64::from(q);
            s += (q / (1.0 - q)).ln();
            s.abs() <= 12.0
        })
    })
}

/// Eq. 4 in f64: the posterior after readings `qs`, starting from 0.5, and
/// its log-odds `ln Π q/(1 − q)`.
fn eq4(qs: &[f32]) -> (f64, f64) {
    let odds: f64 = qs
        .iter()
        .map(|&q| f64::from(q) / (1.0 - f64::from(q)))
        .product();
    (1.0 - 1.0 / (1.0 + odds), odds.ln())
}

proptest! {
    #![proptest_config(config(512))]

    /// The log-odds form: `L ← fuse(L, log_odds(q))`, then `probability(L)`.
    ///
    /// Error bound, per reading `q` with `l = ln(q/(1 − q))` and running sum
    /// `S`: `log_odds` computes `logf(q) − log1pf(−q)`, each within one ulp
    /// (`ε|ln q|`, `ε|ln(1 − q)|`) and the difference rounded (`ε|l|/2`);
    /// `fuse` rounds the sum (`ε|S|/2`). So `|L − S_exact| <= B` with
    /// `B = Σ ε(|ln q| + |ln(1 − q)| + |l| + |S|)` (at most ≈ 4e-5 here).
    /// Then `dp/dL = p(1 − p) <= 1/4` and `probability` errs by at most `2ε`
    /// relative (one ulp in `expf`, two roundings), so
    /// `|p − p_eq4| <= B/4 + 2ε` (at most ≈ 1.1e-5, typically 1e-7).
    #[test]
    fn log_odds_iteration_matches_eq4(qs in away_from_bounds()) {
        let c = Clamp::PAPER;
        let mut acc = 0.0f32;
        let mut bound = 0.0f64;
        let mut s = 0.0f64;
        for &q in &qs {
            acc = c.fuse(acc, log_odds(q).unwrap());
            let qf = f64::from(q);
            let l = (qf / (1.0 - qf)).ln();
            s += l;
            bound += EPS * (qf.ln().abs() + (1.0 - qf).ln().abs() + l.abs() + s.abs());
        }
        let (p_ref, l_ref) = eq4(&qs);
        prop_assert!(
            (f64::from(acc) - l_ref).abs() <= bound,
            "{qs:?}: L = {acc}, Eq. 4 gives {l_ref}, |diff| {:e} > {bound:e}",
            (f64::from(acc) - l_ref).abs()
        );
        let p = f64::from(probability(acc));
        let tol = bound / 4.0 + 2.0 * EPS;
        prop_assert!(tol < 1.2e-5);
        prop_assert!(
            (p - p_ref).abs() <= tol,
            "{qs:?}: p = {p}, Eq. 4 gives {p_ref}, |diff| {:e} > {tol:e}",
            (p - p_ref).abs()
        );
    }

    /// The literal form, `p ← bayes_update(p, q)`, against Eq. 4.
    ///
    /// Evaluated on probabilities, Eq. 5 loses relative accuracy near 0 and
    /// 1, so the bound is in log-odds and depends on the path. One step (with
    /// `o = q/(1 − q) · p/(1 − p)` and `p' = 1 − 1/(1 + o)`): the odds carry
    /// `2.5ε` relative error (five roundings), i.e. `2.5ε` in log-odds;
    /// `1/(1 + o)` is off by `ε` relative, which moves `p'` by `ε(1 − p')`,
    /// i.e. `ε/p'` in log-odds; the final subtraction rounds by `ε/2`
    /// relative: `ε/(2(1 − p'))` in log-odds. Per step we allow
    /// `e = ε(3 + 1/p' + 1/(1 − p'))`, with `p'` the smaller of the exact and
    /// the computed value, and compare `ln(p/(1 − p))` of the f32 result
    /// (evaluated exactly in f64) to Eq. 4's log-odds within `1.1·Σ e` (the
    /// factor covers the first-order linearisation: each `e <= 0.02`).
    #[test]
    fn literal_iteration_matches_eq4(qs in away_from_bounds()) {
        let c = Clamp::PAPER;
        let mut p = 0.5f32;
        let mut bound = 0.0f64;
        for (i, &q) in qs.iter().enumerate() {
            p = bayes_update(p, q, c).unwrap();
            prop_assert!((c.lower()..=c.upper()).contains(&p), "{p}");
            let (p_ref, _) = eq4(&qs[..=i]);
            let pf = f64::from(p);
            let lo = p_ref.min(pf);
            let hi = p_ref.max(pf);
            bound += EPS * (3.0 + 1.0 / lo + 1.0 / (1.0 - hi));
        }
        let (_, l_ref) = eq4(&qs);
        let pf = f64::from(p);
        let l = (pf / (1.0 - pf)).ln();
        prop_assert!(
            (l - l_ref).abs() <= 1.1 * bound,
            "{qs:?}: p = {p}, log-odds {l} vs Eq. 4 {l_ref}: |diff| {:e} > {:e}",
            (l - l_ref).abs(),
            1.1 * bound
        );
    }
}

// ---------------------------------------------------------------------------
// (c) Merging (Eq. 6).
// ---------------------------------------------------------------------------

fn geometry() -> Geometry {
    Geometry::new(0.1, -1.0, 2.0).unwrap()
}

/// A raw log-odds cell well inside the paper's bounds (`|L| <= 3`). `-0.0`
/// is mapped to `+0.0`: both mean 0.5, but `-0.0 + 0.0 = +0.0` would make a
/// bit-exact identity check fail for a reason that is not about Eq. 6.
fn cell() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -3.0f32..3.0,
        1 => Just(0.0f32),
        1 => Just(3.0f32),
        1 => Just(-3.0f32),
    ]
    .prop_map(|l| if l == 0.0 { 0.0 } else { l })
}

fn grids(count: usize) -> impl Strategy<Value = (usize, usize, Vec<Vec<f32>>)> {
    (1usize..=12, 1usize..=12)
        .prop_flat_map(move |(w, h)| (Just(w), Just(h), vec(vec(cell(), w * h), count)))
}

fn bits(cells: &[f32]) -> Vec<u32> {
    cells.iter().map(|l| l.to_bits()).collect()
}

/// `dst ⊕ src` (Eq. 6) on raw buffers, through the public API.
fn merged(dst: &[f32], src: &[f32], w: usize, h: usize, clamp: Clamp) -> Vec<f32> {
    let mut out = dst.to_vec();
    let mut other = src.to_vec();
    let g = geometry();
    let src = GridViewMut::from_slice(&mut other, w, h, g, clamp).unwrap();
    let mut map = GridViewMut::from_slice(&mut out, w, h, g, clamp).unwrap();
    map.merge(&src).unwrap();
    out
}

proptest! {
    #![proptest_config(config(192))]

    /// `a ⊕ b == b ⊕ a` bit for bit, also when the clamp is reached (any
    /// shared clamp: f32 addition is commutative, the clamp is the same).
    #[test]
    fn merge_is_commutative((w, h, g) in grids(2), clamp in clamp()) {
        let ab = merged(&g[0], &g[1], w, h, clamp);
        let ba = merged(&g[1], &g[0], w, h, clamp);
        prop_assert_eq!(bits(&ab), bits(&ba));
    }

    /// `(a ⊕ b) ⊕ c == a ⊕ (b ⊕ c)` to f32 rounding. With `|L| <= 3` no sum
    /// reaches the paper's bounds (`|L| <= 9 < 13.8`), so only rounding
    /// differs: each side rounds two sums, each by at most `ε/2` of a
    /// partial sum bounded by `|a| + |b| + |c|`, so the two sides differ by
    /// at most `2ε(1 + ε)(|a| + |b| + |c|)` (at most 2.2e-6).
    #[test]
    fn merge_is_associative((w, h, g) in grids(3)) {
        let c = Clamp::PAPER;
        let left = merged(&merged(&g[0], &g[1], w, h, c), &g[2], w, h, c);
        let right = merged(&g[0], &merged(&g[1], &g[2], w, h, c), w, h, c);
        for k in 0..w * h {
            let sum_abs = f64::from(g[0][k].abs() + g[1][k].abs() + g[2][k].abs());
            let tol = 2.0 * EPS * (1.0 + EPS) * sum_abs;
            let d = (f64::from(left[k]) - f64::from(right[k])).abs();
            prop_assert!(
                d <= tol,
                "cell {k}: ({} ⊕ {}) ⊕ {} = {} but {} ⊕ ({} ⊕ {}) = {}: {d:e} > {tol:e}",
                g[0][k], g[1][k], g[2][k], left[k], g[0][k], g[1][k], g[2][k], right[k]
            );
        }
    }

    /// The unknown map (every cell 0.5, log-odds 0) is the identity on
    /// either side, bit for bit.
    #[test]
    fn unknown_map_is_the_identity((w, h, g) in grids(1), clamp in clamp()) {
        // Cells must be inside the map's own bounds to be left alone.
        let (lo, hi) = (clamp.lower_log_odds(), clamp.upper_log_odds());
        let a: Vec<f32> = g[0].iter().map(|&l| l.max(lo).min(hi)).collect();
        let unknown = vec![0.0f32; w * h];
        prop_assert_eq!(bits(&merged(&a, &unknown, w, h, clamp)), bits(&a));
        prop_assert_eq!(bits(&merged(&unknown, &a, w, h, clamp)), bits(&a));
    }

    /// Merging a `w × h` window at `(ox, oy)` equals merging a full-size map
    /// that holds the window's cells there and 0.5 elsewhere, bit for bit.
    /// The window's origin is irrelevant (only its cell size must match).
    #[test]
    fn window_merge_is_a_padded_full_merge(
        (bw, bh, big) in grids(1),
        frac in (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0),
        window_cells in vec(cell(), 144),
        window_origin in (-50.0f32..50.0, -50.0f32..50.0),
        clamp in clamp(),
    ) {
        let pick = |f: f64, n: usize| ((f * n as f64) as usize).min(n - 1);
        let (w, h) = (pick(frac.0, bw) + 1, pick(frac.1, bh) + 1);
        let (ox, oy) = (pick(frac.2, bw - w + 1), pick(frac.3, bh - h + 1));
        let mut win = window_cells[..w * h].to_vec();
        let mut padded = vec![0.0f32; bw * bh];
        for y in 0..h {
            for x in 0..w {
                padded[(oy + y) * bw + ox + x] = win[y * w + x];
            }
        }
        let (lo, hi) = (clamp.lower_log_odds(), clamp.upper_log_odds());
        let base: Vec<f32> = big[0].iter().map(|l| l.max(lo).min(hi)).collect();

        let wg = Geometry::new(geometry().cell_size(), window_origin.0, window_origin.1).unwrap();
        let window = GridViewMut::from_slice(&mut win, w, h, wg, clamp).unwrap();
        let mut via_window = base.clone();
        let mut map = GridViewMut::from_slice(&mut via_window, bw, bh, geometry(), clamp).unwrap();
        prop_assert_eq!(map.merge_window(&window, ox, oy), Ok(()));

        let via_full = merged(&base, &padded, bw, bh, clamp);
        prop_assert_eq!(bits(&via_window), bits(&via_full));
    }
}

/// Fill a grid from random readings.
fn filled(
    pattern: &Pattern<N>,
    clamp: Clamp,
    readings: &[((f32, f32, f32), f32)],
) -> Result<Grid<W, H>, TestCaseError> {
    let g = Geometry::new(pattern.cell_size(), 0.0, 0.0).unwrap();
    let mut grid: Grid<W, H> = Grid::with_clamp(g, clamp);
    let (mw, mh) = (W as f32 * g.cell_size(), H as f32 * g.cell_size());
    for &((fx, fy, th), s) in readings {
        let r = grid.update(pattern, Pose::new(fx * mw, fy * mh, th), s);
        prop_assert!(r.is_ok(), "{r:?}");
    }
    Ok(grid)
}

proptest! {
    #![proptest_config(config(48))]

    /// On maps built from readings (cells anywhere in the bounds, often on
    /// them): merging is commutative bit for bit, the result stays in the
    /// bounds, and the unknown map is the identity.
    #[test]
    fn merge_of_filled_maps(
        cs in 0.08f32..0.25,
        clamp in clamp(),
        ra in vec((pose_frac(), reading()), 0..25),
        rb in vec((pose_frac(), reading()), 0..25),
    ) {
        let pattern = Box::new(Pattern::<N>::new(&FieldOfView::POLAROID_6500, cs, 1).unwrap());
        let a = filled(&pattern, clamp, &ra)?;
        let b = filled(&pattern, clamp, &rb)?;
        let mut ab = a.clone();
        ab.merge(&b).unwrap();
        let mut ba = b.clone();
        ba.merge(&a).unwrap();
        prop_assert_eq!(bits(ab.cells()), bits(ba.cells()));
        assert_in_bounds(&ab, "after merge")?;

        let unknown: Grid<W, H> = Grid::with_clamp(a.geometry(), clamp);
        let mut a0 = a.clone();
        a0.merge(&unknown).unwrap();
        prop_assert_eq!(bits(a0.cells()), bits(a.cells()));
    }
}
