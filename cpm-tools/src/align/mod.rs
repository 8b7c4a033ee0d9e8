//! Where two robots' maps overlap: the rigid transform between their frames,
//! with a score and a confidence, or a typed refusal.
//!
//! Robots without a shared tracker map in their own frames. Before
//! [`cpm`]'s Eq. 6 can fuse two such maps
//! ([`GridViewMut::merge_transformed`](cpm::GridViewMut::merge_transformed)),
//! the pose of one map's frame in the other's must be found. [`estimate`]
//! finds it by **correlative scan-to-map matching with branch and bound**
//! (E. Olson, *Real-Time Correlative Scan Matching*, ICRA 2009; W. Hess,
//! D. Kohler, H. Rapp, D. Andor, *Real-Time Loop Closure in 2D LIDAR SLAM*,
//! ICRA 2016, the global matcher of Google's Cartographer), with the
//! acceptance test of A. Birk and S. Carpin (*Merging Occupancy Grid Maps
//! From Multiple Robots*, Proc. IEEE 94(7), 2006) on top:
//!
//! 1. **Fields.** The *fixed* map is resampled to a coarse cell (default
//!    0.8 m) and to finer ones, halving down to the larger of the two maps'
//!    cell sizes. At each, a likelihood field: 1 on an occupied cell
//!    (`map_server`'s classes: `p > 0.65`), `exp(−d²/2)` at `d` cells from
//!    the nearest one (cut off beyond √5 cells), `−penalty` on known-free
//!    cells farther than that, 0 on unknown cells. The *moving* map's
//!    occupied cells, resampled the same way, are the points to match.
//! 2. **Global search.** Every heading over the full 360°, at the step of
//!    Hess et al. (`acos(1 − r²/2d²)` for cell `r` and the farthest point
//!    `d` from the points' centroid, so no point moves more than a cell
//!    between headings), and every translation that puts the moving map on
//!    the fixed one: a branch and bound over a max-pyramid of the coarse
//!    field (a node's bound, the sum over points of the largest field
//!    value in its `2^h × 2^h` block of translations, is never below any of
//!    its leaves' scores), depth-first, best child first. Nodes are pruned
//!    below `keep · best`, not `best`, so that every pose scoring within
//!    that share of the best is found: the runner-up for step 4.
//! 3. **Refinement.** The best leaves of distinct poses (up to
//!    [`Params::candidates`]) are refined by hill climbing on each finer
//!    field in turn (steps of one cell and one heading step, then half).
//! 4. **Refusal.** The best refined pose is returned only if (a) no
//!    *clearly different* refined pose (its points moved by more than
//!    [`Params::distinct`] metres on average) scores within
//!    [`Params::ambiguity`] of it (a corridor, a symmetric room: the
//!    answer is not determined by the maps); (b) at least
//!    [`Params::min_overlap`] metres of the moving map's walls lie within a
//!    cell of the fixed map's walls; and (c) the two maps agree where both
//!    know something: of the wall cells of each map that land on a known
//!    cell of the other, at least [`Params::min_agreement`] land near a wall
//!    rather than on free space far from any (Birk and Carpin's acceptance
//!    index, on walls); and (d) at least [`Params::min_free_overlap`]
//!    square metres of the moving map's free cells land on the fixed map's
//!    free cells (both robots saw that floor: walls matched with no floor
//!    in common were seen from their two sides, or only look alike).
//!
//! A team leader that knows the robots' paths (each in its own frame, at
//! the same moments) can also refuse a frame that puts two robots in one
//! place at one time: [`paths_apart`].
//!
//! **Why this method.** It is exhaustive over the whole pose space (no
//! initial guess, no local minimum: a map turned by any angle and moved by
//! any distance is found), its cost is bounded and measurable, and it has a
//! published track record on exactly this problem (loop closure between
//! submaps in Cartographer, in real time on a laptop, with a score that
//! says how good the match is). Feature matching with RANSAC
//! (`multirobot_map_merge`) needs corners that cell maps from range sensors
//! render unreliably, and reports no runner-up.
//!
//! **Cost.** Memory: the coarse field's pyramid (`4 · (W + 2^h)(H + 2^h)`
//! bytes per level, [`Params::depth`]` + 1` levels for a `W × H` coarse
//! field), the rotated points (`8 · N` bytes per heading for `N` coarse
//! points, `2π·d/r` headings) and the finer fields. Time: dominated by the
//! global search, `N` lookups per node; [`Estimate::nodes`] reports how
//! many. `docs/FRAMES.md` has both for the shared logs and the simulator.

