//! The roaming protocol over a lossy channel: the team map equals one large
//! fixed grid fed every robot's readings.
//!
//! Robots with small windows (8 × 8 cells) wander over a 48 × 48 patch of
//! the global frame, fuse random readings (Eq. 5) into their windows,
//! recenter, and exchange with a leader over a channel that loses,
//! duplicates, delays and reorders packets in both directions, goes down
//! for whole periods, while the leader restarts from its store and robots
//! reboot. At the end the link heals and every robot drains. Then, for
//! every cell, the team map is within `TOL` of a single f32 grid fed every
//! reading in the order they were made, and cells nobody read are unknown.
//!
//! A reboot destroys what the robot had not yet handed over: the cells it
//! read since it was last quiet (nothing pending) are left out of the
//! comparison; every other cell must still match.
//!
//! `TOL`: Eq. 5 in f32 is not associative bit for bit. Readings here are
//! `q ∈ [0.4, 0.6]` and at most 30 per cell, so no cell reaches the clamp
//! bounds (`1.5³⁰ < 10⁶`), where a clamped single grid and Eq. 6 over
//! clamped maps differ by design. Each f32 Eq. 5 step changes the odds by a
//! relative error of a few ulp (`2⁻²⁴ ≈ 6e-8` each); over at most 30 steps
//! on each side that is below `2e-5` relative in the odds, `5e-6` in `p`
//! (`dp = p(1 − p)·dodds/odds ≤ dodds/(4·odds)`). `TOL = 1e-5`.

use std::collections::{HashMap, HashSet};

use cpm::Clamp;
use cpm_leader::frame::{CellIx, Frame};
use cpm_leader::leader::Leader;
use cpm_leader::robot::{RobotConfig, RobotEnd};
use cpm_leader::store::MemStore;
use proptest::prelude::*;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TOL: f32 = 1e-5;
const SIDE: i32 = 48;
const WIN: usize = 8;

#[derive(Debug, Clone, Copy)]
struct Net {
    loss: f64,
    dup: f64,
    max_delay: u32,
    down_rate: f64,
    leader_restarts: f64,
    robot_reboots: f64,
}

struct Msg {
    at: u32,
    to_leader: bool,
    robot: usize,
    bytes: Vec<u8>,
}

struct Outcome {
    worst: f32,
    compared: usize,
    excluded: usize,
    leader_restarts: usize,
    reboots: usize,
    paged_in: u64,
    blocked: u64,
}

fn send<R: Rng>(q: &mut Vec<Msg>, rng: &mut R, net: &Net, now: u32, down: bool, m: Msg) {
    if down || rng.random_bool(net.loss) {
        return;
    }
    let copies = if rng.random_bool(net.dup) { 2 } else { 1 };
    for _ in 0..copies {
        let at = now + rng.random_range(0..=net.max_delay);
        q.push(Msg {
            at,
            to_leader: m.to_leader,
            robot: m.robot,
            bytes: m.bytes.clone(),
        });
    }
}

