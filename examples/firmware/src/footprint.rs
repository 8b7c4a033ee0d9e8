//! The footprint firmware (`--features footprint`, which implies `cells-p8`
//! and `prebuilt-pattern`): only what the crate's footprint goal names, so
//! that its flash over its own baseline is the crate's flash for update +
//! rig + merge (with what that pulls from `libm` and compiler-builtins).
//!
//! - restore the sonar's pattern from the values `build.rs` computed on the
//!   host (`PatternSlice::restore`: checked, and borrowed from flash, so no
//!   area geometry is linked and no RAM holds a copy), place two 64 × 64
//!   maps of 1-byte cells;
//! - run the script's 40 rig cycles (`update_rig`, two of them bad input)
//!   on one map, with the stack painted around them: the high-water mark of
//!   one rig cycle, the deepest of the 40;
//! - `merge` that map into the other;
//! - print one line of what the cycles did (CI compares it with the host's
//!   script) and one of the stack, and exit through semihosting.
//!
//! The inputs are read through `core::hint::black_box(&CYCLES)`, so the
//! optimiser cannot fold a reading or a pose into the code; the maps end in
//! `black_box` too, so no update can be dropped as unobserved.
//!
//! With `baseline` as well (`--features footprint,baseline`) the same
//! firmware makes no `cpm` call: the same statics borrowed, the same
//! black-boxed inputs walked in the same loop through an `#[inline(never)]`
//! cycle function, the same painting, printing and exit. The difference in
//! flash between the two is the crate's.

use core::cell::RefCell;
use core::hint::black_box;

use critical_section::{CriticalSection, Mutex};

use crate::script::{self, Line};
use crate::{Map, Painted, out};

/// What the accepted cycles did, summed: updated, off-map, no-echo and
/// ignored, as the host's `result: rig` line has them.
type Counts = [usize; 4];

/// The cycles' tally, printed.
#[derive(Default)]
struct Tally {
    ok: usize,
    rejected: usize,
    sum: Counts,
}

impl Tally {
    fn add(&mut self, cycle: Option<Counts>) {
        match cycle {
            Some(c) => {
                self.ok += 1;
                for (s, c) in self.sum.iter_mut().zip(c) {
                    *s += c;
                }
            }
            None => self.rejected += 1,
        }
    }
}

/// The two maps: all-zero statics, in `.bss`.
#[cfg(not(feature = "baseline"))]
static MAP: Mutex<RefCell<Map>> = Mutex::new(RefCell::new(Map::unplaced()));
#[cfg(not(feature = "baseline"))]
static TEAM: Mutex<RefCell<Map>> = Mutex::new(RefCell::new(Map::unplaced()));

/// The script's map geometry, checked at compile time.
#[cfg(not(feature = "baseline"))]
const GEOMETRY: cpm::Geometry = cpm::geometry!(
    script::CELL,
    script::origin(crate::SIDE),
    script::origin(crate::SIDE)
);

#[cfg(not(feature = "baseline"))]
pub fn run(cs: CriticalSection<'_>) -> bool {
    let (Ok(mut map), Ok(mut team)) = (
        MAP.borrow(cs).try_borrow_mut(),
        TEAM.borrow(cs).try_borrow_mut(),
    ) else {
        return false;
    };
    let Ok(sop) = cpm::PatternSlice::restore(&script::SPEC, &crate::prebuilt::SOP_VALUES) else {
        return false;
    };
    map.place(GEOMETRY, cpm::Clamp::PAPER);
    team.place(GEOMETRY, cpm::Clamp::PAPER);
    // Built in place, as a firmware builds the rig of its own robot
    // (`Rig::rc_tank` returns its 260 bytes by value: a `memcpy`, which
    // would pull compiler-builtins' 700-byte `memcpy` into this firmware).
    let mut rig: cpm::Rig<'_, 8> = cpm::Rig::new();
    for &mount in &cpm::RC_TANK_MOUNTS {
        if rig.add(mount, &sop).is_err() {
            return false;
        }
    }
    let cycles = black_box(&script::CYCLES);
    let mut tally = Tally::default();
    let ((), stack, overflow) = stack_of(|| {
        for (robot, readings) in cycles {
            tally.add(one_cycle(&rig, &mut map, *robot, readings));
        }
    });
    let merged = team.merge(&*map).is_ok();
    black_box((map.cells(), team.cells()));
    report(&tally, merged, stack, overflow);
    true
}

