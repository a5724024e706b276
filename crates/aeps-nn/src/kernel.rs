//! Hand-written f32 forward passes for inference: plain arrays, one thread, no burn.
//!
//! The dense kernel works on blocks of [`LANES`] samples at once, stored feature-major
//! (`input[i][lane]`), [`OUT_BLOCK`] outputs at a time (independent accumulators).
//! On x86-64 CPUs with AVX2 and FMA it runs explicit 8-wide fused multiply-adds
//! through `pulp` (detected at run time, no `unsafe` here); elsewhere a portable loop
//! computes the same sums in the same order without fusing. So results are
//! deterministic on a given machine; across machines they may differ in the last bits.

/// Samples per block of the dense kernel.
pub(crate) const LANES: usize = 8;
/// A value of one feature for a block of samples.
pub(crate) type Lane = [f32; LANES];
/// Widest layer the kernels accept (stack buffers are sized by it).
pub(crate) const MAX_WIDTH: usize = 256;
/// Outputs computed together by the lane kernel.
pub(crate) const OUT_BLOCK: usize = 8;

/// A dense layer: `y = x W + b`, optionally followed by a ReLU.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct DenseLayer {
    pub(crate) n_in: usize,
    pub(crate) n_out: usize,
    /// Weights transposed, `[n_out][n_in]` row-major (row kernel).
    w_t: Vec<f32>,
    /// Biases, `[n_out]`.
    b: Vec<f32>,
    /// Weights in panels of [`OUT_BLOCK`] outputs, `[n_out / OUT_BLOCK][n_in]`,
    /// zero-padded (lane kernel).
    panels: Vec<[f32; OUT_BLOCK]>,
    /// Biases padded to a multiple of [`OUT_BLOCK`].
    b_padded: Vec<[f32; OUT_BLOCK]>,
    pub(crate) relu: bool,
}

impl DenseLayer {
    /// A layer from weights stored `[n_in][n_out]` row-major (burn's layout).
    pub(crate) fn from_row_major(
        n_in: usize,
        n_out: usize,
        w: &[f32],
        b: &[f32],
        relu: bool,
    ) -> Self {
        let mut w_t = vec![0.0; n_in * n_out];
        for i in 0..n_in {
            for j in 0..n_out {
                w_t[j * n_in + i] = w[i * n_out + j];
            }
        }
        let blocks = n_out.div_ceil(OUT_BLOCK);
        let mut panels = vec![[0.0; OUT_BLOCK]; blocks * n_in];
        let mut b_padded = vec![[0.0; OUT_BLOCK]; blocks];
        for jb in 0..blocks {
            for q in 0..OUT_BLOCK {
                let j = jb * OUT_BLOCK + q;
                if j < n_out {
                    b_padded[jb][q] = b[j];
                    for i in 0..n_in {
                        panels[jb * n_in + i][q] = w[i * n_out + j];
                    }
                }
            }
        }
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

/// A way to run the lane kernel (portable or SIMD).
pub(crate) trait LaneKernel: Copy {
    /// One block of [`LANES`] samples through `layer`: `input[..n_in]` to
    /// `output[..n_out]`.
    fn dense(self, layer: &DenseLayer, input: &[Lane], output: &mut [Lane]);

    /// A stack of dense layers on one block; returns the last layer's output lanes.
    #[inline(always)]
    fn mlp<'a>(
        self,
        layers: &[DenseLayer],
        input: &[Lane],
        buf_a: &'a mut [Lane],
        buf_b: &'a mut [Lane],
    ) -> &'a [Lane] {
        let (mut src, mut dst) = (buf_a, buf_b);
        self.dense(&layers[0], input, src);
        let mut width = layers[0].n_out;
        for layer in &layers[1..] {
            self.dense(layer, &src[..width], dst);
            width = layer.n_out;
            std::mem::swap(&mut src, &mut dst);
        }
        &src[..width]
    }
}

/// The portable lane kernel (separate multiply and add).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Portable;

