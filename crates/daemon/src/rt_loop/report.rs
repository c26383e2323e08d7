//! What the loop reports: safety events (saturation, joint limits, sensor faults) on their
//! rising edge, the per-period samples it records, and the status snapshot.

use std::sync::atomic::Ordering;

use bilateral::{Flags, StalenessAction, StepOutput};
use dynamics::Estimates;
use recorder::{CommandSample, Device, DeviceSample, EventKind, Record};

use super::RtLoop;
use ipc::{CommandState, LoopStatus};

/// Minimum spacing of repeated events of one kind [ns].
const EVENT_SPACING_NS: u64 = 100_000_000;

/// Spacing of one kind of repeated event.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct Throttle {
    last_ns: Option<u64>,
}

impl Throttle {
    pub(super) fn ready(&mut self, t_ns: u64) -> bool {
        let ok = self.last_ns.is_none_or(|l| t_ns >= l + EVENT_SPACING_NS);
        if ok {
            self.last_ns = Some(t_ns);
        }
        ok
    }
}

/// The watchdog state of `LoopStatus::command_state`.
fn command_state(state: Option<StalenessAction>) -> CommandState {
    match state {
        None => CommandState::Unused,
        Some(StalenessAction::Fresh) => CommandState::Fresh,
        Some(StalenessAction::Hold) => CommandState::Hold,
        Some(StalenessAction::SafeStop) => CommandState::SafeStop,
    }
}

impl RtLoop {
    pub(super) fn safety_events(&mut self, t_ns: u64, flags: u32) {
        let rising = flags & !self.prev_step_flags;
        self.prev_step_flags = flags;
        if flags & Flags::SATURATED != 0 {
            self.counters.saturated_periods += 1;
            if rising & Flags::SATURATED != 0 && self.throttle_sat.ready(t_ns) {
                let n = self.counters.saturated_periods;
                self.event(
                    t_ns,
                    EventKind::Saturation,
                    format_args!("torque saturated ({n} periods so far)"),
                );
            }
        }
        if flags & Flags::JOINT_LIMIT != 0 {
            self.counters.joint_limit_periods += 1;
            if rising & Flags::JOINT_LIMIT != 0 && self.throttle_limit.ready(t_ns) {
                let n = self.counters.joint_limit_periods;
                self.event(
                    t_ns,
                    EventKind::JointLimit,
                    format_args!("joint limit reached or command clamped ({n} periods so far)"),
                );
            }
        }
        if flags & Flags::SENSOR_FAULT != 0 {
            self.counters.sensor_fault_periods += 1;
            if rising & Flags::SENSOR_FAULT != 0 && self.throttle_fault.ready(t_ns) {
                let n = self.counters.sensor_fault_periods;
                self.event(
                    t_ns,
                    EventKind::SafeStop,
                    format_args!(
                        "sensor fault: non-finite reading, torque zeroed ({n} periods so far)"
                    ),
                );
            }
        }
    }

    pub(super) fn record_samples(&mut self, t_ns: u64, out: &StepOutput) {
        if self.sink.is_none() {
            return;
        }
        // τmotor = τref: bilateral exposes only the saturated reference (README, Recording).
        let device = |device, e: &Estimates, tau: &dynamics::Vector3<f64>| {
            DeviceSample::from_estimates(t_ns, device, e, tau, tau)
        };
        self.push(Record::Device(device(Device::Master, &out.est_m, &out.tau_ref_m)));
        self.push(Record::Device(device(Device::Slave, &out.est_s, &out.tau_ref_s)));
        self.push(Record::Command(CommandSample::from_applied(t_ns, &out.applied)));
    }

    /// A status snapshot now.
    pub fn status(&self) -> LoopStatus {
        let c = self.arbiter.counters();
        let w = self.run_stats.wakeup.summary();
        let d = self.run_stats.work.summary();
        LoopStatus {
            iterations: self.shared.iterations.load(Ordering::Relaxed),
            time_ns: self.t_ns,
            mode: self.controller.mode().code(),
            selected_mode: self.selected.code(),
            method: self.method.code(),
            flags: self.last_flags,
            command_state: command_state(self.arbiter.state()) as u32,
            estop: u32::from(self.estop),
            recording: u32::from(self.sink.is_some()),
            episode: self.arbiter.episode(),
            states_published: self.counters.states_published,
            state_publish_failures: self.counters.state_publish_failures,
            last_state_seq: self.seq,
            commands_received: c.received,
            commands_accepted: c.accepted,
            commands_superseded: c.superseded,
            commands_overflowed: self.io.commands_overflowed(),
            dropped_invalid: c.dropped_invalid,
            dropped_unknown_seq: c.dropped_unknown_seq,
            dropped_old_seq: c.dropped_old_seq,
            dropped_episode: c.dropped_episode,
            last_command_seq: self.arbiter.last_seq().unwrap_or(0),
            stale_holds: c.stale_holds,
            stale_safe_stops: c.stale_safe_stops,
            resumes: c.resumes,
            saturated_periods: self.counters.saturated_periods,
            joint_limit_periods: self.counters.joint_limit_periods,
            sensor_fault_periods: self.counters.sensor_fault_periods,
            record_dropped: self.sink.as_ref().map_or(0, |s| s.dropped_records()),
            recording_failures: 0,
            events_dropped: self.events.dropped(),
            overruns: self.run_stats.overruns,
            wakeup_p50_ns: w.p50_ns,
            wakeup_p99_ns: w.p99_ns,
            wakeup_max_ns: w.max_ns,
            work_p50_ns: d.p50_ns,
            work_p99_ns: d.p99_ns,
            work_max_ns: d.max_ns,
            slave_theta: self.est_s.theta.into(),
            master_theta: self.est_m.theta.into(),
        }
    }
}
