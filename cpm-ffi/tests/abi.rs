//! The C API called from Rust (the rlib), in `cargo test`: the checks a C
//! caller relies on. The C host test (`cpm-ffi/examples/c/host_test.c`,
//! under valgrind in `.ci/ffi`) covers every function and error path.

use core::ptr;

use cpm_ffi::abi::*;
use cpm_ffi::*;

fn zeroed<T>() -> Box<T> {
    // SAFETY: the handles are plain words, valid when zeroed (unplaced).
    unsafe { Box::new(core::mem::zeroed()) }
}

#[test]
fn a_placed_map_reads_unknown_and_bad_pointers_are_codes() {
    let mut cells = vec![0.0f32; 16 * 16];
    let mut map = zeroed::<cpm_map>();
    let bytes = cells.len() * 4;
    let place = |map: *mut cpm_map, cells: *mut f32, bytes: usize| {
        // SAFETY: valid or NULL pointers, sizes as given.
        unsafe {
            cpm_map_place(
                map,
                CPM_CELL_F32,
                cells.cast(),
                bytes,
                16,
                16,
                0.1,
                0.0,
                0.0,
                CPM_PAPER_LOWER,
                CPM_PAPER_UPPER,
            )
        }
    };
    assert_eq!(
        place(ptr::null_mut(), cells.as_mut_ptr(), bytes),
        CPM_E_NULL
    );
    assert_eq!(place(&mut *map, ptr::null_mut(), bytes), CPM_E_NULL);
    assert_eq!(place(&mut *map, cells.as_mut_ptr(), bytes - 1), CPM_E_SIZE);
    let odd = cells
        .as_mut_ptr()
        .cast::<u8>()
        .wrapping_add(1)
        .cast::<f32>();
    assert_eq!(place(&mut *map, odd, bytes - 4), CPM_E_MISALIGNED);
    assert!(cells.iter().all(|&c| c == 0.0), "an error wrote cells");
    let mut p = 0.0f32;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { cpm_map_probability(&*map, 0, 0, &mut p) },
        CPM_E_HANDLE
    );
    assert_eq!(place(&mut *map, cells.as_mut_ptr(), bytes), CPM_OK);
    assert!(cells.iter().all(|&c| c == 0.5));
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(cpm_map_probability(&*map, 15, 15, &mut p), CPM_OK);
        assert_eq!(p, 0.5);
        assert_eq!(cpm_map_probability(&*map, 16, 0, &mut p), CPM_E_OFF_MAP);
        assert_eq!(cpm_map_merge(&mut *map, &*map), CPM_E_ALIASED);
    }
    // A moved handle is refused.
    let moved: Box<cpm_map> = Box::new(cpm_map {
        private_tag: map.private_tag,
        private_at: map.private_at,
        private_state: map.private_state,
    });
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { cpm_map_probability(&*moved, 0, 0, &mut p) },
        CPM_E_HANDLE
    );
}

#[test]
fn a_rig_cycle_through_the_c_api_equals_the_crate() {
    let mut cells = vec![0.0f32; 64 * 64];
    let mut values = vec![0.0f32; CPM_POLAROID_6500_10CM_ENTRIES];
    let (mut map, mut sop, mut rig) = (
        zeroed::<cpm_map>(),
        zeroed::<cpm_pattern>(),
        zeroed::<cpm_rig>(),
    );
    let readings = [2.0f32, 2.0, 1.2, 2.0, 2.0, 2.0, 2.0, 2.0];
    let robot = cpm_pose {
        x: 3.2,
        y: 3.25,
        theta: 0.0,
    };
    let mut report = cpm_rig_update::default();
    let fov = cpm_fov_polaroid_6500();
    // SAFETY: valid pointers, sizes as given.
    unsafe {
        let bytes = cells.len() * 4;
        assert_eq!(
            cpm_map_place(
                &mut *map,
                CPM_CELL_F32,
                cells.as_mut_ptr().cast(),
                bytes,
                64,
                64,
                0.1,
                0.0,
                0.0,
                CPM_PAPER_LOWER,
                CPM_PAPER_UPPER
            ),
            CPM_OK
        );
        assert_eq!(
            cpm_pattern_build(&mut *sop, &fov, 0.1, 1, values.as_mut_ptr(), values.len()),
            CPM_OK
        );
        assert_eq!(cpm_rig_rc_tank(&mut *rig, &*sop), CPM_OK);
        let mut nan = readings;
        nan[3] = f32::NAN;
        assert_eq!(
            cpm_map_update_rig(&mut *map, &*rig, robot, nan.as_ptr(), 8, &mut report),
            CPM_E_NON_FINITE
        );
        let mut sensor = 0usize;
        assert_eq!(
            cpm_map_update_rig_sensor(
                &mut *map,
                &*rig,
                robot,
                nan.as_ptr(),
                8,
                &mut report,
                &mut sensor
            ),
            CPM_E_NON_FINITE
        );
        assert_eq!(sensor, 3, "the refused sensor's index");
        assert!(
            cells.iter().all(|&c| c == 0.5),
            "a rejected cycle changed the map"
        );
        assert_eq!(
            cpm_map_update_rig(&mut *map, &*rig, robot, readings.as_ptr(), 8, &mut report),
            CPM_OK
        );
    }
    // The same cycle through the crate.
    let spec = cpm::PatternSpec::new(cpm::FieldOfView::POLAROID_6500, 0.1, 1);
    let pattern: cpm::Pattern<{ CPM_POLAROID_6500_10CM_ENTRIES }> =
        cpm::Pattern::from_spec(&spec).unwrap();
    let mut want: Box<cpm::Grid<64, 64>> =
        Box::new(cpm::Grid::new(cpm::Geometry::new(0.1, 0.0, 0.0).unwrap()));
    let r = want
        .update_rig(
            &cpm::Rig::rc_tank(&pattern),
            cpm::Pose::new(3.2, 3.25, 0.0),
            &readings,
        )
        .unwrap();
    assert_eq!(report.updated, r.updated);
    assert_eq!(report.no_echo, r.no_echo);
    assert!(
        cells
            .iter()
            .zip(want.cells())
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}
