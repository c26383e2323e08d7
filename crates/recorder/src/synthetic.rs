//! A deterministic synthetic trial for tests and benchmarks: every channel, with the shape of
//! a real 4ch teleoperation recording (smooth joint motion, the slave trailing the master,
//! observer noise, saturation, the command equal to the master's state, the world's fork and
//! object with their contacts, frames every 20 ms, phase events and loop statistics every second). Same spec,
//! same records, bit for bit.

// Test data, not a simulated trajectory: its shape matters, not the last bits of its sin/cos.
#![allow(clippy::disallowed_methods)]

use std::borrow::Cow;

use crate::types::{
    BodyPose, CommandFrameRecord, CommandSample, CommandSource, ContactForce, Device, DeviceSample,
    EventKind, EventRecord, LoopStatsRecord, Percentiles, Record, StateFrameRecord, WorldSample,
};

/// The workspace's seeded generator (`dynamics::rng`; deterministic test data, cut offsets).
pub use dynamics::SplitMix64;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSpec {
    /// Length [ms] (one sample per ms). Default 7000.
    pub duration_ms: u64,
    /// Seed of phases, amplitudes and noise. Default 1.
    pub seed: u64,
    /// Time of the first sample [ns]. Default 0.
    pub start_ns: u64,
    /// World sample every this many ms (0: none). Default 1.
    pub world_every_ms: u64,
    /// State + command frame every this many ms (0: none). Default 20.
    pub frame_every_ms: u64,
    /// Phase event and loop statistics every this many ms (0: none). Default 1000.
    pub stats_every_ms: u64,
}

impl Default for TrialSpec {
    fn default() -> Self {
        Self {
            duration_ms: 7000,
            seed: 1,
            start_ns: 0,
            world_every_ms: 1,
            frame_every_ms: 20,
            stats_every_ms: 1000,
        }
    }
}

/// Iterator over the records of a synthetic trial, in push order: per ms the master sample,
/// the slave sample, the applied command, the world (if due), the frames (if due), an event
/// and loop statistics (if due).
#[derive(Debug, Clone)]
pub struct Trial {
    spec: TrialSpec,
    rng: SplitMix64,
    amp: [f64; 3],
    freq_hz: [f64; 3],
    phase: [f64; 3],
    k_ms: u64,
    pending: std::collections::VecDeque<Record>,
    prev_master: Option<DeviceSample>,
}

/// Torque limit of the synthetic motors [N m].
const TAU_MAX_NM: f64 = 0.35;
/// Lag of the slave behind the master [s].
const SLAVE_LAG_S: f64 = 0.004;

impl Trial {
    /// A trial generated from `spec`.
    pub fn new(spec: TrialSpec) -> Self {
        let mut rng = SplitMix64::new(spec.seed);
        let amp = [0.6, 0.4, 0.5].map(|a: f64| a * rng.range(0.8, 1.2));
        let freq_hz = [0.3, 0.45, 0.6].map(|f: f64| f * rng.range(0.8, 1.2));
        let phase = [0.0; 3].map(|_: f64| rng.range(0.0, std::f64::consts::TAU));
        Self {
            spec,
            rng,
            amp,
            freq_hz,
            phase,
            k_ms: 0,
            pending: Default::default(),
            prev_master: None,
        }
    }

    /// All records of the trial.
    pub fn records(spec: TrialSpec) -> Vec<Record> {
        Self::new(spec).collect()
    }

    fn device(&mut self, device: Device, t_s: f64, t_ns: u64) -> DeviceSample {
        let lag = if device == Device::Slave { SLAVE_LAG_S } else { 0.0 };
        let mut s = DeviceSample {
            t_ns,
            device,
            theta: [0.0; 3],
            dtheta: [0.0; 3],
            tau_res: [0.0; 3],
            tau_ref: [0.0; 3],
            tau_dis: [0.0; 3],
            tau_motor: [0.0; 3],
        };
        for j in 0..3 {
            let w = std::f64::consts::TAU * self.freq_hz[j];
            let arg = w * (t_s - lag) + self.phase[j];
            s.theta[j] = self.amp[j] * arg.sin() + 0.2 * j as f64;
            s.dtheta[j] = self.amp[j] * w * arg.cos() + self.rng.range(-1e-3, 1e-3);
            let contact = 0.08 * (0.7 * t_s + j as f64).sin().max(0.0);
            let sign = if device == Device::Master { 1.0 } else { -1.0 };
            s.tau_res[j] = sign * contact + self.rng.range(-2e-3, 2e-3);
            s.tau_dis[j] = s.tau_res[j] + 0.1 * (s.theta[j]).cos() + self.rng.range(-1e-3, 1e-3);
            s.tau_ref[j] = -0.5 * self.amp[j] * w * w * arg.sin() * 3e-3 + s.tau_dis[j];
            s.tau_motor[j] = s.tau_ref[j].clamp(-TAU_MAX_NM, TAU_MAX_NM);
        }
        s
    }

