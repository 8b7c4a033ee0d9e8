//! Broken variants of the shared CARMEN logs, built here: truncated at
//! random byte offsets, with garbage lines, with a pose outlier, with a
//! header limit that is not a no-return code, with an unusual no-return
//! code. Each rule of the replay is checked on them, mostly by comparing the
//! map bit for bit with the map of the log as it should be read.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use cpm_tools::noreturn::Basis;
use cpm_tools::replay::{self, Options, ReplayError, Report, SkipReason};
use cpm_tools::{BoundsError, LineErrorKind, Policy, ReadError};
use flate2::{Compression, write::GzEncoder};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Scans of each shared log the variants keep (the tests run unoptimised).
const SCANS: usize = 60;

/// The first `SCANS` scans of a shared log as text, or `None` (and a
/// SKIPPED line) when the shared data is not beside the clone.
fn shared_prefix(name: &str) -> Option<String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/carmen")
        .join(name);
    let Ok(file) = std::fs::File::open(&path) else {
        println!("SKIPPED: broken variants of {name} (no ../shared/data)");
        return None;
    };
    let mut text = String::new();
    flate2::read::MultiGzDecoder::new(file)
        .read_to_string(&mut text)
        .unwrap();
    let mut out = String::new();
    let mut scans = 0;
    for line in text.split_inclusive('\n') {
        if line.starts_with("FLASER") {
            if scans == SCANS {
                break;
            }
            scans += 1;
        }
        out.push_str(line);
    }
    Some(out)
}

/// A fresh path in this test process's directory (tests run in parallel:
/// every call gets its own name).
fn temp(name: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("cpm-broken-logs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{k}-{name}"))
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut enc = GzEncoder::new(Vec::new(), Compression::default());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

fn options() -> Options {
    let mut o = Options::default();
    o.settings.cell_size = 0.2;
    o
}

fn replay_bytes(name: &str, bytes: &[u8], options: &Options) -> Result<Report, ReplayError> {
    let path = temp(name);
    std::fs::write(&path, bytes).unwrap();
    let r = replay::run(&path, options, &mut |_, _| {});
    std::fs::remove_file(&path).ok();
    r
}

fn replay_text(name: &str, text: &str) -> Report {
    replay_bytes(name, text.as_bytes(), &options()).unwrap()
}

/// The map's size, placement and every cell's bits.
fn fingerprint(r: &Report) -> (usize, usize, [u32; 3], Vec<u32>) {
    let g = r.map.geometry();
    let v = r.map.view().unwrap();
    (
        v.width(),
        v.height(),
        [
            g.cell_size().to_bits(),
            g.origin_x().to_bits(),
            g.origin_y().to_bits(),
        ],
        v.iter().map(|(_, _, p)| p.to_bits()).collect(),
    )
}

fn same_map(a: &Report, b: &Report, what: &str) {
    let (fa, fb) = (fingerprint(a), fingerprint(b));
    assert_eq!(
        (fa.0, fa.1, fa.2),
        (fb.0, fb.1, fb.2),
        "{what}: map size or placement"
    );
    let differ = fa.3.iter().zip(&fb.3).filter(|(x, y)| x != y).count();
    assert_eq!(differ, 0, "{what}: {differ} cells differ");
}

/// Lines of `text`, for editing.
fn lines(text: &str) -> Vec<String> {
    text.lines().map(str::to_owned).collect()
}

fn join(lines: &[String]) -> String {
    let mut s = lines.join("\n");
    s.push('\n');
    s
}

/// The bytes a reader gets out of a damaged `.gz` before it fails.
fn recovered(gz: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut d = flate2::read::MultiGzDecoder::new(gz);
    let mut buf = [0u8; 4096];
    loop {
        match d.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
    }
    out
}

