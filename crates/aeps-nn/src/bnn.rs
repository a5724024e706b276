//! Bayesian MLP power predictor: Bayes by Backprop (Blundell et al. 2015) over the
//! per-knot features, with a learned (heteroscedastic) noise variance.
//!
//! - Inputs: the [`NUM_FEATURES`] features of a knot ([`KnotFeatures`]), standardized
//!   with the training set's mean and standard deviation; target standardized too.
//! - Network: dense ReLU layers (`hidden`, default 32 x 32) to two outputs, the mean
//!   and the log noise variance (clamped to [-20, 20]) of the standardized power.
//! - Weights: mean-field Gaussian `w = mu + softplus(rho) * eps`, `eps ~ N(0, 1)`
//!   (reparameterization trick), one weight draw per batch, prior `N(0, prior_std^2)`.
//! - Loss per batch: mean Gaussian NLL + `kl_weight * KL(q || prior) / n_train`.
//!   Adam, `round(n_train / batch_size)` equal batches of about `batch_size` (1100,
//!   the paper's n) reshuffled each epoch, validation NLL of the mean weights after
//!   each epoch, optionally the learning rate halved after `plateau_patience` epochs
//!   without improvement, early stopping after `patience` (300); the best epoch's
//!   weights are kept.
//! - Prediction: `mc_samples` weight sets drawn once from a seeded RNG when the model
//!   is built or loaded; predictive mean = mean of the sets' means, variance = spread
//!   of the means (epistemic) + mean of the learned noise variances (aleatoric). The
//!   sets are stored as plain f32 arrays and run by a hand-written forward pass.
//!
//! All randomness comes from ChaCha streams of `seed`; training runs on one thread, so
//! training twice on the same data gives bit-identical weights.

use std::path::Path;

use aeps_core::CoreError;
use aeps_core::predictor::{
    Knot, KnotFeatures, NUM_FEATURES, PowerEstimate, PowerPredictor, PredictionSummary,
    check_inputs, knot_features, summarize,
};
use burn::Tensor;
use burn::config::Config;
use burn::grad_clipping::GradientClippingConfig;
use burn::module::{Module, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::Device;
use burn::tensor::activation::softplus;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::NnError;
use crate::dataset::{Dataset, Label, SplitConfig};
use crate::kernel::{DenseLayer, KernelOp, LANES, Lane, LaneKernel, MAX_WIDTH, dispatch};
use crate::layout::ParamLayout;
use crate::model_file::{self, ModelKind, NamedTensor};
use crate::normalization::Normalization;
use crate::rng::{Stream, rng_for, std_normal};
use crate::training::{
    EarlyStopping, LOG_VAR_MAX, LOG_VAR_MIN, TrainReport, batch_count, gaussian_nll, scalar,
    single_threaded, tensor1, tensor2, to_vec,
};

/// Most Monte Carlo weight sets a predictor draws.
pub const MAX_MC_SAMPLES: usize = 256;
/// Knots predicted without a heap allocation (features are kept on the stack).
const STACK_KNOTS: usize = 128;

/// Hyperparameters of the Bayesian MLP (serde; unknown fields are refused).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BnnTrainConfig {
    /// Widths of the hidden ReLU layers. Default `[32, 32]`.
    pub hidden: Vec<usize>,
    /// Training target. Default `simulated`.
    pub label: Label,
    /// Adam learning rate. Default 0.01.
    pub learning_rate: f64,
    /// Largest L2 norm of each parameter tensor's gradient (clipped above it);
    /// 0 turns clipping off. Default 1.
    pub grad_clip_norm: f64,
    /// Samples per batch: the training set is split into `round(n / batch_size)`
    /// equal batches. Default 1100 (the paper's batch size).
    pub batch_size: usize,
    /// Most epochs. Default 2000.
    pub max_epochs: usize,
    /// Epochs without a better validation loss before stopping. Default 300.
    pub patience: usize,
    /// Epochs without a better validation loss before the learning rate is halved
    /// (not below 1/64 of `learning_rate`); 0 keeps it constant. Default 0 (with
    /// Bayes by Backprop a smaller rate mostly slows the growth of the posterior
    /// variances).
    pub plateau_patience: usize,
    /// Share of the trajectories [`train_bnn`] holds out for validation. Default 0.15.
    pub validation_fraction: f64,
    /// Standard deviation of the Gaussian prior over weights. Default 1.
    pub prior_std: f64,
    /// Initial posterior standard deviation `softplus(rho)`. Default 0.001.
    pub init_posterior_std: f64,
    /// Weight of the KL term (1 is the ELBO). Default 1.
    pub kl_weight: f64,
    /// Monte Carlo weight sets drawn for prediction. Default 16.
    pub mc_samples: usize,
    /// Seed of every random stream (split, init, batches, weight noise, MC sets).
    /// Default 0.
    pub seed: u64,
}

