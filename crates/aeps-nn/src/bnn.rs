//! Bayesian MLP power predictor: Bayes by Backprop (Blundell et al. 2015) over the
//! per-knot features, with a learned (heteroscedastic) noise variance.
//!
//! - Inputs: the [`NUM_FEATURES`] features of a knot ([`KnotFeatures`]), standardized
//!   with the training set's mean and standard deviation; target standardized too.
//! - Network: dense ReLU layers (`hidden`, default 32 x 32) to two outputs, the mean
//!   and the log noise variance (clamped to [-20, 20]) of the standardized power.
//! - Weights: mean-field Gaussian `w = mu + softplus(rho) * eps`, `eps ~ N(0, 1)`
//!   (reparameterization trick), one weight draw per batch, prior `N(0, prior_std^2)`.
//! - Loss per batch: mean Gaussian NLL + `kl_weight * KL(q || prior) / n_train`, the
//!   KL weight rising linearly from 0 over the first `kl_anneal_epochs` (50), the log
//!   noise variance floored at a noise std of `min_noise_std_w` (3 W; in prediction
//!   too). Adam, `round(n_train / batch_size)` equal batches of about `batch_size`
//!   (1100, the paper's n) reshuffled each epoch, validation NLL of the mean weights
//!   after each epoch, optionally the learning rate halved after `plateau_patience`
//!   epochs without improvement; the best epoch from `min_epochs` (50) on is kept,
//!   and training stops `patience` (300) epochs after it. The three robust settings
//!   were chosen on validation NLL over 3 seeds x 3 splits by mission
//!   (`examples/robustness.rs`).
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
    Knot, KnotFeatures, NUM_FEATURES, PowerEstimate, PowerPredictor, knot_features,
};
use burn::Tensor;
use burn::module::{Module, Param};
use burn::tensor::Device;
use burn::tensor::activation::softplus;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::NnError;
use crate::dataset::{Dataset, Label};
use crate::kernel::{DenseLayer, KernelOp, LANES, Lane, LaneKernel, MAX_WIDTH, dispatch};
use crate::layout::ParamLayout;
use crate::model_file::{self, ModelKind, ModelMeta, NamedTensor, Provenance, StoredModel};
use crate::reliability::Reliability;
use crate::rng::{Stream, rng_for, std_normal};
use crate::training::{
    self, LOG_VAR_MAX, LOG_VAR_MIN, Schedule, TrainConfig, TrainReport, Trainable, Trainee,
    TrainingSets, batch_count, check_at_least_one, check_fraction, check_non_negative,
    check_positive, gaussian_nll_floored, scalar, single_threaded, tensor1, tensor2, to_vec,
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
    /// Epochs run before the best epoch is tracked: no earlier epoch's weights are
    /// kept, and training cannot stop before `min_epochs + patience` (with
    /// `max_epochs` at or below it, the last epoch is kept). Default 50, chosen with
    /// the noise floor and the annealing on the validation sets of 3 seeds x 3
    /// splits (`examples/robustness.rs`); a model file without the field reads as 0,
    /// how it was trained.
    #[serde(default)]
    pub min_epochs: usize,
    /// Floor on the learned noise standard deviation (W): the log noise variance is
    /// clamped below at `2 ln(min_noise_std_w / target std)` in training and in
    /// prediction, so the NLL cannot be bought by an overconfident noise. 0 leaves
    /// the [-20, 20] clamp alone. Default 3 W (chosen on validation NLL among 0,
    /// 0.5, 2, 3, 4 and 5 W; a model file without the field reads as 0).
    #[serde(default)]
    pub min_noise_std_w: f64,
    /// Epochs over which the KL term's weight rises linearly from 0 to `kl_weight`
    /// (KL annealing; 0: the full weight from the first epoch). Default 50 (a model
    /// file without the field reads as 0).
    #[serde(default)]
    pub kl_anneal_epochs: usize,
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
            min_epochs: 50,
            min_noise_std_w: 3.0,
            kl_anneal_epochs: 50,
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
        check_positive("learning_rate", self.learning_rate)?;
        check_positive("prior_std", self.prior_std)?;
        check_positive("init_posterior_std", self.init_posterior_std)?;
        check_non_negative("kl_weight", self.kl_weight)?;
        check_non_negative("min_noise_std_w", self.min_noise_std_w)?;

        check_non_negative("grad_clip_norm", self.grad_clip_norm)?;
        check_at_least_one("batch_size", self.batch_size)?;
        check_at_least_one("max_epochs", self.max_epochs)?;
        if !(1..=MAX_MC_SAMPLES).contains(&self.mc_samples) {
            return Err(NnError::config("mc_samples", "in 1..=256", self.mc_samples));
        }
        check_fraction("validation_fraction", self.validation_fraction)
    }

    /// The flat parameter vector of the network.
    fn layout(&self) -> ParamLayout {
        ParamLayout::mlp(NUM_FEATURES, &self.hidden, 2)
    }
}

