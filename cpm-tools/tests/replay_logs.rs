//! Replays of the shared CARMEN logs (first 200 scans each) with the
//! recommended laser setting: the maps must be plausible, score within a
//! stated margin of the ray-casting baseline against the published
//! picture, keep most of their walls, and the program must write its files.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use cpm_tools::carmen::{Options as CarmenOptions, Reader};
use cpm_tools::eval::{self, Fit, Reference};
use cpm_tools::mapio::{self, Class, Occupancy};
use cpm_tools::replay::{self, Options, Settings};

const SCANS: usize = 200;

fn shared_log(name: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/carmen")
        .join(name);
    if path.exists() {
        Some(path)
    } else {
        println!("SKIPPED: replay of {name} (no ../shared/data)");
        None
    }
}

/// Cells holding the end point of an echo within `range`, from the log.
fn endpoint_cells(path: &Path, view: &cpm::GridView<'_>, range: f32) -> HashSet<(usize, usize)> {
    let mut out = HashSet::new();
    for scan in Reader::open(path, CarmenOptions::default())
        .unwrap()
        .take(SCANS)
    {
        let scan = scan.unwrap();
        for (i, &r) in scan.ranges.iter().enumerate() {
            if r >= range || scan.is_no_return(i) {
                continue;
            }
            let a = scan.pose.theta + scan.beam_angle(i);
            let (x, y) = (scan.pose.x + r * a.cos(), scan.pose.y + r * a.sin());
            if let Some(c) = view.cell_of(x, y) {
                out.insert(c);
            }
        }
    }
    out
}

/// Where each published picture lies in the world: the placement that
/// `eval::fit` finds for the whole log's baseline map (docs/REALDATA.md),
/// used here for both maps so that the test needs no search.
fn placement(name: &str) -> Fit {
    let (scale, offset_x, offset_y) = match name {
        "aces-corrected.log.gz" => (0.2930, -27.52, 7.63),
        _ => (0.2407, -9.67, 44.32),
    };
    Fit {
        scale,
        offset_x,
        offset_y,
        rotation: 0.0,
    }
}

/// The recommended setting's F1 may fall this far below the baseline's on
/// the first 200 scans (on whole logs it is above it, `docs/REALDATA.md`;
/// on a short replay fewer walls have been seen twice). Measured: ACES
/// 0.752 vs 0.748 (+0.004), CSAIL 0.774 vs 0.780 (−0.006); the paper's
/// model is far below (whole logs: −0.08 and −0.35).
const F1_MARGIN: f64 = 0.01;
/// Walls kept must be at least this. Measured: ACES 0.899, CSAIL 0.893
/// (the paper's model: 0.633, 0.524).
const WALLS_KEPT: f64 = 0.80;

