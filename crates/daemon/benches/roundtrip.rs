//! Round trip state → client → command over iceoryx2, no inference, p50/p99, next to a plain
//! iceoryx2 u64 publish-subscribe ping-pong measured the same way (two processes, both
//! sides busy-polling; this binary re-executes itself as the echoing client).
//!     bench/roundtrip   (= cargo bench -p daemon --bench roundtrip; N = 20000 each)
//! Variants: `plain` (u64 ping-pong), `bilate-direct` (the daemon's ports on the caller's
//! thread), `bilate-threaded` (the daemon's default: ports on the I/O thread, 100 µs poll).

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bilateral::{CommandFrame, StateFrame};
use daemon::config::IpcConfig;
use daemon::io_thread::ThreadedPolicyIo;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
// Not `prelude::*`: its `ipc` module (the service type) would shadow the `ipc` crate.
use iceoryx2::prelude::{Node, ServiceName};
use iceoryx2::service::ipc::Service as IoxService;
use ipc::{IceoryxPolicyIo, PolicyClient, PolicyIo};

const N: usize = 20_000;
const WARMUP: usize = 1_000;

type PlainPorts = (Publisher<IoxService, u64, ()>, Subscriber<IoxService, u64, ()>);

fn plain_ports(node: &Node<IoxService>, tx: &str, rx: &str) -> PlainPorts {
    let open = |n: &str| {
        let name = ServiceName::new(n).unwrap();
        node.service_builder(&name).publish_subscribe::<u64>().open_or_create().unwrap()
    };
    (
        open(tx).publisher_builder().create().unwrap(),
        open(rx).subscriber_builder().create().unwrap(),
    )
}

fn echo(role: &str, prefix: &str) {
    let deadline = Instant::now() + Duration::from_secs(120);
    if role == "plain" {
        let node = ipc::node("rt-bench-echo").unwrap();
        let (tx, rx) = plain_ports(&node, &format!("{prefix}pong"), &format!("{prefix}ping"));
        while Instant::now() < deadline {
            if let Ok(Some(s)) = rx.receive() {
                let v = *s.payload();
                tx.send_copy(v).unwrap();
                if v == u64::MAX {
                    return;
                }
            }
        }
    } else {
        let c = PolicyClient::open(prefix, Duration::from_secs(30)).unwrap();
        while Instant::now() < deadline {
            if let Some(s) = c.next_state() {
                let f = CommandFrame {
                    seq: s.seq,
                    time_ns: s.time_ns,
                    episode: s.episode,
                    dims: 9,
                    cmd: s.slave,
                };
                c.send(&f);
                if s.seq == u64::MAX {
                    return;
                }
            }
        }
    }
}

fn spawn_echo(role: &str, prefix: &str) -> std::process::Child {
    Command::new(std::env::current_exe().unwrap())
        .env("ROUNDTRIP_ROLE", role)
        .env("ROUNDTRIP_PREFIX", prefix)
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

fn report(name: &str, mut rtt_ns: Vec<u64>) -> f64 {
    rtt_ns.sort_unstable();
    let q =
        |p: f64| rtt_ns[((p * rtt_ns.len() as f64) as usize).min(rtt_ns.len() - 1)] as f64 / 1e3;
    println!(
        "{name:16} n={} p50={:.1} us p99={:.1} us max={:.1} us",
        rtt_ns.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    q(0.99)
}

/// Sends `i` until the echo of `i` comes back (the first ones wait for the echo to connect).
fn round_trips(mut send: impl FnMut(u64), mut echoed: impl FnMut(u64) -> bool) -> Vec<u64> {
    let mut out = Vec::with_capacity(N);
    for i in 1..=(N + WARMUP) as u64 {
        let t = Instant::now();
        'wait: loop {
            send(i);
            let sent = Instant::now();
            while sent.elapsed() < Duration::from_millis(50) {
                if echoed(i) {
                    break 'wait;
                }
            }
        }
        if i as usize > WARMUP {
            out.push(t.elapsed().as_nanos() as u64);
        }
    }
    out
}

fn plain(prefix: &str) -> Vec<u64> {
    let node = ipc::node("rt-bench-main").unwrap();
    let (tx, rx) = plain_ports(&node, &format!("{prefix}ping"), &format!("{prefix}pong"));
    let mut child = spawn_echo("plain", prefix);
    let out = round_trips(
        |i| {
            tx.send_copy(i).unwrap();
        },
        |i| matches!(rx.receive(), Ok(Some(s)) if *s.payload() == i),
    );
    tx.send_copy(u64::MAX).unwrap();
    let _ = child.wait();
    out
}

fn bilate(prefix: &str, io: &mut dyn PolicyIo) -> Vec<u64> {
    let mut child = spawn_echo("bilate", prefix);
    let io = std::cell::RefCell::new(io);
    let out = round_trips(
        |i| {
            io.borrow_mut().publish_state(&StateFrame {
                seq: i,
                time_ns: i,
                ..StateFrame::default()
            });
        },
        |i| io.borrow_mut().receive_command().is_some_and(|c| c.seq == i),
    );
    io.borrow_mut().publish_state(&StateFrame { seq: u64::MAX, ..StateFrame::default() });
    std::thread::sleep(Duration::from_millis(50));
    let _ = child.kill();
    let _ = child.wait();
    out
}

fn main() {
    if let (Ok(role), Ok(prefix)) =
        (std::env::var("ROUNDTRIP_ROLE"), std::env::var("ROUNDTRIP_PREFIX"))
    {
        return echo(&role, &prefix);
    }
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let pid = std::process::id();
    println!("iceoryx2 round trips, {N} each after {WARMUP} warm-up, both sides busy-polling");
    let plain_p99 = report("plain u64", plain(&format!("rt-plain-{pid}/")));
    let cfg =
        |p: &str| IpcConfig { prefix: p.to_string(), ..IpcConfig::default() }.policy_services();
    let p = format!("rt-direct-{pid}/");
    let mut direct = IceoryxPolicyIo::open(&cfg(&p), "rt-bench-direct").unwrap();
    let direct_p99 = report("bilate-direct", bilate(&p, &mut direct));
    let p = format!("rt-threaded-{pid}/");
    let poll = Duration::from_micros(100);
    let mut threaded = ThreadedPolicyIo::spawn(&cfg(&p), "rt-bench-threaded", poll).unwrap();
    let threaded_p99 = report("bilate-threaded", bilate(&p, &mut threaded));
    println!(
        "p99 ratio to plain: direct {:.2}x, threaded {:.2}x (target ≤ 2x)",
        direct_p99 / plain_p99,
        threaded_p99 / plain_p99
    );
}
