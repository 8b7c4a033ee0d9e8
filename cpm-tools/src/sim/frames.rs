//! The paper's experiment without a shared frame: each robot maps in its own
//! odometry frame (its start pose is its origin, heading 0), and the team
//! leader finds where each robot's map lies before fusing it.
//!
//! Robot 1's frame is the team's frame (the world's, so that the team map
//! can be scored against the ground truth); every other robot's frame is its
//! start pose in the world, which the leader is not told. Every
//! [`FramesConfig::exchange_period`] seconds each robot sends what changed
//! in its map ([`cpm::exchange`], in its own frame); the leader keeps a copy
//! of each robot's map (its slot). Every [`FramesConfig::align_period`]
//! seconds, the leader tries to place each robot whose frame it does not
//! know yet: [`crate::align::estimate`] of the robot's slot against the
//! current team map, then [`crate::align::paths_apart`] against the paths
//! of robot 1 and of every placed robot (each robot sends its position in
//! its own frame at every exchange; a frame that puts two robots within
//! twice [`FramesConfig::body_radius`] of each other at one exchange is
//! refused: robots that start at look-alike places are otherwise matched
//! start onto start). An accepted estimate is a candidate until the next
//! attempt gives the same frame (within [`Params::distinct`]); until then,
//! **that robot's map is kept apart**: it is in its slot, never in the team
//! map. Once confirmed, the frame is kept, and the team map is rebuilt at every exchange as Eq. 6 of
//! robot 1's slot and every placed robot's slot through its frame
//! ([`cpm::GridViewMut::merge_transformed`]).
//!
//! The robots drive their scripted paths or wander (steering by their own
//! maps, read in their own frames) and read the same sonar readings as
//! [`super::scenario::Simulation`] with the same seed, so the two runs
//! compare map for map.
//!
//! The pieces of the policy are public ([`Sensing`], [`MemberStart`],
//! [`Placement::after`], [`apart_from_known`], [`rebuild_team`]) so that a
//! team split over a network (the Zenoh example's unknown-frames mode)
//! runs the same code and gives the same team map bit for bit.

use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::robot::{Drive, FOOTPRINT_RADIUS, MapProbe, Robot, Tracker, paper_team};
use super::sonar::SonarModel;
use super::world::World;
use crate::HeapGrid;
use crate::align::{Estimate, Params, Refusal, estimate, paths_apart};
use cpm::exchange::{Change, apply_changes, collect_changes};
use cpm::{Clamp, Error, Geometry, GridView, PatternSlice, PatternSpec, Pose, RC_TANK_MOUNTS, Rig};

/// How a run without a shared frame is set up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FramesConfig {
    /// Robots, `1..=5`.
    pub robots: usize,
    /// Seed of every random stream (as [`super::scenario::Config::seed`]).
    pub seed: u64,
    /// Cell size of every map, metres.
    pub cell_size: f32,
    /// Whether the poses carry the paper's tracker error.
    pub tracker_error: bool,
    /// Seconds between map exchanges.
    pub exchange_period: f32,
    /// Seconds between the leader's attempts to place the robots it has not
    /// placed yet.
    pub align_period: f32,
    /// Metres of map beyond the arena (robot 1's map, as the scenario's).
    pub margin: f32,
    /// Whether robots wander, steering by their own maps (in their own
    /// frames), instead of driving their scripted loops.
    pub wander: bool,
    /// The pose estimate's settings.
    pub align: Params,
    /// Radius of a robot's body, metres: a frame that puts a robot's
    /// centre within twice this of another robot's, at the same moment,
    /// is refused ([`crate::align::paths_apart`]). The simulator's
    /// [`FOOTPRINT_RADIUS`] by default; 0 turns the check off.
    pub body_radius: f32,
}

/// A robot's map read at world points: what a robot that knows its pose in
/// its own frame reads of its own map (the point moved into that frame).
struct OwnFrame<'a> {
    map: GridView<'a>,
    inverse: Pose,
}

impl MapProbe for OwnFrame<'_> {
    fn probability_at(&self, x: f32, y: f32) -> Option<f32> {
        let p = compose(self.inverse, Pose::new(x, y, 0.0));
        self.map.probability_at(p.x, p.y)
    }
}

