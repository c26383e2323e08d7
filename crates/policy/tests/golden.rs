//! The native LSTM's arithmetic does not depend on the machine: the shipped model
//! (`tests/data/golden/model`) gives, on the committed inputs, the committed outputs bit for
//! bit (`tests/data/golden/golden.json`, written once by `tests/data/golden/regenerate.py`).
//! A fused multiply-add, another summation order or a libm call in the step would move some
//! of the 450 values by an ulp and fail here on the machine where it happens.

use std::path::{Path, PathBuf};

use policy::NativePolicy;

#[derive(serde::Deserialize)]
struct Golden {
    model_outputs: ModelOutputs,
}

#[derive(serde::Deserialize)]
struct ModelOutputs {
    /// Slave states, one per step, from a fresh state.
    inputs: Vec<[f64; 9]>,
    /// The commands' f64 bit patterns as 16 hex digits.
    outputs: Vec<[String; 9]>,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn the_shipped_model_gives_the_golden_bits_for_50_steps() {
    let text = std::fs::read_to_string(root().join("tests/data/golden/golden.json"))
        .expect("tests/data/golden/golden.json");
    let golden: Golden = serde_json::from_str(&text).expect("golden.json parses");
    let ModelOutputs { inputs, outputs } = golden.model_outputs;
    assert_eq!((inputs.len(), outputs.len()), (50, 50));
    let mut policy = NativePolicy::load(root().join("tests/data/golden/model")).expect("model");
    for (step, (input, want)) in inputs.iter().zip(&outputs).enumerate() {
        let got = policy.step(input);
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            let w = u64::from_str_radix(w, 16).expect("16 hex digits");
            assert_eq!(g.to_bits(), w, "step {step} entry {k}: {g:e} vs {:e}", f64::from_bits(w));
        }
    }
}
