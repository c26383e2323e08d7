//! Parity with torch: the native policy's commands equal `bilate.policy.Policy`'s (torch) to
//! < 1e-5 (max abs, raw units) over 1000 steps with carried state and one reset, for SM-4CH
//! (absolute and residual), SS-4CH and SM-w/o-Force (residual).
//!
//! The reference comes from `python/train/tests/fixtures/policy_parity.py`, run with the
//! project venv (`$BILATE_PYTHON`, else `<repo>/.venv/bin/python`). Without that interpreter the
//! test prints why and passes (CI has the venv: `make -f mk/python.mk venv`).

use std::path::{Path, PathBuf};
use std::process::Command;

use policy::NativePolicy;

const TOLERANCE: f64 = 1e-5;

#[derive(serde::Deserialize)]
struct Record {
    model: String,
    reset_at: Vec<usize>,
    inputs: Vec<[f64; 9]>,
    outputs: Vec<[f64; 9]>,
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("repo root")
}

fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("BILATE_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = repo_root().join(".venv/bin/python");
    venv.is_file().then_some(venv)
}

#[test]
fn native_policy_matches_torch_over_1000_steps() {
    let Some(python) = python() else {
        eprintln!(
            "SKIPPED parity test: no Python venv at {}/.venv (run `make -f mk/python.mk venv`) \
             and BILATE_PYTHON is unset",
            repo_root().display()
        );
        return;
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let script = repo_root().join("python/train/tests/fixtures/policy_parity.py");
    let run = Command::new(&python)
        .arg(&script)
        .arg(dir.path())
        .env("OMP_NUM_THREADS", "1")
        .output()
        .expect("run the parity fixture");
    assert!(
        run.status.success(),
        "{} {} failed:\n{}",
        python.display(),
        script.display(),
        String::from_utf8_lossy(&run.stderr)
    );
    let cases: Vec<String> =
        String::from_utf8(run.stdout).expect("utf-8").lines().map(str::to_owned).collect();
    assert_eq!(cases.len(), 4, "fixture cases: {cases:?}");
    for case in cases {
        let text = std::fs::read(dir.path().join(format!("{case}.json"))).expect("record");
        let record: Record = serde_json::from_slice(&text).expect("record JSON");
        let mut policy = NativePolicy::load(dir.path().join(&record.model)).expect("load model");
        assert_eq!(record.inputs.len(), 1000);
        let (mut worst, mut worst_step) = (0.0f64, 0);
        let mut spread = 0.0f64;
        for (k, (x, expected)) in record.inputs.iter().zip(&record.outputs).enumerate() {
            if record.reset_at.contains(&k) {
                policy.reset();
            }
            let got = policy.step(x);
            for (g, e) in got.iter().zip(expected) {
                let err = (g - e).abs();
                if err > worst {
                    (worst, worst_step) = (err, k);
                }
                spread = spread.max(e.abs());
            }
        }
        eprintln!(
            "{case}: max abs error {worst:.3e} (step {worst_step}), max |output| {spread:.3}"
        );
        assert!(worst < TOLERANCE, "{case}: max abs error {worst:e} at step {worst_step}");
        // The comparison means something only if the outputs move.
        assert!(spread > 0.1, "{case}: outputs are all near zero");
    }
}
