//! One versioned file per trained model.
//!
//! # Format (version 3)
//!
//! A single JSON object (UTF-8, compact, one trailing newline) with these fields, in
//! this order, and no others:
//!
//! | field | type | meaning |
//! |---|---|---|
//! | `format` | string | always `"aeps-nn-model"` |
//! | `format_version` | u32 | [`MODEL_FORMAT_VERSION`] |
//! | `kind` | string | `"bnn"` or `"gnn"` ([`ModelKind`]) |
//! | `feature_schema_version` | u32 | `aeps_core::predictor::FEATURE_SCHEMA_VERSION` at training |
//! | `feature_names` | array of strings | `aeps_core::predictor::FEATURE_NAMES` at training |
//! | `dataset_hash` | string | SHA-256 of the canonical CSV of the training dataset |
//! | `provenance` | object, optional | [`Provenance`]: the planner version of the plans trained on, the command that rebuilds the model, the source commit; absent in version 1 files and in models not made by `aeps-cli train` |
//! | `reliability` | object, optional | [`Reliability`]: the reliability diagrams of the model's intervals on its validation and held-out test splits, with plan-level bootstrap intervals; absent in version 1 and 2 files and in models not made by `aeps-cli train` |
//! | `config` | object | [`crate::BnnTrainConfig`] or [`crate::GnnTrainConfig`] (seed included) |
//! | `normalization` | object | `input_mean`, `input_std` (one per model input), `target_mean`, `target_std` (W) |
//! | `weights_sha256` | string | SHA-256 of the tensors (name, shape, little-endian f32 values) |
//! | `tensors` | array of objects | `{ "name", "shape": [usize], "values": [number] }` |
//!
//! Tensor values are f32 written as the shortest decimal of their exact f64 value, so
//! they read back bit-identical. BNN tensors: `mu` and `rho` (flat posterior, layers in
//! order, each weights `[n_in][n_out]` row-major then biases). GNN tensors: one weight
//! `[n_in][n_out]` and bias per layer, named in [`crate::gnn`]. Monte Carlo weight sets
//! are not stored: they are redrawn from the config's seed at load, identically.
//!
//! Version 1 files (the same without `provenance` and `reliability`) and version 2
//! files (without `reliability`) are read, with none.
//!
//! Loading checks, in order: readable, valid JSON (truncation is reported as such),
//! `format`, `format_version`, `kind`, feature schema (a mismatch names the rebuild
//! command `aeps-cli train --out FILE`), the fields, the checksum, then the tensor
//! shapes against the config. Each failure is an [`NnError`] naming the file.
//!
//! Both predictors are saved and loaded by the same code here; what is specific to
//! each is its kind, its config and how its weights map to tensors.

use std::path::{Path, PathBuf};

use aeps_core::predictor::{FEATURE_NAMES, FEATURE_SCHEMA_VERSION, PowerPredictor};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::NnError;
use crate::dataset::hex;
use crate::normalization::Normalization;
use crate::reliability::Reliability;

/// The `format` field of every model file.
pub const MODEL_FORMAT: &str = "aeps-nn-model";
/// The model file format version this build writes (it also reads versions 1 and 2).
pub const MODEL_FORMAT_VERSION: u32 = 3;

/// Where a model came from: recorded by `aeps-cli train`, checked by `aeps-cli run`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// `aeps_sim::plan::PLANNER_VERSION` of the planner whose plans (and labels) the
    /// dataset holds.
    pub planner_version: u32,
    /// The command that regenerates the dataset and the model.
    pub command: String,
    /// The source commit of the program that trained it (`unknown` when it was not
    /// built from a git checkout; `-dirty` when the checkout had changes).
    pub commit: String,
}

/// The kind of model a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Bayesian MLP ([`crate::BnnPredictor`]).
    Bnn,
    /// Graph neural network ([`crate::GnnPredictor`]).
    Gnn,
}

impl ModelKind {
    /// `bnn` or `gnn`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            ModelKind::Bnn => "bnn",
            ModelKind::Gnn => "gnn",
        }
    }
}

/// A named tensor of a model file (values in memory as f32).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct NamedTensor {
    pub(crate) name: String,
    pub(crate) shape: Vec<usize>,
    pub(crate) values: Vec<f32>,
}

