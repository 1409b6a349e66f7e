//! The controller and the plant over UDP on loopback: in lock-step the run is `supertwist
//! run`'s bit for bit, also through a link that drops and damages datagrams and for a plant
//! of two coupled joints; a plant that goes away leaves a partial result saying so.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread;
use std::time::Duration;
use supertwist_lab::rig::{self, ControlOptions, Mode, Served};
use supertwist_lab::{Job, Row, Source, run_all};

fn scenario(name: &str, sets: &[&str]) -> Source {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Source::builtin(name, &sets).unwrap()
}

/// A plant server of `src` on a free loopback port, until the flag is set.
fn server(src: &Source) -> (SocketAddr, Arc<AtomicBool>, thread::JoinHandle<Served>) {
    let socket = rig::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let addr = socket.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let mut served = Served::new(&src.spec, &src.origin).unwrap();
    let flag = stop.clone();
    let handle = thread::spawn(move || {
        rig::serve(&mut served, &socket, &|| flag.load(Ordering::Relaxed)).unwrap();
        served
    });
    (addr, stop, handle)
}

fn options(plant: SocketAddr) -> ControlOptions {
    ControlOptions {
        plant,
        mode: Mode::LockStep,
        timeout: Duration::from_millis(20),
        tries: 50,
    }
}

fn rows_bits(rows: &[Row]) -> Vec<[u64; 15]> {
    rows.iter().map(|r| r.values().map(f64::to_bits)).collect()
}

fn job_of(jobs: &[Job], joint: usize, controller: usize) -> &Job {
    jobs.iter()
        .filter(|j| j.joint == joint)
        .nth(controller - 1)
        .unwrap()
}

#[test]
fn lock_step_over_loopback_is_the_run_bit_for_bit() {
    let src = scenario("encoder-levant", &["duration=3"]);
    let jobs = supertwist_lab::build(&src.spec, &src.origin, 0, &[]).unwrap();
    let want = run_all(&jobs, true, 1);
    let (addr, stop, handle) = server(&src);
    for (c, w) in [(1, &want[0]), (3, &want[2])] {
        let got = rig::control(job_of(&jobs, 1, c), &options(addr)).unwrap();
        assert_eq!(got.stopped, None);
        assert_eq!(got.result.outcome, w.outcome);
        assert_eq!(
            rows_bits(got.result.trajectory.as_ref().unwrap()),
            rows_bits(w.trajectory.as_ref().unwrap()),
            "controller {c}"
        );
        assert_eq!(got.result.metrics, w.metrics);
        assert_eq!(got.link.retries, 0);
    }
    stop.store(true, Ordering::Relaxed);
    let served = handle.join().unwrap();
    assert_eq!(served.stats.sessions, 2);
    assert_eq!(served.stats.steps, 2 * 3000);
}

/// A loopback relay between a controller and a plant that drops every `every`-th datagram
/// each way and flips a bit in one answer: what a lossy link does.
fn lossy_relay(plant: SocketAddr, every: u64) -> (SocketAddr, Arc<AtomicBool>) {
    let front = UdpSocket::bind("127.0.0.1:0").unwrap();
    let back = UdpSocket::bind("127.0.0.1:0").unwrap();
    back.connect(plant).unwrap();
    let addr = front.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    // A count per direction: drops hit requests and answers alike.
    let counts = [Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0))];
    front
        .set_read_timeout(Some(Duration::from_millis(5)))
        .unwrap();
    back.set_read_timeout(Some(Duration::from_millis(5)))
        .unwrap();
    let client: Arc<std::sync::Mutex<Option<SocketAddr>>> = Arc::default();
    for forward in [true, false] {
        let (front, back) = (front.try_clone().unwrap(), back.try_clone().unwrap());
        let (stop, count, client) = (
            stop.clone(),
            counts[usize::from(forward)].clone(),
            client.clone(),
        );
        thread::spawn(move || {
            let mut buf = [0u8; 1500];
            while !stop.load(Ordering::Relaxed) {
                let got = if forward {
                    front.recv_from(&mut buf).map(|(n, from)| {
                        *client.lock().unwrap() = Some(from);
                        n
                    })
                } else {
                    back.recv(&mut buf)
                };
                let Ok(n) = got else { continue };
                let i = count.fetch_add(1, Ordering::Relaxed) + 1;
                if i % every == 0 {
                    continue;
                }
                if i == 101 && !forward {
                    buf[40] ^= 1;
                }
                if forward {
                    let _ = back.send(&buf[..n]);
                } else if let Some(to) = *client.lock().unwrap() {
                    let _ = front.send_to(&buf[..n], to);
                }
            }
        });
    }
    (addr, stop)
}

