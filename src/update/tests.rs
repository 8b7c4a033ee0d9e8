//! Tests of the update's rooms: bit-for-bit comparisons between the kinds
//! of scan and run bounds, coverage, clips and state sizes.

use super::*;

/// The one-sided bound test of the microcontrollers' loop (`SKIP`)
/// stores the same bits and counts the same cells as the host's form,
/// for every cell type, cells on and off the bounds (out-of-range and
/// NaN `f32` cells, compact cells' spare top codes), entries inside and
/// outside the cone, trust floors, and `Dc²` in each band of an echo, a
/// free-to and a no-echo reading.
#[test]
fn one_sided_skip_stores_what_the_full_step_stores() {
    use crate::cell::{P8, P16};
    fn check<C: Cell>(cells: &[C], clamp: &Clamp, bits: impl Fn(C) -> u32) {
        let entries = [0.0f32, -0.0, 5e-6, 0.1, 0.25, 0.4999, 0.499_999_97, 0.5];
        let floors = [(0.0f32, 0.0f32), (0.1, 0.2), (0.4999, 0.3), (-0.0, 0.0)];
        // An echo's bands (free ≤ 100, occupied < 400), a free-to
        // reading's (equal) and a no-echo reading's (unbounded).
        let bands = [
            (100i64, 400i64),
            (100, 100),
            (-1, 400),
            (i64::MAX, i64::MAX),
        ];
        let mut skipped = 0;
        for &cell in cells {
            for &o0 in &entries {
                for &fl in &floors {
                    for &(free, occupied) in &bands {
                        let b = FixedBands { free, occupied };
                        for d2 in [0i64, 99, 100, 101, 399, 400, 401, i64::MAX] {
                            let (mut a, mut h) = (cell, cell);
                            let ea = fuse_cell::<C, true>(&mut a, o0, d2, &b, fl, clamp);
                            let eh = fuse_cell::<C, false>(&mut h, o0, d2, &b, fl, clamp);
                            assert_eq!(ea, eh, "{cell:?} {o0} {fl:?} {free} {occupied} {d2}");
                            assert_eq!(
                                bits(a),
                                bits(h),
                                "{cell:?} {o0} {fl:?} {free} {occupied} {d2}"
                            );
                            let on_bound = cell.on_lower(clamp) || cell.on_upper(clamp);
                            skipped += usize::from(ea && on_bound && bits(a) == bits(cell));
                        }
                    }
                }
            }
        }
        // Cells on a bound are among them, so the skip was taken.
        assert!(skipped > 0);
    }
    for clamp in [Clamp::PAPER, Clamp::new(0.02, 0.97).unwrap_or(Clamp::PAPER)] {
        let (lo, hi) = (clamp.lower(), clamp.upper());
        let floats = [
            lo,
            hi,
            0.5,
            0.3,
            0.9,
            0.0,
            1.0,
            -2.0,
            7.0,
            f32::NAN,
            f32::from_bits(lo.to_bits() + 1),
            f32::from_bits(hi.to_bits() - 1),
        ];
        check(&floats, &clamp, f32::to_bits);
        let p8 = [0u8, 1, 100, 127, 128, 253, 254, 255].map(P8);
        check(&p8, &clamp, |c| u32::from(c.0));
        let p16 = [0u16, 1, 32_767, 65_533, 65_534, 65_535].map(P16);
        check(&p16, &clamp, |c| u32::from(c.0));
    }
}

#[test]
fn index_rounding() {
    for (f, fl, ce) in [
        (0.0f32, 0, 0),
        (0.5, 0, 1),
        (-0.5, -1, 0),
        (-1.0, -1, -1),
        (3.0, 3, 3),
        (1e20, 100, 100),
        (f32::NAN, -100, 100),
    ] {
        assert_eq!(floor_index(f, -100, 100), fl, "floor {f}");
        assert_eq!(ceil_index(f, -100, 100), ce, "ceil {f}");
    }
}

