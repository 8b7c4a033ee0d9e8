//! How `docs/FRAMES.md` chose `Params::min_free_overlap`: in the
//! simulator's unknown-frames experiment with wandering robots, every pair
//! of robots' maps (fixed, moving) estimated every 10 s for 120 s, each
//! accepted estimate labelled right or wrong (0.5 m at the moving map's
//! walls' centre, 2°), with the free space the two maps share there, as CSV
//! on stdout. Run with the check off so that it sees every estimate:
//!
//! ```sh
//! cargo run --release -p cpm-tools --example frames_pairs -- 24 > pairs.csv
//! ```
use cpm::{GridView, Pose};
use cpm_tools::align::{Params, estimate};
use cpm_tools::mapio::Class;
use cpm_tools::sim::frames::{FramedTeam, FramesConfig};
use cpm_tools::sim::world::World;

fn inverse(t: Pose) -> Pose {
    let (s, c) = t.theta.sin_cos();
    Pose::new(-(c * t.x + s * t.y), s * t.x - c * t.y, -t.theta)
}

fn apply(t: Pose, (x, y): (f32, f32)) -> (f32, f32) {
    let (s, c) = t.theta.sin_cos();
    (c * x - s * y + t.x, s * x + c * y + t.y)
}

fn turn(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

fn centre(m: &GridView) -> (f32, f32) {
    let g = m.geometry();
    let (mut x, mut y, mut n) = (0.0, 0.0, 0.0f32);
    for iy in 0..m.height() {
        for ix in 0..m.width() {
            if m.probability(ix, iy).map(Class::of_probability) == Some(Class::Occupied) {
                x += g.origin_x() + (ix as f32 + 0.5) * g.cell_size();
                y += g.origin_y() + (iy as f32 + 0.5) * g.cell_size();
                n += 1.0;
            }
        }
    }
    (x / n.max(1.0), y / n.max(1.0))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(24);
    let params = Params {
        min_free_overlap: 0.0,
        ..FramesConfig::default().align
    };
    println!("seed,seconds,fixed,moving,result,error_m,error_deg,score,agreement,shared_free_m2");
    for seed in 1..=seeds {
        let config = FramesConfig {
            seed,
            wander: true,
            align_period: 1e6,
            ..FramesConfig::default()
        };
        let mut team = FramedTeam::new(config, World::paper_arena())?;
        let frames: Vec<Pose> = team.members().iter().map(|m| m.frame).collect();
        for step in 1..=12 {
            let t = 10.0 * step as f32;
            team.run_until(t)?;
            for (j, &fj) in frames.iter().enumerate() {
                for (i, &fi) in frames.iter().enumerate() {
                    if i == j {
                        continue;
                    }
                    let (fixed, moving) = (team.robot_map(j)?, team.robot_map(i)?);
                    let truth = inverse(fj).compose(fi);
                    let row = format!("{seed},{t},{},{}", j + 1, i + 1);
                    match estimate(&fixed, &moving, &params) {
                        Ok(e) => {
                            let c = centre(&moving);
                            let (a, b) = (apply(e.frame, c), apply(truth, c));
                            let dm = (a.0 - b.0).hypot(a.1 - b.1);
                            let dh = turn(e.frame.theta, truth.theta).to_degrees();
                            let label = if dm > 0.5 || dh > 2.0 {
                                "wrong"
                            } else {
                                "right"
                            };
                            println!(
                                "{row},{label},{dm:.3},{dh:.2},{:.3},{:.3},{:.2}",
                                e.score, e.agreement, e.shared_free
                            );
                        }
                        Err(r) => {
                            let kind = format!("{r:?}");
                            let kind = kind.split([' ', '(', '{']).next().unwrap_or("");
                            println!("{row},{kind},,,,,");
                        }
                    }
                }
            }
        }
    }
    Ok(())
}
