//! The controller and the plant as two processes: a scenario's simulated plant answering over
//! UDP on loopback ([`serve`], `supertwist serve-plant`), and a joint's controller running the
//! sampled loop against it or a rig bridge that speaks [`protocol`] ([`control`],
//! `supertwist control`), in lock-step (each sample waits for its answer: the numbers of
//! `supertwist run`) or timed (absolute deadlines every `Ts`, with lateness statistics).
//!
//! Loopback only: neither end binds or sends to any other address.

pub mod protocol;
mod timed;

pub use protocol::{Answer, AnswerStatus, Refused, Request, RequestKind};
pub use timed::{Lateness, Timing, go_realtime};

use crate::error::LabError;
use crate::run::build::Job;
use crate::run::shared::SharedPlant;
use crate::run::{Recorder, RunResult};
use crate::scenario::Scenario;
use serde::Serialize;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};
use supertwist_sim::core::{Measured, Sample};
use supertwist_sim::{
    Actuator, DIVERGENCE_LIMIT, LiveCoupledPlant, LivePlant, Observer, Outcome, Record, Setup, Stop,
};

/// A usage error of the rig (exit status 2), naming what.
fn refused(what: &str, message: impl Into<String>) -> LabError {
    LabError::Invalid {
        origin: what.to_string(),
        path: String::new(),
        message: message.into(),
    }
}

/// `addr`, if it is a loopback address.
pub fn loopback(addr: SocketAddr, what: &str) -> Result<SocketAddr, LabError> {
    if addr.ip().is_loopback() {
        Ok(addr)
    } else {
        Err(refused(
            what,
            format!(
                "{addr} is not a loopback address: only 127.0.0.1 or ::1 (this machine) is ever a target"
            ),
        ))
    }
}

/// The plant a server answers for.
#[derive(Debug)]
enum Plants {
    /// Joints with plants of their own: each stepped on its own.
    Joints(Vec<(Setup, Box<LivePlant>)>),
    /// One plant of every joint: stepped when every joint's torque of a sample is in.
    Shared {
        start: Box<LiveCoupledPlant<SharedPlant>>,
        plant: Box<LiveCoupledPlant<SharedPlant>>,
        pending: Vec<Option<f64>>,
    },
}

/// A session of one joint: who drives it, and the last answer sent (for duplicates).
#[derive(Clone, Debug, Default)]
struct Session {
    id: Option<u32>,
    peer: Option<SocketAddr>,
    /// The request `seq` whose step the cached answer answers, and the answer.
    last: Option<(u64, Answer)>,
}

/// What a server counted.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ServerStats {
    /// Datagrams received.
    pub datagrams: u64,
    /// Sessions begun (hellos that started or restarted a joint).
    pub sessions: u64,
    /// Steps applied.
    pub steps: u64,
    /// Repeated requests answered again from the cache, not applied again.
    pub duplicates: u64,
    /// Requests of a sample already past or not yet due: dropped.
    pub stale: u64,
    /// Datagrams whose checksum failed: dropped.
    pub corrupt: u64,
    /// Requests of another protocol version: answered `OtherVersion`, never applied.
    pub other_version: u64,
    /// Requests for a joint the plant does not have, or with a field out of its range:
    /// answered `NoJoint` or `Malformed`, never applied.
    pub refused: u64,
    /// Datagrams of no supertwist protocol: dropped.
    pub foreign: u64,
    /// Requests of another session than the joint's, or of none it knows: answered busy
    /// or unknown.
    pub busy: u64,
}

/// A scenario's plant being served.
#[derive(Debug)]
pub struct Served {
    plants: Plants,
    sessions: Vec<Session>,
    ts: f64,
    /// What it counted.
    pub stats: ServerStats,
}

