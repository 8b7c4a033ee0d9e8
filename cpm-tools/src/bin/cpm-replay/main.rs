//! `cpm-replay`: map a CARMEN or sonar log with `cpm` and write the map as
//! PNG and as a ROS `map_server` PGM + YAML pair.
//!
//! Rooms: [`args`] (the flags and the replay's options), [`summary`] (what
//! the replay did, what it skipped and why), [`score`] (the maps against a
//! published picture). This file runs them in order and names the file in
//! every error.

#![forbid(unsafe_code)]

mod args;
mod score;
mod summary;

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;

use clap::Parser;
use cpm_tools::replay::{self, ReplayError};
use cpm_tools::{ReadError, mapio};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use args::Args;

/// The map was written, but `--strict` asked for a failure on damage.
/// (Not 2: that is clap's status for a bad command line.)
const EXIT_DAMAGED: u8 = 3;

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("cpm-replay: {e}");
            ExitCode::FAILURE
        }
    }
}

/// An error about `path`, saying which file and what was being done.
fn about(path: &Path, doing: &str) -> impl FnOnce(mapio::MapIoError) -> String {
    let path = path.display().to_string();
    let doing = doing.to_string();
    move |e| format!("cannot {doing} {path}: {e}")
}

fn replay_error(log: &Path, e: ReplayError) -> String {
    match e {
        // The I/O error's message already names the file.
        ReplayError::Read(ReadError::Io(e)) => format!("cannot read the log: {e}"),
        e => format!("{}: {e}", log.display()),
    }
}

fn run(args: Args) -> Result<ExitCode, String> {
    let options = args.options();
    let bar = ProgressBar::new(0);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} scans {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let report = replay::run(&args.log, &options, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .map_err(|e| replay_error(&args.log, e))?;
    bar.finish_and_clear();

    std::fs::create_dir_all(&args.out).map_err(|e| {
        format!(
            "cannot create the output directory {}: {e}",
            args.out.display()
        )
    })?;
    let png = args.out.join("map.png");
    mapio::write_png_file(&report.map, &png).map_err(about(&png, "write"))?;
    let (pgm, yaml) = mapio::write_ros_map(&report.map, &args.out, "map")
        .map_err(about(&args.out.join("map.pgm"), "write the ROS map"))?;

    summary::print(&args, &report);
    if let Some(file) = &args.skipped_lines {
        summary::write_skipped(file, &report)?;
        println!(
            "wrote: {} ({} skipped lines)",
            file.display(),
            report.skipped.len()
        );
    }
    println!("wrote: {}", png.display());
    println!("wrote: {}", pgm.display());
    println!("wrote: {}", yaml.display());
    if let Some(base) = &report.baseline {
        let path = args.out.join("baseline.png");
        mapio::write_png_file(base, &path).map_err(about(&path, "write"))?;
        println!(
            "baseline: {:.3} ms per scan",
            report.baseline_seconds / report.scans.max(1) as f64 * 1e3
        );
        println!("wrote: {}", path.display());
    }
    if let Some(reference) = &args.reference {
        score::print(reference, &report)?;
    }
    let damaged = report.input_break.is_some() || !report.pose_jumps.is_empty();
    Ok(if args.strict && damaged {
        eprintln!(
            "cpm-replay: {}: the map was written, but the log is damaged (--strict): exit status {EXIT_DAMAGED}",
            args.log.display()
        );
        ExitCode::from(EXIT_DAMAGED)
    } else {
        ExitCode::SUCCESS
    })
}