/// Every point of the dilated cone lies inside the scanned row interval
/// and row range.
#[test]
fn scan_region_contains_the_dilated_cone() {
    for (theta, half_deg) in [
        (0.0f32, 10.0f32),
        (1.0, 0.5),
        (2.5, 90.0),
        (-2.0, 40.0),
        (3.1, 10.0),
    ] {
        let half = half_deg.to_radians();
        let (hs, hc) = libm::sincosf(half);
        let rot = libm::sincosf(theta);
        let t = 0.07;
        // The range plus the dilation's diagonal, as the scan's radius.
        let planes = bounds((hs, hc), 1.0, t, 2.0 + t * core::f32::consts::SQRT_2, rot);
        let (y_lo, y_hi) = sector_y_extent(2.0, rot, (hs, hc));
        let margin = t * (rot.0.abs() + rot.1.abs());
        for k in 0..=40 {
            let a = -half + 2.0 * half * k as f32 / 40.0;
            for rr in [0.0f32, 0.5, 1.0, 1.999] {
                for (du, dv) in [(0.0, 0.0), (t, t), (-t, t), (t, -t), (-t, -t)] {
                    // Sensor frame point of the dilated cone, to world.
                    let (u, v) = (rr * libm::cosf(a) + du, rr * libm::sinf(a) + dv);
                    let (x, y) = (rot.1 * u - rot.0 * v, rot.0 * u + rot.1 * v);
                    assert!(
                        y >= y_lo - margin - 1e-5 && y <= y_hi + margin + 1e-5,
                        "row {theta} {half_deg} ({u}, {v})"
                    );
                    let (mut lo, mut hi) = (-10.0f32, 10.0f32);
                    assert!(
                        planes.iter().all(|p| p.cut(y, &mut lo, &mut hi)),
                        "plane {theta} {half_deg} ({u}, {v})"
                    );
                    assert!(
                        x >= lo - 1e-5 && x <= hi + 1e-5,
                        "col {theta} {half_deg} ({u}, {v}): {x} not in [{lo}, {hi}]"
                    );
                }
            }
        }
    }
}

/// Brute force: every cell of the map whose centre gets a non-zero value
/// (computed directly at that centre) is changed by the scan, and no
/// other cell is; `updated` and `off_map` count them.
#[test]
fn scan_misses_no_cell() {
    use crate::{Clamp, FieldOfView, Geometry, Pattern};
    let fovs = [
        FieldOfView::POLAROID_6500,
        FieldOfView::new(3.0, 1.0f32.to_radians(), 0.0).unwrap(),
        FieldOfView::new(1.0, core::f32::consts::PI, 0.0).unwrap(),
    ];
    let (mut parallel, mut lattice) = (0, 0);
    for fov in fovs {
        for (cs, k) in [(0.1f32, 1u32), (0.05, 2), (0.07, 3)] {
            let p: Pattern<8000> = Pattern::new(&fov, cs, k).unwrap();
            let pr = p.as_ref();
            let geo = Geometry::new(cs, -0.3, 0.2).unwrap();
            for n in 0..32 {
                let f = n as f32;
                // Some sensors near the map's edges, some headings exact,
                // some along the half-angle (a cone edge exactly along
                // the runs: a half-plane parallel to them).
                let sensor = Pose::new(
                    -0.3 + cs * (3.0 + 37.0 * libm::fabsf(libm::sinf(1.7 * f))),
                    0.2 + cs * (2.0 + 30.0 * libm::fabsf(libm::cosf(2.3 * f))),
                    match n % 8 {
                        0 | 4 => f * core::f32::consts::FRAC_PI_2,
                        1 => 0.5 * fov.angle(),
                        5 => -0.5 * fov.angle(),
                        _ => f * 0.77,
                    },
                );
                for reading in [Reading::NoEcho, Reading::Echo(0.6 * fov.max_range())] {
                    let mut cells = [0.5f32; 48 * 40];
                    let mut grid =
                        GridViewMut::from_slice(&mut cells, 48, 40, geo, Clamp::PAPER).unwrap();
                    let up = apply(&pr, &mut grid, &sensor, reading);
                    let (scan, _, _) = Scan::as_applied(&pr, grid.layout(), &sensor, reading);
                    parallel += scan.counts.whole;
                    lattice += usize::from(scan.lattice.is_some());
                    let mut want = 0;
                    for iy in 0..40i32 {
                        for ix in 0..48i32 {
                            let (line, run) = scan.line_run(ix, iy);
                            let l = scan.value(scan.at(line, run));
                            let changed =
                                grid.view().cells()[iy as usize * 48 + ix as usize] != 0.5;
                            assert_eq!(
                                l != 0.5,
                                changed,
                                "{fov:?} cs={cs} K={k} {sensor:?} {reading:?} cell ({ix}, {iy})"
                            );
                            want += usize::from(l != 0.5);
                        }
                    }
                    assert_eq!(up.updated, want);
                }
            }
        }
    }
    // The headings along the half-angle did give half-planes parallel
    // to the runs (so the line narrowing was checked above), and on a
    // host some scans ran along lattice directions.
    assert!(parallel > 0, "no half-plane parallel to the runs");
    assert_eq!(lattice > 0, LATTICE_RUNS, "{lattice} lattice scans");
}

