//! A safe wrapper of the C++ shim around OctoMap's `OcTree` (see
//! `shim.cpp`), and the fans of rays the cpm benchmarks' ray-casting baseline
//! casts, so that OctoMap inserts exactly the same rays.

use core::ffi::c_void;

#[path = "../../baselines/raycast.rs"]
#[allow(dead_code, reason = "only the fan is used here")]
pub mod raycast;
#[path = "../../baselines/workload.rs"]
#[allow(dead_code, reason = "only part of the workload is used here")]
pub mod workload;

unsafe extern "C" {
    fn om_new(resolution: f64) -> *mut c_void;
    fn om_free(t: *mut c_void);
    fn om_insert(
        t: *mut c_void,
        xy: *const f32,
        n: usize,
        ox: f32,
        oy: f32,
        maxrange: f64,
        lazy: i32,
    );
    fn om_touched(
        t: *mut c_void,
        xy: *const f32,
        n: usize,
        ox: f32,
        oy: f32,
        maxrange: f64,
    ) -> usize;
    fn om_memory(t: *mut c_void) -> usize;
    fn om_leafs(t: *mut c_void) -> usize;
}

/// An `octomap::OcTree` with OctoMap's default sensor model (hit 0.7, miss
/// 0.4, clamp 0.12 / 0.97), set explicitly.
pub struct OcTree(*mut c_void);

impl OcTree {
    pub fn new(resolution: f64) -> Self {
        // SAFETY: om_new returns a fresh tree owned by this value.
        OcTree(unsafe { om_new(resolution) })
    }

    /// `insertPointCloud(points at z = 0, origin, maxrange, lazy_eval,
    /// discretize = false)`.
    pub fn insert(&mut self, points: &[(f32, f32)], origin: (f32, f32), maxrange: f64, lazy: bool) {
        // SAFETY: (f32, f32) is laid out as two f32; the shim reads 2·n floats.
        unsafe {
            om_insert(
                self.0,
                points.as_ptr().cast(),
                points.len(),
                origin.0,
                origin.1,
                maxrange,
                i32::from(lazy),
            )
        }
    }

    /// The voxels such an insertion updates (OctoMap's `computeUpdate`).
    pub fn touched(&self, points: &[(f32, f32)], origin: (f32, f32), maxrange: f64) -> usize {
        // SAFETY: as in insert; computeUpdate does not modify the tree.
        unsafe {
            om_touched(
                self.0,
                points.as_ptr().cast(),
                points.len(),
                origin.0,
                origin.1,
                maxrange,
            )
        }
    }

    /// `OcTree::memoryUsage()`, bytes.
    pub fn memory(&self) -> usize {
        // SAFETY: valid tree.
        unsafe { om_memory(self.0) }
    }

    /// `OcTree::getNumLeafNodes()`.
    pub fn leafs(&self) -> usize {
        // SAFETY: valid tree.
        unsafe { om_leafs(self.0) }
    }
}

impl Drop for OcTree {
    fn drop(&mut self) {
        // SAFETY: the pointer came from om_new and is freed once.
        unsafe { om_free(self.0) }
    }
}
