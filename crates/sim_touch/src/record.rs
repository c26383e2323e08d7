//! Recording a lock-step trial to MCAP (feature `record`): a `TrialSink` that turns every
//! 1 ms sample into the channels of `docs/recording-spec.md`. The writer runs on its own
//! thread (`recorder::Recorder`); the trial hands records over the bounded queue and waits
//! for room when it is full, because a lock-step trial must not lose data. Device, command and
//! frame records are built by recorder's own conversions (`DeviceSample::from_estimates`,
//! `CommandSample::from_applied`, `From<&StateFrame>`, `From<&CommandFrame>`), the ones the
//! daemon uses; only the `/world` sample is this crate's.

use std::path::Path;

use dynamics::Vector3;
use recorder::{
    BodyPose, CommandSample, ContactForce, Device, DeviceSample, EventKind, EventRecord, Record,
    RecordSink, Recorder, RecorderConfig, RecorderReport, RunMetadata, StartError, StopError,
    WorldSample,
};

use crate::{
    trial::{Sample, TrialSink},
    world::{Contacts, World},
};

/// Steps per unit of the world channel's binary quanta: positions to 2⁻²³ m (0.12 µm),
/// velocities to 2⁻²⁰ m/s (0.95 µm/s), forces to 2⁻²⁰ N (0.95 µN).
const POSITION_STEPS_PER_M: f64 = (1u64 << 23) as f64;
const VELOCITY_STEPS_PER_M_S: f64 = (1u64 << 20) as f64;
const FORCE_STEPS_PER_N: f64 = (1u64 << 20) as f64;

/// World quantities (display only; device channels stay exact) are written rounded to a
/// power-of-two quantum, far below anything physical: scaling by a power of two is exact, so
/// the recorded double is exactly k·2⁻ⁿ and its low mantissa bytes are zero, which the
/// compressor removes (decimal quanta such as 0.1 µm fill all 52 mantissa bits of a binary
/// double: 2.2 → 1.9 MB per 7 s trial in protobuf).
fn quantized(x: f64, steps_per_unit: f64) -> f64 {
    (x * steps_per_unit).round() / steps_per_unit
}

fn rounded(v: &Vector3<f64>, steps_per_unit: f64) -> [f64; 3] {
    v.map(|x| quantized(x, steps_per_unit)).into()
}

fn force(x: f64) -> f64 {
    quantized(x, FORCE_STEPS_PER_N)
}

fn event_kind(kind: &str) -> EventKind {
    match kind {
        "phase" => EventKind::Phase,
        "verdict" => EventKind::Verdict,
        "frame_dropped" => EventKind::FrameDropped,
        "saturation" => EventKind::Saturation,
        "joint_limit" => EventKind::JointLimit,
        "hold" => EventKind::Hold,
        "stale" => EventKind::Stale,
        "safe_stop" => EventKind::SafeStop,
        _ => EventKind::Recording,
    }
}

/// The `/world` record of a world and the contact forces of its last period: food, fork
/// and spoon poses, the food's contacts and the spoon–plate force (rounded, see above).
pub fn world_sample(w: &World, c: &Contacts, t_ns: u64) -> WorldSample {
    let mut out = WorldSample::with_capacity(3, 6);
    fill_world_sample(&mut out, w, c, t_ns);
    out
}

/// [`world_sample`] written into `out` (emptied first): with a buffer that has room for 3
/// bodies and 6 contacts, as a recycled one has ([`recorder::RecordSink::spare_world`]), it
/// allocates nothing.
pub fn fill_world_sample(out: &mut WorldSample, w: &World, c: &Contacts, t_ns: u64) {
    let (spoon, _) = w.spoon();
    let contact = |a: &'static str, b: &'static str, f: f64| ContactForce {
        a: a.into(),
        b: b.into(),
        normal_force_n: force(f),
    };
    out.clear();
    out.t_ns = t_ns;
    out.bodies.extend([
        BodyPose {
            name: "food".into(),
            p: rounded(&w.food.p, POSITION_STEPS_PER_M),
            v: rounded(&w.food.v, VELOCITY_STEPS_PER_M_S),
        },
        BodyPose {
            name: "fork".into(),
            p: rounded(&w.fork.p, POSITION_STEPS_PER_M),
            v: rounded(&w.fork.v, VELOCITY_STEPS_PER_M_S),
        },
        BodyPose { name: "spoon".into(), p: rounded(&spoon, POSITION_STEPS_PER_M), v: [0.0; 3] },
    ]);
    out.contacts.extend([
        contact("food", "spoon", c.food_spoon_n),
        contact("food", "fork", c.food_fork_n),
        contact("food", "plate_a", c.food_plate_a_n),
        contact("food", "plate_b", c.food_plate_b_n),
        contact("food", "table", c.food_table_n),
        contact("spoon", "plate", c.spoon_plate_n),
    ]);
}