impl Default for BnnTrainConfig {
    fn default() -> Self {
        BnnTrainConfig {
            hidden: vec![32, 32],
            label: Label::Simulated,
            learning_rate: 0.01,
            grad_clip_norm: 1.0,
            batch_size: 1100,
            max_epochs: 2000,
            patience: 300,
            plateau_patience: 0,
            validation_fraction: 0.15,
            prior_std: 1.0,
            init_posterior_std: 1e-3,
            kl_weight: 1.0,
            mc_samples: 16,
            seed: 0,
        }
    }
}

fn positive(field: &'static str, v: f64) -> Result<(), NnError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(NnError::config(field, "a finite number > 0", v))
    }
}

impl BnnTrainConfig {
    /// Check every field.
    pub fn check(&self) -> Result<(), NnError> {
        if self.hidden.is_empty() || self.hidden.iter().any(|&h| h == 0 || h > MAX_WIDTH) {
            return Err(NnError::config(
                "hidden",
                "1 or more layer widths in 1..=256",
                format!("{:?}", self.hidden),
            ));
        }
        positive("learning_rate", self.learning_rate)?;
        positive("prior_std", self.prior_std)?;
        positive("init_posterior_std", self.init_posterior_std)?;
        if !(self.kl_weight.is_finite() && self.kl_weight >= 0.0) {
            return Err(NnError::config(
                "kl_weight",
                "a finite number >= 0",
                self.kl_weight,
            ));
        }
        if !(self.grad_clip_norm.is_finite() && self.grad_clip_norm >= 0.0) {
            return Err(NnError::config(
                "grad_clip_norm",
                "a finite number >= 0",
                self.grad_clip_norm,
            ));
        }
        if self.batch_size == 0 {
            return Err(NnError::config("batch_size", ">= 1", 0));
        }
        if self.max_epochs == 0 {
            return Err(NnError::config("max_epochs", ">= 1", 0));
        }
        if !(1..=MAX_MC_SAMPLES).contains(&self.mc_samples) {
            return Err(NnError::config("mc_samples", "in 1..=256", self.mc_samples));
        }
        if !(self.validation_fraction > 0.0 && self.validation_fraction < 1.0) {
            return Err(NnError::config(
                "validation_fraction",
                "in (0, 1)",
                self.validation_fraction,
            ));
        }
        Ok(())
    }

    fn burn_config(&self) -> BnnConfig {
        BnnConfig::new(NUM_FEATURES, self.hidden.clone(), self.seed)
            .with_learning_rate(self.learning_rate)
            .with_grad_clip_norm(self.grad_clip_norm)
            .with_batch_size(self.batch_size)
            .with_max_epochs(self.max_epochs)
            .with_patience(self.patience)
            .with_plateau_patience(self.plateau_patience)
            .with_prior_std(self.prior_std)
            .with_init_posterior_std(self.init_posterior_std)
            .with_kl_weight(self.kl_weight)
    }
}

