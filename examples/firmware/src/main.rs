//! `cpm` in robot firmware: the shared script (`script.rs`) on a Cortex-M or
//! a RISC-V core under QEMU, with the maps and the sonar pattern in `static`s
//! (all-zero, so in `.bss`), output and exit status through semihosting.
//!
//! Prints the script's `result:` lines (compared bit for bit with the host by
//! `.ci/firmware`), then `measure:` lines: the stack high-water mark of boot,
//! of the whole script and of one rig cycle (stack painting), and instruction
//! counts (on Cortex-M SysTick under QEMU's `-icount shift=0`, on RISC-V the
//! `minstret` CSR; both checked in the same run against a loop of known
//! length).
//!
//! Only what must differ between the core families is behind
//! `cfg(target_arch = ...)`: the runtime's entry macro and the critical
//! section's implementation (through the crates), semihosting, reading the
//! stack pointer, the instruction clock and its calibration loop.
//!
//! In release builds the panic handler calls a function that does not exist,
//! so the firmware links only if no panic is reachable from anything it
//! calls: boot (pattern build), rig and single updates, merges, queries.
//!
//! Features: `map-32` / `map-128` choose the map side (64 otherwise; the
//! Cortex-M0's and the sifive_e's 16 KiB of RAM need `map-32`); `baseline` leaves out every
//! `cpm` call, to measure the library's flash by difference; `footprint`
//! builds instead the footprint firmware of `footprint.rs` (prebuilt
//! pattern, two 64 × 64 maps of 1-byte cells, rig cycles, a merge: the
//! crate's flash for update + rig + merge over `footprint,baseline`, and the
//! stack of one rig cycle).

#![no_std]
// The baseline build leaves every `cpm` call out, and with them the script
// it would run: what is unused there is used in every other build.
// The footprint firmware runs only rig cycles and a merge, and leaves the
// rest of the script and the instruction clock unused.
#![cfg_attr(
    any(
        feature = "baseline",
        feature = "footprint",
        feature = "rolling",
        feature = "roam"
    ),
    allow(dead_code, unused_imports)
)]
#![no_main]

#[cfg(feature = "footprint")]
mod footprint;
mod script;

#[cfg(feature = "footprint")]
use footprint::run;
#[cfg(feature = "roam")]
mod roam;
#[cfg(any(feature = "rolling", feature = "roam"))]
mod rolling;

/// The robot end of the `roam` firmware (its map, protocol state, outbox).
#[cfg(feature = "roam")]
static ROAM: Mutex<RefCell<roam::End>> = Mutex::new(RefCell::new(roam::end()));

/// The roam firmware (`--features roam`): the roaming script of `roam.rs`
/// (the rolling drive on `cpm::roam::RobotEnd`, paging out to a loopback
/// leader), its `result:` lines (compared with `firmware_host -- roam`),
/// and the instructions per cycle.
#[cfg(feature = "roam")]
fn run(cs: critical_section::CriticalSection<'_>) -> bool {
    let Ok(mut end) = ROAM.borrow(cs).try_borrow_mut() else {
        return false;
    };
    let Ok(sop) = cpm::PatternSlice::restore(&script::SPEC, &prebuilt::SOP_VALUES) else {
        return false;
    };
    let Some(rig) = rolling::rig(&sop) else {
        return false;
    };
    let Some(mut clock) = Clock::new() else {
        return false;
    };
    let mut tally = roam::Tally::default();
    let start = clock.now();
    for k in 0..rolling::CYCLES {
        roam::step(&rig, &mut end, k, &mut tally);
    }
    let ticks = clock.since(start);
    roam::report(&tally, &end, &mut |b| out(b));
    let mut line = Line::new();
    out(line
        .str("measure: instructions per roam cycle mean ")
        .dec64(clock.instructions(ticks) / rolling::CYCLES as u64)
        .str(" over ")
        .dec(rolling::CYCLES)
        .str(" cycles (recentre, link, rig cycle)")
        .end());
    true
}

