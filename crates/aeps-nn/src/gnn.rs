//! Graph neural network power predictor over the trajectory's waypoint graph.
//!
//! - Graph: one node per knot; directed edges between consecutive knots, both
//!   directions (a chain), typed "from the predecessor" and "from the successor".
//!   Node inputs ([`GNN_INPUTS`]): the knot's [`KnotFeatures`] (speed, |acceleration|,
//!   climb rate, |curvature|, the trajectory's length and mean |curvature|) and its
//!   position relative to the first knot as distance along the path (m) and height
//!   (m), standardized with the training set's statistics. (Horizontal x/y offsets
//!   are left out: they depend on the plan's heading, not its power.)
//! - Network (hidden width H, default 32): an encoder `h = relu(x W_e + b_e)`, then
//!   `rounds` (default 3) of GraphSAGE-style message passing,
//!   `h_i = relu(h_i W_self + b + h_{i-1} W_prev + h_{i+1} W_next)` (a missing
//!   neighbour contributes 0; computed with shifted copies of the node matrix since
//!   the graph is a chain). Typed edges let the network tell speeding up from
//!   braking, which mean aggregation over undirected neighbours cannot and the
//!   per-knot features do not say. Then mean pooling over the graph and a readout per
//!   node `r = relu(h W_rn + b_rn + pool(h) W_rg)`, `out = r W_o + b_o` = (mean, log
//!   noise variance) of the standardized power.
//! - Training: Adam on the Gaussian NLL, batches of whole trajectories of about
//!   `batch_size` knots (1100), learning rate halved on validation plateaus, early
//!   stopping on the validation NLL, all randomness from ChaCha streams of `seed`, on
//!   one thread (bit-identical reruns).
//! - Prediction: a hand-written f32 forward pass over the plain weights, blocks of
//!   eight knots at a time (mean and standard deviation `sqrt(exp(log variance))` per
//!   knot).

use std::path::Path;

use aeps_core::CoreError;
use aeps_core::predictor::{
    Knot, KnotFeatures, NUM_FEATURES, PowerEstimate, PowerPredictor, knot_features,
};
use aeps_core::sample::PowerSample;
use burn::Tensor;
use burn::module::{Module, Param};
use burn::tensor::Device;
use burn::tensor::activation::relu;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::NnError;
use crate::dataset::{Dataset, Label};
use crate::kernel::{DenseLayer, KernelOp, LANES, Lane, LaneKernel, MAX_WIDTH, dispatch};
use crate::layout::ParamLayout;
use crate::model_file::{self, ModelKind, ModelMeta, NamedTensor, Provenance, StoredModel};
use crate::normalization::Normalization;
use crate::reliability::Reliability;
use crate::rng::{Stream, rng_for};
use crate::training::{
    self, LOG_VAR_MAX, LOG_VAR_MIN, Schedule, TrainConfig, TrainReport, Trainable, Trainee,
    TrainingSets, batch_count, check_at_least_one, check_fraction, check_non_negative,
    check_positive, gaussian_nll, scalar, single_threaded, tensor1, tensor2, to_vec,
};

/// Node inputs: the knot features, the distance along the path from the first knot
/// and the height relative to it.
pub const GNN_INPUTS: usize = NUM_FEATURES + 2;

/// Hyperparameters of the GNN (serde; unknown fields are refused).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GnnTrainConfig {
    /// Hidden width of every layer. Default 32.
    pub hidden: usize,
    /// Rounds of message passing. Default 3.
    pub rounds: usize,
    /// Training target. Default `simulated`.
    pub label: Label,
    /// Adam learning rate. Default 0.005.
    pub learning_rate: f64,
    /// Largest L2 norm of the gradient (clipped above it); 0 turns clipping off.
    /// Default 1.
    pub grad_clip_norm: f64,
    /// Knots per batch: whole trajectories are packed into `round(n / batch_size)`
    /// batches of about equal size. Default 1100.
    pub batch_size: usize,
    /// Most epochs. Default 2000.
    pub max_epochs: usize,
    /// Epochs without a better validation loss before stopping. Default 300.
    pub patience: usize,
    /// Epochs without a better validation loss before the learning rate is halved
    /// (not below 1/64 of `learning_rate`); 0 keeps it constant. Default 0 (on the
    /// synthetic data halving did not help).
    pub plateau_patience: usize,
    /// Share of the trajectories [`train_gnn`] holds out for validation. Default 0.15.
    pub validation_fraction: f64,
    /// Seed of every random stream (split, init, batches). Default 0.
    pub seed: u64,
}