/// The burn configuration of the network and its training (seed included).
#[derive(Config, Debug)]
pub(crate) struct BnnConfig {
    /// Input features.
    pub n_inputs: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Seed.
    pub seed: u64,
    /// Adam learning rate.
    #[config(default = 0.01)]
    pub learning_rate: f64,
    /// Gradient clipping norm (0: off).
    #[config(default = 1.0)]
    pub grad_clip_norm: f64,
    /// Batch size.
    #[config(default = 1100)]
    pub batch_size: usize,
    /// Most epochs.
    #[config(default = 2000)]
    pub max_epochs: usize,
    /// Early-stopping patience (epochs).
    #[config(default = 300)]
    pub patience: usize,
    /// Learning-rate plateau patience (epochs, 0: off).
    #[config(default = 0)]
    pub plateau_patience: usize,
    /// Prior standard deviation.
    #[config(default = 1.0)]
    pub prior_std: f64,
    /// Initial posterior standard deviation.
    #[config(default = 1e-3)]
    pub init_posterior_std: f64,
    /// KL weight.
    #[config(default = 1.0)]
    pub kl_weight: f64,
}

/// The trainable posterior: flat vectors of weight means and `rho`
/// (`std = softplus(rho)`), laid out by [`ParamLayout::mlp`].
#[derive(Module, Debug)]
pub(crate) struct BnnModel {
    pub(crate) mu: Param<Tensor<1>>,
    pub(crate) rho: Param<Tensor<1>>,
}

fn inverse_softplus(y: f64) -> f64 {
    // ln(exp(y) - 1), stable for small y.
    y + (-(-y).exp_m1()).ln()
}

impl BnnConfig {
    pub(crate) fn layout(&self) -> ParamLayout {
        ParamLayout::mlp(self.n_inputs, &self.hidden, 2)
    }

    /// The initial posterior: He-normal means, zero biases, `softplus(rho) =
    /// init_posterior_std`, drawn from the `Init` stream of the seed.
    pub(crate) fn init(&self, device: &Device) -> BnnModel {
        let layout = self.layout();
        let mu = layout.init(&mut rng_for(self.seed, Stream::Init));
        let rho = vec![inverse_softplus(self.init_posterior_std) as f32; layout.len];
        BnnModel {
            mu: Param::from_tensor(tensor1(mu, device).require_grad()),
            rho: Param::from_tensor(tensor1(rho, device).require_grad()),
        }
    }
}

/// KL divergence of `N(mu, sigma^2)` (element-wise) from `N(0, prior_std^2)`, summed.
fn kl_to_prior(mu: Tensor<1>, sigma: Tensor<1>, prior_std: f64) -> Tensor<1> {
    let inv2p = 1.0 / (2.0 * prior_std * prior_std);
    let n = mu.dims()[0] as f64;
    let t = (sigma.clone().square() + mu.square()).mul_scalar(inv2p) - sigma.log();
    t.sum().add_scalar(n * (prior_std.ln() - 0.5))
}

/// Standardized inputs (row-major `[n][NUM_FEATURES]`) of features.
fn feature_rows<'a>(features: impl Iterator<Item = &'a KnotFeatures>) -> Vec<f64> {
    features.flat_map(|f| f.to_array()).collect()
}

/// Train a Bayesian MLP: splits `data` by trajectory into training and validation sets
/// (`validation_fraction`, `seed`), then [`train_bnn_with_validation`]. The model file
/// records the hash of `data`.
pub fn train_bnn(
    data: &Dataset,
    cfg: &BnnTrainConfig,
) -> Result<(BnnPredictor, TrainReport), NnError> {
    cfg.check()?;
    let split = data.split(&SplitConfig {
        seed: cfg.seed,
        validation_fraction: cfg.validation_fraction,
        test_fraction: 0.0,
    })?;
    train_inner(&split.train, &split.validation, cfg, data.hash())
}