#[test]
fn a_truncated_gz_maps_everything_before_the_break() {
    let Some(text) = shared_prefix("aces-corrected.log.gz") else {
        return;
    };
    let gz = gzip(text.as_bytes());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let whole = replay_text("whole.log", &text);
    assert!(whole.input_break.is_none());
    // Cut before the first scan: an error that says where.
    match replay_bytes("head.log.gz", &gz[..12], &options()) {
        Err(ReplayError::Read(ReadError::Broken(b))) => {
            assert_eq!((b.line, b.byte), (1, 0), "{b}")
        }
        other => panic!("{:?}", other.map(|r| r.scans)),
    }
    for _ in 0..3 {
        let cut = rng.random_range(gz.len() / 5..gz.len() - 20);
        let broken = &gz[..cut];
        let got = recovered(broken);
        assert!(!got.is_empty() && got.len() < text.len(), "cut {cut}");
        for policy in [Policy::Skip, Policy::Stop] {
            let o = Options {
                policy,
                ..options()
            };
            let r = replay_bytes("cut.log.gz", broken, &o).unwrap();
            let b = r.input_break.clone().expect("a break");
            assert_eq!(b.byte, got.len() as u64, "cut {cut}");
            let whole_lines = got.iter().filter(|&&c| c == b'\n').count();
            let mid = got.last() != Some(&b'\n');
            assert_eq!(b.mid_line, mid, "cut {cut}");
            assert_eq!(b.line, whole_lines + 1, "cut {cut}: {b}");
            assert!(b.to_string().contains(&format!("line {}", b.line)), "{b}");
            assert!(r.scans > 0 && r.scans < whole.scans, "cut {cut}");
            // The same bytes cut cleanly: as plain text and as a whole .gz.
            let plain = replay_bytes("cut.log", &got, &o).unwrap();
            let clean = replay_bytes("clean.log.gz", &gzip(&got), &o).unwrap();
            assert!(plain.input_break.is_none() && clean.input_break.is_none());
            for other in [&plain, &clean] {
                same_map(&r, other, &format!("cut at {cut}"));
                assert_eq!(
                    (r.scans, r.skipped_total),
                    (other.scans, other.skipped_total)
                );
            }
        }
    }
}

#[test]
fn a_half_written_last_line_is_listed_not_misread() {
    let Some(text) = shared_prefix("csail-corrected.log.gz") else {
        return;
    };
    let mut ls = lines(&text);
    let last = ls
        .iter()
        .rposition(|l| l.starts_with("FLASER"))
        .expect("a scan");
    ls.truncate(last + 1);
    let whole = join(&ls);
    let head = join(&ls[..last]);
    // Cut the last scan inside its pose (the readings are whole, the pose
    // is not): it must not be read as a scan at a wrong pose.
    let line = &ls[last];
    let f: Vec<&str> = line.split_whitespace().collect();
    let n: usize = f[1].parse().unwrap();
    let upto: usize = f[..2 + n + 1].iter().map(|s| s.len() + 1).sum::<usize>() + 1;
    let cut = format!("{head}{}", &line[..upto]);
    let r = replay_text("half.log", &cut);
    let clean = replay_text("head.log", &head);
    same_map(&r, &clean, "half-written line");
    assert_eq!(r.scans, clean.scans);
    let s = r.skipped.last().expect("listed");
    assert_eq!(s.line, last + 1);
    assert!(
        matches!(s.reason, SkipReason::Bad(LineErrorKind::HalfWritten { .. })),
        "{s}"
    );
    assert!(s.to_string().contains("half-written"), "{s}");
    assert_eq!(replay_text("whole.log", &whole).scans, clean.scans + 1);
}

