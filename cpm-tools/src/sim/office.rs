//! An office floor for roaming robots: 48 m × 32 m, two 2.8 m corridors
//! crossing, twelve rooms of about 6 m with 1.2 m doors, 15 cm walls and
//! five tables, with the tours the `building` examples drive on it.
//!
//! Used by `cpm-leader`'s `building` example and the Zenoh example's
//! rolling mode, so that both map the same floor with the same robots.

use core::f32::consts::{FRAC_PI_2, PI};

use cpm::Pose;

use super::robot::Drive;
use super::world::{Polygon, World, WorldError};

/// The doors' x (room middles) of the two blocks of rooms.
pub const DOORS: [f32; 6] = [3.77, 11.3, 18.83, 29.17, 36.7, 44.23];

/// The five robots' starts (x, y, heading), one per part of the floor.
pub const STARTS: [(f32, f32, f32); 5] = [
    (4.0, 16.0, 0.0),
    (16.0, 16.0, PI),
    (24.0, 4.0, FRAC_PI_2),
    (24.0, 28.0, -FRAC_PI_2),
    (42.0, 16.0, PI),
];

/// The twelve rooms as (door x, upper side?), in the building example's
/// order.
pub fn rooms() -> Vec<(f32, bool)> {
    DOORS
        .iter()
        .flat_map(|&x| [(x, false), (x, true)])
        .collect()
}

/// A tour through rooms: along the corridor to the door, a loop around the
/// room, back out; then the next room. Driven in a loop, so the robot comes
/// back to where it was.
pub fn tour(rooms: &[(f32, bool)]) -> Vec<[f32; 2]> {
    let mut points = Vec::new();
    for &(x, top) in rooms {
        let (near, far) = if top { (20.5, 29.5) } else { (11.5, 2.5) };
        points.extend_from_slice(&[
            [x, 16.0],
            [x, near],
            [x - 2.6, near],
            [x - 2.6, far],
            [x + 2.6, far],
            [x + 2.6, near],
            [x, near],
            [x, 16.0],
        ]);
    }
    points
}

/// Robot `k` of a team of `n`: its start and its tour.
///
/// Robots 0–4 are the building example's (its starts; the twelve rooms
/// dealt to five robots in turn, so a team of 5 is that run exactly). For
/// `n > 5`, robot `k ≥ 5` starts in the corridor at the door of room
/// `j₀ = 7k mod 12` heading east and tours rooms `j₀, j₀ + 7, j₀ + 14`
/// (mod 12). With fewer than 5 robots, robot `k` tours the rooms
/// `k, k + n, …`.
pub fn robot(k: usize, n: usize) -> (Pose, Drive) {
    let rooms = rooms();
    let dealt = n.clamp(1, STARTS.len());
    if let Some(&(x, y, t)) = STARTS.get(k) {
        let mine: Vec<_> = rooms.iter().copied().skip(k).step_by(dealt).collect();
        return (Pose::new(x, y, t), Drive::Script(tour(&mine)));
    }
    let j0 = 7 * k % rooms.len();
    let mine: Vec<_> = (0..3)
        .filter_map(|i| rooms.get((j0 + 7 * i) % 12).copied())
        .collect();
    let x = mine.first().map_or(DOORS[0], |r| r.0);
    (Pose::new(x, 16.0, 0.0), Drive::Script(tour(&mine)))
}

/// The office floor: a corridor along x and one along y (2.8 m wide), rooms
/// of 6 m on both sides with 1.2 m doors, 15 cm walls, five tables.
pub fn building() -> Result<World, WorldError> {
    let (w, h) = (48.0f32, 32.0f32);
    let mut world = World::new(w, h)?;
    let t = 0.15;
    let (cy0, cy1) = (14.6f32, 17.4f32);
    let (cx0, cx1) = (22.6f32, 25.4f32);
    let room = 6.0f32;
    let door = 1.2f32;
    for &(x0, x1) in &[(0.0f32, cx0), (cx1, w)] {
        for &(y_corr, y_far) in &[(cy0, 0.0f32), (cy1, h)] {
            let (ylo, yhi) = if y_far < y_corr {
                (y_corr - t, y_corr)
            } else {
                (y_corr, y_corr + t)
            };
            let n = ((x1 - x0) / room).floor().max(1.0) as usize;
            let width = (x1 - x0) / n as f32;
            for k in 0..n {
                let a = x0 + k as f32 * width;
                let b = a + width;
                let mid = (a + b) / 2.0;
                world.add(Polygon::rectangle(a, ylo, mid - door / 2.0, yhi)?);
                world.add(Polygon::rectangle(mid + door / 2.0, ylo, b, yhi)?);
                if k + 1 < n {
                    let (p0, p1) = if y_far < y_corr {
                        (y_far, y_corr)
                    } else {
                        (y_corr, y_far)
                    };
                    world.add(Polygon::rectangle(b - t / 2.0, p0, b + t / 2.0, p1)?);
                }
            }
            let xw = if x1 <= cx0 { x1 - t } else { x0 };
            let (p0, p1) = if y_far < y_corr {
                (y_far, y_corr)
            } else {
                (y_corr, y_far)
            };
            world.add(Polygon::rectangle(xw, p0, xw + t, p1)?);
        }
    }
    for &(x, y) in &[
        (3.0f32, 5.0f32),
        (15.0, 26.0),
        (34.0, 6.0),
        (44.0, 24.0),
        (9.0, 22.0),
    ] {
        world.add(Polygon::rectangle(x, y, x + 1.6, y + 0.8)?);
    }
    Ok(world)
}