fn run(seed: u64, robots: usize, steps: u32, net: Net) -> Outcome {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let frame = Frame::new(0.1, 0.0, 0.0).unwrap();
    let clamp = Clamp::PAPER;
    let config = RobotConfig {
        timeout_ms: 40,
        max_records: 12,
        max_want_cells: 24,
    };
    let mut boots = vec![1u32; robots];
    let corner = |rng: &mut ChaCha8Rng| {
        CellIx::new(
            rng.random_range(0..SIDE - WIN as i32),
            rng.random_range(0..SIDE - WIN as i32),
        )
    };
    let mut ends: Vec<RobotEnd<f32, WIN, WIN>> = (0..robots)
        .map(|r| {
            let c = corner(&mut rng);
            RobotEnd::new(r as u8, 1, frame, clamp, c, config).unwrap()
        })
        .collect();
    let mut leader = Leader::open(MemStore::default(), frame, clamp).unwrap();
    let mut reference: HashMap<CellIx, (f32, u32)> = HashMap::new();
    let mut since_quiet: Vec<HashSet<CellIx>> = vec![HashSet::new(); robots];
    let mut excluded: HashSet<CellIx> = HashSet::new();
    let mut queue: Vec<Msg> = Vec::new();
    let (mut leader_restarts, mut reboots) = (0, 0);
    let mut down_until = 0u32;
    // Robots pause now and then (no readings, no moves), so that over a
    // lossy link they get quiet before a reboot.
    let mut idle = vec![false; robots];
    let mut now = 0u32;
    let drain_limit = 20_000;
    for tick in 0..steps + drain_limit {
        now += 10;
        let live = tick < steps;
        if live && now >= down_until && rng.random_bool(net.down_rate) {
            down_until = now + rng.random_range(50..400);
        }
        let down = live && now < down_until;
        if live && rng.random_bool(net.leader_restarts) {
            // Everything in the leader's memory but its store is lost.
            leader = Leader::open(leader.into_store(), frame, clamp).unwrap();
            leader_restarts += 1;
        }
        for r in 0..robots {
            let end = &mut ends[r];
            if live {
                if rng.random_bool(net.robot_reboots) {
                    // Lost with the robot's RAM: what it read since quiet.
                    excluded.extend(since_quiet[r].drain());
                    boots[r] += 1;
                    let c = end.corner();
                    *end = RobotEnd::new(r as u8, boots[r], frame, clamp, c, config).unwrap();
                    reboots += 1;
                }
                if rng.random_bool(0.03) {
                    idle[r] = !idle[r];
                }
                let n = if idle[r] { 0 } else { rng.random_range(0..4) };
                for _ in 0..n {
                    let c = end.corner();
                    let cell = CellIx::new(
                        c.x + rng.random_range(0..WIN as i32),
                        c.y + rng.random_range(0..WIN as i32),
                    );
                    let entry = reference.entry(cell).or_insert((0.5, 0));
                    if entry.1 >= 30 {
                        continue;
                    }
                    let q = rng.random_range(0.4f32..0.6);
                    assert!(end.fuse(cell, q));
                    entry.0 = clamp.fuse(entry.0, q);
                    entry.1 += 1;
                    since_quiet[r].insert(cell);
                }
                if !idle[r] && rng.random_bool(0.3) {
                    let c = end.corner();
                    let nx = (c.x + rng.random_range(-3..=3)).clamp(0, SIDE - WIN as i32);
                    let ny = (c.y + rng.random_range(-3..=3)).clamp(0, SIDE - WIN as i32);
                    end.recenter(CellIx::new(nx, ny));
                }
            }
            for bytes in end.poll(now) {
                let m = Msg {
                    at: 0,
                    to_leader: true,
                    robot: r,
                    bytes,
                };
                send(&mut queue, &mut rng, &net, now, down, m);
            }
            if end.is_quiet() {
                since_quiet[r].clear();
            }
        }
        // Deliver what is due, in a random order.
        let mut due: Vec<Msg> = Vec::new();
        let mut k = 0;
        while k < queue.len() {
            if queue[k].at <= now {
                due.push(queue.swap_remove(k));
            } else {
                k += 1;
            }
        }
        while !due.is_empty() {
            let m = due.swap_remove(rng.random_range(0..due.len()));
            if m.to_leader {
                if let Some(reply) = leader.receive(&m.bytes).unwrap() {
                    let back = Msg {
                        at: 0,
                        to_leader: false,
                        robot: m.robot,
                        bytes: reply,
                    };
                    send(&mut queue, &mut rng, &net, now, down, back);
                }
            } else {
                ends[m.robot].receive(&m.bytes);
            }
        }
        if !live && queue.is_empty() && ends.iter().all(|e| e.is_quiet()) {
            break;
        }
    }
    assert!(
        ends.iter().all(|e| e.is_quiet()),
        "robots did not drain once the link healed"
    );
    let map = leader.map();
    let mut worst = 0f32;
    let mut compared = 0;
    for (cell, (p, _)) in &reference {
        if excluded.contains(cell) {
            continue;
        }
        let got = map.team(*cell);
        let err = (got - p).abs();
        assert!(
            err <= TOL,
            "cell {cell:?}: team {got}, single grid {p} (seed {seed}, {net:?})"
        );
        worst = worst.max(err);
        compared += 1;
    }
    // No evidence where nobody read.
    for x in -8..SIDE + 8 {
        for y in -8..SIDE + 8 {
            let c = CellIx::new(x, y);
            if !reference.contains_key(&c) {
                assert_eq!(map.team(c), 0.5, "{c:?} seed {seed}");
            }
        }
    }
    let stats = ends.iter().map(|e| e.stats());
    let (paged_in, blocked) = stats.fold((0, 0), |(a, b), s| (a + s.paged_in, b + s.blocked));
    Outcome {
        worst,
        compared,
        excluded: excluded.len(),
        leader_restarts,
        reboots,
        paged_in,
        blocked,
    }
}

const PERFECT: Net = Net {
    loss: 0.0,
    dup: 0.0,
    max_delay: 0,
    down_rate: 0.0,
    leader_restarts: 0.0,
    robot_reboots: 0.0,
};

#[test]
fn perfect_link_pages_in_and_matches_a_single_grid() {
    let o = run(1, 3, 600, PERFECT);
    assert_eq!(o.excluded, 0);
    assert!(o.compared > 300, "{}", o.compared);
    assert!(o.paged_in > 1000, "{}", o.paged_in);
    eprintln!(
        "perfect: worst {:e} over {} cells, {} paged in, {} blocked",
        o.worst, o.compared, o.paged_in, o.blocked
    );
}