#[test]
fn garbage_lines_are_listed_and_change_nothing() {
    let Some(text) = shared_prefix("aces-corrected.log.gz") else {
        return;
    };
    let clean = replay_text("clean.log", &text);
    let mut ls = lines(&text);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let garbage = [
        "FLASER 180 1 2 3".to_string(),
        format!(
            "FLASER 180 {} x 0 0 0 0 0 1 h 1",
            vec!["3.0"; 180].join(" ")
        ),
        "FLASER \u{fffd}\u{fffd} 7".to_string(),
        format!(
            "FLASER 179 {} 1 0 0 0 0 0 1 h 1",
            vec!["3.0"; 179].join(" ")
        ),
        format!(
            "FLASER 180 {} nan 0 0 0 0 0 1 h 1",
            vec!["3.0"; 180].join(" ")
        ),
        "ROBOTLASER1 0 -1.5 3.0 0.01745".to_string(),
        "FLASER".to_string(),
        "FLASER 1e99 1".to_string(),
    ];
    let mut at = Vec::new();
    for g in &garbage {
        let k = rng.random_range(1..ls.len());
        ls.insert(k, g.clone());
        at.iter_mut().for_each(|a: &mut usize| {
            if *a >= k {
                *a += 1;
            }
        });
        at.push(k);
    }
    // Something that is no record at all is ignored, as CARMEN's unknown
    // record types are, and not listed.
    ls.insert(3, "\u{1}\u{2} hello".to_string());
    at.iter_mut().for_each(|a| {
        if *a >= 3 {
            *a += 1;
        }
    });
    let mut want: Vec<usize> = at.iter().map(|a| a + 1).collect();
    want.sort_unstable();
    let r = replay_text("garbage.log", &join(&ls));
    let listed: Vec<usize> = r.skipped.iter().map(|s| s.line).collect();
    assert_eq!(listed, want, "{:?}", r.skipped);
    assert_eq!(
        (r.skipped_lines, r.skipped_total),
        (garbage.len(), garbage.len())
    );
    assert!(
        r.skipped
            .iter()
            .all(|s| matches!(s.reason, SkipReason::Bad(_)) && !s.to_string().is_empty())
    );
    same_map(&r, &clean, "garbage lines");
    assert_eq!(r.scans, clean.scans);
}

/// Line indices (0-based) of the FLASER lines.
fn scan_lines(ls: &[String]) -> Vec<usize> {
    (0..ls.len())
        .filter(|&i| ls[i].starts_with("FLASER"))
        .collect()
}

/// The line with its laser pose moved by `dx` metres.
fn moved(line: &str, dx: f64) -> String {
    let mut f: Vec<String> = line.split_whitespace().map(str::to_owned).collect();
    let n: usize = f[1].parse().unwrap();
    let x: f64 = f[2 + n].parse().unwrap();
    f[2 + n] = format!("{}", x + dx);
    f.join(" ")
}