impl Served {
    /// The plants of `scenario`: each joint's (the true plant with its integrator,
    /// disturbance and sensor), or its one `[plant]` of every joint.
    pub fn new(scenario: &Scenario, origin: &str) -> Result<Served, LabError> {
        let jobs = crate::build(scenario, origin, 0, &[])?;
        let joints = scenario.joints.len();
        let first_of = |j: usize| -> &Job {
            jobs.iter()
                .find(|x| x.joint == j)
                .expect("every joint has a controller")
        };
        let ts = jobs[0].setup().ts;
        let plants = match first_of(1).shared() {
            Some(shared) => {
                let plant = LiveCoupledPlant::start(shared.run().clone())
                    .map_err(|e| refused(origin, e.to_string()))?;
                Plants::Shared {
                    start: Box::new(plant.clone()),
                    plant: Box::new(plant),
                    pending: vec![None; joints],
                }
            }
            None => Plants::Joints(
                (1..=joints)
                    .map(|j| {
                        let setup = first_of(j).setup().clone();
                        let plant = LivePlant::start(setup.clone())
                            .map_err(|e| refused(origin, e.to_string()))?;
                        Ok((setup, Box::new(plant)))
                    })
                    .collect::<Result<_, LabError>>()?,
            ),
        };
        Ok(Served {
            plants,
            sessions: vec![Session::default(); joints],
            ts,
            stats: ServerStats::default(),
        })
    }

    /// How many joints it serves.
    pub fn joints(&self) -> usize {
        self.sessions.len()
    }

    /// Joint `j`'s (0-based) answer at its current sample.
    fn answer(&self, j: usize, status: AnswerStatus) -> Answer {
        let (k, x, y, d) = match &self.plants {
            Plants::Joints(p) => {
                let p = &p[j].1;
                (p.sample(), p.outputs(), p.measured(), p.disturbance())
            }
            Plants::Shared { plant, .. } => (
                plant.sample(),
                plant.outputs(j),
                plant.measured(j),
                plant.disturbance(j),
            ),
        };
        Answer {
            status,
            joint: j as u16 + 1,
            session: self.sessions[j].id.unwrap_or(0),
            seq: k as u64,
            t: k as f64 * self.ts,
            measured: [y.theta, y.theta_dot, y.phi],
            state: x,
            disturbance: d,
        }
    }

    fn current(&self, j: usize) -> usize {
        match &self.plants {
            Plants::Joints(p) => p[j].1.sample(),
            Plants::Shared { plant, .. } => plant.sample(),
        }
    }

    /// Handles one datagram from `from`: what to send, and to whom.
    pub fn handle(&mut self, datagram: &[u8], from: SocketAddr) -> Vec<(SocketAddr, Answer)> {
        self.stats.datagrams += 1;
        let q = match Request::decode(datagram) {
            Ok(q) => q,
            Err(Refused::Corrupt) => {
                self.stats.corrupt += 1;
                return vec![];
            }
            Err(Refused::Version(_)) => {
                // Answered in this version, so that the peer can name both.
                self.stats.other_version += 1;
                return vec![(from, refusal(AnswerStatus::OtherVersion, 0, 0))];
            }
            Err(Refused::Malformed { joint, session }) => {
                self.stats.refused += 1;
                return vec![(from, refusal(AnswerStatus::Malformed, joint, session))];
            }
            Err(Refused::Foreign) => {
                self.stats.foreign += 1;
                return vec![];
            }
        };
        let j = q.joint as usize;
        if j == 0 || j > self.joints() {
            self.stats.refused += 1;
            return vec![(from, refusal(AnswerStatus::NoJoint, q.joint, q.session))];
        }
        // A request names its sample and that sample's time: a hello sample 0 at t = 0, a
        // step `seq` at `seq Ts` (within a millionth of a period, for a bridge that sums
        // its periods), with a finite torque.
        let due = q.seq as f64 * self.ts;
        let timely = (q.t - due).abs() <= 1e-6 * self.ts;
        let whole = match q.kind {
            RequestKind::Hello => q.seq == 0 && q.t == 0.0,
            RequestKind::Step => timely && q.torque.is_finite(),
        };
        if !whole {
            self.stats.refused += 1;
            return vec![(from, refusal(AnswerStatus::Malformed, q.joint, q.session))];
        }
        let j = j - 1;
        match q.kind {
            RequestKind::Hello => self.hello(j, q, from),
            RequestKind::Step => self.step(j, q, from),
        }
    }

