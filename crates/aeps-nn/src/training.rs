//! The training driver shared by the BNN and the GNN, and its pieces: the checks of
//! the shared hyperparameters, the single-thread pool, early stopping, the training
//! report, and small tensor helpers.
//!
//! [`train_split`] and [`train_with_validation`] are the two entry points: they check
//! the config, fit the [`Normalization`] on the training set, let the model build its
//! [`Trainee`] (batches, validation set, initial weights) and run [`drive`] (Adam,
//! epochs, early stopping on the validation loss, best-epoch weights) on a one-thread
//! pool, then build the predictor and fill the [`TrainReport`].

use burn::Tensor;
use burn::grad_clipping::GradientClippingConfig;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, TensorData};
use serde::{Deserialize, Serialize};

use crate::NnError;
use crate::dataset::{Dataset, Label, SplitConfig, SplitUnit, union_hash};
use crate::model_file::{ModelMeta, StoredModel};
use crate::normalization::Normalization;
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
    gaussian_nll_floored(out, y, LOG_VAR_MIN)
}

/// [`gaussian_nll`] with the log variance clamped below at `log_var_min` (a floor on
/// the learned noise) instead of [`LOG_VAR_MIN`].
pub(crate) fn gaussian_nll_floored(out: Tensor<2>, y: Tensor<2>, log_var_min: f32) -> Tensor<1> {
    let [n, _] = out.dims();
    let mean = out.clone().slice([0..n, 0..1]);
    let log_var = out.slice([0..n, 1..2]).clamp(log_var_min, LOG_VAR_MAX);
    let r = y - mean;
    let nll = (log_var.clone() + r.square() * log_var.neg().exp()).mul_scalar(0.5);
    nll.mean()
}

/// He-normal weights (`N(0, 2 / fan_in)`) for a `[fan_in, fan_out]` matrix.
pub(crate) fn he_normal(rng: &mut impl rand::Rng, fan_in: usize, n: usize) -> Vec<f32> {
    let s = (2.0 / fan_in as f64).sqrt();
    (0..n).map(|_| (s * std_normal(rng)) as f32).collect()
}

/// `v` must be finite and > 0.
pub(crate) fn check_positive(field: &'static str, v: f64) -> Result<(), NnError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(NnError::config(field, "a finite number > 0", v))
    }
}

/// `v` must be finite and >= 0.
pub(crate) fn check_non_negative(field: &'static str, v: f64) -> Result<(), NnError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(NnError::config(field, "a finite number >= 0", v))
    }
}

/// `v` must be at least 1.
pub(crate) fn check_at_least_one(field: &'static str, v: usize) -> Result<(), NnError> {
    if v == 0 {
        Err(NnError::config(field, ">= 1", 0))
    } else {
        Ok(())
    }
}

/// `v` must be in the open interval (0, 1).
pub(crate) fn check_fraction(field: &'static str, v: f64) -> Result<(), NnError> {
    if v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(NnError::config(field, "in (0, 1)", v))
    }
}

/// The hyperparameters both models share, as the training driver reads them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Schedule {
    /// Training target.
    pub(crate) label: Label,
    /// Seed of every random stream.
    pub(crate) seed: u64,
    /// Adam learning rate (the initial one when `plateau_patience > 0`).
    pub(crate) learning_rate: f64,
    /// Gradient clipping norm (0: off).
    pub(crate) grad_clip_norm: f64,
    /// Most epochs.
    pub(crate) max_epochs: usize,
    /// Early-stopping patience (epochs).
    pub(crate) patience: usize,
    /// Epochs before the best epoch is tracked: no epoch before it is kept, and
    /// training cannot stop before `min_epochs + patience`.
    pub(crate) min_epochs: usize,
    /// Learning-rate plateau patience (epochs, 0: off).
    pub(crate) plateau_patience: usize,
    /// Share of the trajectories [`train_split`] holds out for validation.
    pub(crate) validation_fraction: f64,
}

