//! Fuzzing the MCAP reader and recovery path (issue 8, bad input): a small valid recording is
//! damaged at random — bit flips, cuts, zeroed or random byte ranges, a record length or
//! opcode overwritten with extreme values, chunks spliced out or duplicated, garbage appended
//! — and every entry point (`read_file`, `read_file_tolerant`, `inspect_file` in both modes,
//! `recover`) must return, without a panic and within a bound (no hang), a typed result. What a
//! reader accepts is consistent: the strict reader accepts only files whose messages the
//! tolerant reader also finds, and a recovered file always reads strictly.
//!
//! Fixed seed and case count (`BILATE_FUZZ_CASES` overrides the count, e.g. `make fuzz`), no
//! failure-persistence files: a failure prints the minimal input; keep it as a named test.

mod common;

use std::cell::Cell;
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

use common::write_all;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use recorder::synthetic::{Trial, TrialSpec};
use recorder::{ReadMode, RecorderConfig, inspect_file, read_file, read_file_tolerant, recover};

/// Case count in CI; `BILATE_FUZZ_CASES` overrides it.
const CASES: u32 = 64;
/// One case (six reads of a file of ~100 kB) takes milliseconds; this only catches a hang.
const HANG_BOUND: Duration = Duration::from_secs(60);

fn config() -> Config {
    let env = std::env::var("BILATE_FUZZ_CASES").ok().and_then(|v| v.parse().ok());
    let cases = env.unwrap_or(CASES);
    Config { cases, rng_seed: RngSeed::Fixed(8), failure_persistence: None, ..Config::default() }
}

/// One way of damaging a file; offsets and lengths are fractions of the file length.
#[derive(Debug, Clone)]
enum Damage {
    Flip {
        at: f64,
        bit: u8,
    },
    Cut {
        at: f64,
    },
    Fill {
        at: f64,
        len: usize,
        byte: u8,
    },
    Random {
        at: f64,
        bytes: Vec<u8>,
    },
    /// Overwrite 8 bytes (a record's length field sits 1 byte after its opcode).
    Length {
        at: f64,
        value: u64,
    },
    Splice {
        from: f64,
        to: f64,
        at: f64,
    },
    Append {
        bytes: Vec<u8>,
    },
}

fn damage() -> impl Strategy<Value = Damage> {
    let frac = 0.0..1.0f64;
    let extreme =
        prop_oneof![Just(u64::MAX), Just(u64::MAX / 2), Just(1u64 << 40), Just(0u64), any::<u64>()];
    prop_oneof![
        (frac.clone(), 0u8..8).prop_map(|(at, bit)| Damage::Flip { at, bit }),
        frac.clone().prop_map(|at| Damage::Cut { at }),
        (frac.clone(), 1usize..4096, any::<u8>()).prop_map(|(at, len, byte)| Damage::Fill {
            at,
            len,
            byte
        }),
        (frac.clone(), proptest::collection::vec(any::<u8>(), 1..64))
            .prop_map(|(at, bytes)| Damage::Random { at, bytes }),
        (frac.clone(), extreme).prop_map(|(at, value)| Damage::Length { at, value }),
        (frac.clone(), frac.clone(), frac.clone()).prop_map(|(from, to, at)| Damage::Splice {
            from,
            to,
            at
        }),
        proptest::collection::vec(any::<u8>(), 1..256).prop_map(|bytes| Damage::Append { bytes }),
    ]
}

fn apply(bytes: &mut Vec<u8>, d: &Damage) {
    let pos = |f: f64, len: usize| ((f * len as f64) as usize).min(len.saturating_sub(1));
    let len = bytes.len();
    if len == 0 {
        return;
    }
    match d {
        Damage::Flip { at, bit } => bytes[pos(*at, len)] ^= 1 << bit,
        Damage::Cut { at } => bytes.truncate(pos(*at, len)),
        Damage::Fill { at, len: n, byte } => {
            let start = pos(*at, len);
            let end = (start + n).min(len);
            bytes[start..end].fill(*byte);
        }
        Damage::Random { at, bytes: b } => {
            let start = pos(*at, len);
            for (i, v) in b.iter().enumerate().take(len - start) {
                bytes[start + i] = *v;
            }
        }
        Damage::Length { at, value } => {
            let start = pos(*at, len);
            for (i, v) in value.to_le_bytes().iter().enumerate().take(len - start) {
                bytes[start + i] = *v;
            }
        }
        Damage::Splice { from, to, at } => {
            let (a, b) = (pos(*from, len), pos(*to, len));
            let (a, b) = (a.min(b), a.max(b));
            let piece = bytes[a..b].to_vec();
            let at = pos(*at, bytes.len());
            bytes.splice(at..at, piece);
        }
        Damage::Append { bytes: b } => bytes.extend_from_slice(b),
    }
}