/// Train a Bayesian MLP on `train`, early-stopping on `validation`. The model file
/// records the hash of the union of both sets.
pub fn train_bnn_with_validation(
    train: &Dataset,
    validation: &Dataset,
    cfg: &BnnTrainConfig,
) -> Result<(BnnPredictor, TrainReport), NnError> {
    cfg.check()?;
    let hash = crate::dataset::union_hash(train, validation)?;
    train_inner(train, validation, cfg, hash)
}

fn train_inner(
    train: &Dataset,
    validation: &Dataset,
    cfg: &BnnTrainConfig,
    dataset_hash: String,
) -> Result<(BnnPredictor, TrainReport), NnError> {
    if train.is_empty() || validation.is_empty() {
        return Err(NnError::Dataset(format!(
            "training needs samples in both sets, got {} training and {} validation",
            train.len(),
            validation.len()
        )));
    }
    let bc = cfg.burn_config();
    let label = cfg.label;
    let x_raw = feature_rows(train.samples().iter().map(|s| &s.features));
    let y_raw: Vec<f64> = train.samples().iter().map(|s| label.value(s)).collect();
    let norm = Normalization::fit(&x_raw, NUM_FEATURES, &y_raw);
    let (mu, rho, report) = single_threaded(|| {
        let xv_raw = feature_rows(validation.samples().iter().map(|s| &s.features));
        let yv_raw: Vec<f64> = validation
            .samples()
            .iter()
            .map(|s| label.value(s))
            .collect();
        run_training(&bc, &norm, (&x_raw, &y_raw), (&xv_raw, &yv_raw))
    })??;
    let report = TrainReport {
        dataset_hash: dataset_hash.clone(),
        ..report
    };
    let p = BnnPredictor::from_parts(cfg.clone(), norm, mu, rho, dataset_hash)
        .map_err(NnError::Training)?;
    Ok((p, report))
}

fn normalized(norm: &Normalization, x: &[f64], y: &[f64]) -> (Vec<f32>, Vec<f32>) {
    let xs = x
        .iter()
        .enumerate()
        .map(|(k, &v)| norm.input(k % NUM_FEATURES, v))
        .collect();
    let ys = y.iter().map(|&v| norm.target(v)).collect();
    (xs, ys)
}

type Trained = (Vec<f32>, Vec<f32>, TrainReport);