/// Both kinds of run bounds from the same cuts: no bound dropped from
/// the sorted bounds' slots, and the same runs on each of the lines
/// `-n..=n` once rounded as [`Scan::run_range`] rounds them (the
/// lines the sorted bounds narrow away count as no run); returns how
/// many half-planes were parallel to the runs.
fn bounds_agree(cuts: &[(Side, Lin); 4], n: i32, case: &str) -> usize {
    let mut counts = CutCounts::default();
    let mut sorted_lines = (-n, n);
    let sorted = Sorted::from_cuts(cuts, &mut sorted_lines, &mut counts);
    assert_eq!(counts.dropped, 0, "{case}");
    let in_order = InOrder::from_cuts(cuts, &mut (-n, n), &mut counts);
    let slack = 4 * n / 3;
    let runs = |range: Option<(f32, f32)>| {
        let (lo, hi) = range?;
        let (first, last) = (
            ceil_index(lo, -slack, 2 * n + 5),
            floor_index(hi, -slack - 1, 2 * n + 4),
        );
        (first <= last).then_some((first, last))
    };
    for line in -n..=n {
        let lf = line as f32;
        let kept = (sorted_lines.0..=sorted_lines.1).contains(&line);
        assert_eq!(
            runs(sorted.range(lf).filter(|_| kept)),
            runs(in_order.range(lf)),
            "{case}, line {line}"
        );
    }
    counts.whole
}

/// Each side of the run bounds needs at most its three slots, over
/// headings (exact quarter and eighth turns and the half-angle among
/// them) and cones from 0.02° to 180°, on both scan orientations.
#[test]
fn run_bounds_fit_their_slots() {
    extern crate std;
    use core::f32::consts::{FRAC_PI_4, PI};
    let line0 = (0.35f32, 12.25, 0.1, 10.0);
    let mut parallel = 0;
    for deg in [
        0.02f32, 1.0, 20.0, 59.9, 60.0, 60.1, 90.0, 120.0, 179.9, 180.0,
    ] {
        let half = 0.5 * deg.to_radians();
        let (hs, hc) = sincos(half);
        let mut headings: [f32; 1016] = [0.0; 1016];
        for (k, h) in headings.iter_mut().enumerate() {
            *h = match k {
                0..1000 => -PI + 2.0 * PI * k as f32 / 1000.0,
                1000..1008 => (k as f32 - 1004.0) * FRAC_PI_4,
                1008..1012 => (k as f32 - 1010.0) * FRAC_PI_4 + half,
                _ => (k as f32 - 1014.0) * FRAC_PI_4 - half,
            };
        }
        for theta in headings {
            let (sin, cos) = sincos(theta);
            // As `Scan::new`.
            let along_x = cos.abs() >= sin.abs();
            let rot = if along_x { (sin, cos) } else { (cos, sin) };
            let mirror = if along_x { 1.0 } else { -1.0 };
            let planes = bounds((hs, hc), mirror, 0.075, 2.2, rot);
            let case = std::format!("{deg}° at {theta}");
            let cuts = all_cuts(&planes, line0);
            // The in-order bounds are the cuts as they come.
            let in_order = InOrder::new(&planes, line0, &mut (-30, 30), &mut Default::default());
            assert_eq!(in_order.cuts, cuts, "{case}");
            parallel += bounds_agree(&cuts, 30, &case);
        }
    }
    assert!(parallel > 0, "no half-plane parallel to the runs");
}

/// A lattice scan's cuts fit the sorted bounds' slots too, and both
/// kinds of bounds give the same runs from them (soft-float hosts scan
/// along lattice directions with the in-order bounds, x86 with the
/// sorted ones), over headings within 22.5° of each direction of each
/// lattice (more than [`lattice_scan`] takes) and cones from 0.02° to
/// 180°.
#[test]
fn lattice_cuts_fit_both_kinds_of_bounds() {
    extern crate std;
    let (cs, t, radius) = (0.1f32, 0.1f32, 2.2f32);
    let mut parallel = 0;
    for lattice in LATTICES {
        let towards = libm::atan2f(lattice.d.1 as f32, lattice.d.0 as f32);
        let r = (lattice.d.0 as f32 * cs, lattice.d.1 as f32 * cs);
        let e = (lattice.e.0 as f32 * cs, lattice.e.1 as f32 * cs);
        for deg in [
            0.02f32, 1.0, 20.0, 59.9, 60.0, 60.1, 90.0, 120.0, 179.9, 180.0,
        ] {
            let half = 0.5 * deg.to_radians();
            let (hs, hc) = sincos(half);
            for k in 0..=200 {
                // Both ways along the direction, the half-angle off it
                // either side, and headings up to 22.5° off it.
                let theta = towards
                    + (k % 2) as f32 * core::f32::consts::PI
                    + match k / 2 {
                        0 => 0.0,
                        1 => half,
                        2 => -half,
                        3 => core::f32::consts::PI / 8.0,
                        4 => -core::f32::consts::PI / 8.0,
                        j => (j as f32 / 50.0 - 1.0) * core::f32::consts::PI / 8.0,
                    };
                let rot = sincos(theta);
                let planes = bounds((hs, hc), 1.0, t, radius, rot);
                let p0 = (-1.237f32, 0.581f32);
                let cuts = [0, 1, 2, 3].map(|i| cut_lattice(&planes[i], p0, r, e));
                let case = std::format!("{lattice:?} {deg}° at {theta}");
                parallel += bounds_agree(&cuts, 60, &case);
            }
        }
    }
    // A cone edge along a lattice direction gave a half-plane parallel
    // to the runs.
    assert!(parallel > 0, "no half-plane parallel to the runs");
}

