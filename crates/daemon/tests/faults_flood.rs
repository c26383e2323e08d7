//! Fault: a client floods the command service at 100 kHz (issue 8). The real daemon runs 4 s
//! in autonomous mode while a client thread sends a command frame every 10 µs (busy-paced),
//! each answering the newest state frame — the worst a local client in the daemon's group
//! can do through the command service.
//!
//! Asserted: the loop keeps its schedule (exactly 4000 iterations, every 1 kHz sample
//! recorded without a gap, nothing dropped by the recorder); its per-period work is bounded by
//! construction — it takes at most `ipc.command_buffer + 2` = 6 frames per period — and its
//! p99 stays under a quarter of the period; with SCHED_FIFO fewer than 10 % of the periods
//! overrun (generous bounds, stated below; the figures are printed, speed is benchmarked
//! elsewhere); the excess is dropped: with the ports on the I/O thread counted at the ring
//! to the loop (`commands_overflowed` > 0), with them on the loop thread (the default)
//! overwritten in iceoryx2's 4-deep subscriber buffer before the daemon sees it (sent −
//! received − overflowed, printed);
//! no flooded frame is applied unless valid, and the valid ones still drive the slave.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use bilateral::CommandFrame;
use common::{Daemon, KHZ_TOPICS, LONG, TARGET};
use ipc::PolicyClient;
use recorder::{CommandSource, read_file};

const FLOOD_PERIOD: Duration = Duration::from_micros(10);
const ITERATIONS: u64 = 4000;

/// The ports on the I/O thread (`ipc.io_thread = true`): the excess beyond the ring to the
/// loop is dropped there and counted (`commands_overflowed`).
#[test]
fn a_100_khz_command_flood_is_dropped_and_counted_and_the_loop_keeps_time() {
    flood(true);
}

/// The ports on the loop thread (the default): the loop takes at most 6 frames a period from
/// the 4-deep subscriber buffer and iceoryx2's safe overflow overwrites the rest before the
/// daemon sees them (not counted: the daemon never received them); the schedule, the
/// recording and the bounds on work and overruns are the same.
#[test]
fn a_100_khz_command_flood_on_the_loop_threads_ports_leaves_the_loop_on_time() {
    flood(false);
}

