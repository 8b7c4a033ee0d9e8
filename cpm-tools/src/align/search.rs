//! Branch and bound over (heading, x, y) on a max-pyramid (Hess et al.,
//! *Real-Time Loop Closure in 2D LIDAR SLAM*, ICRA 2016, Algorithm 3), and
//! the local hill climb of the finer levels.

use super::raster::{Level, Raster};

/// A scored pose of the search: heading index and translation in cells of
/// the coarse raster (the point set's centroid lands at the centre of cell
/// `(tx, ty)`), at pyramid height `h` (covering `2^h × 2^h` translations).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Node {
    pub(crate) angle: usize,
    pub(crate) tx: i32,
    pub(crate) ty: i32,
    h: u32,
    /// `SCALE` per unit of field.
    pub(crate) score: i32,
}

/// What the global search found.
#[derive(Debug, Clone)]
pub(crate) struct Found {
    /// Leaves (height 0) scoring at least `keep · best`, best first.
    pub(crate) leaves: Vec<Node>,
    /// Nodes scored.
    pub(crate) nodes: usize,
    /// Whether the node budget ran out before the search was complete.
    pub(crate) exhausted: bool,
}

/// The global search: every heading of `angles`, every translation that
/// puts a point on the raster; prunes a node whose bound is at most
/// `keep · best` (so that every pose scoring above that is found, not only
/// the best: the ambiguity test needs the runner-up).
pub(crate) struct Search<'a> {
    levels: &'a [Level],
    /// Per heading, the points (centred on their centroid) rotated and
    /// rounded to cells.
    rotated: &'a [Vec<(i32, i32)>],
    /// The same for the moving map's free cells, scored on `conflict` at
    /// the leaves only (the conflict field is never positive, so 0 bounds
    /// it from above at every height).
    free: &'a [Vec<(i32, i32)>],
    conflict: &'a Level,
    window: (i32, i32, i32, i32),
    keep: f32,
    budget: usize,
    best: i32,
    nodes: usize,
    leaves: Vec<Node>,
}

impl<'a> Search<'a> {
    pub(crate) fn new(
        levels: &'a [Level],
        rotated: &'a [Vec<(i32, i32)>],
        free: &'a [Vec<(i32, i32)>],
        conflict: &'a Level,
        window: (i32, i32, i32, i32),
        keep: f32,
        budget: usize,
    ) -> Self {
        Search {
            levels,
            rotated,
            free,
            conflict,
            window,
            keep,
            budget,
            // Poses that score 0 or less (nothing on a wall, or more on
            // free space than on walls) are never candidates.
            best: 0,
            nodes: 0,
            leaves: Vec::new(),
        }
    }

    fn threshold(&self) -> i32 {
        (self.keep * self.best as f32) as i32
    }

    fn score(&mut self, angle: usize, tx: i32, ty: i32, h: u32) -> Node {
        self.nodes += 1;
        let mut s = 0i32;
        if let (Some(level), Some(points)) = (self.levels.get(h as usize), self.rotated.get(angle))
        {
            for &(x, y) in points {
                s += i32::from(level.get(x + tx, y + ty));
            }
        }
        // The conflicts only lower a leaf's score: a leaf already at or
        // below the threshold is pruned whatever they are.
        if h == 0
            && s > self.threshold()
            && let Some(points) = self.free.get(angle)
        {
            for &(x, y) in points {
                s += i32::from(self.conflict.get(x + tx, y + ty));
            }
        }
        Node {
            angle,
            tx,
            ty,
            h,
            score: s,
        }
    }

    pub(crate) fn run(mut self) -> Found {
        let top = (self.levels.len() - 1) as u32;
        let step = 1i32 << top;
        let (x0, y0, x1, y1) = self.window;
        let mut roots = Vec::new();
        for angle in 0..self.rotated.len() {
            let mut ty = y0;
            while ty < y1 {
                let mut tx = x0;
                while tx < x1 {
                    roots.push(self.score(angle, tx, ty, top));
                    tx += step;
                }
                ty += step;
            }
        }
        roots.sort_unstable_by_key(|n| std::cmp::Reverse(n.score));
        let mut exhausted = false;
        for root in roots {
            if root.score <= self.threshold() {
                break;
            }
            if self.nodes > self.budget {
                exhausted = true;
                break;
            }
            self.descend(root);
        }
        let t = self.threshold();
        let mut leaves: Vec<Node> = self.leaves.into_iter().filter(|n| n.score >= t).collect();
        leaves.sort_unstable_by_key(|n| std::cmp::Reverse(n.score));
        Found {
            leaves,
            nodes: self.nodes,
            exhausted: exhausted || self.nodes > self.budget,
        }
    }

