//! The safe side of the API: what each exported function does, on
//! references and slices that `abi` has checked. No raw pointer is read
//! here; every error is a status code and nothing panics.

#![allow(
    irrefutable_let_patterns,
    reason = "with the compact cell types left out (features), a map is always a float map"
)]

#[cfg(feature = "p8")]
use cpm::P8;
#[cfg(feature = "p16")]
use cpm::P16;
use cpm::exchange::Change;
use cpm::link::{LeaderLink, Phase, RobotEvent, RobotLink, Timing};
use cpm::wire::{self, Ack, Expect, Packet, Resync, UpdateHeader};
use cpm::{
    BelowMinRange, Clamp, Error, FieldOfView, Geometry, GridView, GridViewMut, NoEcho, Outcome,
    PatternSlice, PatternSpec, Rig,
};

use crate::status::*;
use crate::types::*;
use core::mem::align_of;

/// A status: `Ok` or a negative code.
pub(crate) type Status<T = ()> = Result<T, i32>;

/// What a `cpm_map` handle holds: where the cells are and how to read them.
/// The cells are re-borrowed for each call (by `abi`), never kept borrowed
/// between calls, so C may read them between calls.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MapState {
    /// First byte of the caller's cell buffer.
    pub cells: *mut u8,
    /// Cells in the buffer, `width * height`.
    pub len: usize,
    pub width: usize,
    pub height: usize,
    pub cell_type: u8,
    pub geometry: Geometry,
    pub clamp: Clamp,
}

/// What a `cpm_robot_link` handle holds.
pub(crate) struct RobotState {
    pub link: RobotLink<CPM_LINK_MAX_CELLS>,
    pub expect: Expect,
}

/// What a `cpm_leader_link` handle holds.
pub(crate) struct LeaderState {
    pub link: LeaderLink,
    pub expect: Expect,
}

/// The rig a `cpm_rig` holds: its patterns are `cpm_pattern` handles.
pub(crate) type RigState = Rig<'static, CPM_RIG_MAX_SENSORS>;