impl TrainConfig for BnnTrainConfig {
    fn check_all(&self) -> Result<(), NnError> {
        self.check()
    }

    fn schedule(&self) -> Schedule {
        Schedule {
            label: self.label,
            seed: self.seed,
            learning_rate: self.learning_rate,
            grad_clip_norm: self.grad_clip_norm,
            max_epochs: self.max_epochs,
            patience: self.patience,
            min_epochs: self.min_epochs,
            plateau_patience: self.plateau_patience,
            validation_fraction: self.validation_fraction,
        }
    }
}

/// The log noise variance's floor, in standardized units, for a noise standard
/// deviation floor of `min_noise_std_w` W and a target standard deviation of
/// `target_std_w` W ([`LOG_VAR_MIN`] when the floor is 0 or lower).
fn log_var_floor(min_noise_std_w: f64, target_std_w: f64) -> f32 {
    if min_noise_std_w > 0.0 && target_std_w > 0.0 {
        ((2.0 * (min_noise_std_w / target_std_w).ln()) as f32).clamp(LOG_VAR_MIN, LOG_VAR_MAX)
    } else {
        LOG_VAR_MIN
    }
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

/// The initial posterior: He-normal means, zero biases, `softplus(rho) =
/// init_posterior_std`, drawn from the `Init` stream of the seed.
fn init_posterior(cfg: &BnnTrainConfig, layout: &ParamLayout, device: &Device) -> BnnModel {
    let mu = layout.init(&mut rng_for(cfg.seed, Stream::Init));
    let rho = vec![inverse_softplus(cfg.init_posterior_std) as f32; layout.len];
    BnnModel {
        mu: Param::from_tensor(tensor1(mu, device).require_grad()),
        rho: Param::from_tensor(tensor1(rho, device).require_grad()),
    }
}

/// KL divergence of `N(mu, sigma^2)` (element-wise) from `N(0, prior_std^2)`, summed.
fn kl_to_prior(mu: Tensor<1>, sigma: Tensor<1>, prior_std: f64) -> Tensor<1> {
    let inv2p = 1.0 / (2.0 * prior_std * prior_std);
    let n = mu.dims()[0] as f64;
    let t = (sigma.clone().square() + mu.square()).mul_scalar(inv2p) - sigma.log();
    t.sum().add_scalar(n * (prior_std.ln() - 0.5))
}

/// Raw inputs (row-major `[n][NUM_FEATURES]`) of features.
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
    training::train_split(data, cfg)
}

/// Train a Bayesian MLP on `train`, early-stopping on `validation`. The model file
/// records the hash of the union of both sets.
pub fn train_bnn_with_validation(
    train: &Dataset,
    validation: &Dataset,
    cfg: &BnnTrainConfig,
) -> Result<(BnnPredictor, TrainReport), NnError> {
    training::train_with_validation(train, validation, cfg)
}

/// A batch of standardized samples: inputs `[m, NUM_FEATURES]`, targets `[m, 1]`, `m`.
type Batch = (Tensor<2>, Tensor<2>, usize);

/// A Bayesian MLP in training: the standardized data, the batch order and the
/// weight-noise stream.
pub(crate) struct BnnTrainee {
    layout: ParamLayout,
    device: Device,
    xs: Vec<f32>,
    ys: Vec<f32>,
    x_all: Tensor<2>,
    y_all: Tensor<2>,
    x_val: Tensor<2>,
    y_val: Tensor<2>,
    n_batches: usize,
    order: Vec<usize>,
    batch_rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    prior_std: f64,
    /// The KL term's full weight per sample (`kl_weight / n_train`).
    kl_scale: f64,
    /// The KL term's weight this epoch (annealed up to `kl_scale`).
    kl_now: f64,
    kl_anneal_epochs: usize,
    log_var_min: f32,
}

