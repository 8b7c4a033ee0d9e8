//! The firmware's fixed script, shared word for word by the firmware
//! (`examples/firmware`, `mod script`) and the host program
//! (`examples/firmware_host.rs`, `#[path]`), so that both run the same calls
//! on the same data and print the same `result:` lines.
//!
//! The script: the paper's RC tank (8 Polaroid sonars, 10 cm cells) drives
//! 40 rig cycles around a box in a 3 m room (two of them bad input, which
//! must be rejected without a change), a hand-held sonar takes 8 single
//! readings into a 24 × 24 window map, and a team map fuses the robot's map
//! (Eq. 6, `merge`) and the window (`merge_window`). The printout is a
//! checksum of every cell of each map, the cell counts by class and the
//! probabilities (with their f32 bits) of a few cells.
//!
//! Everything here is no_std, allocation-free and panic-free: the firmware's
//! release build fails to link if any panic is reachable (see its
//! `panic_handler`). Numbers are formatted by [`Line`], not `core::fmt`.

use cpm::{
    AsGrid, Cell, Clamp, Error, FieldOfView, Geometry, Grid, Pattern, PatternSpec, Pose, Rig,
    RigUpdate, pattern_capacity,
};

include!("script_data.rs");

/// The paper's sonar.
pub const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
/// Cell size, metres.
pub const CELL: f32 = 0.1;
/// Entries of the sonar's pattern at 10 cm, `K = 1`.
pub const N: usize = pattern_capacity(&SONAR, CELL, 1);
/// The sonar occupancy pattern's parameters.
pub const SPEC: PatternSpec = PatternSpec::new(SONAR, CELL, 1);
/// The sonar occupancy pattern's type.
pub type Sop = Pattern<N>;
/// Side of the hand-held sonar's window map, cells.
pub const WINDOW: usize = 24;
/// The window map's type, with cells of type `C`.
pub type Window<C> = Grid<WINDOW, WINDOW, C>;
/// The window's lower-left corner in the world, metres.
const WINDOW_ORIGIN: f32 = 0.4;
/// Side of the room the script runs in, metres (the smallest map, 32 × 32 at
/// 10 cm, covers it exactly; larger maps are centred on it).
const ROOM: f32 = 3.2;

/// Cells whose probabilities are printed: a label and a world point.
const PROBES: [(&str, f32, f32); 6] = [
    ("left wall", 0.05, 1.55),
    ("right wall", 3.05, 1.05),
    ("floor", 0.65, 1.55),
    ("box face", 1.35, 1.55),
    ("box inside", 1.65, 1.55),
    ("corner", 0.05, 0.05),
];

/// What the script did.
#[derive(Debug, Clone, Copy, Default)]
pub struct Summary {
    /// Rig cycles that the crate accepted.
    pub cycles_ok: usize,
    /// Rig cycles that the crate rejected (bad input).
    pub cycles_rejected: usize,
    /// Rejected cycles that changed the map (must be 0).
    pub rejected_changed: usize,
    /// The accepted cycles' reports, summed.
    pub rig: RigUpdate,
    /// Single readings accepted.
    pub singles_ok: usize,
    /// Single readings rejected.
    pub singles_rejected: usize,
    /// Cells changed by the single readings.
    pub singles_updated: usize,
    /// Merges that failed (must be 0).
    pub merge_errors: usize,
}

/// The map's lower-left corner for a `side × side` map centred on the room
/// (a constant expression, for `cpm::geometry!`).
pub const fn origin(side: usize) -> f32 {
    0.5 * (ROOM - side as f32 * CELL)
}

/// At boot: place the maps in the world and build the sonar's pattern in
/// place.
///
/// # Errors
/// Whatever the crate reports for the geometry or the pattern.
pub fn boot<const S: usize, C: Cell>(
    sop: &mut Sop,
    prebuilt: Option<&[f32]>,
    map: &mut Grid<S, S, C>,
    window: &mut Window<C>,
    team: &mut Grid<S, S, C>,
) -> Result<(), Error> {
    let o = origin(S);
    let geometry = Geometry::new(CELL, o, o)?;
    map.place(geometry, Clamp::PAPER);
    team.place(geometry, Clamp::PAPER);
    window.place(
        Geometry::new(CELL, WINDOW_ORIGIN, WINDOW_ORIGIN)?,
        Clamp::PAPER,
    );
    match prebuilt {
        // Values computed on the host at build time: no area geometry here.
        Some(values) => sop.restore(&SPEC, values),
        None => sop.build_spec(&SPEC),
    }
}