/// A map of any cell type, read-only.
pub(crate) enum AnyRef<'a> {
    F32(GridView<'a, f32>),
    #[cfg(feature = "p16")]
    P16(GridView<'a, P16>),
    #[cfg(feature = "p8")]
    P8(GridView<'a, P8>),
}

/// A map of any cell type, mutable.
pub(crate) enum AnyMut<'a> {
    F32(GridViewMut<'a, f32>),
    #[cfg(feature = "p16")]
    P16(GridViewMut<'a, P16>),
    #[cfg(feature = "p8")]
    P8(GridViewMut<'a, P8>),
}

/// Run `$e` with `$v` bound to the typed view inside an [`AnyRef`] or
/// [`AnyMut`] (one copy of the code per cell type).
macro_rules! each {
    ($any:expr, $kind:ident, $v:ident => $e:expr) => {
        match $any {
            $kind::F32($v) => $e,
            #[cfg(feature = "p16")]
            $kind::P16($v) => $e,
            #[cfg(feature = "p8")]
            $kind::P8($v) => $e,
        }
    };
    ($any:expr, $kind:ident, mut $v:ident => $e:expr) => {
        match $any {
            $kind::F32(mut $v) => $e,
            #[cfg(feature = "p16")]
            $kind::P16(mut $v) => $e,
            #[cfg(feature = "p8")]
            $kind::P8(mut $v) => $e,
        }
    };
}

/// Bytes per cell of a cell type, or `CPM_E_CELL_TYPE`.
pub(crate) fn cell_bytes(cell_type: u8) -> Status<usize> {
    match cell_type {
        CPM_CELL_F32 => Ok(4),
        #[cfg(feature = "p16")]
        CPM_CELL_P16 => Ok(2),
        #[cfg(feature = "p8")]
        CPM_CELL_P8 => Ok(1),
        _ => Err(CPM_E_CELL_TYPE),
    }
}

/// Alignment of a cell type's cells.
pub(crate) fn cell_align(cell_type: u8) -> Status<usize> {
    match cell_type {
        CPM_CELL_F32 => Ok(align_of::<f32>()),
        #[cfg(feature = "p16")]
        CPM_CELL_P16 => Ok(align_of::<P16>()),
        #[cfg(feature = "p8")]
        CPM_CELL_P8 => Ok(align_of::<P8>()),
        _ => Err(CPM_E_CELL_TYPE),
    }
}

/// Bytes of a `width × height` map's cells; `CPM_E_INVALID_DIMENSIONS` for
/// a zero or too large dimension.
pub(crate) fn map_bytes(cell_type: u8, width: u32, height: u32) -> Status<usize> {
    let bytes = cell_bytes(cell_type)?;
    let (w, h) = (width as usize, height as usize);
    if w == 0 || h == 0 || w > cpm::MAX_DIMENSION || h > cpm::MAX_DIMENSION {
        return Err(CPM_E_INVALID_DIMENSIONS);
    }
    w.checked_mul(h)
        .and_then(|n| n.checked_mul(bytes))
        .ok_or(CPM_E_INVALID_DIMENSIONS)
}

/// The geometry and clamp of a map to place, checked.
pub(crate) fn layout(
    cell_size: f32,
    origin_x: f32,
    origin_y: f32,
    lower: f32,
    upper: f32,
) -> Status<(Geometry, Clamp)> {
    let geometry = Geometry::new(cell_size, origin_x, origin_y).map_err(of_error)?;
    let clamp = Clamp::new(lower, upper).map_err(of_error)?;
    Ok((geometry, clamp))
}

/// Every cell back to 0.5 (unknown). O(W·H) stores.
pub(crate) fn clear(map: AnyMut<'_>) {
    each!(map, AnyMut, mut v => v.clear());
}

pub(crate) fn info(st: &MapState) -> cpm_map_info {
    // Dimensions were checked against MAX_DIMENSION (< 2^32) when placed.
    cpm_map_info {
        width: u32::try_from(st.width).unwrap_or(u32::MAX),
        height: u32::try_from(st.height).unwrap_or(u32::MAX),
        cell_size: st.geometry.cell_size(),
        origin_x: st.geometry.origin_x(),
        origin_y: st.geometry.origin_y(),
        lower: st.clamp.lower(),
        upper: st.clamp.upper(),
        cell_type: st.cell_type,
    }
}

pub(crate) fn probability(map: AnyRef<'_>, ix: u32, iy: u32) -> Status<f32> {
    each!(map, AnyRef, v => v.probability(ix as usize, iy as usize)).ok_or(CPM_E_OFF_MAP)
}

pub(crate) fn probability_at(map: AnyRef<'_>, x: f32, y: f32) -> Status<f32> {
    each!(map, AnyRef, v => v.probability_at(x, y)).ok_or(CPM_E_OFF_MAP)
}

pub(crate) fn cell_of(map: AnyRef<'_>, x: f32, y: f32) -> Status<(u32, u32)> {
    let (ix, iy) = each!(map, AnyRef, v => v.cell_of(x, y)).ok_or(CPM_E_OFF_MAP)?;
    // Below MAX_DIMENSION.
    match (u32::try_from(ix), u32::try_from(iy)) {
        (Ok(ix), Ok(iy)) => Ok((ix, iy)),
        _ => Err(CPM_E_OFF_MAP),
    }
}

pub(crate) fn cell_center(map: AnyRef<'_>, ix: u32, iy: u32) -> Status<(f32, f32)> {
    each!(map, AnyRef, v => v.cell_center(ix as usize, iy as usize)).ok_or(CPM_E_OFF_MAP)
}

pub(crate) fn counts(map: AnyRef<'_>, occupied_at: f32, free_at: f32) -> Status<cpm_counts> {
    let c = each!(map, AnyRef, v => v.counts(occupied_at, free_at)).map_err(of_error)?;
    Ok(cpm_counts {
        occupied: c.occupied,
        free: c.free,
        unknown: c.unknown,
    })
}

fn outcome(o: Outcome) -> u8 {
    match o {
        Outcome::Echo => CPM_OUTCOME_ECHO,
        Outcome::NoEcho => CPM_OUTCOME_NO_ECHO,
        Outcome::FreeUpTo => CPM_OUTCOME_FREE_UP_TO,
        Outcome::BelowMinRange => CPM_OUTCOME_BELOW_MIN_RANGE,
        Outcome::Skipped => CPM_OUTCOME_SKIPPED,
        _ => CPM_OUTCOME_OTHER,
    }
}

pub(crate) fn update(
    map: AnyMut<'_>,
    pattern: &PatternSlice<'_>,
    sensor: cpm_pose,
    reading: f32,
) -> Status<cpm_update> {
    let pose = cpm::Pose::from(sensor);
    let u = each!(map, AnyMut, mut v => v.update(pattern, pose, reading)).map_err(of_error)?;
    Ok(cpm_update {
        updated: u.updated,
        off_map: u.off_map,
        outcome: outcome(u.outcome),
    })
}

pub(crate) fn update_rig(
    map: AnyMut<'_>,
    rig: &RigState,
    robot: cpm_pose,
    readings: &[f32],
) -> Status<cpm_rig_update> {
    update_rig_at(map, rig, robot, readings).map_err(|(code, _)| code)
}

/// As [`update_rig`], the error with the index of the sensor it is about
/// (`cpm::Error::Sensor`), or `CPM_NO_SENSOR`.
pub(crate) fn update_rig_at(
    map: AnyMut<'_>,
    rig: &RigState,
    robot: cpm_pose,
    readings: &[f32],
) -> Result<cpm_rig_update, (i32, usize)> {
    if readings.len() != rig.len() {
        return Err((CPM_E_READING_COUNT, CPM_NO_SENSOR));
    }
    let pose = cpm::Pose::from(robot);
    let u = each!(map, AnyMut, mut v => v.update_rig(rig, pose, readings)).map_err(|e| {
        let sensor = match e {
            Error::Sensor { index, .. } => index,
            _ => CPM_NO_SENSOR,
        };
        (of_error(e), sensor)
    })?;
    Ok(cpm_rig_update {
        updated: u.updated,
        off_map: u.off_map,
        no_echo: u.no_echo,
        ignored: u.ignored,
        skipped: u.skipped,
    })
}

/// Eq. 6 into `dst`: `merge` (whole maps) or, with an offset, `merge_window`.
pub(crate) fn merge(dst: AnyMut<'_>, src: AnyRef<'_>, offset: Option<(u32, u32)>) -> Status {
    let r = each!(dst, AnyMut, mut d => each!(src, AnyRef, s => match offset {
        None => d.merge(&s),
        Some((ox, oy)) => d.merge_window(&s, ox as usize, oy as usize),
    }));
    r.map_err(of_error)
}

pub(crate) fn expect(map: AnyRef<'_>) -> cpm_expect {
    let e = each!(map, AnyRef, v => Expect::new(v.width(), v.height(), &v.geometry()));
    cpm_expect {
        fingerprint: e.fingerprint,
        cells: e.cells,
    }
}

/// The paper's sonar.
pub(crate) fn polaroid_6500() -> cpm_fov {
    let f = FieldOfView::POLAROID_6500;
    cpm_fov {
        max_range: f.max_range(),
        angle: f.angle(),
        min_range: f.min_range(),
        no_return_at: 0.0,
        free_up_to: 0.0,
        no_echo: CPM_NO_ECHO_FREE_TO_RANGE,
        below_min_range: CPM_BELOW_MIN_IGNORE,
    }
}

/// The checked field of view of a `cpm_fov`.
pub(crate) fn fov(f: &cpm_fov) -> Status<FieldOfView> {
    let below = match f.below_min_range {
        CPM_BELOW_MIN_IGNORE => BelowMinRange::Ignore,
        CPM_BELOW_MIN_ECHO => BelowMinRange::Echo,
        _ => return Err(CPM_E_ARGUMENT),
    };
    let no_echo = match f.no_echo {
        CPM_NO_ECHO_FREE_TO_RANGE => NoEcho::FreeToRange,
        CPM_NO_ECHO_FREE_UP_TO => NoEcho::FreeUpTo(f.free_up_to),
        CPM_NO_ECHO_IGNORE => NoEcho::Ignore,
        _ => return Err(CPM_E_ARGUMENT),
    };
    let mut fov = FieldOfView::new(f.max_range, f.angle, f.min_range)
        .and_then(|v| v.with_no_echo(no_echo))
        .map_err(of_error)?
        .with_below_min_range(below);
    if f.no_return_at != 0.0 {
        fov = fov.with_no_return_at(f.no_return_at).map_err(of_error)?;
    }
    Ok(fov)
}

/// The spec of a pattern.
pub(crate) fn spec(f: &cpm_fov, cell_size: f32, oversample: u32) -> Status<PatternSpec> {
    Ok(PatternSpec::new(fov(f)?, cell_size, oversample))
}

/// Entries the pattern needs, or 0 for invalid parameters.
pub(crate) fn capacity(f: &cpm_fov, cell_size: f32, oversample: u32) -> usize {
    match spec(f, cell_size, oversample) {
        Ok(s) if s.capacity() != usize::MAX => s.capacity(),
        _ => 0,
    }
}

pub(crate) fn build<'a>(spec: &PatternSpec, buf: &'a mut [f32]) -> Status<PatternSlice<'a>> {
    PatternSlice::build(spec, buf).map_err(of_error)
}

pub(crate) fn restore<'a>(spec: &PatternSpec, values: &'a [f32]) -> Status<PatternSlice<'a>> {
    PatternSlice::restore(spec, values).map_err(of_error)
}