#[test]
fn lock_step_through_a_lossy_link_is_still_the_run_bit_for_bit() {
    let src = scenario("nominal", &["duration=2"]);
    let jobs = supertwist_lab::build(&src.spec, &src.origin, 0, &[]).unwrap();
    let want = run_all(&jobs, true, 1);
    let (addr, stop, handle) = server(&src);
    let (relay, stop_relay) = lossy_relay(addr, 7);
    let job = job_of(&jobs, 2, 3);
    let opts = ControlOptions {
        timeout: Duration::from_millis(4),
        ..options(relay)
    };
    let got = rig::control(job, &opts).unwrap();
    let w = want
        .iter()
        .find(|r| r.joint == 2 && r.label == job.label)
        .unwrap();
    assert_eq!(
        rows_bits(got.result.trajectory.as_ref().unwrap()),
        rows_bits(w.trajectory.as_ref().unwrap())
    );
    assert!(got.link.retries > 100, "{:?}", got.link);
    stop_relay.store(true, Ordering::Relaxed);
    stop.store(true, Ordering::Relaxed);
    let served = handle.join().unwrap();
    // Lost answers were answered again from the cache, never applied twice; the damaged
    // datagram was dropped by whichever end got it.
    assert!(served.stats.duplicates > 50, "{:?}", served.stats);
    assert_eq!(served.stats.steps, 2000);
    assert_eq!(
        served.stats.corrupt + got.link.corrupt,
        1,
        "{:?} {:?}",
        served.stats,
        got.link
    );
}

#[test]
fn two_controllers_drive_the_coupled_robot_as_the_coupled_run_does() {
    let src = scenario("paper-coupled", &["duration=1.5"]);
    let jobs = supertwist_lab::build(&src.spec, &src.origin, 0, &[]).unwrap();
    let want = run_all(&jobs, true, 1);
    let (addr, stop, handle) = server(&src);
    let threads: Vec<_> = [1, 2]
        .into_iter()
        .map(|joint| {
            let job = job_of(&jobs, joint, 3).clone();
            thread::spawn(move || rig::control(&job, &options(addr)).unwrap())
        })
        .collect();
    for (joint, t) in [1, 2].into_iter().zip(threads) {
        let got = t.join().unwrap();
        let w = want.iter().filter(|r| r.joint == joint).nth(2).unwrap();
        assert_eq!(
            rows_bits(got.result.trajectory.as_ref().unwrap()),
            rows_bits(w.trajectory.as_ref().unwrap()),
            "joint {joint}"
        );
    }
    stop.store(true, Ordering::Relaxed);
    assert_eq!(handle.join().unwrap().stats.steps, 1500);
}

#[test]
fn a_plant_that_goes_away_leaves_a_partial_result_saying_so() {
    let src = scenario("nominal", &["duration=100"]);
    let jobs = supertwist_lab::build(&src.spec, &src.origin, 0, &[]).unwrap();
    let (addr, stop, handle) = server(&src);
    let stopper = {
        let stop = stop.clone();
        thread::spawn(move || {
            thread::sleep(Duration::from_millis(300));
            stop.store(true, Ordering::Relaxed);
        })
    };
    let opts = ControlOptions {
        tries: 5,
        ..options(addr)
    };
    let got = rig::control(job_of(&jobs, 1, 1), &opts).unwrap();
    stopper.join().unwrap();
    handle.join().unwrap();
    let why = got.stopped.expect("stopped early");
    assert!(why.contains("no answer from the plant"), "{why}");
    let rows = got.result.trajectory.unwrap();
    assert!(!rows.is_empty() && rows.len() < 100_000, "{}", rows.len());
    assert_eq!(got.result.outcome.samples, rows.len());
    // And nothing answers at all: refused by name before any sample.
    let e = rig::control(job_of(&jobs, 1, 1), &opts).unwrap_err();
    assert!(e.to_string().contains("no answer from the plant"), "{e}");
}

#[test]
fn only_loopback_is_a_target_and_a_taken_port_is_said_so() {
    let e = rig::bind("192.0.2.1:7000".parse().unwrap()).unwrap_err();
    assert!(e.to_string().contains("not a loopback address"), "{e}");
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let e = rig::bind(taken.local_addr().unwrap()).unwrap_err();
    assert!(e.to_string().contains("already in use"), "{e}");
}

#[test]
fn a_restarted_server_says_it_no_longer_knows_the_run() {
    let src = scenario("nominal", &["duration=100"]);
    let jobs = supertwist_lab::build(&src.spec, &src.origin, 0, &[]).unwrap();
    let (addr, stop, handle) = server(&src);
    let restarter = {
        let (stop, src) = (stop.clone(), src.clone());
        thread::spawn(move || {
            thread::sleep(Duration::from_millis(300));
            stop.store(true, Ordering::Relaxed);
            handle.join().unwrap();
            // A new server on the same port: it knows no session.
            let socket = rig::bind(addr).unwrap();
            let again = Arc::new(AtomicBool::new(false));
            let flag = again.clone();
            let h = thread::spawn(move || {
                let mut served = Served::new(&src.spec, &src.origin).unwrap();
                rig::serve(&mut served, &socket, &|| flag.load(Ordering::Relaxed)).unwrap();
            });
            (again, h)
        })
    };
    let got = rig::control(job_of(&jobs, 1, 1), &options(addr)).unwrap();
    let (again, h) = restarter.join().unwrap();
    again.store(true, Ordering::Relaxed);
    h.join().unwrap();
    let why = got.stopped.expect("stopped");
    assert!(why.contains("no longer knows this run"), "{why}");
    assert!(got.result.outcome.samples < 100_000);
}