fn run_training(
    bc: &BnnConfig,
    norm: &Normalization,
    (x_raw, y_raw): (&[f64], &[f64]),
    (xv_raw, yv_raw): (&[f64], &[f64]),
) -> Result<Trained, NnError> {
    let device = Device::flex().autodiff();
    let inner = Device::flex();
    let layout = bc.layout();
    let n = y_raw.len();
    let (xs, ys) = normalized(norm, x_raw, y_raw);
    let (xvs, yvs) = normalized(norm, xv_raw, yv_raw);
    let x_val = tensor2(xvs, yv_raw.len(), NUM_FEATURES, &inner);
    let y_val = tensor2(yvs, yv_raw.len(), 1, &inner);
    let n_batches = batch_count(n, bc.batch_size);
    let full_batch = n_batches == 1;
    let x_all = tensor2(xs.clone(), n, NUM_FEATURES, &device);
    let y_all = tensor2(ys.clone(), n, 1, &device);

    let mut model = bc.init(&device);
    let mut optim = AdamConfig::new()
        .with_epsilon(1e-8)
        .with_grad_clipping(
            (bc.grad_clip_norm > 0.0)
                .then_some(GradientClippingConfig::Norm(bc.grad_clip_norm as f32)),
        )
        .init();
    let mut batch_rng = rng_for(bc.seed, Stream::Batches);
    let mut noise_rng = rng_for(bc.seed, Stream::WeightNoise);
    let mut order: Vec<usize> = (0..n).collect();
    let kl_scale = bc.kl_weight / n as f64;
    let mut stop = EarlyStopping::new(bc.learning_rate, bc.patience, bc.plateau_patience);
    let (mut best_mu, mut best_rho) = (Vec::new(), Vec::new());
    let (mut train_hist, mut val_hist) = (Vec::new(), Vec::new());
    let mut epochs = 0;
    for epoch in 1..=bc.max_epochs {
        epochs = epoch;
        let batches: Vec<(Tensor<2>, Tensor<2>, usize)> = if full_batch {
            vec![(x_all.clone(), y_all.clone(), n)]
        } else {
            order.shuffle(&mut batch_rng);
            order
                .chunks(n.div_ceil(n_batches))
                .map(|idx| {
                    let bx: Vec<f32> = idx
                        .iter()
                        .flat_map(|&i| xs[i * NUM_FEATURES..(i + 1) * NUM_FEATURES].iter().copied())
                        .collect();
                    let by: Vec<f32> = idx.iter().map(|&i| ys[i]).collect();
                    let m = idx.len();
                    (
                        tensor2(bx, m, NUM_FEATURES, &device),
                        tensor2(by, m, 1, &device),
                        m,
                    )
                })
                .collect()
        };
        let mut epoch_loss = 0.0;
        for (bx, by, m) in batches {
            let eps: Vec<f32> = (0..layout.len)
                .map(|_| std_normal(&mut noise_rng) as f32)
                .collect();
            let eps = tensor1(eps, &device);
            let mu = model.mu.val();
            let sigma = softplus(model.rho.val(), 1.0);
            let w = mu.clone() + sigma.clone() * eps;
            let out = layout.mlp_forward(&w, bx);
            let loss =
                gaussian_nll(out, by) + kl_to_prior(mu, sigma, bc.prior_std).mul_scalar(kl_scale);
            epoch_loss += scalar(loss.clone())? * m as f64;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(stop.lr, model, grads);
        }
        let train_loss = epoch_loss / n as f64;
        let mu_inner = model.mu.val().inner();
        let val_loss = scalar(gaussian_nll(
            layout.mlp_forward(&mu_inner, x_val.clone()),
            y_val.clone(),
        ))?;
        if !(train_loss.is_finite() && val_loss.is_finite()) {
            return Err(NnError::Training(format!(
                "loss became non-finite at epoch {epoch} (train {train_loss}, validation {val_loss}); lower learning_rate"
            )));
        }
        train_hist.push(train_loss);
        val_hist.push(val_loss);
        if stop.record(epoch, val_loss) {
            best_mu = to_vec(mu_inner)?;
            best_rho = to_vec(model.rho.val().inner())?;
        }
        if stop.should_stop(epoch) {
            break;
        }
    }
    let report = TrainReport {
        epochs,
        best_epoch: stop.best_epoch,
        stopped_early: epochs < bc.max_epochs,
        best_validation_loss: stop.best,
        train_loss: train_hist,
        validation_loss: val_hist,
        train_samples: n,
        validation_samples: yv_raw.len(),
        dataset_hash: String::new(),
    };
    Ok((best_mu, best_rho, report))
}

/// A trained Bayesian MLP with its Monte Carlo weight sets drawn.
#[derive(Clone, Debug)]
pub struct BnnPredictor {
    config: BnnTrainConfig,
    normalization: Normalization,
    mu: Vec<f32>,
    rho: Vec<f32>,
    dataset_hash: String,
    layout: ParamLayout,
    /// The sampled weight sets, flat (as `mu`), for the burn reference pass.
    sampled: Vec<Vec<f32>>,
    /// The sampled weight sets as kernel layers.
    sets: Vec<Vec<DenseLayer>>,
}

fn softplus_f64(x: f64) -> f64 {
    if x > 20.0 { x } else { x.exp().ln_1p() }
}