    fn hello(&mut self, j: usize, q: Request, from: SocketAddr) -> Vec<(SocketAddr, Answer)> {
        if self.sessions[j].id == Some(q.session) && self.current(j) == 0 {
            // A hello repeated (its answer lost): the same answer again.
            self.stats.duplicates += 1;
            return vec![(from, self.answer(j, AnswerStatus::Ok))];
        }
        self.stats.sessions += 1;
        match &mut self.plants {
            Plants::Joints(p) => {
                let (setup, plant) = &mut p[j];
                **plant = LivePlant::start(setup.clone()).expect("it started before");
            }
            Plants::Shared {
                start,
                plant,
                pending,
            } => {
                if plant.sample() > 0 {
                    // A new run: the plant starts again, and every joint's session with it.
                    **plant = (**start).clone();
                    pending.fill(None);
                    for s in &mut self.sessions {
                        *s = Session::default();
                    }
                }
            }
        }
        self.sessions[j] = Session {
            id: Some(q.session),
            peer: Some(from),
            last: None,
        };
        vec![(from, self.answer(j, AnswerStatus::Ok))]
    }

    fn step(&mut self, j: usize, q: Request, from: SocketAddr) -> Vec<(SocketAddr, Answer)> {
        if self.sessions[j].id != Some(q.session) {
            self.stats.busy += 1;
            let status = if self.sessions[j].id.is_none() {
                AnswerStatus::Unknown
            } else {
                AnswerStatus::Busy
            };
            let mut a = self.answer(j, status);
            a.session = q.session;
            return vec![(from, a)];
        }
        self.sessions[j].peer = Some(from);
        let k = self.current(j) as u64;
        if let Some((seq, a)) = self.sessions[j].last
            && seq == q.seq
        {
            self.stats.duplicates += 1;
            return vec![(from, a)];
        }
        if q.seq != k {
            self.stats.stale += 1;
            return vec![];
        }
        match &mut self.plants {
            Plants::Joints(p) => {
                self.stats.steps += 1;
                let status = status_of(p[j].1.step(q.torque));
                let a = self.answer(j, status);
                self.sessions[j].last = Some((q.seq, a));
                vec![(from, a)]
            }
            Plants::Shared { plant, pending, .. } => {
                pending[j] = Some(q.torque);
                if pending.iter().any(Option::is_none) {
                    return vec![];
                }
                let u: Vec<f64> = pending.iter().map(|u| u.expect("all in")).collect();
                pending.fill(None);
                self.stats.steps += 1;
                let status = status_of(plant.step(&u));
                (0..self.joints())
                    .filter_map(|i| {
                        let a = self.answer(i, status);
                        self.sessions[i].last = Some((q.seq, a));
                        self.sessions[i].peer.map(|peer| (peer, a))
                    })
                    .collect()
            }
        }
    }
}

/// An answer that refuses a request: its status, the request's joint and session, no
/// measurement.
fn refusal(status: AnswerStatus, joint: u16, session: u32) -> Answer {
    Answer {
        status,
        joint,
        session,
        seq: 0,
        t: 0.0,
        measured: [0.0; 3],
        state: [0.0; 4],
        disturbance: 0.0,
    }
}

fn status_of(step: Result<(), Stop>) -> AnswerStatus {
    match step {
        Ok(()) => AnswerStatus::Ok,
        Err(Stop::Diverged(_)) => AnswerStatus::Diverged,
        Err(Stop::Finished) => AnswerStatus::Finished,
    }
}

/// Binds `addr` (loopback only) for a plant server; a port already in use is said so.
pub fn bind(addr: SocketAddr) -> Result<UdpSocket, LabError> {
    let addr = loopback(addr, "--bind")?;
    UdpSocket::bind(addr).map_err(|e| {
        let why = if e.kind() == std::io::ErrorKind::AddrInUse {
            "the port is already in use (another server?): choose another with --port".to_string()
        } else {
            e.to_string()
        };
        refused("--bind", format!("{addr}: {why}"))
    })
}