/// The clip of a lattice scan's lines to the map gives exactly the runs
/// whose cells lie on it, and the lines from `l_min` to `l_max` are those
/// that cross it, for each lattice on maps from 3 × 3 cells up.
#[test]
fn lattice_clips_are_the_map() {
    extern crate std;
    use crate::{Clamp, FieldOfView, Geometry, Pattern};
    let fov = FieldOfView::new(3.0, 1.0f32.to_radians(), 0.0).unwrap();
    let p: Pattern<4000> = Pattern::new(&fov, 0.1, 1).unwrap();
    let pr = p.as_ref();
    for (w, h) in [(3usize, 3usize), (7, 5), (4, 9), (12, 12)] {
        let mut cells = [0.5f32; 144];
        let geo = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let grid = GridViewMut::from_slice(&mut cells[..w * h], w, h, geo, Clamp::PAPER).unwrap();
        let sensor = Pose::new(0.11, 0.12, 0.3);
        let bands = Bands::new(Reading::NoEcho, 0.1).unwrap();
        for (k, lattice) in LATTICES.iter().enumerate() {
            let (scan, _, _) =
                Scan::new_lattice(&pr, grid.layout(), &sensor, sincos(0.3), &bands, *lattice);
            assert_eq!(scan.lattice, Some(k as u8));
            let base = lattice.base(scan.run.len);
            let (mut lines, mut cells_seen) = ((i32::MAX, i32::MIN), 0);
            for line in -40..40 {
                let on: std::vec::Vec<i32> = (-40..40)
                    .filter(|&r| {
                        let (ix, iy) = lattice.cell((line, r), base);
                        (0..w as i32).contains(&ix) && (0..h as i32).contains(&iy)
                    })
                    .collect();
                let (a, b) = scan.on_map(line);
                match (on.first(), on.last()) {
                    (Some(&first), Some(&last)) => {
                        assert_eq!((a, b), (first, last), "{lattice:?} {w}x{h} line {line}");
                        assert_eq!(on.len() as i32, last - first + 1);
                        lines = (lines.0.min(line), lines.1.max(line));
                        cells_seen += on.len();
                    }
                    _ => assert!(a > b, "{lattice:?} {w}x{h} line {line}: {a}..={b}"),
                }
            }
            assert_eq!(cells_seen, w * h, "{lattice:?} {w}x{h}");
            assert_eq!(lines, scan.map_lines, "{lattice:?} {w}x{h}");
        }
    }
}

/// Each lattice spans the grid one to one, its run index counts the
/// cells of one axis from 0 (see [`Scan::new_lattice`]), and
/// [`Lattice::line_run`] inverts `base + run·d + line·e`.
#[test]
fn lattices_span_the_grid() {
    for lattice in LATTICES {
        assert_eq!(lattice.det().abs(), 1, "{lattice:?}");
        let (d, e) = (lattice.d, lattice.e);
        let norm = libm::sqrtf((d.0 * d.0 + d.1 * d.1) as f32);
        assert!((norm - lattice.norm).abs() < 1e-6, "{lattice:?}");
        assert_eq!(
            lattice.halves(),
            d.0.abs() == 2 || d.1.abs() == 2,
            "{lattice:?}"
        );
        // The run index counts x or y, as `Scan::new_lattice` assumes.
        assert!(e == (0, 1) || e == (1, 0), "{lattice:?}");
        if e.1 == 0 {
            assert!(-lattice.det() * e.0 > 0, "{lattice:?}");
        }
        let base = (5, 0);
        for iy in -4..9 {
            for ix in -4..9 {
                let (line, run) = lattice.line_run((ix, iy), base);
                assert_eq!(lattice.cell((line, run), base), (ix, iy), "{lattice:?}");
                let centre = lattice.line_of((ix as f32, iy as f32), base);
                assert_eq!(centre, line as f32, "{lattice:?}");
            }
        }
    }
}

