//! The roaming script, shared word for word by the firmware (`--features
//! roam`, `mod roam`) and the host program (`examples/firmware_host.rs --
//! roam`, `#[path]`): the rolling script's drive (`rolling.rs`: 480 RC-tank
//! rig cycles, about 5 window widths with a 9 m jump) on the core's no_std
//! robot end, `cpm::roam::RobotEnd` (64 × 64 1-byte cells, an outbox of
//! [`OUT`] records, updates of at most [`R`]), paging out to a loopback
//! leader in the same program.
//!
//! The loopback leader keeps nothing: it acknowledges every update at once
//! and answers every page-in request with an empty archive (stamped with
//! the last update it acknowledged), so that every packet kind and the
//! robot end's state machine run, and the printout hashes every byte the
//! robot sent. The window is recentred one cell at a time towards the
//! robot, the link drained after each step: a jump whose leave records
//! exceed the outbox is made in steps, and a refused recentre
//! ([`cpm::roam::RoamError::OutboxFull`]) is counted.

use cpm::roam::{RobotConfig, RobotEnd, WANT_BYTES, update_bytes};
use cpm::{Cell, P8};

use crate::rolling::{self, LATTICE, SIDE};
use crate::script::Line;

/// Leave records the outbox holds.
pub const OUT: usize = 128;
/// Records per update.
pub const R: usize = 16;
/// The robot end of the script.
pub type End = RobotEnd<P8, SIDE, SIDE, OUT, R>;

/// The robot end, as the firmware's `static` holds it.
pub const fn end() -> End {
    RobotEnd::new(
        1,
        1,
        LATTICE,
        cpm::Clamp::PAPER,
        RobotConfig {
            timeout_ms: 100,
            max_records: R,
            max_want_cells: 256,
        },
    )
}

/// What the drive and the link did.
#[derive(Default)]
pub struct Tally {
    /// Cycles accepted and refused.
    pub ok: usize,
    pub rejected: usize,
    /// Cells the cycles changed.
    pub updated: usize,
    /// Recentre steps made, and refused (outbox full after draining).
    pub steps: usize,
    pub refused: usize,
    /// Packets from the robot: updates, requests, and their bytes.
    pub updates: usize,
    pub wants: usize,
    pub bytes: usize,
    /// FNV-1a over every byte the robot sent.
    pub hash: u32,
    /// Last update acknowledged.
    last: Option<u16>,
}

fn fnv(mut h: u32, bytes: &[u8]) -> u32 {
    for &b in bytes {
        h = (h ^ u32::from(b)).wrapping_mul(0x0100_0193);
    }
    h
}

/// A packet of the loopback leader: header, body, CRC.
fn reply(kind: u8, body: &[u8], out: &mut [u8]) -> Option<usize> {
    let head = [1, kind, 1, 1, 0, 0, 0];
    let n = head.len() + body.len();
    out.get_mut(..head.len())?.copy_from_slice(&head);
    out.get_mut(head.len()..n)?.copy_from_slice(body);
    let crc = cpm::wire::crc32(out.get(..n)?);
    out.get_mut(n..n + 4)?.copy_from_slice(&crc.to_le_bytes());
    Some(n + 4)
}

/// Deliver everything the robot has to send, and the leader's answers.
fn drain(end: &mut End, now: u32, t: &mut Tally) {
    let mut buf = [0u8; update_bytes(R)];
    let mut ans = [0u8; 32];
    // At most a window's worth of updates and requests: bounded.
    for _ in 0..SIDE * SIDE {
        let mut sent = false;
        if let Ok(Some(n)) = end.poll_update(now, &mut buf) {
            let Some(p) = buf.get(..n) else { return };
            t.updates += 1;
            t.bytes += n;
            t.hash = fnv(t.hash, p);
            let seq = [
                p.get(7).copied().unwrap_or(0),
                p.get(8).copied().unwrap_or(0),
            ];
            t.last = Some(u16::from_le_bytes(seq));
            if let Some(m) = reply(3, &seq, &mut ans) {
                end.receive(ans.get(..m).unwrap_or(&[]));
            }
            sent = true;
        }
        if let Ok(Some(n)) = end.want_now(now, &mut buf[..WANT_BYTES]) {
            let Some(p) = buf.get(..n) else { return };
            t.wants += 1;
            t.bytes += n;
            t.hash = fnv(t.hash, p);
            // Stamp, then the request's rectangle (x, y, w, h), no cells.
            let mut body = [0u8; 13];
            body[0] = u8::from(t.last.is_some());
            body[1..3].copy_from_slice(&t.last.unwrap_or(0).to_le_bytes());
            body[3..13].copy_from_slice(p.get(7..17).unwrap_or(&[0; 10]));
            if let Some(m) = reply(4, &body, &mut ans) {
                end.receive(ans.get(..m).unwrap_or(&[]));
            }
            sent = true;
        }
        if !sent {
            return;
        }
    }
}

/// One cycle: recentre on the robot one cell at a time (draining the link
/// after each step), then the rig cycle on the window.
pub fn step(rig: &cpm::Rig<'_, 8>, end: &mut End, k: usize, t: &mut Tally) {
    let (robot, readings) = rolling::cycle(k);
    let now = (k as u32).wrapping_mul(1000);
    let half = (SIDE / 2) as i32;
    if let Ok((gx, gy)) = end.grid().global_cell_of(robot.x, robot.y) {
        let target = (gx - half, gy - half);
        // A jump of 9 m is 90 steps; bounded.
        for _ in 0..4 * SIDE {
            let (cx, cy) = end.corner();
            if (cx, cy) == target {
                break;
            }
            let next = (cx + (target.0 - cx).signum(), cy + (target.1 - cy).signum());
            let mut done = end.recenter(next).is_ok();
            if !done {
                drain(end, now, t);
                done = end.recenter(next).is_ok();
            }
            if !done {
                t.refused += 1;
                break;
            }
            t.steps += 1;
            drain(end, now, t);
        }
    }
    match end.view_mut().update_rig(rig, robot, &readings) {
        Ok(u) => {
            t.ok += 1;
            t.updated += u.updated;
        }
        Err(_) => t.rejected += 1,
    }
    drain(end, now, t);
}

/// Print the results, one `result:` line at a time through `out`.
pub fn report(t: &Tally, end: &End, out: &mut impl FnMut(&[u8])) {
    let mut line = Line::new();
    out(line
        .str("result: roam cycles ok ")
        .dec(t.ok)
        .str(" rejected ")
        .dec(t.rejected)
        .str(" updated ")
        .dec(t.updated)
        .str(" steps ")
        .dec(t.steps)
        .str(" refused ")
        .dec(t.refused)
        .end());
    let s = end.stats();
    out(line
        .str("result: roam sent ")
        .dec(t.updates)
        .str(" updates ")
        .dec(t.wants)
        .str(" requests ")
        .dec(t.bytes)
        .str(" B hash ")
        .hex(t.hash)
        .str(" leaves ")
        .dec64(s.leaves)
        .str(" paged in ")
        .dec64(s.paged_in)
        .str(" blocked ")
        .dec64(s.blocked)
        .end());
    let clamp = end.grid().clamp();
    let mut h: u32 = 0x811c_9dc5;
    for (x, y, c) in end.grid().known() {
        h = fnv(h, &(x as u32).to_le_bytes());
        h = fnv(h, &(y as u32).to_le_bytes());
        h = fnv(h, &c.read(&clamp).to_bits().to_le_bytes());
    }
    out(line.str("result: roam window hash ").hex(h).end());
}
