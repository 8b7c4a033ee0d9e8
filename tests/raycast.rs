//! The ray-casting baseline of the benchmarks (`benches/baselines/raycast.rs`)
//! is a fair comparison only if its fan of rays really covers the cone and
//! updates each cell once per reading. Brute force over random sensors,
//! cell sizes, poses and readings.

mod common;
#[path = "../benches/baselines/raycast.rs"]
#[allow(dead_code, reason = "the benches use the rest")]
mod raycast;

use common::Rng;
use cpm::{FieldOfView, Pose};
use raycast::RayGrid;

/// Signed angle `a − b` in `(−π, π]`.
fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(2.0 * core::f32::consts::PI);
    if d > core::f32::consts::PI {
        d - 2.0 * core::f32::consts::PI
    } else {
        d
    }
}

#[test]
fn fan_touches_every_cell_of_the_cone_once() {
    let fovs = [
        FieldOfView::POLAROID_6500,
        FieldOfView::new(10.0, 1.0f32.to_radians(), 0.05).unwrap(),
        FieldOfView::new(1.5, 90.0f32.to_radians(), 0.0).unwrap(),
    ];
    let mut rng = Rng(7);
    let logit = |p: f32| (p / (1.0 - p)).ln();
    let (hit, miss) = (logit(0.7), logit(0.4));
    for fov in fovs {
        for cs in [0.1f32, 0.05, 0.02, 0.07] {
            if fov.max_range() / cs > 100.0 {
                continue; // keep the brute force small
            }
            let n = (2.0 * fov.max_range() / cs) as usize + 8;
            for case in 0..24 {
                let mut g = RayGrid::new(n, n, cs, (-1.0, 2.0));
                let mid = 0.5 * n as f32 * cs;
                let sensor = Pose::new(
                    -1.0 + mid + (rng.unit_f32() - 0.5) * 4.0 * cs,
                    2.0 + mid + (rng.unit_f32() - 0.5) * 4.0 * cs,
                    if case % 8 == 0 {
                        case as f32 * core::f32::consts::FRAC_PI_4
                    } else {
                        (rng.unit_f32() - 0.5) * 14.0
                    },
                );
                let echo = case % 2 == 1;
                let reading = if echo {
                    fov.min_range() + rng.unit_f32() * (fov.max_range() - fov.min_range())
                } else {
                    fov.max_range()
                };
                let length = if echo { reading } else { fov.max_range() };
                let touched = g.insert(&fov, sensor, reading);
                let mut changed = 0;
                let mut hits = 0;
                for iy in 0..n {
                    for ix in 0..n {
                        let l = g.cells[iy * n + ix];
                        let cx = -1.0 + (ix as f32 + 0.5) * cs - sensor.x;
                        let cy = 2.0 + (iy as f32 + 0.5) * cs - sensor.y;
                        let d = (cx * cx + cy * cy).sqrt();
                        let off = angle_diff(cy.atan2(cx), sensor.theta).abs() - 0.5 * fov.angle();
                        let what =
                            format!("{fov:?} cs={cs} {sensor:?} S={reading} cell ({ix}, {iy})");
                        // Inside the cone (with a rounding margin): touched.
                        if off < -1e-4 && d < length - 1e-4 * cs {
                            assert!(l != 0.0, "missed: {what}");
                        }
                        if l == 0.0 {
                            continue;
                        }
                        changed += 1;
                        // Updated once: exactly one hit or one miss.
                        assert!(l == hit || l == miss, "updated twice: {what} l={l}");
                        hits += usize::from(l == hit);
                        // Near the cone: within a cell of it, not a spray.
                        let beside = if off <= 0.0 {
                            0.0
                        } else {
                            d * off.min(1.5).sin()
                        };
                        assert!(
                            beside <= cs && d <= length + cs,
                            "far from the cone: {what}"
                        );
                        if l == hit {
                            assert!((d - length).abs() <= cs, "hit off the arc: {what}");
                        }
                    }
                }
                assert_eq!(touched, changed, "count");
                assert_eq!(hits > 0, echo, "hits");
            }
        }
    }
}

#[test]
fn repeated_readings_saturate_at_the_clamp() {
    let fov = FieldOfView::POLAROID_6500;
    let mut g = RayGrid::new(64, 64, 0.1, (0.0, 0.0));
    let sensor = Pose::new(3.2, 3.2, 0.3);
    for _ in 0..20 {
        g.insert(&fov, sensor, 1.5);
    }
    let logit = |p: f32| (p / (1.0 - p)).ln();
    let (lo, hi) = (logit(0.12), logit(0.97));
    assert!(g.cells.iter().all(|&l| l >= lo && l <= hi));
    assert!(g.cells.contains(&lo) && g.cells.contains(&hi));
    // Below the minimum range: nothing.
    let before = g.cells.clone();
    assert_eq!(g.insert(&fov, sensor, 0.2), 0);
    assert_eq!(g.cells, before);
}