/// Queue capacity of a lock-step trial's recorder [records]: about 0.7 s of samples at 6
/// records per sample, or 6 ms of a lock-step trial running 100× real time. The trial waits
/// for room when the queue is full (no record is lost), so a longer queue buys nothing; a
/// short one keeps the ring (192 bytes a slot) and the `/world` records in flight within a
/// few hundred pages, which the trial's thread would otherwise fault in one by one: the
/// daemon's default of 16384 (3 MB, 3 s for a real-time loop that must never wait) cost a
/// lock-step trial ≈ 1500 page faults on its own thread (BENCHMARKS.md, Recording).
pub const LOCKSTEP_QUEUE_RECORDS: usize = 4096;

/// How long a lock-step trial's writer thread sleeps when it has emptied the queue [µs]. A
/// trial produces about 3 records per µs of its own time, so the daemon's 1 ms left up to
/// 3000 records queued whenever the trial ended during a sleep, which the file then waited
/// for: finishing took 1.3–1.5 ms instead of 0.5–0.6 ms (BENCHMARKS.md, Recording).
pub const LOCKSTEP_IDLE_SLEEP_US: u64 = 100;

/// Writes a trial to an MCAP file.
pub struct McapTrialSink {
    recorder: Option<Recorder>,
    sink: RecordSink,
    lost: u64,
    saturated: bool,
    at_limit: bool,
}

impl McapTrialSink {
    /// Starts the writer thread for `path` with the run's self-description.
    pub fn create(path: &Path, metadata: RunMetadata) -> Result<Self, StartError> {
        let config = RecorderConfig {
            queue_capacity: LOCKSTEP_QUEUE_RECORDS,
            idle_sleep_us: LOCKSTEP_IDLE_SLEEP_US,
            ..RecorderConfig::default()
        };
        let (recorder, sink) = Recorder::start(path, config, metadata)?;
        Ok(Self { recorder: Some(recorder), sink, lost: 0, saturated: false, at_limit: false })
    }

    fn push(&mut self, r: Record) {
        if !self.sink.push_blocking(r) {
            self.lost += 1;
        }
    }

    /// Drains the queue, closes the file and reports what was written. Records the writer
    /// refused (it failed) are counted in `lost`.
    pub fn finish(mut self) -> Result<(RecorderReport, u64), StopError> {
        let recorder = self.recorder.take().expect("finished once");
        let report = recorder.finish()?;
        Ok((report, self.lost))
    }
}

impl TrialSink for McapTrialSink {
    fn sample(&mut self, s: &Sample<'_>) {
        let t_ns = (s.t_s * 1e9).round() as u64;
        let st = s.step;
        let (m, sl) = (&s.report.master, &s.report.slave);
        let master = DeviceSample::from_estimates(
            t_ns,
            Device::Master,
            &st.est_m,
            &st.tau_ref_m,
            &m.tau_motor,
        );
        let slave = DeviceSample::from_estimates(
            t_ns,
            Device::Slave,
            &st.est_s,
            &st.tau_ref_s,
            &sl.tau_motor,
        );
        self.push(Record::Device(master));
        self.push(Record::Device(slave));
        self.push(Record::Command(CommandSample::from_applied(t_ns, &st.applied)));
        let mut world = self.sink.spare_world_or_new();
        fill_world_sample(&mut world, s.world, &s.report.contacts, t_ns);
        self.push(Record::World(world));
        if let Some(f) = s.state_frame {
            self.push(Record::StateFrame(f.into()));
        }
        if let Some(f) = s.command_frame {
            self.push(Record::CommandFrame(f.into()));
        }
        // Saturation and joint-limit episodes become events when they start.
        let sat = st.flags & bilateral::Flags::SATURATED != 0;
        if sat && !self.saturated {
            self.event(s.t_s, "saturation", "torque reference clipped to the saturation limit");
        }
        self.saturated = sat;
        let lim = st.flags & bilateral::Flags::JOINT_LIMIT != 0;
        if lim && !self.at_limit {
            self.event(s.t_s, "joint_limit", "a joint reached its limit");
        }
        self.at_limit = lim;
    }

    fn event(&mut self, t_s: f64, kind: &str, detail: &str) {
        let t_ns = (t_s * 1e9).round() as u64;
        let detail = if event_kind(kind) == EventKind::Recording && kind != "recording" {
            format!("{kind}: {detail}")
        } else {
            detail.to_owned()
        };
        self.push(Record::Event(EventRecord { t_ns, kind: event_kind(kind), detail }));
    }
}