impl Default for FramesConfig {
    fn default() -> Self {
        FramesConfig {
            robots: 5,
            seed: 1,
            cell_size: 0.1,
            tracker_error: false,
            exchange_period: 2.0,
            align_period: 10.0,
            margin: super::scenario::MARGIN,
            wander: false,
            // The arena is 12 m across: a 0.4 m search cell is 30 cells
            // over it (0.8 m, the default for buildings, would be 15).
            align: Params {
                coarse_cell: 0.4,
                ..Params::default()
            },
            body_radius: FOOTPRINT_RADIUS,
        }
    }
}

/// Where the leader stands with one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Placement {
    /// The team's frame (robot 1).
    Reference,
    /// Not placed yet; the last refusal, if it was tried.
    Apart(Option<Refusal>),
    /// Not placed yet: one attempt gave this estimate, which the next must
    /// confirm (a frame within [`Params::distinct`] of it) before the map
    /// is merged. A match of look-alike places (two corners of the arena)
    /// tends to move as the maps grow; a true one stays.
    Candidate {
        /// Seconds into the run.
        at: f32,
        /// The estimate to confirm.
        estimate: Estimate,
    },
    /// Placed at this many seconds, with this estimate.
    Placed {
        /// Seconds into the run.
        at: f32,
        /// The accepted estimate.
        estimate: Estimate,
    },
}

impl Placement {
    /// Robot `i`'s placement before any attempt: [`Placement::Reference`]
    /// for robot 1 (`i == 0`), not tried yet for every other.
    pub const fn initial(i: usize) -> Placement {
        if i == 0 {
            Placement::Reference
        } else {
            Placement::Apart(None)
        }
    }

    /// The robot's frame in the team's once it is known: the identity for
    /// the reference, the accepted estimate once placed; `None` while the
    /// robot is kept apart (not placed, or a candidate).
    pub fn frame(&self) -> Option<Pose> {
        match self {
            Placement::Reference => Some(Pose::new(0.0, 0.0, 0.0)),
            Placement::Placed { estimate, .. } => Some(estimate.frame),
            Placement::Apart(_) | Placement::Candidate { .. } => None,
        }
    }

    /// The placement after an attempt at `now` seconds that gave `got`: a
    /// candidate is placed if `got` is within `distinct` metres (at the
    /// arena's centre) and 5° of it; any other accepted estimate becomes
    /// the candidate; a refusal keeps the robot apart with its reason. A
    /// robot already known (the reference, a placed robot) stays as it is.
    /// Costs two `sin_cos`.
    pub fn after(self, got: Result<Estimate, Refusal>, now: f32, distinct: f32) -> Placement {
        if self.frame().is_some() {
            return self;
        }
        match (got, self) {
            (Ok(estimate), Placement::Candidate { estimate: old, .. })
                if same_frame(old.frame, estimate.frame, distinct) =>
            {
                Placement::Placed { at: now, estimate }
            }
            (Ok(estimate), _) => Placement::Candidate { at: now, estimate },
            (Err(r), _) => Placement::Apart(Some(r)),
        }
    }
}

/// How one robot of [`FramedTeam`] starts: the robot, its frame, its map's
/// grid, its random stream and its position in its own frame. A robot
/// process of a team split over a network starts from the same values.
#[derive(Debug, Clone)]
pub struct MemberStart {
    /// The simulated robot (the paper's robot `i + 1`, wandering if
    /// [`FramesConfig::wander`]).
    pub robot: Robot,
    /// The pose of the robot's frame in the world: the world's own for
    /// robot 1, the start pose for every other.
    pub frame: Pose,
    /// The robot's map grid, in its frame: cell size and origin.
    pub geometry: Geometry,
    /// Cells across.
    pub width: usize,
    /// Cells up.
    pub height: usize,
    /// The robot's random stream (sonar noise, tracker, wandering).
    pub rng: ChaCha8Rng,
    /// The start position in the robot's own frame.
    pub here: (f32, f32),
}