/// FNV-1a over the f32 bits of every cell's probability: equal checksums
/// mean equal maps (up to FNV collisions, which a bug does not aim for).
pub fn checksum<C: Cell, G: AsGrid<C> + ?Sized>(grid: &G) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for (_, _, p) in grid.as_grid().iter() {
        for b in p.to_bits().to_le_bytes() {
            h = (h ^ u32::from(b)).wrapping_mul(0x0100_0193);
        }
    }
    h
}

/// The window's offset in the team map, cells.
fn window_offset(side: usize) -> usize {
    // (WINDOW_ORIGIN − origin) / CELL in integers: 4 + (side − 32) / 2.
    (side / 2).saturating_sub(12)
}

/// Run the script on booted maps.
pub fn run<const S: usize, C: Cell>(
    sop: &Sop,
    map: &mut Grid<S, S, C>,
    window: &mut Window<C>,
    team: &mut Grid<S, S, C>,
) -> Summary {
    let rig = Rig::rc_tank(sop);
    let mut s = Summary::default();
    for (robot, readings) in &CYCLES {
        let before = checksum(map);
        match map.update_rig(&rig, *robot, readings) {
            Ok(u) => {
                s.cycles_ok += 1;
                s.rig.updated += u.updated;
                s.rig.off_map += u.off_map;
                s.rig.no_echo += u.no_echo;
                s.rig.ignored += u.ignored;
            }
            Err(_) => {
                s.cycles_rejected += 1;
                s.rejected_changed += usize::from(checksum(map) != before);
            }
        }
    }
    for (sensor, reading) in &SINGLES {
        match window.update(sop, *sensor, *reading) {
            Ok(u) => {
                s.singles_ok += 1;
                s.singles_updated += u.updated;
            }
            Err(_) => s.singles_rejected += 1,
        }
    }
    if team.merge(map).is_err() {
        s.merge_errors += 1;
    }
    let off = window_offset(S);
    if team.merge_window(window, off, off).is_err() {
        s.merge_errors += 1;
    }
    s
}

/// Print the results, one `result:` line at a time through `out`.
pub fn report<const S: usize, C: Cell>(
    s: &Summary,
    map: &Grid<S, S, C>,
    window: &Window<C>,
    team: &Grid<S, S, C>,
    out: &mut impl FnMut(&[u8]),
) {
    let mut line = Line::new();
    line.str("result: map ")
        .dec(S)
        .str("x")
        .dec(S)
        .str(" cells of ")
        .dec(C::BYTES)
        .str(" B")
        .str(" origin bits ")
        .hex(map.geometry().origin_x().to_bits());
    out(line.end());
    line.str("result: cycles ok ")
        .dec(s.cycles_ok)
        .str(" rejected ")
        .dec(s.cycles_rejected)
        .str(" rejected-and-changed ")
        .dec(s.rejected_changed);
    out(line.end());
    line.str("result: rig updated ")
        .dec(s.rig.updated)
        .str(" off-map ")
        .dec(s.rig.off_map)
        .str(" no-echo ")
        .dec(s.rig.no_echo)
        .str(" ignored ")
        .dec(s.rig.ignored);
    out(line.end());
    line.str("result: singles ok ")
        .dec(s.singles_ok)
        .str(" rejected ")
        .dec(s.singles_rejected)
        .str(" updated ")
        .dec(s.singles_updated)
        .str(" merge errors ")
        .dec(s.merge_errors);
    out(line.end());
    line.str("result: checksum map ")
        .hex(checksum(map))
        .str(" window ")
        .hex(checksum(window))
        .str(" team ")
        .hex(checksum(team));
    out(line.end());
    match team.counts(0.65, 0.35) {
        Ok(c) => line
            .str("result: team occupied ")
            .dec(c.occupied)
            .str(" free ")
            .dec(c.free)
            .str(" unknown ")
            .dec(c.unknown),
        Err(_) => line.str("result: team counts failed"),
    };
    out(line.end());
    // The other queries: by index, world point to cell and back, and every
    // cell through the iterator (hashed: index and probability bits).
    let (ix, iy) = team.cell_of(1.35, 1.55).unwrap_or((usize::MAX, 0));
    let (cx, cy) = team.cell_center(ix, iy).unwrap_or((f32::NAN, f32::NAN));
    let view = team.view();
    let mut h: u32 = 0x811c_9dc5;
    for (x, y, p) in team.iter() {
        for word in [x as u32, y as u32, p.to_bits()] {
            h = (h ^ word).wrapping_mul(0x0100_0193);
        }
    }
    line.str("result: box face cell ")
        .dec(ix)
        .str(",")
        .dec(iy)
        .str(" centre bits ")
        .hex(cx.to_bits())
        .str(",")
        .hex(cy.to_bits())
        .str(" view p bits ")
        .hex(view.probability(ix, iy).unwrap_or(f32::NAN).to_bits())
        .str(" p bits ")
        .hex(team.probability(ix, iy).unwrap_or(f32::NAN).to_bits())
        .str(" iter hash ")
        .hex(h);
    out(line.end());
    for (label, x, y) in PROBES {
        line.str("result: p ").str(label).str(" = ");
        match team.probability_at(x, y) {
            Some(p) => line.prob(p).str(" bits ").hex(p.to_bits()),
            None => line.str("off map"),
        };
        out(line.end());
    }
}

