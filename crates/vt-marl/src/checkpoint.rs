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

/// Prefix of the metadata keys holding each tensor's checksum.
const CHECKSUM: &str = "checksum.";

/// The error for a file safetensors cannot parse: for a file cut short, the first tensor whose
/// bytes are missing; otherwise the header.
fn header_error(path: &Path, data: &[u8], problem: String) -> MarlError {
    let truncated = (|| {
        let n = u64::from_le_bytes(data.get(..8)?.try_into().ok()?) as usize;
        let header: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(data.get(8..8usize.checked_add(n)?)?).ok()?;
        let body = data.len() - 8 - n;
        header.iter().find_map(|(name, t)| {
            let end = t.get("data_offsets")?.get(1)?.as_u64()? as usize;
            (end > body).then(|| {
                ck_err(
                    path,
                    name,
                    format!("truncated: its data ends at byte {end} of a {body}-byte body"),
                )
            })
        })
    })();
    truncated.unwrap_or_else(|| ck_err(path, "(header)", problem))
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
    /// Stores the learner's config as JSON under `config`. A config that cannot be serialised
    /// is an error: a checkpoint never stores an empty config in its place.
    pub fn put_config<T: serde::Serialize>(&mut self, cfg: &T) -> Result<()> {
        let json = serde_json::to_string(cfg)
            .map_err(|e| ck_err(&self.path, "config", format!("cannot serialise: {e}")))?;
        self.put_meta("config", json);
        Ok(())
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
    /// The first difference from `other` (a tensor or metadata entry present in one only, or
    /// with other values), named; `None` if they hold the same content (see
    /// [`Checkpoint::same_content`]) apart from the metadata entries in `ignore`.
    pub fn first_difference(&self, other: &Checkpoint, ignore: &[&str]) -> Option<String> {
        for (k, v) in &self.tensors {
            match other.tensors.get(k) {
                None => return Some(format!("tensor `{k}` is missing from the other")),
                Some(w) if w.len() != v.len() => {
                    return Some(format!("tensor `{k}`: length {} vs {}", v.len(), w.len()))
                }
                Some(w) => {
                    if let Some(i) = (0..v.len()).find(|&i| v[i].to_bits() != w[i].to_bits()) {
                        return Some(format!("tensor `{k}`[{i}]: {} vs {}", v[i], w[i]));
                    }
                }
            }
        }
        if let Some(k) = other
            .tensors
            .keys()
            .find(|k| !self.tensors.contains_key(*k))
        {
            return Some(format!("tensor `{k}` is missing from the first"));
        }
        for (k, v) in self
            .meta
            .iter()
            .filter(|(k, _)| !ignore.contains(&k.as_str()))
        {
            match other.meta.get(k) {
                Some(w) if w == v => {}
                w => return Some(format!("metadata `{k}`: `{v}` vs {w:?}")),
            }
        }
        other
            .meta
            .keys()
            .find(|k| !self.meta.contains_key(*k) && !ignore.contains(&k.as_str()))
            .map(|k| format!("metadata `{k}` is missing from the first"))
    }
    /// A tensor's length (0 if absent).
    pub fn tensor_len(&self, name: &str) -> usize {
        self.tensors.get(name).map_or(0, |t| t.len())
    }
    /// The names of the tensors.
    pub fn tensor_names(&self) -> impl Iterator<Item = &str> {
        self.tensors.keys().map(|k| k.as_str())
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
        if hex.len() != 64 || !hex.is_ascii() {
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
        // One checksum per tensor, so that a corrupted byte names its tensor at load.
        let mut meta = self.meta.clone();
        for ((name, b), v) in bytes.iter().zip(self.tensors.values()) {
            let sum = vt_nets::tensor_checksum([(name.as_str(), &[v.len()][..], b.as_slice())]);
            meta.insert(format!("{CHECKSUM}{name}"), format!("{sum:016x}"));
        }
        let data =
            vt_nets::serialize_safetensors(views, &meta).map_err(|e| ck_err(path, "(file)", e))?;
        vt_nets::write_atomic(path, &data).map_err(|source| MarlError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a checkpoint and checks it was written by a learner of kind `kind`.
    pub fn load(path: &Path, kind: &str) -> Result<Self> {
        let data = std::fs::read(path).map_err(|source| MarlError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let (_, md) = SafeTensors::read_metadata(&data)
            .map_err(|e| header_error(path, &data, format!("{e:?}")))?;
        let st = SafeTensors::deserialize(&data)
            .map_err(|e| header_error(path, &data, format!("{e:?}")))?;
        let mut meta: BTreeMap<String, String> = md
            .metadata()
            .clone()
            .unwrap_or_default()
            .into_iter()
            .collect();
        let sums: BTreeMap<String, String> = meta
            .iter()
            .filter_map(|(k, v)| Some((k.strip_prefix(CHECKSUM)?.to_string(), v.clone())))
            .collect();
        meta.retain(|k, _| !k.starts_with(CHECKSUM));
        let mut c = Checkpoint {
            path: path.to_path_buf(),
            meta,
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
            let n = view.data().len() / 4;
            if view.shape() != [n] {
                return Err(ck_err(
                    path,
                    &name,
                    format!("shape {:?}, expected a flat [{n}]", view.shape()),
                ));
            }
            // Checkpoints written before checksums (none stored) still load.
            if let Some(want) = sums.get(&name) {
                let got = vt_nets::tensor_checksum([(name.as_str(), &[n][..], view.data())]);
                if format!("{got:016x}") != *want {
                    return Err(ck_err(
                        path,
                        &name,
                        format!(
                            "checksum {got:016x} does not match the stored {want}: corrupt data"
                        ),
                    ));
                }
            }
            let v: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            c.tensors.insert(name, v);
        }
        if let Some(name) = sums.keys().find(|k| !c.tensors.contains_key(*k)) {
            return Err(ck_err(
                path,
                name,
                "missing tensor (its checksum is stored)",
            ));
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