#[test]
fn a_pose_outlier_is_skipped_and_sizes_nothing() {
    let Some(text) = shared_prefix("csail-corrected.log.gz") else {
        return;
    };
    let ls = lines(&text);
    let scans = scan_lines(&ls);
    for (which, pick) in [("middle", scans.len() / 2), ("first", 0)] {
        let i = scans[pick];
        let mut bad = ls.clone();
        bad[i] = moved(&ls[i], 2000.0);
        let mut without = ls.clone();
        without.remove(i);
        let r = replay_text("outlier.log", &join(&bad));
        let clean = replay_text("without.log", &join(&without));
        assert_eq!(r.pose_jumps.len(), 1, "{which}: {:?}", r.pose_jumps);
        let j = r.pose_jumps[0];
        assert_eq!(j.line, i + 1, "{which}");
        assert!(
            j.distance > 1900.0 && j.distance > j.allowed,
            "{which}: {j:?}"
        );
        if pick > 0 {
            assert_eq!(j.from_line, scans[pick - 1] + 1, "{which}: {j:?}");
        }
        let s = r.skipped.iter().find(|s| s.line == i + 1).expect("listed");
        assert!(s.to_string().contains("pose jump"), "{s}");
        assert_eq!(r.scans + 1, SCANS, "{which}");
        same_map(&r, &clean, which);
    }
    // The rule is a flag: with no check, the outlier sizes the map, which a
    // bound on the map's side refuses, naming the size; a fixed rectangle
    // maps it anyway.
    let i = scans[scans.len() / 2];
    let mut bad = ls.clone();
    bad[i] = moved(&ls[i], 2000.0);
    let off = Options {
        jumps: options().jumps.with_max_speed(f64::INFINITY),
        max_side: 4000,
        ..options()
    };
    match replay_bytes("off.log", join(&bad).as_bytes(), &off) {
        Err(ReplayError::Bounds(e @ BoundsError::TooLarge { limit: 4000, .. })) => {
            assert!(e.to_string().contains("more than 4000"), "{e}")
        }
        other => panic!("{:?}", other.map(|r| r.scans)),
    }
    let clean = replay_text("clean.log", &text);
    let g = clean.map.geometry();
    let rect = [
        f64::from(g.origin_x()) + 0.1,
        f64::from(g.origin_y()) + 0.1,
        f64::from(g.origin_x()) + (clean.map.width() as f64 - 0.5) * 0.2,
        f64::from(g.origin_y()) + (clean.map.height() as f64 - 0.5) * 0.2,
    ];
    let fixed = Options {
        bounds: Some(rect),
        ..off
    };
    let r = replay_bytes("fixed.log", join(&bad).as_bytes(), &fixed).unwrap();
    assert_eq!(
        (r.map.width(), r.map.height()),
        (clean.map.width(), clean.map.height())
    );
    assert!(r.pose_jumps.is_empty());
    assert_eq!(r.scans, SCANS);
}

#[test]
fn a_header_limit_is_a_range_not_a_code() {
    let Some(text) = shared_prefix("csail-corrected.log.gz") else {
        return;
    };
    assert!(text.contains("PARAM robot_front_laser_max 50 "));
    let clean = replay_text("clean.log", &text);
    let limited = text.replace(
        "PARAM robot_front_laser_max 50 ",
        "PARAM robot_front_laser_max 10 ",
    );
    let r = replay_text("limit10.log", &limited);
    let d = r.no_return.clone().unwrap();
    assert_eq!((d.basis, d.code), (Basis::Code, Some(81.91)), "{d}");
    assert!(d.longest_echo.unwrap() > 10.0, "{d}");
    assert_eq!(d.declared.map(|h| h.value), Some(10.0));
    assert!(
        d.warnings
            .iter()
            .any(|w| w.contains("10 m") && w.contains("echoes")),
        "{:?}",
        d.warnings
    );
    // The readings at or above 10 m are echoes: the map is the unmodified
    // log's.
    same_map(&r, &clean, "header limit 10 m");
    assert_eq!(r.echoes, clean.echoes);
    // Forcing the header's value as the maximum reading loses them.
    let mut forced = options();
    forced.carmen.max_reading = Some(10.0);
    let f = replay_bytes("forced.log", limited.as_bytes(), &forced).unwrap();
    assert_eq!(f.no_return.as_ref().unwrap().basis, Basis::User);
    assert!(f.ignored_no_return > r.ignored_no_return);
    assert_ne!(fingerprint(&f).3, fingerprint(&r).3);
}