mod raster;
mod search;

use std::fmt;

use cpm::Pose;

use crate::mapio::Occupancy;
use raster::{Level, Raster};
use search::{Cloud, Rigid, Search, climb, score_at};

/// The settings of [`estimate`]. [`Params::default`] is what the tests and
/// the real-log example use (the simulator's 12 m arena takes a 0.4 m coarse
/// cell); none was fitted to the shared logs (`docs/FRAMES.md` says how
/// they were chosen).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Cell of the global search, metres (coarser is faster and blurrier).
    /// Never finer than the maps' cells.
    pub coarse_cell: f32,
    /// Pyramid depth of the global search: the coarsest node covers
    /// `2^depth × 2^depth` translations.
    pub depth: u32,
    /// Field value of a known-free cell far from any wall, as `−penalty`:
    /// what a wall point costs where the other map saw through.
    pub penalty: f32,
    /// Share of the best score above which the global search keeps poses.
    pub keep: f32,
    /// Distinct poses refined.
    pub candidates: usize,
    /// A clearly different pose scoring at least this share of the best
    /// makes the estimate ambiguous.
    pub ambiguity: f32,
    /// Mean displacement of the moving map's points, metres, above which
    /// two poses are clearly different.
    pub distinct: f32,
    /// Metres of wall that must match (moving-map wall cells within a cell
    /// of a fixed-map wall, times the cell size).
    pub min_overlap: f32,
    /// Least share of wall cells landing near a wall rather than on far
    /// free space, over both maps.
    pub min_agreement: f32,
    /// Square metres of free space both maps must have seen at the best
    /// pose (the moving map's free cells landing on the fixed map's free
    /// cells far from its walls). Two robots that mapped the same place
    /// both saw its floor; walls that match with no floor in common were
    /// seen from their two sides, or only look alike.
    pub min_free_overlap: f32,
    /// Nodes the global search may score before it gives up.
    pub budget: usize,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            coarse_cell: 0.8,
            depth: 5,
            penalty: 1.0,
            keep: 0.7,
            candidates: 12,
            ambiguity: 0.9,
            distinct: 1.0,
            min_overlap: 10.0,
            min_agreement: 0.95,
            min_free_overlap: 3.0,
            budget: 4_000_000,
        }
    }
}

/// The transform between two maps, and how sure the search is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The pose of the moving map's world frame in the fixed map's world
    /// frame: pass it to
    /// [`merge_transformed`](cpm::GridViewMut::merge_transformed).
    pub frame: Pose,
    /// Mean field value of the moving map's wall cells at `frame`, on the
    /// finest field: 1 if every wall cell lies on a wall, down to
    /// `−penalty`.
    pub score: f32,
    /// Best score of a clearly different pose over `score`: the margin of
    /// the answer (below [`Params::ambiguity`], or 0 if there was none).
    pub runner_up: f32,
    /// Metres of the moving map's walls within a cell of the fixed map's.
    pub overlap: f32,
    /// Share of wall cells, over both maps, that land near a wall of the
    /// other rather than on its far free space.
    pub agreement: f32,
    /// Square metres of free space seen by both maps at `frame`.
    pub shared_free: f32,
    /// Spread of the near-best poses of the global search (score within
    /// [`Params::keep`] of the best, not clearly different): standard
    /// deviations of x and y (metres) and heading (radians). Wide along one
    /// axis means the maps pin the pose down poorly along it.
    pub spread: [f32; 3],
    /// Nodes the global search scored.
    pub nodes: usize,
    /// Headings searched.
    pub headings: usize,
    /// Bytes of the search's data (fields, pyramid, rotated points).
    pub bytes: usize,
}

/// Which map of [`estimate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// The map the other is matched against.
    Fixed,
    /// The map whose frame is estimated.
    Moving,
}