impl Default for GnnTrainConfig {
    fn default() -> Self {
        GnnTrainConfig {
            hidden: 32,
            rounds: 3,
            label: Label::Simulated,
            learning_rate: 0.005,
            grad_clip_norm: 1.0,
            batch_size: 1100,
            max_epochs: 2000,
            patience: 300,
            plateau_patience: 0,
            validation_fraction: 0.15,
            seed: 0,
        }
    }
}

impl GnnTrainConfig {
    /// Check every field.
    pub fn check(&self) -> Result<(), NnError> {
        if !(1..=MAX_WIDTH).contains(&self.hidden) {
            return Err(NnError::config("hidden", "in 1..=256", self.hidden));
        }
        if self.rounds > 16 {
            return Err(NnError::config("rounds", "in 0..=16", self.rounds));
        }
        check_positive("learning_rate", self.learning_rate)?;
        check_non_negative("grad_clip_norm", self.grad_clip_norm)?;
        check_at_least_one("batch_size", self.batch_size)?;
        check_at_least_one("max_epochs", self.max_epochs)?;
        check_fraction("validation_fraction", self.validation_fraction)
    }

    /// The layers of the network.
    fn layout(&self) -> GnnLayout {
        GnnLayout::new(GNN_INPUTS, self.hidden, self.rounds)
    }
}

impl TrainConfig for GnnTrainConfig {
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
            min_epochs: 0,
            plateau_patience: self.plateau_patience,
            validation_fraction: self.validation_fraction,
        }
    }
}

/// The layers of the GNN in its flat parameter vector.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct GnnLayout {
    pub(crate) params: ParamLayout,
    rounds: usize,
}

const ENCODER: usize = 0;

impl GnnLayout {
    pub(crate) fn new(n_inputs: usize, hidden: usize, rounds: usize) -> Self {
        let mut p = ParamLayout::default();
        p.push("encoder", n_inputs, hidden, true);
        // Layers summed into one pre-activation share the He fan-in.
        for r in 0..rounds {
            p.push(&format!("round{r}.self"), hidden, hidden, true);
            p.with_init_fan_in(3 * hidden);
            p.push(&format!("round{r}.prev"), hidden, hidden, false);
            p.with_init_fan_in(3 * hidden);
            p.push(&format!("round{r}.next"), hidden, hidden, false);
            p.with_init_fan_in(3 * hidden);
        }
        p.push("readout.node", hidden, hidden, true);
        p.with_init_fan_in(2 * hidden);
        p.push("readout.graph", hidden, hidden, false);
        p.with_init_fan_in(2 * hidden);
        p.push("output", hidden, 2, true);
        p.with_init_fan_in(0);
        GnnLayout { params: p, rounds }
    }
    fn self_layer(r: usize) -> usize {
        1 + 3 * r
    }
    fn prev_layer(r: usize) -> usize {
        2 + 3 * r
    }
    fn next_layer(r: usize) -> usize {
        3 + 3 * r
    }
    fn readout_node(&self) -> usize {
        1 + 3 * self.rounds
    }
    fn readout_graph(&self) -> usize {
        2 + 3 * self.rounds
    }
    fn output(&self) -> usize {
        3 + 3 * self.rounds
    }

    /// burn's forward pass over a batch of graphs.
    fn forward(&self, w: &Tensor<1>, b: &GraphBatch) -> Tensor<2> {
        let p = &self.params;
        let mut h = relu(p.apply(w, ENCODER, b.x.clone()));
        for r in 0..self.rounds {
            let (prev, next) = b.neighbours(h.clone());
            h = relu(
                p.apply(w, Self::self_layer(r), h)
                    + p.apply(w, Self::prev_layer(r), prev)
                    + p.apply(w, Self::next_layer(r), next),
            );
        }
        let pooled = b.pool.clone().matmul(h.clone());
        let graph_term = b
            .broadcast
            .clone()
            .matmul(p.apply(w, self.readout_graph(), pooled));
        let r = relu(p.apply(w, self.readout_node(), h) + graph_term);
        p.apply(w, self.output(), r)
    }
}

/// The trainable weights, flat, laid out by [`GnnLayout`].
#[derive(Module, Debug)]
pub(crate) struct GnnModel {
    pub(crate) weights: Param<Tensor<1>>,
}