/// Serves `plant` on `socket` until `stop()` says so (checked every 100 ms, and whenever a
/// signal interrupts the wait: a stop signal ends the loop cleanly, whatever it interrupted).
pub fn serve(
    plant: &mut Served,
    socket: &UdpSocket,
    stop: &dyn Fn() -> bool,
) -> std::io::Result<()> {
    use std::io::ErrorKind::{Interrupted, TimedOut, WouldBlock};
    socket.set_read_timeout(Some(Duration::from_millis(100)))?;
    let mut buf = [0u8; 1500];
    while !stop() {
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e) if matches!(e.kind(), WouldBlock | TimedOut | Interrupted) => continue,
            Err(e) => return Err(e),
        };
        if !from.ip().is_loopback() {
            plant.stats.foreign += 1;
            continue;
        }
        for (to, answer) in plant.handle(&buf[..n], from) {
            let bytes = answer.encode();
            while let Err(e) = socket.send_to(&bytes, to) {
                if e.kind() != Interrupted {
                    return Err(e);
                }
            }
        }
    }
    Ok(())
}

/// How `control` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Each sample waits for its answer.
    LockStep,
    /// Absolute deadlines every `Ts`; with `realtime`, under `SCHED_FIFO`.
    Timed {
        /// Ask for real-time scheduling.
        realtime: bool,
    },
}

/// How `control` reaches its plant.
#[derive(Clone, Copy, Debug)]
pub struct ControlOptions {
    /// The plant's address (loopback).
    pub plant: SocketAddr,
    /// Lock-step or timed.
    pub mode: Mode,
    /// How long one try waits for an answer (lock-step).
    pub timeout: Duration,
    /// Tries per sample before the plant is declared gone (lock-step).
    pub tries: u32,
}

/// What the link did.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LinkStats {
    /// Requests sent, retries included.
    pub sent: u64,
    /// Requests sent again after no answer came in time.
    pub retries: u64,
    /// Answers of another sample or session: dropped.
    pub stale: u64,
    /// Answers whose checksum failed: dropped.
    pub corrupt: u64,
    /// Datagrams of no supertwist protocol or another version: dropped.
    pub foreign: u64,
}

/// The result of a controller run against a plant.
#[derive(Debug)]
pub struct Controlled {
    /// The run, as `supertwist run` reports one (up to where it stopped).
    pub result: RunResult,
    /// Why it stopped before its end, if it did: the result is then partial.
    pub stopped: Option<String>,
    /// What the link did.
    pub link: LinkStats,
    /// In timed mode, the deadlines' lateness.
    pub timing: Option<Timing>,
}

/// The link to the plant: a socket connected to it, and the session.
struct Link {
    socket: UdpSocket,
    session: u32,
    joint: u16,
    stats: LinkStats,
    plant: SocketAddr,
}

impl Link {
    fn open(plant: SocketAddr, joint: usize) -> Result<Link, LabError> {
        let plant = loopback(plant, "--plant")?;
        let local: SocketAddr = if plant.is_ipv4() {
            "127.0.0.1:0".parse().expect("an address")
        } else {
            "[::1]:0".parse().expect("an address")
        };
        let socket = UdpSocket::bind(local).map_err(|e| refused("--plant", e.to_string()))?;
        socket
            .connect(plant)
            .map_err(|e| refused("--plant", e.to_string()))?;
        // Waits are `readable`'s; a read never blocks.
        #[cfg(target_os = "linux")]
        socket
            .set_nonblocking(true)
            .map_err(|e| refused("--plant", e.to_string()))?;
        // A session number of this run: the clock's nanoseconds and the process.
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let session = nanos ^ std::process::id().rotate_left(16) ^ 0x5357_0001;
        Ok(Link {
            socket,
            session,
            joint: joint as u16,
            stats: LinkStats::default(),
            plant,
        })
    }

    fn request(&self, kind: RequestKind, seq: u64, t: f64, torque: f64) -> Request {
        Request {
            kind,
            joint: self.joint,
            session: self.session,
            seq,
            t,
            torque,
        }
    }

    fn send(&mut self, q: &Request) -> Result<(), String> {
        self.stats.sent += 1;
        match self.socket.send(&q.encode()) {
            Ok(_) => Ok(()),
            // Loopback with nothing bound: the kernel says so; the plant is not there.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(format!("sending to {}: {e}", self.plant)),
        }
    }

