//! Synthetic model folders for tests and benchmarks: seeded random weights and statistics,
//! written in the export format (`model.json` + `model.safetensors`) without Python.

use std::path::Path;

use safetensors::{Dtype, tensor::TensorView};

use crate::header::{
    FORMAT, FORMAT_VERSION, GATE_ORDER, HEADER_FILE, Method, WEIGHTS_DTYPE, WEIGHTS_FILE,
    model_dims,
};

/// The workspace's seeded generator (`dynamics::rng`): the same seed gives the same model.
pub use dynamics::SplitMix64;

/// What to write.
#[derive(Debug, Clone)]
pub struct SyntheticModel {
    /// Method (sets the dims).
    pub method: Method,
    /// "absolute" or "residual".
    pub target: &'static str,
    /// LSTM units per layer.
    pub hidden_size: usize,
    /// LSTM layers.
    pub num_layers: usize,
    /// Seed of weights and statistics.
    pub seed: u64,
}

impl SyntheticModel {
    /// The paper's size (2 × 50) for `method`.
    pub fn paper(method: Method, target: &'static str, seed: u64) -> Self {
        Self { method, target, hidden_size: 50, num_layers: 2, seed }
    }

    /// The model.json object this model gets.
    pub fn header_json(&self, rng: &mut SplitMix64) -> serde_json::Value {
        let dims = model_dims(self.method);
        let mut norm = |spread: f64| {
            let offset: Vec<f64> = (0..dims).map(|_| 0.5 * rng.symmetric()).collect();
            let scale: Vec<f64> =
                (0..dims).map(|_| spread * (1.0 + 0.5 * rng.symmetric())).collect();
            serde_json::json!({"kind": "minmax", "offset": offset, "scale": scale})
        };
        let (input, target) = (norm(1.0), norm(0.2));
        serde_json::json!({
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "method": self.method.name(),
            "target": self.target,
            "input_dim": dims,
            "output_dim": dims,
            "period_s": 0.02,
            "horizon_s": 0.02,
            "hidden_size": self.hidden_size,
            "num_layers": self.num_layers,
            "gate_order": GATE_ORDER,
            "weights_file": WEIGHTS_FILE,
            "weights_dtype": WEIGHTS_DTYPE,
            "normalization": {"input": input, "target": target},
            "training": {"synthetic": true, "seed": self.seed},
            "code_version": env!("CARGO_PKG_VERSION"),
        })
    }

    /// Tensors (name, shape, f32 values) with PyTorch's default init range ±1/√H.
    pub fn tensors(&self, rng: &mut SplitMix64) -> Vec<(String, Vec<usize>, Vec<f32>)> {
        let (h, dims) = (self.hidden_size, model_dims(self.method));
        let bound = 1.0 / (h as f64).sqrt();
        let mut fill =
            |n: usize| (0..n).map(|_| (bound * rng.symmetric()) as f32).collect::<Vec<_>>();
        let mut out = Vec::new();
        for k in 0..self.num_layers {
            let d_k = if k == 0 { dims } else { h };
            out.push((format!("lstm.weight_ih_l{k}"), vec![4 * h, d_k], fill(4 * h * d_k)));
            out.push((format!("lstm.weight_hh_l{k}"), vec![4 * h, h], fill(4 * h * h)));
            out.push((format!("lstm.bias_ih_l{k}"), vec![4 * h], fill(4 * h)));
            out.push((format!("lstm.bias_hh_l{k}"), vec![4 * h], fill(4 * h)));
        }
        out.push(("head.weight".into(), vec![dims, h], fill(dims * h)));
        out.push(("head.bias".into(), vec![dims], fill(dims)));
        out
    }

    /// Writes `dir/model.json` and `dir/model.safetensors` (creating `dir`).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let mut rng = SplitMix64::new(self.seed);
        let header = self.header_json(&mut rng);
        let tensors = self.tensors(&mut rng);
        std::fs::create_dir_all(dir)?;
        write_safetensors(&dir.join(WEIGHTS_FILE), &tensors)?;
        let text = serde_json::to_string_pretty(&header).map_err(std::io::Error::other)?;
        std::fs::write(dir.join(HEADER_FILE), text)
    }
}

/// Writes f32 tensors (name, shape, values) as a safetensors file.
pub fn write_safetensors(
    path: &Path,
    tensors: &[(String, Vec<usize>, Vec<f32>)],
) -> std::io::Result<()> {
    let bytes: Vec<Vec<u8>> =
        tensors.iter().map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect()).collect();
    let views = tensors
        .iter()
        .zip(&bytes)
        .map(|((name, shape, _), data)| {
            TensorView::new(Dtype::F32, shape.clone(), data).map(|view| (name.clone(), view))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(std::io::Error::other)?;
    let data = safetensors::serialize(views, None).map_err(std::io::Error::other)?;
    std::fs::write(path, data)
}