impl Trainee for BnnTrainee {
    type Module = BnnModel;
    type Batch = Batch;
    /// Posterior means and rhos.
    type Weights = (Vec<f32>, Vec<f32>);

    fn start_epoch(&mut self, epoch: usize) {
        self.kl_now = if self.kl_anneal_epochs > 0 {
            self.kl_scale * (epoch as f64 / self.kl_anneal_epochs as f64).min(1.0)
        } else {
            self.kl_scale
        };
    }

    /// `round(n / batch_size)` equal batches of samples reshuffled each epoch (one
    /// batch of every sample, unshuffled, when that is 1).
    fn epoch_batches(&mut self) -> Vec<Batch> {
        let n = self.ys.len();
        if self.n_batches == 1 {
            return vec![(self.x_all.clone(), self.y_all.clone(), n)];
        }
        self.order.shuffle(&mut self.batch_rng);
        self.order
            .chunks(n.div_ceil(self.n_batches))
            .map(|idx| {
                let bx: Vec<f32> = idx
                    .iter()
                    .flat_map(|&i| {
                        self.xs[i * NUM_FEATURES..(i + 1) * NUM_FEATURES]
                            .iter()
                            .copied()
                    })
                    .collect();
                let by: Vec<f32> = idx.iter().map(|&i| self.ys[i]).collect();
                let m = idx.len();
                (
                    tensor2(bx, m, NUM_FEATURES, &self.device),
                    tensor2(by, m, 1, &self.device),
                    m,
                )
            })
            .collect()
    }

    /// Gaussian NLL under one weight draw plus the weighted KL term.
    fn batch_loss(&mut self, model: &BnnModel, (bx, by, m): Batch) -> (Tensor<1>, usize) {
        let eps: Vec<f32> = (0..self.layout.len)
            .map(|_| std_normal(&mut self.noise_rng) as f32)
            .collect();
        let eps = tensor1(eps, &self.device);
        let mu = model.mu.val();
        let sigma = softplus(model.rho.val(), 1.0);
        let w = mu.clone() + sigma.clone() * eps;
        let out = self.layout.mlp_forward(&w, bx);
        let loss = gaussian_nll_floored(out, by, self.log_var_min)
            + kl_to_prior(mu, sigma, self.prior_std).mul_scalar(self.kl_now);
        (loss, m)
    }

    /// Gaussian NLL of the mean weights.
    fn validation_loss(&self, model: &BnnModel) -> Result<f64, NnError> {
        let mu = model.mu.val().inner();
        scalar(gaussian_nll_floored(
            self.layout.mlp_forward(&mu, self.x_val.clone()),
            self.y_val.clone(),
            self.log_var_min,
        ))
    }

    fn weights(&self, model: &BnnModel) -> Result<Self::Weights, NnError> {
        Ok((
            to_vec(model.mu.val().inner())?,
            to_vec(model.rho.val().inner())?,
        ))
    }

    fn samples(&self) -> (usize, usize) {
        let [n_val, _] = self.y_val.dims();
        (self.ys.len(), n_val)
    }
}

impl Trainable for BnnPredictor {
    const INPUTS: usize = NUM_FEATURES;
    type Trainee = BnnTrainee;

    fn input_rows(data: &Dataset) -> Vec<f64> {
        feature_rows(data.samples().iter().map(|s| &s.features))
    }

