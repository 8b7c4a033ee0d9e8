//! Unknown-frames mode: the paper's five robots, each mapping in its own
//! odometry frame (its start pose, which the leader is not told); robot 1's
//! frame is the team's. The leader keeps each robot's map in its slot, tries
//! every `align_period` to place each robot not yet placed
//! (`cpm_tools::align::estimate` of its slot against the team map), takes
//! an estimate once the next attempt confirms it (the same frame within
//! `Params::distinct` and 5°), and only then fuses that robot's slot into
//! the team map through the frame (`GridViewMut::merge_transformed`, Eq. 6).
//! Before that the robot's map is kept apart: in its slot, never in the team
//! map. An estimate passes two checks besides the maps' own: the maps share
//! floor (`Params::min_free_overlap`, inside `estimate`), and the frame
//! keeps the robot apart from robot 1 and every placed robot at every
//! exchange (`cpm_tools::align::paths_apart` with
//! `FramesConfig::body_radius`): each robot sends its position in its own
//! frame with its shape and at every exchange, and the leader keeps each
//! robot's path.
//!
//! This is the policy of the in-process `cpm_tools::sim::frames::FramedTeam`
//! (`cargo run --release --example team -- --unknown-frames`), split into
//! its two ends: [`FramedRobot`] makes exactly the readings, maps and
//! changes of a `FramedTeam` member of the same seed, and [`Placer`] makes
//! the leader's decisions at the same points of the exchange, so the team
//! map over Zenoh equals `FramedTeam`'s bit for bit (`run` asserts it).
//!
//! Over the network the leader must see the robots' exchanges in rounds:
//! the team map `FramedTeam` aligns against is the one rebuilt after the
//! previous exchange of *every* robot. Each robot ends its exchange with a
//! mark (its cycle); the [`Placer`] queues a robot's messages past the
//! current round's mark until every robot has reached it, then aligns (on
//! the align period and at the last exchange) and rebuilds.

pub mod net;
pub mod run;

use std::collections::VecDeque;
use std::error::Error;
use std::time::{Duration, Instant};

use cpm::exchange::{Change, apply_changes, collect_changes};
use cpm::wire::{self, Expect, Packet, UpdateHeader};
use cpm::{Clamp, Geometry, GridView, Pose, Rig};
use cpm_tools::HeapGrid;
use cpm_tools::align::{Params, estimate};
use cpm_tools::sim::frames::{
    FramesConfig, MemberStart, Placement, Sensing, apart_from_known, rebuild_team,
};
use cpm_tools::sim::robot::Robot;
use cpm_tools::sim::world::World;
use rand_chacha::ChaCha8Rng;

use crate::team::Plan;

/// The maps' bounds: the paper's.
const CLAMP: Clamp = Clamp::PAPER;

/// The in-process configuration a plan corresponds to.
pub fn config(plan: &Plan, wander: bool, align_period: f32) -> FramesConfig {
    FramesConfig {
        robots: plan.robots,
        seed: plan.seed,
        exchange_period: plan.exchange_cycles as f32 / 5.0,
        align_period,
        wander,
        ..FramesConfig::default()
    }
}

/// What every robot shares: the arena, the sonar, the tracker, the
/// pattern (`FramedTeam`'s own).
pub type Shared = Sensing;

/// The sensing of `c` in the paper's arena, as `FramedTeam` sets it up.
pub fn shared(c: &FramesConfig) -> Result<Shared, cpm::Error> {
    Sensing::new(c, World::paper_arena())
}

/// A robot's map grid in its own frame: geometry and size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    /// Cell size and origin, in the robot's frame.
    pub geometry: Geometry,
    /// Cells across.
    pub width: usize,
    /// Cells up.
    pub height: usize,
}

impl Shape {
    /// As bytes: cell size, origin x, origin y (f32 LE), width, height
    /// (u32 LE).
    pub fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(20);
        for v in [
            self.geometry.cell_size(),
            self.geometry.origin_x(),
            self.geometry.origin_y(),
        ] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in [self.width, self.height] {
            b.extend_from_slice(&u32::try_from(v).unwrap_or(u32::MAX).to_le_bytes());
        }
        b
    }

    /// From [`Shape::encode`].
    pub fn decode(b: &[u8]) -> Option<Shape> {
        let f = |i: usize| Some(f32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?));
        let u =
            |i: usize| usize::try_from(u32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?)).ok();
        Some(Shape {
            geometry: Geometry::new(f(0)?, f(4)?, f(8)?).ok()?,
            width: u(12)?,
            height: u(16)?,
        })
    }
}

