//! The team without a shared frame: a robot whose frame the leader has not
//! placed is kept apart (its map is nowhere in the team map), and a placed
//! robot's map is fused through its estimated frame.

use cpm_tools::sim::frames::{FramedTeam, FramesConfig, Placement};
use cpm_tools::sim::world::World;

/// The paper's scripted loops barely overlap: for the first 40 s every
/// attempt is refused, and the team map is robot 1's map, bit for bit.
#[test]
fn unplaced_robots_are_kept_apart() {
    let config = FramesConfig::default();
    let mut team = FramedTeam::new(config, World::paper_arena()).unwrap();
    team.run_until(40.0).unwrap();
    let members = team.members();
    assert!(matches!(members[0].placement, Placement::Reference));
    for (i, m) in members.iter().enumerate().skip(1) {
        assert!(m.attempts >= 4, "robot {}: {} attempts", i + 1, m.attempts);
        match m.placement {
            Placement::Apart(Some(_)) | Placement::Candidate { .. } => {}
            other => panic!("robot {} placed: {other:?}", i + 1),
        }
    }
    let mine = team.robot_map(0).unwrap();
    let all = team.team_map().unwrap();
    assert_eq!(mine.cells(), all.cells());
    // Robot 2 mapped something, in its own frame, that is not in the team.
    let two = team.robot_map(1).unwrap();
    assert!(two.cells().iter().any(|&p| p != 0.5));
}

/// Wandering robots whose start corners look alike (robots 1-4 start at the
/// same place relative to their corners of the square arena): without the
/// leader's checks, seed 1 placed robots 4 and 2 (at 60 s and 70 s) with
/// their starts on robot 1's start. Every robot the leader places must be where it is
/// (within 0.5 m at the centre of its map's walls and 2°); the others stay
/// apart, out of the team map.
#[test]
fn wandering_look_alikes_are_never_placed_wrongly() {
    use cpm_tools::mapio::Class;
    {
        let seed = 1;
        let config = FramesConfig {
            seed,
            wander: true,
            ..FramesConfig::default()
        };
        let mut team = FramedTeam::new(config, World::paper_arena()).unwrap();
        team.run_until(90.0).unwrap();
        for (i, m) in team.members().iter().enumerate().skip(1) {
            let Placement::Placed { estimate, .. } = m.placement else {
                continue;
            };
            let map = team.robot_map(i).unwrap();
            let g = map.geometry();
            let (mut cx, mut cy, mut n) = (0.0f32, 0.0f32, 0.0f32);
            for iy in 0..map.height() {
                for ix in 0..map.width() {
                    if map.probability(ix, iy).map(Class::of_probability) == Some(Class::Occupied) {
                        cx += g.origin_x() + (ix as f32 + 0.5) * g.cell_size();
                        cy += g.origin_y() + (iy as f32 + 0.5) * g.cell_size();
                        n += 1.0;
                    }
                }
            }
            let c = cpm::Pose::new(cx / n, cy / n, 0.0);
            let (a, b) = (estimate.frame.compose(c), m.frame.compose(c));
            let d = (estimate.frame.theta - m.frame.theta).rem_euclid(std::f32::consts::TAU);
            let turn = d.min(std::f32::consts::TAU - d).to_degrees();
            assert!(
                (a.x - b.x).hypot(a.y - b.y) <= 0.5 && turn <= 2.0,
                "seed {seed}: robot {} placed at {:?}, its frame is {:?}",
                i + 1,
                estimate.frame,
                m.frame
            );
        }
    }
}
