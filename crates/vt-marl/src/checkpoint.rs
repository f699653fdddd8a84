//! Checkpoint files: a safetensors file of named flat f32 tensors (network parameters, optimiser
//! moments, noise state, optionally the replay buffer) whose metadata header holds the learner
//! kind, its config as JSON, counters and generator states. Written atomically: a temp file in the
//! same directory, then a rename, so a crash never leaves a half-written checkpoint.
//!
//! Why safetensors: it is the format vt-nets and dfdx use for network weights, f32 round-trips
//! bit-exactly, and the tensors can be inspected with standard tools.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::error::{MarlError, Result};

/// An in-memory checkpoint.
#[derive(Clone, Debug, Default)]
pub struct Checkpoint {
    tensors: BTreeMap<String, Vec<f32>>,
    meta: BTreeMap<String, String>,
    path: PathBuf,
}

fn ck_err(path: &Path, element: &str, problem: impl Into<String>) -> MarlError {
    MarlError::Checkpoint {
        path: path.to_path_buf(),
        element: element.to_string(),
        problem: problem.into(),
    }
}

impl Checkpoint {
    /// An empty checkpoint for a learner of kind `kind`.
    pub fn new(kind: &str) -> Self {
        let mut c = Self::default();
        c.meta.insert("kind".into(), kind.into());
        c.meta
            .insert("format".into(), "vt-marl-checkpoint-1".into());
        c
    }
    /// Adds a tensor.
    pub fn put(&mut self, name: impl Into<String>, data: &[f32]) {
        self.tensors.insert(name.into(), data.to_vec());
    }
    /// Adds a metadata entry.
    pub fn put_meta(&mut self, key: &str, value: impl ToString) {
        self.meta.insert(key.into(), value.to_string());
    }
    /// Stores a generator's exact state (seed, stream, word position).
    pub fn put_rng(&mut self, key: &str, rng: &ChaCha8Rng) {
        let seed: String = rng.get_seed().iter().map(|b| format!("{b:02x}")).collect();
        self.put_meta(
            key,
            format!("{seed}:{}:{}", rng.get_stream(), rng.get_word_pos()),
        );
    }
    /// Stores an Adam optimiser's state as `{name}.m`, `{name}.v` (tensors) and `{name}.t`.
    pub fn put_adam(&mut self, name: &str, adam: &vt_nets::Adam) {
        let (m, v, t) = adam.state();
        self.put(format!("{name}.m"), m);
        self.put(format!("{name}.v"), v);
        self.put_meta(&format!("{name}.t"), t);
    }
    /// Restores an optimiser written by [`Checkpoint::put_adam`] (lengths checked).
    pub fn get_adam(&self, name: &str, adam: &mut vt_nets::Adam) -> Result<()> {
        let n = adam.state().0.len();
        let m = self.get(&format!("{name}.m"), n)?;
        let v = self.get(&format!("{name}.v"), n)?;
        let t = self.meta_parse(&format!("{name}.t"))?;
        adam.restore(m, v, t)?;
        Ok(())
    }
    /// Writes a tensor into a network's θ (length checked).
    pub fn get_params(&self, name: &str, net: &mut dyn vt_nets::Network) -> Result<()> {
        let n = net.num_params();
        net.params_mut().set(self.get(name, n)?)?;
        Ok(())
    }
    /// True if both hold the same tensors (bitwise) and metadata (the file path is ignored).
    pub fn same_content(&self, other: &Checkpoint) -> bool {
        self.meta == other.meta
            && self.tensors.len() == other.tensors.len()
            && self
                .tensors
                .iter()
                .zip(&other.tensors)
                .all(|((ka, va), (kb, vb))| {
                    ka == kb
                        && va.len() == vb.len()
                        && va.iter().zip(vb).all(|(x, y)| x.to_bits() == y.to_bits())
                })
    }
    /// Reads a tensor and checks its length.
    pub fn get(&self, name: &str, expected_len: usize) -> Result<&[f32]> {
        let t = self
            .tensors
            .get(name)
            .ok_or_else(|| ck_err(&self.path, name, "missing tensor"))?;
        if t.len() != expected_len {
            return Err(ck_err(
                &self.path,
                name,
                format!("length {} but the learner needs {expected_len}", t.len()),
            ));
        }
        Ok(t)
    }
    /// Whether a tensor is present.
    pub fn has(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }
    /// Reads a metadata entry.
    pub fn meta(&self, key: &str) -> Result<&str> {
        self.meta
            .get(key)
            .map(|s| s.as_str())
            .ok_or_else(|| ck_err(&self.path, key, "missing metadata entry"))
    }
    /// Reads and parses a metadata entry.
    pub fn meta_parse<T: std::str::FromStr>(&self, key: &str) -> Result<T> {
        let s = self.meta(key)?;
        s.parse()
            .map_err(|_| ck_err(&self.path, key, format!("cannot parse `{s}`")))
    }
    /// Reads a generator state written by [`Checkpoint::put_rng`].
    pub fn get_rng(&self, key: &str) -> Result<ChaCha8Rng> {
        use rand::SeedableRng;
        let s = self.meta(key)?;
        let bad = || ck_err(&self.path, key, format!("bad generator state `{s}`"));
        let mut parts = s.split(':');
        let hex = parts.next().ok_or_else(bad)?;
        let stream: u64 = parts.next().and_then(|p| p.parse().ok()).ok_or_else(bad)?;
        let pos: u128 = parts.next().and_then(|p| p.parse().ok()).ok_or_else(bad)?;
        if hex.len() != 64 {
            return Err(bad());
        }
        let mut seed = [0u8; 32];
        for (i, b) in seed.iter_mut().enumerate() {
            *b = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).map_err(|_| bad())?;
        }
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(stream);
        rng.set_word_pos(pos);
        Ok(rng)
    }

    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes: Vec<(String, Vec<u8>)> = self
            .tensors
            .iter()
            .map(|(k, v)| (k.clone(), v.iter().flat_map(|x| x.to_le_bytes()).collect()))
            .collect();
        let views: Vec<(String, TensorView<'_>)> = bytes
            .iter()
            .zip(self.tensors.values())
            .map(|((k, b), v)| {
                TensorView::new(Dtype::F32, vec![v.len()], b)
                    .map(|t| (k.clone(), t))
                    .map_err(|e| ck_err(path, k, format!("{e:?}")))
            })
            .collect::<Result<_>>()?;
        let data = vt_nets::serialize_safetensors(views, &self.meta)
            .map_err(|e| ck_err(path, "(file)", e))?;
        write_atomic(path, &data)
    }

    /// Reads a checkpoint and checks it was written by a learner of kind `kind`.
    pub fn load(path: &Path, kind: &str) -> Result<Self> {
        let data = std::fs::read(path).map_err(|source| MarlError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let (_, md) = SafeTensors::read_metadata(&data)
            .map_err(|e| ck_err(path, "(header)", format!("{e:?}")))?;
        let st = SafeTensors::deserialize(&data)
            .map_err(|e| ck_err(path, "(header)", format!("{e:?}")))?;
        let mut c = Checkpoint {
            path: path.to_path_buf(),
            meta: md
                .metadata()
                .clone()
                .unwrap_or_default()
                .into_iter()
                .collect(),
            ..Default::default()
        };
        for (name, view) in st.tensors() {
            if view.dtype() != Dtype::F32 {
                return Err(ck_err(
                    path,
                    &name,
                    format!("dtype {:?}, expected F32", view.dtype()),
                ));
            }
            let v: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            c.tensors.insert(name, v);
        }
        let found = c.meta("kind")?.to_string();
        if found != kind {
            return Err(ck_err(
                path,
                "kind",
                format!("written by `{found}`, loading into `{kind}`"),
            ));
        }
        Ok(c)
    }
}

/// Writes `data` to `path` via a temp file in the same directory and a rename.
pub fn write_atomic(path: &Path, data: &[u8]) -> Result<()> {
    let io = |source| MarlError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "checkpoint".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, data).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}