impl MemberStart {
    /// Robot `i` (0-based) of `config` in `world`: robot 1 maps on the
    /// arena's grid (the arena and [`FramesConfig::margin`]) in the
    /// world's frame; every other robot in its start pose's frame, on a
    /// grid covering the arena as seen from there (the bounding box of the
    /// arena's corners moved into that frame). Costs the four corners'
    /// transforms; no map is allocated.
    ///
    /// # Errors
    /// [`Error::InvalidDimensions`] if the paper's team has no robot `i`
    /// (`i >= 5`); a core error for a bad cell size.
    pub fn new(config: &FramesConfig, world: &World, i: usize) -> Result<Self, Error> {
        let robot = paper_team()
            .into_iter()
            .nth(i)
            .ok_or(Error::InvalidDimensions)?;
        let robot = if config.wander {
            Robot::new(robot.pose(), Drive::Wander).unwrap_or(robot)
        } else {
            robot
        };
        let cs = config.cell_size;
        let m = config.margin;
        let (frame, geometry, width, height) = if i == 0 {
            let cells = |extent: f32| ((extent + 2.0 * m) / cs - 1e-3).ceil() as usize;
            (
                Pose::new(0.0, 0.0, 0.0),
                Geometry::new(cs, -m, -m)?,
                cells(world.width()),
                cells(world.height()),
            )
        } else {
            let frame = robot.pose();
            let corners = [
                (-m, -m),
                (world.width() + m, -m),
                (-m, world.height() + m),
                (world.width() + m, world.height() + m),
            ];
            let inv = inverse(frame);
            let pts: Vec<Pose> = corners
                .iter()
                .map(|&(x, y)| compose(inv, Pose::new(x, y, 0.0)))
                .collect();
            let lo = |f: fn(&Pose) -> f32| pts.iter().map(f).fold(f32::INFINITY, f32::min);
            let hi = |f: fn(&Pose) -> f32| pts.iter().map(f).fold(f32::NEG_INFINITY, f32::max);
            let (x0, y0) = (lo(|p| p.x), lo(|p| p.y));
            let (x1, y1) = (hi(|p| p.x), hi(|p| p.y));
            (
                frame,
                Geometry::new(cs, x0, y0)?,
                ((x1 - x0) / cs).ceil() as usize + 1,
                ((y1 - y0) / cs).ceil() as usize + 1,
            )
        };
        let start = compose(inverse(frame), robot.pose());
        Ok(MemberStart {
            robot,
            frame,
            geometry,
            width,
            height,
            rng: ChaCha8Rng::seed_from_u64(
                config.seed ^ 0x9e37_79b9_7f4a_7c15u64.wrapping_mul(i as u64 + 1),
            ),
            here: (start.x, start.y),
        })
    }

    /// A map on the robot's grid, every cell unknown (the paper's clamp).
    ///
    /// # Errors
    /// A core error if the grid is refused.
    pub fn grid(&self) -> Result<HeapGrid, Error> {
        HeapGrid::with_clamp(self.width, self.height, self.geometry, Clamp::PAPER)
    }
}

/// What every robot of the team shares: the world, the paper's sonar, the
/// tracker and the sonar's cone pattern (Eq. 1). Holds the pattern's
/// table: `PatternSpec::capacity` f32 values for the 30° sonar at
/// [`FramesConfig::cell_size`].
#[derive(Debug)]
pub struct Sensing {
    world: World,
    sonar: SonarModel,
    tracker: Tracker,
    spec: PatternSpec,
    values: Vec<f32>,
}

impl Sensing {
    /// The sensing of `config` in `world`: the paper's sonar, the paper's
    /// tracker error if [`FramesConfig::tracker_error`] (else exact), the
    /// pattern built once.
    ///
    /// # Errors
    /// A core error for a bad cell size.
    pub fn new(config: &FramesConfig, world: World) -> Result<Self, Error> {
        let sonar = SonarModel::paper();
        let spec = PatternSpec::new(sonar.fov(), config.cell_size, 1);
        let mut values = vec![0.0f32; spec.capacity()];
        PatternSlice::build(&spec, &mut values)?;
        Ok(Sensing {
            world,
            sonar,
            tracker: if config.tracker_error {
                Tracker::paper()
            } else {
                Tracker::exact()
            },
            spec,
            values,
        })
    }

