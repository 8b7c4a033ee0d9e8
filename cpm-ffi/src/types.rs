//! The plain C structs and constants of the API (no pointers inside):
//! poses, fields of view, reports, packet headers. Every enumeration is an
//! integer with named constants, so no C value is an invalid Rust value.

use cpm::exchange::Change;

/// Cell type: `float` cells, 4 bytes, the probability itself.
pub const CPM_CELL_F32: u8 = 0;
/// Cell type: `cpm::P16`, 2 bytes (`uint16_t`), probability to 1/65535.
pub const CPM_CELL_P16: u8 = 1;
/// Cell type: `cpm::P8`, 1 byte (`uint8_t`), probability to 1/255.
pub const CPM_CELL_P8: u8 = 2;

/// Largest map width or height, cells (`cpm::MAX_DIMENSION`).
pub const CPM_MAX_DIMENSION: usize = 16_777_216;
/// Smallest cell size, metres (`cpm::MIN_CELL_SIZE`).
pub const CPM_MIN_CELL_SIZE: f32 = 1.0e-3;
/// Largest cell size, metres (`cpm::MAX_CELL_SIZE`).
pub const CPM_MAX_CELL_SIZE: f32 = 100.0;
/// Largest maximum range of a field of view, metres (`cpm::MAX_RANGE`).
pub const CPM_MAX_RANGE: f32 = 1000.0;
/// Largest oversampling factor of a pattern (`cpm::MAX_OVERSAMPLE`).
pub const CPM_MAX_OVERSAMPLE: u32 = 8;
/// The paper's clamp bounds (Eq. 5): every cell kept in
/// `[CPM_PAPER_LOWER, CPM_PAPER_UPPER]`.
pub const CPM_PAPER_LOWER: f32 = 1.0e-6;
/// The paper's upper clamp bound, `1 - 1e-6` as a `float`.
pub const CPM_PAPER_UPPER: f32 = 0.999_999;
/// Sensors a `cpm_rig` holds at most.
pub const CPM_RIG_MAX_SENSORS: usize = 16;
/// The `sensor` output of `cpm_map_update_rig_sensor` when the status is not
/// about one sensor of the rig: `SIZE_MAX` (the header's `CPM_NO_SENSOR`
/// comes from `cbindgen.toml`, as cbindgen cannot write `usize::MAX`).
pub(crate) const CPM_NO_SENSOR: usize = usize::MAX;
/// Cells a robot link's update in flight carries at most (and so at most
/// per packet it sends), and cells `cpm_wire_encode_update` and
/// `cpm_leader_link_receive` take per packet (they copy them to the stack,
/// 8 bytes each). A packet of 32 cells is at most 301 bytes.
pub const CPM_LINK_MAX_CELLS: usize = 32;
/// Bytes of an ack or a resync packet (`cpm::wire::LEADER_PACKET_LEN`).
pub const CPM_LEADER_PACKET_LEN: usize = 17;
/// The shortest packet buffer `cpm_robot_link_poll` takes
/// (`cpm::link::MIN_PACKET`): 13 bytes of overhead and one cell.
pub const CPM_MIN_PACKET: usize = 22;
/// Bytes of header and checksum in every packet (`cpm::wire::OVERHEAD`).
pub const CPM_PACKET_OVERHEAD: usize = 13;
/// Bytes one cell takes in an update, at most (`cpm::wire::MAX_CELL_LEN`).
pub const CPM_PACKET_MAX_CELL_LEN: usize = 9;
/// Entries of the pattern of the paper's sonar (`cpm_fov_polaroid_6500`) on
/// 10 cm cells, oversampling 1: the length of its pattern buffer,
/// `static float sop[CPM_POLAROID_6500_10CM_ENTRIES]`.
pub const CPM_POLAROID_6500_10CM_ENTRIES: usize = 84;
// The header's numbers are literals (cbindgen copies them); they are the
// core's.
const _: () = {
    assert!(
        CPM_POLAROID_6500_10CM_ENTRIES
            == cpm::pattern_capacity(&cpm::FieldOfView::POLAROID_6500, 0.1, 1)
    );
    assert!(CPM_MAX_DIMENSION == cpm::MAX_DIMENSION);
    assert!(CPM_MIN_CELL_SIZE == cpm::MIN_CELL_SIZE && CPM_MAX_CELL_SIZE == cpm::MAX_CELL_SIZE);
    assert!(CPM_MAX_RANGE == cpm::MAX_RANGE && CPM_MAX_OVERSAMPLE == cpm::MAX_OVERSAMPLE);
    assert!(CPM_PAPER_LOWER == cpm::PAPER_LOWER && CPM_PAPER_UPPER == cpm::PAPER_UPPER);
    assert!(CPM_LEADER_PACKET_LEN == cpm::wire::LEADER_PACKET_LEN);
    assert!(CPM_MIN_PACKET == cpm::link::MIN_PACKET);
    assert!(CPM_PACKET_OVERHEAD == cpm::wire::OVERHEAD);
    assert!(CPM_PACKET_MAX_CELL_LEN == cpm::wire::MAX_CELL_LEN);
};

