//! Property tests of `cpm::area::cone_square_area` (the `Area(FOV ∩ c)` of
//! the paper's Eq. 1) against independent f64 references.
//!
//! # References
//!
//! - **Dense sampling**: a `k × k` midpoint grid of points in the cell, each
//!   tested for `|p| <= r` and an angular distance to the heading of at most
//!   `alpha / 2` (computed as `atan2(cross, dot)` in f64, so there is no
//!   wrap-around problem for any heading).
//! - **Column integration**: the same set integrated column by column, each
//!   vertical section's length computed in closed form (the section of a
//!   disk by a line is a chord, the half-planes bounding the wedge are linear
//!   in `y`), with many more columns than the 2-D grid can afford.
//!
//! # Tolerances
//!
//! **Sampling error.** `A = cone ∩ cell` is convex (`alpha <= π`). A sample
//! square of side `h = side / k` whose interior the boundary of `A` does not
//! cross is wholly in or wholly out, so its midpoint classifies it exactly;
//! each crossed square is off by at most `h²`. The boundary of a convex set
//! splits into four pieces monotone in `x` and `y`; a monotone piece with
//! extents `Δx, Δy` enters at most `Δx/h + Δy/h + 3` grid squares, and the
//! extents add up to `2·width + 2·height <= 4·side`. So at most `4k + 12`
//! squares are crossed and the 2-D sampling error is at most
//! `(4k + 12)·h² = 4·side²/k + 12·side²/k²`.
//!
//! For the column reference, the section length `g(x)` of a convex set is
//! concave on its support and lies in `[0, side]`, so its total variation is
//! at most `2·side`. The midpoint rule errs by at most `h·osc(g)` on a column
//! inside the support and by at most `h·side` on the (at most two) columns
//! holding an end of the support: in total at most `4·side·h = 4·side²/k`.
//!
//! **f32 error of the implementation** (first-order rounding analysis, with
//! `ε = f32::EPSILON` and `ρ` the distance from the apex to the cell's farthest
//! corner): the Green's-theorem sum has at most ~8 terms of the form
//! `½·cross(a, b)` whose products are up to `ρ²` in size, each rounded
//! (≈ `½ερ²` per term, `4ερ²` in all); the cell's corners `cx − x ± side/2` are
//! rounded (each edge moves by up to `ε(ρ + side)`, changing the area by up to
//! `4·side·ε(ρ + side)`); the wedge's unit vectors come from `sincosf(θ ± α/2)`
//! of a rounded angle (direction error `ε(|θ| + α + 2)`, a sliver of up to
//! `√2·side·ρ` times that per edge). With a factor 2 of safety:
//! `8ερ² + 4ε·side·ρ·(|θ| + α + 8)`. Measured worst case over 2·10⁵ random
//! cells: about `0.85·ερ²`, i.e. an order of magnitude below the allowance.

use cpm::{FieldOfView, Pose, area::cone_square_area};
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

/// One sensor, one cell. All inputs are f32, as the API takes them; the
/// references use exactly these values (converted to f64, which is exact).
#[derive(Debug, Clone, Copy)]
struct Case {
    r: f32,
    alpha: f32,
    side: f32,
    sensor: Pose,
    cx: f32,
    cy: f32,
}

impl Case {
    fn fov(&self) -> FieldOfView {
        FieldOfView::new(self.r, self.alpha, 0.0).expect("valid field of view")
    }

    fn area(&self) -> f64 {
        let a = cone_square_area(&self.fov(), self.sensor, self.cx, self.cy, self.side);
        f64::from(a)
    }

    /// The cell centre relative to the apex, exact in f64.
    fn rel(&self) -> (f64, f64) {
        (
            f64::from(self.cx) - f64::from(self.sensor.x),
            f64::from(self.cy) - f64::from(self.sensor.y),
        )
    }

    fn s(&self) -> f64 {
        f64::from(self.side)
    }

