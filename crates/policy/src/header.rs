//! `model.json`: parsing and the same checks as `bilate.export.read_header` (Python).

use std::path::Path;

use serde::Deserialize;

use crate::error::{LoadError, one_line};

/// Value of `format`.
pub const FORMAT: &str = "bilate.lstm";
/// The `format_version` this build reads.
pub const FORMAT_VERSION: u32 = 1;
/// Header file name in a model folder.
pub const HEADER_FILE: &str = "model.json";
/// Weights file name in a model folder.
pub const WEIGHTS_FILE: &str = "model.safetensors";
/// Gate order of the stacked LSTM weights (PyTorch's i, f, g, o).
pub const GATE_ORDER: &str = "ifgo";
/// The only weights dtype.
pub const WEIGHTS_DTYPE: &str = "float32";
/// Largest accepted `hidden_size` (as the Python loader).
pub const MAX_HIDDEN: usize = 4096;
/// Largest accepted `num_layers` (as the Python loader).
pub const MAX_LAYERS: usize = 16;

/// Learning method: what the model maps (paper Table III) — bilateral's `Method`, the
/// workspace's one table of method names (`model.json`'s `method` is parsed through it):
/// SM-4CH slave (θ, θ̇, τ) → master 20 ms later, SS-4CH → slave (the daemon negates τ for the
/// command), SM-w/o-Force slave (θ, θ̇) → master (θ, θ̇) (6-dim).
pub use bilateral::Method;

/// Input (= output) dimension of `method`'s model: 9, or 6 for SM-w/o-Force.
pub fn model_dims(method: Method) -> usize {
    method.dims() as usize
}

/// Per-channel sign of the residual base applied to the slave state:
/// SM-4CH (θs, θ̇s, −τs), SS-4CH (θs, θ̇s, τs), SM-w/o-Force (θs, θ̇s).
pub fn residual_sign(method: Method, channel: usize) -> f64 {
    if method == Method::Sm4ch && channel >= 6 { -1.0 } else { 1.0 }
}

/// What the network's denormalised output is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The target state itself (paper).
    Absolute,
    /// Target minus the residual base of the input (DESIGN §5): add the base back.
    Residual,
}

impl Target {
    /// From the model.json spelling ("absolute", "residual").
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "absolute" => Some(Self::Absolute),
            "residual" => Some(Self::Residual),
            _ => None,
        }
    }
}

/// Per-channel affine normalisation `z = (x − offset) / scale`.
#[derive(Debug, Clone, PartialEq)]
pub struct Normalizer {
    /// "minmax" or "zscore" (informational; the map is offset/scale either way).
    pub kind: String,
    /// Subtracted per channel [raw units].
    pub offset: Vec<f64>,
    /// Divided per channel after the offset [raw units], > 0.
    pub scale: Vec<f64>,
}

/// The checked contents of `model.json` (schema: `crates/policy/README.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelHeader {
    /// Learning method.
    pub method: Method,
    /// Absolute or residual target.
    pub target: Target,
    /// Input channels (9, or 6 for SM-w/o-Force).
    pub input_dim: usize,
    /// Output channels (= input_dim).
    pub output_dim: usize,
    /// Model period [s]: call `step` once per period.
    pub period_s: f64,
    /// Prediction horizon [s].
    pub horizon_s: f64,
    /// LSTM units per layer.
    pub hidden_size: usize,
    /// LSTM layers.
    pub num_layers: usize,
    /// Whether each trial's LSTM state starts at the learned tensors `h0`, `c0` (model.json
    /// `"initial_state": "learned"`) instead of zeros (absent or `"zero"`: the paper).
    pub learned_initial_state: bool,
    /// Normalisation of the raw inputs.
    pub input_norm: Normalizer,
    /// Normalisation of the raw targets (of the residual for `Target::Residual`).
    pub target_norm: Normalizer,
    /// Free-form training summary.
    pub training: serde_json::Value,
    /// bilate version that wrote the model.
    pub code_version: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // format fields are checked before this parse; kept for deny_unknown_fields
