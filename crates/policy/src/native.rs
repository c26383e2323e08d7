//! The native LSTM: the same numbers as `bilate.policy.Policy` (< 1e-5), no allocation per step.

use std::path::Path;

use crate::error::LoadError;
use crate::header::{ModelHeader, Target};
use crate::weights::read_weights;

/// Rows per block of a [`Panel`] (16 f32 = four SSE registers).
const BLOCK: usize = 16;
/// Length of the state and command vectors: θ1..3, θ̇1..3, τ1..3.
pub const FULL_DIMS: usize = 9;

/// A dense affine map `out = W v + b`, rows grouped in blocks of [`BLOCK`] (zero-padded) and
/// each block stored column by column, so the inner loop streams contiguous weights into
/// independent accumulators that the compiler vectorises.
///
/// The arithmetic is specified, so a model gives the same bits on every machine: each output
/// row is `b + (Σ_even + Σ_odd)`, where `Σ_even` adds `w·v` over the even columns in order
/// (then the last column when the count is odd) and `Σ_odd` over the odd ones, every product
/// and sum rounded to f32 (IEEE 754, round to nearest even; no fused multiply-add, no
/// dispatch on the CPU's features). Vectorising across the rows of a block does not change
/// that order, and Rust never contracts or reassociates float operations.
#[derive(Debug, Clone)]
struct Panel {
    cols: usize,
    /// [rows_padded / BLOCK][cols][BLOCK].
    w: Vec<f32>,
    /// [rows_padded].
    b: Vec<f32>,
}

impl Panel {
    fn new(
        rows: usize,
        cols: usize,
        weight: impl Fn(usize, usize) -> f32,
        bias: impl Fn(usize) -> f32,
    ) -> Self {
        let padded = rows.div_ceil(BLOCK) * BLOCK;
        let mut w = vec![0.0; padded * cols];
        let mut b = vec![0.0; padded];
        for (r, b_r) in b.iter_mut().enumerate().take(rows) {
            let (blk, lane) = (r / BLOCK, r % BLOCK);
            for j in 0..cols {
                w[(blk * cols + j) * BLOCK + lane] = weight(r, j);
            }
            *b_r = bias(r);
        }
        Self { cols, w, b }
    }

    fn rows_padded(&self) -> usize {
        self.b.len()
    }

    /// `out[..rows_padded] = W v + b` in the order the type documents; `v.len() == cols`.
    #[inline]
    fn apply(&self, v: &[f32], out: &mut [f32]) {
        debug_assert_eq!(v.len(), self.cols);
        let n = self.cols;
        let blocks = out.chunks_exact_mut(BLOCK).zip(self.b.chunks_exact(BLOCK));
        for ((o, b), p) in blocks.zip(self.w.chunks_exact(n * BLOCK)) {
            // Two accumulator sets over j (even, odd) break the add latency chain.
            let mut acc = [[0.0f32; BLOCK]; 2];
            let mut wj = p.chunks_exact(2 * BLOCK);
            let mut vj = v.chunks_exact(2);
            for (w2, x2) in (&mut wj).zip(&mut vj) {
                for (q, a) in acc.iter_mut().enumerate() {
                    for l in 0..BLOCK {
                        a[l] += w2[q * BLOCK + l] * x2[q];
                    }
                }
            }
            for (w1, &x) in wj.remainder().chunks_exact(BLOCK).zip(vj.remainder()) {
                for l in 0..BLOCK {
                    acc[0][l] += w1[l] * x;
                }
            }
            for l in 0..BLOCK {
                o[l] = b[l] + (acc[0][l] + acc[1][l]);
            }
        }
    }
}

/// One LSTM layer with its state and scratch.
#[derive(Debug, Clone)]
struct Layer {
    /// Rows: the 4H gates (i, f, g, o); columns: [input; h_prev]; bias b_ih + b_hh.
    panel: Panel,
    input: usize,
    /// [input; h_prev] of the current step.
    v: Vec<f32>,
    gates: Vec<f32>,
    h: Vec<f32>,
    c: Vec<f32>,
}

