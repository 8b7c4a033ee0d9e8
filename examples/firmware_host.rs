//! The firmware's script (`examples/firmware/src/script.rs`, included word
//! for word) run on the host through the crate: prints the `result:` lines
//! that `.ci/firmware` expects the Cortex-M firmwares to print, bit for bit.
//!
//! ```text
//! cargo run --release --example firmware_host -- 64      # map side: 32, 64 or 128
//! cargo run --release --example firmware_host -- 64 p8   # 1-byte cells
//! cargo run --release --example firmware_host -- rolling  # the rolling script (64 x 64, 1-byte cells)
//! cargo run --release --example firmware_host -- roam     # the rolling drive on cpm::roam::RobotEnd
//! ```

use std::io::Write;
use std::process::ExitCode;

#[path = "firmware/src/script.rs"]
#[allow(
    dead_code,
    reason = "the firmware uses more of the formatter than the host"
)]
mod script;

#[path = "firmware/src/rolling.rs"]
mod rolling;

#[path = "firmware/src/roam.rs"]
mod roam;

/// The roaming script (`examples/firmware/src/roam.rs`) on a boxed robot
/// end (64 × 64 1-byte cells, the firmware's outbox and update sizes).
fn run_roam() -> Result<(), cpm::Error> {
    let sop = script::Sop::new(&script::SONAR, script::CELL, 1)?;
    let rig = rolling::rig(&sop).ok_or(cpm::Error::RigFull)?;
    let mut end: Box<roam::End> = Box::new(roam::end());
    let mut tally = roam::Tally::default();
    for k in 0..rolling::CYCLES {
        roam::step(&rig, &mut end, k, &mut tally);
    }
    let mut stdout = std::io::stdout().lock();
    roam::report(&tally, &end, &mut |b| {
        stdout.write_all(b).expect("write to stdout");
    });
    Ok(())
}

/// The rolling script (`examples/firmware/src/rolling.rs`) on a boxed
/// 64 × 64 rolling map of 1-byte cells.
fn run_rolling() -> Result<(), cpm::Error> {
    let sop = script::Sop::new(&script::SONAR, script::CELL, 1)?;
    let rig = rolling::rig(&sop).ok_or(cpm::Error::RigFull)?;
    let mut map: Box<rolling::Rolling<cpm::P8>> = Box::new(cpm::RollingGrid::unplaced());
    map.place(rolling::LATTICE, cpm::Clamp::PAPER);
    let mut tally = rolling::Tally::default();
    for k in 0..rolling::CYCLES {
        rolling::step(&rig, &mut map, k, &mut tally);
    }
    let mut stdout = std::io::stdout().lock();
    rolling::report(&tally, &map, &mut |b| {
        stdout.write_all(b).expect("write to stdout");
    });
    Ok(())
}

fn run<const S: usize, C: cpm::Cell>() -> Result<(), cpm::Error> {
    // Boxed: the same all-zero statics the firmware has, on the heap.
    let mut sop = Box::new(script::Sop::empty());
    let mut map: Box<cpm::Grid<S, S, C>> = Box::new(cpm::Grid::unplaced());
    let mut team: Box<cpm::Grid<S, S, C>> = Box::new(cpm::Grid::unplaced());
    let mut window: Box<script::Window<C>> = Box::new(cpm::Grid::unplaced());
    // The host builds the pattern; a firmware may restore it from values
    // built at compile time, which gives the same pattern bit for bit.
    script::boot(&mut sop, None, &mut map, &mut window, &mut team)?;
    let summary = script::run(&sop, &mut map, &mut window, &mut team);
    let mut stdout = std::io::stdout().lock();
    script::report(&summary, &map, &window, &team, &mut |b| {
        stdout.write_all(b).expect("write to stdout");
    });
    Ok(())
}

fn main() -> ExitCode {
    let side = std::env::args().nth(1).and_then(|a| a.parse().ok());
    let cells = std::env::args().nth(2).unwrap_or_else(|| "f32".to_string());
    if std::env::args().nth(1).as_deref() == Some("roam") {
        return match run_roam() {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("roam failed: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if std::env::args().nth(1).as_deref() == Some("rolling") {
        return match run_rolling() {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("rolling failed: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let done = match (side, cells.as_str()) {
        (Some(32), "f32") => run::<32, f32>(),
        (Some(64), "f32") => run::<64, f32>(),
        (Some(128), "f32") => run::<128, f32>(),
        (Some(32), "p8") => run::<32, cpm::P8>(),
        (Some(64), "p8") => run::<64, cpm::P8>(),
        _ => {
            eprintln!("usage: firmware_host SIDE [CELLS] (32, 64 or 128; f32 or p8)");
            return ExitCode::from(2);
        }
    };
    match done {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("boot failed: {e}");
            ExitCode::FAILURE
        }
    }
}
