use std::{
    collections::{BTreeSet, HashSet},
    path::Path,
    sync::Mutex,
    thread::ThreadId,
};

use bilateral::{Method, Mode};

use super::*;
use crate::{
    Drive, PolicyTiming,
    recording::{partial_path, trial_metadata},
    run_trial,
};

/// A feedback law on the state it is fed (θ pulled a little ahead of the slave along
/// joint 1, with a recurrent term), so any mix-up of states between trials changes them.
#[derive(Default)]
struct Follow {
    memory: f64,
    calls: usize,
}

impl Policy for Follow {
    fn reset(&mut self) {
        *self = Self::default();
    }

    fn command(&mut self, s: &StateFrame) -> CommandFrame {
        self.calls += 1;
        self.memory = 0.9 * self.memory + 0.1 * s.slave[3];
        let mut cmd = [0.0; 9];
        cmd[0] = s.slave[0] + 0.02 + 0.01 * self.memory;
        cmd[1] = s.slave[1];
        cmd[2] = s.slave[2];
        CommandFrame { seq: s.seq, time_ns: s.time_ns, episode: s.episode, dims: 9, cmd }
    }
}

fn scenario(food: &str, duration_s: f64) -> Scenario {
    let text =
        format!("name = \"{food}\"\nduration_s = {duration_s:?}\n[food]\nname = \"{food}\"\n");
    Scenario::from_toml(&text, "test").expect("valid scenario")
}

fn autonomous() -> DriveSpec {
    DriveSpec::Autonomous { method: Method::Sm4ch, timing: PolicyTiming::default() }
}

fn trials<'a>(scenarios: &'a [Scenario], seeds: &[u64]) -> Vec<BatchTrial<'a>> {
    scenarios
        .iter()
        .zip(seeds)
        .map(|(scenario, &seed)| BatchTrial { scenario, seed, record: None })
        .collect()
}

fn recorded<'a>(scenario: &'a Scenario, seed: u64, out: &Path) -> BatchTrial<'a> {
    let metadata = trial_metadata(scenario, seed, "autonomous", "# test\n".into());
    BatchTrial { scenario, seed, record: Some(RecordTo { out: out.to_owned(), metadata }) }
}

fn files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