    fn fill(&mut self) {
        let k = self.k_ms;
        let t_ns = self.spec.start_ns + k * 1_000_000;
        let t_s = k as f64 * 1e-3;
        let master = self.device(Device::Master, t_s, t_ns);
        let slave = self.device(Device::Slave, t_s, t_ns);
        // 4ch: the slave follows the master state of the previous sample.
        let cmd_src = self.prev_master.unwrap_or(master);
        self.pending.push_back(Record::Device(master));
        self.pending.push_back(Record::Device(slave));
        self.pending.push_back(Record::Command(CommandSample {
            t_ns,
            source: CommandSource::Master,
            theta: cmd_src.theta,
            dtheta: cmd_src.dtheta,
            tau: cmd_src.tau_res.map(|x| -x),
        }));
        self.prev_master = Some(master);
        if self.spec.world_every_ms > 0 && k % self.spec.world_every_ms == 0 {
            let tip = |s: &DeviceSample| {
                [0.1 * s.theta[0].cos(), 0.1 * s.theta[0].sin(), 0.05 + 0.1 * s.theta[1].sin()]
            };
            let tip_v = |s: &DeviceSample| {
                [
                    -0.1 * s.theta[0].sin() * s.dtheta[0],
                    0.1 * s.theta[0].cos() * s.dtheta[0],
                    0.1 * s.theta[1].cos() * s.dtheta[1],
                ]
            };
            let held = (k / 1000) % 2 == 1;
            let obj_p = if held {
                let p = tip(&slave);
                [p[0], p[1], p[2] - 0.01]
            } else {
                [0.12, 0.0, 0.02]
            };
            let obj_v = if held { tip_v(&slave) } else { [0.0; 3] };
            let mut contacts = vec![ContactForce {
                a: Cow::Borrowed("object"),
                b: Cow::Borrowed(if held { "spoon" } else { "plate_a" }),
                normal_force_n: 0.05 + 0.01 * (t_s * 3.0).sin().abs(),
            }];
            if !held && (k / 500) % 2 == 0 {
                contacts.push(ContactForce {
                    a: Cow::Borrowed("fork"),
                    b: Cow::Borrowed("object"),
                    normal_force_n: 0.3 * (t_s * 2.0).sin().abs(),
                });
            }
            self.pending.push_back(Record::World(WorldSample {
                t_ns,
                bodies: vec![
                    BodyPose {
                        name: Cow::Borrowed("fork"),
                        p: [0.15, 0.05 * (t_s * 0.5).sin(), 0.06],
                        v: [0.0, 0.025 * (t_s * 0.5).cos(), 0.0],
                    },
                    BodyPose { name: Cow::Borrowed("object"), p: obj_p, v: obj_v },
                ],
                contacts,
            }));
        }
        if self.spec.frame_every_ms > 0 && k % self.spec.frame_every_ms == 0 {
            let seq = k / self.spec.frame_every_ms;
            let pack = |s: &DeviceSample| bilateral::nine(s.theta, s.dtheta, s.tau_res);
            self.pending.push_back(Record::StateFrame(StateFrameRecord {
                seq,
                time_ns: t_ns,
                episode: 0,
                mode: 1,
                flags: 0,
                slave: pack(&slave),
                master: pack(&master),
            }));
            self.pending.push_back(Record::CommandFrame(CommandFrameRecord {
                seq,
                time_ns: t_ns,
                episode: 0,
                dims: 9,
                cmd: pack(&master),
            }));
        }
        if self.spec.stats_every_ms > 0 && k % self.spec.stats_every_ms == 0 {
            let phase = k / self.spec.stats_every_ms;
            self.pending.push_back(Record::Event(EventRecord {
                t_ns,
                kind: EventKind::Phase,
                detail: format!(
                    "phase {phase}: {}",
                    ["reach", "scoop", "transport"][(phase % 3) as usize]
                ),
            }));
            let jitter = self.rng.range(0.0, 5.0);
            self.pending.push_back(Record::LoopStats(LoopStatsRecord {
                t_ns,
                wakeup_latency_us: Percentiles {
                    p50: 4.0 + jitter,
                    p99: 20.0 + jitter,
                    max: 45.0 + 2.0 * jitter,
                },
                loop_duration_us: Percentiles { p50: 12.0, p99: 18.5, max: 30.25 },
                overruns: 0,
                samples: self.spec.stats_every_ms,
            }));
        }
        self.k_ms += 1;
    }
}

impl Iterator for Trial {
    type Item = Record;

    fn next(&mut self) -> Option<Record> {
        if self.pending.is_empty() && self.k_ms < self.spec.duration_ms {
            self.fill();
        }
        self.pending.pop_front()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Same spec, same records; a different seed changes the values.
    #[test]
    fn trial_is_deterministic_and_seeded() {
        let spec = TrialSpec { duration_ms: 50, ..Default::default() };
        assert_eq!(Trial::records(spec.clone()), Trial::records(spec.clone()));
        let other = Trial::records(TrialSpec { seed: 2, ..spec.clone() });
        assert_ne!(Trial::records(spec), other);
    }

    /// One master and one slave sample per ms, at t = k ms.
    #[test]
    fn one_sample_per_device_per_ms() {
        let recs = Trial::records(TrialSpec { duration_ms: 100, ..Default::default() });
        for dev in Device::ALL {
            let ts: Vec<u64> = recs
                .iter()
                .filter_map(|r| match r {
                    Record::Device(s) if s.device == dev => Some(s.t_ns),
                    _ => None,
                })
                .collect();
            assert_eq!(ts, (0..100).map(|k| k * 1_000_000).collect::<Vec<_>>());
        }
    }
}