/// The rolling map of the `rolling` firmware: all-zero bytes, in `.bss`.
#[cfg(feature = "rolling")]
static ROLLING: Mutex<RefCell<rolling::Rolling<cpm::P8>>> =
    Mutex::new(RefCell::new(cpm::RollingGrid::unplaced()));

/// The rolling firmware (`--features rolling`): the rolling script of
/// `rolling.rs` on a 64 × 64 map of 1-byte cells, its `result:` lines
/// (compared with `firmware_host -- rolling`), and the instructions per
/// cycle (recentre and rig cycle).
#[cfg(feature = "rolling")]
fn run(cs: critical_section::CriticalSection<'_>) -> bool {
    let Ok(mut map) = ROLLING.borrow(cs).try_borrow_mut() else {
        return false;
    };
    let Ok(sop) = cpm::PatternSlice::restore(&script::SPEC, &prebuilt::SOP_VALUES) else {
        return false;
    };
    let Some(rig) = rolling::rig(&sop) else {
        return false;
    };
    let Some(mut clock) = Clock::new() else {
        return false;
    };
    map.place(rolling::LATTICE, cpm::Clamp::PAPER);
    let mut tally = rolling::Tally::default();
    let start = clock.now();
    for k in 0..rolling::CYCLES {
        rolling::step(&rig, &mut map, k, &mut tally);
    }
    let ticks = clock.since(start);
    rolling::report(&tally, &map, &mut |b| out(b));
    let mut line = Line::new();
    out(line
        .str("measure: instructions per rolling cycle mean ")
        .dec64(clock.instructions(ticks) / rolling::CYCLES as u64)
        .str(" over ")
        .dec(rolling::CYCLES)
        .str(" cycles (recentre + rig cycle)")
        .end());
    true
}

use core::cell::RefCell;
#[cfg(target_arch = "arm")]
use cortex_m::peripheral::{SYST, syst::SystClkSource};
#[cfg(target_arch = "arm")]
use cortex_m_rt::entry;
#[cfg(target_arch = "arm")]
use cortex_m_semihosting::{debug, hio};
use critical_section::Mutex;
// The critical section is the `cortex-m` crate's (`critical-section-single-core`)
// or the `riscv` crate's (`critical-section-single-hart`), which also reads
// the counter CSRs for `Clock`.
#[cfg(target_arch = "riscv32")]
use riscv_rt::entry;
#[cfg(target_arch = "riscv32")]
use riscv_semihosting::{debug, hio};
use script::Line;

/// Map side, cells.
#[cfg(feature = "map-32")]
const SIDE: usize = 32;
#[cfg(all(feature = "map-128", not(feature = "map-32")))]
const SIDE: usize = 128;
#[cfg(not(any(feature = "map-32", feature = "map-128")))]
const SIDE: usize = 64;

/// The cells' type: 1-byte cells with `cells-p8`, `f32` otherwise.
#[cfg(feature = "cells-p8")]
type Cells = cpm::P8;
#[cfg(not(feature = "cells-p8"))]
type Cells = f32;

type Map = cpm::Grid<SIDE, SIDE, Cells>;
type Window = script::Window<Cells>;

/// The pattern's values, computed on the host by `build.rs` with the same
/// crate (`prebuilt-pattern`): the firmware then links no area geometry.
#[cfg(feature = "prebuilt-pattern")]
mod prebuilt {
    include!(concat!(env!("OUT_DIR"), "/sop_values.rs"));
}
#[cfg(feature = "prebuilt-pattern")]
const PREBUILT: Option<&[f32]> = Some(&prebuilt::SOP_VALUES);
#[cfg(not(feature = "prebuilt-pattern"))]
const PREBUILT: Option<&[f32]> = None;

