//! Round trip state → client → command over iceoryx2, no inference, p50/p99, next to a plain
//! iceoryx2 u64 publish-subscribe ping-pong measured the same way (two processes, both
//! sides busy-polling; this binary re-executes itself as the echoing client).
//!     bench/roundtrip   (= cargo bench -p daemon --bench roundtrip; N = 20000 each)
//! Variants: `plain` (u64 ping-pong), `bilate-direct` (the daemon's ports on the caller's
//! thread), then the daemon's default (ports on the I/O thread, `ipc.io_poll_us` = 100) up to
//! four ways, to show where the time goes: the I/O thread at normal priority or at SCHED_FIFO
//! one below the loop's default priority (as `bilated` runs it under a real-time loop), and
//! the echo sending with `PolicyClient::send` (publish + notify the `command` event: the I/O
//! thread wakes at once) or on the bare publisher (no notify: the I/O thread finds the
//! command at its next poll, as every command did before the event existed). The caller's
//! thread stands in for the loop, busy-polling the rings. Two groups: everything at normal
//! priority (as the issue measured it), then, where SCHED_FIFO is permitted, the daemon's
//! defaults: caller 80 (`rt.priority`), I/O thread 79, echo 70 (`bilate policy serve`).
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use bilateral::{CommandFrame, StateFrame};
use daemon::config::IpcConfig;
use daemon::io_thread::{IoThreadConfig, ThreadedPolicyIo};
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
    if let Some(p) = std::env::var("ROUNDTRIP_FIFO").ok().and_then(|p| p.parse().ok()) {
        assert!(set_fifo(p), "the caller could, the echo cannot");
    }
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
                if role == "bilate-quiet" {
                    let _ = c.publisher.send_copy(f);
                } else {
                    c.send(&f);
                }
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
        // ROUNDTRIP_FIFO, when set, is inherited.
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// Prints and returns (p50, p99) [µs].
fn report(name: &str, mut rtt_ns: Vec<u64>) -> (f64, f64) {
    rtt_ns.sort_unstable();
    let q =
        |p: f64| rtt_ns[((p * rtt_ns.len() as f64) as usize).min(rtt_ns.len() - 1)] as f64 / 1e3;
    println!(
        "{name:22} n={} p50={:.1} us p99={:.1} us max={:.1} us",
        rtt_ns.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    (q(0.5), q(0.99))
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

fn bilate(prefix: &str, role: &str, io: &mut dyn PolicyIo) -> Vec<u64> {
    let mut child = spawn_echo(role, prefix);
    let io = std::cell::RefCell::new(io);
    // The longest single port call, the echo's connection included (it connects during the
    // first round trips): what one loop period would pay with the ports on the loop thread.
    let longest_ns = std::cell::Cell::new(0u64);
    let timed = |f: &mut dyn FnMut() -> bool| {
        let t = Instant::now();
        let r = f();
        longest_ns.set(longest_ns.get().max(t.elapsed().as_nanos() as u64));
        r
    };
    let out = round_trips(
        |i| {
            timed(&mut || {
                io.borrow_mut().publish_state(&StateFrame {
                    seq: i,
                    time_ns: i,
                    ..StateFrame::default()
                })
            });
        },
        |i| timed(&mut || io.borrow_mut().receive_command().is_some_and(|c| c.seq == i)),
    );
    io.borrow_mut().publish_state(&StateFrame { seq: u64::MAX, ..StateFrame::default() });
    std::thread::sleep(Duration::from_millis(50));
    let _ = child.kill();
    let _ = child.wait();
    println!("  longest single publish or receive call: {:.1} us", longest_ns.get() as f64 / 1e3);
    out
}

/// The I/O thread variant: at SCHED_FIFO one below the loop's default priority or at normal
/// priority; the echo notifying the `command` event or not. Returns the p50 [µs].
fn threaded(fifo: bool, notify: bool, label: &str) -> f64 {
    let pid = std::process::id();
    let p = format!("rt-threaded-{label}{}{}-{pid}/", u8::from(fifo), u8::from(notify));
    let cfg = IpcConfig { prefix: p.clone(), ..IpcConfig::default() };
    let io_config = IoThreadConfig {
        poll: Duration::from_micros(cfg.io_poll_us),
        fifo_priority: fifo.then_some(IO_PRIORITY),
    };
    let mut io =
        ThreadedPolicyIo::spawn(&cfg.policy_services(), "rt-bench-threaded", io_config).unwrap();
    if let Some(w) = io.warning() {
        println!("{w}");
    }
    let io_name = if fifo { "fifo" } else { "normal" };
    let name = format!("threaded {io_name} {}", if notify { "notify" } else { "poll" });
    let role = if notify { "bilate" } else { "bilate-quiet" };
    report(&name, bilate(&p, role, &mut io)).0
}

/// The loop's default SCHED_FIFO priority (`rt.priority`), the I/O thread's below it, and
/// `bilate policy serve`'s default for its client.
const LOOP_PRIORITY: i32 = 80;
const IO_PRIORITY: i32 = LOOP_PRIORITY - 1;
const CLIENT_PRIORITY: i32 = 70;

/// The calling thread under SCHED_FIFO at `priority`, or SCHED_OTHER for 0; whether it took.
fn set_fifo(priority: i32) -> bool {
    let policy = if priority > 0 { libc::SCHED_FIFO } else { libc::SCHED_OTHER };
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: `param` is valid; pthread_self() is the calling thread.
    unsafe { libc::pthread_setschedparam(libc::pthread_self(), policy, &param) == 0 }
}

/// One group of runs: plain, direct and the threaded `variants`; prints the p50 ratios.
fn group(label: &str, variants: &[(bool, bool)]) {
    let pid = std::process::id();
    let (plain_p50, _) = report("plain u64", plain(&format!("rt-plain-{label}-{pid}/")));
    let p = format!("rt-direct-{label}-{pid}/");
    let services = IpcConfig { prefix: p.clone(), ..IpcConfig::default() }.policy_services();
    let mut direct = IceoryxPolicyIo::open(&services, "rt-bench-direct").unwrap();
    let (direct_p50, _) = report("bilate-direct", bilate(&p, "bilate", &mut direct));
    drop(direct);
    let mut ratios = vec![format!("direct {:.2}x", direct_p50 / plain_p50)];
    for &(fifo, notify) in variants {
        let p50 = threaded(fifo, notify, label);
        let io_name = if fifo { "fifo" } else { "normal" };
        let client = if notify { "notify" } else { "poll" };
        ratios.push(format!("{io_name} {client} {:.2}x", p50 / plain_p50));
    }
    println!("p50 ratio to plain (target ≤ 2x): {}", ratios.join(", "));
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
    println!("iceoryx2 round trips, {N} each after {WARMUP} warm-up, both sides busy-polling");
    println!("-- caller (the loop's stand-in) and echo at normal priority");
    group("n", &[(false, false), (false, true), (true, false), (true, true)]);
    // As bilated runs by default: the loop at SCHED_FIFO 80, the I/O thread at 79, the
    // client at 70 (`bilate policy serve`). Busy-polling at SCHED_FIFO: kept short.
    if set_fifo(LOOP_PRIORITY) {
        println!(
            "-- caller at SCHED_FIFO {LOOP_PRIORITY}, echo at {CLIENT_PRIORITY}, I/O thread at {IO_PRIORITY}"
        );
        // SAFETY: setenv before any thread of ours reads the environment concurrently.
        unsafe { std::env::set_var("ROUNDTRIP_FIFO", CLIENT_PRIORITY.to_string()) };
        group("f", &[(true, true)]);
        set_fifo(0);
    } else {
        println!("-- SCHED_FIFO not permitted: no run at the daemon's priorities");
    }
}