/// Why [`estimate`] gave no transform. Each is a refusal, not a guess: no
/// merge should follow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refusal {
    /// The map has fewer wall cells (at the coarse cell) than 20, too few
    /// to match.
    NoWalls(Which),
    /// The maps have cell sizes or extents the search cannot use (a cell
    /// size not positive, a map over 2²⁴ coarse cells).
    BadMaps,
    /// Too little of the moving map's walls matched at the best pose.
    TooLittleOverlap {
        /// Metres matched.
        overlap: f32,
        /// Metres needed ([`Params::min_overlap`]).
        needed: f32,
    },
    /// A clearly different pose scores almost as well: the maps do not
    /// determine the transform (a corridor, a symmetric room).
    Ambiguous {
        /// The best pose.
        best: Pose,
        /// The clearly different runner-up.
        other: Pose,
        /// Its score over the best's.
        ratio: f32,
    },
    /// The maps contradict each other at the best pose.
    Disagree {
        /// [`Estimate::agreement`] there.
        agreement: f32,
        /// The least accepted ([`Params::min_agreement`]).
        needed: f32,
    },
    /// The maps share too little free space at the best pose
    /// ([`Params::min_free_overlap`]): their walls match, but no floor was
    /// seen by both.
    NoSharedFreeSpace {
        /// Square metres seen free by both.
        area: f32,
        /// Square metres needed.
        needed: f32,
    },
    /// The frame would put two robots closer than their bodies allow at
    /// the same moment ([`paths_apart`]): a look-alike place matched onto
    /// another robot's, not the robot's own.
    Collision {
        /// Index of the sample (in the paths given) where they meet.
        sample: usize,
        /// Distance between the two robots' centres there, metres.
        distance: f32,
        /// The least distance their bodies allow, metres.
        needed: f32,
    },
    /// The global search scored [`Params::budget`] nodes without finishing.
    Budget {
        /// Nodes scored.
        nodes: usize,
    },
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::NoWalls(w) => write!(f, "the {w:?} map has too few wall cells to match"),
            Refusal::BadMaps => f.write_str("the maps' cell sizes or extents cannot be searched"),
            Refusal::TooLittleOverlap { overlap, needed } => write!(
                f,
                "too little overlap: {overlap:.1} m of wall matched, {needed:.1} m needed"
            ),
            Refusal::Ambiguous { best, other, ratio } => write!(
                f,
                "ambiguous: ({:.2}, {:.2}, {:.1}°) and ({:.2}, {:.2}, {:.1}°) score within {:.0}%",
                best.x,
                best.y,
                best.theta.to_degrees(),
                other.x,
                other.y,
                other.theta.to_degrees(),
                100.0 * (1.0 - ratio)
            ),
            Refusal::Disagree { agreement, needed } => write!(
                f,
                "the maps disagree at the best pose: {:.0}% of walls agree, {:.0}% needed",
                100.0 * agreement,
                100.0 * needed
            ),
            Refusal::NoSharedFreeSpace { area, needed } => write!(
                f,
                "no shared floor: {area:.1} m² seen free by both, {needed:.1} m² needed"
            ),
            Refusal::Collision {
                sample,
                distance,
                needed,
            } => write!(
                f,
                "the robots would meet: {distance:.2} m apart at sample {sample}, {needed:.2} m needed"
            ),
            Refusal::Budget { nodes } => {
                write!(f, "search budget exhausted after {nodes} nodes")
            }
        }
    }
}

impl std::error::Error for Refusal {}

/// Fewest coarse wall cells a map needs.
const MIN_POINTS: usize = 20;

fn pose(r: Rigid) -> Pose {
    let t = r.theta.rem_euclid(std::f32::consts::TAU);
    Pose::new(
        r.x,
        r.y,
        if t > std::f32::consts::PI {
            t - std::f32::consts::TAU
        } else {
            t
        },
    )
}

