//! The lock-step link's round trip on loopback: one step request to a plant server
//! (`supertwist serve-plant`'s loop, in a thread) and its answer, the plant's step included.

use criterion::{Criterion, criterion_group, criterion_main};
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use supertwist_lab::Source;
use supertwist_lab::rig::{self, Answer, Request, RequestKind, Served};

fn link(c: &mut Criterion) {
    // Long enough never to end while measured.
    let src = Source::builtin("nominal", &["duration=100000".to_string()]).unwrap();
    let mut served = Served::new(&src.spec, &src.origin).unwrap();
    let socket = rig::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let addr = socket.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let server = std::thread::spawn(move || {
        rig::serve(&mut served, &socket, &|| flag.load(Ordering::Relaxed)).unwrap();
    });
    let client = UdpSocket::bind("127.0.0.1:0").unwrap();
    client.connect(addr).unwrap();
    let mut buf = [0u8; 1500];
    let mut request = Request {
        kind: RequestKind::Hello,
        joint: 1,
        session: 42,
        seq: 0,
        t: 0.0,
        torque: 0.0,
    };
    client.send(&request.encode()).unwrap();
    let n = client.recv(&mut buf).unwrap();
    Answer::decode(&buf[..n]).unwrap();
    request.kind = RequestKind::Step;
    c.bench_function(
        "link/lock-step round trip (loopback, plant step included)",
        |b| {
            b.iter(|| {
                client.send(&request.encode()).unwrap();
                let n = client.recv(&mut buf).unwrap();
                let a = Answer::decode(&buf[..n]).unwrap();
                request.seq = a.seq;
                request.t = a.t;
                a
            })
        },
    );
    stop.store(true, Ordering::Relaxed);
    server.join().unwrap();
}

criterion_group!(benches, link);
criterion_main!(benches);
