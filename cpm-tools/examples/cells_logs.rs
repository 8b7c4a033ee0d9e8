//! What compact cells cost on real data: both shared CARMEN logs mapped with
//! the recommended laser settings into `f32`, `P16` and `P8` maps, in one
//! run, scored against the published maps at one placement per log (the
//! baseline's own fit, as in `examples/realdata.rs`), and against the `f32`
//! map of the same log: the share of the `f32` map's free cells
//! (`p <= 0.3`) and occupied cells (`p >= 0.7`) that the compact map
//! classifies the same, and the Brier distance (mean squared difference of
//! the probabilities) over the cells either map observed (`p != 0.5`;
//! `cpm_tools::compare::agreement`).
//!
//! ```text
//! cargo run --release -p cpm-tools --example cells_logs
//! ```

use std::path::{Path, PathBuf};

use cpm::quality::Thresholds;
use cpm::{Cell, P8, P16};
use cpm_tools::compare::agreement;
use cpm_tools::eval::{self, Fit, Reference};
use cpm_tools::replay::{self, Options, Settings};

fn replay_as<C: Cell>(log: &Path, settings: Settings, baseline: bool) -> replay::Report<C> {
    let options = Options {
        settings,
        baseline,
        ..Options::default()
    };
    match replay::run_with_cells::<C>(log, &options, &mut |_, _| {}) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cells_logs: {}: {e}", log.display());
            std::process::exit(1);
        }
    }
}

fn row<C: Cell>(
    name: &str,
    log: &Path,
    settings: Settings,
    reference: &Reference,
    fit: &Fit,
    f32_map: &mut Vec<f32>,
) {
    let r = replay_as::<C>(log, settings, false);
    let Ok(view) = r.map.view() else { return };
    let s = eval::score(reference, &view, fit);
    let probs: Vec<f32> = view.iter().map(|(_, _, p)| p).collect();
    if C::BYTES == 4 {
        *f32_map = probs.clone();
    }
    let a = agreement(f32_map, &probs, Thresholds::DEFAULT);
    println!(
        "| {} | {} cm | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.4} | {:.4} | {:.2e} | {} |",
        name,
        (settings.cell_size * 100.0).round(),
        match C::BYTES {
            4 => "f32",
            2 => "P16",
            _ => "P8",
        },
        s.f1,
        s.precision,
        s.recall,
        r.walls.share(),
        a.free_kept,
        a.occupied_kept,
        a.brier,
        r.map.width() * r.map.height() * C::BYTES,
    );
}

fn main() {
    let data = PathBuf::from("../shared/data/carmen");
    if !data.exists() {
        println!("SKIPPED: cells_logs (no ../shared/data/carmen beside the repository)");
        return;
    }
    println!(
        "| log | cell | cells | F1 | precision | recall | walls kept | f32 free kept | f32 occupied kept | Brier vs f32 | map bytes |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for name in ["aces", "csail"] {
        let log = data.join(format!("{name}-corrected.log.gz"));
        let reference = match Reference::open(&data.join(format!("{name}-corrected.png"))) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("cells_logs: {name}: {e}");
                std::process::exit(1);
            }
        };
        for cell in [0.1f32, 0.05] {
            let mut settings = Settings::recommended_laser();
            settings.cell_size = cell;
            // One placement for the three maps: the baseline's own fit.
            let base = replay_as::<f32>(&log, settings, true);
            let Some((fit, _)) = base
                .baseline
                .as_ref()
                .and_then(|b| eval::fit(&reference, b).ok())
            else {
                eprintln!("cells_logs: {name}: no placement found");
                std::process::exit(1);
            };
            let mut f32_map = Vec::new();
            row::<f32>(name, &log, settings, &reference, &fit, &mut f32_map);
            row::<P16>(name, &log, settings, &reference, &fit, &mut f32_map);
            row::<P8>(name, &log, settings, &reference, &fit, &mut f32_map);
        }
    }
}