    fn corners(&self) -> [(f64, f64); 4] {
        let (x, y) = self.rel();
        let h = 0.5 * self.s();
        [
            (x - h, y - h),
            (x + h, y - h),
            (x + h, y + h),
            (x - h, y + h),
        ]
    }

    /// Distance from the apex to the farthest corner.
    fn rho(&self) -> f64 {
        self.corners()
            .iter()
            .map(|&(x, y)| x.hypot(y))
            .fold(0.0, f64::max)
    }

    /// Distance from the apex to the nearest point of the cell.
    fn nearest(&self) -> f64 {
        let (x, y) = self.rel();
        let h = 0.5 * self.s();
        let nx = (x.abs() - h).max(0.0);
        let ny = (y.abs() - h).max(0.0);
        nx.hypot(ny)
    }

    /// The f32 rounding allowance derived in the module docs.
    fn f32_tol(&self) -> f64 {
        let rho = self.rho();
        let theta = f64::from(self.sensor.theta).abs();
        let alpha = f64::from(self.alpha);
        EPS * (8.0 * rho * rho + 4.0 * self.s() * rho * (theta + alpha + 8.0))
    }

    /// How far the area of the f32 rectangle the implementation sees can be
    /// from `side²`: each of `cx − x ± side/2` is rounded, so each side
    /// length is off by at most `ε(|rel| + side)`, and the product is rounded.
    fn rect_rounding(&self) -> f64 {
        let (x, y) = self.rel();
        let s = self.s();
        (s + EPS * (x.abs() + s)) * (s + EPS * (y.abs() + s)) * (1.0 + 2.0 * EPS) - s * s
    }

    /// Unit vectors of the wedge's two bounding rays, in f64.
    fn rays(&self) -> ((f64, f64), (f64, f64)) {
        let th = f64::from(self.sensor.theta);
        let half = 0.5 * f64::from(self.alpha);
        let (s0, c0) = (th - half).sin_cos();
        let (s1, c1) = (th + half).sin_cos();
        ((c0, s0), (c1, s1))
    }

    /// Whether `(px, py)` (relative to the apex) is in the closed sector,
    /// by distance and angular distance from the heading.
    fn in_sector(&self, px: f64, py: f64) -> bool {
        let r = f64::from(self.r);
        if px * px + py * py > r * r {
            return false;
        }
        let (sh, ch) = f64::from(self.sensor.theta).sin_cos();
        let cross = ch * py - sh * px;
        let dot = ch * px + sh * py;
        cross.atan2(dot).abs() <= 0.5 * f64::from(self.alpha)
    }

    /// Dense 2-D midpoint sampling with `k × k` points.
    fn sampled(&self, k: usize) -> f64 {
        let s = self.s();
        let h = s / k as f64;
        let (x, y) = self.rel();
        let (x0, y0) = (x - 0.5 * s, y - 0.5 * s);
        let mut inside = 0usize;
        for i in 0..k {
            let px = x0 + (i as f64 + 0.5) * h;
            for j in 0..k {
                let py = y0 + (j as f64 + 0.5) * h;
                inside += usize::from(self.in_sector(px, py));
            }
        }
        inside as f64 * h * h
    }

    /// Length of `{y ∈ [y0, y1] : (x, y) in the sector}`, in closed form.
    fn section(&self, x: f64, y0: f64, y1: f64) -> f64 {
        let r = f64::from(self.r);
        if x.abs() >= r {
            return 0.0;
        }
        let c = (r * r - x * x).sqrt();
        let (mut lo, mut hi) = (y0.max(-c), y1.min(c));
        let (start, end) = self.rays();
        // cross(start, p) >= 0 and cross(p, end) >= 0, i.e. a·y + b >= 0.
        for (a, b) in [(start.0, -start.1 * x), (-end.0, end.1 * x)] {
            if a > 0.0 {
                lo = lo.max(-b / a);
            } else if a < 0.0 {
                hi = hi.min(-b / a);
            } else if b < 0.0 {
                return 0.0;
            }
        }
        (hi - lo).max(0.0)
    }