impl BnnPredictor {
    /// Build from the posterior parameters; draws the Monte Carlo weight sets from the
    /// `Predictive` stream of `config.seed`. Errors name the inconsistent part.
    pub(crate) fn from_parts(
        config: BnnTrainConfig,
        normalization: Normalization,
        mu: Vec<f32>,
        rho: Vec<f32>,
        dataset_hash: String,
    ) -> Result<Self, String> {
        let layout = ParamLayout::mlp(NUM_FEATURES, &config.hidden, 2);
        if mu.len() != layout.len || rho.len() != layout.len {
            return Err(format!(
                "posterior has {} means and {} rhos, the network needs {}",
                mu.len(),
                rho.len(),
                layout.len
            ));
        }
        if !mu.iter().chain(&rho).all(|v| v.is_finite()) {
            return Err("posterior holds a non-finite value".into());
        }
        normalization.check(NUM_FEATURES)?;
        let mut rng = rng_for(config.seed, Stream::Predictive);
        let sigma: Vec<f64> = rho.iter().map(|&r| softplus_f64(f64::from(r))).collect();
        let sampled: Vec<Vec<f32>> = (0..config.mc_samples)
            .map(|_| {
                mu.iter()
                    .zip(&sigma)
                    .map(|(&m, &s)| (f64::from(m) + s * std_normal(&mut rng)) as f32)
                    .collect()
            })
            .collect();
        let sets = sampled.iter().map(|w| layout.mlp_kernel(w)).collect();
        Ok(BnnPredictor {
            config,
            normalization,
            mu,
            rho,
            dataset_hash,
            layout,
            sampled,
            sets,
        })
    }

    /// The hyperparameters it was trained with.
    #[must_use]
    pub fn config(&self) -> &BnnTrainConfig {
        &self.config
    }

    /// SHA-256 of the canonical CSV of the dataset it was trained on.
    #[must_use]
    pub fn dataset_hash(&self) -> &str {
        &self.dataset_hash
    }

    /// SHA-256 (hex) of the posterior parameters' bytes: equal digests mean
    /// bit-identical weights.
    #[must_use]
    pub fn weights_sha256(&self) -> String {
        model_file::tensors_sha256(&self.tensors())
    }

    fn tensors(&self) -> Vec<NamedTensor> {
        vec![
            NamedTensor::new("mu", vec![self.layout.len], self.mu.clone()),
            NamedTensor::new("rho", vec![self.layout.len], self.rho.clone()),
        ]
    }

