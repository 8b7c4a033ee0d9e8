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