// Every static is all-zero bytes (an unplaced grid, an empty pattern, an
// unborrowed RefCell), so each goes to .bss: RAM, no flash.
#[cfg(not(any(
    feature = "baseline",
    feature = "footprint",
    feature = "rolling",
    feature = "roam"
)))]
static MAP: Mutex<RefCell<Map>> = Mutex::new(RefCell::new(Map::unplaced()));
#[cfg(not(any(
    feature = "baseline",
    feature = "footprint",
    feature = "rolling",
    feature = "roam"
)))]
static TEAM: Mutex<RefCell<Map>> = Mutex::new(RefCell::new(Map::unplaced()));
#[cfg(not(any(
    feature = "baseline",
    feature = "footprint",
    feature = "rolling",
    feature = "roam"
)))]
static WINDOW: Mutex<RefCell<Window>> = Mutex::new(RefCell::new(Window::unplaced()));
#[cfg(not(any(
    feature = "baseline",
    feature = "footprint",
    feature = "rolling",
    feature = "roam"
)))]
static SOP: Mutex<RefCell<script::Sop>> = Mutex::new(RefCell::new(script::Sop::empty()));

#[entry]
fn main() -> ! {
    let ok = critical_section::with(run);
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    #[allow(clippy::empty_loop, reason = "semihosting exit does not return")]
    loop {}
}

/// Write bytes to the host's stdout; output is best effort.
fn out(bytes: &[u8]) {
    if let Ok(mut stdout) = hio::hstdout() {
        let _ = stdout.write_all(bytes);
    }
}