    /// Save as one versioned JSON model file (see [`crate::model_file`]).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), NnError> {
        model_file::write(
            path.as_ref(),
            ModelKind::Bnn,
            &self.config,
            &self.normalization,
            &self.dataset_hash,
            self.tensors(),
        )
    }

    /// Load a model file written by [`Self::save`]; every inconsistency is an error
    /// naming the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, NnError> {
        let path = path.as_ref();
        let f = model_file::read::<BnnTrainConfig>(path, ModelKind::Bnn)?;
        let corrupt = |detail: String| NnError::Corrupt {
            path: path.to_path_buf(),
            detail,
        };
        f.config
            .check()
            .map_err(|e| corrupt(format!("invalid config: {e}")))?;
        let len = ParamLayout::mlp(NUM_FEATURES, &f.config.hidden, 2).len;
        let mut tensors = f.tensors;
        let rho = model_file::take_tensor(path, &mut tensors, "rho", &[len])?;
        let mu = model_file::take_tensor(path, &mut tensors, "mu", &[len])?;
        model_file::no_extra_tensors(path, &tensors)?;
        BnnPredictor::from_parts(f.config, f.normalization, mu, rho, f.dataset_hash)
            .map_err(corrupt)
    }

    /// Predict from features directly (one estimate per feature row into `out`).
    pub fn predict_features(
        &self,
        features: &[KnotFeatures],
        out: &mut [PowerEstimate],
    ) -> Result<(), CoreError> {
        if features.len() != out.len() {
            return Err(CoreError::BufferLength {
                expected: features.len(),
                got: out.len(),
            });
        }
        dispatch(PredictOp {
            p: self,
            features,
            out,
        });
        Ok(())
    }

    /// Run every Monte Carlo set on one block; `visit(set, outputs)`.
    #[inline(always)]
    fn sets_block<K: LaneKernel>(
        &self,
        kernel: K,
        x: &[Lane; NUM_FEATURES],
        mut visit: impl FnMut(usize, &[Lane]),
    ) {
        let mut buf_a = [[0.0f32; LANES]; MAX_WIDTH];
        let mut buf_b = [[0.0f32; LANES]; MAX_WIDTH];
        for (s, set) in self.sets.iter().enumerate() {
            visit(s, kernel.mlp(set, x, &mut buf_a, &mut buf_b));
        }
    }

    #[inline(always)]
    fn input_lanes(&self, block: &[KnotFeatures]) -> [Lane; NUM_FEATURES] {
        let mut x = [[0.0f32; LANES]; NUM_FEATURES];
        for (l, f) in block.iter().enumerate() {
            for (c, v) in f.to_array().into_iter().enumerate() {
                x[c][l] = self.normalization.input(c, v);
            }
        }
        x
    }

    /// Raw network outputs of every Monte Carlo set from the hand-written forward
    /// pass: `[set][row][mean, log variance]` flattened, standardized units.
    #[must_use]
    pub fn network_outputs(&self, features: &[KnotFeatures]) -> Vec<f32> {
        dispatch(OutputsOp { p: self, features })
    }

    /// The same outputs as [`Self::network_outputs`] from burn's forward pass on the
    /// same weight sets (a slow reference, for tests).
    pub fn network_outputs_burn(&self, features: &[KnotFeatures]) -> Result<Vec<f32>, NnError> {
        let n = features.len();
        let device = Device::flex();
        let x: Vec<f32> = features
            .iter()
            .flat_map(|f| {
                f.to_array()
                    .into_iter()
                    .enumerate()
                    .map(|(c, v)| self.normalization.input(c, v))
            })
            .collect();
        single_threaded(|| {
            let x = tensor2(x, n, NUM_FEATURES, &device);
            let mut all = Vec::with_capacity(self.sampled.len() * n * 2);
            for w in &self.sampled {
                let w = tensor1(w.clone(), &device);
                all.extend(to_vec(self.layout.mlp_forward(&w, x.clone()))?);
            }
            Ok(all)
        })?
    }
}

struct PredictOp<'a> {
    p: &'a BnnPredictor,
    features: &'a [KnotFeatures],
    out: &'a mut [PowerEstimate],
}

impl KernelOp for PredictOp<'_> {
    type Output = ();
    #[inline(always)]
    fn run<K: LaneKernel>(self, kernel: K) {
        let p = self.p;
        let s_inv = 1.0 / p.sets.len() as f64;
        let (ym, ys) = (p.normalization.target_mean, p.normalization.target_std);
        for (fblock, oblock) in self.features.chunks(LANES).zip(self.out.chunks_mut(LANES)) {
            let x = p.input_lanes(fblock);
            let (mut sm, mut sm2, mut sv) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
            p.sets_block(kernel, &x, |_, o| {
                for l in 0..LANES {
                    let m = f64::from(o[0][l]);
                    sm[l] += m;
                    sm2[l] += m * m;
                    sv[l] += f64::from(o[1][l].clamp(LOG_VAR_MIN, LOG_VAR_MAX)).exp();
                }
            });
            for (l, e) in oblock.iter_mut().enumerate() {
                let mean = sm[l] * s_inv;
                let var = (sm2[l] * s_inv - mean * mean).max(0.0) + sv[l] * s_inv;
                *e = PowerEstimate {
                    mean_w: ym + ys * mean,
                    std_w: ys * var.sqrt(),
                };
            }
        }
    }
}

