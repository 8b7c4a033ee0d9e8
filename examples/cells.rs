//! What compact cells cost in accuracy: the paper's five-robot experiment
//! mapped with 4-byte (`f32`), 2-byte (`P16`) and 1-byte (`P8`) cells, in one
//! run, on the same readings (the scripted robots do not steer by their
//! maps), with the paper's model and with a certainty floor. Scored against
//! the ground truth, and against the `f32` team map of the same run: the
//! share of its free cells (`p <= 0.3`) and occupied cells (`p >= 0.7`) the
//! compact map classifies the same, and the Brier distance (mean squared
//! difference of the probabilities) over the cells either map observed
//! (`cpm_tools::compare::agreement`).
//!
//! ```text
//! cargo run --release --example cells
//! ```

use cpm::quality::{Quality, Thresholds, assess};
use cpm::{Cell, P8, P16};
use cpm_tools::compare::agreement;
use cpm_tools::sim::scenario::{Config, Simulation};
use cpm_tools::sim::world::World;

type Row = (Quality, usize, Vec<f32>);

fn team<C: Cell>(config: &Config) -> Result<Row, Box<dyn std::error::Error>> {
    let mut sim: Simulation<C> = Simulation::with_cells(config.clone(), World::paper_arena())?;
    sim.run_until(120.0)?;
    sim.exchange()?;
    let (_, w, h) = sim.shape();
    let map = sim.team_map()?;
    Ok((
        assess(&map, &sim.truth(), Thresholds::DEFAULT)?,
        w * h * C::BYTES,
        map.iter().map(|(_, _, p)| p).collect(),
    ))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("team map after 120 s, 5 robots, 128 × 128 cells of 10 cm, seed 1:\n");
    println!(
        "| model | cells | bytes per map | coverage | accuracy | precision | recall | Brier | log-loss | f32 free kept | f32 occupied kept | Brier vs f32 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (model, floor) in [("paper", None), ("certainty floor 0.3", Some(0.3))] {
        let config = Config {
            certainty_floor: floor,
            ..Config::default()
        };
        let rows = [
            ("f32", team::<f32>(&config)?),
            ("P16 (2 B)", team::<P16>(&config)?),
            ("P8 (1 B)", team::<P8>(&config)?),
        ];
        let pct = |x: Option<f32>| x.map_or("–".to_string(), |v| format!("{:.1}%", 100.0 * v));
        let num = |x: Option<f32>, d: usize| x.map_or("–".to_string(), |v| format!("{v:.d$}"));
        let f32_map = rows[0].1.2.clone();
        for (name, (q, bytes, map)) in rows {
            let a = agreement(&f32_map, &map, Thresholds::DEFAULT);
            println!(
                "| {model} | {name} | {bytes} | {} | {} | {} | {} | {} | {} | {:.4} | {:.4} | {:.2e} |",
                pct(q.coverage()),
                pct(q.accuracy()),
                pct(q.precision()),
                pct(q.recall()),
                num(q.brier(), 4),
                num(q.log_loss(), 3),
                a.free_kept,
                a.occupied_kept,
                a.brier,
            );
        }
    }
    Ok(())
}