impl NamedTensor {
    pub(crate) fn new(name: &str, shape: Vec<usize>, values: Vec<f32>) -> Self {
        NamedTensor {
            name: name.to_string(),
            shape,
            values,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TensorOnDisk {
    name: String,
    shape: Vec<usize>,
    values: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileBody<C> {
    format: String,
    format_version: u32,
    kind: ModelKind,
    feature_schema_version: u32,
    feature_names: Vec<String>,
    dataset_hash: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    provenance: Option<Provenance>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reliability: Option<Reliability>,
    config: C,
    normalization: Normalization,
    weights_sha256: String,
    tensors: Vec<TensorOnDisk>,
}

/// What a model file records besides the weights: the training config, the
/// normalization fitted on the training set and the training dataset's hash.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ModelMeta<C> {
    /// Hyperparameters (seed included).
    pub(crate) config: C,
    /// Input and target standardization.
    pub(crate) normalization: Normalization,
    /// SHA-256 of the canonical CSV of the training dataset.
    pub(crate) dataset_hash: String,
    /// Where it came from (`None`: not recorded).
    pub(crate) provenance: Option<Provenance>,
    /// Its reliability diagrams (`None`: not recorded).
    pub(crate) reliability: Option<Reliability>,
}

/// The content of a model file that passed the checks.
pub(crate) struct Loaded<C> {
    pub(crate) meta: ModelMeta<C>,
    pub(crate) tensors: Vec<NamedTensor>,
}

/// A predictor stored as one model file: the model-specific half of [`save`] and
/// [`load`].
pub(crate) trait StoredModel: Sized {
    /// The `kind` field of its files.
    const KIND: ModelKind;
    /// Its training config (the file's `config` field).
    type Config: Serialize + DeserializeOwned;
    /// Its weights as plain arrays.
    type Weights;
    /// Check a config read from a file.
    fn check_config(config: &Self::Config) -> Result<(), NnError>;
    /// Config, normalization and dataset hash.
    fn meta(&self) -> &ModelMeta<Self::Config>;
    /// The weights as named tensors, in file order.
    fn tensors(&self) -> Vec<NamedTensor>;
    /// Take the weights the (checked) config needs out of a file's tensors, checking
    /// their shapes ([`take_tensor`]).
    fn take_weights(
        path: &Path,
        config: &Self::Config,
        tensors: &mut Vec<NamedTensor>,
    ) -> Result<Self::Weights, NnError>;
    /// Build the predictor; errors name the inconsistent part.
    fn from_parts(meta: ModelMeta<Self::Config>, weights: Self::Weights) -> Result<Self, String>;
}

/// SHA-256 (hex) of a model's tensors: equal digests mean bit-identical weights.
pub(crate) fn weights_sha256<M: StoredModel>(model: &M) -> String {
    tensors_sha256(&model.tensors())
}

/// Save a model as one model file.
pub(crate) fn save<M: StoredModel>(model: &M, path: &Path) -> Result<(), NnError> {
    write(path, M::KIND, model.meta(), model.tensors())
}

/// Load a model file of `M`'s kind; every inconsistency is an error naming the file.
pub(crate) fn load<M: StoredModel>(path: &Path) -> Result<M, NnError> {
    let f = read::<M::Config>(path, M::KIND)?;
    let corrupt = |detail: String| NnError::Corrupt {
        path: path.to_path_buf(),
        detail,
    };
    M::check_config(&f.meta.config).map_err(|e| corrupt(format!("invalid config: {e}")))?;
    let mut tensors = f.tensors;
    let weights = M::take_weights(path, &f.meta.config, &mut tensors)?;
    no_extra_tensors(path, &tensors)?;
    M::from_parts(f.meta, weights).map_err(corrupt)
}

/// SHA-256 over each tensor's name, shape and little-endian f32 values.
pub(crate) fn tensors_sha256(tensors: &[NamedTensor]) -> String {
    let mut h = Sha256::new();
    for t in tensors {
        h.update((t.name.len() as u64).to_le_bytes());
        h.update(t.name.as_bytes());
        h.update((t.shape.len() as u64).to_le_bytes());
        for d in &t.shape {
            h.update((*d as u64).to_le_bytes());
        }
        h.update((t.values.len() as u64).to_le_bytes());
        for v in &t.values {
            h.update(v.to_le_bytes());
        }
    }
    hex(&h.finalize())
}

/// Write a model file (through a temporary file renamed into place).
fn write<C: Serialize>(
    path: &Path,
    kind: ModelKind,
    meta: &ModelMeta<C>,
    tensors: Vec<NamedTensor>,
) -> Result<(), NnError> {
    let io = |source| NnError::Io {
        path: path.to_path_buf(),
        source,
    };
    let body = FileBody {
        format: MODEL_FORMAT.to_string(),
        format_version: MODEL_FORMAT_VERSION,
        kind,
        feature_schema_version: FEATURE_SCHEMA_VERSION,
        feature_names: FEATURE_NAMES.iter().map(|s| s.to_string()).collect(),
        dataset_hash: meta.dataset_hash.clone(),
        provenance: meta.provenance.clone(),
        reliability: meta.reliability.clone(),
        config: &meta.config,
        normalization: meta.normalization.clone(),
        weights_sha256: tensors_sha256(&tensors),
        tensors: tensors
            .into_iter()
            .map(|t| TensorOnDisk {
                name: t.name,
                shape: t.shape,
                values: t.values.into_iter().map(f64::from).collect(),
            })
            .collect(),
    };
    let mut bytes = serde_json::to_vec(&body).map_err(|e| NnError::Corrupt {
        path: path.to_path_buf(),
        detail: format!("cannot encode the model: {e}"),
    })?;
    bytes.push(b'\n');
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, &bytes).map_err(|source| NnError::Io {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Read the kind of model a file holds (after the format and version checks).
pub fn model_kind(path: impl AsRef<Path>) -> Result<ModelKind, NnError> {
    let path = path.as_ref();
    let value = read_json(path)?;
    check_header(path, &value, None)
}

fn read_json(path: &Path) -> Result<serde_json::Value, NnError> {
    let bytes = std::fs::read(path).map_err(|source| NnError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_slice(&bytes).map_err(|e| {
        let what = if e.is_eof() {
            "is truncated (the JSON ends early)"
        } else {
            "is not valid JSON"
        };
        NnError::Corrupt {
            path: path.to_path_buf(),
            detail: format!("{what} at line {} column {}: {e}", e.line(), e.column()),
        }
    })
}

fn check_header(
    path: &Path,
    v: &serde_json::Value,
    expected: Option<ModelKind>,
) -> Result<ModelKind, NnError> {
    let corrupt = |detail: String| NnError::Corrupt {
        path: path.to_path_buf(),
        detail,
    };
    let obj = v
        .as_object()
        .ok_or_else(|| corrupt("is not a JSON object, so not an aeps-nn model file".into()))?;
    match obj.get("format").and_then(|f| f.as_str()) {
        Some(MODEL_FORMAT) => {}
        other => {
            return Err(corrupt(format!(
                "field `format` is {}, expected \"{MODEL_FORMAT}\": not an aeps-nn model file",
                other.map_or("missing".to_string(), |s| format!("\"{s}\""))
            )));
        }
    }
    let version = obj
        .get("format_version")
        .and_then(serde_json::Value::as_u64)
        .ok_or_else(|| corrupt("field `format_version` is missing or not an integer".into()))?;
    if !(1..=u64::from(MODEL_FORMAT_VERSION)).contains(&version) {
        return Err(NnError::FormatVersion {
            path: path.to_path_buf(),
            found: u32::try_from(version).unwrap_or(u32::MAX),
            expected: MODEL_FORMAT_VERSION,
        });
    }
    let kind_str = obj
        .get("kind")
        .and_then(|k| k.as_str())
        .ok_or_else(|| corrupt("field `kind` is missing or not a string".into()))?;
    let kind = match kind_str {
        "bnn" => ModelKind::Bnn,
        "gnn" => ModelKind::Gnn,
        other => {
            return Err(corrupt(format!(
                "field `kind` is \"{other}\", expected \"bnn\" or \"gnn\""
            )));
        }
    };
    if let Some(e) = expected
        && e != kind
    {
        return Err(NnError::WrongKind {
            path: path.to_path_buf(),
            found: kind.as_str().to_string(),
            expected: e.as_str().to_string(),
        });
    }
    let schema = obj
        .get("feature_schema_version")
        .and_then(serde_json::Value::as_u64)
        .ok_or_else(|| {
            corrupt("field `feature_schema_version` is missing or not an integer".into())
        })?;
    let names_match = obj.get("feature_names").is_some_and(|n| {
        n.as_array().is_some_and(|a| {
            a.len() == FEATURE_NAMES.len()
                && a.iter()
                    .zip(FEATURE_NAMES)
                    .all(|(x, y)| x.as_str() == Some(y))
        })
    });
    if schema != u64::from(FEATURE_SCHEMA_VERSION) || !names_match {
        return Err(NnError::FeatureSchema {
            path: path.to_path_buf(),
            found: u32::try_from(schema).unwrap_or(u32::MAX),
            expected: FEATURE_SCHEMA_VERSION,
        });
    }
    Ok(kind)
}

/// Read and check a model file of the given kind.
fn read<C: DeserializeOwned>(path: &Path, expected: ModelKind) -> Result<Loaded<C>, NnError> {
    let value = read_json(path)?;
    check_header(path, &value, Some(expected))?;
    let body: FileBody<C> = serde_json::from_value(value).map_err(|e| NnError::Corrupt {
        path: path.to_path_buf(),
        detail: format!("bad content: {e}"),
    })?;
    let mut tensors = Vec::with_capacity(body.tensors.len());
    for t in body.tensors {
        let values: Vec<f32> = t.values.iter().map(|&v| v as f32).collect();
        if t.values
            .iter()
            .zip(&values)
            .any(|(&a, &b)| f64::from(b) != a)
        {
            return Err(NnError::Corrupt {
                path: path.to_path_buf(),
                detail: format!("tensor `{}` holds a value that is not an f32", t.name),
            });
        }
        tensors.push(NamedTensor {
            name: t.name,
            shape: t.shape,
            values,
        });
    }
    if let Some(r) = &body.reliability {
        r.check().map_err(|detail| NnError::Corrupt {
            path: path.to_path_buf(),
            detail,
        })?;
    }
    let sum = tensors_sha256(&tensors);
    if sum != body.weights_sha256 {
        return Err(NnError::Corrupt {
            path: path.to_path_buf(),
            detail: format!(
                "weights checksum mismatch (file says {}, content gives {sum}): the file was modified or damaged",
                body.weights_sha256
            ),
        });
    }
    Ok(Loaded {
        meta: ModelMeta {
            config: body.config,
            normalization: body.normalization,
            dataset_hash: body.dataset_hash,
            provenance: body.provenance,
            reliability: body.reliability,
        },
        tensors,
    })
}

/// Remove the tensor `name` from `tensors` and check its shape and size.
pub(crate) fn take_tensor(
    path: &Path,
    tensors: &mut Vec<NamedTensor>,
    name: &str,
    expected: &[usize],
) -> Result<Vec<f32>, NnError> {
    let i = tensors
        .iter()
        .position(|t| t.name == name)
        .ok_or_else(|| NnError::Corrupt {
            path: path.to_path_buf(),
            detail: format!("tensor `{name}` is missing"),
        })?;
    let t = tensors.swap_remove(i);
    let product: usize = t.shape.iter().product();
    if t.values.len() != product {
        return Err(NnError::Corrupt {
            path: path.to_path_buf(),
            detail: format!(
                "tensor `{name}` holds {} values but its shape {:?} needs {product}",
                t.values.len(),
                t.shape
            ),
        });
    }
    if t.shape != expected {
        return Err(NnError::Shape {
            path: path.to_path_buf(),
            tensor: name.to_string(),
            expected: expected.to_vec(),
            found: t.shape,
        });
    }
    Ok(t.values)
}

/// Refuse tensors the configuration has no use for.
fn no_extra_tensors(path: &Path, tensors: &[NamedTensor]) -> Result<(), NnError> {
    match tensors.first() {
        None => Ok(()),
        Some(t) => Err(NnError::Corrupt {
            path: path.to_path_buf(),
            detail: format!("unexpected tensor `{}` for this configuration", t.name),
        }),
    }
}

/// The optional field `field` of a model file, read as `T` (after the format, version,
/// kind and feature schema checks).
fn read_optional<T: DeserializeOwned>(path: &Path, field: &str) -> Result<Option<T>, NnError> {
    let value = read_json(path)?;
    check_header(path, &value, None)?;
    match value.get(field) {
        None => Ok(None),
        Some(p) => serde_json::from_value(p.clone())
            .map(Some)
            .map_err(|e| NnError::Corrupt {
                path: path.to_path_buf(),
                detail: format!("bad {field}: {e}"),
            }),
    }
}

/// The provenance a model file records (after the format, version, kind and feature
/// schema checks); `None` for a file that records none.
pub fn read_provenance(path: impl AsRef<Path>) -> Result<Option<Provenance>, NnError> {
    read_optional(path.as_ref(), "provenance")
}

/// The reliability diagrams a model file records (after the format, version, kind and
/// feature schema checks, and the diagrams' own, [`Reliability::check`]); `None` for a
/// file that records none.
pub fn read_reliability(path: impl AsRef<Path>) -> Result<Option<Reliability>, NnError> {
    let path = path.as_ref();
    let r: Option<Reliability> = read_optional(path, "reliability")?;
    if let Some(r) = &r {
        r.check().map_err(|detail| NnError::Corrupt {
            path: path.to_path_buf(),
            detail,
        })?;
    }
    Ok(r)
}

/// Load any model file as a predictor (the kind is read from the file).
pub fn load_predictor(path: impl AsRef<Path>) -> Result<Box<dyn PowerPredictor>, NnError> {
    let path = path.as_ref();
    Ok(match model_kind(path)? {
        ModelKind::Bnn => Box::new(crate::BnnPredictor::load(path)?),
        ModelKind::Gnn => Box::new(crate::GnnPredictor::load(path)?),
    })
}
