//! `--window N`: a log mapped by a robot-centred rolling window paged out
//! to (and in from) a global map must give the fixed replay's map, cell by
//! cell. Tolerance: none while the pattern fits the window (every cone
//! within `N / 2 − 1` cells of the robot): the rolling update writes the
//! fixed grid's bits on the same lattice, and a page-in into an unknown cell
//! restores it exactly, so the stored bits must be equal. A window the
//! pattern does not fit must differ (it cannot hold what lies beyond it):
//! that is what shows the comparison can fail.

use std::path::{Path, PathBuf};

use cpm::{Cell, P8};
use cpm_tools::replay::{self, Options, Settings};

/// A synthetic CARMEN log: a robot drives along the middle of a corridor
/// 22 m × 4 m (walls at x = −1, x = 21, y = ±2), out to x = 20 and back, a
/// scan every 0.1 m, 180 beams over 180° (the reader's symmetric layout,
/// −89.5° to +89.5°). On the way back the cells it mapped on the way out
/// re-enter the window and are paged in.
fn corridor_log(tag: &str) -> PathBuf {
    let (x0, x1, y0, y1) = (-1.0f64, 21.0f64, -2.0f64, 2.0f64);
    let mut text = String::new();
    let mut t = 0.0;
    let mut poses = Vec::new();
    for i in 0..=200 {
        poses.push((f64::from(i) * 0.1, 0.05, 0.0f64));
    }
    for i in (0..=200).rev() {
        poses.push((f64::from(i) * 0.1, -0.05, std::f64::consts::PI));
    }
    for (x, y, th) in poses {
        let mut ranges = Vec::new();
        for b in 0..180 {
            let a = th + (f64::from(b) - 89.5).to_radians();
            let (c, s) = (a.cos(), a.sin());
            let mut r = f64::INFINITY;
            if c > 1e-9 {
                r = r.min((x1 - x) / c);
            }
            if c < -1e-9 {
                r = r.min((x0 - x) / c);
            }
            if s > 1e-9 {
                r = r.min((y1 - y) / s);
            }
            if s < -1e-9 {
                r = r.min((y0 - y) / s);
            }
            ranges.push(format!("{:.3}", r.min(50.0)));
        }
        text += &format!(
            "FLASER 180 {} {x:.3} {y:.3} {th:.5} {x:.3} {y:.3} {th:.5} {t:.2} synthetic {t:.2}\n",
            ranges.join(" ")
        );
        t += 0.2;
    }
    let path = std::env::temp_dir().join(format!(
        "cpm-replay-window-{}-{tag}.log",
        std::process::id()
    ));
    std::fs::write(&path, text).unwrap();
    path
}

fn shared_log(name: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/carmen")
        .join(name);
    if path.exists() {
        Some(path)
    } else {
        println!("SKIPPED: windowed replay of {name} (no ../shared/data)");
        None
    }
}

/// The recommended laser setting with a short range (so that small windows
/// hold the whole pattern, and the test is quick).
fn options(range: f32, limit: Option<usize>, window: Option<usize>) -> Options {
    Options {
        settings: Settings {
            max_range: range,
            ..Settings::recommended_laser()
        },
        limit,
        window,
        ..Options::default()
    }
}

/// Replay `log` fixed and with a window of `n`; the difference, cell by
/// cell, and the paging.
fn fixed_vs_window<C: Cell>(
    log: &Path,
    range: f32,
    limit: Option<usize>,
    n: usize,
) -> (replay::Difference, replay::Paging) {
    let fixed =
        replay::run_with_cells::<C>(log, &options(range, limit, None), &mut |_, _| {}).unwrap();
    let rolled =
        replay::run_with_cells::<C>(log, &options(range, limit, Some(n)), &mut |_, _| {}).unwrap();
    assert_eq!(fixed.scans, rolled.scans);
    assert_eq!(fixed.update_errors, 0);
    assert_eq!(rolled.update_errors, 0, "a scan refused by the window");
    assert_eq!(fixed.map.geometry(), rolled.map.geometry());
    let d = replay::compare(&fixed.map, &rolled.map, 0.0).unwrap();
    (d, rolled.paging.unwrap())
}

#[test]
fn a_window_the_pattern_fits_gives_the_fixed_map_bit_for_bit() {
    let log = corridor_log("fits");
    // 3 m at 0.1 m: 30 cells; a 64-cell window holds 31 on each side.
    let (d, paging) = fixed_vs_window::<f32>(&log, 3.0, None, 64);
    println!("corridor, f32, window 64: {d:?} {paging:?}");
    assert_eq!(d.differing, 0, "{d:?}");
    assert!(paging.paged_out > 1000, "{paging:?}");
    assert!(paging.paged_in > 1000, "nothing re-entered: {paging:?}");
    let (d, paging) = fixed_vs_window::<P8>(&log, 3.0, None, 64);
    println!("corridor, P8, window 64: {d:?} {paging:?}");
    assert_eq!(d.differing, 0, "{d:?}");
    assert!(paging.paged_in > 1000, "{paging:?}");
    std::fs::remove_file(&log).ok();
}

#[test]
fn a_window_too_small_for_the_pattern_loses_what_lies_beyond_it() {
    let log = corridor_log("small");
    // 3 m of range in a 16-cell window (0.8 m each side).
    let (d, _) = fixed_vs_window::<f32>(&log, 3.0, None, 16);
    println!("corridor, window 16: {d:?}");
    assert!(d.differing > 100, "{d:?}");
    assert!(d.max > 0.1, "{d:?}");
    std::fs::remove_file(&log).ok();
}

#[test]
fn a_window_size_not_compiled_in_is_refused() {
    let log = corridor_log("size");
    let e = replay::run(&log, &options(3.0, Some(5), Some(100)), &mut |_, _| {}).unwrap_err();
    assert!(matches!(e, replay::ReplayError::Window(100)), "{e}");
    std::fs::remove_file(&log).ok();
}

#[test]
fn shared_logs_first_scans_through_a_64_cell_window_are_the_fixed_map() {
    for name in ["aces-corrected.log.gz", "csail-corrected.log.gz"] {
        let Some(log) = shared_log(name) else {
            continue;
        };
        let (d, paging) = fixed_vs_window::<f32>(&log, 3.0, Some(150), 64);
        println!("{name}, 150 scans, 3 m, window 64: {d:?} {paging:?}");
        assert_eq!(d.differing, 0, "{name}: {d:?}");
        assert!(paging.paged_out > 0, "{name}: {paging:?}");
    }
}
