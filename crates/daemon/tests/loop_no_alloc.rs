//! The loop never allocates in steady state: a counting global allocator, enabled only on the
//! loop's thread, sees zero allocations over 2000 iterations of autonomous control with
//! recording, state frames, commands and events — once with a scripted policy, once with
//! the daemon's iceoryx2 I/O (`ThreadedPolicyIo`: the ports on their own thread, because
//! iceoryx2 0.10's own policies allocate on every loan) and a client thread answering over it;
//! once with the ports on the loop thread itself (`ipc.io_thread = false`: `ipc::LoopService`
//! reuses the per-sample block iceoryx2 0.10 would allocate); and once
//! with the simulated serving world as the backend, its `/world` recorded every period.

#[path = "common/rig.rs"]
mod rig;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bilateral::CommandFrame;
use daemon::clock::MonotonicClock;
use daemon::config::{BackendKind, IpcConfig, ModeName};
use daemon::io_thread::{IoThreadConfig, ThreadedPolicyIo};
use ipc::{IceoryxPolicyIo, PolicyClient};
use recorder::{Recorder, RecorderConfig, RunMetadata, read_file};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

// The two tests share the counter: run them one after the other.
static SERIAL: Mutex<()> = Mutex::new(());

fn counted<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let out = f();
    COUNTING.with(|c| c.set(false));
    (out, ALLOCATIONS.load(Ordering::Relaxed) - before)
}

#[test]
fn steady_state_iterations_allocate_nothing_with_a_scripted_policy() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let (recorder, sink) = Recorder::start(
        dir.path().join("a.mcap"),
        RecorderConfig::default(),
        RunMetadata::default(),
    )
    .unwrap();
    let mut r = rig::rig(ModeName::Autonomous, [0.2, 0.7, 0.4], Some(sink), None);
    let stop = AtomicBool::new(false);
    r.rt.run(&mut r.clock, &stop, Some(200));
    let (out, allocations) = counted(|| r.rt.run(&mut r.clock, &stop, Some(2000)));
    assert_eq!(out.status.commands_accepted, 110, "100 + 10 commands used");
    assert_eq!(allocations, 0, "the loop allocated");
    drop(r);
    recorder.finish().unwrap();
}

#[test]
fn steady_state_iterations_allocate_nothing_over_iceoryx2() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("bt-noalloc-{}/", std::process::id());
    let services = IpcConfig { prefix: prefix.clone(), ..IpcConfig::default() }.policy_services();
    let io_config = IoThreadConfig { poll: Duration::from_micros(100), fifo_priority: None };
    let io = ThreadedPolicyIo::spawn(&services, "noalloc-loop", io_config).unwrap();
    let mut r =
        rig::rig_with_io(ModeName::Autonomous, [0.2, 0.7, 0.4], None, None, Some(Box::new(io)));
    let done = Arc::new(AtomicBool::new(false));
    let client_done = Arc::clone(&done);
    let answered = Arc::new(AtomicU64::new(0));
    let client_answered = Arc::clone(&answered);
    let client = std::thread::spawn(move || {
        let c = PolicyClient::open(&prefix, Duration::from_secs(30)).unwrap();
        while !client_done.load(Ordering::Relaxed) {
            match c.next_state() {
                Some(s) => {
                    let mut cmd = [0.0; 9];
                    cmd[..3].copy_from_slice(&[0.2, 0.7, 0.4]);
                    c.send(&CommandFrame {
                        seq: s.seq,
                        time_ns: s.time_ns,
                        episode: s.episode,
                        dims: 9,
                        cmd,
                    });
                    client_answered.fetch_add(1, Ordering::Relaxed);
                }
                None => std::thread::sleep(Duration::from_micros(100)),
            }
        }
    });
    let stop = AtomicBool::new(false);
    let mut clock = MonotonicClock;
    r.rt.run(&mut clock, &stop, Some(300));
    let (out, allocations) = counted(|| r.rt.run(&mut clock, &stop, Some(2000)));
    done.store(true, Ordering::Relaxed);
    client.join().unwrap();
    assert!(answered.load(Ordering::Relaxed) >= 50, "the client answered over iceoryx2");
    assert!(out.status.commands_accepted >= 50, "{:?}", out.status);
    assert_eq!(allocations, 0, "the loop allocated with the iceoryx2 I/O");
}