    /// The world the robots drive in.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The sonar's pattern, for [`Rig::rc_tank`] (checks the table once:
    /// a pass over its values).
    ///
    /// # Errors
    /// None in practice: the table was built by [`Sensing::new`].
    pub fn pattern(&self) -> Result<PatternSlice<'_>, Error> {
        PatternSlice::restore(&self.spec, &self.values)
    }

    /// One 5 Hz cycle of one robot whose frame is `frame` in the world:
    /// its 8 sonars read at its true pose, `map` (in its own frame)
    /// updated through `rig` at the tracker's estimate moved into that
    /// frame (what odometry would give), then one step of its drive,
    /// steering by `map`. Draws from `rng` in that order. Returns the
    /// estimate in the robot's own frame (what it sends as its position).
    /// Costs 8 sonar readings and one `update_rig` (Eq. 5 over the 8 cones).
    ///
    /// # Errors
    /// A core error if the robot leaves its map.
    pub fn cycle(
        &self,
        rig: &Rig<'_, 8>,
        robot: &mut Robot,
        frame: Pose,
        map: &mut HeapGrid,
        rng: &mut ChaCha8Rng,
    ) -> Result<Pose, Error> {
        let truth = robot.pose();
        let readings: [f32; 8] = core::array::from_fn(|s| {
            let sensor = truth.compose(RC_TANK_MOUNTS[s]);
            self.sonar.read(&self.world, sensor, rng)
        });
        let believed = self.tracker.observe(truth, rng);
        // What odometry would give: the pose in the robot's own frame.
        let own = compose(inverse(frame), believed);
        let mut map = map.view_mut()?;
        map.update_rig(rig, own, &readings)?;
        let front = readings.get(..5).unwrap_or(&[]);
        let probe = OwnFrame {
            map: map.view(),
            inverse: inverse(frame),
        };
        robot.step(&self.world, Some(&probe), front, rng);
        Ok(own)
    }
}