/// A model's training configuration, as the shared driver sees it.
pub(crate) trait TrainConfig: Clone + Sync {
    /// Check every field.
    fn check_all(&self) -> Result<(), NnError>;
    /// The shared hyperparameters.
    fn schedule(&self) -> Schedule;
}

/// A model in training: the model-specific half of [`drive`] (its batches, forward
/// pass and loss).
pub(crate) trait Trainee {
    /// The burn module trained.
    type Module: Module;
    /// One batch of an epoch.
    type Batch;
    /// The weights kept from the best epoch, as plain arrays.
    type Weights: Default;
    /// Epoch `epoch` (1-based) begins (a schedule inside the loss may follow it).
    fn start_epoch(&mut self, _epoch: usize) {}
    /// The batches of the next epoch, in the order they are stepped through.
    fn epoch_batches(&mut self) -> Vec<Self::Batch>;
    /// The training loss of one batch and its number of samples (the loss is weighted
    /// by it in the epoch's mean).
    fn batch_loss(&mut self, model: &Self::Module, batch: Self::Batch) -> (Tensor<1>, usize);
    /// The validation loss of the model's current weights (mean weights for the BNN).
    fn validation_loss(&self, model: &Self::Module) -> Result<f64, NnError>;
    /// The model's current weights.
    fn weights(&self, model: &Self::Module) -> Result<Self::Weights, NnError>;
    /// Training and validation samples (knots).
    fn samples(&self) -> (usize, usize);
}

/// The data of a training run: both sets, the raw training rows and targets, and the
/// normalization fitted on them.
pub(crate) struct TrainingSets<'a, C> {
    /// The training config.
    pub(crate) config: &'a C,
    /// The training set.
    pub(crate) train: &'a Dataset,
    /// The validation set.
    pub(crate) validation: &'a Dataset,
    /// Fitted on `inputs` and `targets`.
    pub(crate) normalization: &'a Normalization,
    /// Raw input rows of `train` (row-major, the model's input columns).
    pub(crate) inputs: &'a [f64],
    /// Raw targets of `train` (W), one per sample.
    pub(crate) targets: &'a [f64],
}

/// A predictor the shared driver can train.
pub(crate) trait Trainable: StoredModel<Config: TrainConfig, Weights: Send> {
    /// Columns of a model input row.
    const INPUTS: usize;
    /// The model in training.
    type Trainee: Trainee<Weights = Self::Weights>;
    /// Raw input rows of a dataset (row-major, [`Self::INPUTS`] columns, in the order
    /// of its samples).
    fn input_rows(data: &Dataset) -> Vec<f64>;
    /// The trainee and its initial module (weights on `device`, the autodiff device;
    /// the validation set may live on `inner`, its inner device).
    fn trainee(
        sets: &TrainingSets<'_, Self::Config>,
        device: &Device,
        inner: &Device,
    ) -> Result<(Self::Trainee, <Self::Trainee as Trainee>::Module), NnError>;
}

/// Train on a split of `data` by trajectory into training and validation sets
/// (`validation_fraction`, `seed`); the model records the hash of `data`.
pub(crate) fn train_split<M: Trainable>(
    data: &Dataset,
    cfg: &M::Config,
) -> Result<(M, TrainReport), NnError> {
    cfg.check_all()?;
    let s = cfg.schedule();
    let split = data.split(&SplitConfig {
        seed: s.seed,
        unit: SplitUnit::Trajectory,
        validation_fraction: s.validation_fraction,
        test_fraction: 0.0,
    })?;
    train_model(&split.train, &split.validation, cfg, data.hash())
}

/// Train on `train`, early-stopping on `validation`; the model records the hash of
/// the union of both sets.
pub(crate) fn train_with_validation<M: Trainable>(
    train: &Dataset,
    validation: &Dataset,
    cfg: &M::Config,
) -> Result<(M, TrainReport), NnError> {
    cfg.check_all()?;
    let hash = union_hash(train, validation)?;
    train_model(train, validation, cfg, hash)
}

