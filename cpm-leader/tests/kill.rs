//! The leader killed with `kill -9` at random moments: a `cpm-leader`
//! child process on a `redb` file is killed while it reads, applies or
//! commits, started again on the same file, and the robots carry on through
//! the protocol (retransmitting what was not acknowledged). The team map at
//! the end equals that of a run whose leader was never killed, and both
//! equal a single grid fed every reading, within the protocol's tolerance
//! (see `tests/roam.rs`).

use std::collections::HashMap;
use std::io::{Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

use cpm::Clamp;
use cpm_leader::frame::{CellIx, Frame};
use cpm_leader::leader::Leader;
use cpm_leader::robot::{RobotConfig, RobotEnd};
use cpm_leader::store::{MemStore, RedbStore};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TOL: f32 = 1e-5;
const ROBOTS: usize = 3;
const WIN: usize = 16;
const STEPS: u32 = 60;

struct Process {
    child: Child,
    stdin: ChildStdin,
    stdout: ChildStdout,
}

fn spawn(db: &std::path::Path) -> Process {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cpm-leader"))
        .arg("--db")
        .arg(db)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdin = child.stdin.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    Process {
        child,
        stdin,
        stdout,
    }
}

/// Send one packet, return the reply (None if the process died).
fn exchange(p: &mut Process, bytes: &[u8], kill_after_us: Option<u64>) -> Option<Vec<u8>> {
    let mut frame = (bytes.len() as u32).to_le_bytes().to_vec();
    frame.extend_from_slice(bytes);
    p.stdin.write_all(&frame).ok()?;
    p.stdin.flush().ok()?;
    if let Some(us) = kill_after_us {
        std::thread::sleep(Duration::from_micros(us));
        // SIGKILL on Unix: no chance to finish a commit.
        p.child.kill().ok();
        p.child.wait().ok();
        return None;
    }
    let mut len = [0u8; 4];
    p.stdout.read_exact(&mut len).ok()?;
    let mut reply = vec![0u8; u32::from_le_bytes(len) as usize];
    p.stdout.read_exact(&mut reply).ok()?;
    (!reply.is_empty()).then_some(reply)
}

/// The robots' work: readings and moves from their own seed, whatever the
/// leader does. `leader` answers one packet.
fn run(mut leader: impl FnMut(&[u8]) -> Option<Vec<u8>>) -> HashMap<CellIx, f32> {
    let frame = Frame::new(0.1, 0.0, 0.0).unwrap();
    let clamp = Clamp::PAPER;
    let config = RobotConfig {
        timeout_ms: 30,
        max_records: 48,
        max_want_cells: 128,
    };
    let mut work = ChaCha8Rng::seed_from_u64(7);
    let mut robots: Vec<RobotEnd<f32, WIN, WIN>> = (0..ROBOTS)
        .map(|r| {
            let c = CellIx::new(20 * r as i32, 0);
            RobotEnd::new(r as u8, 1, frame, clamp, c, config).unwrap()
        })
        .collect();
    let mut reference: HashMap<CellIx, (f32, u32)> = HashMap::new();
    let mut now = 0u32;
    for step in 0..STEPS + 2000 {
        now += 10;
        for r in robots.iter_mut() {
            if step < STEPS {
                for _ in 0..6 {
                    let c = r.corner();
                    let cell = CellIx::new(
                        c.x + work.random_range(0..WIN as i32),
                        c.y + work.random_range(0..WIN as i32),
                    );
                    let q = work.random_range(0.4f32..0.6);
                    let e = reference.entry(cell).or_insert((0.5, 0));
                    if e.1 < 30 {
                        r.fuse(cell, q);
                        e.0 = clamp.fuse(e.0, q);
                        e.1 += 1;
                    }
                }
                if work.random_bool(0.2) {
                    let c = r.corner();
                    r.recenter(CellIx::new(
                        (c.x + work.random_range(-4..=4)).clamp(-40, 80),
                        (c.y + work.random_range(-4..=4)).clamp(-40, 40),
                    ));
                }
            }
            for p in r.poll(now) {
                if let Some(reply) = leader(&p) {
                    r.receive(&reply);
                }
            }
        }
        if step >= STEPS && robots.iter().all(|r| r.is_quiet()) {
            break;
        }
    }
    assert!(robots.iter().all(|r| r.is_quiet()), "robots did not drain");
    reference.into_iter().map(|(c, (p, _))| (c, p)).collect()
}

#[test]
fn leader_killed_at_random_moments_ends_with_the_same_team_map() {
    let frame = Frame::new(0.1, 0.0, 0.0).unwrap();
    let clamp = Clamp::PAPER;

    // A leader that is never killed, in memory.
    let mut calm = Leader::open(MemStore::default(), frame, clamp).unwrap();
    let t0 = std::time::Instant::now();
    let reference = run(|p| calm.receive(p).unwrap());
    let calm_time = t0.elapsed();

    // The leader process, killed at random.
    // A RAM disk where there is one: the test is about kill points, not
    // about the disk's flush time (a commit is an fsync).
    let shm = std::path::Path::new("/dev/shm");
    let dir = if shm.is_dir() {
        tempfile::tempdir_in(shm).unwrap()
    } else {
        tempfile::tempdir().unwrap()
    };
    let db = dir.path().join("leader.redb");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut process = spawn(&db);
    let mut kills = 0;
    let mut packets = 0;
    let reference2 = run(|p| {
        packets += 1;
        let kill = kills < 8 && rng.random_bool(0.05);
        let us = rng.random_range(0..3000);
        let reply = exchange(&mut process, p, kill.then_some(us));
        if kill || reply.is_none() && process.child.try_wait().ok().flatten().is_some() {
            if kill {
                kills += 1;
            }
            process = spawn(&db);
        }
        reply
    });
    drop(process.stdin);
    process.child.wait().unwrap();
    assert_eq!(
        reference, reference2,
        "the robots' work differs between runs"
    );
    assert!(kills >= 3, "only {kills} kills in {packets} packets");

    let killed = Leader::open(RedbStore::open(&db).unwrap(), frame, clamp).unwrap();
    let (a, b) = (calm.map(), killed.map());
    let mut worst = 0f32;
    for (cell, p) in &reference {
        let (x, y) = (a.team(*cell), b.team(*cell));
        assert!((x - y).abs() <= TOL, "{cell:?}: calm {x}, killed {y}");
        assert!(
            (y - p).abs() <= TOL,
            "{cell:?}: killed {y}, single grid {p}"
        );
        worst = worst.max((x - y).abs()).max((y - p).abs());
    }
    assert_eq!(a.tiles(), b.tiles());
    eprintln!(
        "{kills} kills in {packets} packets; {} cells, worst difference {worst:e}; calm run {calm_time:?}, killed run {:?}",
        reference.len(),
        t0.elapsed() - calm_time
    );
}