    /// Column integration with `k` columns (error <= 4·side²/k).
    fn integrated(&self, k: usize) -> f64 {
        let s = self.s();
        let h = s / k as f64;
        let (x, y) = self.rel();
        let (x0, y0, y1) = (x - 0.5 * s, y - 0.5 * s, y + 0.5 * s);
        (0..k)
            .map(|i| self.section(x0 + (i as f64 + 0.5) * h, y0, y1))
            .sum::<f64>()
            * h
    }
}

/// A random case; `mode` picks where the cell lies relative to the cone:
/// anywhere near it, astride the arc, astride a straight edge, or around
/// the apex.
#[allow(clippy::too_many_arguments)]
fn make_case(
    r: f32,
    deg: f32,
    side: f32,
    theta: f32,
    sx: f32,
    sy: f32,
    mode: u8,
    (u, v, w): (f64, f64, f64),
) -> Case {
    let alpha = deg.to_radians().min(core::f32::consts::PI);
    let (rf, af, sf, th) = (
        f64::from(r),
        f64::from(alpha),
        f64::from(side),
        f64::from(theta),
    );
    let polar = |rho: f64, phi: f64| (rho * phi.cos(), rho * phi.sin());
    let (ox, oy) = match mode {
        0 => polar(u * (rf + 2.0 * sf), v * core::f64::consts::TAU),
        1 => polar(
            rf + (2.0 * u - 1.0) * sf,
            th + (2.0 * v - 1.0) * (0.5 * af + sf / rf),
        ),
        2 => {
            let rho = u * rf;
            let edge = if w < 0.5 { -0.5 * af } else { 0.5 * af };
            polar(rho, th + edge + (2.0 * v - 1.0) * sf / rho.max(sf))
        }
        _ => ((2.0 * u - 1.0) * sf, (2.0 * v - 1.0) * sf),
    };
    Case {
        r,
        alpha,
        side,
        sensor: Pose::new(sx, sy, theta),
        cx: (f64::from(sx) + ox) as f32,
        cy: (f64::from(sy) + oy) as f32,
    }
}

fn case() -> impl Strategy<Value = Case> {
    let unit = || 0.0f64..1.0;
    (
        0.2f32..10.0,
        0.5f32..=180.0,
        0.01f32..0.5,
        -4.0 * core::f32::consts::PI..4.0 * core::f32::consts::PI,
        -20.0f32..20.0,
        -20.0f32..20.0,
        0u8..4,
        (unit(), unit(), unit()),
    )
        .prop_map(|(r, deg, side, theta, sx, sy, mode, uvw)| {
            make_case(r, deg, side, theta, sx, sy, mode, uvw)
        })
}

proptest! {
    #![proptest_config(config(192))]

    /// Exact area against a 256 × 256 midpoint sampling of the cell.
    #[test]
    fn matches_dense_sampling(c in case()) {
        const K: usize = 256;
        let exact = c.area();
        let sampled = c.sampled(K);
        let s2 = c.s() * c.s();
        let tol = 4.0 * s2 / K as f64 + 12.0 * s2 / (K * K) as f64 + c.f32_tol();
        prop_assert!(
            (exact - sampled).abs() <= tol,
            "{c:?}: exact {exact:e}, sampled {sampled:e}, |diff| {:e} > tol {tol:e}",
            (exact - sampled).abs()
        );
    }
}

