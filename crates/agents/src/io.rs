//! Atomic file writes and f32 safetensors reading/writing.

use crate::error::{AgentError, Result};
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};
use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::Path;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> AgentError + '_ {
    move |source| AgentError::Io { path: path.to_path_buf(), source }
}

fn bad(path: &Path, msg: impl Into<String>) -> AgentError {
    AgentError::Checkpoint { path: path.to_path_buf(), msg: msg.into() }
}

/// Write `bytes` to `path` atomically (the workspace's one helper, [`tb_util::fs::write_atomic`]).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    tb_util::fs::write_atomic(path, bytes).map_err(io_err(path))
}

/// Read a whole file.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).map_err(io_err(path))
}

/// Create `dir` and its parents.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).map_err(io_err(dir))
}

/// An owned f32 tensor read from a safetensors file.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    /// Shape.
    pub shape: Vec<usize>,
    /// Values, row-major.
    pub data: Vec<f32>,
}

/// Serialise f32 tensors (name, shape, values) with optional string metadata.
pub fn to_safetensors(
    tensors: &[(String, Vec<usize>, &[f32])],
    metadata: BTreeMap<String, String>,
) -> Result<Vec<u8>> {
    let bytes: Vec<Vec<u8>> =
        tensors.iter().map(|(_, _, d)| d.iter().flat_map(|v| v.to_le_bytes()).collect()).collect();
    let mut views = Vec::with_capacity(tensors.len());
    for ((name, shape, _), b) in tensors.iter().zip(&bytes) {
        let view = TensorView::new(Dtype::F32, shape.clone(), b)
            .map_err(|e| bad(Path::new(name), format!("cannot build tensor: {e}")))?;
        views.push((name.clone(), view));
    }
    let meta: Option<HashMap<String, String>> =
        (!metadata.is_empty()).then(|| metadata.into_iter().collect());
    safetensors::serialize(views, meta)
        .map_err(|e| bad(Path::new("<memory>"), format!("serialise: {e}")))
}

/// Write f32 tensors to a safetensors file atomically.
pub fn write_safetensors(
    path: &Path,
    tensors: &[(String, Vec<usize>, &[f32])],
    metadata: BTreeMap<String, String>,
) -> Result<()> {
    atomic_write(path, &to_safetensors(tensors, metadata)?)
}

/// Read every tensor (must be F32) and the metadata of a safetensors file, in name order.
pub fn read_safetensors(
    path: &Path,
) -> Result<(BTreeMap<String, Tensor>, BTreeMap<String, String>)> {
    let buf = read(path)?;
    let st = SafeTensors::deserialize(&buf)
        .map_err(|e| bad(path, format!("not a safetensors file: {e}")))?;
    let (_, meta) =
        SafeTensors::read_metadata(&buf).map_err(|e| bad(path, format!("bad header: {e}")))?;
    let mut out = BTreeMap::new();
    for (name, view) in st.iter() {
        if view.dtype() != Dtype::F32 {
            return Err(bad(path, format!("tensor `{name}` is {:?}, expected F32", view.dtype())));
        }
        let data = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        out.insert(name.to_string(), Tensor { shape: view.shape().to_vec(), data });
    }
    let meta = meta.metadata().clone().unwrap_or_default().into_iter().collect();
    Ok((out, meta))
}