    /// The answer of sample `seq` of this session, if one comes before `until`.
    fn receive(&mut self, seq: u64, until: Instant) -> Result<Option<Answer>, String> {
        let mut buf = [0u8; 1500];
        loop {
            let now = Instant::now();
            if now >= until {
                return Ok(None);
            }
            if !readable(&self.socket, until - now).map_err(|e| e.to_string())? {
                continue;
            }
            let n = match self.socket.recv(&mut buf) {
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::ConnectionRefused
                    ) =>
                {
                    if e.kind() == std::io::ErrorKind::ConnectionRefused {
                        // Nothing listens there (yet, or any more): the try's time runs on.
                        std::thread::sleep(Duration::from_millis(1).min(until - now));
                    }
                    continue;
                }
                Err(e) => return Err(format!("receiving from {}: {e}", self.plant)),
            };
            match Answer::decode(&buf[..n]) {
                Ok(a) if a.session == self.session && a.joint == self.joint => {
                    if a.status == AnswerStatus::Busy {
                        return Err(format!(
                            "the plant at {} is driven by another session on joint {}",
                            self.plant, self.joint
                        ));
                    }
                    if a.status == AnswerStatus::Unknown {
                        return Err(format!(
                            "the plant at {} no longer knows this run (restarted mid-run?) at sample {seq}",
                            self.plant
                        ));
                    }
                    if a.status == AnswerStatus::NoJoint {
                        return Err(format!(
                            "the plant at {} has no joint {}: choose another --joint",
                            self.plant, self.joint
                        ));
                    }
                    if matches!(
                        a.status,
                        AnswerStatus::Malformed | AnswerStatus::OtherVersion
                    ) {
                        return Err(format!(
                            "the plant at {} refused the request of sample {seq} as malformed \
                             (a time, a reserved field or a torque out of range)",
                            self.plant
                        ));
                    }
                    if a.seq == seq || a.status != AnswerStatus::Ok {
                        return Ok(Some(a));
                    }
                    self.stats.stale += 1;
                }
                Ok(_) => self.stats.stale += 1,
                Err(Refused::Corrupt) => self.stats.corrupt += 1,
                Err(Refused::Version(v)) => {
                    return Err(format!(
                        "the plant at {} speaks protocol version {v}; this program speaks version {}",
                        self.plant,
                        protocol::VERSION
                    ));
                }
                Err(Refused::Foreign | Refused::Malformed { .. }) => self.stats.foreign += 1,
            }
        }
    }

    /// Sends `q` and waits for the answer of sample `seq`, trying `tries` times.
    fn exchange(&mut self, q: &Request, seq: u64, opts: &ControlOptions) -> Result<Answer, String> {
        for attempt in 0..opts.tries.max(1) {
            if attempt > 0 {
                self.stats.retries += 1;
            }
            self.send(q)?;
            if let Some(a) = self.receive(seq, Instant::now() + opts.timeout)? {
                return Ok(a);
            }
        }
        Err(format!(
            "no answer from the plant at {} for sample {seq} after {} tries of {} ms",
            self.plant,
            opts.tries.max(1),
            opts.timeout.as_millis()
        ))
    }
}

/// Whether `socket` has a datagram within `left`: `ppoll`, whose timeout is a high-resolution
/// timer, where there is one (a socket's receive timeout rounds to the kernel's tick).
fn readable(socket: &UdpSocket, left: Duration) -> std::io::Result<bool> {
    #[cfg(target_os = "linux")]
    {
        use nix::poll::{PollFd, PollFlags, ppoll};
        use std::os::fd::AsFd;
        let mut fds = [PollFd::new(socket.as_fd(), PollFlags::POLLIN)];
        match ppoll(
            &mut fds,
            Some(nix::sys::time::TimeSpec::from_duration(left)),
            None,
        ) {
            Ok(n) => Ok(n > 0),
            Err(nix::errno::Errno::EINTR) => Ok(false),
            Err(e) => Err(std::io::Error::from(e)),
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        socket.set_read_timeout(Some(left.max(Duration::from_micros(1))))?;
        Ok(true)
    }
}

/// One joint's controller as the loop runs it: the law, its state and the actuator.
struct Controller<'j> {
    job: &'j Job,
    state: supertwist_sim::LawState,
    actuator: Actuator,
    recorder: Recorder,
}