struct OutputsOp<'a> {
    p: &'a BnnPredictor,
    features: &'a [KnotFeatures],
}

impl KernelOp for OutputsOp<'_> {
    type Output = Vec<f32>;
    #[inline(always)]
    fn run<K: LaneKernel>(self, kernel: K) -> Vec<f32> {
        let n = self.features.len();
        let mut out = vec![0.0f32; self.p.sets.len() * n * 2];
        for (b, block) in self.features.chunks(LANES).enumerate() {
            let x = self.p.input_lanes(block);
            self.p.sets_block(kernel, &x, |s, o| {
                for (l, (m, v)) in o[0].iter().zip(&o[1]).take(block.len()).enumerate() {
                    let r = s * n + b * LANES + l;
                    out[2 * r] = *m;
                    out[2 * r + 1] = *v;
                }
            });
        }
        out
    }
}

impl PowerPredictor for BnnPredictor {
    fn name(&self) -> &str {
        "bnn"
    }

    fn predict(
        &self,
        knots: &[Knot],
        out: &mut [PowerEstimate],
    ) -> Result<PredictionSummary, CoreError> {
        check_inputs(knots, out)?;
        let n = knots.len();
        if n <= STACK_KNOTS {
            let mut buf = [KnotFeatures::default(); STACK_KNOTS];
            knot_features(knots, &mut buf[..n])?;
            self.predict_features(&buf[..n], out)?;
        } else {
            let mut buf = vec![KnotFeatures::default(); n];
            knot_features(knots, &mut buf)?;
            self.predict_features(&buf, out)?;
        }
        Ok(summarize(knots, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_and_dispatched_kernels_agree() {
        let cfg = BnnTrainConfig {
            mc_samples: 3,
            ..BnnTrainConfig::default()
        };
        let layout = ParamLayout::mlp(NUM_FEATURES, &cfg.hidden, 2);
        let mut rng = rng_for(9, Stream::Init);
        let mu: Vec<f32> = (0..layout.len)
            .map(|_| (0.3 * std_normal(&mut rng)) as f32)
            .collect();
        let rho = vec![-4.0f32; layout.len];
        let norm = Normalization {
            input_mean: vec![1.0; NUM_FEATURES],
            input_std: vec![2.0; NUM_FEATURES],
            target_mean: 80.0,
            target_std: 20.0,
        };
        let p = BnnPredictor::from_parts(cfg, norm, mu, rho, String::new()).unwrap();
        let features: Vec<KnotFeatures> = (0..21)
            .map(|i| {
                let v = f64::from(i) * 0.3;
                crate::dataset::features_from_array([v, 1.0 - v, 0.5, v * v, 30.0, 0.1])
            })
            .collect();
        let portable = OutputsOp {
            p: &p,
            features: &features,
        }
        .run(crate::kernel::Portable);
        let best = p.network_outputs(&features);
        for (a, b) in portable.iter().zip(&best) {
            assert!((a - b).abs() <= 1e-5 * a.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn predictors_are_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<BnnPredictor>();
        check::<crate::GnnPredictor>();
    }

    #[test]
    fn inverse_softplus_inverts() {
        for y in [1e-4, 1e-3, 0.5, 3.0] {
            assert!((softplus_f64(inverse_softplus(y)) - y).abs() < 1e-12 * y.max(1.0));
        }
    }

    #[test]
    fn config_check_names_the_field() {
        let e = BnnTrainConfig {
            hidden: vec![],
            ..BnnTrainConfig::default()
        }
        .check()
        .unwrap_err()
        .to_string();
        assert!(e.contains("hidden"), "{e}");
        let e = BnnTrainConfig {
            mc_samples: 0,
            ..BnnTrainConfig::default()
        }
        .check()
        .unwrap_err()
        .to_string();
        assert!(e.contains("mc_samples"), "{e}");
    }
}