impl LaneKernel for Portable {
    #[inline(always)]
    fn dense(self, layer: &DenseLayer, input: &[Lane], output: &mut [Lane]) {
        let input = &input[..layer.n_in];
        for (jb, (panel, bias)) in layer
            .panels
            .chunks_exact(layer.n_in)
            .zip(&layer.b_padded)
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
            if layer.relu {
                for a in acc.iter_mut().flatten() {
                    *a = a.max(0.0);
                }
            }
            let j0 = jb * OUT_BLOCK;
            let valid = (layer.n_out - j0).min(OUT_BLOCK);
            output[j0..j0 + valid].copy_from_slice(&acc[..valid]);
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::Avx2;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use pulp::f32x8;
    use pulp::x86::V3;

    use super::{DenseLayer, LANES, Lane, LaneKernel, OUT_BLOCK};

    /// The AVX2 + FMA lane kernel (8-wide fused multiply-add).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Avx2(pub(crate) V3);

    impl Avx2 {
        pub(crate) fn try_new() -> Option<Self> {
            V3::try_new().map(Avx2)
        }
    }

    impl LaneKernel for Avx2 {
        #[inline(always)]
        fn dense(self, layer: &DenseLayer, input: &[Lane], output: &mut [Lane]) {
            const _: () = assert!(LANES == 8 && OUT_BLOCK == 8);
            let s = self.0;
            let input = &input[..layer.n_in];
            let zero = s.splat_f32x8(0.0);
            for (jb, (panel, bias)) in layer
                .panels
                .chunks_exact(layer.n_in)
                .zip(&layer.b_padded)
                .enumerate()
            {
                // Eight named accumulators (an array would be kept in memory).
                let mut a0 = s.splat_f32x8(bias[0]);
                let mut a1 = s.splat_f32x8(bias[1]);
                let mut a2 = s.splat_f32x8(bias[2]);
                let mut a3 = s.splat_f32x8(bias[3]);
                let mut a4 = s.splat_f32x8(bias[4]);
                let mut a5 = s.splat_f32x8(bias[5]);
                let mut a6 = s.splat_f32x8(bias[6]);
                let mut a7 = s.splat_f32x8(bias[7]);
                for (w, x) in panel.iter().zip(input) {
                    let xv: f32x8 = pulp::bytemuck::cast(*x);
                    a0 = s.mul_add_f32x8(s.splat_f32x8(w[0]), xv, a0);
                    a1 = s.mul_add_f32x8(s.splat_f32x8(w[1]), xv, a1);
                    a2 = s.mul_add_f32x8(s.splat_f32x8(w[2]), xv, a2);
                    a3 = s.mul_add_f32x8(s.splat_f32x8(w[3]), xv, a3);
                    a4 = s.mul_add_f32x8(s.splat_f32x8(w[4]), xv, a4);
                    a5 = s.mul_add_f32x8(s.splat_f32x8(w[5]), xv, a5);
                    a6 = s.mul_add_f32x8(s.splat_f32x8(w[6]), xv, a6);
                    a7 = s.mul_add_f32x8(s.splat_f32x8(w[7]), xv, a7);
                }
                let mut acc = [a0, a1, a2, a3, a4, a5, a6, a7];
                if layer.relu {
                    for a in &mut acc {
                        *a = s.max_f32x8(*a, zero);
                    }
                }
                let j0 = jb * OUT_BLOCK;
                let valid = (layer.n_out - j0).min(OUT_BLOCK);
                for (o, a) in output[j0..j0 + valid].iter_mut().zip(&acc) {
                    *o = pulp::bytemuck::cast(*a);
                }
            }
        }
    }
}

/// Work that runs a lane kernel; [`dispatch`] picks the kernel.
pub(crate) trait KernelOp {
    type Output;
    fn run<K: LaneKernel>(self, kernel: K) -> Self::Output;
}

#[cfg(target_arch = "x86_64")]
struct Dispatch<Op>(Op, Avx2);

#[cfg(target_arch = "x86_64")]
impl<Op: KernelOp> pulp::WithSimd for Dispatch<Op> {
    type Output = Op::Output;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        self.0.run(self.1)
    }
}

/// Run `op` with the best lane kernel of this CPU.
#[inline]
pub(crate) fn dispatch<Op: KernelOp>(op: Op) -> Op::Output {
    #[cfg(target_arch = "x86_64")]
    if let Some(k) = Avx2::try_new() {
        return pulp::Simd::vectorize(k.0, Dispatch(op, k));
    }
    op.run(Portable)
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
        assert_eq!(layer.b_padded.len(), 1);
        let x = [2.0f32, 1.0, 4.0];
        let direct = [
            (0.1f32 + 2.0 * 1.0 + 0.5 - 0.25 * 4.0).max(0.0),
            (-3.0f32 - 2.0 + 2.0 + 0.0).max(0.0),
        ];
        let mut out = [0.0f32; 2];
        layer.forward_rows(&x, &mut out);
        assert_eq!(out, direct);
        let input: Vec<Lane> = x.iter().map(|&v| [v; LANES]).collect();
        struct One<'a>(&'a DenseLayer, &'a [Lane]);
        impl KernelOp for One<'_> {
            type Output = [Lane; 2];
            fn run<K: LaneKernel>(self, k: K) -> [Lane; 2] {
                let mut o = [[0.0f32; LANES]; 2];
                k.dense(self.0, self.1, &mut o);
                o
            }
        }
        for o in [
            One(&layer, &input).run(Portable),
            dispatch(One(&layer, &input)),
        ] {
            assert_eq!(o[0][3], direct[0]);
            assert_eq!(o[1][7], direct[1]);
        }
    }
}
