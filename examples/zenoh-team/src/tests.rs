//! The robot and leader code over an in-memory [`Transport`] instead of
//! Zenoh: the seam another link plugs into, and the resend path that a
//! reliable link never takes.

use std::error::Error;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Duration;

use crate::clock::now_ns;
use crate::team::{Arena, Plan, RobotReport, in_process, map_hash};
use crate::transport::{Kind, Peer, Transport};
use crate::{leader, robot};

/// Where a peer's messages go, with the time they were sent.
type Inbox = Sender<(u64, Vec<u8>)>;

/// One end of an in-memory network that drops every `drop_every`-th update
/// or ack it sends (0: none).
struct Memory {
    to: Vec<(Peer, Inbox)>,
    rx: Receiver<(u64, Vec<u8>)>,
    drop_every: u64,
    sent: u64,
    dropped: u64,
}

impl Transport for Memory {
    fn send(&mut self, to: Peer, message: &[u8]) -> Result<(), Box<dyn Error>> {
        let lossy = [Kind::Update as u8, Kind::Ack as u8].contains(&message[0]);
        if lossy {
            self.sent += 1;
            if self.drop_every > 0 && self.sent.is_multiple_of(self.drop_every) {
                self.dropped += 1;
                return Ok(());
            }
        }
        let (_, tx) = self
            .to
            .iter()
            .find(|(p, _)| *p == to)
            .ok_or("no such peer")?;
        // A peer that has left drops the message, as a network would.
        let _ = tx.send((now_ns(), message.to_vec()));
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Option<(u64, Vec<u8>)> {
        if timeout.is_zero() {
            self.rx.try_recv().ok()
        } else {
            self.rx.recv_timeout(timeout).ok()
        }
    }
}

/// A leader end and one end per robot.
fn network(robots: usize, drop_every: u64) -> (Memory, Vec<Memory>) {
    let (to_leader, leader_rx) = channel();
    let mut leader = Memory {
        to: Vec::new(),
        rx: leader_rx,
        drop_every,
        sent: 0,
        dropped: 0,
    };
    let mut ends = Vec::new();
    for k in 0..robots {
        let (tx, rx) = channel();
        leader.to.push((Peer::Robot(k as u8), tx));
        ends.push(Memory {
            to: vec![(Peer::Leader, to_leader.clone())],
            rx,
            drop_every,
            sent: 0,
            dropped: 0,
        });
    }
    (leader, ends)
}

/// Three robots, 20 simulated seconds at 1000× speed-up, small packets;
/// returns the leader's team map and the robots' reports.
fn team_over(drop_every: u64) -> (Plan, Vec<f32>, Vec<RobotReport>, Vec<Vec<f32>>) {
    let plan = Plan {
        robots: 3,
        seed: 7,
        cycles: 100,
        exchange_cycles: 10,
        packet: 256,
        stagger: drop_every % 2 == 1,
    };
    let (mut lead, ends) = network(plan.robots, drop_every);
    let robots = std::thread::spawn(move || {
        let mut ends: Vec<Option<Memory>> = ends.into_iter().map(Some).collect();
        let ids: Vec<u8> = (0..3).collect();
        robot::run(
            &ids,
            &plan,
            1000.0,
            Duration::from_secs(60),
            Duration::from_millis(30),
            |k| {
                ends[usize::from(k)]
                    .take()
                    .ok_or_else(|| "opened twice".into())
            },
        )
        .map_err(|e| e.to_string())
    });
    let leader::Outcome {
        report,
        team,
        slots,
    } = leader::run(&plan, &mut lead, Duration::from_secs(60)).unwrap();
    robots.join().unwrap().unwrap();
    let reports = report["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| RobotReport::from_json(r).unwrap())
        .collect();
    (plan, team, reports, slots)
}

#[test]
fn a_reliable_link_gives_the_single_process_team_map_bit_for_bit() {
    let (plan, team, reports, _) = team_over(0);
    let arena = Arena::paper().unwrap();
    let (reference, mappers) = in_process(&arena, &plan).unwrap();
    assert!(
        team.iter()
            .zip(&reference)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    for (r, m) in reports.iter().zip(&mappers) {
        assert_eq!(r.map_hash, map_hash(&m.map));
        assert_eq!((r.acks, r.resends), (r.packets, 0));
        assert!(r.acked_is_map && r.packets > 10);
    }
}

#[test]
fn lost_updates_and_acks_are_resent_until_the_team_map_is_exact() {
    let arena = Arena::paper().unwrap();
    // Every 2nd, 3rd, 4th or 7th update and ack is lost.
    for drop_every in [2, 3, 4, 7] {
        let (plan, team, reports, slots) = team_over(drop_every);
        let (reference, mappers) = in_process(&arena, &plan).unwrap();
        // The leader's slot of every robot is that robot's map, and the
        // team map is the single-process one.
        for (m, slot) in mappers.iter().zip(&slots) {
            assert!(
                m.map
                    .iter()
                    .zip(slot)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
        assert!(
            team.iter()
                .zip(&reference)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert!(reports.iter().all(|r| r.acked_is_map));
        // The resend path ran: packets were given up and their cells resent.
        assert!(reports.iter().all(|r| r.resends > 0 && r.acks < r.packets));
    }
}

/// Robots on an in-memory link: `n` ends of a lossless network, opened once
/// each.
fn opener(ends: Vec<Memory>) -> impl FnMut(u8) -> Result<Memory, Box<dyn Error>> {
    let mut ends: Vec<Option<Memory>> = ends.into_iter().map(Some).collect();
    move |k| {
        ends.get_mut(usize::from(k))
            .and_then(Option::take)
            .ok_or_else(|| "opened twice".into())
    }
}

#[test]
fn rolling_robots_over_a_link_give_the_in_process_team_map_bit_for_bit() {
    use crate::rolling::{Floor, in_process, net, team_cells};
    // Three roaming robots, 60 simulated seconds at 1000× speed-up.
    let plan = Plan {
        robots: 3,
        seed: 3,
        cycles: 300,
        exchange_cycles: 10,
        packet: 1024,
        stagger: false,
    };
    let (mut lead, ends) = network(plan.robots, 0);
    let robots = std::thread::spawn(move || {
        let ids: Vec<u8> = (0..3).collect();
        net::roam(&ids, &plan, 1000.0, Duration::from_secs(120), opener(ends))
            .map_err(|e| e.to_string())
    });
    let outcome = net::lead(&plan, &mut lead, Duration::from_secs(120)).unwrap();
    robots.join().unwrap().unwrap();
    let floor = Floor::new().unwrap();
    let (leader, team) = in_process(&floor, &plan).unwrap();
    let reference = team_cells(&floor, &leader).unwrap();
    assert_eq!(outcome.team.len(), reference.len());
    let differ = outcome
        .team
        .iter()
        .zip(&reference)
        .filter(|(a, b)| a.to_bits() != b.to_bits())
        .count();
    assert_eq!(differ, 0, "cells differing from the in-process run");
    // The run went through the protocol: cells left the windows, were
    // paged back in, and the team map knows a good part of the floor.
    let known = reference.iter().filter(|&&p| p != 0.5).count();
    assert!(known > 10_000, "{known} cells known");
    for (r, m) in outcome.report["robots"]
        .as_array()
        .unwrap()
        .iter()
        .zip(&team)
    {
        let s = m.stats();
        assert!(s.leaves > 0 && s.paged_in > 0, "{s:?}");
        assert_eq!(r["bytes"].as_u64(), Some(s.bytes));
        assert_eq!(r["leaves"].as_u64(), Some(s.leaves));
        assert_eq!(r["quiet"].as_bool(), Some(true));
    }
}

#[test]
fn a_leader_over_a_link_places_robots_in_unknown_frames_as_the_in_process_one() {
    use crate::frames::{cells_of, config, net};
    use cpm_tools::sim::frames::{FramedTeam, Placement};
    use cpm_tools::sim::world::World;
    // The paper's five robots wandering for 80 s, each in its own frame.
    let plan = Plan {
        robots: 5,
        seed: 1,
        cycles: 400,
        exchange_cycles: 10,
        packet: 1024,
        stagger: false,
    };
    let (mut lead, ends) = network(plan.robots, 0);
    let robots = std::thread::spawn(move || {
        let ids: Vec<u8> = (0..5).collect();
        net::map(
            &ids,
            &plan,
            true,
            1000.0,
            Duration::from_secs(120),
            opener(ends),
        )
        .map_err(|e| e.to_string())
    });
    let outcome = net::lead(&plan, 10.0, &mut lead, Duration::from_secs(120)).unwrap();
    robots.join().unwrap().unwrap();
    let mut team = FramedTeam::new(config(&plan, true, 10.0), World::paper_arena()).unwrap();
    team.run_until(80.0).unwrap();
    let reference = cells_of(&team.team_map().unwrap());
    assert_eq!(outcome.team.len(), reference.len());
    assert!(
        outcome
            .team
            .iter()
            .zip(&reference)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    let seats = outcome.report["seats"].as_array().unwrap();
    for (m, s) in team.members().iter().zip(seats) {
        let kind = match m.placement {
            Placement::Reference => "reference",
            Placement::Apart(_) => "apart",
            Placement::Candidate { .. } => "candidate",
            Placement::Placed { .. } => "placed",
        };
        assert_eq!(s["placement"]["kind"].as_str(), Some(kind));
        assert_eq!(s["attempts"].as_u64(), Some(m.attempts as u64));
        if let Placement::Apart(r) = m.placement {
            assert_eq!(
                s["placement"]["why"].as_str(),
                Some(
                    r.map_or("not tried".to_string(), |r| r.to_string())
                        .as_str()
                )
            );
        }
        assert_eq!(
            s["placement"]["at"].as_f64(),
            match m.placement {
                Placement::Candidate { at, .. } | Placement::Placed { at, .. } =>
                    Some(f64::from(at)),
                _ => None,
            }
        );
        // The leader's copy of the robot's path (its start and 41
        // exchanges), which its collision check reads.
        assert_eq!(m.path.len(), 42);
        assert!(crate::frames::run::same_path(&s["path"], &m.path));
    }
    // The leader's collision check decides here: robot 2's last estimate
    // puts its start on robot 1's (without the check it is placed, wrongly,
    // at 70 s), so a leader that skipped it would differ above.
    assert!(team.members().iter().any(|m| matches!(
        m.placement,
        Placement::Apart(Some(cpm_tools::align::Refusal::Collision { .. }))
    )));
    // Every robot but the first was tried at every attempt it was not
    // placed by (8 align rounds and the last exchange's).
    assert!(team.members().iter().skip(1).all(|m| m.attempts > 0));
}