#[cfg(not(any(
    feature = "baseline",
    feature = "footprint",
    feature = "rolling",
    feature = "roam"
)))]
fn run(cs: critical_section::CriticalSection<'_>) -> bool {
    let (Ok(mut sop), Ok(mut map), Ok(mut window), Ok(mut team)) = (
        SOP.borrow(cs).try_borrow_mut(),
        MAP.borrow(cs).try_borrow_mut(),
        WINDOW.borrow(cs).try_borrow_mut(),
        TEAM.borrow(cs).try_borrow_mut(),
    ) else {
        return false;
    };
    let Some(mut clock) = Clock::new() else {
        return false;
    };
    let mut line = Line::new();
    #[cfg(feature = "reachable-panic")]
    {
        // For the CI's test of the panic check: an index the compiler cannot
        // prove in bounds. This build must fail to link.
        let bytes = [b'!'; 4];
        out(&[bytes[core::hint::black_box(7)]]);
    }

    // Boot: place the maps, build the pattern in place.
    let (booted, boot) = measure(&mut clock, |_| {
        script::boot(&mut sop, PREBUILT, &mut map, &mut window, &mut team)
    });
    if booted.is_err() {
        out(line.str("boot failed\n").end());
        return false;
    }
    // The script, then its results.
    let (summary, whole) = measure(&mut clock, |_| {
        script::run(&sop, &mut map, &mut window, &mut team)
    });
    script::report(&summary, &map, &window, &team, &mut |b| out(b));

    // One rig cycle at a time, on the team map (its results are printed):
    // the stack high-water mark over all cycles and the instructions of each.
    let rig = cpm::Rig::rc_tank(&*sop);
    let (mut fewest, mut most, mut sum, mut n) = (u64::MAX, 0, 0, 0);
    let mut touched = 0;
    let (_, cycle) = measure(&mut clock, |clock| {
        for (robot, readings) in &script::CYCLES {
            let start = clock.now();
            let report = one_cycle(&rig, &mut team, *robot, readings);
            let t = clock.since(start);
            if let Some(updated) = report {
                fewest = fewest.min(t);
                most = most.max(t);
                sum += t;
                n += 1;
                touched += updated;
            }
        }
    });
    // The same for the single readings, on the window map.
    let (mut single_ticks, mut singles) = (0, 0);
    let (_, single) = measure(&mut clock, |clock| {
        for (sensor, reading) in &script::SINGLES {
            let start = clock.now();
            let accepted = one_reading(&sop, &mut window, *sensor, *reading);
            single_ticks += clock.since(start);
            singles += u64::from(accepted);
        }
    });
    // `Grid::place` writes 0.5 into every cell: its cost at boot, measured on
    // the script's map (its results are printed above).
    let (geometry, clamp) = (map.geometry(), map.clamp());
    let (_, placing) = measure(&mut clock, |_| map.place(geometry, clamp));
    // The script's first rig cycles again, on that freshly placed map: a
    // robot's first cycles, where no touched cell is on a bound yet (the
    // cycles above run on the script's map, where most are).
    let (mut fresh_first, mut fresh_sum, mut fresh_n) = (0u64, 0u64, 0u64);
    for (robot, readings) in script::CYCLES.iter() {
        if fresh_n == FRESH_CYCLES {
            break;
        }
        let start = clock.now();
        let report = one_cycle(&rig, &mut map, *robot, readings);
        let t = clock.since(start);
        if report.is_some() {
            if fresh_n == 0 {
                fresh_first = t;
            }
            fresh_sum += t;
            fresh_n += 1;
        }
    }
    let instr = |ticks: u64| clock.instructions(ticks);
    out(line
        .str("measure: clock ")
        .dec64(clock.calibration.0)
        .str(" instructions per ")
        .dec64(clock.calibration.1)
        .str(" ")
        .str(Clock::UNIT)
        .end());
    for (what, m) in [
        ("boot", boot),
        ("script", whole),
        ("rig-cycle", cycle),
        ("single-reading", single),
    ] {
        line.str("measure: stack ")
            .str(what)
            .str(" ")
            .dec(m.stack)
            .str(" bytes");
        if m.overflow {
            line.str(" (painted area exhausted: at least)");
        }
        out(line.end());
    }
    out(line
        .str("measure: instructions boot ")
        .dec64(instr(boot.ticks))
        .str(" script ")
        .dec64(instr(whole.ticks))
        .end());
    out(line
        .str("measure: instructions per rig cycle mean ")
        .dec64(instr(sum).checked_div(n).unwrap_or(0))
        .str(" min ")
        .dec64(instr(fewest))
        .str(" max ")
        .dec64(instr(most))
        .str(" over ")
        .dec64(n)
        .str(" cycles, ")
        .dec64(instr(sum).checked_div(touched as u64).unwrap_or(0))
        .str(" per touched cell (")
        .dec(touched)
        .str(" touched)")
        .end());
    out(line
        .str("measure: instructions per single reading mean ")
        .dec64(instr(single_ticks).checked_div(singles).unwrap_or(0))
        .str(" over ")
        .dec64(singles)
        .str(" readings")
        .end());
    out(line
        .str("measure: instructions per rig cycle on a fresh map mean ")
        .dec64(instr(fresh_sum).checked_div(fresh_n).unwrap_or(0))
        .str(" first ")
        .dec64(instr(fresh_first))
        .str(" over the first ")
        .dec64(fresh_n)
        .str(" cycles")
        .end());
    out(line
        .str("measure: instructions place ")
        .dec64(instr(placing.ticks))
        .str(" for ")
        .dec(SIDE * SIDE)
        .str(" cells")
        .end());
    out(line
        .str("measure: ram map ")
        .dec(core::mem::size_of::<Map>())
        .str(" pattern ")
        .dec(core::mem::size_of::<script::Sop>())
        .str(" window ")
        .dec(core::mem::size_of::<Window>())
        .str(" rig ")
        .dec(core::mem::size_of::<cpm::Rig<'_, 8>>())
        .str(" bytes")
        .end());
    true
}

/// Accepted rig cycles of the script measured again on a fresh map.
#[cfg(not(any(feature = "baseline", feature = "footprint")))]
const FRESH_CYCLES: u64 = 5;

/// One rig cycle, not inlined so that its stack is its own frame and below.
#[cfg(not(any(
    feature = "baseline",
    feature = "footprint",
    feature = "rolling",
    feature = "roam"
)))]
#[inline(never)]
fn one_cycle(
    rig: &cpm::Rig<'_, 8>,
    map: &mut Map,
    robot: cpm::Pose,
    readings: &[f32],
) -> Option<usize> {
    map.update_rig(rig, robot, readings).ok().map(|r| r.updated)
}

/// One single-sensor reading, not inlined (as [`one_cycle`]).
#[cfg(not(any(
    feature = "baseline",
    feature = "footprint",
    feature = "rolling",
    feature = "roam"
)))]
#[inline(never)]
fn one_reading(sop: &script::Sop, map: &mut Window, sensor: cpm::Pose, reading: f32) -> bool {
    map.update(sop, sensor, reading).is_ok()
}