fn run(t: &[BatchTrial<'_>], threads: usize) -> Vec<TrialSummary> {
    let mut p = PerTrial::new((0..t.len()).map(|_| Follow::default()).collect());
    run_batch(t, autonomous(), &ControllerConfig::default(), threads, &mut p).unwrap()
}

/// A batch policy that records what it was shown, and fails or acts at a chosen round.
struct Watch<F: FnMut(usize) -> Result<(), String>> {
    inner: PerTrial<Follow>,
    /// Per round: which trials awaited an answer, and every trial's slave vector.
    rounds: Vec<(Vec<bool>, Vec<[f64; 9]>)>,
    at_round: F,
}

impl<F: FnMut(usize) -> Result<(), String>> BatchPolicy for Watch<F> {
    type Error = String;
    fn answer(&mut self, round: &mut Round<'_>) -> Result<(), String> {
        (self.at_round)(self.rounds.len())?;
        let asked = (0..round.len()).map(|i| round.frame(i).is_some()).collect();
        self.rounds.push((asked, round.slaves().copied().collect()));
        let Ok(()) = self.inner.answer(round);
        Ok(())
    }
}

fn watch<F: FnMut(usize) -> Result<(), String>>(n: usize, at_round: F) -> Watch<F> {
    let inner = PerTrial::new((0..n).map(|_| Follow::default()).collect());
    Watch { inner, rounds: Vec::new(), at_round }
}

#[test]
fn a_batch_gives_each_trial_what_it_gives_alone_in_input_order_on_any_thread_count() {
    let scenarios = [scenario("salad1", 0.6), scenario("pasta", 0.3), scenario("pingpong", 0.5)];
    let seeds = [1, 2, 3];
    let alone: Vec<TrialSummary> = scenarios
        .iter()
        .zip(seeds)
        .map(|(s, seed)| {
            let mut p = Follow::default();
            let timing = PolicyTiming::default();
            let drive = Drive::Autonomous { method: Method::Sm4ch, policy: &mut p, timing };
            run_trial(s, drive, seed, &ControllerConfig::default(), None).unwrap()
        })
        .collect();
    assert_eq!(
        alone.iter().map(|s| s.samples).collect::<Vec<_>>(),
        [600, 300, 500],
        "trials of different lengths"
    );
    let hashes: BTreeSet<u64> = alone.iter().map(|s| s.hash).collect();
    assert_eq!(hashes.len(), 3, "three different trajectories");
    let t = trials(&scenarios, &seeds);
    for threads in [1, 2, 3, 8, 0] {
        assert_eq!(run(&t, threads), alone, "{threads} threads");
    }
    let reversed: Vec<BatchTrial<'_>> = t.iter().rev().cloned().collect();
    let mut back = run(&reversed, 2);
    back.reverse();
    assert_eq!(back, alone, "the results follow the input order");
}

#[test]
fn every_period_shows_every_trial_and_asks_only_the_unfinished() {
    let scenarios = [scenario("salad1", 0.2), scenario("pasta", 0.1)];
    let t = trials(&scenarios, &[4, 5]);
    let mut w = watch(2, |_| Ok(()));
    run_batch(&t, autonomous(), &ControllerConfig::default(), 2, &mut w).unwrap();
    // 20 ms policy periods: 10 rounds in 0.2 s, the 0.1 s trial asked in the first 5.
    assert_eq!(w.rounds.len(), 10);
    for (k, (asked, slaves)) in w.rounds.iter().enumerate() {
        assert_eq!(asked, &[true, k < 5], "round {k}");
        if k >= 5 {
            assert_eq!(slaves[1], w.rounds[4].1[1], "an ended trial repeats its last state");
        }
    }
    let calls: Vec<usize> = w.inner.into_inner().iter().map(|p| p.calls).collect();
    assert_eq!(calls, [10, 5]);
}

#[test]
fn a_teleoperated_batch_needs_no_policy_and_an_empty_batch_is_empty() {
    let scenarios = [scenario("salad1", 0.2), scenario("salad1", 0.2)];
    let t = trials(&scenarios, &[3, 3]);
    let drive = DriveSpec::Teleop(Mode::Teleop4ch);
    let cfg = ControllerConfig::default();
    let both = run_batch(&t, drive, &cfg, 2, &mut NoPolicy).unwrap();
    let alone = run_trial(&scenarios[0], Drive::Teleop(Mode::Teleop4ch), 3, &cfg, None);
    assert_eq!(both, [alone.unwrap(); 2]);
    assert_eq!(run_batch(&[], drive, &cfg, 2, &mut NoPolicy).unwrap(), []);
}

#[test]
fn a_batch_records_each_trial_as_it_records_alone() {
    let dir = tempfile::tempdir().unwrap();
    let scenarios = [scenario("salad1", 0.3), scenario("pasta", 0.2)];
    let t = [
        recorded(&scenarios[0], 1, &dir.path().join("a.mcap")),
        recorded(&scenarios[1], 2, &dir.path().join("b.mcap")),
    ];
    let summaries = run(&t, 2);
    assert_eq!(files(dir.path()), ["a.mcap", "b.mcap"].map(String::from).into());
    // The same trial recorded alone (one TrialRecording) gives the same bytes.
    let alone = dir.path().join("alone.mcap");
    let mut rec = TrialRecording::create(&alone, t[1].record.clone().unwrap().metadata).unwrap();
    let mut p = Follow::default();
    let timing = PolicyTiming::default();
    let drive = Drive::Autonomous { method: Method::Sm4ch, policy: &mut p, timing };
    let cfg = ControllerConfig::default();
    let s = run_trial(&scenarios[1], drive, 2, &cfg, Some(rec.sink())).unwrap();
    rec.finish().unwrap();
    assert_eq!(s, summaries[1]);
    let bytes = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    assert_eq!(bytes("alone.mcap"), bytes("b.mcap"));
    let read = recorder::read_file(dir.path().join("a.mcap")).unwrap();
    assert_eq!(read.slave.len(), 300, "every 1 ms sample of the 0.3 s trial");
    assert_eq!(read.run.unwrap().seed, 1);
}

#[test]
fn a_failing_policy_discards_every_file_of_the_batch() {
    let dir = tempfile::tempdir().unwrap();
    let scenarios = [scenario("salad1", 0.3), scenario("pasta", 0.3)];
    let t = [
        recorded(&scenarios[0], 1, &dir.path().join("a.mcap")),
        recorded(&scenarios[1], 2, &dir.path().join("b.mcap")),
    ];
    let mut w = watch(2, |k| if k == 3 { Err("broken at round 3".into()) } else { Ok(()) });
    let e = run_batch(&t, autonomous(), &ControllerConfig::default(), 2, &mut w).unwrap_err();
    assert!(matches!(&e, BatchError::Policy(m) if m == "broken at round 3"), "{e}");
    assert_eq!(w.rounds.len(), 3);
    assert_eq!(files(dir.path()), BTreeSet::new(), "no half-written recording is left");
}

#[test]
fn a_recording_that_cannot_complete_is_discarded_alone() {
    let dir = tempfile::tempdir().unwrap();
    let scenarios = [scenario("salad1", 0.2), scenario("pasta", 0.2), scenario("orange", 0.2)];
    let out = |n: &str| dir.path().join(n);
    let t = [
        recorded(&scenarios[0], 1, &out("a.mcap")),
        recorded(&scenarios[1], 2, &out("b.mcap")),
        recorded(&scenarios[2], 3, &out("c.mcap")),
    ];
    // While the batch runs, something takes b.mcap's name (a directory): b cannot be
    // renamed into place at the end.
    let blocker = out("b.mcap");
    let mut w = watch(3, |k| {
        if k == 2 {
            std::fs::create_dir(&blocker).unwrap();
        }
        Ok(())
    });
    let e = run_batch(&t, autonomous(), &ControllerConfig::default(), 1, &mut w).unwrap_err();
    let BatchError::Record { index: 1, source: RecordError::Rename { out: o, partial, .. } } = &e
    else {
        panic!("{e}");
    };
    assert_eq!((o, partial), (&out("b.mcap"), &partial_path(&out("b.mcap"))));
    assert_eq!(files(dir.path()), ["a.mcap", "b.mcap", "c.mcap"].map(String::from).into());
    assert!(out("b.mcap").is_dir(), "b's partial recording was discarded, nothing else");
    assert_eq!(recorder::read_file(out("c.mcap")).unwrap().slave.len(), 200);
}

#[test]
fn an_existing_or_shared_output_is_refused_and_the_batch_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let s = [scenario("salad1", 0.2)];
    let out = |n: &str| dir.path().join(n);
    std::fs::write(out("b.mcap"), b"someone else's").unwrap();
    let cfg = ControllerConfig::default();
    for (second, what) in [("b.mcap", "exists"), ("a.mcap", "taken by trial 0")] {
        let t = [recorded(&s[0], 1, &out("a.mcap")), recorded(&s[0], 2, &out(second))];
        let mut p = PerTrial::new(vec![Follow::default(), Follow::default()]);
        let e = run_batch(&t, autonomous(), &cfg, 1, &mut p).unwrap_err();
        assert!(
            matches!(&e, BatchError::Record { index: 1, source: RecordError::Exists(p) }
                    if *p == out(second)),
            "{what}: {e}"
        );
        assert_eq!(files(dir.path()), ["b.mcap".to_owned()].into(), "{what}");
    }
    assert_eq!(std::fs::read(out("b.mcap")).unwrap(), b"someone else's");
}