impl Controller<'_> {
    /// Steps 2 to 4 of sample `k` from the plant's answer of that sample.
    fn sample(&mut self, k: usize, a: &Answer) -> Record {
        let setup = self.job.setup();
        let t = k as f64 * setup.ts;
        let at = setup.reference.sample(t);
        let (r, r_dot, r_ddot) = at.r;
        let y = Measured {
            theta: a.measured[0],
            theta_dot: a.measured[1],
            phi: a.measured[2],
        };
        let out = self.job.law().update_dispatched(
            &mut self.state,
            &Sample {
                r,
                r_dot,
                r_ddot,
                y,
            },
            t,
        );
        let u = self.actuator.apply(k, out.u);
        let record = Record {
            k,
            t,
            reference: (r, r_dot, r_ddot),
            segment: at.segment,
            since_segment: at.since_segment,
            x: a.state,
            y,
            out,
            u,
            disturbance: a.disturbance,
        };
        self.recorder.observe_sample(&record, &self.state);
        record
    }

    fn bounded(&self, u: f64) -> bool {
        self.state.is_bounded(DIVERGENCE_LIMIT) && u.is_finite()
    }
}

/// Runs `job`'s controller against the plant at `opts.plant`: the sampled loop of
/// docs/spec.md §4 with the plant's steps on the other side of the link. In lock-step the
/// result is `supertwist run`'s for the job, bit for bit. Where the plant stops answering
/// or refuses, the samples so far are the (partial) result and `stopped` says why.
pub fn control(job: &Job, opts: &ControlOptions) -> Result<Controlled, LabError> {
    let joint = match job.shared() {
        Some(s) => s.joint() + 1,
        None => job.joint,
    };
    let mut link = Link::open(opts.plant, joint)?;
    let mut c = Controller {
        job,
        state: job.law().initial_state(),
        actuator: Actuator::new(job.setup().torque_limit, job.setup().delay_samples),
        recorder: Recorder::new(true),
    };
    c.recorder.observe_init(job.setup(), job.law());
    let hello = link.request(RequestKind::Hello, 0, 0.0, 0.0);
    let first = link
        .exchange(&hello, 0, opts)
        .map_err(|e| refused("--plant", e))?;
    let (outcome, stopped, timing) = match opts.mode {
        Mode::LockStep => {
            let (o, s) = lock_step(&mut c, &mut link, first, opts);
            (o, s, None)
        }
        Mode::Timed { realtime } => {
            let (o, s, t) = timed::run(&mut c, &mut link, first, realtime)?;
            (o, s, Some(t))
        }
    };
    let finished = c.recorder.finish(&outcome);
    let result = crate::run::result_from(job, outcome, finished);
    Ok(Controlled {
        result,
        stopped,
        link: link.stats,
        timing,
    })
}

/// The lock-step loop from the plant's first answer: how the run ended, and why it stopped
/// early if it did.
fn lock_step(
    c: &mut Controller,
    link: &mut Link,
    first: Answer,
    opts: &ControlOptions,
) -> (Outcome, Option<String>) {
    let (samples, ts) = (c.job.setup().samples, c.job.setup().ts);
    let mut answer = first;
    for k in 0..samples {
        let record = c.sample(k, &answer);
        let q = link.request(RequestKind::Step, k as u64, record.t, record.u);
        let next = match link.exchange(&q, k as u64 + 1, opts) {
            Ok(a) => a,
            Err(why) => {
                return (
                    Outcome {
                        samples: k + 1,
                        diverged: None,
                    },
                    Some(why),
                );
            }
        };
        let diverged = !c.bounded(record.u) || next.status == AnswerStatus::Diverged;
        if diverged {
            return (
                Outcome {
                    samples: k + 1,
                    diverged: Some((k + 1) as f64 * ts),
                },
                None,
            );
        }
        match next.status {
            AnswerStatus::Finished if k + 1 == samples => break,
            AnswerStatus::Finished => {
                return (
                    Outcome {
                        samples: k + 1,
                        diverged: None,
                    },
                    Some(format!(
                        "the plant's run ended at t = {} s, before this scenario's {} s",
                        next.t,
                        samples as f64 * ts
                    )),
                );
            }
            _ => answer = next,
        }
    }
    (
        Outcome {
            samples,
            diverged: None,
        },
        None,
    )
}
