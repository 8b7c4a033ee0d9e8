//! The log-line parsers of `cpm-tools` (CARMEN and the sonar log format) on
//! arbitrary bytes: no panic, no hang, every line either a typed error with
//! its line number or a scan whose numbers are what the reader promises
//! (finite pose, readings as measurements the core accepts). Then the paths
//! the replay adds for damaged logs:
//!
//! - the same bytes gzip-compressed and cut at an offset the input chooses
//!   read as exactly the scans of the bytes the decoder recovered, read
//!   plainly (a truncated `.gz` loses nothing before its break), and the
//!   break, if any, names the recovered length as its byte offset;
//! - the no-return decision on the readings (and on a user value taken from
//!   the input) stays consistent: no more no-return readings than readings,
//!   a code is a value that was read, the summary formats;
//! - the pose screen lists each skipped scan once, in line order, among the
//!   scans it was given.

#![no_main]

use std::io::{Cursor, Read, Write};

use cpm_tools::jumps::{JumpRule, PoseScreen};
use cpm_tools::noreturn::{Census, Declared, decide};
use cpm_tools::{Policy, ReadError, carmen, maybe_gz, sonarlog};
use libfuzzer_sys::fuzz_target;

/// The scans (as text, NaN-safe) and the break of a CARMEN reader.
fn scans<R: std::io::BufRead>(input: R) -> (Vec<String>, Option<u64>) {
    let mut out = Vec::new();
    let mut broke = None;
    let reader = carmen::Reader::new(input, carmen::Options::default()).policy(Policy::Skip);
    for (k, item) in reader.enumerate() {
        match item {
            Ok(s) => out.push(format!("{s:?}")),
            Err(ReadError::Broken(b)) => broke = Some(b.byte),
            Err(e) => panic!("under Skip only a break ends the reader: {e}"),
        }
        if k > 100_000 {
            break;
        }
    }
    (out, broke)
}

fuzz_target!(|data: &[u8]| {
    let mut census = Census::new();
    let mut screen = PoseScreen::new(JumpRule::DEFAULT);
    let mut lines = Vec::new();
    for policy in [Policy::Skip, Policy::Stop] {
        let reader = carmen::Reader::new(Cursor::new(data), carmen::Options::default())
            .policy(policy)
            .record_skipped(true);
        for (k, item) in reader.enumerate() {
            if let Ok(scan) = item {
                assert!(scan.pose.is_finite(), "scan {k}: pose {:?}", scan.pose);
                for i in 0..scan.ranges.len() {
                    // Whatever the reading, the core interprets it or says why.
                    let _ = cpm::Reading::new(scan.measurement(i), &cpm::FieldOfView::POLAROID_6500);
                    assert!(scan.beam_angle(i).is_finite());
                }
                if policy == Policy::Skip {
                    for &r in &scan.ranges {
                        census.add(r);
                    }
                    screen.push(
                        scan.line,
                        f64::from(scan.pose.x),
                        f64::from(scan.pose.y),
                        scan.timestamp,
                    );
                    lines.push(scan.line);
                }
            }
            if k > 100_000 {
                break;
            }
        }
        if let Ok(reader) = sonarlog::Reader::new(Cursor::new(data)) {
            for (k, item) in reader.policy(policy).enumerate() {
                if let Ok(frame) = item {
                    assert!(frame.pose.is_finite(), "frame {k}");
                }
                if k > 100_000 {
                    break;
                }
            }
        }
    }

    // No return, decided from what was read.
    let user = data
        .get(..4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .filter(|v| v.is_finite() && *v > 0.0);
    for (declared, user) in [(None, None), (user.map(|value| Declared { value, source: "fuzz" }), None), (None, user)] {
        let d = decide(&census, declared, user);
        assert!(d.no_return_readings <= d.readings, "{d:?}");
        if let Some(c) = d.code {
            assert!(census.count(c) > 0, "{d:?}");
        }
        if let Some(e) = d.longest_echo {
            assert!(!d.rule.is_no_return(e), "{d:?}");
        }
        let _ = d.to_string();
    }

    // Pose jumps: each skipped scan once, in order, among those given.
    let jumps = screen.finish();
    assert!(jumps.windows(2).all(|w| w[0].line < w[1].line), "{jumps:?}");
    assert!(jumps.iter().all(|j| lines.contains(&j.line)));

    // A truncated .gz reads as the bytes it recovers, read plainly.
    let Some((&cut, _)) = data.split_first() else {
        return;
    };
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(data).unwrap_or(());
    let Ok(gz) = enc.finish() else {
        return;
    };
    let at = gz.len() * usize::from(cut) / 255;
    let broken = gz.get(..at.max(2)).unwrap_or(&gz).to_vec();
    let mut recovered = Vec::new();
    let mut d = flate2::read::MultiGzDecoder::new(&broken[..]);
    let mut buf = [0u8; 4096];
    loop {
        match d.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => recovered.extend_from_slice(buf.get(..n).unwrap_or(&[])),
        }
    }
    let Ok(input) = maybe_gz(Cursor::new(broken)) else {
        return;
    };
    let (from_gz, broke) = scans(input);
    let (plain, none) = scans(Cursor::new(recovered.clone()));
    assert!(none.is_none());
    assert_eq!(from_gz, plain, "cut at {at} of {}", gz.len());
    if let Some(byte) = broke {
        assert_eq!(byte, recovered.len() as u64);
    }
});