proptest! {
    #![proptest_config(config(256))]

    /// Exact area against column integration with 2^14 columns: the sampling
    /// error (<= 2.4e-4 of the cell) is small enough that the f32 allowance
    /// dominates, so this checks the rounding analysis itself.
    #[test]
    fn matches_column_integration(c in case()) {
        const K: usize = 1 << 14;
        let exact = c.area();
        let reference = c.integrated(K);
        let tol = 4.0 * c.s() * c.s() / K as f64 + c.f32_tol();
        prop_assert!(
            (exact - reference).abs() <= tol,
            "{c:?}: exact {exact:e}, integrated {reference:e}, |diff| {:e} > tol {tol:e}",
            (exact - reference).abs()
        );
    }

    /// `0 <= area <= side²` (the upper bound up to the rounding of the cell's
    /// corners), exactly 0 for cells that miss the disk or lie wholly beyond
    /// one of the wedge's straight edges, and the cell's own area for cells
    /// wholly inside the sector.
    #[test]
    fn bounds_and_exact_cases(c in case()) {
        let a = c.area();
        let s2 = c.s() * c.s();
        prop_assert!(a.is_finite() && a >= 0.0, "{c:?}: {a:e}");
        prop_assert!(a <= s2 + c.rect_rounding(), "{c:?}: {a:e} > side² {s2:e}");

        // Margins far above the f32 rounding of the inputs (≈ 1e-6·ρ).
        let rho = c.rho();
        let margin = 1e-5 * (rho + c.s());
        let r = f64::from(c.r);
        let (start, end) = c.rays();
        let cross = |a: (f64, f64), b: (f64, f64)| a.0 * b.1 - a.1 * b.0;
        let corners = c.corners();
        let beyond_start = corners.iter().all(|&p| cross(start, p) < -margin);
        let beyond_end = corners.iter().all(|&p| cross(p, end) < -margin);
        if c.nearest() > r + margin || beyond_start || beyond_end {
            prop_assert_eq!(a, 0.0, "{:?} is wholly outside the sector", c);
        }
        let wholly_inside = corners.iter().all(|&p| {
            p.0.hypot(p.1) < r - margin && cross(start, p) > margin && cross(p, end) > margin
        });
        if wholly_inside {
            prop_assert!(
                (a - s2).abs() <= c.rect_rounding(),
                "{c:?} is wholly inside: {a:e} vs side² {s2:e}"
            );
        }
    }

    /// The four quarter cells add up to the cell.
    #[test]
    fn quarters_add_up(c in case()) {
        let whole = c.area();
        let q = 0.25 * c.side;
        let quarters: Vec<Case> = [(-q, -q), (q, -q), (q, q), (-q, q)]
            .iter()
            .map(|&(dx, dy)| Case {
                cx: c.cx + dx,
                cy: c.cy + dy,
                side: 0.5 * c.side,
                ..c
            })
            .collect();
        let sum: f64 = quarters.iter().map(Case::area).sum();
        // 1e-5 of the cell, plus the f32 allowance of each of the five calls,
        // plus the rounding of the quarter centres `fl(cx ± side/4)` done
        // here (the quarters need not tile the cell exactly in f32): each
        // centre moves by at most `ε/2·(|cx| + side)` in x (and likewise in
        // y), and moving a square of side `a` by `(tx, ty)` changes its
        // overlap with any set by at most `a(|tx| + |ty|)`: in all, for four
        // quarters of side `side/2`, at most `ε·side·(|cx| + |cy| + 2·side)`
        // (doubled below).
        let s = c.s();
        let (ax, ay) = (f64::from(c.cx).abs(), f64::from(c.cy).abs());
        let tol = 1e-5 * s * s
            + c.f32_tol()
            + quarters.iter().map(Case::f32_tol).sum::<f64>()
            + 2.0 * EPS * s * (ax + ay + 2.0 * s);
        prop_assert!(
            (sum - whole).abs() <= tol,
            "{c:?}: quarters {sum:e}, whole {whole:e}, |diff| {:e} > {tol:e}",
            (sum - whole).abs()
        );
    }
}

