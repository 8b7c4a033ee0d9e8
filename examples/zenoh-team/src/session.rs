//! The handshake and message loop shared by the rolling and unknown-frames
//! modes, over any [`Transport`]: robots say hello (with an optional body)
//! until the leader's start, send updates (each answered by at most one
//! leader message, `Kind::Ack`), report (`Kind::Done`) until the leader's
//! bye. The fixed mode (`leader.rs`, `robot.rs`) has the same handshake
//! written out with its own bookkeeping.

use std::collections::VecDeque;
use std::error::Error;
use std::time::{Duration, Instant};

use crate::clock::{now_ns, process_cpu_ns};
use crate::transport::{Kind, Peer, Transport, open, seal};

/// A robot's end of the session.
pub struct RobotLink<T> {
    /// The robot.
    pub id: u8,
    /// Its transport.
    pub link: T,
    /// The start time the leader sent (`now_ns`).
    pub start: Option<u64>,
    /// Whether the leader said bye.
    pub bye: bool,
    replies: VecDeque<Vec<u8>>,
}

impl<T: Transport> RobotLink<T> {
    /// Robot `id` over `link`.
    pub fn new(id: u8, link: T) -> Self {
        RobotLink {
            id,
            link,
            start: None,
            bye: false,
            replies: VecDeque::new(),
        }
    }

    /// Send a message of `kind`.
    pub fn send(&mut self, kind: Kind, body: &[u8]) -> Result<(), Box<dyn Error>> {
        let m = seal(kind, self.id, body);
        self.link.send(Peer::Leader, &m)
    }

    fn take(&mut self, m: &[u8]) {
        let Some((env, body)) = open(m) else { return };
        match env.kind {
            Kind::Start => {
                let at = body.get(..8).and_then(|b| b.try_into().ok());
                self.start = at.map(u64::from_le_bytes);
            }
            Kind::Ack => self.replies.push_back(body.to_vec()),
            Kind::Bye => self.bye = true,
            _ => {}
        }
    }

    /// Handle everything received so far.
    pub fn pump(&mut self) {
        while let Some((_, m)) = self.link.recv(Duration::ZERO) {
            self.take(&m);
        }
    }

    /// Send `packet` as an update and wait for the leader's answer (an
    /// empty answer: no reply).
    pub fn round_trip(
        &mut self,
        packet: &[u8],
        deadline: Instant,
    ) -> Result<Option<Vec<u8>>, Box<dyn Error>> {
        self.send(Kind::Update, packet)?;
        loop {
            if let Some(r) = self.replies.pop_front() {
                return Ok((!r.is_empty()).then_some(r));
            }
            let now = Instant::now();
            if now > deadline {
                return Err(format!("robot {}: no answer before the timeout", self.id).into());
            }
            if let Some((_, m)) = self
                .link
                .recv((deadline - now).min(Duration::from_millis(50)))
            {
                self.take(&m);
            }
        }
    }
}

