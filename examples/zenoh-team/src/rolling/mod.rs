//! Rolling mode: robots that hold only a 64 × 64 window of 1-byte cells
//! (`cpm::RollingGrid<64, 64, P8>`, 6.4 m × 6.4 m at 10 cm) that follows
//! them over the office floor, and a leader that keeps the building-scale
//! team map in tiles. This is `cpm-leader`'s page-out/page-in protocol
//! (`cpm_leader::robot::RobotEnd` on the robot, `cpm_leader::leader::Leader`
//! on the leader, see `docs/ROAMING.md`) with its packets carried over a
//! [`crate::transport::Transport`] (Zenoh) instead of a function call.
//!
//! A [`Roamer`] is one robot: body, sonars, window and protocol end, and
//! (optionally) a full-size map of the whole floor fed the same readings,
//! for the comparison. Everything it does with the leader is a *round
//! trip*: send one packet, wait for the reply. The robot makes exactly the
//! calls of `cpm-leader`'s `building` example in the same order (a page-in
//! request right after each recentre, before the next reading; at every
//! exchange, poll until nothing is left), so over a reliable link the
//! Zenoh run and [`in_process`] give the same team map bit for bit.

pub mod net;
pub mod run;

use std::error::Error;

use cpm::exchange::team_probability;
use cpm::{
    Cell, Clamp, FieldOfView, Geometry, GridView, GridViewMut, P8, Pattern, Pose, RC_TANK_MOUNTS,
    Rig, pattern_capacity,
};
use cpm_leader::frame::{CellIx, Frame};
use cpm_leader::leader::Leader;
use cpm_leader::robot::{RobotConfig, RobotEnd, RobotStats};
use cpm_leader::store::MemStore;
use cpm_tools::mapio::Occupancy;
use cpm_tools::sim::robot::Robot;
use cpm_tools::sim::sonar::SonarModel;
use cpm_tools::sim::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::floor;
use crate::team::Plan;

/// Cell size, metres.
pub const CELL: f32 = 0.1;
/// Metres of map beyond the floor on each side.
const MARGIN: f32 = 0.4;
/// Cells on a side of a robot's window.
pub const WIN: usize = 64;
/// The maps' bounds: the paper's.
pub const CLAMP: Clamp = Clamp::PAPER;
/// Keep the robot this many cells from the window's edges (its 2 m sonar
/// cone always fits).
const FOLLOW_MARGIN: usize = 24;
const CAPACITY: usize = pattern_capacity(&FieldOfView::POLAROID_6500, CELL, 1);

/// The robot's end of the protocol, as used here.
pub type End = RobotEnd<P8, WIN, WIN>;

/// Send a packet, get the leader's reply (if it made one).
pub type RoundTrip<'a> = dyn FnMut(&[u8]) -> Result<Option<Vec<u8>>, Box<dyn Error>> + 'a;

/// The floor, the sonar and the maps' lattice every process shares.
pub struct Floor {
    /// The office floor.
    pub world: World,
    /// The global lattice (cell `(0, 0)` at the floor's corner minus the
    /// margin).
    pub frame: Frame,
    /// The full-size map's geometry (the same lattice).
    pub geometry: Geometry,
    /// Full-size map width, cells.
    pub width: usize,
    /// Full-size map height, cells.
    pub height: usize,
    sonar: SonarModel,
    pattern: Box<Pattern<CAPACITY>>,
}

impl Floor {
    /// The floor of `floor::building`.
    pub fn new() -> Result<Self, Box<dyn Error>> {
        let world = floor::building()?;
        let cells = |e: f32| ((e + 2.0 * MARGIN) / CELL - 1e-3).ceil() as usize;
        let (width, height) = (cells(world.width()), cells(world.height()));
        let sonar = SonarModel::paper();
        let mut pattern: Box<Pattern<CAPACITY>> = Box::new(Pattern::empty());
        pattern.build(&sonar.fov(), CELL, 1)?;
        Ok(Floor {
            world,
            frame: Frame::new(CELL, -MARGIN, -MARGIN)?,
            geometry: Geometry::new(CELL, -MARGIN, -MARGIN)?,
            width,
            height,
            sonar,
            pattern,
        })
    }

