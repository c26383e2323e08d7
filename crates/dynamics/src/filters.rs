//! First-order discrete filters, discretised with backward Euler (s ≈ (1 − z⁻¹)/T).

use nalgebra::Vector3;

/// `g/(s+g)` per joint: `y_k = (y_{k−1} + gT x_k) / (1 + gT)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass3 {
    g_t: f64,
    y: Vector3<f64>,
}

impl LowPass3 {
    /// A low-pass with cut-off `g_rad_s` sampled every `period_s`, output starting at `y0`.
    pub fn new(g_rad_s: f64, period_s: f64, y0: Vector3<f64>) -> Self {
        Self { g_t: g_rad_s * period_s, y: y0 }
    }

    /// Feeds one sample, returns the filtered value.
    pub fn update(&mut self, x: &Vector3<f64>) -> Vector3<f64> {
        self.y = (self.y + self.g_t * x) / (1.0 + self.g_t);
        self.y
    }

    /// The last output.
    pub fn value(&self) -> Vector3<f64> {
        self.y
    }

    /// Sets the internal state (the last output).
    pub fn reset(&mut self, y: Vector3<f64>) {
        self.y = y;
    }
}

/// Pseudo-derivative `g s/(s+g)` per joint:
/// `y_k = (y_{k−1} + g (x_k − x_{k−1})) / (1 + gT)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PseudoDerivative3 {
    g_rad_s: f64,
    g_t: f64,
    x_prev: Vector3<f64>,
    y: Vector3<f64>,
}

impl PseudoDerivative3 {
    /// A pseudo-derivative with cut-off `g_rad_s` sampled every `period_s`, at rest at `x0`.
    pub fn new(g_rad_s: f64, period_s: f64, x0: Vector3<f64>) -> Self {
        Self { g_rad_s, g_t: g_rad_s * period_s, x_prev: x0, y: Vector3::zeros() }
    }

    /// Feeds one angle sample, returns the velocity estimate.
    pub fn update(&mut self, x: &Vector3<f64>) -> Vector3<f64> {
        self.y = (self.y + self.g_rad_s * (x - self.x_prev)) / (1.0 + self.g_t);
        self.x_prev = *x;
        self.y
    }

    /// The last output.
    pub fn value(&self) -> Vector3<f64> {
        self.y
    }
}