/// What a plant cannot take is answered with a status saying why, never dropped in silence
/// and never applied: a joint it does not have, another protocol version (answered in its
/// own, so the peer can name both), a time that is not the sample's, a reserved field set,
/// a torque that is not finite.
#[test]
fn requests_a_plant_cannot_take_are_answered_with_why() {
    use rig::protocol::{Answer, AnswerStatus, REQUEST_LEN, Request, RequestKind, VERSION};
    let src = scenario("nominal", &["duration=1"]);
    let (addr, stop, handle) = server(&src);
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.connect(addr).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(2)))
        .unwrap();
    let ask = |bytes: &[u8]| {
        socket.send(bytes).unwrap();
        let mut buf = [0u8; 1500];
        let n = socket.recv(&mut buf).unwrap();
        Answer::decode(&buf[..n]).unwrap()
    };
    let q = |kind, joint, seq: u64, t, torque| Request {
        kind,
        joint,
        session: 77,
        seq,
        t,
        torque,
    };
    let hello = ask(&q(RequestKind::Hello, 1, 0, 0.0, 0.0).encode());
    assert_eq!((hello.status, hello.seq), (AnswerStatus::Ok, 0));
    let a = ask(&q(RequestKind::Hello, 3, 0, 0.0, 0.0).encode());
    assert_eq!(
        (a.status, a.joint, a.session),
        (AnswerStatus::NoJoint, 3, 77)
    );
    let a = ask(&q(RequestKind::Step, 1, 0, 0.5, 0.0).encode());
    assert_eq!((a.status, a.joint), (AnswerStatus::Malformed, 1));
    let a = ask(&q(RequestKind::Step, 1, 0, 0.0, f64::NAN).encode());
    assert_eq!(a.status, AnswerStatus::Malformed);
    let mut reserved = q(RequestKind::Step, 1, 0, 0.0, 0.1).encode();
    reserved[10] = 9;
    let crc = crc32fast::hash(&reserved[..REQUEST_LEN - 4]);
    reserved[REQUEST_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(ask(&reserved).status, AnswerStatus::Malformed);
    let mut v2 = q(RequestKind::Step, 1, 0, 0.0, 0.1).encode();
    v2[4..6].copy_from_slice(&(VERSION + 1).to_le_bytes());
    let a = ask(&v2);
    assert_eq!(a.status, AnswerStatus::OtherVersion);
    // None of them moved the plant: the step of sample 0 is taken now, answered with 1.
    let a = ask(&q(RequestKind::Step, 1, 0, 0.0, 0.1).encode());
    assert_eq!((a.status, a.seq), (AnswerStatus::Ok, 1));
    stop.store(true, Ordering::Relaxed);
    let served = handle.join().unwrap();
    assert_eq!(served.stats.refused, 4);
    assert_eq!(served.stats.other_version, 1);
    assert_eq!(served.stats.steps, 1);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// Malformed datagrams (valid requests with bytes changed, cut or appended, and noise)
    /// never panic the plant, never step it, and whatever it answers is a datagram of its
    /// own version that decodes.
    #[test]
    fn malformed_datagrams_never_step_the_plant(
        edits in proptest::collection::vec((0usize..48, proptest::num::u8::ANY, 0u8..3), 1..6),
        noise in proptest::collection::vec(proptest::num::u8::ANY, 0..120),
    ) {
        use rig::protocol::{Answer, Request, RequestKind};
        let src = scenario("nominal", &["duration=1"]);
        let mut served = Served::new(&src.spec, &src.origin).unwrap();
        let from: SocketAddr = "127.0.0.1:9".parse().unwrap();
        let hello = Request { kind: RequestKind::Hello, joint: 1, session: 5, seq: 0, t: 0.0, torque: 0.0 };
        served.handle(&hello.encode(), from);
        let step = Request { kind: RequestKind::Step, joint: 1, session: 5, seq: 0, t: 0.0, torque: 0.1 };
        let mut bytes = step.encode().to_vec();
        for (at, byte, how) in edits {
            match how {
                0 if at < bytes.len() => bytes[at] = byte,
                1 => bytes.truncate(at.min(bytes.len())),
                _ => bytes.push(byte),
            }
        }
        for datagram in [&bytes[..], &noise[..]] {
            if datagram == step.encode() {
                continue;
            }
            for (_, answer) in served.handle(datagram, from) {
                proptest::prop_assert!(Answer::decode(&answer.encode()).is_ok());
            }
        }
        proptest::prop_assert_eq!(served.stats.steps, 0);
    }
}