#[test]
fn an_unusual_no_return_code_is_found() {
    for (name, code) in [
        ("aces-corrected.log.gz", "50"),
        ("csail-corrected.log.gz", "81.91"),
    ] {
        let Some(text) = shared_prefix(name) else {
            return;
        };
        let clean = replay_text("clean.log", &text);
        let mut substituted = 0;
        let odd: Vec<String> = lines(&text)
            .into_iter()
            .map(|l| {
                if !l.starts_with("FLASER") {
                    return l;
                }
                let mut f: Vec<String> = l.split_whitespace().map(str::to_owned).collect();
                let n: usize = f[1].parse().unwrap();
                for r in &mut f[2..2 + n] {
                    if r == code {
                        *r = "32.767".into();
                        substituted += 1;
                    }
                }
                f.join(" ")
            })
            .collect();
        assert!(substituted > 10, "{name}: {substituted}");
        let r = replay_text("odd.log", &join(&odd));
        let d = r.no_return.clone().unwrap();
        assert_eq!(d.code, Some(32.767), "{name}: {d}");
        assert_eq!(d.no_return_readings, substituted, "{name}: {d}");
        assert_eq!(r.ignored_no_return, clean.ignored_no_return, "{name}");
        same_map(&r, &clean, name);
        // Taken as a 32.767 m echo (the reader's rule on its own: readings
        // at or above 50 m), the code would free cones instead.
        let mut old = options();
        old.carmen.max_reading = Some(50.0);
        let o = replay_bytes("old.log", join(&odd).as_bytes(), &old).unwrap();
        assert_eq!(o.ignored_no_return, 0, "{name}");
        assert_ne!(fingerprint(&o).3, fingerprint(&r).3, "{name}");
    }
}

/// What `cpm-replay` prints and exits with on broken variants.
#[test]
fn the_program_says_where_it_stopped() {
    let Some(text) = shared_prefix("aces-corrected.log.gz") else {
        return;
    };
    let gz = gzip(text.as_bytes());
    let log = temp("program-cut.log.gz");
    std::fs::write(&log, &gz[..gz.len() * 2 / 3]).unwrap();
    let out = temp("program-out");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_cpm-replay"))
            .arg(&log)
            .args(["--cell-size", "0.2", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let r = run(&[]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let warning = stdout
        .lines()
        .find(|l| l.starts_with("warning:") && l.contains("breaks off"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(warning.contains(&log.display().to_string()), "{warning}");
    assert!(
        warning.contains("line ") && warning.contains("byte "),
        "{warning}"
    );
    assert!(out.join("map.png").exists() && out.join("map.yaml").exists());
    std::fs::remove_dir_all(&out).ok();
    let r = run(&["--strict"]);
    assert_eq!(
        r.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(
        out.join("map.pgm").exists(),
        "the map is written under --strict too"
    );
    // Skipped lines: the first N in the summary, all in a file.
    let mut ls = lines(&text);
    for k in 0..15 {
        ls.insert(10 + 3 * k, "FLASER 180 1 2".to_string());
    }
    std::fs::write(&log, join(&ls)).unwrap();
    let list = temp("skipped.txt");
    let r = run(&["--list", "4", "--skipped-lines", list.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{stdout}");
    assert_eq!(stdout.matches(": line ").count(), 4, "{stdout}");
    assert!(stdout.contains("11 more"), "{stdout}");
    let all = std::fs::read_to_string(&list).unwrap();
    assert_eq!(all.lines().count(), 15, "{all}");
    assert!(all.starts_with("line 11: truncated"), "{all}");
    let r = run(&["--verbose"]);
    assert_eq!(
        String::from_utf8_lossy(&r.stdout)
            .matches(": line ")
            .count(),
        15
    );
    // Errors name the file.
    let missing = temp("no-such.log");
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_cpm-replay"))
        .arg(&missing)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr.contains(&missing.display().to_string()), "{stderr}");
    let blocked = log.join("out"); // under a file: cannot be created
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_cpm-replay"))
        .arg(&log)
        .args(["--cell-size", "0.2", "--limit", "3", "--out"])
        .arg(&blocked)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr.contains(&blocked.display().to_string()), "{stderr}");
    // Every behaviour is in --help.
    let help = std::process::Command::new(env!("CARGO_BIN_EXE_cpm-replay"))
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    for flag in [
        "--max-speed",
        "--bounds",
        "--max-side",
        "--verbose",
        "--skipped-lines",
        "--list",
        "--strict",
        "--max-reading",
        "no-return code",
        "breaks off",
        "rotation",
        "free-space",
        "Exit status",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
    std::fs::remove_file(&log).ok();
    std::fs::remove_file(&list).ok();
    std::fs::remove_dir_all(&out).ok();
}