/// He-normal weights, zero biases, from the `Init` stream of the seed.
fn init_weights(seed: u64, layout: &GnnLayout, device: &Device) -> GnnModel {
    let w = layout.params.init(&mut rng_for(seed, Stream::Init));
    GnnModel {
        weights: Param::from_tensor(tensor1(w, device).require_grad()),
    }
}

/// Node inputs of one graph, row-major `[len][GNN_INPUTS]`, raw units.
fn node_inputs(features: &[KnotFeatures], positions: impl Iterator<Item = [f64; 3]>) -> Vec<f64> {
    let mut rows = Vec::with_capacity(features.len() * GNN_INPUTS);
    let (mut first, mut last): (Option<[f64; 3]>, Option<[f64; 3]>) = (None, None);
    let mut along = 0.0;
    for (f, p) in features.iter().zip(positions) {
        let o = *first.get_or_insert(p);
        if let Some(q) = last {
            along += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        }
        last = Some(p);
        rows.extend_from_slice(&f.to_array());
        rows.extend_from_slice(&[along, p[2] - o[2]]);
    }
    rows
}

fn sample_inputs(traj: &[PowerSample]) -> Vec<f64> {
    let f: Vec<KnotFeatures> = traj.iter().map(|s| s.features).collect();
    node_inputs(&f, traj.iter().map(|s| s.position))
}

/// One graph, standardized.
struct Graph {
    x: Vec<f32>,
    y: Vec<f32>,
}

/// Batch tensors of several graphs stacked node-wise.
struct GraphBatch {
    x: Tensor<2>,
    y: Tensor<2>,
    /// 1 where the node has a predecessor in its graph, `[n, 1]`.
    has_prev: Tensor<2>,
    /// 1 where the node has a successor in its graph, `[n, 1]`.
    has_next: Tensor<2>,
    /// Mean pooling `[graphs, n]`.
    pool: Tensor<2>,
    /// One-hot graph membership `[n, graphs]`.
    broadcast: Tensor<2>,
    n: usize,
}

impl GraphBatch {
    fn new(graphs: &[&Graph], device: &Device) -> Self {
        let n: usize = graphs.iter().map(|g| g.y.len()).sum();
        let ng = graphs.len();
        let (mut x, mut y) = (Vec::with_capacity(n * GNN_INPUTS), Vec::with_capacity(n));
        let (mut prev, mut next) = (vec![0.0; n], vec![0.0; n]);
        let (mut pool, mut bc) = (vec![0.0; ng * n], vec![0.0; n * ng]);
        let mut start = 0;
        for (gi, g) in graphs.iter().enumerate() {
            let len = g.y.len();
            x.extend_from_slice(&g.x);
            y.extend_from_slice(&g.y);
            for k in 0..len {
                let i = start + k;
                let (p, q) = (k > 0, k + 1 < len);
                prev[i] = f32::from(u8::from(p));
                next[i] = f32::from(u8::from(q));
                pool[gi * n + i] = 1.0 / len as f32;
                bc[i * ng + gi] = 1.0;
            }
            start += len;
        }
        GraphBatch {
            x: tensor2(x, n, GNN_INPUTS, device),
            y: tensor2(y, n, 1, device),
            has_prev: tensor2(prev, n, 1, device),
            has_next: tensor2(next, n, 1, device),
            pool: tensor2(pool, ng, n, device),
            broadcast: tensor2(bc, n, ng, device),
            n,
        }
    }

    /// Each node's predecessor and successor rows (0 where there is none): the node
    /// matrix shifted down and up by one row, masked where a shift crosses a graph
    /// boundary.
    fn neighbours(&self, h: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let [n, d] = h.dims();
        if n < 2 {
            return (h.clone().zeros_like(), h.zeros_like());
        }
        let zero = Tensor::<2>::zeros([1, d], &h.device());
        let prev = Tensor::cat(vec![zero.clone(), h.clone().slice([0..n - 1, 0..d])], 0);
        let next = Tensor::cat(vec![h.slice([1..n, 0..d]), zero], 0);
        (prev * self.has_prev.clone(), next * self.has_next.clone())
    }
}

/// Train a GNN: splits `data` by trajectory into training and validation sets
/// (`validation_fraction`, `seed`), then [`train_gnn_with_validation`]. The model file
/// records the hash of `data`.
pub fn train_gnn(
    data: &Dataset,
    cfg: &GnnTrainConfig,
) -> Result<(GnnPredictor, TrainReport), NnError> {
    training::train_split(data, cfg)
}

