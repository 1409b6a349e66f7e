//! `serve-plant` and `control` as two processes on loopback: lock-step gives `run`'s CSV byte
//! for byte; a timed 10 s run at 1 kHz completes with its lateness written (loose bounds:
//! this machine is shared); a server killed mid-run, a port in use and a peer of another
//! protocol version each give one clear line, exit status 2, and a labelled partial result
//! where samples were taken.

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_supertwist")
}

fn supertwist(args: &[&str], dir: &Path) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A plant server on a free port: the child and its address.
struct Server(Child, String);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn serve(args: &[&str], dir: &Path) -> Server {
    let mut child = Command::new(bin())
        .args(["serve-plant"])
        .args(args)
        .args(["--port", "0"])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the server starts");
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    // "serving the plant of 'nominal' (2 joint(s), Ts = 0.001 s) on 127.0.0.1:PORT, …"
    let addr = line
        .split(" on ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .to_string();
    Server(child, addr)
}

fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("supertwist-rig-{name}-"))
        .tempdir()
        .unwrap()
}

fn json(path: PathBuf) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn lock_step_between_two_processes_writes_runs_csv_byte_for_byte() {
    let dir = scratch("lock");
    let d = dir.path();
    let server = serve(&["encoder-levant", "--set", "duration=4"], d);
    let r = supertwist(
        &[
            "control",
            "encoder-levant",
            "--set",
            "duration=4",
            "--joint",
            "1",
            "--controller",
            "3",
            "--plant",
            &server.1,
            "--out",
            "ctl",
        ],
        d,
    );
    assert!(r.status.success(), "{}", stderr(&r));
    let r = supertwist(
        &[
            "run",
            "encoder-levant",
            "--set",
            "duration=4",
            "--out",
            "run",
        ],
        d,
    );
    assert!(r.status.success(), "{}", stderr(&r));
    let name = "joint1_rbf-sta.csv";
    let a = std::fs::read(d.join("ctl").join(name)).unwrap();
    let b = std::fs::read(d.join("run").join(name)).unwrap();
    assert!(a == b, "the CSVs differ");
    let control = json(d.join("ctl/control.json"));
    assert_eq!(control["complete"], true);
    assert_eq!(control["samples"], 4000);
    let m = json(d.join("ctl/metrics.json"));
    let want = json(d.join("run/metrics.json"));
    assert_eq!(m["runs"][0]["ise"], want["runs"][2]["ise"]);
}

#[test]
fn a_timed_run_of_ten_seconds_at_one_kilohertz_writes_its_lateness() {
    let dir = scratch("timed");
    let d = dir.path();
    let server = serve(&["nominal"], d);
    let r = supertwist(
        &[
            "control",
            "nominal",
            "--set",
            "duration=10",
            "--timed",
            "--plant",
            &server.1,
            "--out",
            "timed",
        ],
        d,
    );
    assert!(r.status.success(), "{}", stderr(&r));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(out.contains("lateness over"), "{out}");
    let t = json(d.join("timed/control.json"));
    let timing = &t["timing"];
    let deadlines = timing["deadlines"].as_u64().unwrap();
    let misses = timing["misses"].as_u64().unwrap();
    // No bound on lateness or misses: on a shared machine they measure the machine (their
    // figures are in docs/performance.md, from runs made to measure them). What holds
    // whatever the load: every sample taken, a deadline per sample and per retry, the
    // statistics ordered.
    assert_eq!(t["samples"], 10_000);
    assert_eq!(deadlines, 10_000 + misses);
    let at = |k: &str| timing[k].as_f64().unwrap();
    assert!(
        0.0 <= at("p50_us") && at("p50_us") <= at("p99_us"),
        "{timing}"
    );
    assert!(at("p99_us") <= at("max_us"), "{timing}");
    for f in [
        "lateness.csv",
        "figures/lateness.svg",
        "figures/lateness.png",
        "joint1_sta.csv",
    ] {
        assert!(d.join("timed").join(f).is_file(), "{f}");
    }
    let lines = std::fs::read_to_string(d.join("timed/lateness.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(lines as u64, deadlines + 1);
}

#[test]
fn a_server_killed_mid_run_leaves_a_labelled_partial_result_and_exit_status_2() {
    let dir = scratch("killed");
    let d = dir.path();
    let mut server = serve(&["nominal", "--set", "duration=600"], d);
    let control = Command::new(bin())
        .args([
            "control",
            "nominal",
            "--set",
            "duration=600",
            "--plant",
            &server.1,
            "--tries",
            "5",
            "--out",
            "partial",
        ])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    server.0.kill().unwrap();
    let out = control.wait_with_output().unwrap();
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("no answer from the plant"), "{e}");
    assert!(
        e.starts_with("supertwist: --plant: ") && !e.contains(": : "),
        "{e}"
    );
    let c = json(d.join("partial/control.json"));
    assert_eq!(c["complete"], false);
    let samples = c["samples"].as_u64().unwrap();
    assert!(samples > 0 && samples < 600_000, "{samples}");
    let rows = std::fs::read_to_string(d.join("partial/joint1_sta.csv"))
        .unwrap()
        .lines()
        .count() as u64;
    assert_eq!(
        rows,
        samples + 1,
        "the CSV holds every sample taken, with its header"
    );
    let m = json(d.join("partial/metrics.json"));
    assert_eq!(m["runs"][0]["samples"].as_u64(), Some(samples));
}

#[test]
fn a_taken_port_and_a_peer_of_another_version_are_said_so() {
    let dir = scratch("faults");
    let d = dir.path();
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let r = supertwist(&["serve-plant", "nominal", "--port", &port], d);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("already in use"), "{}", stderr(&r));
    let r = supertwist(
        &[
            "control",
            "nominal",
            "--plant",
            "10.0.0.1:7700",
            "--out",
            "x",
        ],
        d,
    );
    assert_eq!(r.status.code(), Some(2));
    assert!(
        stderr(&r).contains("not a loopback address"),
        "{}",
        stderr(&r)
    );
    assert!(!d.join("x").exists());
    // A peer that never answers: the first exchange names the option, with no empty key path.
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = silent.local_addr().unwrap().to_string();
    let r = supertwist(
        &[
            "control", "nominal", "--plant", &addr, "--tries", "2", "--out", "s",
        ],
        d,
    );
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(
        stderr(&r).starts_with("supertwist: --plant: no answer"),
        "{}",
        stderr(&r)
    );
    drop(silent);
    // A peer that answers every datagram with an answer of protocol version 9.
    let peer = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = peer.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        let mut buf = [0u8; 1500];
        while let Ok((_, from)) = peer.recv_from(&mut buf) {
            let mut answer = [0u8; 100];
            answer[..4].copy_from_slice(b"STWA");
            answer[4..6].copy_from_slice(&9u16.to_le_bytes());
            let _ = peer.send_to(&answer, from);
        }
    });
    let r = supertwist(&["control", "nominal", "--plant", &addr, "--out", "v"], d);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("protocol version 9"), "{}", stderr(&r));
    assert_eq!(stderr(&r).lines().count(), 1);
}

