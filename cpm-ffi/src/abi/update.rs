//! Readings into a map: one sensor (Eq. 2, 3, 5) and one rig cycle.

use super::*;

/// One reading of one sensor at pose `sensor` (world frame) with `pattern`
/// (Eq. 2, 3, 5): `reading` metres (at or above the no-return range: no
/// echo). `report` may be NULL.
///
/// Cost: proportional to the cells the sensor covers, never to the map.
///
/// Errors: `CPM_E_NON_FINITE`, `CPM_E_NEGATIVE_RANGE`, `CPM_E_POSE_OFF_MAP`,
/// `CPM_E_CELL_SIZE_MISMATCH`, `CPM_E_COORDINATE_OUT_OF_RANGE`, the
/// handles' and pointers'. The map is unchanged on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_update(
    map: *mut cpm_map,
    pattern: *const cpm_pattern,
    sensor: cpm_pose,
    reading: f32,
    report: *mut cpm_update,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            opt(report)?;
            let pattern = get::<cpm_pattern>(pattern)?;
            let st = get::<cpm_map>(map)?;
            let values = pattern.values().as_ptr_range();
            let (v0, v1) = (values.start as usize, values.end as usize);
            let (c0, c1) = range(st);
            if v0 < c1 && c0 < v1 {
                return Err(CPM_E_ALIASED);
            }
            let u = ops::update(view_mut(st)?, pattern, sensor, reading)?;
            put_opt(report, u);
            Ok(())
        })()
    })
}

/// One rig cycle: the robot at `robot` (world frame), one reading per
/// sensor of `rig`, in the order they were added (`count` must be the rig's
/// number of sensors). Every reading is checked before any cell changes.
/// `report` may be NULL.
///
/// Cost: one `sincos` of the robot's heading and, per sensor, a single
/// reading's work.
///
/// Errors: `CPM_E_READING_COUNT`, those of `cpm_map_update`. The map is
/// unchanged on error. The index of a refused sensor:
/// `cpm_map_update_rig_sensor`.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_update_rig(
    map: *mut cpm_map,
    rig: *const cpm_rig,
    robot: cpm_pose,
    readings: *const f32,
    count: usize,
    report: *mut cpm_rig_update,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            opt(report)?;
            let rig = get::<cpm_rig>(rig)?;
            let readings = slice(readings, count)?;
            let st = get::<cpm_map>(map)?;
            let u = ops::update_rig(view_mut(st)?, rig, robot, readings)?;
            put_opt(report, u);
            Ok(())
        })()
    })
}

/// `cpm_map_update_rig` that also says which sensor was refused: on every
/// return `sensor` (may be NULL; not overlapping the other arguments)
/// receives the index (the order of `cpm_rig_add`) of the sensor the status
/// is about (a NaN or negative reading, a pattern of another cell size), or
/// `CPM_NO_SENSOR` for `CPM_OK` and for an error about no one sensor. The
/// one output of this API written on an error.
///
/// Cost: that of `cpm_map_update_rig` and one store.
///
/// Errors: those of `cpm_map_update_rig`; `CPM_E_MISALIGNED` for a
/// misaligned `sensor` (then not written). The map is unchanged on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_map_update_rig_sensor(
    map: *mut cpm_map,
    rig: *const cpm_rig,
    robot: cpm_pose,
    readings: *const f32,
    count: usize,
    report: *mut cpm_rig_update,
    sensor: *mut usize,
) -> i32 {
    if let Err(c) = opt(sensor) {
        return c;
    }
    let mut failed = CPM_NO_SENSOR;
    // SAFETY: pointers under the contract; checked by the helpers.
    let status = code(unsafe {
        (|| {
            opt(report)?;
            let rig = get::<cpm_rig>(rig)?;
            let readings = slice(readings, count)?;
            let st = get::<cpm_map>(map)?;
            let u = ops::update_rig_at(view_mut(st)?, rig, robot, readings).map_err(|(c, i)| {
                failed = i;
                c
            })?;
            put_opt(report, u);
            Ok(())
        })()
    });
    // SAFETY: `sensor` passed `opt`; writable and unaliased by the contract.
    unsafe { put_opt(sensor, failed) };
    status
}