proptest! {
    #![proptest_config(config(48))]

    /// Over a tiling of the plane around the sensor that covers the whole
    /// cone, the areas add up to the sector's area `r²·alpha/2`.
    ///
    /// The tiling is exact in f32: the cell size is a multiple of 2⁻¹⁰ m and
    /// the sensor position and every cell centre are multiples of 2⁻¹¹ m
    /// below 2¹³ m, so every centre, every `cx − x` and every corner
    /// `cx − x ± side/2` is representable and neighbouring cells share their
    /// edges exactly (an f32 tiling built from arbitrary centres would have
    /// gaps and overlaps of up to an ulp of the coordinates along every grid
    /// line, which is the test's error, not the implementation's). The
    /// sensor's heading, range and angle are arbitrary.
    ///
    /// Tolerance: a relative 1e-4, plus the representation of the wedge's
    /// edges: they are at `fl(θ ± α/2)`, so the sector the implementation
    /// sees has an opening angle off by up to `2ε(|θ| + α/2) + 4ε`
    /// (`sincosf` included), i.e. an area off by `r²/2` times that. The
    /// per-cell Green's-sum roundings of the cut cells (see the module docs)
    /// are independent and mostly cancel; the largest residual measured over
    /// 3000 random (inexact) tilings after the angle term was 3.7e-5
    /// relative.
    #[test]
    fn tiling_adds_up_to_the_sector(
        r in 0.2f32..10.0,
        deg in 0.5f32..=180.0,
        ratio in 4.0f32..30.0,
        theta in -4.0 * core::f32::consts::PI..4.0 * core::f32::consts::PI,
        sx in -40_960i32..40_960,
        sy in -40_960i32..40_960,
        ox in 0i32..1024,
        oy in 0i32..1024,
    ) {
        const Q: f64 = 1.0 / 2048.0;
        let alpha = deg.to_radians().min(core::f32::consts::PI);
        // side = n · 2⁻¹⁰, n >= 1; half a side is a multiple of 2⁻¹¹.
        let n = (f64::from(r) / f64::from(ratio) * 1024.0).round().max(1.0);
        let s = n / 1024.0;
        let side = s as f32;
        prop_assert_eq!(f64::from(side), s);
        // Sensor at multiples of 2⁻¹¹ within ±20 m; the lattice offset is a
        // multiple of 2⁻¹¹ too (a fraction (ox mod n)/n of a cell).
        let (sxf, syf) = (f64::from(sx) * Q, f64::from(sy) * Q);
        let (oxf, oyf) = (f64::from(ox % n as i32) * Q, f64::from(oy % n as i32) * Q);
        let sensor = Pose::new(sxf as f32, syf as f32, theta);
        prop_assert!(f64::from(sensor.x) == sxf && f64::from(sensor.y) == syf);
        let fov = FieldOfView::new(r, alpha, 0.0).unwrap();
        let m = (f64::from(r) / s).ceil() as i64 + 2;
        let mut total = 0.0f64;
        for i in -m..=m {
            for j in -m..=m {
                let cx = sxf + oxf + i as f64 * s;
                let cy = syf + oyf + j as f64 * s;
                prop_assert!(f64::from(cx as f32) == cx && f64::from(cy as f32) == cy);
                total += f64::from(cone_square_area(&fov, sensor, cx as f32, cy as f32, side));
            }
        }
        let (rf, af) = (f64::from(r), f64::from(alpha));
        let want = 0.5 * rf * rf * af;
        let d_alpha = 2.0 * EPS * (f64::from(theta).abs() + 0.5 * af) + 4.0 * EPS;
        let tol = 1e-4 * want + 0.5 * rf * rf * d_alpha;
        prop_assert!(
            (total - want).abs() <= tol,
            "side {side}: total {total:e} vs r²α/2 {want:e}: |diff| {:e} > {tol:e}",
            (total - want).abs()
        );
    }
}