/// Say hello (with `hello(k)` as the body) until every robot has the
/// start; then sleep until it. Returns the start.
pub fn wait_start<T: Transport>(
    team: &mut [RobotLink<T>],
    hello: impl Fn(u8) -> Vec<u8>,
    deadline: Instant,
) -> Result<Instant, Box<dyn Error>> {
    let mut last: Option<Instant> = None;
    while team.iter().any(|m| m.start.is_none()) {
        if Instant::now() > deadline {
            return Err("no start from the leader before the timeout".into());
        }
        if last.is_none_or(|t| t.elapsed() > Duration::from_millis(200)) {
            for m in team.iter_mut().filter(|m| m.start.is_none()) {
                let body = hello(m.id);
                m.send(Kind::Hello, &body)?;
            }
            last = Some(Instant::now());
        }
        for m in team.iter_mut() {
            m.pump();
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let start_ns = team.iter().filter_map(|m| m.start).max().unwrap_or(0);
    std::thread::sleep(Duration::from_nanos(start_ns.saturating_sub(now_ns())));
    Ok(Instant::now())
}

/// Send each robot's report until the leader says bye.
pub fn report_until_bye<T: Transport>(
    team: &mut [RobotLink<T>],
    reports: &[serde_json::Value],
    deadline: Instant,
) -> Result<(), Box<dyn Error>> {
    let mut last: Option<Instant> = None;
    while team.iter().any(|m| !m.bye) {
        if Instant::now() > deadline {
            return Err("no bye from the leader before the timeout".into());
        }
        if last.is_none_or(|t| t.elapsed() > Duration::from_millis(500)) {
            for (m, r) in team.iter_mut().zip(reports).filter(|(m, _)| !m.bye) {
                let body = r.to_string();
                m.send(Kind::Done, body.as_bytes())?;
            }
            last = Some(Instant::now());
        }
        for m in team.iter_mut() {
            m.pump();
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Sleep until cycle `c`'s slot of a schedule of `period` from `t0`;
/// returns how late it started.
pub fn pace(t0: Instant, period: Duration, c: u64) -> Duration {
    let due = t0 + period.mul_f64(c.saturating_sub(1) as f64);
    let now = Instant::now();
    if due > now {
        std::thread::sleep(due - now);
        Duration::ZERO
    } else {
        now - due
    }
}

/// What the leader's loop gives its handlers: the robot and the sender's
/// clock.
#[derive(Debug, Clone, Copy)]
pub struct Origin {
    /// The robot.
    pub robot: u8,
    /// The sender's `now_ns` when it sent it.
    pub sent: u64,
}

/// What the leader's loop ends with.
pub struct Served {
    /// Each robot's report, by id.
    pub reports: Vec<serde_json::Value>,
    /// Process CPU time from the start to the last report, ns.
    pub process_cpu_ns: u64,
    /// Messages that were not for this team.
    pub rejected: u64,
}

/// The leader's loop: start the robots once all have said hello, hand every
/// update to `update` (its answer, if any, goes back as `Kind::Ack`), end
/// once every robot has reported, or fail at `timeout`.
pub fn serve<T: Transport>(
    robots: usize,
    link: &mut T,
    timeout: Duration,
    mut update: impl FnMut(Origin, &[u8]) -> Result<Option<Vec<u8>>, Box<dyn Error>>,
) -> Result<Served, Box<dyn Error>> {
    let deadline = Instant::now() + timeout;
    let mut hellos: Vec<Option<Vec<u8>>> = vec![None; robots];
    let mut reports: Vec<Option<serde_json::Value>> = vec![None; robots];
    let mut start: Option<(u64, u64)> = None;
    let mut end_cpu = 0;
    let mut rejected = 0u64;
    while reports.iter().any(Option::is_none) {
        if Instant::now() > deadline {
            let missing = reports.iter().filter(|r| r.is_none()).count();
            return Err(format!("{missing} robots had not reported at the timeout").into());
        }
        let Some((_, m)) = link.recv(Duration::from_millis(50)) else {
            continue;
        };
        let Some((env, body)) = open(&m) else {
            rejected += 1;
            continue;
        };
        let k = usize::from(env.robot);
        if k >= robots {
            rejected += 1;
            continue;
        }
        let r = env.robot;
        match env.kind {
            Kind::Hello => {
                if let Some(h) = hellos.get_mut(k)
                    && h.is_none()
                {
                    *h = Some(body.to_vec());
                }
                if start.is_none() && hellos.iter().all(Option::is_some) {
                    let s = now_ns() + 200_000_000;
                    start = Some((s, process_cpu_ns()));
                    for j in 0..robots {
                        let j = u8::try_from(j)?;
                        link.send(Peer::Robot(j), &seal(Kind::Start, j, &s.to_le_bytes()))?;
                    }
                } else if let Some((s, _)) = start {
                    link.send(Peer::Robot(r), &seal(Kind::Start, r, &s.to_le_bytes()))?;
                }
            }
            Kind::Update => {
                let from = Origin {
                    robot: r,
                    sent: env.sent_ns,
                };
                if let Some(reply) = update(from, body)? {
                    link.send(Peer::Robot(r), &seal(Kind::Ack, r, &reply))?;
                }
            }
            Kind::Done => {
                if reports[k].is_none() {
                    reports[k] = Some(serde_json::from_slice(body)?);
                    if reports.iter().all(Option::is_some) {
                        end_cpu = process_cpu_ns();
                    }
                }
                link.send(Peer::Robot(r), &seal(Kind::Bye, r, &[]))?;
            }
            _ => rejected += 1,
        }
    }
    Ok(Served {
        reports: reports.into_iter().flatten().collect(),
        process_cpu_ns: end_cpu.saturating_sub(start.map_or(0, |s| s.1)),
        rejected,
    })
}