/// The cells a scan visits (its runs clipped to the map), counted as
/// `apply` walks them.
fn visited<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &GridViewMut<'_, C>,
    sensor: &Pose,
    reading: Reading,
) -> usize {
    let (scan, first, last) = Scan::as_applied(pattern, grid.layout(), sensor, reading);
    let mut n = 0;
    for line in first..=last {
        if let Some((lo, hi)) = scan.run_range::<false>(line, 0) {
            let (a, b) = scan.on_map(line);
            let (a, b) = (lo.max(a), hi.min(b));
            n += usize::try_from(b - a + 1).unwrap_or(0);
        }
    }
    n
}

/// How many cells a scan visits per cell it changes, over poses all
/// over a map, for narrow and wide cones (both kinds of bounds): the
/// tangents must not loosen the region much beyond the cone (run with
/// `--nocapture` for the figures).
#[test]
fn visited_cells_per_touched_cell() {
    extern crate std;
    use crate::{Clamp, FieldOfView, Geometry, Pattern};
    // (full angle in degrees, the most visited per touched cell).
    for (deg, most) in [
        (1.0f32, 2.4),
        (20.0, 1.5),
        (40.0, 1.35),
        (60.0, 1.35),
        (90.0, 1.35),
        (120.0, 1.3),
        (180.0, 1.35),
    ] {
        let fov = FieldOfView::new(2.0, deg.to_radians(), 0.0).unwrap();
        let p: std::boxed::Box<Pattern<20_000>> =
            std::boxed::Box::new(Pattern::new(&fov, 0.1, 1).unwrap());
        let pr = Pattern::as_ref(&p);
        let mut cells = std::vec![0.5f32; 128 * 128];
        let geo = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut grid = GridViewMut::from_slice(&mut cells, 128, 128, geo, Clamp::PAPER).unwrap();
        let (mut seen, mut touched) = (0, 0);
        for k in 0..500 {
            let t = k as f32;
            let sensor = Pose::new(
                6.4 + 2.0 * libm::sinf(0.37 * t),
                6.4 + 2.0 * libm::cosf(0.53 * t),
                0.71 * t,
            );
            for reading in [Reading::NoEcho, Reading::Echo(1.3)] {
                seen += visited(&pr, &grid, &sensor, reading);
                touched += apply(&pr, &mut grid, &sensor, reading).updated;
            }
        }
        let ratio = seen as f32 / touched as f32;
        std::println!("{deg:5}°: {seen} visited, {touched} changed, {ratio:.3} per changed cell");
        assert!(
            ratio <= most,
            "{deg}°: {ratio} visited per changed cell > {most}"
        );
    }
}

/// A thin beam between an axis and a diagonal is scanned along the
/// lattice direction nearer it, in at least [`LATTICE_MIN_SAVING`]
/// lines fewer than along the axis, on the map of the thin-beam
/// benchmarks, and one nearer the axis than `atan ⅓` along the axis
/// (run with `--nocapture` for the counts).
#[test]
fn lattice_scans_cross_fewer_lines() {
    extern crate std;
    use crate::{Clamp, FieldOfView, Geometry, Pattern};
    let fov = FieldOfView::new(10.0, 1f32.to_radians(), 0.05).unwrap();
    for cs in [0.1f32, 0.05] {
        let p: std::boxed::Box<Pattern<40_000>> =
            std::boxed::Box::new(Pattern::new(&fov, cs, 1).unwrap());
        let pr = Pattern::as_ref(&p);
        let geo = Geometry::new(cs, 0.0, 0.0).unwrap();
        let mut cells = std::vec![0.5f32; 512 * 512];
        let grid = GridViewMut::from_slice(&mut cells, 512, 512, geo, Clamp::PAPER).unwrap();
        let bands = Bands::new(Reading::NoEcho, cs).unwrap();
        // Lines with a run on the map.
        let lines = |(scan, first, last): (Scan<'_>, i32, i32)| {
            (first..=last)
                .filter(|&l| {
                    scan.run_range::<false>(l, 0).is_some_and(|(lo, hi)| {
                        let (a, b) = scan.on_map(l);
                        lo.max(a) <= hi.min(b)
                    })
                })
                .count()
        };
        // 15° is nearer the axis than `atan ⅓`: scanned along the axis.
        for deg in [15.0f32, 22.0, 26.6, 30.0, 37.5, 45.0, 60.0, 120.0, 150.0] {
            let expected = LATTICE_RUNS && deg != 15.0;
            // As the benchmarks place the beam (one from the map's
            // corner, headings into the map).
            let at = if deg > 90.0 {
                512.0 * cs - 0.12 - 2.0 * cs
            } else {
                0.12 + 2.0 * cs
            };
            let sensor = Pose::new(at + 0.013, 0.12 + 2.0 * cs + 0.007, deg.to_radians());
            let rot = sincos(sensor.theta);
            let axis = lines(Scan::new::<false>(&pr, grid.layout(), &sensor, rot, &bands));
            let lattice = use_lattice(&pr, grid.layout(), rot, Reading::NoEcho);
            let (along, kind) = match lattice {
                Some(l) => (
                    lines(Scan::new_lattice(
                        &pr,
                        grid.layout(),
                        &sensor,
                        rot,
                        &bands,
                        l,
                    )),
                    l.d,
                ),
                None => (axis, (1, 0)),
            };
            std::println!(
                "{cs} m cells, {deg}°: {axis} lines along the axis, {along} along {kind:?}"
            );
            assert_eq!(lattice.is_some(), expected, "{cs} {deg}°");
            if expected {
                assert!(along + 8 <= axis, "{cs} {deg}°: {along} against {axis}");
            }
        }
    }
}