#[test]
fn the_reference_client_of_the_protocol_page_drives_the_plant_server() {
    let page = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/protocol.md"),
    )
    .unwrap();
    let code = page
        .split("## A reference client")
        .nth(1)
        .and_then(|s| s.split("```python\n").nth(1))
        .and_then(|s| s.split("```").next())
        .expect("the page has its client");
    let dir = scratch("client");
    let server = serve(&["nominal"], dir.path());
    let port = server.1.rsplit(':').next().unwrap();
    let code = code.replace("7700", port);
    let out = Command::new("python3")
        .args(["-c", &code])
        .output()
        .expect("python3 runs");
    assert!(out.status.success(), "{}", stderr(&out));
    // After one second of the client's law: the time, and the motor near its target.
    let printed = String::from_utf8_lossy(&out.stdout);
    let mut words = printed
        .split([' ', '[', ']', ','])
        .filter(|w| !w.is_empty());
    let t: f64 = words.next().unwrap().parse().unwrap();
    let theta: f64 = words.next().unwrap().parse().unwrap();
    assert!((t - 1.0).abs() < 1e-12, "{printed}");
    assert!(theta > 0.1 && theta < 0.6, "{printed}");
}

/// SIGINT (Ctrl-C) or SIGTERM stops a server cleanly, idle or after a session: exit status
/// 0 and the line of counts docs/protocol.md promises, nothing on stderr.
#[cfg(unix)]
#[test]
fn a_stop_signal_ends_the_server_cleanly_with_its_counts() {
    let dir = scratch("stop");
    let d = dir.path();
    for (signal, session) in [
        ("-INT", false),
        ("-TERM", false),
        ("-INT", true),
        ("-TERM", true),
    ] {
        let mut server = serve(&["nominal", "--set", "duration=0.2"], d);
        if session {
            let r = supertwist(
                &[
                    "control",
                    "nominal",
                    "--set",
                    "duration=0.2",
                    "--plant",
                    &server.1,
                    "--out",
                    "c",
                ],
                d,
            );
            assert!(r.status.success(), "{}", stderr(&r));
            std::fs::remove_dir_all(d.join("c")).unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(150));
        let pid = server.0.id().to_string();
        assert!(
            Command::new("kill")
                .args([signal, &pid])
                .status()
                .unwrap()
                .success()
        );
        let status = server.0.wait().unwrap();
        let mut rest = String::new();
        std::io::Read::read_to_string(server.0.stdout.as_mut().unwrap(), &mut rest).unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(server.0.stderr.as_mut().unwrap(), &mut err).unwrap();
        assert!(
            status.success(),
            "{signal} session={session}: {status:?} {err}"
        );
        assert!(err.is_empty(), "{signal}: {err}");
        let sessions = if session {
            "served 1 session(s)"
        } else {
            "served 0 session(s)"
        };
        assert!(
            rest.contains(sessions),
            "{signal} session={session}: {rest:?}"
        );
    }
}
