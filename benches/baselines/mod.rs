//! What a user would otherwise use, measured in the same benchmark groups as
//! the crate: ray-casting log-odds (`raycast`) and CPM without a precomputed
//! pattern (`nopattern`). OctoMap itself is measured by the separate project
//! in `benches/octomap/`. `workload` holds the poses and readings every
//! benchmark applies; `laserlog` the real-laser scans (from the shared
//! CARMEN log beside the repository).

pub mod laserlog;
pub mod nopattern;
pub mod raycast;
pub mod workload;