/// The two ways of the run loop's `Dc²` ([`DIRECT_D2`]) give the same
/// integers: the first and second differences stay exactly `u² + v²`
/// along runs of coordinates up to the table's fixed-point limit.
#[test]
fn dc2_differences_are_the_squares() {
    let mut x = 0x2545_f491u32;
    let mut next = |limit: i32| {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        (x % (2 * limit as u32)) as i32 - limit
    };
    for _ in 0..2000 {
        // Starts within 2^28 and steps within 2^20: 200 steps stay
        // inside the 2^29 the table allows.
        let (u0, v0) = (next(1 << 28), next(1 << 28));
        let (du, dv) = (next(1 << 20), next(1 << 20));
        let step2 = wide_mul(du, du) + wide_mul(dv, dv);
        let mut d2 = wide_mul(u0, u0) + wide_mul(v0, v0);
        let mut e = 2 * (wide_mul(u0, du) + wide_mul(v0, dv)) + step2;
        let (mut u, mut v) = (u0, v0);
        for _ in 0..200 {
            assert_eq!(
                d2,
                wide_mul(u, u) + wide_mul(v, v),
                "({u0}, {v0}) + k·({du}, {dv})"
            );
            (u, v) = (u + du, v + dv);
            d2 += e;
            e += 2 * step2;
        }
    }
}

/// A scan along each lattice direction changes the same cells to the
/// same bits, and counts the same cells changed and off the map, as the
/// scan along the axis: for thin and wide cones, at headings all round
/// (each scanned every way, whatever `apply` would choose), cell sizes
/// with oversampling, echo, free-to and no-echo readings, and sensors
/// near the map's edges and corners.
#[test]
fn lattice_scans_change_what_axis_scans_change() {
    extern crate std;
    use crate::{Clamp, FieldOfView, Geometry, Pattern};
    let fovs = [
        FieldOfView::new(3.0, 1.0f32.to_radians(), 0.0).unwrap(),
        FieldOfView::new(2.5, 0.02, 0.0).unwrap(),
        FieldOfView::POLAROID_6500,
        FieldOfView::new(1.0, core::f32::consts::PI, 0.0).unwrap(),
    ];
    let (mut compared, mut off, mut worst) = (0, 0, 0);
    for fov in fovs {
        for (cs, k) in [(0.1f32, 1u32), (0.05, 2), (0.07, 3)] {
            let p: std::boxed::Box<Pattern<20_000>> =
                std::boxed::Box::new(Pattern::new(&fov, cs, k).unwrap());
            let pr = Pattern::as_ref(&p);
            let geo = Geometry::new(cs, -0.3, 0.2).unwrap();
            let (w, h) = (56usize, 44usize);
            for n in 0..48 {
                let f = n as f32;
                let sensor = Pose::new(
                    -0.3 + cs * (1.0 + 54.0 * libm::fabsf(libm::sinf(1.3 * f))),
                    0.2 + cs * (1.0 + 42.0 * libm::fabsf(libm::cosf(0.7 * f))),
                    f * 0.131 + if n % 6 == 0 { 0.0 } else { 0.5 * fov.angle() },
                );
                let rotation = sincos(sensor.theta);
                for reading in [
                    Reading::NoEcho,
                    Reading::Echo(0.6 * fov.max_range()),
                    Reading::FreeTo(0.4 * fov.max_range()),
                ] {
                    // Cells already known, so that Eq. 5 is not an identity.
                    let known = || {
                        (0..w * h)
                            .map(|i| 0.05 + 0.9 * ((i * 37 % 101) as f32 / 101.0))
                            .collect::<std::vec::Vec<f32>>()
                    };
                    let mut a = known();
                    let mut ga = GridViewMut::from_slice(&mut a, w, h, geo, Clamp::PAPER).unwrap();
                    let ua = apply_axis(&pr, &mut ga, &sensor, rotation, reading);
                    for lattice in LATTICES {
                        let mut b = known();
                        let mut gb =
                            GridViewMut::from_slice(&mut b, w, h, geo, Clamp::PAPER).unwrap();
                        let ub =
                            apply_on_lattice(&pr, &mut gb, &sensor, rotation, reading, lattice);
                        let case = std::format!(
                            "{lattice:?} {fov:?} cs={cs} K={k} {sensor:?} {reading:?}"
                        );
                        assert_eq!((ua.updated, ua.outcome), (ub.updated, ub.outcome), "{case}");
                        let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
                        assert!(same, "{case}");
                        // The off-map count is the region's. Up to 60° the
                        // cuts close the region, whose edges the two scans
                        // round differently (a cell of the edge may be in
                        // one region and not the other): a few apart. A
                        // wider cone's region is closed across the runs by
                        // the range of lines, which lies across different
                        // axes in the two scans, so the regions, and the
                        // off-map cells they take in beyond the cone,
                        // differ.
                        // Compared for the lattice `lattice_scan` weighs at
                        // this heading, whose runs go within 22.5° of the
                        // cone's axis as the axis scan's do within 45°: the
                        // far end of the region is the tangent in both.
                        // (Across the cone, the lines' range closes it,
                        // short of the tangent.)
                        if fov.angle() <= 60f32.to_radians() && candidate(rotation) == lattice {
                            worst = worst.max(ua.off_map.abs_diff(ub.off_map));
                        }
                    }
                    compared += 1;
                    off += usize::from(ua.off_map > 0);
                }
            }
        }
    }
    // Some of the cones ran off the map.
    std::println!("{compared} compared, {off} off the map, off-map counts at most {worst} apart");
    assert!(off > compared / 10, "{off} of {compared} off the map");
    assert!(worst <= 4, "off-map counts {worst} apart");
}

