//! The rolling script, shared word for word by the firmware (`--features
//! rolling`, `mod rolling`) and the host program
//! (`examples/firmware_host.rs -- rolling`, `#[path]`): the RC tank drives
//! 480 rig cycles, 5 cm a cycle, on a zig-zag 24 m east with a 9 m jump
//! half-way (about 5 widths of its 6.4 m window), on a 64 × 64
//! [`cpm::RollingGrid`] of 1-byte cells that recentres on the robot before
//! every cycle. The printout: what the cycles did, how many cells the
//! recentres touched and handed over, an FNV-1a hash of every handed-over
//! cell (global index and probability bits) and of the final window.
//!
//! Every input is made from integers by single f32 operations, so that the
//! host and the firmware start from the same bits.

use cpm::{AsPattern, Cell, Geometry, Pose, RC_TANK_MOUNTS, Rig, RollingGrid};

use crate::script::Line;

/// Window side, cells.
pub const SIDE: usize = 64;
/// Rig cycles of the drive.
pub const CYCLES: usize = 480;
/// The world lattice: 10 cm cells from the world origin.
pub const LATTICE: Geometry = cpm::geometry!(0.1, 0.0, 0.0);
/// The rolling map's type, with cells of type `C`.
pub type Rolling<C> = RollingGrid<SIDE, SIDE, C>;

/// The robot's pose and readings at cycle `k`.
pub fn cycle(k: usize) -> (Pose, [f32; 8]) {
    // k < 480: every integer below is exact in f32.
    let jump = if k >= CYCLES / 2 { 9.0 } else { 0.0 };
    let zig = (k % 40) as f32;
    let zag = if zig < 20.0 { zig } else { 40.0 - zig };
    let x = 1.0 + k as f32 * 0.05 + jump;
    let y = 3.0 + zag * 0.05;
    let theta = ((k * 37) % 600) as f32 * 0.01 - 3.0;
    let readings = core::array::from_fn(|s| 0.45 + ((k * 7 + s * 3) % 16) as f32 * 0.1);
    (Pose::new(x, y, theta), readings)
}

/// What the drive did.
#[derive(Default)]
pub struct Tally {
    /// Cycles accepted and refused.
    pub ok: usize,
    pub rejected: usize,
    /// Cells the cycles changed.
    pub updated: usize,
    /// Cells the recentres touched (left = entered).
    pub moved: usize,
    /// Cells handed over (those that left with evidence).
    pub handed: usize,
    /// FNV-1a over the handed-over cells: global index and probability bits.
    pub hash: u32,
}

fn fnv(h: u32, words: [u32; 3]) -> u32 {
    let mut h = h;
    for w in words {
        for b in w.to_le_bytes() {
            h = (h ^ u32::from(b)).wrapping_mul(0x0100_0193);
        }
    }
    h
}

/// The rig of the drive, built in place.
pub fn rig<P: AsPattern + ?Sized>(sop: &P) -> Option<Rig<'_, 8>> {
    let mut rig = Rig::new();
    for &mount in &RC_TANK_MOUNTS {
        rig.add(mount, sop).ok()?;
    }
    Some(rig)
}

/// One cycle: recentre (hashing what is handed over), then the rig cycle.
pub fn step<C: Cell>(rig: &Rig<'_, 8>, map: &mut Rolling<C>, k: usize, t: &mut Tally) {
    let (robot, readings) = cycle(k);
    let clamp = map.clamp();
    let mut hash = t.hash;
    let mut handed = 0;
    let moved = map.recenter(robot.x, robot.y, |gx, gy, c| {
        handed += 1;
        hash = fnv(hash, [gx as u32, gy as u32, c.read(&clamp).to_bits()]);
    });
    t.hash = hash;
    t.handed += handed;
    match moved.and_then(|m| map.update_rig(rig, robot, &readings).map(|u| (m, u))) {
        Ok((m, u)) => {
            t.ok += 1;
            t.moved += m;
            t.updated += u.updated;
        }
        Err(_) => t.rejected += 1,
    }
}

/// Print the results, one `result:` line at a time through `out`.
pub fn report<C: Cell>(t: &Tally, map: &Rolling<C>, out: &mut impl FnMut(&[u8])) {
    let mut line = Line::new();
    let (ox, oy) = map.window_origin();
    out(line
        .str("result: rolling ")
        .dec(SIDE)
        .str("x")
        .dec(SIDE)
        .str(" cells of ")
        .dec(C::BYTES)
        .str(" B, window at ")
        .str(if ox < 0 { "-" } else { "" })
        .dec(ox.unsigned_abs() as usize)
        .str(",")
        .str(if oy < 0 { "-" } else { "" })
        .dec(oy.unsigned_abs() as usize)
        .end());
    out(line
        .str("result: rolling cycles ok ")
        .dec(t.ok)
        .str(" rejected ")
        .dec(t.rejected)
        .str(" updated ")
        .dec(t.updated)
        .end());
    out(line
        .str("result: rolling moved ")
        .dec(t.moved)
        .str(" handed ")
        .dec(t.handed)
        .str(" hash ")
        .hex(t.hash)
        .end());
    let mut h: u32 = 0x811c_9dc5;
    for (x, y, p) in map.view().iter() {
        h = fnv(h, [x as u32, y as u32, p.to_bits()]);
    }
    out(line.str("result: rolling window hash ").hex(h).end());
}
