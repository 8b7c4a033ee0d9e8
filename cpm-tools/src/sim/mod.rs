//! A simulator of the paper's experiment (§4.1): polygonal worlds, a sonar
//! model, robots that drive scripted paths or wander, and PNG pictures.
//!
//! std-only, in the workspace's std crate; nothing in the no_std core
//! depends on it. Everything random takes a caller's [`rand::Rng`], so a run
//! is deterministic for a given seed (the tests and examples use
//! `rand_chacha::ChaCha8Rng::seed_from_u64`).
//!
//! - [`world`]: polygons, the arena, ground truth, the exact cone distance;
//! - [`sonar`]: the sonar model (noise, no echo, multipath);
//! - [`robot`]: RC-tank kinematics, scripted and wandering drives, the
//!   overhead-camera tracker;
//! - [`render`]: maps, ground truth and paths as PNG pictures;
//! - [`scenario`]: the paper's experiment, a team of robots mapping a world
//!   and exchanging maps with a team leader;
//! - [`office`]: a 48 m × 32 m office floor and tours of its rooms, for
//!   roaming robots;
//! - [`frames`]: the same team with every robot in its own frame, placed
//!   by the leader from the maps alone.

pub mod frames;
pub mod office;
pub mod render;
pub mod robot;
pub mod scenario;
pub mod sonar;
pub mod world;