#[test]
fn scan_state_is_small() {
    let size = size_of::<Scan<'static>>();
    extern crate std;
    std::println!("Scan: {size} bytes");
    assert!(size < 256, "{size}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 96, failure_persistence: None, ..Default::default() })]

    /// The brute-force comparison of [`scan_misses_no_cell`] for random
    /// sensors, cell sizes, oversampling, poses and readings.
    #[test]
    fn scan_misses_no_cell_anywhere(
        r in 0.1f32..4.0,
        deg in 0.5f32..180.0,
        cs_frac in 0.01f32..0.4,
        k in 1u32..=4,
        (fx, fy) in (-0.2f32..1.2, -0.2f32..1.2),
        theta in -7.0f32..7.0,
        echo in proptest::option::of(0.0f32..1.0),
    ) {
        extern crate std;
        use crate::{Clamp, FieldOfView, Geometry, Pattern};
        let fov = FieldOfView::new(r, deg.to_radians().min(core::f32::consts::PI), 0.0).unwrap();
        let cs = (r * cs_frac).max(0.01);
        let mut p: std::boxed::Box<Pattern<20_000>> = std::boxed::Box::new(Pattern::empty());
        proptest::prop_assume!(p.build(&fov, cs, k).is_ok());
        let pr = Pattern::as_ref(&p);
        const W: usize = 72;
        const H: usize = 64;
        let geo = Geometry::new(cs, -1.0, 0.5).unwrap();
        // Poses from a little off the map to a little beyond it.
        let sensor = Pose::new(-1.0 + fx * W as f32 * cs, 0.5 + fy * H as f32 * cs, theta);
        let reading = match echo {
            Some(e) => Reading::Echo(e * r),
            None => Reading::NoEcho,
        };
        let mut cells = std::vec![0.5f32; W * H];
        let mut grid = GridViewMut::from_slice(&mut cells, W, H, geo, Clamp::PAPER).unwrap();
        let up = apply(&pr, &mut grid, &sensor, reading);
        let (scan, _, _) = Scan::as_applied(&pr, grid.layout(), &sensor, reading);
        let mut want = 0;
        for iy in 0..H as i32 {
            for ix in 0..W as i32 {
                let (line, run) = scan.line_run(ix, iy);
                let l = scan.value(scan.at(line, run));
                let changed = grid.view().cells()[iy as usize * W + ix as usize] != 0.5;
                proptest::prop_assert_eq!(l != 0.5, changed, "cell ({}, {})", ix, iy);
                want += usize::from(l != 0.5);
            }
        }
        proptest::prop_assert_eq!(up.updated, want);
    }
}

/// A rolling window's scan by [`rect_pass`] (the lines in one of the
/// window's rectangles, each line's run in it or handed to `ring_line`)
/// stores the same bits and counts the same cells, on and off the window,
/// as [`ring_passes`] everywhere: random windows (turned rings, odd sizes,
/// far from global 0), sensors inside, near and outside the window, every
/// heading, echoes, free-to and no-echo readings, f32 and P8 cells. Each
/// kind of line is taken: in its rectangle, off the window, across the
/// run axis's seam; and scans that straddle the line axis's seam.
#[test]
fn rect_pass_stores_what_ring_passes_stores() {
    extern crate std;
    use crate::cell::P8;
    use crate::grid::Layout;
    use crate::{FieldOfView, Geometry, Pattern};
    use std::vec::Vec;
    fn run<C: Cell>(init: impl Fn(usize) -> C, bits: impl Fn(C) -> u32, seed: u64) -> [usize; 4] {
        let sonar = FieldOfView::new(2.0, 0.26, 0.05).unwrap_or(FieldOfView::POLAROID_6500);
        let p: std::boxed::Box<Pattern<4000>> =
            std::boxed::Box::new(Pattern::new(&sonar, 0.1, 1).unwrap());
        let pr = Pattern::as_ref(&p);
        let mut rng = bounds::tests::stream(seed);
        let mut next = move |n: u64| rng.next().map_or(0, |v| v % n) as i32;
        // Lines in their rectangle, off the window, across the run seam;
        // scans across the line seam (no rectangle).
        let mut kinds = [0usize; 4];
        for _ in 0..400 {
            let (w, h) = (16 + next(60) as usize, 16 + next(60) as usize);
            let window = (next(2000) - 1000, next(2000) - 1000);
            let ring = (next(w as u64) as usize, next(h as u64) as usize);
            let geometry = Geometry::new(0.1, -3.7, 12.3).unwrap();
            let layout = Layout {
                width: w,
                height: h,
                geometry,
                clamp: Clamp::PAPER,
                window,
                ring,
            };
            let mut a: Vec<C> = (0..w * h).map(&init).collect();
            let mut b = a.clone();
            for _ in 0..8 {
                // Sensors up to 3 m (30 cells) outside the window.
                let x = -3.7
                    + 0.1 * (window.0 as f32 - 30.0)
                    + 0.1 * next((w as u64 + 60) * 10) as f32 / 10.0;
                let y = 12.3
                    + 0.1 * (window.1 as f32 - 30.0)
                    + 0.1 * next((h as u64 + 60) * 10) as f32 / 10.0;
                let theta = next(6284) as f32 / 1000.0 - core::f32::consts::PI;
                let sensor = Pose::new(x, y, theta);
                let reading = match next(3) {
                    0 => Reading::Echo(0.1 + next(190) as f32 / 100.0),
                    1 => Reading::FreeTo(0.1 + next(190) as f32 / 100.0),
                    _ => Reading::NoEcho,
                };
                let rotation = sincos(theta);
                let ua = {
                    let mut g = GridViewMut::ring(&mut a, layout);
                    apply_axis_ring::<C, true>(&pr, &mut g, &sensor, rotation, reading)
                };
                let ub = {
                    let mut g = GridViewMut::ring(&mut b, layout);
                    apply_axis_ring::<C, false>(&pr, &mut g, &sensor, rotation, reading)
                };
                assert_eq!(ua, ub, "{w}x{h} {window:?} {ring:?} {sensor:?} {reading:?}");
                for (k, (ca, cb)) in a.iter().zip(&b).enumerate() {
                    assert_eq!(
                        bits(*ca),
                        bits(*cb),
                        "cell {k}: {w}x{h} {window:?} {ring:?} {sensor:?} {reading:?}"
                    );
                }
                // Which kinds of line the scan had.
                let Some(bands) = Bands::new(reading, 0.1) else {
                    continue;
                };
                let (scan, first, last) =
                    Scan::new::<true>(&pr, &layout, &sensor, rotation, &bands);
                let along_x = scan.run.stride == 1;
                let offsets = (
                    axis_offsets(&layout, along_x),
                    ring_offsets(&layout, along_x),
                );
                let Some(rect) = Rect::of(&scan, (first, last), offsets) else {
                    kinds[3] += 1;
                    continue;
                };
                let (run_lo, run_last) = ((offsets.0).0, (offsets.0).0 + scan.run.len - 1);
                for line in first..=last {
                    let Some((lo, hi)) = scan.run_range::<true>(line, run_lo) else {
                        continue;
                    };
                    if lo >= rect.run.0 && hi <= rect.run.1 {
                        kinds[0] += 1;
                    } else if lo < run_lo || hi > run_last {
                        kinds[1] += 1;
                    } else {
                        kinds[2] += 1;
                    }
                }
            }
        }
        kinds
    }
    for kinds in [
        run::<f32>(
            |k| 0.05 + 0.9 * ((k * 37 % 101) as f32 / 100.0),
            f32::to_bits,
            0x2545_f491_4f6c_dd1d,
        ),
        run::<P8>(
            |k| P8((k * 37 % 255) as u8),
            |c| u32::from(c.0),
            0x9e37_79b9_7f4a_7c15,
        ),
    ] {
        assert!(kinds.iter().all(|&k| k > 0), "{kinds:?}");
    }
}