/// Every entry point on `path`, on a thread of its own so a hang fails the test instead of
/// stalling CI.
fn read_everything(path: &Path, out: &Path) -> Result<(), String> {
    let (path, out) = (path.to_path_buf(), out.to_path_buf());
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let strict = read_file(&path).map(|r| r.total_messages());
        let tolerant = read_file_tolerant(&path).map(|r| r.total_messages());
        let _ = inspect_file(&path, ReadMode::Strict);
        let inspected = inspect_file(&path, ReadMode::Tolerant).map(|i| i.total_messages());
        let recovered = recover(&path, &out).map(|r| r.messages_kept);
        let reread = recovered.as_ref().ok().map(|_| read_file(&out).map(|r| r.total_messages()));
        let _ = tx.send((strict.ok(), tolerant.ok(), inspected.ok(), recovered.ok(), reread));
    });
    let (strict, tolerant, inspected, recovered, reread) = match rx.recv_timeout(HANG_BOUND) {
        Ok(v) => v,
        Err(mpsc::RecvTimeoutError::Timeout) => return Err(format!("hang: > {HANG_BOUND:?}")),
        Err(mpsc::RecvTimeoutError::Disconnected) => return Err("a reader panicked".into()),
    };
    if let (Some(s), Some(t)) = (strict, tolerant) {
        if s != t {
            return Err(format!("strict read {s} messages, tolerant {t}"));
        }
    }
    if let (Some(t), Some(i)) = (tolerant, inspected) {
        if t > i {
            return Err(format!("tolerant decoded {t} messages, inspection saw {i}"));
        }
    }
    if let Some(kept) = recovered {
        match reread {
            Some(Ok(n)) if n == kept => {}
            other => return Err(format!("recovered {kept} messages, re-read {other:?}")),
        }
    }
    Ok(())
}

/// The small recording every case damages: 400 ms of samples in 8 KiB chunks.
fn intact(dir: &Path) -> Vec<u8> {
    let path = dir.join("intact.mcap");
    let spec = TrialSpec { duration_ms: 400, ..TrialSpec::default() };
    let small_chunks = RecorderConfig { chunk_size_bytes: 8 * 1024, ..Default::default() };
    write_all(&path, small_chunks, &Trial::records(spec));
    std::fs::read(&path).unwrap()
}

/// Found by this fuzzer (`make fuzz`, case 1309): one flipped bit turned a message-index
/// record's opcode (0x07) into a message's (0x05). Such a top-level "message" has no CRC;
/// `recover` used to copy it, writing a valid MCAP whose message did not decode. Unchecked
/// records now end a tolerant scan.
#[test]
fn a_flipped_opcode_is_not_recovered_as_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = intact(dir.path());
    apply(&mut bytes, &Damage::Flip { at: 0.520_240_811_574_851_8, bit: 1 });
    let path = dir.path().join("flipped.mcap");
    std::fs::write(&path, &bytes).unwrap();
    read_everything(&path, &dir.path().join("flipped-recovered.mcap")).unwrap();
}

#[test]
fn damaged_recordings_never_panic_or_hang_and_recovery_is_always_valid() {
    let dir = tempfile::tempdir().unwrap();
    let original = intact(dir.path());
    let intact = dir.path().join("intact.mcap");
    let total = read_file(&intact).unwrap().total_messages();
    assert!(total > 1000, "a few hundred ms of samples: {total} messages");

    let mut runner = TestRunner::new(config());
    let n = Cell::new(0u32);
    let strategy = proptest::collection::vec(damage(), 1..4);
    let result = runner.run(&strategy, |damages| {
        n.set(n.get() + 1);
        let n = n.get();
        let mut bytes = original.clone();
        for d in &damages {
            apply(&mut bytes, d);
        }
        let path = dir.path().join(format!("case-{n}.mcap"));
        let out = dir.path().join(format!("case-{n}-recovered.mcap"));
        std::fs::write(&path, &bytes).unwrap();
        let verdict = read_everything(&path, &out);
        let _ = std::fs::remove_file(&path);
        let _ = std::fs::remove_file(&out);
        verdict.map_err(TestCaseError::fail)
    });
    eprintln!("fuzz_read: {} damaged files read by 5 entry points each", n.get());
    if let Err(e) = result {
        panic!("{e}");
    }
}
