//! Shared helpers of the recorder's integration tests.
#![allow(dead_code)]

use std::io::{self, Write};
use std::path::Path;
use std::process::Command;
use std::sync::{Arc, Condvar, Mutex};

use recorder::{
    CommandFrameRecord, CommandSample, DeviceSample, EventRecord, LoopStatsRecord, McapSink,
    Record, RecorderConfig, Recording, RunMetadata, StateFrameRecord, Summary, WorldSample,
};

/// The run metadata every test writes.
pub fn metadata() -> RunMetadata {
    RunMetadata {
        seed: 42,
        method: "4ch".into(),
        mode: "teleop".into(),
        scenario_name: "salad1-trained".into(),
        code_version: "0.1.0-test".into(),
        period_s: 0.001,
        scenario_toml: "[scenario]\nname = \"salad1-trained\"\nfood = \"salad1\"\n# ünïcode ✓\n"
            .into(),
        config_toml: "[recorder]\nchunk_size_bytes = 1048576\n\n[control]\nkp = 121.0\n".into(),
        extra: [("backend".to_string(), "sim".to_string())].into(),
    }
}

/// Writes `records` with a synchronous sink and finishes it.
pub fn write_all(path: &Path, config: RecorderConfig, records: &[Record]) -> Summary {
    let mut sink = McapSink::create(path, config, metadata()).expect("create");
    for r in records {
        sink.write(r).expect("write");
    }
    sink.finish().expect("finish")
}

/// The input split per channel, in order (what a reader should give back).
#[derive(Debug, Default)]
pub struct PerChannel {
    pub master: Vec<DeviceSample>,
    pub slave: Vec<DeviceSample>,
    pub commands: Vec<CommandSample>,
    pub state_frames: Vec<StateFrameRecord>,
    pub command_frames: Vec<CommandFrameRecord>,
    pub world: Vec<WorldSample>,
    pub events: Vec<EventRecord>,
    pub loop_stats: Vec<LoopStatsRecord>,
}

pub fn per_channel(records: &[Record]) -> PerChannel {
    let mut p = PerChannel::default();
    for r in records {
        match r {
            Record::Device(s) => match s.device {
                recorder::Device::Master => p.master.push(*s),
                recorder::Device::Slave => p.slave.push(*s),
            },
            Record::Command(c) => p.commands.push(*c),
            Record::StateFrame(f) => p.state_frames.push(*f),
            Record::CommandFrame(f) => p.command_frames.push(*f),
            Record::World(w) => p.world.push(w.clone()),
            Record::PackedWorld(w) => p.world.push(w.unpack()),
            Record::Event(e) => p.events.push(e.clone()),
            Record::LoopStats(l) => p.loop_stats.push(*l),
        }
    }
    p
}

/// Bit-exact comparison key: `Debug` prints every `f64` as its shortest round-trip decimal,
/// which is unique per value and keeps the sign of zero, so equal keys mean equal bits
/// (plain `==` on f64 would equate 0.0 and -0.0).
pub fn key<T: std::fmt::Debug>(v: &T) -> String {
    format!("{v:?}")
}

/// Whether two slices hold the same values, bit for bit.
pub fn same<T: std::fmt::Debug>(a: &[T], b: &[T]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(a, b)| key(a) == key(b))
}

/// Whether `a` is a prefix of `b`, bit for bit.
pub fn is_prefix<T: std::fmt::Debug>(a: &[T], b: &[T]) -> bool {
    a.len() <= b.len() && same(a, &b[..a.len()])
}

/// Asserts that `rec` holds exactly `want`, value bits included, channel by channel.
pub fn assert_same_content(rec: &Recording, want: &PerChannel) {
    assert_eq!(rec.master.len(), want.master.len(), "master samples");
    assert_eq!(rec.slave.len(), want.slave.len(), "slave samples");
    assert!(same(&rec.master, &want.master), "master values differ");
    assert!(same(&rec.slave, &want.slave), "slave values differ");
    assert!(same(&rec.commands, &want.commands), "commands differ");
    assert!(same(&rec.world, &want.world), "world differs");
    assert!(same(&rec.state_frames, &want.state_frames), "state frames differ");
    assert!(same(&rec.command_frames, &want.command_frames), "command frames differ");
    assert!(same(&rec.events, &want.events), "events differ");
    assert!(same(&rec.loop_stats, &want.loop_stats), "loop stats differ");
    assert_eq!(rec.unpaired_device_messages, 0);
}

/// A writer that accepts `limit` bytes, then fails like a full disk (ENOSPC), writing a
/// partial buffer up to the limit first.
pub struct FailAfter {
    pub inner: std::fs::File,
    pub remaining: usize,
}

impl Write for FailAfter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.remaining == 0 {
            return Err(io::Error::from_raw_os_error(28)); // ENOSPC
        }
        let n = buf.len().min(self.remaining);
        let n = self.inner.write(&buf[..n])?;
        self.remaining -= n;
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// An opener whose files fail after `limit` bytes.
pub fn failing_opener(limit: usize) -> recorder::Opener {
    Box::new(move |path: &Path| {
        Ok(Box::new(FailAfter { inner: std::fs::File::create(path)?, remaining: limit })
            as Box<dyn Write + Send>)
    })
}

/// A gate a writer waits at while it is closed.
#[derive(Clone, Default)]
pub struct Gate(Arc<(Mutex<bool>, Condvar)>);

impl Gate {
    pub fn close(&self) {
        *self.0.0.lock().unwrap() = true;
    }
    pub fn open(&self) {
        *self.0.0.lock().unwrap() = false;
        self.0.1.notify_all();
    }
    fn wait(&self) {
        let mut closed = self.0.0.lock().unwrap();
        while *closed {
            closed = self.0.1.wait(closed).unwrap();
        }
    }
}

/// A file writer that blocks while `gate` is closed.
pub struct GatedFile {
    pub inner: std::fs::File,
    pub gate: Gate,
}

impl Write for GatedFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.gate.wait();
        self.inner.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

pub fn gated_opener(gate: Gate) -> recorder::Opener {
    Box::new(move |path: &Path| {
        Ok(Box::new(GatedFile { inner: std::fs::File::create(path)?, gate: gate.clone() })
            as Box<dyn Write + Send>)
    })
}

/// A Python with the `mcap` package ($BILATE_PYTHON, else `python3`), if there is one.
pub fn python_with_mcap() -> Option<String> {
    let exe = std::env::var("BILATE_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&exe)
        .args(["-c", "import mcap"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    ok.then_some(exe)
}

/// Message count of `path` as Python's `mcap` reader sees it, with CRC validation.
pub fn python_message_count(python: &str, path: &Path) -> u64 {
    let script = r#"
import sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, validate_crcs=True)
    summary = reader.get_summary()
    n = sum(1 for _ in reader.iter_messages())
    assert summary is not None and summary.statistics.message_count == n, "summary mismatch"
print(n)
"#;
    let out = Command::new(python).args(["-c", script]).arg(path).output().expect("run python");
    assert!(
        out.status.success(),
        "python mcap reader failed on {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
}
