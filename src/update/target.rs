//! The target-specific choices of the update, in one place: which run
//! bounds a line takes ([`Cuts`]), whether thin cones may be scanned along
//! lattice directions ([`LATTICE_RUNS`]), whether a fixed grid has its own
//! copy of the axis line loop ([`FIXED_GRID_COPY`]), and how the run loop
//! forms a cell's `Dc²` ([`DIRECT_D2`]). The skip of cells stored on a bound is
//! [`crate::bayes::SKIP_BOUND_CELLS`], beside the Bayes rule it skips; the
//! float-to-index conversions are in `float`. Each choice is measured where
//! it is made; every target stores the same bits.

/// The run bounds of this target: [`InOrder`] on a microcontroller or a
/// core without an FPU, [`Sorted`] on hosted targets with one.
#[cfg(not(any(
    target_os = "none",
    target_arch = "riscv32",
    target_arch = "riscv64",
    all(target_arch = "arm", not(target_abi = "eabihf"))
)))]
pub(super) type Cuts = super::bounds::Sorted;
/// The run bounds of this target (see the other definition).
#[cfg(any(
    target_os = "none",
    target_arch = "riscv32",
    target_arch = "riscv64",
    all(target_arch = "arm", not(target_abi = "eabihf"))
))]
pub(super) type Cuts = super::bounds::InOrder;

/// Whether a scan may run along a lattice direction of the grid other than
/// an axis ([`Scan::new_lattice`]): on hosted targets. Not on
/// microcontrollers: with scans along the diagonals (before the `(2, 1)`
/// directions), the second set-up and line loop took the Cortex-M4F
/// footprint firmware's update + rig + merge from 7,428 to 12,108 bytes of
/// flash (`bash .ci/firmware` with this set for every target), over its
/// 10,240-byte goal, for the thin beams such robots seldom carry.
pub(super) const LATTICE_RUNS: bool = !cfg!(target_os = "none");

/// Whether the run loop takes each cell's `Dc² = u² + v²` from its
/// coordinates (two 32 × 32 → 64-bit products and an add: `smull` and
/// `smlal` on ARMv7-M, `mul` and `mulh` pairs on RISC-V) rather than from
/// its first and second differences (two 64-bit adds). On ARMv7-M
/// (Cortex-M3/M4/M7, recognised as the Arm profile with 32-bit atomics) the
/// differences' four 32-bit halves and the steps' two do not fit in the 13
/// registers beside the rest of the loop: a 10 cm rig cycle on the
/// Cortex-M4F went from 48,453 to 44,406 instructions; on RV32 with the M
/// extension from 176,122 to 173,198. Not on x86-64, where it measured
/// 2.8 % more (50,504 → 51,922 on `rig_cycles`), nor on ARMv6-M, whose
/// 64-bit products are four 16-bit ones each. The same integers either way.
pub(super) const DIRECT_D2: bool = cfg!(any(
    all(target_arch = "arm", target_has_atomic = "32"),
    all(target_arch = "riscv32", target_feature = "m")
));

/// Whether a fixed grid's axis scan has a copy of the line loop of its own
/// (`apply_axis_on::<C, false>`, the plain row-major arithmetic), beside
/// the rolling window's (global and ring offsets, a run split at the
/// ring's seam): everywhere but ARMv6-M (Cortex-M0/M0+, recognised as the
/// Arm profile without 32-bit atomics). With the ring loop for both, x86
/// `rig_cycles` took 48,279 instructions instead of 44,201 and the
/// Cortex-M4F script's rig cycle 40,845 instead of 37,871 (over its
/// 40,000 target); on the Cortex-M0 the second copy took the footprint's
/// update + rig + merge from 12,116 to 17,312 bytes of flash, over its
/// 12,288-byte goal, so there fixed grids run the ring loop with zero
/// offsets (its script's rig cycle 289,398 instructions instead of
/// 285,552).
/// Without the `rolling` feature every map is fixed, so the fixed copy is
/// the only one compiled, on every target.
pub(super) const FIXED_GRID_COPY: bool =
    !cfg!(feature = "rolling") || !cfg!(all(target_arch = "arm", not(target_has_atomic = "32")));

/// Whether a fixed grid's run along an axis is walked by a counted buffer
/// index (`Scan::fuse_span`: the run's last index checked once against
/// the buffer, then an add and a compare per cell) rather than by the
/// slice's `step_by` iterator over the run's span: on hosted targets. x86
/// `rig_cycles` 44,125 → 42,768 instructions (`scripts/icount cpm --cases
/// rig_cycles`). Not on the microcontrollers: on the Cortex-M4F it took
/// the 1-byte-cell firmware's rig cycle on a fresh map from 48,880 to
/// about 50,350 (`bash .ci/firmware`, `m4-64-p8`).
pub(super) const COUNTED_RUNS: bool = !cfg!(target_os = "none");