/// A line of text in a fixed buffer; what does not fit is dropped. No
/// `core::fmt`, no panic.
pub struct Line {
    buf: [u8; 160],
    len: usize,
}

impl Default for Line {
    fn default() -> Self {
        Self::new()
    }
}

impl Line {
    /// An empty line.
    pub const fn new() -> Self {
        Line {
            buf: [0; 160],
            len: 0,
        }
    }

    fn byte(&mut self, b: u8) -> &mut Self {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = b;
            self.len += 1;
        }
        self
    }

    /// Append text.
    pub fn str(&mut self, s: &str) -> &mut Self {
        for &b in s.as_bytes() {
            self.byte(b);
        }
        self
    }

    /// Append an unsigned number in decimal.
    pub fn dec(&mut self, v: usize) -> &mut Self {
        self.dec64(v as u64)
    }

    /// Append an unsigned 64-bit number in decimal.
    pub fn dec64(&mut self, mut v: u64) -> &mut Self {
        let mut digits = [0u8; 20];
        let mut n = 0;
        loop {
            if let Some(d) = digits.get_mut(n) {
                *d = b'0' + (v % 10) as u8;
            }
            n += 1;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        for k in (0..n).rev() {
            if let Some(&d) = digits.get(k) {
                self.byte(d);
            }
        }
        self
    }

    /// Append `0x` and eight hex digits.
    pub fn hex(&mut self, v: u32) -> &mut Self {
        self.str("0x");
        for k in (0..8).rev() {
            let nibble = ((v >> (4 * k)) & 0xf) as u8;
            self.byte(if nibble < 10 {
                b'0' + nibble
            } else {
                b'a' + nibble - 10
            });
        }
        self
    }

    /// Append a probability in `[0, 1]` with six decimals (display only:
    /// the bits are what is compared).
    pub fn prob(&mut self, p: f32) -> &mut Self {
        // Saturating cast: NaN is 0, anything above 1 is capped.
        let micro = ((p * 1.0e6 + 0.5) as u32).min(1_000_000);
        self.byte(b'0' + (micro / 1_000_000) as u8).byte(b'.');
        let frac = micro % 1_000_000;
        let mut unit = 100_000;
        while unit > 0 {
            self.byte(b'0' + (frac / unit % 10) as u8);
            unit /= 10;
        }
        self
    }

    /// The line with a newline appended, and the buffer emptied for the
    /// next line.
    pub fn end(&mut self) -> &[u8] {
        if self.len == self.buf.len() {
            self.len -= 1;
        }
        self.byte(b'\n');
        let n = core::mem::take(&mut self.len);
        self.buf.get(..n).unwrap_or(&[])
    }
}