#[test]
fn a_trial_that_cannot_be_set_up_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let s = [scenario("salad1", 0.2)];
    let t = [recorded(&s[0], 1, &dir.path().join("a.mcap"))];
    let hold_is_no_teleop = DriveSpec::Teleop(Mode::Hold);
    let cfg = ControllerConfig::default();
    let e = run_batch(&t, hold_is_no_teleop, &cfg, 1, &mut NoPolicy).unwrap_err();
    assert!(
        matches!(&e, BatchError::Trial { index: 0, source: TrialError::NotTeleop(_), .. }),
        "{e}"
    );
    assert_eq!(files(dir.path()), BTreeSet::new());
}

#[test]
fn the_thread_count_is_respected_and_clamped_to_the_trials() {
    assert_eq!(worker_threads(8, 1), 1);
    assert_eq!(worker_threads(1, 4), 1);
    assert_eq!(worker_threads(3, 8), 3, "never more threads than trials");
    assert_eq!(worker_threads(8, 4), 4);
    assert_eq!(worker_threads(4, 3), 2, "contiguous chunks of 2");
    let cores = std::thread::available_parallelism().map_or(1, |t| t.get());
    assert_eq!(worker_threads(cores, 0), cores, "0: one per core");
    assert!(worker_threads(64, 0) <= cores);
    for (n, threads) in [(6, 1), (6, 2), (6, 3), (3, 8), (5, 0), (1, 4)] {
        let seen = Mutex::new(HashSet::<ThreadId>::new());
        let mut items: Vec<usize> = (0..n).collect();
        for_each_chunked(&mut items, threads, |x| {
            *x *= 10;
            seen.lock().unwrap().insert(std::thread::current().id());
        });
        assert_eq!(items, (0..n).map(|x| 10 * x).collect::<Vec<_>>(), "each item once");
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen.len(), worker_threads(n, threads), "{n} items on {threads} threads");
        if worker_threads(n, threads) == 1 {
            assert_eq!(seen, [std::thread::current().id()].into(), "the calling thread");
        }
    }
}