    /// Cells of a full-size map.
    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// `cells` (floor-sized) as a map view.
    pub fn view<'a, C: Cell>(&self, cells: &'a [C]) -> Result<GridView<'a, C>, cpm::Error> {
        GridView::from_slice(cells, self.width, self.height, self.geometry, CLAMP)
    }
}

/// The protocol's pacing: the building example's.
pub const CONFIG: RobotConfig = RobotConfig {
    timeout_ms: 100,
    max_records: 256,
    max_want_cells: 256,
};

/// One roaming robot.
pub struct Roamer {
    /// Robot id.
    pub id: u8,
    /// The simulated body.
    pub robot: Robot,
    rng: ChaCha8Rng,
    /// The window and the protocol state.
    pub end: End,
    /// The same readings in a map of the whole floor, if kept.
    pub full: Option<Vec<P8>>,
    /// The protocol's clock, ms: 200 per cycle, one timeout and 1 ms per
    /// poll of an exchange (so a packet without a reply would be resent).
    now_ms: u32,
    /// Cycles run.
    pub cycles: u64,
}

impl Roamer {
    /// Robot `k` of `plan`, at its start, its window centred on it; with
    /// `full`, also a full-size map.
    pub fn new(floor: &Floor, plan: &Plan, k: u8, full: bool) -> Result<Self, Box<dyn Error>> {
        let (pose, drive) = floor::robot(usize::from(k), plan.robots);
        let robot = Robot::new(pose, drive)?;
        let c = floor.frame.cell_of(pose.x, pose.y);
        let half = WIN as i32 / 2;
        let corner = CellIx::new(c.x - half, c.y - half);
        let end = RobotEnd::new(k, 1, floor.frame, CLAMP, corner, CONFIG)?;
        let full = if full {
            let mut m = vec![P8::UNKNOWN; floor.cells()];
            GridViewMut::from_slice(&mut m, floor.width, floor.height, floor.geometry, CLAMP)?
                .clear();
            Some(m)
        } else {
            None
        };
        Ok(Roamer {
            id: k,
            robot,
            // The building example's seeding.
            rng: ChaCha8Rng::seed_from_u64(
                plan.seed ^ (0x9e37_79b9_7f4a_7c15u64.wrapping_mul(u64::from(k) + 1)),
            ),
            end,
            full,
            now_ms: 0,
            cycles: 0,
        })
    }

    /// One sonar cycle: read, follow (recentre and page in at once), update
    /// the window (and the full map), drive on.
    pub fn cycle(&mut self, floor: &Floor, rt: &mut RoundTrip<'_>) -> Result<(), Box<dyn Error>> {
        self.now_ms = self.now_ms.wrapping_add(200);
        let rig = Rig::rc_tank(&*floor.pattern);
        let pose = self.robot.pose();
        let rng = &mut self.rng;
        let readings: [f32; 8] = core::array::from_fn(|s| {
            floor
                .sonar
                .read(&floor.world, pose.compose(RC_TANK_MOUNTS[s]), rng)
        });
        if self.end.follow(pose.x, pose.y, FOLLOW_MARGIN) {
            // Ask for the cells that entered before the next reading.
            for _ in 0..64 {
                let Some(p) = self.end.want_now(self.now_ms) else {
                    break;
                };
                match rt(&p)? {
                    Some(r) if self.end.receive(&r) => {}
                    _ => break,
                }
            }
        }
        self.end.view_mut().update_rig(&rig, pose, &readings)?;
        if let Some(full) = &mut self.full {
            GridViewMut::from_slice(full, floor.width, floor.height, floor.geometry, CLAMP)?
                .update_rig(&rig, pose, &readings)?;
        }
        let front = readings.get(..5).unwrap_or(&[]);
        let view = self.end.view();
        self.robot
            .step(&floor.world, Some(&view), front, &mut self.rng);
        self.cycles += 1;
        Ok(())
    }

    /// Poll the protocol until it has nothing to send: every packet one
    /// round trip.
    pub fn exchange(&mut self, rt: &mut RoundTrip<'_>) -> Result<(), Box<dyn Error>> {
        for _ in 0..100_000 {
            self.now_ms = self.now_ms.wrapping_add(CONFIG.timeout_ms + 1);
            let packets = self.end.poll(self.now_ms);
            if packets.is_empty() && !self.end.in_flight() {
                return Ok(());
            }
            for p in packets {
                if let Some(r) = rt(&p)? {
                    self.end.receive(&r);
                }
            }
        }
        Err(format!("robot {}: the exchange did not settle", self.id).into())
    }