pub(crate) fn add(
    rig: &mut RigState,
    mount: cpm_pose,
    pattern: &'static PatternSlice<'static>,
) -> Status<usize> {
    rig.add(cpm::Pose::from(mount), pattern).map_err(of_error)
}

/// The rig of the paper's RC tank, all sensors with `pattern`.
pub(crate) fn rc_tank(pattern: &'static PatternSlice<'static>) -> Status<RigState> {
    let mut rig = RigState::new();
    for m in cpm::RC_TANK_MOUNTS {
        rig.add(m, pattern).map_err(of_error)?;
    }
    Ok(rig)
}

pub(crate) fn encode_update(
    header: &cpm_update_header,
    changes: &[cpm_change],
    buf: &mut [u8],
) -> Status<cpm_encoded> {
    let header = UpdateHeader {
        robot: header.robot,
        sequence: header.sequence,
        fingerprint: header.fingerprint,
    };
    // The core takes its own `Change`s: at most CPM_LINK_MAX_CELLS of
    // them per packet, copied to the stack (8 bytes each).
    let mut copy = [Change {
        index: 0,
        value: 0.5,
    }; CPM_LINK_MAX_CELLS];
    let n = changes.len().min(CPM_LINK_MAX_CELLS);
    for (slot, c) in copy.iter_mut().zip(changes) {
        *slot = Change::from(*c);
    }
    let e = wire::encode_update(&header, copy.get(..n).unwrap_or(&[]), buf).map_err(of_encode)?;
    Ok(cpm_encoded {
        bytes: e.bytes,
        changes: e.changes,
    })
}

