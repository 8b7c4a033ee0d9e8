//! The firmware's script (`examples/firmware/src/script.rs`, included word
//! for word) run on the host through the crate: prints the `result:` lines
//! that `.ci/firmware` expects the Cortex-M firmwares to print, bit for bit.
//!
//! ```text
//! cargo run --release --example firmware_host -- 64   # map side: 32, 64 or 128
//! ```

use std::io::Write;
use std::process::ExitCode;

#[path = "firmware/src/script.rs"]
#[allow(
    dead_code,
    reason = "the firmware uses more of the formatter than the host"
)]
mod script;

fn run<const S: usize>() -> Result<(), cpm::Error> {
    // Boxed: the same all-zero statics the firmware has, on the heap.
    let mut sop = Box::new(script::Sop::empty());
    let mut map: Box<cpm::Grid<S, S>> = Box::new(cpm::Grid::unplaced());
    let mut team: Box<cpm::Grid<S, S>> = Box::new(cpm::Grid::unplaced());
    let mut window = Box::new(script::Window::unplaced());
    script::boot(&mut sop, &mut map, &mut window, &mut team)?;
    let summary = script::run(&sop, &mut map, &mut window, &mut team);
    let mut stdout = std::io::stdout().lock();
    script::report(&summary, &map, &window, &team, &mut |b| {
        stdout.write_all(b).expect("write to stdout");
    });
    Ok(())
}

fn main() -> ExitCode {
    let side = std::env::args().nth(1).and_then(|a| a.parse().ok());
    let done = match side {
        Some(32) => run::<32>(),
        Some(64) => run::<64>(),
        Some(128) => run::<128>(),
        _ => {
            eprintln!("usage: firmware_host SIDE (32, 64 or 128)");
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