fn flood(io_thread: bool) {
    // The loop as deployed: SCHED_FIFO (falls back with a warning where not permitted).
    let rt = format!("ipc.io_thread = {io_thread}\n[rt]\nsched_fifo = true\nlock_memory = false\n");
    let tag = if io_thread { "flood-io" } else { "flood-loop" };
    let mut d = Daemon::start(tag, "autonomous", &rt, Some(ITERATIONS as f64 / 1000.0));
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(AtomicU64::new(0));
    let (flood_stop, flood_sent, prefix) = (Arc::clone(&stop), Arc::clone(&sent), d.prefix.clone());
    let flooder = std::thread::spawn(move || {
        let client = PolicyClient::open(&prefix, LONG).expect("daemon services");
        let mut state = None;
        let start = Instant::now();
        let mut next = start;
        let mut i = 0u64;
        while !flood_stop.load(Ordering::Relaxed) && start.elapsed() < LONG {
            // Poll for a new state every 64 frames (a state comes every 20 ms = 2000 frames).
            if i % 64 == 0 {
                if let Some(s) = client.latest_state() {
                    state = Some(s);
                }
            }
            i += 1;
            if let Some(s) = state {
                let mut f = CommandFrame {
                    seq: s.seq,
                    time_ns: s.time_ns,
                    episode: s.episode,
                    dims: 9,
                    cmd: [0.0; 9],
                };
                f.cmd[..3].copy_from_slice(&TARGET);
                if client.send(&f) {
                    flood_sent.fetch_add(1, Ordering::Relaxed);
                }
            }
            next += FLOOD_PERIOD;
            while Instant::now() < next {
                std::hint::spin_loop();
            }
        }
        start.elapsed()
    });
    let exit = d.wait_exit(LONG);
    stop.store(true, Ordering::Relaxed);
    let flood_s = flooder.join().unwrap().as_secs_f64();
    assert!(exit.status.success(), "{}", exit.stderr);
    let summary = exit.summary();
    let n = |k: &str| summary["status"][k].as_u64().unwrap_or_else(|| panic!("no {k}"));
    let sent = sent.load(Ordering::Relaxed);
    let rate_khz = sent as f64 / flood_s / 1000.0;
    eprintln!(
        "faults_flood: sent {sent} frames in {flood_s:.2} s ({rate_khz:.0} kHz); received {}, overflowed {}, overwritten in iceoryx2 {}, accepted {}; work p50/p99/max {}/{}/{} µs, wake-up p99 {} µs, overruns {}",
        n("commands_received"),
        n("commands_overflowed"),
        sent.saturating_sub(n("commands_received") + n("commands_overflowed")),
        n("commands_accepted"),
        n("work_p50_ns") / 1000,
        n("work_p99_ns") / 1000,
        n("work_max_ns") / 1000,
        n("wakeup_p99_ns") / 1000,
        n("overruns"),
    );
    // A flood is many commands per loop period; counted, not timed (the rate it reaches
    // depends on the machine's load: 41 kHz was seen beside two builds, ~100 kHz quiet).
    assert!(sent >= 10 * ITERATIONS, "only {sent} frames for {ITERATIONS} loop periods");

    // The schedule held and nothing was lost from the recording.
    assert_eq!(summary["iterations"].as_u64(), Some(ITERATIONS));
    assert_eq!(n("record_dropped"), 0);
    let rec = read_file(&d.recordings()[0]).expect("complete MCAP");
    for topic in KHZ_TOPICS {
        assert_eq!(rec.message_count(topic) as u64, ITERATIONS, "{topic}");
    }
    for w in rec.slave.windows(2) {
        assert_eq!(w[1].t_ns - w[0].t_ns, 1_000_000, "a sample every period");
    }
    // Bounded work: at most 6 frames taken per period; the rest dropped and counted.
    assert!(n("commands_received") <= 6 * ITERATIONS);
    if io_thread {
        assert!(n("commands_overflowed") > 0, "the excess is counted");
    } else {
        assert_eq!(n("commands_overflowed"), 0, "no ring between ports and loop");
        assert!(n("commands_received") < sent / 2, "iceoryx2 overwrote the excess");
    }
    assert!(n("commands_received") + n("commands_overflowed") <= sent);
    // Timing. What the flood can change through the daemon is the loop's work per period:
    // bounded by construction (6 frames), measured p99 ≈ 30 µs under the flood against
    // ≈ 12 µs without; bound: a quarter of the period (generous: preemption on this shared
    // VM counts as work too). Overruns depend on the machine more than on the flood (with
    // SCHED_FIFO 2-3 in 4000 periods on a quiet VM, 46 under a load average of 5); bound:
    // fewer than 10 % of the periods, which a loop that took every flooded frame (≈ 100 a
    // period) would not meet. Without SCHED_FIFO a busy process on a 2-core machine delays
    // any thread, flood or not: the overrun bound is then not checked.
    assert!(n("work_p99_ns") < 250_000, "work p99 {} µs", n("work_p99_ns") / 1000);
    if summary["sched_fifo"] == true {
        assert!(n("overruns") < ITERATIONS / 10, "{} overruns", n("overruns"));
    } else {
        eprintln!("faults_flood: no SCHED_FIFO here; the overrun bound is not checked");
    }
    // Only valid frames drove the slave: one answer per state is accepted, repeats of the
    // same seq are refused as old.
    assert!(n("commands_accepted") >= 20, "the valid commands got through");
    assert!(n("commands_accepted") <= n("states_published"));
    assert!(
        rec.commands
            .iter()
            .filter(|c| c.source == CommandSource::Policy)
            .all(|c| c.theta == TARGET)
    );
    let last = rec.slave.last().unwrap();
    for (got, want) in last.theta.iter().zip(TARGET) {
        assert!((got - want).abs() < 2e-3, "the slave reached the target: {got} vs {want}");
    }
}