fn train_model<M: Trainable>(
    train: &Dataset,
    validation: &Dataset,
    cfg: &M::Config,
    dataset_hash: String,
) -> Result<(M, TrainReport), NnError> {
    if train.is_empty() || validation.is_empty() {
        return Err(NnError::Dataset(format!(
            "training needs samples in both sets, got {} training and {} validation",
            train.len(),
            validation.len()
        )));
    }
    let schedule = cfg.schedule();
    let inputs = M::input_rows(train);
    let targets: Vec<f64> = train
        .samples()
        .iter()
        .map(|s| schedule.label.value(s))
        .collect();
    let normalization = Normalization::fit(&inputs, M::INPUTS, &targets);
    let sets = TrainingSets {
        config: cfg,
        train,
        validation,
        normalization: &normalization,
        inputs: &inputs,
        targets: &targets,
    };
    let (weights, report) = single_threaded(|| {
        let device = Device::flex().autodiff();
        let inner = Device::flex();
        let (trainee, model) = M::trainee(&sets, &device, &inner)?;
        drive(trainee, model, &schedule)
    })??;
    let report = TrainReport {
        dataset_hash: dataset_hash.clone(),
        ..report
    };
    let meta = ModelMeta {
        config: cfg.clone(),
        normalization,
        dataset_hash,
        provenance: None,
        reliability: None,
    };
    let p = M::from_parts(meta, weights).map_err(NnError::Training)?;
    Ok((p, report))
}

/// Adam (epsilon 1e-8), clipping each parameter's gradient norm when `grad_clip_norm`
/// is positive.
fn adam(grad_clip_norm: f64) -> burn::optim::ModuleOptimizer {
    AdamConfig::new()
        .with_epsilon(1e-8)
        .with_grad_clipping(
            (grad_clip_norm > 0.0).then_some(GradientClippingConfig::Norm(grad_clip_norm as f32)),
        )
        .init()
}

/// The training loop: epochs of Adam steps over the trainee's batches, the validation
/// loss after each epoch, the learning rate halved on plateaus and early stopping
/// ([`EarlyStopping`]); returns the weights of the best epoch. The report's
/// `dataset_hash` is left empty.
pub(crate) fn drive<T: Trainee>(
    mut trainee: T,
    mut model: T::Module,
    s: &Schedule,
) -> Result<(T::Weights, TrainReport), NnError> {
    let (n_train, n_val) = trainee.samples();
    let mut optim = adam(s.grad_clip_norm);
    let mut stop = EarlyStopping::new(s.learning_rate, s.patience, s.plateau_patience);
    let mut best = T::Weights::default();
    let (mut train_hist, mut val_hist) = (Vec::new(), Vec::new());
    let mut epochs = 0;
    for epoch in 1..=s.max_epochs {
        epochs = epoch;
        trainee.start_epoch(epoch);
        let mut epoch_loss = 0.0;
        for batch in trainee.epoch_batches() {
            let (loss, m) = trainee.batch_loss(&model, batch);
            epoch_loss += scalar(loss.clone())? * m as f64;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(stop.lr, model, grads);
        }
        let train_loss = epoch_loss / n_train as f64;
        let val_loss = trainee.validation_loss(&model)?;
        if !(train_loss.is_finite() && val_loss.is_finite()) {
            return Err(NnError::Training(format!(
                "loss became non-finite at epoch {epoch} (train {train_loss}, validation {val_loss}); lower learning_rate"
            )));
        }
        train_hist.push(train_loss);
        val_hist.push(val_loss);
        let tracked = epoch >= s.min_epochs.min(s.max_epochs);
        if tracked && stop.record(epoch, val_loss) {
            best = trainee.weights(&model)?;
        }
        if tracked && stop.should_stop(epoch) {
            break;
        }
    }
    let report = TrainReport {
        epochs,
        best_epoch: stop.best_epoch,
        stopped_early: epochs < s.max_epochs,
        best_validation_loss: stop.best,
        train_loss: train_hist,
        validation_loss: val_hist,
        train_samples: n_train,
        validation_samples: n_val,
        dataset_hash: String::new(),
    };
    Ok((best, report))
}
