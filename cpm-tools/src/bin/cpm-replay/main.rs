//! `cpm-replay`: map a CARMEN log, a sonar log or a ROS 2 bag (rosbag2
//! MCAP) with `cpm` and write the map as PNG and as a ROS `map_server` PGM +
//! YAML pair, and with `--mcap-out` its growth as an MCAP file.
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
use cpm_tools::mcap_out::{Rates, Recorder};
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
    if args.window.is_some() && args.mcap_out.is_some() {
        return Err(
            "--mcap-out records a fixed map's growth; it cannot be combined with --window".into(),
        );
    }
    let bar = ProgressBar::new(0);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} scans {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let (report, recorded) = match &args.mcap_out {
        None => (
            replay::run(&args.log, &options, &mut progress)
                .map_err(|e| replay_error(&args.log, e))?,
            None,
        ),
        Some(path) => {
            let cannot =
                |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
            let rates = Rates::from_hz(args.map_rate, args.update_rate);
            let mut recorder = Recorder::create(path, rates).map_err(|e| cannot(&e))?;
            let (mut failed, mut last) = (None, 0.0f64);
            let report = replay::run_observed(&args.log, &options, &mut progress, &mut |s, map| {
                last = last.max(s.timestamp);
                if failed.is_none() {
                    failed = recorder.observe(s.timestamp, map).err();
                }
            })
            .map_err(|e| replay_error(&args.log, e))?;
            if let Some(e) = failed {
                return Err(cannot(&e));
            }
            let view = report.map.view().map_err(|e| cannot(&e))?;
            let written = recorder.finish(last, &view).map_err(|e| cannot(&e))?;
            (report, Some((path, written)))
        }
    };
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
    if let Some((path, w)) = recorded {
        println!(
            "wrote: {} ({} maps on /map and /map_grid, {} updates on /map_updates)",
            path.display(),
            w.maps,
            w.updates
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
    if args.check_window {
        let fixed = replay::run(
            &args.log,
            &cpm_tools::replay::Options {
                window: None,
                ..options
            },
            &mut |_, _| {},
        )
        .map_err(|e| replay_error(&args.log, e))?;
        let d = replay::compare(&fixed.map, &report.map, 1e-5)
            .map_err(|e| format!("cannot compare the maps: {e}"))?;
        println!(
            "window vs fixed map: {} of {} cells differ in their bits, {} more than 1e-5 apart, largest difference {:.3e} (fixed replay {:.3} s)",
            d.differing, d.cells, d.beyond, d.max, fixed.total_seconds
        );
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