/// Whether `frame` for robot `i` keeps it apart from every other robot
/// whose frame is known (the reference and the placed robots, by
/// [`Placement::frame`]) at every exchange: [`paths_apart`] against each
/// in turn, with `body_radius` (0 or less: no check). `robots` are every
/// robot's placement and path (its positions in its own frame, one per
/// exchange), robot `i`'s among them; no robot `i`: no check. Costs one
/// [`paths_apart`] per known robot (a pass over the two paths).
///
/// # Errors
/// The first [`Refusal::Collision`] found.
pub fn apart_from_known<'a, I>(
    i: usize,
    frame: Pose,
    robots: I,
    body_radius: f32,
) -> Result<(), Refusal>
where
    I: IntoIterator<Item = (Placement, &'a [(f32, f32)])>,
    I::IntoIter: Clone,
{
    let robots = robots.into_iter();
    let Some((_, path)) = robots.clone().nth(i) else {
        return Ok(());
    };
    if body_radius <= 0.0 {
        return Ok(());
    }
    for (j, (placement, other)) in robots.enumerate() {
        if j == i {
            continue;
        }
        if let Some(known) = placement.frame() {
            paths_apart(frame, path, known, other, body_radius)?;
        }
    }
    Ok(())
}

/// The team map rebuilt from the slots (the leader's copies of the
/// robots' maps): cleared, then Eq. 6 of every slot whose frame is known
/// ([`Placement::frame`]) through that frame
/// ([`cpm::GridViewMut::merge_transformed`], each clamped into the team's
/// bounds), in the order given. Costs a pass over the team map and one
/// transformed merge per known slot.
///
/// # Errors
/// A core error if a slot cannot be merged.
pub fn rebuild_team<'a>(
    team: &mut HeapGrid,
    slots: impl IntoIterator<Item = (Placement, &'a HeapGrid)>,
) -> Result<(), Error> {
    let mut team = team.view_mut()?;
    team.clear();
    for (placement, slot) in slots {
        if let Some(frame) = placement.frame() {
            team.merge_transformed(&slot.view()?, frame)?;
        }
    }
    Ok(())
}

/// One robot of the team in its own frame.
#[derive(Debug)]
pub struct FramedMember {
    /// The simulated robot.
    pub robot: Robot,
    /// The pose of the robot's frame in the world (unknown to the leader).
    pub frame: Pose,
    map: HeapGrid,
    sent: HeapGrid,
    slot: HeapGrid,
    rng: ChaCha8Rng,
    /// Where the leader stands with this robot.
    pub placement: Placement,
    /// Where the robot was at the start and at every exchange, in its own
    /// frame (what it sends with its map): the leader's check that a frame
    /// does not put two robots in one place at one time.
    pub path: Vec<(f32, f32)>,
    /// The robot's position in its own frame as it believes it now.
    here: (f32, f32),
    /// Estimates tried.
    pub attempts: usize,
    /// Time spent in them.
    pub align_time: Duration,
}

/// A running team without a shared frame.
#[derive(Debug)]
pub struct FramedTeam {
    config: FramesConfig,
    sensing: Sensing,
    members: Vec<FramedMember>,
    team: HeapGrid,
    cycle: u64,
    packet: Vec<Change>,
}

const RATE_HZ: f32 = super::scenario::RATE_HZ;

/// The inverse of the frame `t`: [`compose`]`(inverse(t), compose(t, p))`
/// is `p` up to rounding. Costs one `sin_cos`.
///
/// With `std`'s `sin_cos` and its own order of sums, this is not the
/// core's [`Pose::compose`] to the bit: a team split over a network uses
/// these to give [`FramedTeam`]'s maps bit for bit.
pub fn inverse(t: Pose) -> Pose {
    let (s, c) = t.theta.sin_cos();
    Pose::new(-(c * t.x + s * t.y), s * t.x - c * t.y, -t.theta)
}

/// `p`, given in the frame `t`, in the frame `t` is given in (`t` then
/// `p`). Costs one `sin_cos`; see [`inverse`] for how it differs from
/// [`Pose::compose`].
pub fn compose(t: Pose, p: Pose) -> Pose {
    let (s, c) = t.theta.sin_cos();
    Pose::new(
        c * p.x - s * p.y + t.x,
        s * p.x + c * p.y + t.y,
        p.theta + t.theta,
    )
}

/// Whether two frames put the arena's centre within `distinct` metres of
/// each other and turn it by less than 5°.
fn same_frame(a: Pose, b: Pose, distinct: f32) -> bool {
    let d = (a.theta - b.theta).rem_euclid(std::f32::consts::TAU);
    let turn = d.min(std::f32::consts::TAU - d);
    let (pa, pb) = (
        compose(a, Pose::new(6.0, 6.0, 0.0)),
        compose(b, Pose::new(6.0, 6.0, 0.0)),
    );
    (pa.x - pb.x).hypot(pa.y - pb.y) <= distinct && turn < 5.0f32.to_radians()
}

impl FramedTeam {
    /// Set up the team in `world`: robot 1's map on the scenario's grid
    /// (the arena and the margin), every other robot's on a grid of its own
    /// frame covering the arena as seen from its start ([`MemberStart`]).
    ///
    /// # Errors
    /// A core [`Error`] for a bad cell size or a map the core refuses;
    /// [`Error::InvalidDimensions`] for a number of robots outside `1..=5`.
    pub fn new(config: FramesConfig, world: World) -> Result<Self, Error> {
        if !(1..=5).contains(&config.robots) {
            return Err(Error::InvalidDimensions);
        }
        let sensing = Sensing::new(&config, world)?;
        let mut members = Vec::new();
        let mut team = None;
        for i in 0..config.robots {
            let start = MemberStart::new(&config, sensing.world(), i)?;
            if i == 0 {
                team = Some(start.grid()?);
            }
            members.push(FramedMember {
                map: start.grid()?,
                sent: start.grid()?,
                slot: start.grid()?,
                robot: start.robot,
                frame: start.frame,
                rng: start.rng,
                placement: Placement::initial(i),
                path: vec![start.here],
                here: start.here,
                attempts: 0,
                align_time: Duration::ZERO,
            });
        }
        Ok(FramedTeam {
            config,
            sensing,
            members,
            team: team.ok_or(Error::InvalidDimensions)?,
            cycle: 0,
            packet: vec![
                Change {
                    index: 0,
                    value: 0.5
                };
                256
            ],
        })
    }

    /// The robots.
    pub fn members(&self) -> &[FramedMember] {
        &self.members
    }

    /// Seconds simulated.
    pub fn seconds(&self) -> f32 {
        self.cycle as f32 / RATE_HZ
    }

    /// The team map, in robot 1's frame (the world's).
    ///
    /// # Errors
    /// None in practice.
    pub fn team_map(&self) -> Result<GridView<'_>, Error> {
        self.team.view()
    }

    /// Robot `i`'s own map, in its own frame.
    ///
    /// # Errors
    /// [`Error::InvalidDimensions`] if there is no robot `i`.
    pub fn robot_map(&self, i: usize) -> Result<GridView<'_>, Error> {
        self.members
            .get(i)
            .ok_or(Error::InvalidDimensions)?
            .map
            .view()
    }

    /// Run until `seconds`, exchanging and aligning on schedule, then a
    /// last exchange.
    ///
    /// # Errors
    /// A core error if a robot leaves its map.
    pub fn run_until(&mut self, seconds: f32) -> Result<(), Error> {
        let every = |p: f32| ((p * RATE_HZ).round() as u64).max(1);
        let (ex, al) = (
            every(self.config.exchange_period),
            every(self.config.align_period),
        );
        while self.seconds() + 0.5 / RATE_HZ < seconds {
            self.cycle_robots()?;
            self.cycle += 1;
            if self.cycle.is_multiple_of(ex) {
                self.exchange(self.cycle.is_multiple_of(al))?;
            }
        }
        self.exchange(true)
    }

    fn cycle_robots(&mut self) -> Result<(), Error> {
        let pattern = self.sensing.pattern()?;
        let rig = Rig::rc_tank(&pattern);
        for m in &mut self.members {
            let own = self
                .sensing
                .cycle(&rig, &mut m.robot, m.frame, &mut m.map, &mut m.rng)?;
            m.here = (own.x, own.y);
        }
        Ok(())
    }

    /// Every robot sends its changes; with `align`, the leader tries to
    /// place the robots not placed yet; the team map is rebuilt from the
    /// placed slots.
    fn exchange(&mut self, align: bool) -> Result<(), Error> {
        for m in &mut self.members {
            m.path.push(m.here);
            let map = m.map.view()?;
            let mut sent = m.sent.view_mut()?;
            let mut slot = m.slot.view_mut()?;
            loop {
                let n = collect_changes(&map, &mut sent, &mut self.packet)?;
                if n == 0 {
                    break;
                }
                apply_changes(&mut slot, self.packet.get(..n).unwrap_or(&[]))?;
            }
        }
        if align {
            let now = self.seconds();
            for i in 1..self.members.len() {
                if self.members[i].placement.frame().is_some() {
                    continue;
                }
                let started = Instant::now();
                let paths = self
                    .members
                    .iter()
                    .map(|m| (m.placement, m.path.as_slice()));
                let body = self.config.body_radius;
                let got = estimate(&self.team, &self.members[i].slot, &self.config.align)
                    .and_then(|e| apart_from_known(i, e.frame, paths, body).map(|()| e));
                let m = &mut self.members[i];
                m.attempts += 1;
                m.align_time += started.elapsed();
                m.placement = m.placement.after(got, now, self.config.align.distinct);
                if matches!(m.placement, Placement::Placed { .. }) {
                    self.rebuild()?;
                }
            }
        }
        self.rebuild()
    }

    /// The team map: robot 1's slot, and every placed robot's slot through
    /// its estimated frame (Eq. 6, each clamped into the team's bounds).
    fn rebuild(&mut self) -> Result<(), Error> {
        let slots = self.members.iter().map(|m| (m.placement, &m.slot));
        rebuild_team(&mut self.team, slots)
    }
}
