//! Flat parameter vectors: where each dense layer's weights and bias sit, and the
//! burn and kernel views of them. Weights are `[n_in][n_out]` row-major (burn's
//! `Linear` layout), followed by the bias when the layer has one.

use burn::Tensor;
use burn::tensor::activation::relu;

use crate::kernel::DenseLayer;
use crate::training::he_normal;

/// One dense layer in a flat parameter vector.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LinearSlot {
    pub(crate) name: String,
    pub(crate) n_in: usize,
    pub(crate) n_out: usize,
    pub(crate) w_off: usize,
    pub(crate) b_off: Option<usize>,
    /// Fan-in of the He initialization (the layer's inputs, or more when several
    /// layers are summed into one pre-activation); 0 initializes the weights to zero.
    pub(crate) init_fan_in: usize,
}

/// The dense layers of a model, in parameter order.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct ParamLayout {
    pub(crate) slots: Vec<LinearSlot>,
    pub(crate) len: usize,
}

impl ParamLayout {
    /// Append a layer; returns its index.
    pub(crate) fn push(&mut self, name: &str, n_in: usize, n_out: usize, bias: bool) -> usize {
        let w_off = self.len;
        self.len += n_in * n_out;
        let b_off = bias.then(|| {
            let o = self.len;
            self.len += n_out;
            o
        });
        self.slots.push(LinearSlot {
            name: name.to_string(),
            n_in,
            n_out,
            w_off,
            b_off,
            init_fan_in: n_in,
        });
        self.slots.len() - 1
    }

    /// Set the initialization fan-in of the last layer pushed (0: zero weights).
    pub(crate) fn with_init_fan_in(&mut self, fan_in: usize) -> &mut Self {
        if let Some(s) = self.slots.last_mut() {
            s.init_fan_in = fan_in;
        }
        self
    }

    /// A chain `n_in -> hidden.. -> n_out`, layers named `layer0`, `layer1`, ...;
    /// the output layer starts at zero (mean 0, log variance 0 in standardized units).
    pub(crate) fn mlp(n_in: usize, hidden: &[usize], n_out: usize) -> Self {
        let mut l = ParamLayout::default();
        let mut prev = n_in;
        for (i, &h) in hidden.iter().enumerate() {
            l.push(&format!("layer{i}"), prev, h, true);
            prev = h;
        }
        l.push(&format!("layer{}", hidden.len()), prev, n_out, true);
        l.with_init_fan_in(0);
        l
    }

    /// `x W + b` of layer `i` with weights from the flat vector `w`.
    pub(crate) fn apply(&self, w: &Tensor<1>, i: usize, x: Tensor<2>) -> Tensor<2> {
        let s = &self.slots[i];
        let wm: Tensor<2> = w
            .clone()
            .slice(s.w_off..s.w_off + s.n_in * s.n_out)
            .reshape([s.n_in, s.n_out]);
        let y = x.matmul(wm);
        match s.b_off {
            Some(b) => y + w.clone().slice(b..b + s.n_out).reshape([1, s.n_out]),
            None => y,
        }
    }

    /// burn's forward pass of a chain (ReLU after every layer but the last).
    pub(crate) fn mlp_forward(&self, w: &Tensor<1>, x: Tensor<2>) -> Tensor<2> {
        let last = self.slots.len() - 1;
        let mut h = x;
        for i in 0..self.slots.len() {
            h = self.apply(w, i, h);
            if i < last {
                h = relu(h);
            }
        }
        h
    }

    /// The kernel form of layer `i` (a missing bias is zero).
    pub(crate) fn kernel_layer(&self, w: &[f32], i: usize, relu: bool) -> DenseLayer {
        let s = &self.slots[i];
        let zeros = vec![0.0; s.n_out];
        let b = s.b_off.map_or(&zeros[..], |o| &w[o..o + s.n_out]);
        DenseLayer::from_row_major(
            s.n_in,
            s.n_out,
            &w[s.w_off..s.w_off + s.n_in * s.n_out],
            b,
            relu,
        )
    }

    /// The kernel form of a chain (ReLU after every layer but the last).
    pub(crate) fn mlp_kernel(&self, w: &[f32]) -> Vec<DenseLayer> {
        let last = self.slots.len() - 1;
        (0..self.slots.len())
            .map(|i| self.kernel_layer(w, i, i < last))
            .collect()
    }

    /// He-normal weights (`N(0, 2 / init_fan_in)`, or zero) and zero biases.
    pub(crate) fn init(&self, rng: &mut impl rand::Rng) -> Vec<f32> {
        let mut v = vec![0.0f32; self.len];
        for s in &self.slots {
            let n = s.n_in * s.n_out;
            if s.init_fan_in > 0 {
                v[s.w_off..s.w_off + n].copy_from_slice(&he_normal(rng, s.init_fan_in, n));
            }
        }
        v
    }

    /// Shapes of the named pieces (`NAME.weight` `[n_in, n_out]`, `NAME.bias` `[n_out]`).
    pub(crate) fn pieces(&self) -> Vec<(String, Vec<usize>, usize)> {
        let mut p = Vec::new();
        for s in &self.slots {
            p.push((format!("{}.weight", s.name), vec![s.n_in, s.n_out], s.w_off));
            if let Some(b) = s.b_off {
                p.push((format!("{}.bias", s.name), vec![s.n_out], b));
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mlp_layout_counts_parameters() {
        let l = ParamLayout::mlp(6, &[32, 32], 2);
        assert_eq!(l.len, 6 * 32 + 32 + 32 * 32 + 32 + 32 * 2 + 2);
        assert_eq!(l.slots[1].w_off, 6 * 32 + 32);
        assert_eq!(l.slots[1].b_off, Some(6 * 32 + 32 + 32 * 32));
        let p = l.pieces();
        assert_eq!(p.len(), 6);
        assert_eq!(p[2].0, "layer1.weight");
        assert_eq!(p[2].1, vec![32, 32]);
    }
}