/// Below-minimum-range policy: drop the reading (the default).
pub const CPM_BELOW_MIN_IGNORE: u8 = 0;
/// Below-minimum-range policy: use it as an echo at the measured distance.
pub const CPM_BELOW_MIN_ECHO: u8 = 1;
/// No-echo policy: the whole cone is free (the paper's Eq. 2).
pub const CPM_NO_ECHO_FREE_TO_RANGE: u8 = 0;
/// No-echo policy: free up to `cpm_fov.free_up_to` metres.
pub const CPM_NO_ECHO_FREE_UP_TO: u8 = 1;
/// No-echo policy: the reading changes nothing.
pub const CPM_NO_ECHO_IGNORE: u8 = 2;

/// How one reading was read (`cpm_update.outcome`): an echo in range.
pub const CPM_OUTCOME_ECHO: u8 = 0;
/// No echo: the whole cone was marked free.
pub const CPM_OUTCOME_NO_ECHO: u8 = 1;
/// No return, trusted up to a shorter range.
pub const CPM_OUTCOME_FREE_UP_TO: u8 = 2;
/// Below the minimum range and ignored: nothing changed.
pub const CPM_OUTCOME_BELOW_MIN_RANGE: u8 = 3;
/// Skipped: nothing changed.
pub const CPM_OUTCOME_SKIPPED: u8 = 4;
/// An outcome this version of the C API does not know by name.
pub const CPM_OUTCOME_OTHER: u8 = 255;

/// Packet kind (`cpm_packet.kind`): an update, robot to leader.
pub const CPM_PACKET_UPDATE: u8 = 1;
/// An acknowledgement, leader to robot.
pub const CPM_PACKET_ACK: u8 = 2;
/// A request for the robot's whole map, leader to robot.
pub const CPM_PACKET_RESYNC: u8 = 3;

/// What `cpm_robot_link_receive` did: the update in flight was acked.
pub const CPM_ROBOT_ACKED: u8 = 1;
/// The hello was acked: synced with the leader of `epoch`.
pub const CPM_ROBOT_SYNCED: u8 = 2;
/// A resync was honoured: `sent` is all unknown, everything is sent again.
pub const CPM_ROBOT_RESET: u8 = 3;
/// A duplicate or late packet: nothing changed.
pub const CPM_ROBOT_IGNORED: u8 = 4;

/// Robot link phase: no leader known, sending probes.
pub const CPM_PHASE_UNSYNCED: u8 = 0;
/// Sending the hello numbered `sequence` until it is acked.
pub const CPM_PHASE_HELLO: u8 = 1;
/// Exchanging updates with the leader of `epoch`.
pub const CPM_PHASE_SYNCED: u8 = 2;

/// A pose: metres and radians (a robot in the world, or a sensor on the
/// robot: x forward, y left). 12 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct cpm_pose {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// Heading, radians.
    pub theta: f32,
}

impl From<cpm_pose> for cpm::Pose {
    fn from(p: cpm_pose) -> Self {
        cpm::Pose::new(p.x, p.y, p.theta)
    }
}

/// A range sensor's field of view (`cpm::FieldOfView`), checked when a
/// pattern is built from it. 24 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct cpm_fov {
    /// Maximum range, metres, in `(0, CPM_MAX_RANGE]`.
    pub max_range: f32,
    /// Perception angle, radians, in `(0, pi]`.
    pub angle: f32,
    /// Readings below this many metres are not trusted; `[0, max_range)`.
    pub min_range: f32,
    /// Readings at or above this many metres mean "no return"; 0 means
    /// `max_range`, otherwise at least `max_range` (`INFINITY`: never).
    pub no_return_at: f32,
    /// With `CPM_NO_ECHO_FREE_UP_TO`: the free range, metres, positive.
    pub free_up_to: f32,
    /// `CPM_NO_ECHO_FREE_TO_RANGE`, `CPM_NO_ECHO_FREE_UP_TO` or
    /// `CPM_NO_ECHO_IGNORE`.
    pub no_echo: u8,
    /// `CPM_BELOW_MIN_IGNORE` or `CPM_BELOW_MIN_ECHO`.
    pub below_min_range: u8,
}

/// What one reading did (`cpm::Update`). 12 bytes on 32-bit targets.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_update {
    /// Map cells whose evidence the reading changed.
    pub updated: usize,
    /// Off-map cells of the region the reading covers (an upper bound).
    pub off_map: usize,
    /// `CPM_OUTCOME_*`.
    pub outcome: u8,
}

/// What one rig cycle did (`cpm::RigUpdate`). 20 bytes on 32-bit targets.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_rig_update {
    /// Map cells changed, summed over the sensors.
    pub updated: usize,
    /// Off-map cells, summed over the sensors.
    pub off_map: usize,
    /// Readings without an echo.
    pub no_echo: usize,
    /// Readings below the minimum range, ignored.
    pub ignored: usize,
    /// Readings skipped.
    pub skipped: usize,
}

