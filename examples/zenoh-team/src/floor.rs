//! The office floor of the rolling mode: `cpm_tools::sim::office`, the same
//! 48 m × 32 m floor and robots as `cpm-leader`'s `building` example (two
//! 2.8 m corridors crossing, twelve rooms with 1.2 m doors, five tables).

pub use cpm_tools::sim::office::{building, robot};