/// One robot in its own frame.
pub struct FramedRobot {
    /// Robot id (0 is the team's frame).
    pub id: u8,
    robot: Robot,
    /// The pose of its frame in the world (the truth, for the scores; the
    /// leader is not told).
    pub frame: Pose,
    /// Its map grid.
    pub shape: Shape,
    map: HeapGrid,
    sent: HeapGrid,
    rng: ChaCha8Rng,
    changes: Vec<Change>,
    buf: Vec<u8>,
    sequence: u16,
    /// Its position in its own frame as it believes it now (at the start,
    /// its frame's origin), as `FramedTeam` tracks it.
    here: (f32, f32),
    /// Wire bytes sent.
    pub wire_bytes: u64,
    /// Wire packets sent.
    pub packets: u64,
    /// Cycles run.
    pub cycles: u64,
}

impl FramedRobot {
    /// Robot `k` of the configuration, packets of at most `packet` bytes.
    pub fn new(
        c: &FramesConfig,
        shared: &Shared,
        k: u8,
        packet: usize,
    ) -> Result<Self, Box<dyn Error>> {
        let start = MemberStart::new(c, shared.world(), usize::from(k))?;
        let shape = Shape {
            geometry: start.geometry,
            width: start.width,
            height: start.height,
        };
        Ok(FramedRobot {
            id: k,
            map: start.grid()?,
            sent: start.grid()?,
            robot: start.robot,
            frame: start.frame,
            shape,
            rng: start.rng,
            changes: vec![
                Change {
                    index: 0,
                    value: 0.5
                };
                shape.width * shape.height
            ],
            buf: vec![0; packet.max(32)],
            sequence: 0,
            here: start.here,
            wire_bytes: 0,
            packets: 0,
            cycles: 0,
        })
    }

    /// One 5 Hz cycle, as `FramedTeam`'s: read at the true pose, update the
    /// map at the pose in the robot's own frame, drive on its own map.
    pub fn cycle(&mut self, shared: &Shared) -> Result<(), Box<dyn Error>> {
        let pattern = shared.pattern()?;
        let rig = Rig::rc_tank(&pattern);
        let own = shared.cycle(
            &rig,
            &mut self.robot,
            self.frame,
            &mut self.map,
            &mut self.rng,
        )?;
        self.here = (own.x, own.y);
        self.cycles += 1;
        Ok(())
    }

    /// The cells changed since the last exchange, as wire packets (in the
    /// robot's own grid), handed to `send`.
    pub fn exchange(
        &mut self,
        mut send: impl FnMut(&[u8]) -> Result<(), Box<dyn Error>>,
    ) -> Result<(), Box<dyn Error>> {
        let map = self.map.view()?;
        let mut sent = self.sent.view_mut()?;
        let n = collect_changes(&map, &mut sent, &mut self.changes)?;
        let expect = Expect::new(self.shape.width, self.shape.height, &self.shape.geometry);
        let mut rest = self.changes.get(..n).unwrap_or(&[]);
        while !rest.is_empty() {
            let header = UpdateHeader {
                robot: self.id,
                sequence: self.sequence,
                fingerprint: expect.fingerprint,
            };
            let e = wire::encode_update(&header, rest, &mut self.buf)?;
            let mut m = Vec::with_capacity(1 + e.bytes);
            m.push(WIRE);
            m.extend_from_slice(self.buf.get(..e.bytes).ok_or("encoded past the buffer")?);
            send(&m)?;
            self.packets += 1;
            self.wire_bytes += e.bytes as u64;
            self.sequence = self.sequence.wrapping_add(1);
            rest = rest.get(e.changes..).unwrap_or(&[]);
        }
        Ok(())
    }

    /// Its position message: where it is now in its own frame (sent after
    /// its shape and at every exchange, before the mark).
    pub fn position(&self) -> Vec<u8> {
        let mut m = vec![POSITION];
        m.extend_from_slice(&self.here.0.to_le_bytes());
        m.extend_from_slice(&self.here.1.to_le_bytes());
        m
    }

