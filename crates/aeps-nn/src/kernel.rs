//! Hand-written f32 forward passes for inference: plain arrays, one thread, no burn.
//!
//! The dense kernel works on blocks of [`LANES`] samples at once, stored feature-major
//! (`input[i][lane]`), so that the inner loop over lanes vectorizes.

/// Samples per block of the dense kernel.
pub(crate) const LANES: usize = 8;
/// A value of one feature for a block of samples.
pub(crate) type Lane = [f32; LANES];
/// Widest layer the kernels accept (stack buffers are sized by it).
pub(crate) const MAX_WIDTH: usize = 256;

/// Outputs computed together by the lane kernel (independent accumulators).
const OUT_BLOCK: usize = 4;

/// A dense layer: `y = x W + b`, optionally followed by a ReLU.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct DenseLayer {
    pub(crate) n_in: usize,
    pub(crate) n_out: usize,
    /// Weights transposed, `[n_out][n_in]` row-major (row kernel).
    w_t: Vec<f32>,
    /// Biases, `[n_out]`.
    b: Vec<f32>,
    /// Weights in panels of [`OUT_BLOCK`] outputs, `[n_out / 4][n_in][4]`, zero-padded
    /// (lane kernel).
    panels: Vec<[f32; OUT_BLOCK]>,
    /// Biases padded to a multiple of [`OUT_BLOCK`].
    b_padded: Vec<f32>,
    pub(crate) relu: bool,
}

impl DenseLayer {
    /// A layer from weights stored `[n_in][n_out]` row-major (burn's layout).
    pub(crate) fn from_row_major(n_in: usize, n_out: usize, w: &[f32], b: &[f32], relu: bool) -> Self {
        let mut w_t = vec![0.0; n_in * n_out];
        for i in 0..n_in {
            for j in 0..n_out {
                w_t[j * n_in + i] = w[i * n_out + j];
            }
        }
        let blocks = n_out.div_ceil(OUT_BLOCK);
        let mut panels = vec![[0.0; OUT_BLOCK]; blocks * n_in];
        for jb in 0..blocks {
            for i in 0..n_in {
                for q in 0..OUT_BLOCK {
                    let j = jb * OUT_BLOCK + q;
                    if j < n_out {
                        panels[jb * n_in + i][q] = w[i * n_out + j];
                    }
                }
            }
        }
        let mut b_padded = b.to_vec();
        b_padded.resize(blocks * OUT_BLOCK, 0.0);
        DenseLayer {
            n_in,
            n_out,
            w_t,
            b: b.to_vec(),
            panels,
            b_padded,
            relu,
        }
    }

    /// One block of [`LANES`] samples: `input[..n_in]` to `output[..n_out]`.
    #[inline(always)]
    pub(crate) fn forward_lanes(&self, input: &[Lane], output: &mut [Lane]) {
        let input = &input[..self.n_in];
        for (jb, (panel, bias)) in self
            .panels
            .chunks_exact(self.n_in)
            .zip(self.b_padded.chunks_exact(OUT_BLOCK))
            .enumerate()
        {
            let mut acc = [[0.0f32; LANES]; OUT_BLOCK];
            for (a, &b) in acc.iter_mut().zip(bias) {
                *a = [b; LANES];
            }
            for (w, x) in panel.iter().zip(input) {
                for (a, &wq) in acc.iter_mut().zip(w) {
                    for l in 0..LANES {
                        a[l] += wq * x[l];
                    }
                }
            }
            if self.relu {
                for a in acc.iter_mut().flatten() {
                    *a = a.max(0.0);
                }
            }
            let j0 = jb * OUT_BLOCK;
            let valid = (self.n_out - j0).min(OUT_BLOCK);
            output[j0..j0 + valid].copy_from_slice(&acc[..valid]);
        }
    }

    /// Rows of samples: `input` is `[n][n_in]`, `output` `[n][n_out]`, row-major.
    pub(crate) fn forward_rows(&self, input: &[f32], output: &mut [f32]) {
        let n = input.len() / self.n_in;
        for r in 0..n {
            let x = &input[r * self.n_in..(r + 1) * self.n_in];
            let y = &mut output[r * self.n_out..(r + 1) * self.n_out];
            for (j, yj) in y.iter_mut().enumerate() {
                let row = &self.w_t[j * self.n_in..(j + 1) * self.n_in];
                let mut acc = self.b[j];
                for (w, xi) in row.iter().zip(x) {
                    acc += w * xi;
                }
                *yj = if self.relu { acc.max(0.0) } else { acc };
            }
        }
    }
}

/// Run a stack of dense layers on one block; returns the last layer's output lanes.
#[inline(always)]
pub(crate) fn mlp_lanes<'a>(
    layers: &[DenseLayer],
    input: &[Lane],
    buf_a: &'a mut [Lane],
    buf_b: &'a mut [Lane],
) -> &'a [Lane] {
    let (mut src, mut dst) = (buf_a, buf_b);
    layers[0].forward_lanes(input, src);
    let mut width = layers[0].n_out;
    for layer in &layers[1..] {
        layer.forward_lanes(&src[..width], dst);
        width = layer.n_out;
        std::mem::swap(&mut src, &mut dst);
    }
    &src[..width]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_and_rows_agree_with_a_direct_product() {
        // 3 inputs -> 2 outputs, W row-major [3][2].
        let w = [1.0, -1.0, 0.5, 2.0, -0.25, 0.0];
        let b = [0.1, -3.0];
        let layer = DenseLayer::from_row_major(3, 2, &w, &b, true);
        assert_eq!(layer.panels.len(), 3);
        let x = [2.0f32, 1.0, 4.0];
        let direct = [
            (0.1f32 + 2.0 * 1.0 + 0.5 - 0.25 * 4.0).max(0.0),
            (-3.0f32 - 2.0 + 2.0 + 0.0).max(0.0),
        ];
        let mut out = [0.0f32; 2];
        layer.forward_rows(&x, &mut out);
        assert_eq!(out, direct);
        let input: Vec<Lane> = x.iter().map(|&v| [v; LANES]).collect();
        let mut o = [[0.0f32; LANES]; 2];
        layer.forward_lanes(&input, &mut o);
        assert_eq!(o[0][3], direct[0]);
        assert_eq!(o[1][7], direct[1]);
    }
}