    /// What the robot sent.
    pub fn stats(&self) -> RobotStats {
        self.end.stats()
    }

    /// The path driven, metres.
    pub fn path_m(&self) -> f32 {
        self.robot
            .path()
            .windows(2)
            .map(|p| (p[1].x - p[0].x).hypot(p[1].y - p[0].y))
            .sum()
    }

    /// The robot's report (sent to the leader as JSON).
    pub fn report(&self) -> serde_json::Value {
        let s = self.stats();
        serde_json::json!({
            "id": self.id, "cycles": self.cycles, "bytes": s.bytes, "packets": s.packets,
            "leaves": s.leaves, "paged_in": s.paged_in, "blocked": s.blocked,
            "path_m": self.path_m(), "quiet": self.end.is_quiet(),
        })
    }
}

/// Run every robot of `plan` through `cycles` cycles, exchanging every
/// `exchange_cycles` (and once more at the end), each round trip through
/// `rt(robot, packet)`.
pub fn drive(
    floor: &Floor,
    plan: &Plan,
    team: &mut [Roamer],
    mut rt: impl FnMut(u8, &[u8]) -> Result<Option<Vec<u8>>, Box<dyn Error>>,
    mut between: impl FnMut(u64) -> Result<(), Box<dyn Error>>,
) -> Result<(), Box<dyn Error>> {
    for c in 1..=plan.cycles {
        between(c)?;
        for r in team.iter_mut() {
            let id = r.id;
            r.cycle(floor, &mut |p: &[u8]| rt(id, p))?;
        }
        for r in team.iter_mut().filter(|r| plan.exchanges(r.id, c)) {
            let id = r.id;
            r.exchange(&mut |p: &[u8]| rt(id, p))?;
        }
    }
    for r in team.iter_mut() {
        let id = r.id;
        r.exchange(&mut |p: &[u8]| rt(id, p))?;
    }
    Ok(())
}

/// The in-process run of `plan`: the same robots (with full-size maps),
/// the leader called directly. The reference of the Zenoh run.
pub fn in_process(
    floor: &Floor,
    plan: &Plan,
) -> Result<(Leader<MemStore>, Vec<Roamer>), Box<dyn Error>> {
    let mut leader = Leader::open(MemStore::default(), floor.frame, CLAMP)?;
    let mut team = (0..plan.robots)
        .map(|k| Roamer::new(floor, plan, u8::try_from(k)?, true))
        .collect::<Result<Vec<_>, _>>()?;
    drive(
        floor,
        plan,
        &mut team,
        |_, p: &[u8]| Ok(leader.receive(p)?),
        |_| Ok(()),
    )?;
    Ok((leader, team))
}

/// The leader's team map over the floor's full-size grid, row-major.
pub fn team_cells(floor: &Floor, leader: &Leader<MemStore>) -> Result<Vec<f32>, Box<dyn Error>> {
    let region = leader
        .map()
        .region(CellIx::new(0, 0), floor.width, floor.height)?;
    let mut cells = Vec::with_capacity(floor.cells());
    for iy in 0..floor.height {
        for ix in 0..floor.width {
            cells.push(region.probability(ix, iy).unwrap_or(0.5));
        }
    }
    Ok(cells)
}

/// Eq. 6 over the robots' full-size maps: the team map robots that hold
/// the whole floor would give.
pub fn full_team(floor: &Floor, team: &[Roamer]) -> Vec<f32> {
    (0..floor.cells())
        .map(|k| {
            CLAMP
                .held(team_probability(team.iter().filter_map(|r| {
                    r.full.as_ref()?.get(k).map(|c| c.read(&CLAMP))
                })))
        })
        .collect()
}

/// The robots' starts (for the ground truth's reachable area).
pub fn starts(plan: &Plan) -> Vec<Pose> {
    (0..plan.robots)
        .map(|k| floor::robot(k, plan.robots).0)
        .collect()
}