/// Train a GNN on `train`, early-stopping on `validation`. The model file records the
/// hash of the union of both sets.
pub fn train_gnn_with_validation(
    train: &Dataset,
    validation: &Dataset,
    cfg: &GnnTrainConfig,
) -> Result<(GnnPredictor, TrainReport), NnError> {
    training::train_with_validation(train, validation, cfg)
}

fn graphs_of(data: &Dataset, label: Label, norm: &Normalization) -> Vec<Graph> {
    data.trajectories()
        .map(|t| Graph {
            x: norm.inputs(&sample_inputs(t)),
            y: t.iter().map(|s| norm.target(label.value(s))).collect(),
        })
        .collect()
}

/// Whole graphs, in a seeded order, packed into `round(n / batch_size)` batches of
/// about equal numbers of knots.
fn pack_batches<'a>(
    graphs: &'a [Graph],
    batch_size: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<&'a Graph>> {
    let mut order: Vec<usize> = (0..graphs.len()).collect();
    order.shuffle(rng);
    let n_nodes: usize = graphs.iter().map(|g| g.y.len()).sum();
    let target = n_nodes.div_ceil(batch_count(n_nodes, batch_size));
    let mut groups: Vec<Vec<&Graph>> = Vec::new();
    let mut count = 0;
    for &i in &order {
        match groups.last_mut() {
            Some(g) if count < target => g.push(&graphs[i]),
            _ => {
                groups.push(vec![&graphs[i]]);
                count = 0;
            }
        }
        count += graphs[i].y.len();
    }
    groups
}

/// A GNN in training: its batches of graphs, reshuffled each epoch, and the
/// validation graphs.
pub(crate) struct GnnTrainee {
    layout: GnnLayout,
    batches: Vec<GraphBatch>,
    val: GraphBatch,
    batch_order: Vec<usize>,
    batch_rng: ChaCha8Rng,
}

impl Trainee for GnnTrainee {
    type Module = GnnModel;
    /// Index into the batches.
    type Batch = usize;
    type Weights = Vec<f32>;

    fn epoch_batches(&mut self) -> Vec<usize> {
        if self.batches.len() > 1 {
            self.batch_order.shuffle(&mut self.batch_rng);
        }
        self.batch_order.clone()
    }

    fn batch_loss(&mut self, model: &GnnModel, bi: usize) -> (Tensor<1>, usize) {
        let b = &self.batches[bi];
        let out = self.layout.forward(&model.weights.val(), b);
        (gaussian_nll(out, b.y.clone()), b.n)
    }

    fn validation_loss(&self, model: &GnnModel) -> Result<f64, NnError> {
        let w = model.weights.val().inner();
        scalar(gaussian_nll(
            self.layout.forward(&w, &self.val),
            self.val.y.clone(),
        ))
    }

    fn weights(&self, model: &GnnModel) -> Result<Vec<f32>, NnError> {
        to_vec(model.weights.val().inner())
    }

    fn samples(&self) -> (usize, usize) {
        (self.batches.iter().map(|b| b.n).sum(), self.val.n)
    }
}

impl Trainable for GnnPredictor {
    const INPUTS: usize = GNN_INPUTS;
    type Trainee = GnnTrainee;

    fn input_rows(data: &Dataset) -> Vec<f64> {
        data.trajectories().flat_map(sample_inputs).collect()
    }

    fn trainee(
        sets: &TrainingSets<'_, GnnTrainConfig>,
        device: &Device,
        inner: &Device,
    ) -> Result<(GnnTrainee, GnnModel), NnError> {
        let cfg = sets.config;
        let train = graphs_of(sets.train, cfg.label, sets.normalization);
        let validation = graphs_of(sets.validation, cfg.label, sets.normalization);
        let layout = cfg.layout();
        let mut batch_rng = rng_for(cfg.seed, Stream::Batches);
        let groups = pack_batches(&train, cfg.batch_size, &mut batch_rng);
        let batches: Vec<GraphBatch> = groups.iter().map(|g| GraphBatch::new(g, device)).collect();
        let val_refs: Vec<&Graph> = validation.iter().collect();
        let val = GraphBatch::new(&val_refs, inner);
        let model = init_weights(cfg.seed, &layout, device);
        let trainee = GnnTrainee {
            layout,
            batch_order: (0..batches.len()).collect(),
            batches,
            val,
            batch_rng,
        };
        Ok((trainee, model))
    }
}

