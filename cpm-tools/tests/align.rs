//! The pose estimate between two maps in unknown frames: known answers on
//! synthetic overlaps (any heading, any translation, other cell sizes), and
//! refusals on a featureless corridor and on maps that do not overlap.

use cpm::{Clamp, Geometry, GridView, Pose};
use cpm_tools::align::{Estimate, Params, Refusal, estimate, paths_apart};

/// Walls as segments, in the world frame.
type Walls = Vec<((f32, f32), (f32, f32))>;

fn seg_dist((px, py): (f32, f32), ((ax, ay), (bx, by)): ((f32, f32), (f32, f32))) -> f32 {
    let (dx, dy) = (bx - ax, by - ay);
    let t = (((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    (px - ax - t * dx).hypot(py - ay - t * dy)
}

/// A building of rooms off a hall: an outer wall 24 m × 12 m, inner walls
/// with doors, a slanted wall, a closet, a few pillars, none of it
/// symmetric.
fn building() -> Walls {
    let mut w: Walls = vec![
        ((0.0, 0.0), (24.0, 0.0)),
        ((24.0, 0.0), (24.0, 12.0)),
        ((24.0, 12.0), (0.0, 12.0)),
        ((0.0, 12.0), (0.0, 0.0)),
        // The hall's south wall with doors.
        ((0.0, 5.0), (2.0, 5.0)),
        ((3.0, 5.0), (9.0, 5.0)),
        ((10.0, 5.0), (17.5, 5.0)),
        ((18.5, 5.0), (24.0, 5.0)),
        // Rooms south.
        ((5.0, 0.0), (5.0, 5.0)),
        ((13.0, 0.0), (13.0, 3.5)),
        ((20.0, 1.5), (20.0, 5.0)),
        // North: rooms of different widths.
        ((0.0, 8.5), (4.0, 8.5)),
        ((4.0, 8.5), (4.0, 12.0)),
        ((7.5, 8.0), (7.5, 12.0)),
        ((11.0, 9.5), (15.0, 9.5)),
        ((15.0, 9.5), (15.0, 12.0)),
        ((19.0, 7.0), (19.0, 12.0)),
        ((19.0, 7.0), (21.0, 7.0)),
        // A slanted wall, a closet and a counter where A and B overlap.
        ((8.0, 9.0), (10.0, 10.5)),
        ((11.0, 0.0), (11.0, 2.0)),
        ((11.0, 2.0), (12.2, 2.0)),
        ((13.5, 6.2), (14.5, 6.2)),
    ];
    for &(x, y) in &[(6.5, 6.5), (11.0, 6.8), (16.0, 7.2), (22.0, 9.5)] {
        w.push(((x, y), (x + 0.4, y)));
        w.push(((x + 0.4, y), (x + 0.4, y + 0.4)));
        w.push(((x + 0.4, y + 0.4), (x, y + 0.4)));
        w.push(((x, y + 0.4), (x, y)));
    }
    w
}

/// A robot's map of `walls` in its own frame: cells of `cell` metres over
/// `w × h` cells at the frame's origin, the frame lying at `frame` in the
/// world. A cell is occupied (0.95) within 0.6 cell of a wall, free
/// (0.05) if it is inside `seen` (a world rectangle) and `inside` the
/// building, unknown otherwise.
fn robot_map(
    walls: &Walls,
    seen: [f32; 4],
    inside: [f32; 4],
    frame: Pose,
    cell: f32,
    w: usize,
    h: usize,
) -> Vec<f32> {
    let (s, c) = frame.theta.sin_cos();
    let mut out = vec![0.5f32; w * h];
    for iy in 0..h {
        for ix in 0..w {
            let (u, v) = ((ix as f32 + 0.5) * cell, (iy as f32 + 0.5) * cell);
            let p = (c * u - s * v + frame.x, s * u + c * v + frame.y);
            let within = |r: [f32; 4]| p.0 >= r[0] && p.0 <= r[2] && p.1 >= r[1] && p.1 <= r[3];
            if !within(seen) {
                continue;
            }
            let near = walls.iter().any(|&sg| seg_dist(p, sg) <= 0.6 * cell);
            out[iy * w + ix] = if near {
                0.95
            } else if within(inside) {
                0.05
            } else {
                0.5
            };
        }
    }
    out
}

/// Robot A sees the west 15 m of the building in the world frame; robot B
/// the east 15 m (9 m of overlap) in a frame at `frame`, in cells of
/// `cell_b`. Returns the estimate of B's frame in A's.
fn pair(frame: Pose, cell_b: f32) -> Result<Estimate, Refusal> {
    let walls = building();
    let inside = [0.0, 0.0, 24.0, 12.0];
    let ga = Geometry::new(0.1, -1.0, -1.0).unwrap();
    let a = robot_map(
        &walls,
        [-1.0, -1.0, 15.0, 13.0],
        inside,
        Pose::new(-1.0, -1.0, 0.0),
        0.1,
        170,
        150,
    );
    // B's map is a square of 22 m around its frame origin; the frame puts
    // B's view where it is in the world.
    let n = (22.0 / cell_b) as usize;
    let b = robot_map(&walls, [6.0, -1.0, 25.0, 13.0], inside, frame, cell_b, n, n);
    let gb = Geometry::new(cell_b, 0.0, 0.0).unwrap();
    let va = GridView::from_slice(&a, 170, 150, ga, Clamp::PAPER).unwrap();
    let vb = GridView::from_slice(&b, n, n, gb, Clamp::PAPER).unwrap();
    estimate(&va, &vb, &Params::default())
}

/// How far the estimate puts the centre of B's map, (11, 11) in B's frame,
/// from where it is: the translation error where the map is, not at the
/// frame's origin (which a heading error moves by its distance).
fn centre_error(e: Pose, truth: Pose) -> f32 {
    let at = |p: Pose| {
        let (s, c) = p.theta.sin_cos();
        (c * 11.0 - s * 11.0 + p.x, s * 11.0 + c * 11.0 + p.y)
    };
    let (a, b) = (at(e), at(truth));
    (a.0 - b.0).hypot(a.1 - b.1)
}

fn heading_error(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

/// B's 22 m square, placed so that the east part of the building falls in
/// it whatever the heading: the square's centre (11, 11) in B's frame lands
/// on the world point (17, 6).
fn frame_for(theta: f32) -> Pose {
    let (s, c) = theta.sin_cos();
    Pose::new(
        17.0 - (c * 11.0 - s * 11.0),
        6.0 - (s * 11.0 + c * 11.0),
        theta,
    )
}

#[test]
fn known_transforms_are_found() {
    for deg in [0.0f32, 33.0, 90.0, 151.0, 180.0, 242.5, 317.0] {
        let truth = frame_for(deg.to_radians());
        let e = pair(truth, 0.1).unwrap_or_else(|r| panic!("{deg}°: refused: {r}"));
        let dt = centre_error(e.frame, truth);
        let dh = heading_error(e.frame.theta, truth.theta);
        assert!(
            dt < 0.15 && dh < 1.0f32.to_radians(),
            "{deg}°: {e:?} against {truth:?}: {dt} m, {}°",
            dh.to_degrees()
        );
        assert!(e.agreement >= 0.8 && e.overlap > 20.0, "{e:?}");
        assert!(e.runner_up < 0.9, "{e:?}");
    }
}

#[test]
fn other_cell_sizes_are_found() {
    for (deg, cell) in [(70.0f32, 0.05f32), (200.0, 0.2)] {
        let truth = frame_for(deg.to_radians());
        let e = pair(truth, cell).unwrap_or_else(|r| panic!("{deg}° at {cell}: {r}"));
        // Within one and a half cells of the coarser map.
        let dt = centre_error(e.frame, truth);
        let dh = heading_error(e.frame.theta, truth.theta);
        assert!(
            dt < 1.5 * cell.max(0.1) && dh < 1.0f32.to_radians(),
            "{deg}° at {cell} m: {e:?} against {truth:?}"
        );
    }
}

/// A corridor 2 m wide and 40 m long with nothing in it: robot A sees its
/// west 25 m, robot B its east 25 m. Every shift along the corridor and the
/// half turn explain the overlap equally: refused as ambiguous.
#[test]
fn featureless_corridor_is_refused() {
    let walls: Walls = vec![
        ((0.0, 0.0), (40.0, 0.0)),
        ((0.0, 2.0), (40.0, 2.0)),
        ((0.0, 0.0), (0.0, 2.0)),
        ((40.0, 0.0), (40.0, 2.0)),
    ];
    let inside = [0.0, 0.0, 40.0, 2.0];
    let ga = Geometry::new(0.1, -1.0, -1.0).unwrap();
    let a = robot_map(
        &walls,
        [-1.0, -1.0, 25.0, 3.0],
        inside,
        Pose::new(-1.0, -1.0, 0.0),
        0.1,
        260,
        40,
    );
    let frame = Pose::new(40.0, 3.0, std::f32::consts::PI - 0.3);
    let b = robot_map(
        &walls,
        [15.0, -1.0, 41.0, 3.0],
        inside,
        frame,
        0.1,
        300,
        300,
    );
    let gb = Geometry::new(0.1, 0.0, 0.0).unwrap();
    let va = GridView::from_slice(&a, 260, 40, ga, Clamp::PAPER).unwrap();
    let vb = GridView::from_slice(&b, 300, 300, gb, Clamp::PAPER).unwrap();
    match estimate(&va, &vb, &Params::default()) {
        Err(Refusal::Ambiguous { ratio, .. }) => assert!(ratio >= 0.9),
        other => panic!("a featureless corridor gave {other:?}"),
    }
}

/// Two maps of different buildings: whatever pose matches best, it is
/// refused (too little wall matches, or the maps contradict each other, or
/// many poses explain it as well).
#[test]
fn maps_that_do_not_overlap_are_refused() {
    let walls = building();
    let inside = [0.0, 0.0, 24.0, 12.0];
    let ga = Geometry::new(0.1, -1.0, -1.0).unwrap();
    let a = robot_map(
        &walls,
        [-1.0, -1.0, 10.0, 13.0],
        inside,
        Pose::new(-1.0, -1.0, 0.0),
        0.1,
        120,
        150,
    );
    // B maps a different building: a room of 9 m × 7 m with two closets.
    let other: Walls = vec![
        ((0.0, 0.0), (9.0, 0.0)),
        ((9.0, 0.0), (9.0, 7.0)),
        ((9.0, 7.0), (0.0, 7.0)),
        ((0.0, 7.0), (0.0, 0.0)),
        ((2.5, 0.0), (2.5, 2.0)),
        ((2.5, 2.0), (1.0, 2.0)),
        ((6.0, 7.0), (6.0, 4.5)),
        ((6.0, 4.5), (7.5, 4.5)),
    ];
    let frame = Pose::new(-1.0, -1.0, 0.0);
    let b = robot_map(
        &other,
        [-1.0, -1.0, 10.0, 8.0],
        [0.0, 0.0, 9.0, 7.0],
        frame,
        0.1,
        110,
        90,
    );
    let gb = Geometry::new(0.1, 0.0, 0.0).unwrap();
    let va = GridView::from_slice(&a, 120, 150, ga, Clamp::PAPER).unwrap();
    let vb = GridView::from_slice(&b, 110, 90, gb, Clamp::PAPER).unwrap();
    let r = estimate(&va, &vb, &Params::default());
    assert!(r.is_err(), "maps of two buildings merged: {r:?}");
}

/// Maps with no walls at all are refused before any search.
#[test]
fn empty_maps_are_refused() {
    let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
    let a = vec![0.5f32; 50 * 50];
    let va = GridView::from_slice(&a, 50, 50, g, Clamp::PAPER).unwrap();
    assert!(matches!(
        estimate(&va, &va, &Params::default()),
        Err(Refusal::NoWalls(_))
    ));
}

/// A square room 12 m across whose south-west and north-east corners look
/// alike (the same L-shaped shelf, turned by a half turn about the room's
/// centre), with a pillar only near the south-east corner, so that the
/// room itself is not symmetric. Robot A starts at (1, 1) facing east and
/// sees the south-west corner; robot B starts at (11, 11) facing west (its
/// frame) and sees the north-east one. The maps do not overlap at all, but
/// each corner matches the other's perfectly at the frame that puts B's
/// start on A's. The walls cannot tell; the paths can: at that frame both
/// robots stand in one place at time 0. The leader's decision (the estimate,
/// then `paths_apart`) must refuse, and the check must let the true frame
/// through.
#[test]
fn look_alike_corners_are_refused() {
    let mut walls: Walls = vec![
        ((0.0, 0.0), (12.0, 0.0)),
        ((12.0, 0.0), (12.0, 12.0)),
        ((12.0, 12.0), (0.0, 12.0)),
        ((0.0, 12.0), (0.0, 0.0)),
        // The pillar near the south-east corner, seen by neither robot.
        ((9.0, 2.0), (9.5, 2.0)),
        ((9.5, 2.0), (9.5, 2.5)),
        ((9.5, 2.5), (9.0, 2.5)),
        ((9.0, 2.5), (9.0, 2.0)),
    ];
    let shelf = [
        ((2.0, 2.5), (3.8, 2.5)),
        ((2.0, 2.5), (2.0, 4.0)),
        ((3.0, 1.2), (4.2, 1.2)),
    ];
    for &((ax, ay), (bx, by)) in &shelf {
        walls.push(((ax, ay), (bx, by)));
        walls.push(((12.0 - ax, 12.0 - ay), (12.0 - bx, 12.0 - by)));
    }
    let inside = [0.0, 0.0, 12.0, 12.0];
    // A's frame is the world's; its map covers [-1, 6.5]².
    let a = robot_map(
        &walls,
        [-1.0, -1.0, 5.5, 5.5],
        inside,
        Pose::new(-1.0, -1.0, 0.0),
        0.1,
        75,
        75,
    );
    let ga = Geometry::new(0.1, -1.0, -1.0).unwrap();
    // B's frame: its start pose. Its map covers [-2, 5.5]² of that frame.
    let truth = Pose::new(11.0, 11.0, std::f32::consts::PI);
    let corner = truth.compose(Pose::new(-2.0, -2.0, 0.0));
    let b = robot_map(&walls, [6.5, 6.5, 13.0, 13.0], inside, corner, 0.1, 75, 75);
    let gb = Geometry::new(0.1, -2.0, -2.0).unwrap();
    let va = GridView::from_slice(&a, 75, 75, ga, Clamp::PAPER).unwrap();
    let vb = GridView::from_slice(&b, 75, 75, gb, Clamp::PAPER).unwrap();
    // The two robots' positions at the same moments, each in its own
    // frame: the same start and the same first moves relative to their
    // corners (the worst case).
    let path_a = [(1.0, 1.0), (1.5, 1.0), (2.0, 1.2), (2.6, 1.6)];
    let path_b = [(0.0, 0.0), (0.5, 0.0), (1.0, 0.2), (1.6, 0.6)];
    let identity = Pose::new(0.0, 0.0, 0.0);
    paths_apart(truth, &path_b, identity, &path_a, 0.3).expect("the true frame keeps them apart");
    let decision = estimate(&va, &vb, &Params::default())
        .and_then(|e| paths_apart(e.frame, &path_b, identity, &path_a, 0.3).map(|()| e));
    match decision {
        Err(_) => {}
        Ok(e) => panic!(
            "maps that do not overlap were merged at {:?} (truth {truth:?})",
            e.frame
        ),
    }
    // The look-alike match is what the maps alone give: the walls do
    // match there (so this case is the paths' to refuse, or a refusal of
    // the estimate's own).
    let alone = estimate(&va, &vb, &Params::default());
    println!("the maps alone: {alone:?}");
    if let Ok(e) = alone {
        assert!(
            paths_apart(e.frame, &path_b, identity, &path_a, 0.3).is_err(),
            "{e:?}"
        );
    }
}
