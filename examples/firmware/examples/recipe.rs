//! The README's firmware recipe, compiled by `.ci/firmware` for the
//! Cortex-M4F (`cargo build --release --example recipe`): a map and a
//! pattern in `static`s, placed and built at boot, one rig cycle per loop.
//! With the release profile of this project's `Cargo.toml` (`opt-level =
//! "s"`, `lto = true`, `codegen-units = 1`, `panic = "abort"`) it links only
//! if no panic is reachable.
#![no_std]
#![no_main]

use core::cell::RefCell;

use cortex_m as _; // links the critical-section implementation (without it: undefined `_critical_section_1_0_acquire`)
use cortex_m_rt::entry;
use cpm::{Clamp, FieldOfView, Grid, Pattern, PatternSpec, Pose, Rig};
use critical_section::Mutex;

const SONAR: PatternSpec = PatternSpec::new(FieldOfView::POLAROID_6500, 0.1, 1);

// All-zero bytes: both go to .bss (RAM, no flash). 4 KiB + 416 B.
static MAP: Mutex<RefCell<Grid<32, 32>>> = Mutex::new(RefCell::new(Grid::unplaced()));
static SOP: Mutex<RefCell<Pattern<{ SONAR.capacity() }>>> =
    Mutex::new(RefCell::new(Pattern::empty()));

/// The robot's pose and its 8 sonar ranges (metres); from the drivers in a
/// real firmware.
fn sense() -> (Pose, [f32; 8]) {
    (Pose::new(1.6, 1.6, 0.0), [1.0; 8])
}

#[entry]
fn main() -> ! {
    critical_section::with(|cs| {
        // try_borrow_mut: borrow_mut has a panic path.
        let (Ok(mut map), Ok(mut sop)) = (
            MAP.borrow(cs).try_borrow_mut(),
            SOP.borrow(cs).try_borrow_mut(),
        ) else {
            return;
        };
        map.place(cpm::geometry!(0.1, 0.0, 0.0), Clamp::PAPER);
        // A spec that cannot be built (too small a buffer) is an error, not
        // a panic: report it (here, the map simply stays unknown).
        let _ = sop.build_spec(&SONAR);
    });
    loop {
        let (robot, ranges) = sense();
        critical_section::with(|cs| {
            let (Ok(mut map), Ok(sop)) =
                (MAP.borrow(cs).try_borrow_mut(), SOP.borrow(cs).try_borrow())
            else {
                return;
            };
            let rig = Rig::rc_tank(&*sop);
            // A bad reading is an error naming the sensor; the map is unchanged.
            let _ = map.update_rig(&rig, robot, &ranges);
        });
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    unsafe extern "C" {
        /// Does not exist: a release build that can reach a panic fails to
        /// link with an undefined reference to this symbol.
        fn recipe_error_a_panic_is_reachable() -> !;
    }
    // SAFETY: never linked; the link fails instead.
    unsafe { recipe_error_a_panic_is_reachable() }
}