/// The layers of a trained GNN in kernel form.
#[derive(Clone, Debug)]
struct GnnKernel {
    encoder: DenseLayer,
    /// (self, prev, next) per round.
    rounds: Vec<[DenseLayer; 3]>,
    readout_node: DenseLayer,
    readout_graph: DenseLayer,
    output: DenseLayer,
}

/// A trained GNN predictor.
#[derive(Clone, Debug)]
pub struct GnnPredictor {
    meta: ModelMeta<GnnTrainConfig>,
    weights: Vec<f32>,
    layout: GnnLayout,
    kernel: GnnKernel,
}

impl StoredModel for GnnPredictor {
    const KIND: ModelKind = ModelKind::Gnn;
    type Config = GnnTrainConfig;
    type Weights = Vec<f32>;

    fn check_config(config: &GnnTrainConfig) -> Result<(), NnError> {
        config.check()
    }

    fn meta(&self) -> &ModelMeta<GnnTrainConfig> {
        &self.meta
    }

    fn tensors(&self) -> Vec<NamedTensor> {
        self.layout
            .params
            .pieces()
            .into_iter()
            .map(|(name, shape, off)| {
                let n: usize = shape.iter().product();
                NamedTensor::new(&name, shape, self.weights[off..off + n].to_vec())
            })
            .collect()
    }

    fn take_weights(
        path: &Path,
        config: &GnnTrainConfig,
        tensors: &mut Vec<NamedTensor>,
    ) -> Result<Vec<f32>, NnError> {
        let layout = config.layout();
        let mut weights = vec![0.0f32; layout.params.len];
        for (name, shape, off) in layout.params.pieces() {
            let v = model_file::take_tensor(path, tensors, &name, &shape)?;
            weights[off..off + v.len()].copy_from_slice(&v);
        }
        Ok(weights)
    }

    fn from_parts(meta: ModelMeta<GnnTrainConfig>, weights: Vec<f32>) -> Result<Self, String> {
        let layout = meta.config.layout();
        if weights.len() != layout.params.len {
            return Err(format!(
                "{} weights given, the network needs {}",
                weights.len(),
                layout.params.len
            ));
        }
        if !weights.iter().all(|v| v.is_finite()) {
            return Err("weights hold a non-finite value".into());
        }
        meta.normalization.check(GNN_INPUTS)?;
        let p = &layout.params;
        let kernel = GnnKernel {
            encoder: p.kernel_layer(&weights, ENCODER, true),
            rounds: (0..meta.config.rounds)
                .map(|r| {
                    [
                        p.kernel_layer(&weights, GnnLayout::self_layer(r), false),
                        p.kernel_layer(&weights, GnnLayout::prev_layer(r), false),
                        p.kernel_layer(&weights, GnnLayout::next_layer(r), false),
                    ]
                })
                .collect(),
            readout_node: p.kernel_layer(&weights, layout.readout_node(), false),
            readout_graph: p.kernel_layer(&weights, layout.readout_graph(), false),
            output: p.kernel_layer(&weights, layout.output(), false),
        };
        Ok(GnnPredictor {
            meta,
            weights,
            layout,
            kernel,
        })
    }
}

