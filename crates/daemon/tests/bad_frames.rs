//! Issue test 4: a client sends, for each state, one bad frame (NaN, out of range, wrong
//! dims, unknown seq, wrong episode, in turn) and then a good one. Every bad frame is
//! dropped and counted by kind in the status; none is ever applied: the applied command
//! channel (/slave/command) only ever shows the good command, and only finite values.

mod common;

use std::time::{Duration, Instant};

use bilateral::CommandFrame;
use common::{Daemon, LONG, TARGET};
use ipc::PolicyClient;
use recorder::{CommandSource, EventKind, read_file};

#[derive(Default, Debug)]
struct Sent {
    good: u64,
    nan: u64,
    range: u64,
    dims: u64,
    seq: u64,
    episode: u64,
}

const BAD_THETA: [f64; 3] = [0.55, 0.45, 0.35];

fn answer(client: &PolicyClient, states: u64) -> Sent {
    let mut sent = Sent::default();
    let start = Instant::now();
    let mut answered = 0;
    while answered < states {
        assert!(start.elapsed() < LONG, "no states");
        let Some(s) = client.next_state() else {
            std::thread::sleep(Duration::from_micros(200));
            continue;
        };
        let mut bad = CommandFrame {
            seq: s.seq,
            time_ns: s.time_ns,
            episode: s.episode,
            dims: 9,
            cmd: [0.0; 9],
        };
        bad.cmd[..3].copy_from_slice(&BAD_THETA);
        match answered % 5 {
            0 => {
                bad.cmd[4] = f64::NAN;
                sent.nan += 1;
            }
            1 => {
                bad.cmd[0] = 3.0; // far outside θ1's ±0.98 rad
                sent.range += 1;
            }
            2 => {
                bad.dims = 7;
                sent.dims += 1;
            }
            3 => {
                bad.seq += 1000;
                sent.seq += 1;
            }
            _ => {
                bad.episode += 1;
                sent.episode += 1;
            }
        }
        assert!(client.send(&bad));
        let mut good = CommandFrame {
            seq: s.seq,
            time_ns: s.time_ns,
            episode: s.episode,
            dims: 9,
            cmd: [0.0; 9],
        };
        good.cmd[..3].copy_from_slice(&TARGET);
        assert!(client.send(&good));
        sent.good += 1;
        answered += 1;
    }
    sent
}

#[test]
fn nan_and_out_of_range_frames_are_dropped_counted_and_never_applied() {
    let mut d = Daemon::start("badframes", "autonomous", "", None);
    let client = PolicyClient::open(&d.prefix, LONG).expect("daemon services");
    let sent = answer(&client, 50);
    let st = d.wait_for("all frames handled", |s| s.commands_received >= 2 * sent.good);
    d.signal(libc::SIGTERM);
    let exit = d.wait_exit(LONG);
    assert!(exit.status.success(), "{}", exit.stderr);

    assert_eq!(st.commands_received, 2 * sent.good, "no frame lost in IPC");
    assert_eq!(st.commands_accepted, sent.good);
    assert_eq!(st.dropped_invalid, sent.nan + sent.range + sent.dims, "{sent:?} vs {st:?}");
    assert_eq!(st.dropped_unknown_seq, sent.seq);
    assert_eq!(st.dropped_episode, sent.episode);
    assert_eq!(st.dropped_old_seq, 0);

    let rec = read_file(&d.recordings()[0]).unwrap();
    assert_eq!(rec.command_frames.len() as u64, 2 * sent.good, "every received frame is logged");
    assert!(
        rec.command_frames.iter().any(|c| c.cmd[4].is_nan()),
        "the NaN frame reached the daemon"
    );
    let policy: Vec<_> =
        rec.commands.iter().filter(|c| c.source == CommandSource::Policy).collect();
    assert!(policy.len() > 500, "the good commands drove the slave ({} samples)", policy.len());
    for c in &rec.commands {
        let all = c.theta.iter().chain(&c.dtheta).chain(&c.tau);
        assert!(all.clone().all(|v| v.is_finite()), "non-finite applied command {c:?}");
        assert_ne!(c.theta, BAD_THETA, "a dropped frame was applied at {}", c.t_ns);
        if c.source == CommandSource::Policy {
            assert_eq!(c.theta, TARGET);
        }
    }
    assert!(rec.events.iter().any(|e| e.kind == EventKind::FrameDropped), "frame_dropped events");
}