/// `src/area.rs` documents that the area is within `1e-5` of a cell's area
/// for the paper's sonar at 2 cm cells.
///
/// The case that showed the first implementation (Green's theorem about the
/// apex) off by 1.7e-4 of a cell: the sensor at the origin with heading 0
/// (the pattern's own frame), the 2 cm cell centred at (1.77, −0.31). The cell is
/// wholly inside the disk (its far corner is 1.81 m away) and is cut only by
/// the lower straight edge `y = −tan(α/2)·x`, which crosses it from x0 to x1
/// inside `(y0, y1)`; so the covered area is, in closed form,
/// `∫ (y1 + tan(α/2)·x) dx = y1·(x1 − x0) + tan(α/2)·(x1² − x0²)/2`.
#[test]
fn paper_sonar_2cm_cell_within_documented_1e5_of_cell_area() {
    let fov = FieldOfView::POLAROID_6500;
    let (cx, cy, side) = (1.77f32, -0.31f32, 0.02f32);
    let got = f64::from(cone_square_area(
        &fov,
        Pose::new(0.0, 0.0, 0.0),
        cx,
        cy,
        side,
    ));

    let t = (0.5 * f64::from(fov.angle())).tan();
    let (s, x, y) = (f64::from(side), f64::from(cx), f64::from(cy));
    let (x0, x1, y0, y1) = (x - s / 2.0, x + s / 2.0, y - s / 2.0, y + s / 2.0);
    // Preconditions of the closed form.
    assert!(x1.hypot(y0) < 2.0);
    assert!(-t * x0 < y1 && -t * x1 > y0);
    let exact = y1 * (x1 - x0) + t * (x1 * x1 - x0 * x0) / 2.0;
    // Cross-check the closed form with the column reference (error <= 4e-6
    // of the cell at 2^20 columns).
    let c = Case {
        r: fov.max_range(),
        alpha: fov.angle(),
        side,
        sensor: Pose::new(0.0, 0.0, 0.0),
        cx,
        cy,
    };
    assert!((c.integrated(1 << 20) - exact).abs() <= 4.0 * s * s / f64::from(1u32 << 20));

    let err = (got - exact).abs() / (s * s);
    assert!(
        err < 1e-5,
        "cone_square_area = {got:e}, exact = {exact:e}: error {err:e} of the cell's area \
         (documented: within 1e-5)"
    );
}

/// Measured f32 accuracy of `cone_square_area` for the paper's sonar, in
/// units of the cell's area, against column integration with 2¹⁴ columns
/// (the section length is continuous and piecewise smooth, so the midpoint
/// rule's error is of order side²/k², far below what is measured here).
/// Run: `cargo test --release --test area -- --ignored --nocapture`.
#[test]
#[ignore]
fn report_accuracy() {
    let fov = FieldOfView::POLAROID_6500;
    println!("| cell | sensor frame | max error / cell area | mean |");
    println!("|---|---|---|---|");
    for side in [0.1f32, 0.05, 0.02] {
        for (frame, sx, sy, theta) in [
            ("pattern (0, 0, 0°)", 0.0f32, 0.0f32, 0.0f32),
            ("world (3.7, -2.1, 37°)", 3.7, -2.1, 0.65),
        ] {
            let (mut max, mut sum, mut n) = (0.0f64, 0.0f64, 0usize);
            for k in 0..4000u32 {
                let u = |m: u32| {
                    f64::from((k.wrapping_mul(2_654_435_761).wrapping_add(m * 40_503)) % 10_007)
                        / 10_007.0
                };
                let c = make_case(
                    fov.max_range(),
                    20.0,
                    side,
                    theta,
                    sx,
                    sy,
                    (k % 4) as u8,
                    (u(1), u(2), u(3)),
                );
                let exact = c.integrated(1 << 14);
                if exact <= 0.0 && c.area() <= 0.0 {
                    continue;
                }
                let e = (c.area() - exact).abs() / c.s().powi(2);
                max = max.max(e);
                sum += e;
                n += 1;
            }
            println!(
                "| {:.0} cm | {frame} | {max:.1e} | {:.1e} |",
                side * 100.0,
                sum / n.max(1) as f64
            );
        }
    }
}