impl GnnPredictor {
    /// The hyperparameters it was trained with.
    #[must_use]
    pub fn config(&self) -> &GnnTrainConfig {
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

    /// SHA-256 (hex) of the weights' bytes: equal digests mean bit-identical weights.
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

    fn standardized_inputs(&self, knots: &[Knot], features: &[KnotFeatures]) -> Vec<f32> {
        let raw = node_inputs(features, knots.iter().map(|k| k.position.to_array()));
        self.meta.normalization.inputs(&raw)
    }

    /// Raw network outputs from the hand-written forward pass, `[knot][mean, log
    /// variance]` flattened, standardized units.
    pub fn network_outputs(&self, knots: &[Knot]) -> Result<Vec<f32>, CoreError> {
        let mut f = vec![KnotFeatures::default(); knots.len()];
        knot_features(knots, &mut f)?;
        Ok(self.kernel_forward(&self.standardized_inputs(knots, &f)))
    }

    /// The same outputs as [`Self::network_outputs`] from burn's forward pass (a slow
    /// reference, for tests).
    pub fn network_outputs_burn(&self, knots: &[Knot]) -> Result<Vec<f32>, NnError> {
        let mut f = vec![KnotFeatures::default(); knots.len()];
        knot_features(knots, &mut f)?;
        let g = Graph {
            x: self.standardized_inputs(knots, &f),
            y: vec![0.0; knots.len()],
        };
        single_threaded(|| {
            let device = Device::flex();
            let b = GraphBatch::new(&[&g], &device);
            let w = tensor1(self.weights.clone(), &device);
            to_vec(self.layout.forward(&w, &b))
        })?
    }

    /// Hand-written forward pass of one graph (`x` standardized `[n][GNN_INPUTS]`):
    /// raw outputs `[n][mean, log variance]`.
    fn kernel_forward(&self, x: &[f32]) -> Vec<f32> {
        dispatch(GnnOp { p: self, x })
    }
}

/// The GNN forward pass on the lane kernel: node matrices are stored feature-major
/// in blocks of [`LANES`] nodes (`buf[block * width + feature][lane]`).
struct GnnOp<'a> {
    p: &'a GnnPredictor,
    x: &'a [f32],
}

/// `dst[i] = src[i + shift]` along the node axis (shift -1: predecessor, +1:
/// successor), 0 outside `0..n`, for one feature row `j` of every block.
#[inline(always)]
fn shifted(src: &[Lane], width: usize, j: usize, b: usize, n: usize, shift: isize) -> Lane {
    let mut out = [0.0f32; LANES];
    for (l, o) in out.iter_mut().enumerate() {
        let i = (b * LANES + l) as isize + shift;
        if i >= 0 && (i as usize) < n {
            let i = i as usize;
            *o = src[(i / LANES) * width + j][i % LANES];
        }
    }
    out
}

impl KernelOp for GnnOp<'_> {
    type Output = Vec<f32>;
    #[inline(always)]
    fn run<K: LaneKernel>(self, kernel: K) -> Vec<f32> {
        let k = &self.p.kernel;
        let hd = self.p.meta.config.hidden;
        let n = self.x.len() / GNN_INPUTS;
        let nb = n.div_ceil(LANES);
        let mut x = vec![[0.0f32; LANES]; nb * GNN_INPUTS];
        for (i, row) in self.x.chunks_exact(GNN_INPUTS).enumerate() {
            for (c, v) in row.iter().enumerate() {
                x[(i / LANES) * GNN_INPUTS + c][i % LANES] = *v;
            }
        }
        let zero = vec![[0.0f32; LANES]; nb * hd];
        let (mut h, mut a, mut p, mut q) = (zero.clone(), zero.clone(), zero.clone(), zero);
        for b in 0..nb {
            kernel.dense(
                &k.encoder,
                &x[b * GNN_INPUTS..(b + 1) * GNN_INPUTS],
                &mut h[b * hd..(b + 1) * hd],
            );
        }
        for [self_l, prev_l, next_l] in &k.rounds {
            for b in 0..nb {
                let hb = &h[b * hd..(b + 1) * hd];
                kernel.dense(self_l, hb, &mut a[b * hd..(b + 1) * hd]);
                kernel.dense(prev_l, hb, &mut p[b * hd..(b + 1) * hd]);
                kernel.dense(next_l, hb, &mut q[b * hd..(b + 1) * hd]);
            }
            for b in 0..nb {
                for j in 0..hd {
                    let from_prev = shifted(&p, hd, j, b, n, -1);
                    let from_next = shifted(&q, hd, j, b, n, 1);
                    let row = &mut h[b * hd + j];
                    for l in 0..LANES {
                        row[l] = (a[b * hd + j][l] + from_prev[l] + from_next[l]).max(0.0);
                    }
                }
            }
        }
        // Mean pooling over the real nodes (padding lanes excluded).
        let mut pooled = vec![0.0f32; hd];
        for i in 0..n {
            for (j, v) in pooled.iter_mut().enumerate() {
                *v += h[(i / LANES) * hd + j][i % LANES];
            }
        }
        let inv_n = 1.0 / n.max(1) as f32;
        for v in &mut pooled {
            *v *= inv_n;
        }
        let mut graph_term = vec![0.0f32; hd];
        k.readout_graph.forward_rows(&pooled, &mut graph_term);
        let mut out = vec![0.0f32; n * 2];
        let mut o = [[0.0f32; LANES]; 2];
        for b in 0..nb {
            kernel.dense(
                &k.readout_node,
                &h[b * hd..(b + 1) * hd],
                &mut a[b * hd..(b + 1) * hd],
            );
            for (row, g) in a[b * hd..(b + 1) * hd].iter_mut().zip(&graph_term) {
                for v in row.iter_mut() {
                    *v = (*v + g).max(0.0);
                }
            }
            kernel.dense(&k.output, &a[b * hd..(b + 1) * hd], &mut o);
            let valid = LANES.min(n - b * LANES);
            for (l, (m, v)) in o[0].iter().zip(&o[1]).take(valid).enumerate() {
                let r = b * LANES + l;
                out[2 * r] = *m;
                out[2 * r + 1] = *v;
            }
        }
        out
    }
}