/// One rig cycle, not inlined so that its stack is its own frame and below.
#[cfg(not(feature = "baseline"))]
#[inline(never)]
fn one_cycle(
    rig: &cpm::Rig<'_, 8>,
    map: &mut Map,
    robot: cpm::Pose,
    readings: &[f32; 8],
) -> Option<Counts> {
    map.update_rig(rig, robot, readings)
        .ok()
        .map(|u| [u.updated, u.off_map, u.no_echo, u.ignored])
}

/// Stand-ins for the maps in the baseline: statics of the same size,
/// borrowed the same way.
#[cfg(feature = "baseline")]
type Bytes<const N: usize> = Mutex<RefCell<[u8; N]>>;
#[cfg(feature = "baseline")]
static MAP: Bytes<{ size_of::<Map>() }> = Mutex::new(RefCell::new([0; size_of::<Map>()]));
#[cfg(feature = "baseline")]
static TEAM: Bytes<{ size_of::<Map>() }> = Mutex::new(RefCell::new([0; size_of::<Map>()]));

#[cfg(feature = "baseline")]
pub fn run(cs: CriticalSection<'_>) -> bool {
    let (Ok(mut map), Ok(mut team)) = (
        MAP.borrow(cs).try_borrow_mut(),
        TEAM.borrow(cs).try_borrow_mut(),
    ) else {
        return false;
    };
    let cycles = black_box(&script::CYCLES);
    let mut tally = Tally::default();
    let ((), stack, overflow) = stack_of(|| {
        for (robot, readings) in cycles {
            tally.add(one_cycle(&mut map, *robot, readings));
        }
    });
    let merged = black_box(true);
    black_box((&mut *map, &mut *team));
    report(&tally, merged, stack, overflow);
    true
}

/// The baseline's cycle: takes the same arguments, makes no `cpm` call.
#[cfg(feature = "baseline")]
#[inline(never)]
fn one_cycle(
    map: &mut [u8; size_of::<Map>()],
    robot: cpm::Pose,
    readings: &[f32; 8],
) -> Option<Counts> {
    black_box((map, robot, readings));
    black_box(None)
}

/// Run `f` with the free stack painted; return what it used below this
/// function's stack pointer (so the call into `f`'s callees is included)
/// and whether the painted area was used up.
#[inline(never)]
fn stack_of<R>(f: impl FnOnce() -> R) -> (R, usize, bool) {
    let painted = Painted::new();
    let r = f();
    let (used, overflow) = painted.used();
    (r, used, overflow)
}

/// The two `footprint:` lines and one of RAM sizes.
fn report(t: &Tally, merged: bool, stack: usize, overflow: bool) {
    let mut line = Line::new();
    let [updated, off_map, no_echo, ignored] = t.sum;
    out(line
        .str("footprint: cycles ok ")
        .dec(t.ok)
        .str(" rejected ")
        .dec(t.rejected)
        .str(" updated ")
        .dec(updated)
        .str(" off-map ")
        .dec(off_map)
        .str(" no-echo ")
        .dec(no_echo)
        .str(" ignored ")
        .dec(ignored)
        .str(" merged ")
        .dec(usize::from(merged))
        .end());
    line.str("footprint: stack rig-cycle ")
        .dec(stack)
        .str(" bytes");
    if overflow {
        line.str(" (painted area exhausted: at least)");
    }
    out(line.end());
    out(line
        .str("footprint: ram map ")
        .dec(size_of::<Map>())
        .str(" for ")
        .dec(crate::SIDE * crate::SIDE)
        .str(" cells, rig ")
        .dec(size_of::<cpm::Rig<'_, 8>>())
        .str(" bytes (the pattern's values stay in flash)")
        .end());
}