    fn trainee(
        sets: &TrainingSets<'_, BnnTrainConfig>,
        device: &Device,
        inner: &Device,
    ) -> Result<(BnnTrainee, BnnModel), NnError> {
        let cfg = sets.config;
        let norm = sets.normalization;
        let layout = cfg.layout();
        let n = sets.targets.len();
        let (xs, ys) = (norm.inputs(sets.inputs), norm.targets(sets.targets));
        let validation = sets.validation.samples();
        let xv_raw = feature_rows(validation.iter().map(|s| &s.features));
        let yv_raw: Vec<f64> = validation.iter().map(|s| cfg.label.value(s)).collect();
        let nv = yv_raw.len();
        let x_val = tensor2(norm.inputs(&xv_raw), nv, NUM_FEATURES, inner);
        let y_val = tensor2(norm.targets(&yv_raw), nv, 1, inner);
        let x_all = tensor2(xs.clone(), n, NUM_FEATURES, device);
        let y_all = tensor2(ys.clone(), n, 1, device);
        let model = init_posterior(cfg, &layout, device);
        let trainee = BnnTrainee {
            layout,
            device: device.clone(),
            xs,
            ys,
            x_all,
            y_all,
            x_val,
            y_val,
            n_batches: batch_count(n, cfg.batch_size),
            order: (0..n).collect(),
            batch_rng: rng_for(cfg.seed, Stream::Batches),
            noise_rng: rng_for(cfg.seed, Stream::WeightNoise),
            prior_std: cfg.prior_std,
            kl_scale: cfg.kl_weight / n as f64,
            kl_now: cfg.kl_weight / n as f64,
            kl_anneal_epochs: cfg.kl_anneal_epochs,
            log_var_min: log_var_floor(cfg.min_noise_std_w, sets.normalization.target_std),
        };
        Ok((trainee, model))
    }
}

/// A trained Bayesian MLP with its Monte Carlo weight sets drawn.
#[derive(Clone, Debug)]
pub struct BnnPredictor {
    meta: ModelMeta<BnnTrainConfig>,
    mu: Vec<f32>,
    rho: Vec<f32>,
    layout: ParamLayout,
    /// The sampled weight sets, flat (as `mu`), for the burn reference pass.
    sampled: Vec<Vec<f32>>,
    /// The sampled weight sets as kernel layers.
    sets: Vec<Vec<DenseLayer>>,
}

fn softplus_f64(x: f64) -> f64 {
    if x > 20.0 { x } else { x.exp().ln_1p() }
}

impl StoredModel for BnnPredictor {
    const KIND: ModelKind = ModelKind::Bnn;
    type Config = BnnTrainConfig;
    /// Posterior means and rhos.
    type Weights = (Vec<f32>, Vec<f32>);

    fn check_config(config: &BnnTrainConfig) -> Result<(), NnError> {
        config.check()
    }

    fn meta(&self) -> &ModelMeta<BnnTrainConfig> {
        &self.meta
    }

    fn tensors(&self) -> Vec<NamedTensor> {
        vec![
            NamedTensor::new("mu", vec![self.layout.len], self.mu.clone()),
            NamedTensor::new("rho", vec![self.layout.len], self.rho.clone()),
        ]
    }

    fn take_weights(
        path: &Path,
        config: &BnnTrainConfig,
        tensors: &mut Vec<NamedTensor>,
    ) -> Result<Self::Weights, NnError> {
        let len = config.layout().len;
        let rho = model_file::take_tensor(path, tensors, "rho", &[len])?;
        let mu = model_file::take_tensor(path, tensors, "mu", &[len])?;
        Ok((mu, rho))
    }

    /// Build from the posterior parameters; draws the Monte Carlo weight sets from the
    /// `Predictive` stream of `config.seed`.
    fn from_parts(
        meta: ModelMeta<BnnTrainConfig>,
        (mu, rho): Self::Weights,
    ) -> Result<Self, String> {
        let config = &meta.config;
        let layout = config.layout();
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
        meta.normalization.check(NUM_FEATURES)?;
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
            meta,
            mu,
            rho,
            layout,
            sampled,
            sets,
        })
    }
}

impl BnnPredictor {
    /// The hyperparameters it was trained with.
    #[must_use]
    pub fn config(&self) -> &BnnTrainConfig {
        &self.meta.config
    }

    /// SHA-256 of the canonical CSV of the dataset it was trained on.
    #[must_use]
    pub fn dataset_hash(&self) -> &str {
        &self.meta.dataset_hash
    }

    /// Where it came from, when recorded ([`crate::model_file::Provenance`]).
    #[must_use]
    pub fn provenance(&self) -> Option<&Provenance> {
        self.meta.provenance.as_ref()
    }

