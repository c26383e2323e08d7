//! Recording a lock-step trial to MCAP (feature `record`): a `TrialSink` that turns every
//! 1 ms sample into the channels of `docs/recording-spec.md`. The writer runs on its own
//! thread (`recorder::Recorder`); the trial hands records over the bounded queue and waits
//! for room when it is full, because a lock-step trial must not lose data. Device, command and
//! frame records are built by recorder's own conversions (`DeviceSample::from_estimates`,
//! `CommandSample::from_applied`, `From<&StateFrame>`, `From<&CommandFrame>`), the ones the
//! daemon uses; only the `/world` sample is this crate's.

use std::path::Path;

use recorder::{
    CommandSample, Device, DeviceSample, EventKind, EventRecord, PACKED_WORLD_VALUES,
    PackedWorldSample, Record, RecordSink, Recorder, RecorderConfig, RecorderReport, RunMetadata,
    StartError, StopError, WorldLayout, WorldSample,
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
    // Below 2⁵¹ quanta, x + 1.5·2⁵² quanta has a unit in the last place of exactly one quantum,
    // so the addition rounds x to the grid (ties to even) and the subtraction is exact: two
    // additions instead of `round` (a library call on the x86-64 baseline, ≈ 3 % of a recorded
    // trial for the 21 numbers of a sample; BENCHMARKS.md, Recording). `copysign` keeps the
    // sign of a zero as rounding does.
    let magic = 1.5 * TWO_POW_52 / steps_per_unit;
    if x.abs() < 0.5 * TWO_POW_52 / steps_per_unit {
        ((x + magic) - magic).copysign(x)
    } else {
        (x * steps_per_unit).round_ties_even() / steps_per_unit // NaN, ±∞, huge values
    }
}

/// 2⁵²: from here on every double is an integer.
const TWO_POW_52: f64 = 4_503_599_627_370_496.0;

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
/// allocates nothing. It is [`packed_world_sample`] unpacked, so both paths write the same.
pub fn fill_world_sample(out: &mut WorldSample, w: &World, c: &Contacts, t_ns: u64) {
    packed_world_sample(w, c, t_ns).unpack_into(out);
}

/// The serving world's `/world` layout: food, fork and spoon (the spoon without a velocity),
/// the food's contacts and the spoon–plate force, in this order.
pub static SERVING_WORLD_LAYOUT: WorldLayout = WorldLayout {
    bodies: &[("food", true), ("fork", true), ("spoon", false)],
    contacts: &[
        ("food", "spoon"),
        ("food", "fork"),
        ("food", "plate_a"),
        ("food", "plate_b"),
        ("food", "table"),
        ("spoon", "plate"),
    ],
};

const _: () = assert!(SERVING_WORLD_LAYOUT.values() == PACKED_WORLD_VALUES);

/// [`world_sample`] as a [`PackedWorldSample`] of [`SERVING_WORLD_LAYOUT`]: the same numbers,
/// moved to the writer inline instead of in a heap buffer (what a lock-step trial records).
pub fn packed_world_sample(w: &World, c: &Contacts, t_ns: u64) -> PackedWorldSample {
    let (spoon, _) = w.spoon();
    // Built directly, not through `PackedWorldSample::new`: the layout's size is checked once,
    // at compile time (below), instead of in every 1 ms sample.
    let mut out = PackedWorldSample {
        t_ns,
        layout: &SERVING_WORLD_LAYOUT,
        values: [0.0; PACKED_WORLD_VALUES],
    };
    let x = &mut out.values;
    for i in 0..3 {
        x[i] = quantized(w.food.p[i], POSITION_STEPS_PER_M);
        x[3 + i] = quantized(w.food.v[i], VELOCITY_STEPS_PER_M_S);
        x[6 + i] = quantized(w.fork.p[i], POSITION_STEPS_PER_M);
        x[9 + i] = quantized(w.fork.v[i], VELOCITY_STEPS_PER_M_S);
        x[12 + i] = quantized(spoon[i], POSITION_STEPS_PER_M);
    }
    x[15..].copy_from_slice(&[
        force(c.food_spoon_n),
        force(c.food_fork_n),
        force(c.food_plate_a_n),
        force(c.food_plate_b_n),
        force(c.food_table_n),
        force(c.spoon_plate_n),
    ]);
    out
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
            // Its world goes as `PackedWorldSample`s: no heap buffers to recycle.
            spare_world_buffers: Some(0),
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
        self.push(Record::PackedWorld(packed_world_sample(s.world, &s.report.contacts, t_ns)));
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

#[cfg(test)]
mod tests {
    use super::{FORCE_STEPS_PER_N, POSITION_STEPS_PER_M, quantized};

    /// Bit for bit the nearest multiple of the quantum, ties to even: on halves of both signs
    /// and their neighbours, −0.0, subnormals, the 2⁵¹-quanta boundary of the fast path,
    /// NaN, ±∞, the largest doubles and a sweep of ordinary values.
    #[test]
    fn quantized_is_the_nearest_multiple_of_the_quantum_ties_to_even() {
        for steps in [POSITION_STEPS_PER_M, FORCE_STEPS_PER_N] {
            let q = 1.0 / steps;
            let edge = 2f64.powi(51) * q;
            let mut xs = vec![
                0.0,
                -0.0,
                5e-324,
                -5e-324,
                edge,
                -edge,
                f64::from_bits(edge.to_bits() - 1),
                edge + 0.5 * q,
                2.0 * edge + q,
                f64::MAX,
                f64::MIN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NAN,
            ];
            for k in -4000..4000 {
                let x = k as f64 * 0.5 * q; // every other one a tie
                xs.extend([x, f64::from_bits(x.to_bits() ^ 1)]);
                xs.push(k as f64 * 1.234_567_890_123e-3 * 2f64.powi(k % 40));
            }
            for x in xs {
                let (got, want) = (quantized(x, steps), (x * steps).round_ties_even() / steps);
                assert!(
                    got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                    "{x:e}: {got:e} vs {want:e}"
                );
            }
        }
    }
}
