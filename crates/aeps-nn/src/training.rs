//! Pieces shared by the training loops: the single-thread pool, early stopping, the
//! training report, and small tensor helpers.

use burn::Tensor;
use burn::tensor::{Device, TensorData};
use serde::{Deserialize, Serialize};

use crate::NnError;
use crate::rng::std_normal;

/// Log noise variances (normalized units) are clamped to this range, in training and
/// in inference alike.
pub(crate) const LOG_VAR_MIN: f32 = -20.0;
/// See [`LOG_VAR_MIN`].
pub(crate) const LOG_VAR_MAX: f32 = 20.0;

/// Run `f` on a dedicated rayon pool of one thread.
///
/// burn-flex parallelizes matrix products and reductions with rayon when its `rayon`
/// feature is on (aeps-nn enables burn with default features off, so it is off unless
/// another crate of the build turns it on). Whatever the features, every rayon call
/// inside `f` runs on this one-thread pool, so the order of floating-point sums, and
/// hence the trained weights, do not depend on the machine's thread count.
pub(crate) fn single_threaded<R: Send>(f: impl FnOnce() -> R + Send) -> Result<R, NnError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .thread_name(|_| "aeps-nn-train".into())
        .build()
        .map_err(|e| NnError::Training(format!("cannot start the training thread: {e}")))?;
    Ok(pool.install(f))
}

/// The outcome of a training run. Holds no wall-clock time, so that two runs of the
/// same training compare equal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainReport {
    /// Epochs run.
    pub epochs: usize,
    /// Epoch (1-based) of the lowest validation loss, whose weights are kept.
    pub best_epoch: usize,
    /// Training stopped before `max_epochs` because the validation loss did not
    /// improve for `patience` epochs.
    pub stopped_early: bool,
    /// Lowest validation loss (mean Gaussian NLL per sample, normalized units).
    pub best_validation_loss: f64,
    /// Training loss of each epoch (mean over its batches: NLL plus the weighted KL
    /// term for the BNN; normalized units).
    pub train_loss: Vec<f64>,
    /// Validation loss of each epoch.
    pub validation_loss: Vec<f64>,
    /// Training samples (knots).
    pub train_samples: usize,
    /// Validation samples (knots).
    pub validation_samples: usize,
    /// SHA-256 of the canonical CSV of the dataset handed to training.
    pub dataset_hash: String,
}

/// Keeps the best validation loss, halves the learning rate on plateaus and says
/// when to stop.
pub(crate) struct EarlyStopping {
    patience: usize,
    plateau_patience: usize,
    min_lr: f64,
    last_change: usize,
    pub(crate) lr: f64,
    pub(crate) best: f64,
    pub(crate) best_epoch: usize,
}

/// Learning rates are not halved below `learning_rate / MIN_LR_DIVISOR`.
pub(crate) const MIN_LR_DIVISOR: f64 = 64.0;

impl EarlyStopping {
    pub(crate) fn new(lr: f64, patience: usize, plateau_patience: usize) -> Self {
        EarlyStopping {
            patience,
            plateau_patience,
            min_lr: lr / MIN_LR_DIVISOR,
            last_change: 0,
            lr,
            best: f64::INFINITY,
            best_epoch: 0,
        }
    }
    /// Record the validation loss of `epoch` (1-based); true if it is the best so far.
    /// Halves the learning rate after `plateau_patience` epochs without improvement.
    pub(crate) fn record(&mut self, epoch: usize, loss: f64) -> bool {
        if loss < self.best {
            self.best = loss;
            self.best_epoch = epoch;
            return true;
        }
        if self.plateau_patience > 0
            && epoch >= self.best_epoch.max(self.last_change) + self.plateau_patience
            && self.lr > self.min_lr
        {
            self.lr = (self.lr * 0.5).max(self.min_lr);
            self.last_change = epoch;
        }
        false
    }
    pub(crate) fn should_stop(&self, epoch: usize) -> bool {
        epoch >= self.best_epoch + self.patience
    }
}

/// Number of batches for `n` samples: `round(n / batch_size)`, at least 1, so that
/// batches hold about `batch_size` samples each (no small remainder batch).
pub(crate) fn batch_count(n: usize, batch_size: usize) -> usize {
    ((n as f64 / batch_size as f64).round() as usize).max(1)
}

pub(crate) fn tensor1(values: Vec<f32>, device: &Device) -> Tensor<1> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n]), device)
}

pub(crate) fn tensor2(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

pub(crate) fn to_vec<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, NnError> {
    t.into_data()
        .try_to_vec::<f32>()
        .map_err(|e| NnError::Training(format!("reading a tensor: {e:?}")))
}

pub(crate) fn scalar(t: Tensor<1>) -> Result<f64, NnError> {
    Ok(f64::from(to_vec(t)?[0]))
}

/// Mean Gaussian negative log-likelihood (without the `ln(2 pi) / 2` constant) of
/// targets `y` [n, 1] under `out` [n, 2] = (mean, log variance).
pub(crate) fn gaussian_nll(out: Tensor<2>, y: Tensor<2>) -> Tensor<1> {
    let [n, _] = out.dims();
    let mean = out.clone().slice([0..n, 0..1]);
    let log_var = out.slice([0..n, 1..2]).clamp(LOG_VAR_MIN, LOG_VAR_MAX);
    let r = y - mean;
    let nll = (log_var.clone() + r.square() * log_var.neg().exp()).mul_scalar(0.5);
    nll.mean()
}

/// He-normal weights (`N(0, 2 / fan_in)`) for a `[fan_in, fan_out]` matrix.
pub(crate) fn he_normal(rng: &mut impl rand::Rng, fan_in: usize, n: usize) -> Vec<f32> {
    let s = (2.0 / fan_in as f64).sqrt();
    (0..n).map(|_| (s * std_normal(rng)) as f32).collect()
}