pub(crate) fn encode_ack(p: &cpm_leader_packet, buf: &mut [u8]) -> Status<usize> {
    let ack = Ack {
        robot: p.robot,
        sequence: p.sequence,
        fingerprint: p.fingerprint,
        epoch: p.epoch,
    };
    wire::encode_ack(&ack, buf).map_err(of_encode)
}

pub(crate) fn encode_resync(p: &cpm_leader_packet, buf: &mut [u8]) -> Status<usize> {
    let resync = Resync {
        robot: p.robot,
        sequence: p.sequence,
        fingerprint: p.fingerprint,
        epoch: p.epoch,
    };
    wire::encode_resync(&resync, buf).map_err(of_encode)
}

fn expect_of(e: &cpm_expect) -> Expect {
    Expect {
        fingerprint: e.fingerprint,
        cells: e.cells,
    }
}

/// Decode a packet; an update's cells go into `cells` (which must hold
/// them all, or `CPM_E_SIZE` and nothing written).
pub(crate) fn decode(
    bytes: &[u8],
    expect: &cpm_expect,
    cells: &mut [cpm_change],
) -> Status<cpm_packet> {
    let packet = wire::decode(bytes, &expect_of(expect)).map_err(of_decode)?;
    Ok(match packet {
        Packet::Update { header, changes } => {
            if changes.len() > cells.len() {
                return Err(CPM_E_SIZE);
            }
            let n = changes.len();
            for (slot, c) in cells.iter_mut().zip(changes) {
                *slot = cpm_change::from(c);
            }
            cpm_packet {
                kind: CPM_PACKET_UPDATE,
                robot: header.robot,
                sequence: header.sequence,
                fingerprint: header.fingerprint,
                epoch: 0,
                changes: n,
            }
        }
        Packet::Ack(a) => cpm_packet {
            kind: CPM_PACKET_ACK,
            robot: a.robot,
            sequence: a.sequence,
            fingerprint: a.fingerprint,
            epoch: a.epoch,
            changes: 0,
        },
        Packet::Resync(r) => cpm_packet {
            kind: CPM_PACKET_RESYNC,
            robot: r.robot,
            sequence: r.sequence,
            fingerprint: r.fingerprint,
            epoch: r.epoch,
            changes: 0,
        },
    })
}