    /// The robot's map.
    pub fn map(&self) -> &HeapGrid {
        &self.map
    }
}

/// First byte of an update body: the robot's map shape.
pub const SHAPE: u8 = b'G';
/// First byte of an update body: a wire update packet follows.
pub const WIRE: u8 = b'W';
/// First byte of an update body: the robot's position in its own frame,
/// x and y (f32 LE).
pub const POSITION: u8 = b'P';
/// First byte of an update body: the end of an exchange; cycle (u64 LE)
/// and whether it is the last one follow.
pub const MARK: u8 = b'M';

/// A mark message.
pub fn mark(cycle: u64, last: bool) -> Vec<u8> {
    let mut m = vec![MARK];
    m.extend_from_slice(&cycle.to_le_bytes());
    m.push(u8::from(last));
    m
}

/// Where the leader stands with one robot.
#[derive(Debug)]
pub struct Seat {
    shape: Option<(Shape, Expect)>,
    slot: Option<HeapGrid>,
    queue: VecDeque<Vec<u8>>,
    reached: bool,
    /// The robot's positions in its own frame, at the start and at every
    /// exchange (`FramedMember::path`).
    pub path: Vec<(f32, f32)>,
    /// The placement.
    pub placement: Placement,
    /// Estimates tried.
    pub attempts: usize,
    /// Time spent in them.
    pub align_time: Duration,
}

/// The leader of a team in unknown frames: slots, rounds, placements and
/// the team map (in robot 0's frame).
pub struct Placer {
    params: Params,
    body_radius: f32,
    align_cycles: u64,
    /// The robots.
    pub seats: Vec<Seat>,
    team: Option<HeapGrid>,
    changes: Vec<Change>,
    /// Exchanges closed.
    pub rounds: u64,
    /// Wire packets applied.
    pub packets: u64,
    /// Messages not understood.
    pub rejected: u64,
    done: bool,
}

impl Placer {
    /// For `robots` robots of `c` (its `align` and `body_radius`),
    /// aligning every `align_cycles` cycles.
    pub fn new(robots: usize, c: &FramesConfig, align_cycles: u64) -> Self {
        Placer {
            params: c.align,
            body_radius: c.body_radius,
            align_cycles: align_cycles.max(1),
            seats: (0..robots)
                .map(|i| Seat {
                    shape: None,
                    slot: None,
                    queue: VecDeque::new(),
                    reached: false,
                    path: Vec::new(),
                    placement: Placement::initial(i),
                    attempts: 0,
                    align_time: Duration::ZERO,
                })
                .collect(),
            team: None,
            changes: Vec::new(),
            rounds: 0,
            packets: 0,
            rejected: 0,
            done: false,
        }
    }

    /// Take one message of robot `k` (queued behind the current round's
    /// mark if it has reached it), then close every round all robots have
    /// reached.
    pub fn take(&mut self, k: usize, body: &[u8]) -> Result<(), Box<dyn Error>> {
        let seat = self.seats.get_mut(k).ok_or("no such robot")?;
        seat.queue.push_back(body.to_vec());
        loop {
            for k in 0..self.seats.len() {
                self.advance(k)?;
            }
            if self.done || !self.seats.iter().all(|s| s.reached) {
                return Ok(());
            }
            self.close()?;
        }
    }

