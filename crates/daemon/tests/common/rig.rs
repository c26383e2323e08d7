//! An in-process loop on a fake clock: the real `RtLoop`, `SimBackend` and controller, a
//! scripted policy that answers every published state at once, no wall time.
#![allow(dead_code)]

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::Arc;

use bilateral::{Arbiter, BilateralController, CommandFrame, StateFrame};
use daemon::backend::DeviceBackend;
use daemon::clock::FakeClock;
use daemon::config::{DaemonConfig, ModeName};
use daemon::events;
use daemon::rt_loop::{LoopSettings, LoopShared, MailboxClient, RtLoop, mailbox};
use ipc::PolicyIo;
use recorder::RecordSink;

/// Answers each state with `target` (or with nothing while `silent`).
pub struct ScriptedPolicy {
    pub target: [f64; 3],
    pub silent: Rc<RefCell<bool>>,
    pub queue: VecDeque<CommandFrame>,
    pub published: Rc<RefCell<Vec<StateFrame>>>,
}

impl PolicyIo for ScriptedPolicy {
    fn publish_state(&mut self, frame: &StateFrame) -> bool {
        if self.published.borrow().capacity() > self.published.borrow().len() {
            self.published.borrow_mut().push(*frame);
        }
        if !*self.silent.borrow() {
            let mut cmd = [0.0; 9];
            cmd[..3].copy_from_slice(&self.target);
            self.queue.push_back(CommandFrame {
                seq: frame.seq,
                time_ns: frame.time_ns,
                episode: frame.episode,
                dims: 9,
                cmd,
            });
        }
        true
    }
    fn receive_command(&mut self) -> Option<CommandFrame> {
        self.queue.pop_front()
    }
}

/// Makes one iteration take `extra_ns` longer (an overrun) at iteration `at`.
pub struct SlowOnce {
    pub inner: Box<dyn DeviceBackend>,
    pub clock: FakeClock,
    pub at: u64,
    pub extra_ns: u64,
    pub n: u64,
}

impl DeviceBackend for SlowOnce {
    fn measure(&mut self) -> (dynamics::Vector3<f64>, dynamics::Vector3<f64>) {
        self.inner.measure()
    }
    fn apply(
        &mut self,
        tau_m: &dynamics::Vector3<f64>,
        tau_s: &dynamics::Vector3<f64>,
        period_s: f64,
    ) {
        if self.n == self.at {
            self.clock.advance_ns(self.extra_ns);
        }
        self.n += 1;
        self.inner.apply(tau_m, tau_s, period_s);
    }
    fn world(&mut self, t_ns: u64, out: &mut recorder::WorldSample) -> bool {
        self.inner.world(t_ns, out)
    }
    fn set_mode(&mut self, mode: bilateral::Mode) {
        self.inner.set_mode(mode)
    }
    fn name(&self) -> &'static str {
        "slow-once"
    }
}

pub struct Rig {
    pub rt: RtLoop,
    pub clock: FakeClock,
    pub control: MailboxClient,
    pub filler: events::EventPoolFiller,
    pub silent: Rc<RefCell<bool>>,
    pub published: Rc<RefCell<Vec<StateFrame>>>,
    pub shared: Arc<LoopShared>,
}

pub fn rig(
    mode: ModeName,
    target: [f64; 3],
    sink: Option<RecordSink>,
    slow: Option<(u64, u64)>,
) -> Rig {
    rig_with_io(mode, target, sink, slow, None)
}

/// Like [`rig`], with `io` instead of the scripted policy when given.
pub fn rig_with_io(
    mode: ModeName,
    target: [f64; 3],
    sink: Option<RecordSink>,
    slow: Option<(u64, u64)>,
    io: Option<Box<dyn PolicyIo>>,
) -> Rig {
    rig_with_backend(mode, target, sink, slow, io, |_| (), |b| b)
}

/// Like [`rig_with_io`], with the config edited by `configure` and the backend wrapped by
/// `wrap` (a probe of what reaches the devices).
pub fn rig_with_backend(
    mode: ModeName,
    target: [f64; 3],
    sink: Option<RecordSink>,
    slow: Option<(u64, u64)>,
    io: Option<Box<dyn PolicyIo>>,
    configure: impl FnOnce(&mut DaemonConfig),
    wrap: impl FnOnce(Box<dyn DeviceBackend>) -> Box<dyn DeviceBackend>,
) -> Rig {
    rig_on_clock(mode, target, sink, slow, |_| io, configure, wrap)
}

/// Like [`rig_with_backend`], with the policy I/O made from the rig's fake clock (a client
/// that answers at scheduled times).
pub fn rig_on_clock(
    mode: ModeName,
    target: [f64; 3],
    sink: Option<RecordSink>,
    slow: Option<(u64, u64)>,
    io_for: impl FnOnce(&FakeClock) -> Option<Box<dyn PolicyIo>>,
    configure: impl FnOnce(&mut DaemonConfig),
    wrap: impl FnOnce(Box<dyn DeviceBackend>) -> Box<dyn DeviceBackend>,
) -> Rig {
    let mut config = DaemonConfig::default();
    config.control.mode = mode;
    configure(&mut config);
    let clock = FakeClock::new(1_000_000_000);
    let mut backend = wrap(daemon::backend::build(&config.backend));
    if let Some((at, extra_ns)) = slow {
        backend = Box::new(SlowOnce { inner: backend, clock: clock.clone(), at, extra_ns, n: 0 });
    }
    let (theta_m, theta_s) = backend.measure();
    let mut controller = BilateralController::new(
        config.controller,
        mode.to_mode(config.control.method),
        theta_m,
        theta_s,
    )
    .unwrap();
    controller.warm_start_gravity();
    let arbiter =
        Arbiter::new(config.controller.safety, config.staleness(), config.watchdog.seq_window);
    let silent = Rc::new(RefCell::new(false));
    let published = Rc::new(RefCell::new(Vec::with_capacity(1000)));
    let io = io_for(&clock).unwrap_or_else(|| {
        Box::new(ScriptedPolicy {
            target,
            silent: Rc::clone(&silent),
            queue: VecDeque::with_capacity(64),
            published: Rc::clone(&published),
        })
    });
    let (mb, control) = mailbox();
    let (pool, filler) = events::pool(64);
    let shared = Arc::new(LoopShared::default());
    let settings = LoopSettings {
        period_ns: 1_000_000,
        policy_every_n: config.policy_every_n(),
        stats_every_n: 1000,
        world_every_n: 1,
        mode,
        method: config.control.method,
        max_commands_per_iteration: 6,
    };
    let rt = RtLoop::new(
        settings,
        backend,
        controller,
        arbiter,
        io,
        Some(mb),
        pool,
        sink,
        Arc::clone(&shared),
    );
    Rig { rt, clock, control, filler, silent, published, shared }
}