/// The serving world (`backend.kind = "sim-touch"`) recorded every period: each `/world`
/// sample is written into a buffer the recorder handed back (`RecordSink::spare_world`), so
/// the loop allocates nothing, and the file holds one world sample per period.
#[test]
fn steady_state_iterations_allocate_nothing_while_recording_the_serving_world() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("world.mcap");
    let (recorder, sink) =
        Recorder::start(&path, RecorderConfig::default(), RunMetadata::default()).unwrap();
    let scenario =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/salad1.toml");
    let mut r = rig::rig_with_backend(
        ModeName::Autonomous,
        [0.2, 0.7, 0.4],
        Some(sink),
        None,
        None,
        |c| {
            c.backend.kind = BackendKind::SimTouch;
            c.backend.sim_touch.scenario = scenario;
        },
        |b| b,
    );
    let stop = AtomicBool::new(false);
    r.rt.run(&mut r.clock, &stop, Some(200));
    let (_, allocations) = counted(|| r.rt.run(&mut r.clock, &stop, Some(2000)));
    assert_eq!(allocations, 0, "the loop allocated while recording the world");
    drop(r);
    let report = recorder.finish().unwrap();
    assert_eq!(report.dropped_records, 0);
    let rec = read_file(&path).unwrap();
    assert_eq!(rec.world.len(), 2200, "one world sample per period");
    assert_eq!(rec.world[0].bodies.len(), 3, "food, fork, spoon");
    assert_eq!(rec.world[0].contacts.len(), 6);
}

/// The ports on the loop thread (`ipc.io_thread = false`): the `state` publisher, `command`
/// subscriber and listener of `IceoryxPolicyIo` are `LoopService` ports, whose per-sample
/// shared state reuses one block, so publishing 20 states and receiving their commands over
/// iceoryx2 from a client thread (an `ipc::Service` client) allocates nothing on the loop.
#[test]
fn steady_state_iterations_allocate_nothing_with_the_ports_on_the_loop_thread() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("bt-noalloc-loop-{}/", std::process::id());
    let services = IpcConfig { prefix: prefix.clone(), ..IpcConfig::default() }.policy_services();
    let io = IceoryxPolicyIo::open(&services, "noalloc-loop-ports").unwrap();
    let mut r =
        rig::rig_with_io(ModeName::Autonomous, [0.2, 0.7, 0.4], None, None, Some(Box::new(io)));
    let done = Arc::new(AtomicBool::new(false));
    let client_done = Arc::clone(&done);
    let answered = Arc::new(AtomicU64::new(0));
    let client_answered = Arc::clone(&answered);
    let client = std::thread::spawn(move || {
        let c = PolicyClient::open(&prefix, Duration::from_secs(30)).unwrap();
        while !client_done.load(Ordering::Relaxed) {
            match c.next_state() {
                Some(s) => {
                    let mut cmd = [0.0; 9];
                    cmd[..3].copy_from_slice(&[0.2, 0.7, 0.4]);
                    c.send(&CommandFrame {
                        seq: s.seq,
                        time_ns: s.time_ns,
                        episode: s.episode,
                        dims: 9,
                        cmd,
                    });
                    client_answered.fetch_add(1, Ordering::Relaxed);
                }
                None => std::thread::sleep(Duration::from_micros(100)),
            }
        }
    });
    let stop = AtomicBool::new(false);
    let mut clock = MonotonicClock;
    r.rt.run(&mut clock, &stop, Some(300));
    let (out, allocations) = counted(|| r.rt.run(&mut clock, &stop, Some(2000)));
    done.store(true, Ordering::Relaxed);
    client.join().unwrap();
    assert!(answered.load(Ordering::Relaxed) >= 50, "the client answered over iceoryx2");
    assert!(out.status.states_published >= 100, "{:?}", out.status);
    assert!(out.status.commands_accepted >= 50, "{:?}", out.status);
    assert_eq!(allocations, 0, "the loop allocated with the ports on its own thread");
}