    fn descend(&mut self, node: Node) {
        if node.h == 0 {
            if node.score > self.best {
                self.best = node.score;
                // Forget what can no longer be kept, so the list stays short.
                let t = self.threshold();
                self.leaves.retain(|n| n.score >= t);
            }
            if node.score >= self.threshold() {
                self.leaves.push(node);
            }
            return;
        }
        if self.nodes > self.budget {
            return;
        }
        let h = node.h - 1;
        let half = 1i32 << h;
        let (_, _, x1, y1) = self.window;
        let mut children = [node; 4];
        let mut n = 0;
        for (dx, dy) in [(0, 0), (half, 0), (0, half), (half, half)] {
            let (tx, ty) = (node.tx + dx, node.ty + dy);
            if tx < x1 && ty < y1 {
                let child = self.score(node.angle, tx, ty, h);
                if let Some(slot) = children.get_mut(n) {
                    *slot = child;
                    n += 1;
                }
            }
        }
        let children = children.get_mut(..n).unwrap_or_default();
        children.sort_unstable_by_key(|n| std::cmp::Reverse(n.score));
        for &c in children.iter() {
            if c.score <= self.threshold() {
                break;
            }
            self.descend(c);
        }
    }
}

/// A rigid transform `(x, y, θ)` as the search's pose: `p ↦ R(θ)·p + (x, y)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rigid {
    pub(crate) x: f32,
    pub(crate) y: f32,
    pub(crate) theta: f32,
}

/// The moving map's wall and free cells, as points of its frame.
pub(crate) struct Cloud {
    pub(crate) walls: Vec<(f32, f32)>,
    pub(crate) free: Vec<(f32, f32)>,
}

/// The summed field of `fixed` at the cloud's walls moved by `pose`, plus
/// its conflict field at the cloud's free cells.
pub(crate) fn score_at(fixed: &Raster, cloud: &Cloud, pose: Rigid) -> f32 {
    let (s, c) = pose.theta.sin_cos();
    let walls: f32 = cloud
        .walls
        .iter()
        .map(|&(x, y)| fixed.at(c * x - s * y + pose.x, s * x + c * y + pose.y))
        .sum();
    let free: f32 = cloud
        .free
        .iter()
        .map(|&(x, y)| fixed.conflict_at(c * x - s * y + pose.x, s * x + c * y + pose.y))
        .sum();
    walls + free
}

/// Hill climbing from `start` on one resolution: moves to the best of the
/// 26 neighbours at steps of one cell and `turn` radians (turning about
/// `pivot`, a point of the moving frame) while that improves the score,
/// then halves both steps once. Returns the pose, its score and the
/// evaluations made.
pub(crate) fn climb(
    fixed: &Raster,
    points: &Cloud,
    start: Rigid,
    turn: f32,
    pivot: (f32, f32),
) -> (Rigid, f32, usize) {
    let image = |p: Rigid| {
        let (s, c) = p.theta.sin_cos();
        (
            c * pivot.0 - s * pivot.1 + p.x,
            s * pivot.0 + c * pivot.1 + p.y,
        )
    };
    let mut best = start;
    let mut score = score_at(fixed, points, start);
    let mut evals = 1;
    for (step, rad) in [(fixed.cell, turn), (0.5 * fixed.cell, 0.5 * turn)] {
        for _ in 0..64 {
            let mut moved = false;
            let here = best;
            for dt in [-1.0f32, 0.0, 1.0] {
                for dy in [-1.0f32, 0.0, 1.0] {
                    for dx in [-1.0f32, 0.0, 1.0] {
                        if dt == 0.0 && dx == 0.0 && dy == 0.0 {
                            continue;
                        }
                        let theta = here.theta + dt * rad;
                        let (px, py) = image(here);
                        let (s, c) = theta.sin_cos();
                        let p = Rigid {
                            x: px + dx * step - (c * pivot.0 - s * pivot.1),
                            y: py + dy * step - (s * pivot.0 + c * pivot.1),
                            theta,
                        };
                        let s = score_at(fixed, points, p);
                        evals += 1;
                        if s > score {
                            score = s;
                            best = p;
                            moved = true;
                        }
                    }
                }
            }
            if !moved {
                break;
            }
        }
    }
    (best, score, evals)
}