    /// The same model recording where it came from (saved with it).
    #[must_use]
    pub fn with_provenance(mut self, provenance: Provenance) -> Self {
        self.meta.provenance = Some(provenance);
        self
    }

    /// Its reliability diagrams, when recorded ([`crate::reliability`]).
    #[must_use]
    pub fn reliability(&self) -> Option<&Reliability> {
        self.meta.reliability.as_ref()
    }

    /// The same model recording its reliability diagrams (saved with it).
    #[must_use]
    pub fn with_reliability(mut self, reliability: Reliability) -> Self {
        self.meta.reliability = Some(reliability);
        self
    }

    /// SHA-256 (hex) of the posterior parameters' bytes: equal digests mean
    /// bit-identical weights.
    #[must_use]
    pub fn weights_sha256(&self) -> String {
        model_file::weights_sha256(self)
    }

    /// Save as one versioned JSON model file (see [`crate::model_file`]).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), NnError> {
        model_file::save(self, path.as_ref())
    }

    /// Load a model file written by [`Self::save`]; every inconsistency is an error
    /// naming the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, NnError> {
        model_file::load(path.as_ref())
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
                x[c][l] = self.meta.normalization.input(c, v);
            }
        }
        x
    }

    /// The predictive variance over `features` split into its two parts, each the mean
    /// over the knots (W^2): epistemic (the spread of the Monte Carlo weight sets'
    /// means) and aleatoric (the sets' mean learned noise variance, floored as in
    /// prediction). Their sum at a knot is its predicted std squared. `(0, 0)` for no
    /// features.
    #[must_use]
    pub fn variance_split(&self, features: &[KnotFeatures]) -> (f64, f64) {
        let n = features.len();
        if n == 0 {
            return (0.0, 0.0);
        }
        let out = self.network_outputs(features);
        let sets = self.sets.len();
        let ys = self.meta.normalization.target_std;
        let lo = log_var_floor(self.meta.config.min_noise_std_w, ys);
        let s_inv = 1.0 / sets as f64;
        let (mut epistemic, mut aleatoric) = (0.0, 0.0);
        for r in 0..n {
            let (mut sm, mut sm2, mut sv) = (0.0f64, 0.0f64, 0.0f64);
            for s in 0..sets {
                let i = 2 * (s * n + r);
                let m = f64::from(out[i]);
                sm += m;
                sm2 += m * m;
                sv += f64::from(out[i + 1].clamp(lo, LOG_VAR_MAX)).exp();
            }
            let mean = sm * s_inv;
            epistemic += (sm2 * s_inv - mean * mean).max(0.0) * ys * ys;
            aleatoric += sv * s_inv * ys * ys;
        }
        (epistemic / n as f64, aleatoric / n as f64)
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
        let x = self
            .meta
            .normalization
            .inputs(&feature_rows(features.iter()));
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
        let norm = &p.meta.normalization;
        let (ym, ys) = (norm.target_mean, norm.target_std);
        let lo = log_var_floor(p.meta.config.min_noise_std_w, ys);
        for (fblock, oblock) in self.features.chunks(LANES).zip(self.out.chunks_mut(LANES)) {
            let x = p.input_lanes(fblock);
            let (mut sm, mut sm2, mut sv) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
            p.sets_block(kernel, &x, |_, o| {
                for l in 0..LANES {
                    let m = f64::from(o[0][l]);
                    sm[l] += m;
                    sm2[l] += m * m;
                    sv[l] += f64::from(o[1][l].clamp(lo, LOG_VAR_MAX)).exp();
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

    fn estimate(&self, knots: &[Knot], out: &mut [PowerEstimate]) -> Result<(), CoreError> {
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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normalization::Normalization;

    #[test]
    fn portable_and_dispatched_kernels_agree() {
        let cfg = BnnTrainConfig {
            mc_samples: 3,
            ..BnnTrainConfig::default()
        };
        let layout = cfg.layout();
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
        let meta = ModelMeta {
            config: cfg,
            normalization: norm,
            dataset_hash: String::new(),
            provenance: None,
            reliability: None,
        };
        let p = BnnPredictor::from_parts(meta, (mu, rho)).unwrap();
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