/// Heading difference in `[0, π]`.
fn turn(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

/// Mean displacement of points at RMS radius `rms` around `centroid`
/// between poses `a` and `b`, bounded above by the centroid's displacement
/// plus `rms` times the turn.
fn apart(a: Rigid, b: Rigid, centroid: (f32, f32), rms: f32) -> f32 {
    let at = |r: Rigid| {
        let (s, c) = r.theta.sin_cos();
        (
            c * centroid.0 - s * centroid.1 + r.x,
            s * centroid.0 + c * centroid.1 + r.y,
        )
    };
    let (pa, pb) = (at(a), at(b));
    (pa.0 - pb.0).hypot(pa.1 - pb.1) + rms * turn(a.theta, b.theta)
}

/// Find the pose of `moving`'s world frame in `fixed`'s world frame (see
/// the module docs), or refuse.
///
/// # Errors
/// A [`Refusal`] saying why no transform is given.
pub fn estimate<F: Occupancy + ?Sized, M: Occupancy + ?Sized>(
    fixed: &F,
    moving: &M,
    params: &Params,
) -> Result<Estimate, Refusal> {
    let (fc, mc) = (fixed.geometry().cell_size(), moving.geometry().cell_size());
    let fine = fc.max(mc);
    if !(fine > 0.0 && params.coarse_cell.is_finite()) {
        return Err(Refusal::BadMaps);
    }
    let coarse = params.coarse_cell.max(fine);
    let extent = |w: usize, h: usize, cs: f32| (w as f64 * h as f64) * f64::from(cs / fine).powi(2);
    if extent(fixed.width(), fixed.height(), fc) > f64::from(1u32 << 24)
        || extent(moving.width(), moving.height(), mc) > f64::from(1u32 << 24)
    {
        return Err(Refusal::BadMaps);
    }
    // Resolutions: coarse, halving, down to the fine cell.
    let mut cells = vec![coarse];
    while let Some(&r) = cells.last() {
        if r <= fine * 1.01 {
            break;
        }
        cells.push((0.5 * r).max(fine));
    }
    let fields: Vec<Raster> = cells
        .iter()
        .map(|&r| Raster::new(fixed, r, params.penalty))
        .collect();
    // Free cells at the coarse cell only, at every level: they only keep
    // walls off the other map's free space, which the coarse cell resolves.
    let free = Raster::new(moving, coarse, params.penalty).free;
    let clouds: Vec<Cloud> = cells
        .iter()
        .map(|&r| Cloud {
            walls: Raster::new(moving, r, params.penalty).points,
            free: free.clone(),
        })
        .collect();
    let (Some(field), Some(coarse_cloud), Some(fine_fixed), Some(fine_cloud)) =
        (fields.first(), clouds.first(), fields.last(), clouds.last())
    else {
        return Err(Refusal::BadMaps);
    };
    let cloud = &coarse_cloud.walls;
    if field.points.len() < MIN_POINTS {
        return Err(Refusal::NoWalls(Which::Fixed));
    }
    if cloud.len() < MIN_POINTS {
        return Err(Refusal::NoWalls(Which::Moving));
    }
    let n = cloud.len() as f32;
    let centroid = cloud
        .iter()
        .fold((0.0f32, 0.0f32), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let centred: Vec<(f32, f32)> = cloud
        .iter()
        .map(|p| (p.0 - centroid.0, p.1 - centroid.1))
        .collect();
    let reach = centred
        .iter()
        .map(|p| p.0.hypot(p.1))
        .fold(coarse, f32::max);
    let rms = (centred.iter().map(|p| p.0 * p.0 + p.1 * p.1).sum::<f32>() / n).sqrt();
    // Hess et al.'s heading step: the farthest point moves one cell.
    let step = (1.0 - coarse * coarse / (2.0 * reach * reach)).acos();
    let headings = ((std::f32::consts::TAU / step).ceil() as usize).max(8);
    let step = std::f32::consts::TAU / headings as f32;
    let turned = |points: &[(f32, f32)]| -> Vec<Vec<(i32, i32)>> {
        (0..headings)
            .map(|k| {
                let (s, c) = (k as f32 * step).sin_cos();
                points
                    .iter()
                    .map(|&(x, y)| {
                        let (x, y) = (x - centroid.0, y - centroid.1);
                        (
                            ((c * x - s * y) / coarse).round() as i32,
                            ((s * x + c * y) / coarse).round() as i32,
                        )
                    })
                    .collect()
            })
            .collect()
    };
    let rotated = turned(cloud);
    let rotated_free = turned(&coarse_cloud.free);
    let q = (reach / coarse).ceil() as i32 + 1;
    let window = (-q, -q, field.width as i32 + q, field.height as i32 + q);
    let mut levels = vec![Level::base(field)];
    for _ in 0..params.depth {
        if let Some(next) = levels.last().map(Level::up) {
            levels.push(next);
        }
    }
    let bytes = fields.iter().map(Raster::bytes).sum::<usize>()
        + levels.iter().map(Level::bytes).sum::<usize>()
        + 8 * headings * (cloud.len() + coarse_cloud.free.len());
    let conflict = Level::conflict(field);
    let found = Search::new(
        &levels,
        &rotated,
        &rotated_free,
        &conflict,
        window,
        params.keep,
        params.budget,
    )
    .run();
    if found.exhausted {
        return Err(Refusal::Budget { nodes: found.nodes });
    }
    // A leaf as a transform of the moving map's frame: the centroid lands
    // on the centre of coarse cell (tx, ty).
    let leaf_pose = |angle: usize, tx: i32, ty: i32| {
        let theta = angle as f32 * step;
        let (s, c) = theta.sin_cos();
        let wx = field.origin.0 + (tx as f32 + 0.5) * coarse;
        let wy = field.origin.1 + (ty as f32 + 0.5) * coarse;
        Rigid {
            x: wx - (c * centroid.0 - s * centroid.1),
            y: wy - (s * centroid.0 + c * centroid.1),
            theta,
        }
    };
    let mut picked: Vec<Rigid> = Vec::new();
    for leaf in &found.leaves {
        let p = leaf_pose(leaf.angle, leaf.tx, leaf.ty);
        if picked
            .iter()
            .all(|&q| apart(p, q, centroid, rms) > params.distinct)
        {
            picked.push(p);
            if picked.len() >= params.candidates {
                break;
            }
        }
    }
    let Some(&first) = picked.first() else {
        return Err(Refusal::TooLittleOverlap {
            overlap: 0.0,
            needed: params.min_overlap,
        });
    };
    // Spread of the near-best leaves around the best.
    let near: Vec<Rigid> = found
        .leaves
        .iter()
        .map(|l| leaf_pose(l.angle, l.tx, l.ty))
        .filter(|&p| apart(p, first, centroid, rms) <= params.distinct)
        .collect();
    let spread = {
        let m = near.len().max(1) as f32;
        let mean = near.iter().fold((0.0, 0.0, 0.0), |a, p| {
            (
                a.0 + p.x / m,
                a.1 + p.y / m,
                a.2 + (p.theta - first.theta) / m,
            )
        });
        let var = near.iter().fold((0.0f32, 0.0f32, 0.0f32), |a, p| {
            (
                a.0 + (p.x - mean.0).powi(2) / m,
                a.1 + (p.y - mean.1).powi(2) / m,
                a.2 + (p.theta - first.theta - mean.2).powi(2) / m,
            )
        });
        [var.0.sqrt(), var.1.sqrt(), var.2.sqrt()]
    };
    // Refine each candidate down the finer fields.
    let refined: Vec<(Rigid, f32)> = picked
        .iter()
        .map(|&p| {
            let mut p = p;
            for (f, c) in fields.iter().zip(&clouds).skip(1) {
                p = climb(f, c, p, f.cell / reach, centroid).0;
            }
            let s = score_at(fine_fixed, fine_cloud, p) / fine_cloud.walls.len().max(1) as f32;
            (p, s)
        })
        .collect();
    let (best, best_score) =
        refined.iter().copied().fold(
            (first, f32::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let runner = refined
        .iter()
        .filter(|(p, _)| apart(*p, best, centroid, rms) > params.distinct)
        .fold(None::<(Rigid, f32)>, |a, &b| match a {
            Some(a) if a.1 >= b.1 => Some(a),
            _ => Some(b),
        });
    let runner_up = match runner {
        Some((_, s)) if best_score > 0.0 => (s / best_score).max(0.0),
        _ => 0.0,
    };
    if let Some((other, _)) = runner
        && runner_up >= params.ambiguity
    {
        return Err(Refusal::Ambiguous {
            best: pose(best),
            other: pose(other),
            ratio: runner_up,
        });
    }
    // Acceptance at the finest field.
    let fine_moving = Raster::new(moving, fine_fixed.cell, params.penalty);
    let (s, c) = best.theta.sin_cos();
    let forward = |(x, y): (f32, f32)| (c * x - s * y + best.x, s * x + c * y + best.y);
    let back = |(x, y): (f32, f32)| {
        let (dx, dy) = (x - best.x, y - best.y);
        (c * dx + s * dy, -s * dx + c * dy)
    };
    let (mut agree, mut disagree, mut matched) = (0usize, 0usize, 0usize);
    for &p in &fine_moving.points {
        let (x, y) = forward(p);
        let v = fine_fixed.at(x, y);
        if v >= 0.5 {
            agree += 1;
            matched += 1;
        } else if v < 0.0 {
            disagree += 1;
        }
    }
    for &p in &fine_fixed.points {
        let (x, y) = back(p);
        let v = fine_moving.at(x, y);
        if v >= 0.5 {
            agree += 1;
        } else if v < 0.0 {
            disagree += 1;
        }
    }
    let overlap = matched as f32 * fine_fixed.cell;
    let agreement = if agree + disagree == 0 {
        0.0
    } else {
        agree as f32 / (agree + disagree) as f32
    };
    if overlap < params.min_overlap {
        return Err(Refusal::TooLittleOverlap {
            overlap,
            needed: params.min_overlap,
        });
    }
    // Free space both saw: the moving map's free cells on the fixed map's
    // free cells far from any wall (field value below 0).
    let shared_free = fine_moving
        .free
        .iter()
        .filter(|&&p| {
            let (x, y) = forward(p);
            fine_fixed.at(x, y) < 0.0
        })
        .count() as f32
        * fine_fixed.cell
        * fine_fixed.cell;
    if agreement < params.min_agreement {
        return Err(Refusal::Disagree {
            agreement,
            needed: params.min_agreement,
        });
    }
    if shared_free < params.min_free_overlap {
        return Err(Refusal::NoSharedFreeSpace {
            area: shared_free,
            needed: params.min_free_overlap,
        });
    }
    Ok(Estimate {
        frame: pose(best),
        score: best_score,
        runner_up,
        overlap,
        agreement,
        shared_free,
        spread,
        nodes: found.nodes,
        headings,
        bytes: bytes + fine_moving.bytes(),
    })
}

/// Whether a frame keeps two robots apart: `moving` and `fixed` are the two
/// robots' positions at the same moments (sample `k` of each taken at the
/// same time), each in its own frame (`fixed`'s in the frame `frame` maps
/// into, `fixed_frame` placing it there). Two bodies of radius `radius`
/// cannot be closer than `2 · radius` at one time: a frame that puts them
/// so (typically a look-alike start matched onto another robot's start,
/// both there at time 0) is wrong, whatever the maps say. A rendezvous
/// check without sensing the other robot: it needs only the poses each
/// robot already knows in its own frame. Work: 2 rotations per sample.
///
/// # Errors
/// [`Refusal::Collision`] at the first sample closer than `2 · radius`.
pub fn paths_apart(
    frame: Pose,
    moving: &[(f32, f32)],
    fixed_frame: Pose,
    fixed: &[(f32, f32)],
    radius: f32,
) -> Result<(), Refusal> {
    let place = |t: Pose, (x, y): (f32, f32)| {
        let (s, c) = t.theta.sin_cos();
        (c * x - s * y + t.x, s * x + c * y + t.y)
    };
    let needed = 2.0 * radius;
    for (sample, (&a, &b)) in moving.iter().zip(fixed).enumerate() {
        let (a, b) = (place(frame, a), place(fixed_frame, b));
        let distance = (a.0 - b.0).hypot(a.1 - b.1);
        if distance < needed {
            return Err(Refusal::Collision {
                sample,
                distance,
                needed,
            });
        }
    }
    Ok(())
}
