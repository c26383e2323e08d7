//! Records from the control side's values — the observers' estimates, bilateral's applied
//! command and frames — in one place, so every producer (the daemon's 1 kHz loop,
//! `sim_touch`'s trial sink) fills the same fields the same way. Plain copies: no allocation,
//! usable on the real-time thread.

use bilateral::{AppliedCommand, CommandFrame, StateFrame};
use dynamics::{Estimates, Vector3};

use crate::types::{CommandFrameRecord, CommandSample, Device, DeviceSample, StateFrameRecord};

impl DeviceSample {
    /// One device's sample: θ, θ̇, τres and τ̂dis from its estimates, the law's `tau_ref` and
    /// the `tau_motor` the motor got [N m].
    pub fn from_estimates(
        t_ns: u64,
        device: Device,
        e: &Estimates,
        tau_ref: &Vector3<f64>,
        tau_motor: &Vector3<f64>,
    ) -> Self {
        Self {
            t_ns,
            device,
            theta: e.theta.into(),
            dtheta: e.dtheta.into(),
            tau_res: e.tau_res.into(),
            tau_ref: (*tau_ref).into(),
            tau_dis: e.tau_dis.into(),
            tau_motor: (*tau_motor).into(),
        }
    }
}

impl CommandSample {
    /// The command the slave law used at `t_ns` (`/slave/command`).
    pub fn from_applied(t_ns: u64, a: &AppliedCommand) -> Self {
        Self {
            t_ns,
            source: a.source,
            theta: a.theta.into(),
            dtheta: a.dtheta.into(),
            tau: a.tau.into(),
        }
    }
}

impl From<&StateFrame> for StateFrameRecord {
    /// Every field but the reserved word.
    fn from(f: &StateFrame) -> Self {
        Self {
            seq: f.seq,
            time_ns: f.time_ns,
            episode: f.episode,
            mode: f.mode,
            flags: f.flags,
            slave: f.slave,
            master: f.master,
        }
    }
}

impl From<&CommandFrame> for CommandFrameRecord {
    /// Every field, `time_ns` the frame's own (the daemon records the time it received the
    /// frame instead: `CommandFrameRecord { time_ns, ..frame.into() }`).
    fn from(f: &CommandFrame) -> Self {
        Self { seq: f.seq, time_ns: f.time_ns, episode: f.episode, dims: f.dims, cmd: f.cmd }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frames' fields land in the records unchanged, bit for bit (NaN included).
    #[test]
    fn frames_become_records_field_by_field() {
        let mut cmd = [0.25; 9];
        cmd[4] = f64::NAN;
        let c = CommandFrame { seq: 7, time_ns: 20_000_000, episode: 3, dims: 6, cmd };
        let r = CommandFrameRecord::from(&c);
        assert_eq!((r.seq, r.time_ns, r.episode, r.dims), (7, 20_000_000, 3, 6));
        assert_eq!(r.cmd.map(f64::to_bits), cmd.map(f64::to_bits));
        let s = StateFrame {
            seq: 9,
            time_ns: 40_000_000,
            episode: 2,
            mode: 3,
            flags: 5,
            reserved: 0,
            slave: std::array::from_fn(|i| i as f64),
            master: std::array::from_fn(|i| -(i as f64)),
        };
        let r = StateFrameRecord::from(&s);
        assert_eq!((r.seq, r.time_ns, r.episode, r.mode, r.flags), (9, 40_000_000, 2, 3, 5));
        assert_eq!((r.slave, r.master), (s.slave, s.master));
    }

    /// A device sample keeps θ, θ̇, τres, τ̂dis of the estimates and the two torques apart.
    #[test]
    fn estimates_fill_the_device_sample() {
        let e = Estimates {
            theta: Vector3::new(0.1, 0.2, 0.3),
            dtheta: Vector3::new(1.0, 2.0, 3.0),
            tau_dis: Vector3::new(-1.0, -2.0, -3.0),
            tau_res: Vector3::new(0.01, 0.02, 0.03),
        };
        let s = DeviceSample::from_estimates(
            5,
            Device::Slave,
            &e,
            &Vector3::new(4.0, 5.0, 6.0),
            &Vector3::new(0.3, 0.3, 0.3),
        );
        assert_eq!((s.t_ns, s.device), (5, Device::Slave));
        assert_eq!(
            (s.theta, s.dtheta, s.tau_res),
            ([0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [0.01, 0.02, 0.03])
        );
        assert_eq!(
            (s.tau_dis, s.tau_ref, s.tau_motor),
            ([-1.0, -2.0, -3.0], [4.0, 5.0, 6.0], [0.3; 3])
        );
    }
}