struct RawHeader {
    format: serde_json::Value,
    format_version: serde_json::Value,
    method: String,
    target: String,
    input_dim: usize,
    output_dim: usize,
    period_s: f64,
    horizon_s: f64,
    hidden_size: usize,
    num_layers: usize,
    gate_order: String,
    weights_file: String,
    weights_dtype: String,
    normalization: RawNormalization,
    training: serde_json::Map<String, serde_json::Value>,
    code_version: String,
    #[serde(default)]
    initial_state: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNormalization {
    input: RawNormalizer,
    target: RawNormalizer,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // statistics for reports; only offset and scale drive the model
struct RawNormalizer {
    kind: String,
    offset: Vec<f64>,
    scale: Vec<f64>,
    #[serde(default)]
    mean: Vec<f64>,
    #[serde(default)]
    std: Vec<f64>,
    #[serde(default)]
    min: Vec<f64>,
    #[serde(default)]
    max: Vec<f64>,
    #[serde(default)]
    count: u64,
}

impl ModelHeader {
    /// Reads and checks `dir/model.json`.
    pub fn read(dir: &Path) -> Result<Self, LoadError> {
        if !dir.is_dir() {
            return Err(LoadError::NoFolder { path: dir.to_path_buf() });
        }
        let path = dir.join(HEADER_FILE);
        let text = crate::error::read_file(&path)?;
        Self::parse(&path, &text)
    }

    /// Parses and checks model.json bytes; `path` names the file in errors.
    pub fn parse(path: &Path, text: &[u8]) -> Result<Self, LoadError> {
        let json_err =
            |e: serde_json::Error| LoadError::Json { path: path.into(), message: one_line(e) };
        let header_err = |message: String| LoadError::Header { path: path.into(), message };
        let value: serde_json::Value = serde_json::from_slice(text).map_err(json_err)?;
        let object = value.as_object().ok_or_else(|| header_err("not a JSON object".into()))?;
        let format = object.get("format").cloned().unwrap_or(serde_json::Value::Null);
        if format != FORMAT {
            return Err(LoadError::Format { path: path.into(), found: format.to_string() });
        }
        let version = object.get("format_version").cloned().unwrap_or(serde_json::Value::Null);
        if version.as_u64() != Some(u64::from(FORMAT_VERSION)) {
            return Err(LoadError::Version {
                path: path.into(),
                found: version.to_string(),
                expected: FORMAT_VERSION,
            });
        }
        let raw: RawHeader = serde_json::from_value(value).map_err(json_err)?;

        let method: Method = raw.method.parse().map_err(|e| header_err(format!("{e}")))?;
        let target = Target::parse(&raw.target)
            .ok_or_else(|| header_err(format!("unknown target {:?}", raw.target)))?;
        for (key, found, expected) in [
            ("gate_order", &raw.gate_order, GATE_ORDER),
            ("weights_file", &raw.weights_file, WEIGHTS_FILE),
            ("weights_dtype", &raw.weights_dtype, WEIGHTS_DTYPE),
        ] {
            if found != expected {
                return Err(header_err(format!("{key} is {found:?}, expected {expected:?}")));
            }
        }
        let dims = model_dims(method);
        if raw.input_dim != dims || raw.output_dim != dims {
            return Err(header_err(format!(
                "method {method} needs {dims} → {dims} dims, model.json says {} → {}",
                raw.input_dim, raw.output_dim
            )));
        }
        if !(1..=MAX_HIDDEN).contains(&raw.hidden_size)
            || !(1..=MAX_LAYERS).contains(&raw.num_layers)
        {
            return Err(header_err(format!(
                "hidden_size {} / num_layers {} out of range (1..={MAX_HIDDEN} / 1..={MAX_LAYERS})",
                raw.hidden_size, raw.num_layers
            )));
        }
        for (key, v) in [("period_s", raw.period_s), ("horizon_s", raw.horizon_s)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(header_err(format!("{key} must be positive and finite, got {v}")));
            }
        }
        let learned_initial_state = match raw.initial_state.as_deref() {
            None | Some("zero") => false,
            Some("learned") => true,
            Some(other) => {
                return Err(header_err(format!(
                    "initial_state must be \"zero\" or \"learned\", got {other:?}"
                )));
            }
        };
        let input_norm = check_norm(raw.normalization.input, "input", dims).map_err(header_err)?;
        let target_norm =
            check_norm(raw.normalization.target, "target", dims).map_err(header_err)?;
        Ok(Self {
            method,
            target,
            input_dim: raw.input_dim,
            output_dim: raw.output_dim,
            period_s: raw.period_s,
            horizon_s: raw.horizon_s,
            hidden_size: raw.hidden_size,
            num_layers: raw.num_layers,
            learned_initial_state,
            input_norm,
            target_norm,
            training: serde_json::Value::Object(raw.training),
            code_version: raw.code_version,
        })
    }

    /// Every tensor the weights file must hold, by name, with its shape (`README.md`).
    pub fn tensor_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let h = self.hidden_size;
        let mut shapes = Vec::with_capacity(4 * self.num_layers + 2);
        for k in 0..self.num_layers {
            let d_k = if k == 0 { self.input_dim } else { h };
            shapes.push((format!("lstm.weight_ih_l{k}"), vec![4 * h, d_k]));
            shapes.push((format!("lstm.weight_hh_l{k}"), vec![4 * h, h]));
            shapes.push((format!("lstm.bias_ih_l{k}"), vec![4 * h]));
            shapes.push((format!("lstm.bias_hh_l{k}"), vec![4 * h]));
        }
        shapes.push(("head.weight".into(), vec![self.output_dim, h]));
        shapes.push(("head.bias".into(), vec![self.output_dim]));
        if self.learned_initial_state {
            shapes.push(("h0".into(), vec![self.num_layers, h]));
            shapes.push(("c0".into(), vec![self.num_layers, h]));
        }
        shapes
    }
}

fn check_norm(raw: RawNormalizer, side: &str, dims: usize) -> Result<Normalizer, String> {
    if raw.kind != "minmax" && raw.kind != "zscore" {
        return Err(format!("normalization.{side}: unknown kind {:?}", raw.kind));
    }
    if raw.offset.len() != dims || raw.scale.len() != dims {
        return Err(format!(
            "normalization.{side} has {} offsets / {} scales, expected {dims}",
            raw.offset.len(),
            raw.scale.len()
        ));
    }
    for (name, values) in
        [("mean", &raw.mean), ("std", &raw.std), ("min", &raw.min), ("max", &raw.max)]
    {
        if !values.is_empty() && values.len() != dims {
            return Err(format!("normalization.{side}.{name} has the wrong length"));
        }
    }
    if !raw.offset.iter().all(|v| v.is_finite())
        || !raw.scale.iter().all(|v| v.is_finite() && *v > 0.0)
    {
        return Err(format!("normalization.{side}: offset must be finite and scale finite, > 0"));
    }
    Ok(Normalizer { kind: raw.kind, offset: raw.offset, scale: raw.scale })
}