/// e^x in f32 without a libm call, so loops over it vectorise: Cody–Waite range reduction
/// x = n ln2 + r, |r| ≤ ln2/2, a degree-6 polynomial for e^r (Cephes `expf` coefficients) and
/// 2^n from the exponent bits. Relative error ≈ 1e-7 (checked against `f64::exp` in a test);
/// inputs are clamped to [-87, 88] (e^x stays normal and finite).
#[inline(always)]
fn exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    const ROUND: f32 = 12_582_912.0; // 1.5 · 2^23: adding and subtracting it rounds to an integer
    let x = x.clamp(-87.0, 88.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = ((((1.987_569_1e-4 * r + 1.398_2e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 5.000_000_3e-1;
    let e_r = p * r * r + r + 1.0;
    // n as an integer, read from t's low mantissa bits (no float → int conversion), then 2^n.
    let n_int = t.to_bits().wrapping_sub(ROUND.to_bits()) as i32;
    f32::from_bits(((n_int + 127) << 23) as u32) * e_r
}

/// The logistic function 1 / (1 + e^−x).
#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// tanh x = 2 σ(2x) − 1 (absolute error ≈ 1e-7 near 0, where it matters for the state).
#[inline(always)]
fn tanh(x: f32) -> f32 {
    2.0 * sigmoid(2.0 * x) - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_panel_computes_the_affine_map_in_its_documented_order() {
        let mut rng = crate::synthetic::SplitMix64::new(9);
        for (rows, cols) in [(200, 59), (200, 100), (9, 50), (20, 11), (1, 1)] {
            let w: Vec<f32> = (0..rows * cols).map(|_| rng.symmetric() as f32).collect();
            let b: Vec<f32> = (0..rows).map(|_| rng.symmetric() as f32).collect();
            let v: Vec<f32> = (0..cols).map(|_| rng.symmetric() as f32).collect();
            let panel = Panel::new(rows, cols, |r, j| w[r * cols + j], |r| b[r]);
            let mut got = vec![f32::NAN; panel.rows_padded()];
            panel.apply(&v, &mut got);
            for (r, &got_r) in got.iter().enumerate() {
                if r >= rows {
                    assert_eq!(got_r.to_bits(), 0, "padding row {r} is +0");
                    continue;
                }
                // The documented order, one scalar at a time: the same bits, not just close.
                let (mut even, mut odd) = (0.0f32, 0.0f32);
                for j in 0..cols / 2 {
                    even += w[r * cols + 2 * j] * v[2 * j];
                    odd += w[r * cols + 2 * j + 1] * v[2 * j + 1];
                }
                if cols % 2 == 1 {
                    even += w[r * cols + cols - 1] * v[cols - 1];
                }
                let ordered = b[r] + (even + odd);
                assert_eq!(got_r.to_bits(), ordered.to_bits(), "{rows}x{cols} row {r}");
                let exact = f64::from(b[r])
                    + (0..cols).map(|j| f64::from(w[r * cols + j]) * f64::from(v[j])).sum::<f64>();
                assert!((f64::from(got_r) - exact).abs() < 1e-5, "{rows}x{cols} row {r}");
            }
        }
    }

    #[test]
    #[allow(clippy::disallowed_methods)] // the platform's f64 functions are the reference
    fn fast_exp_sigmoid_tanh_match_f64() {
        let (mut worst_exp, mut worst_sig, mut worst_tanh) = (0.0f64, 0.0f64, 0.0f64);
        for k in -200_000..=200_000 {
            let x = k as f32 * 4e-4; // −80 … 80
            let xd = f64::from(x);
            worst_exp = worst_exp.max((f64::from(exp(x)) / xd.exp() - 1.0).abs());
            worst_sig = worst_sig.max((f64::from(sigmoid(x)) - 1.0 / (1.0 + (-xd).exp())).abs());
            worst_tanh = worst_tanh.max((f64::from(tanh(x)) - xd.tanh()).abs());
        }
        assert!(worst_exp < 3e-7, "exp relative error {worst_exp:e}");
        assert!(worst_sig < 2e-7, "sigmoid absolute error {worst_sig:e}");
        assert!(worst_tanh < 4e-7, "tanh absolute error {worst_tanh:e}");
        assert!((0.0..1e-30).contains(&sigmoid(-1000.0)));
        assert!(sigmoid(1000.0) == 1.0 && tanh(1000.0) == 1.0 && tanh(-1000.0) == -1.0);
    }
}

/// A loaded model run step by step with carried state (the Rust twin of `bilate.policy.Policy`).
///
/// `step(slave)`: normalise the slave state's first `input_dim` entries (f64, then f32), one
/// LSTM step in f32 with the state carried, the linear head, denormalise (f64), add the
/// residual base for `Target::Residual` (SM-4CH (θs, θ̇s, −τs), SS-4CH (θs, θ̇s, τs),
/// SM-w/o-Force (θs, θ̇s)), and fill the 9-dim command (τ = 0 for 6-dim models). SS-4CH returns
/// the predicted *slave* τ; the daemon's law negates it.
#[derive(Debug, Clone)]
pub struct NativePolicy {
    header: ModelHeader,
    layers: Vec<Layer>,
    head: Panel,
    y: Vec<f32>,
    /// The state each trial starts from, per layer: zeros, or the learned `h0`, `c0`.
    initial: Vec<(Vec<f32>, Vec<f32>)>,
}

impl NativePolicy {
    /// Loads and checks `dir/model.json` + `dir/model.safetensors` (never unpickles).
    pub fn load(dir: impl AsRef<Path>) -> Result<Self, LoadError> {
        let dir = dir.as_ref();
        let header = ModelHeader::read(dir)?;
        let tensors = read_weights(dir, &header)?;
        let t = |name: String| tensors.get(&name).expect("read_weights checked every name");
        let h = header.hidden_size;
        let mut layers = Vec::with_capacity(header.num_layers);
        for k in 0..header.num_layers {
            let input = if k == 0 { header.input_dim } else { h };
            let (w_ih, w_hh) =
                (t(format!("lstm.weight_ih_l{k}")), t(format!("lstm.weight_hh_l{k}")));
            let (b_ih, b_hh) = (t(format!("lstm.bias_ih_l{k}")), t(format!("lstm.bias_hh_l{k}")));
            let panel = Panel::new(
                4 * h,
                input + h,
                |r, j| if j < input { w_ih[r * input + j] } else { w_hh[r * h + (j - input)] },
                |r| b_ih[r] + b_hh[r],
            );
            let rows = panel.rows_padded();
            layers.push(Layer {
                panel,
                input,
                v: vec![0.0; input + h],
                gates: vec![0.0; rows],
                h: vec![0.0; h],
                c: vec![0.0; h],
            });
        }
        let (w, b) = (t("head.weight".into()), t("head.bias".into()));
        let head = Panel::new(header.output_dim, h, |r, j| w[r * h + j], |r| b[r]);
        let y = vec![0.0; head.rows_padded()];
        let initial = (0..header.num_layers)
            .map(|k| {
                if header.learned_initial_state {
                    let row = k * h..(k + 1) * h;
                    (t("h0".into())[row.clone()].to_vec(), t("c0".into())[row].to_vec())
                } else {
                    (vec![0.0; h], vec![0.0; h])
                }
            })
            .collect();
        let mut policy = Self { header, layers, head, y, initial };
        policy.reset();
        Ok(policy)
    }

    /// The checked model.json.
    pub fn header(&self) -> &ModelHeader {
        &self.header
    }

    /// Forgets the recurrent state (start of a trial): back to zeros, or to the learned
    /// initial state of a model with `"initial_state": "learned"`.
    pub fn reset(&mut self) {
        for (layer, (h0, c0)) in self.layers.iter_mut().zip(&self.initial) {
            layer.h.copy_from_slice(h0);
            layer.c.copy_from_slice(c0);
        }
    }

    /// Slave (θ, θ̇, τ) → command (θ, θ̇, τ); advances the state. Allocation-free.
    ///
    /// A non-finite input returns all-NaN (which the daemon's command check drops and counts)
    /// and leaves the state untouched.
    pub fn step(&mut self, slave: &[f64; FULL_DIMS]) -> [f64; FULL_DIMS] {
        if !slave.iter().all(|v| v.is_finite()) {
            return [f64::NAN; FULL_DIMS];
        }
        let dims = self.header.input_dim;
        let norm = &self.header.input_norm;
        let inputs = norm.offset.iter().zip(&norm.scale).zip(slave);
        for (v, ((offset, scale), x)) in self.layers[0].v[..dims].iter_mut().zip(inputs) {
            *v = ((x - offset) / scale) as f32;
        }
        for k in 0..self.layers.len() {
            let (lower, upper) = self.layers.split_at_mut(k);
            let layer = &mut upper[0];
            let input = layer.input;
            if let Some(below) = lower.last() {
                layer.v[..input].copy_from_slice(&below.h);
            }
            layer.v[input..].copy_from_slice(&layer.h);
            layer.panel.apply(&layer.v, &mut layer.gates);
            let hs = layer.h.len();
            // Gates i, f, g, o: σ, σ, tanh, σ (in place; each loop vectorises).
            let gates = &mut layer.gates[..4 * hs];
            for g in &mut gates[..2 * hs] {
                *g = sigmoid(*g);
            }
            for g in &mut gates[2 * hs..3 * hs] {
                *g = tanh(*g);
            }
            for g in &mut gates[3 * hs..] {
                *g = sigmoid(*g);
            }
            let (gi, rest) = gates.split_at(hs);
            let (gf, rest) = rest.split_at(hs);
            let (gg, go) = rest.split_at(hs);
            let cells = layer.c.iter_mut().zip(layer.h.iter_mut());
            let gate_sets = gi.iter().zip(gf).zip(gg).zip(go);
            for ((c, h), (((i, f), g), o)) in cells.zip(gate_sets) {
                *c = f * *c + i * g;
                *h = o * tanh(*c);
            }
        }
        let last = self.layers.last().expect("num_layers >= 1");
        self.head.apply(&last.h, &mut self.y);
        let (method, tnorm) = (self.header.method, &self.header.target_norm);
        let residual = self.header.target == Target::Residual;
        let mut command = [0.0; FULL_DIMS];
        for i in 0..self.header.output_dim {
            let mut value = f64::from(self.y[i]) * tnorm.scale[i] + tnorm.offset[i];
            if residual {
                value += slave[i] * crate::header::residual_sign(method, i);
            }
            command[i] = value;
        }
        command
    }
}