impl PowerPredictor for GnnPredictor {
    fn name(&self) -> &str {
        "gnn"
    }

    fn estimate(&self, knots: &[Knot], out: &mut [PowerEstimate]) -> Result<(), CoreError> {
        if knots.is_empty() {
            return Ok(());
        }
        let raw = self.network_outputs(knots)?;
        let norm = &self.meta.normalization;
        let (ym, ys) = (norm.target_mean, norm.target_std);
        for (o, r) in out.iter_mut().zip(raw.chunks(2)) {
            let var = f64::from(r[1].clamp(LOG_VAR_MIN, LOG_VAR_MAX)).exp();
            *o = PowerEstimate {
                mean_w: ym + ys * f64::from(r[0]),
                std_w: ys * var.sqrt(),
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batched_burn_forward_equals_the_kernel_per_graph() {
        let cfg = GnnTrainConfig {
            hidden: 8,
            rounds: 2,
            ..GnnTrainConfig::default()
        };
        let layout = GnnLayout::new(GNN_INPUTS, 8, 2);
        // Random values everywhere (biases and the output layer too).
        let mut rng = rng_for(3, Stream::Init);
        let w: Vec<f32> = (0..layout.params.len)
            .map(|_| (0.4 * crate::rng::std_normal(&mut rng)) as f32)
            .collect();
        let norm = Normalization {
            input_mean: vec![0.0; GNN_INPUTS],
            input_std: vec![1.0; GNN_INPUTS],
            target_mean: 0.0,
            target_std: 1.0,
        };
        let meta = ModelMeta {
            config: cfg,
            normalization: norm,
            dataset_hash: String::new(),
            provenance: None,
            reliability: None,
        };
        let p = GnnPredictor::from_parts(meta, w.clone()).unwrap();
        let graphs: Vec<Graph> = [5usize, 1, 7]
            .iter()
            .enumerate()
            .map(|(g, &len)| Graph {
                x: (0..len * GNN_INPUTS)
                    .map(|i| ((i * 7 + g * 3) % 11) as f32 / 5.0 - 1.0)
                    .collect(),
                y: vec![0.0; len],
            })
            .collect();
        let refs: Vec<&Graph> = graphs.iter().collect();
        let device = Device::flex();
        let b = GraphBatch::new(&refs, &device);
        let burn = to_vec(layout.forward(&tensor1(w, &device), &b)).unwrap();
        let kernel: Vec<f32> = graphs.iter().flat_map(|g| p.kernel_forward(&g.x)).collect();
        let portable: Vec<f32> = graphs
            .iter()
            .flat_map(|g| GnnOp { p: &p, x: &g.x }.run(crate::kernel::Portable))
            .collect();
        assert_eq!(burn.len(), kernel.len());
        for ((a, k), q) in burn.iter().zip(&kernel).zip(&portable) {
            assert!((a - k).abs() < 1e-5, "{a} vs {k}");
            assert!((a - q).abs() < 1e-5, "{a} vs {q}");
        }
    }

    #[test]
    fn layout_names_every_layer() {
        let l = GnnLayout::new(GNN_INPUTS, 8, 2);
        let names: Vec<String> = l.params.pieces().into_iter().map(|p| p.0).collect();
        assert_eq!(names[0], "encoder.weight");
        assert!(names.contains(&"round1.prev.weight".to_string()));
        assert!(names.contains(&"round1.next.weight".to_string()));
        assert!(!names.contains(&"round1.next.bias".to_string()));
        assert_eq!(names.last().unwrap(), "output.bias");
        assert_eq!(l.params.slots[l.output()].n_out, 2);
    }
}
