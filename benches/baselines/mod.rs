//! What a user would otherwise use, measured in the same benchmark groups as
//! the crate: ray-casting log-odds (`raycast`) and CPM without a precomputed
//! pattern (`nopattern`). OctoMap itself is measured by the separate project
//! in `benches/octomap/`.

pub mod nopattern;
pub mod raycast;
pub mod workload;