/// The baseline: the same firmware with every `cpm` call left out (the
/// clock, the stack painter and the printing stay), for the library's flash
/// by difference.
#[cfg(all(feature = "baseline", not(feature = "footprint")))]
fn run(_: critical_section::CriticalSection<'_>) -> bool {
    let Some(mut clock) = Clock::new() else {
        return false;
    };
    let (v, m) = measure(&mut clock, |_| {
        // SAFETY: reads a local.
        unsafe { core::ptr::read_volatile(&(SIDE as u32)) }
    });
    let mut line = Line::new();
    out(line
        .str("measure: baseline ")
        .hex(v)
        .dec(m.stack)
        .dec64(clock.instructions(m.ticks))
        .prob(0.5)
        .end());
    true
}

/// Stack and time used by a measured call.
#[derive(Clone, Copy)]
struct Usage {
    /// Deepest stack below the caller's stack pointer, bytes.
    stack: usize,
    /// The painted area was used up: `stack` is a lower bound.
    overflow: bool,
    /// Clock ticks ([`Clock::UNIT`]).
    ticks: u64,
}

const PAINT: u32 = 0xA5C3_5A3C;
/// Paint at most this much stack (the M4's RAM is 4 MiB).
const PAINT_MAX: usize = 32 * 1024;

unsafe extern "C" {
    /// End of `.bss`/`.uninit` (cortex-m-rt and riscv-rt, whose heap is
    /// empty): the stack's lowest address.
    static __sheap: u32;
}

#[inline(always)]
fn stack_pointer() -> usize {
    let sp: usize;
    // SAFETY: reads the stack pointer.
    #[cfg(target_arch = "arm")]
    unsafe {
        core::arch::asm!("mov {}, sp", out(reg) sp, options(nomem, nostack))
    };
    // SAFETY: reads the stack pointer.
    #[cfg(target_arch = "riscv32")]
    unsafe {
        core::arch::asm!("mv {}, sp", out(reg) sp, options(nomem, nostack))
    };
    sp
}

/// The free stack below the caller's frame, painted with [`PAINT`] (inlined
/// into the measuring function, whose stack pointer is the reference).
struct Painted {
    sp: usize,
    bottom: usize,
    top: usize,
}

impl Painted {
    /// Paint the free stack below the current stack pointer.
    #[inline(always)]
    fn new() -> Self {
        let sp = stack_pointer();
        let bottom = (&raw const __sheap as usize).max(sp.saturating_sub(PAINT_MAX));
        // Leave 64 bytes below the stack pointer alone.
        let top = sp.saturating_sub(64) & !3;
        let mut p = bottom;
        while p < top {
            // SAFETY: [bottom, top) is free stack below this frame, word-aligned.
            unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
            p += 4;
        }
        Painted { sp, bottom, top }
    }

    /// The deepest overwritten byte, as bytes below the painting stack
    /// pointer, and whether the painted area was used up.
    #[inline(always)]
    fn used(&self) -> (usize, bool) {
        let mut low = self.bottom;
        // SAFETY: the painted range, read back.
        while low < self.top && unsafe { core::ptr::read_volatile(low as *const u32) } == PAINT {
            low += 4;
        }
        (self.sp - low, low == self.bottom)
    }
}

/// Run `f` with the free stack painted; return what it used.
#[inline(never)]
fn measure<R>(clock: &mut Clock, f: impl FnOnce(&mut Clock) -> R) -> (R, Usage) {
    let painted = Painted::new();
    let start = clock.now();
    let r = f(clock);
    let ticks = clock.since(start);
    let (stack, overflow) = painted.used();
    let usage = Usage {
        stack,
        overflow,
        ticks,
    };
    (r, usage)
}