#[test]
fn link_outages_block_page_ins_and_lose_nothing() {
    let net = Net {
        down_rate: 0.02,
        ..PERFECT
    };
    let o = run(2, 3, 800, net);
    assert!(o.blocked > 0, "the test must exercise blocked cells");
    assert_eq!(o.excluded, 0);
    eprintln!(
        "outages: worst {:e} over {} cells, {} blocked",
        o.worst, o.compared, o.blocked
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Loss, duplicates, delays (so reordering), outages and leader
    /// restarts: every cell matches the single grid.
    #[test]
    fn lossy_channel_and_leader_restarts(
        seed in any::<u64>(),
        robots in 1usize..4,
        loss in 0.0f64..0.4,
        dup in 0.0f64..0.3,
        max_delay in 0u32..400,
        down_rate in 0.0f64..0.02,
        leader_restarts in 0.0f64..0.03,
    ) {
        let net = Net { loss, dup, max_delay, down_rate, leader_restarts, robot_reboots: 0.0 };
        let o = run(seed, robots, 500, net);
        prop_assert_eq!(o.excluded, 0);
        prop_assert!(o.worst <= TOL);
    }

    /// The same with robots rebooting at random moments: the cells a
    /// reboot could not have destroyed match the single grid.
    #[test]
    fn robot_reboots_count_nothing_twice(
        seed in any::<u64>(),
        robots in 1usize..4,
        loss in 0.0f64..0.3,
        dup in 0.0f64..0.3,
        max_delay in 0u32..80,
        leader_restarts in 0.0f64..0.02,
        robot_reboots in 0.001f64..0.005,
    ) {
        let net = Net { loss, dup, max_delay, down_rate: 0.005, leader_restarts, robot_reboots };
        let o = run(seed, robots, 500, net);
        // Checked on every case, whatever a reboot left to compare.
        prop_assert!(o.worst <= TOL);
        // Not vacuous: a case counts towards the 24 only if at least 20
        // cells survived its reboots to be compared (an early reboot of a
        // lone robot can leave fewer; such a case is drawn again, and
        // proptest fails if too many are).
        prop_assume!(o.compared >= 20, "fewer than 20 cells compared");
        let _ = (o.reboots, o.leader_restarts);
    }
}

/// A page-in made before a visit's leave record was applied, delivered late
/// in the next visit, must be refused: fusing it would make the cell whole
/// without the earlier visit's evidence, and the whole value would then
/// replace the archive holding it.
#[test]
fn a_stale_page_in_is_refused() {
    let frame = Frame::new(0.1, 0.0, 0.0).unwrap();
    let clamp = Clamp::PAPER;
    let config = RobotConfig::default();
    let mut robot: RobotEnd<f32, 4, 4> =
        RobotEnd::new(0, 1, frame, clamp, CellIx::new(0, 0), config).unwrap();
    let mut leader = Leader::open(MemStore::default(), frame, clamp).unwrap();
    let cell = CellIx::new(1, 1);
    assert!(robot.fuse(cell, 0.7));
    let mut now = 0;
    // Update 0 (the live value) and a request for the window.
    let sent = robot.poll(now);
    assert_eq!(sent.len(), 2);
    let ack = leader.receive(&sent[0]).unwrap().unwrap();
    let stale = leader.receive(&sent[1]).unwrap().unwrap();
    assert!(robot.receive(&ack));
    // The cell leaves (fresh: the page-in is held back) and comes back.
    robot.recenter(CellIx::new(10, 0));
    now += 1;
    for p in robot.poll(now) {
        if let Some(r) = leader.receive(&p).unwrap() {
            robot.receive(&r);
        }
    }
    robot.recenter(CellIx::new(0, 0));
    assert_eq!(robot.value(cell), Some(0.5));
    assert!(robot.fuse(cell, 0.6));
    // The stale page-in (stamped with update 0) arrives now.
    assert!(
        !robot.receive(&stale),
        "a page-in older than a leave was taken"
    );
    // Drain over a perfect link.
    for _ in 0..100 {
        now += 200;
        for p in robot.poll(now) {
            if let Some(r) = leader.receive(&p).unwrap() {
                robot.receive(&r);
            }
        }
    }
    assert!(robot.is_quiet());
    let want = clamp.fuse(0.7, 0.6);
    assert!((leader.map().team(cell) - want).abs() <= TOL);
    // The robot's own map has both visits back: it was paged in.
    assert!((robot.value(cell).unwrap() - want).abs() <= TOL);
}