    /// Apply robot `k`'s queued messages up to its mark of this round.
    fn advance(&mut self, k: usize) -> Result<(), Box<dyn Error>> {
        let Some(seat) = self.seats.get_mut(k) else {
            return Ok(());
        };
        while !seat.reached {
            let Some(m) = seat.queue.pop_front() else {
                return Ok(());
            };
            match m.split_first() {
                Some((&SHAPE, b)) => {
                    let s = Shape::decode(b).ok_or("a bad shape")?;
                    let e = Expect::new(s.width, s.height, &s.geometry);
                    seat.slot = Some(HeapGrid::with_clamp(s.width, s.height, s.geometry, CLAMP)?);
                    seat.shape = Some((s, e));
                    if k == 0 {
                        self.team =
                            Some(HeapGrid::with_clamp(s.width, s.height, s.geometry, CLAMP)?);
                    }
                }
                Some((&WIRE, b)) => {
                    let (Some((_, expect)), Some(slot)) = (&seat.shape, &mut seat.slot) else {
                        self.rejected += 1;
                        continue;
                    };
                    let Ok(Packet::Update { changes, .. }) = wire::decode(b, expect) else {
                        self.rejected += 1;
                        continue;
                    };
                    self.changes.clear();
                    self.changes.extend(changes);
                    apply_changes(&mut slot.view_mut()?, &self.changes)?;
                    self.packets += 1;
                }
                Some((&POSITION, b)) => {
                    let f = |i: usize| Some(f32::from_le_bytes(b.get(i..i + 4)?.try_into().ok()?));
                    let (Some(x), Some(y)) = (f(0), f(4)) else {
                        self.rejected += 1;
                        continue;
                    };
                    seat.path.push((x, y));
                }
                Some((&MARK, b)) => {
                    let cycle = u64::from_le_bytes(
                        b.get(..8)
                            .and_then(|b| b.try_into().ok())
                            .ok_or("a bad mark")?,
                    );
                    let last = b.get(8) == Some(&1);
                    seat.reached = true;
                    seat.queue.push_front(mark(cycle, last));
                }
                _ => self.rejected += 1,
            }
        }
        Ok(())
    }

    /// Every robot has reached this round's mark: align if due, rebuild.
    fn close(&mut self) -> Result<(), Box<dyn Error>> {
        let mut marks = Vec::new();
        for s in &mut self.seats {
            s.reached = false;
            let m = s.queue.pop_front().ok_or("a mark went missing")?;
            let cycle = u64::from_le_bytes(
                m.get(1..9)
                    .and_then(|b| b.try_into().ok())
                    .ok_or("a bad mark")?,
            );
            marks.push((cycle, m.get(9) == Some(&1)));
        }
        let (cycle, last) = marks.first().copied().ok_or("no robots")?;
        if marks.iter().any(|&m| m != (cycle, last)) {
            return Err(format!("the robots' exchanges are out of step: {marks:?}").into());
        }
        self.rounds += 1;
        if last || cycle.is_multiple_of(self.align_cycles) {
            self.align(cycle as f32 / 5.0)?;
        }
        self.rebuild()?;
        if last {
            self.done = true;
        }
        Ok(())
    }

    fn align(&mut self, now: f32) -> Result<(), Box<dyn Error>> {
        for i in 1..self.seats.len() {
            let Some(seat) = self.seats.get(i) else {
                continue;
            };
            if seat.placement.frame().is_some() {
                continue;
            }
            let (Some(team), Some(slot)) = (&self.team, &seat.slot) else {
                continue;
            };
            let started = Instant::now();
            // FramedTeam's check, in the same order: `paths_apart` against
            // each known robot in turn.
            let paths = self.seats.iter().map(|s| (s.placement, s.path.as_slice()));
            let got = estimate(team, slot, &self.params)
                .and_then(|e| apart_from_known(i, e.frame, paths, self.body_radius).map(|()| e));
            let Some(m) = self.seats.get_mut(i) else {
                continue;
            };
            m.attempts += 1;
            m.align_time += started.elapsed();
            m.placement = m.placement.after(got, now, self.params.distinct);
            if matches!(m.placement, Placement::Placed { .. }) {
                self.rebuild()?;
            }
        }
        Ok(())
    }

    /// The team map: robot 0's slot and every placed robot's slot through
    /// its estimated frame.
    fn rebuild(&mut self) -> Result<(), Box<dyn Error>> {
        let Some(team) = &mut self.team else {
            return Ok(());
        };
        let slots = (self.seats.iter()).filter_map(|s| Some((s.placement, s.slot.as_ref()?)));
        Ok(rebuild_team(team, slots)?)
    }

    /// Whether the last exchange is in.
    pub fn done(&self) -> bool {
        self.done
    }

    /// The team map (robot 0's frame), once robot 0 has said its shape.
    pub fn team(&self) -> Option<&HeapGrid> {
        self.team.as_ref()
    }
}

/// A map's cells as probabilities, row-major.
pub fn cells_of(map: &GridView<'_>) -> Vec<f32> {
    let mut v = Vec::with_capacity(map.width() * map.height());
    for iy in 0..map.height() {
        for ix in 0..map.width() {
            v.push(map.probability(ix, iy).unwrap_or(0.5));
        }
    }
    v
}