/// The instruction clock: ticks of a hardware counter, with the ratio of
/// instructions to ticks calibrated in the run itself against a loop of
/// known instruction count ([`spin`]).
///
/// - Cortex-M: SysTick. Under `-icount shift=0` QEMU's virtual clock
///   advances 1 ns per guest instruction, and SysTick counts that clock at
///   the board's CPU frequency (25 MHz on the mps2-an386, 16 MHz on the
///   microbit: 40 and 62.5 instructions per tick).
/// - RISC-V: the `minstret` CSR (instructions retired), 64 bits through
///   `minstreth`. QEMU counts it from its instruction counter, so it needs
///   `-icount` too (without it QEMU returns host time); the calibration must
///   then come out at exactly one instruction per count.
struct Clock {
    #[cfg(target_arch = "arm")]
    syst: SYST,
    /// `(instructions, ticks)` of the calibration loop.
    calibration: (u64, u64),
    /// Ticks counted so far, carried across the 24-bit counter's wraps.
    #[cfg(target_arch = "arm")]
    total: u64,
    #[cfg(target_arch = "arm")]
    last: u32,
}

impl Clock {
    /// What one tick is, for the printout.
    #[cfg(target_arch = "arm")]
    const UNIT: &str = "SysTick ticks";
    #[cfg(target_arch = "riscv32")]
    const UNIT: &str = "minstret counts";

    fn new() -> Option<Self> {
        #[cfg(target_arch = "arm")]
        let mut clock = {
            let mut syst = cortex_m::Peripherals::take()?.SYST;
            syst.set_clock_source(SystClkSource::Core);
            syst.set_reload(0x00FF_FFFF);
            syst.clear_current();
            syst.enable_counter();
            Clock {
                syst,
                calibration: (0, 0),
                total: 0,
                last: SYST::get_current(),
            }
        };
        // minstret counts from reset in machine mode (QEMU does not inhibit
        // it), nothing to set up.
        #[cfg(target_arch = "riscv32")]
        let mut clock = Clock {
            calibration: (0, 0),
        };
        const SHORT: u32 = 1_000_000;
        const LONG: u32 = 3_000_000;
        let t0 = clock.now();
        spin(SHORT);
        let t1 = clock.now();
        spin(LONG);
        let t2 = clock.now();
        // Two instructions per iteration; the difference cancels the call.
        let instructions = 2 * u64::from(LONG - SHORT);
        let ticks = (t2 - t1).saturating_sub(t1 - t0);
        clock.calibration = (instructions, ticks);
        (ticks > 0).then_some(clock)
    }

    /// Ticks since boot. Call at least once per counter period (16.7 M
    /// ticks).
    #[cfg(target_arch = "arm")]
    fn now(&mut self) -> u64 {
        let _ = &self.syst;
        let current = SYST::get_current();
        // The counter counts down.
        self.total += u64::from(self.last.wrapping_sub(current) & 0x00FF_FFFF);
        self.last = current;
        self.total
    }

    /// Instructions retired since reset.
    #[cfg(target_arch = "riscv32")]
    fn now(&mut self) -> u64 {
        riscv::register::minstret::read64()
    }

    fn since(&mut self, start: u64) -> u64 {
        self.now() - start
    }

    fn instructions(&self, ticks: u64) -> u64 {
        let (i, t) = self.calibration;
        (ticks * i + t / 2).checked_div(t).unwrap_or(0)
    }
}

/// A loop of exactly `2 · n` instructions (`subs`, `bne` on Cortex-M;
/// `addi`, `bnez` on RISC-V).
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: a register-only countdown.
    #[cfg(target_arch = "arm")]
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {n}, #1",
            "bne 2b",
            n = inout(reg) n => _,
            options(nomem, nostack),
        );
    }
    // SAFETY: a register-only countdown.
    #[cfg(target_arch = "riscv32")]
    unsafe {
        core::arch::asm!(
            "2:",
            "addi {n}, {n}, -1",
            "bnez {n}, 2b",
            n = inout(reg) n => _,
            options(nomem, nostack),
        );
    }
}

#[cfg(not(debug_assertions))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    unsafe extern "C" {
        /// Does not exist: a release build that can reach a panic fails to
        /// link with an undefined reference to this symbol.
        fn cpm_firmware_error_a_panic_is_reachable() -> !;
    }
    // SAFETY: never linked; the link fails instead.
    unsafe { cpm_firmware_error_a_panic_is_reachable() }
}

#[cfg(debug_assertions)]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    out(b"panic\n");
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop, reason = "semihosting exit does not return")]
    loop {}
}