/// Cells by class (`cpm::Counts`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_counts {
    /// Cells with `p >= occupied_at`.
    pub occupied: usize,
    /// Cells with `p <= free_at`.
    pub free: usize,
    /// The rest.
    pub unknown: usize,
}

/// A placed map's dimensions, cell type, place in the world and bounds.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct cpm_map_info {
    /// Width, cells.
    pub width: u32,
    /// Height, cells.
    pub height: u32,
    /// Cell size, metres.
    pub cell_size: f32,
    /// World x of the map's lower-left corner, metres.
    pub origin_x: f32,
    /// World y of the map's lower-left corner, metres.
    pub origin_y: f32,
    /// Lower clamp bound of every cell.
    pub lower: f32,
    /// Upper clamp bound of every cell.
    pub upper: f32,
    /// `CPM_CELL_*`.
    pub cell_type: u8,
}

/// One cell of a map: its row-major index (`iy * width + ix`) and its
/// probability (`cpm::exchange::Change`). 8 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct cpm_change {
    /// Row-major cell index.
    pub index: u32,
    /// Occupancy probability, in `(0, 1)`.
    pub value: f32,
}

impl From<cpm_change> for Change {
    fn from(c: cpm_change) -> Self {
        Change {
            index: c.index,
            value: c.value,
        }
    }
}

impl From<Change> for cpm_change {
    fn from(c: Change) -> Self {
        cpm_change {
            index: c.index,
            value: c.value,
        }
    }
}

/// What a packet is checked against: the receiving map
/// (`cpm::wire::Expect`; `cpm_map_expect` fills it).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_expect {
    /// `cpm::wire::fingerprint` of the map's width, height and geometry.
    pub fingerprint: u32,
    /// Its number of cells: every index must be below it.
    pub cells: usize,
}

/// The header of an update, robot to leader (`cpm::wire::UpdateHeader`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_update_header {
    /// The sending robot.
    pub robot: u8,
    /// The robot's packet number (wraps).
    pub sequence: u16,
    /// The fingerprint of the robot's map.
    pub fingerprint: u32,
}

/// An ack or a resync, leader to robot (`cpm::wire::Ack`,
/// `cpm::wire::Resync`: the same fields).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_leader_packet {
    /// The robot it is for.
    pub robot: u8,
    /// Ack: the update acknowledged. Resync: the update it answers.
    pub sequence: u16,
    /// The fingerprint of the map.
    pub fingerprint: u32,
    /// The leader's epoch.
    pub epoch: u32,
}

/// What `cpm_wire_encode_update` wrote (`cpm::wire::Encoded`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_encoded {
    /// Length of the packet: send `buf[0 .. bytes]`.
    pub bytes: usize,
    /// Changes it carries: pass `changes + changes` to the next packet.
    pub changes: usize,
}

/// A decoded, validated packet (`cpm::wire::Packet`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_packet {
    /// `CPM_PACKET_UPDATE`, `CPM_PACKET_ACK` or `CPM_PACKET_RESYNC`.
    pub kind: u8,
    /// The robot it is from (update) or for (ack, resync).
    pub robot: u8,
    /// Its sequence number.
    pub sequence: u16,
    /// Its map's fingerprint.
    pub fingerprint: u32,
    /// Ack and resync: the leader's epoch; 0 for an update.
    pub epoch: u32,
    /// Update: the cells it carries (copied into the caller's array); 0
    /// otherwise.
    pub changes: usize,
}

/// What `cpm_robot_link_receive` did (`cpm::link::RobotEvent`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_robot_event {
    /// `CPM_ROBOT_ACKED`, `CPM_ROBOT_SYNCED`, `CPM_ROBOT_RESET` or
    /// `CPM_ROBOT_IGNORED`.
    pub kind: u8,
    /// Acked: the cells of `sent` moved on; 0 otherwise.
    pub cells: usize,
    /// Synced: the leader's epoch; 0 otherwise.
    pub epoch: u32,
}

/// Where a robot link is (`cpm::link::Phase`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_robot_phase {
    /// `CPM_PHASE_UNSYNCED`, `CPM_PHASE_HELLO` or `CPM_PHASE_SYNCED`.
    pub phase: u8,
    /// Hello: the hello's sequence number; otherwise the next one.
    pub sequence: u16,
    /// Synced: the leader's epoch; 0 otherwise.
    pub epoch: u32,
}

/// What `cpm_leader_link_receive` did (`cpm::link::Received`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct cpm_received {
    /// Cells written into the slot and into `changed[0 .. applied]`.
    pub applied: usize,
    /// Whether `reply` holds a 17-byte packet to send to the robot (1) or
    /// nothing (0).
    pub reply: u8,
}