/// A robot link for `map` (a `float` map).
pub(crate) fn robot_link(
    robot: u8,
    map: AnyRef<'_>,
    first_sequence: u16,
    timeout_ms: u32,
    keepalive_ms: u32,
) -> Status<RobotState> {
    let AnyRef::F32(map) = map else {
        return Err(CPM_E_CELL_TYPE);
    };
    let expect = Expect::of(&map);
    let timing = Timing {
        timeout_ms,
        keepalive_ms,
    };
    Ok(RobotState {
        link: RobotLink::new(robot, expect, first_sequence, timing),
        expect,
    })
}

pub(crate) fn robot_poll(
    st: &mut RobotState,
    now_ms: u32,
    map: AnyRef<'_>,
    sent: AnyMut<'_>,
    buf: &mut [u8],
) -> Status<usize> {
    let (AnyRef::F32(map), AnyMut::F32(mut sent)) = (map, sent) else {
        return Err(CPM_E_CELL_TYPE);
    };
    let n = st
        .link
        .poll(now_ms, &map, &mut sent, buf)
        .map_err(of_link)?;
    Ok(n.unwrap_or(0))
}

pub(crate) fn robot_receive(
    st: &mut RobotState,
    bytes: &[u8],
    sent: AnyMut<'_>,
) -> Status<cpm_robot_event> {
    let AnyMut::F32(mut sent) = sent else {
        return Err(CPM_E_CELL_TYPE);
    };
    let packet = wire::decode(bytes, &st.expect).map_err(of_decode)?;
    let e = st.link.receive(&packet, &mut sent).map_err(of_link)?;
    let mut out = cpm_robot_event::default();
    match e {
        RobotEvent::Acked { cells } => {
            out.kind = CPM_ROBOT_ACKED;
            out.cells = cells;
        }
        RobotEvent::Synced { epoch } => {
            out.kind = CPM_ROBOT_SYNCED;
            out.epoch = epoch;
        }
        RobotEvent::Reset => out.kind = CPM_ROBOT_RESET,
        _ => out.kind = CPM_ROBOT_IGNORED,
    }
    Ok(out)
}

pub(crate) fn robot_phase(st: &RobotState) -> cpm_robot_phase {
    match st.link.phase() {
        Phase::Unsynced => cpm_robot_phase {
            phase: CPM_PHASE_UNSYNCED,
            sequence: st.link.next_sequence(),
            epoch: 0,
        },
        Phase::Hello { sequence } => cpm_robot_phase {
            phase: CPM_PHASE_HELLO,
            sequence,
            epoch: 0,
        },
        Phase::Synced { epoch } => cpm_robot_phase {
            phase: CPM_PHASE_SYNCED,
            sequence: st.link.next_sequence(),
            epoch,
        },
    }
}

pub(crate) fn leader_link(robot: u8, slot: AnyRef<'_>, epoch: u32) -> Status<LeaderState> {
    let AnyRef::F32(slot) = slot else {
        return Err(CPM_E_CELL_TYPE);
    };
    let expect = Expect::of(&slot);
    Ok(LeaderState {
        link: LeaderLink::new(robot, expect, epoch),
        expect,
    })
}

pub(crate) fn leader_receive(
    st: &mut LeaderState,
    bytes: &[u8],
    slot: AnyMut<'_>,
    changed: &mut [cpm_change],
    reply: &mut [u8; CPM_LEADER_PACKET_LEN],
) -> Status<cpm_received> {
    let AnyMut::F32(mut slot) = slot else {
        return Err(CPM_E_CELL_TYPE);
    };
    let packet = wire::decode(bytes, &st.expect).map_err(of_decode)?;
    // The core writes core `Change`s: receive into a stack buffer of the
    // link's packet size, then copy out.
    let mut buf = [Change {
        index: 0,
        value: 0.5,
    }; CPM_LINK_MAX_CELLS];
    let cap = changed.len().min(CPM_LINK_MAX_CELLS);
    let r = st
        .link
        .receive(
            &packet,
            &mut slot,
            buf.get_mut(..cap).unwrap_or(&mut []),
            reply,
        )
        .map_err(of_link)?;
    for (out, c) in changed.iter_mut().zip(buf.iter().take(r.applied)) {
        *out = cpm_change::from(*c);
    }
    Ok(cpm_received {
        applied: r.applied,
        reply: u8::from(r.reply),
    })
}

/// A `cpm::Error` as a status (for `abi`'s checks).
pub(crate) fn err(e: Error) -> i32 {
    of_error(e)
}