fn check_log(name: &str) {
    let Some(path) = shared_log(name) else {
        return;
    };
    let options = Options {
        limit: Some(SCANS),
        baseline: true,
        ..Options::default()
    };
    assert_eq!(options.settings, Settings::recommended_laser());
    let report = replay::run(&path, &options, &mut |_, _| {}).unwrap();
    assert_eq!(report.scans, SCANS);
    assert_eq!(report.update_errors, 0);
    assert_eq!(report.skipped_lines, 0);
    assert_eq!(report.bad_beams, 0, "the shared logs have no bad beam");

    // Against the published picture, at one placement for both maps.
    let picture = path.with_file_name(name.replace(".log.gz", ".png"));
    let reference = Reference::open(&picture).unwrap();
    let fit = placement(name);
    let ours = eval::score(&reference, &report.map.view().unwrap(), &fit);
    let base = eval::score(&reference, report.baseline.as_ref().unwrap(), &fit);
    let walls = report.walls;
    println!(
        "{name}: F1 cpm {:.3} (precision {:.3}, recall {:.3}), baseline {:.3} (precision {:.3}, recall {:.3}); walls kept {:.3} ({} of {}), baseline {:.3}",
        ours.f1,
        ours.precision,
        ours.recall,
        base.f1,
        base.precision,
        base.recall,
        walls.share(),
        walls.kept,
        walls.ever,
        report.baseline_walls.unwrap().share()
    );
    assert!(
        ours.f1 >= base.f1 - F1_MARGIN,
        "F1 {:.3} below the baseline's {:.3} by more than {F1_MARGIN}",
        ours.f1,
        base.f1
    );
    assert!(walls.share() >= WALLS_KEPT, "walls kept {:?}", walls);
    // Every cell occupied at the end was seen occupied after some scan: the
    // tracking window misses none.
    assert_eq!(walls.kept, walls.occupied, "{walls:?}");
    // The paper's model keeps far fewer walls on the same scans.
    let paper = Options {
        settings: Settings::paper(),
        ..options
    };
    let p = replay::run(&path, &paper, &mut |_, _| {}).unwrap();
    println!("{name}: paper model walls kept {:.3}", p.walls.share());
    assert!(p.walls.share() < walls.share(), "{:?}", p.walls);

    let view = report.map.view().unwrap();
    let (mut occupied, mut free) = (Vec::new(), 0usize);
    for (ix, iy, p) in view.iter() {
        match Class::of_probability(p) {
            Class::Occupied => occupied.push((ix, iy)),
            Class::Free => free += 1,
            Class::Unknown => {}
        }
    }
    let known = occupied.len() + free;
    let share = occupied.len() as f64 / known as f64;
    println!(
        "{name}: {} x {} cells, {} occupied, {free} free ({:.1}% occupied of known)",
        view.width(),
        view.height(),
        occupied.len(),
        100.0 * share
    );
    // A building seen by a laser: mostly free space, walls a few percent.
    assert!(known > 10_000, "too little mapped: {known}");
    assert!((0.01..0.25).contains(&share), "occupied share {share}");
    // Occupied cells are where the beams ended (within one cell).
    let ends = endpoint_cells(&path, &view, report.pattern_range);
    let near = occupied
        .iter()
        .filter(|&&(ix, iy)| {
            (-1i64..=1).any(|dy| {
                (-1i64..=1).any(|dx| {
                    let c = (ix as i64 + dx, iy as i64 + dy);
                    c.0 >= 0 && c.1 >= 0 && ends.contains(&(c.0 as usize, c.1 as usize))
                })
            })
        })
        .count();
    let near_share = near as f64 / occupied.len() as f64;
    println!(
        "{name}: {:.1}% of occupied cells within one cell of a beam end",
        100.0 * near_share
    );
    assert!(near_share > 0.9, "{near_share}");
    // The robot's own path is free.
    for scan in Reader::open(&path, CarmenOptions::default())
        .unwrap()
        .take(SCANS)
        .step_by(20)
    {
        let s = scan.unwrap();
        let (ix, iy) = view.cell_of(s.pose.x, s.pose.y).unwrap();
        let p = view.probability(ix, iy).unwrap();
        assert!(p < 0.5, "pose cell at {p}");
    }
}

#[test]
fn aces_first_scans() {
    check_log("aces-corrected.log.gz");
}

#[test]
fn csail_first_scans() {
    check_log("csail-corrected.log.gz");
}

#[test]
fn program_writes_the_map_files() {
    let Some(path) = shared_log("aces-corrected.log.gz") else {
        return;
    };
    let out = std::env::temp_dir().join(format!("cpm-replay-test-{}", std::process::id()));
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_cpm-replay"))
        .arg(&path)
        .args([
            "--limit",
            "30",
            "--cell-size",
            "0.2",
            "--no-return",
            "free",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("scans used: 30"), "{stdout}");
    assert!(stdout.contains("ms per scan"), "{stdout}");
    assert!(stdout.contains("walls kept cpm: "), "{stdout}");
    assert!(stdout.contains("0 bad beams skipped"), "{stdout}");
    assert!(
        stdout.contains("settings: no-return=free free=0.48 occupied=0.36 clamp=paper k=2"),
        "{stdout}"
    );
    for f in ["map.png", "map.pgm", "map.yaml"] {
        assert!(stdout.contains(f), "{stdout}");
        assert!(out.join(f).metadata().unwrap().len() > 0, "{f}");
    }
    let back = mapio::read_ros_map(&out.join("map.yaml")).unwrap();
    assert_eq!(back.map.geometry().cell_size(), 0.2);
    std::fs::remove_dir_all(&out).ok();
    // A bad argument is an error message, not a panic.
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_cpm-replay"))
        .arg(&path)
        .args(["--cell-size", "0"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("cpm-replay:"));
    for bad in [
        ["--no-return", "bogus"],
        ["--no-return", "free-up-to=-1"],
        ["--clamp", "0.6,0.9"],
        ["--free-floor", "0.5"],
        ["--oversample", "0"],
        ["--oversample", "9"],
    ] {
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_cpm-replay"))
            .arg(&path)
            .args(bad)
            .args(["--limit", "2", "--out"])
            .arg(std::env::temp_dir().join("cpm-replay-never-written"))
            .output()
            .unwrap();
        assert!(!run.status.success(), "{bad:?}");
        assert!(
            !String::from_utf8_lossy(&run.stderr).contains("panicked"),
            "{bad:?}"
        );
    }
}
