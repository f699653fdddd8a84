//! Flat parameter storage shared by every network: one contiguous vector (the single source of
//! truth), a named layout for checkpoints, and one dfdx tensor used as the gradient key.

use crate::error::{NetError, Result};
use crate::float::Float;
use dfdx::tensor::{Cpu, Gradients, Tensor, TensorFromVec};
use rand::Rng;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One named parameter tensor inside the flat vector.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamSpec {
    /// Dotted name, e.g. `layers.0.weight` (the safetensors tensor name).
    pub name: String,
    /// Shape; linear weights are `(in, out)`.
    pub shape: Vec<usize>,
    /// Offset of the first element in the flat vector.
    pub offset: usize,
}

impl ParamSpec {
    /// Number of elements.
    pub fn numel(&self) -> usize {
        self.shape.iter().product()
    }
    /// The element range in the flat vector.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.numel()
    }
}

/// The parameters of one network.
///
/// Why flat: the NPG learner needs θ as one vector (conjugate gradient, line search), Adam and
/// the soft update are single loops, and the backward kernels write one gradient buffer. The
/// gradient of a taped forward is stored in dfdx's [`Gradients`] under the id of `key` (a zero
/// tensor of the same length, never read for its values); [`Params::grads`] returns it, laid out
/// exactly like [`Params::as_slice`].
///
/// `Clone` gives a new gradient key, so a target network's gradients never mix with its online
/// network's.
#[derive(Debug)]
pub struct Params<E: Float> {
    specs: Arc<Vec<ParamSpec>>,
    data: Arc<Vec<E>>,
    key: Tensor<(usize,), E, Cpu>,
}

impl<E: Float> Clone for Params<E> {
    fn clone(&self) -> Self {
        Params {
            specs: self.specs.clone(),
            data: Arc::new(self.data.as_ref().clone()),
            key: new_key::<E>(self.data.len()),
        }
    }
}

fn new_key<E: Float>(n: usize) -> Tensor<(usize,), E, Cpu> {
    Cpu::default().tensor_from_vec(vec![E::zero(); n], (n,))
}

impl<E: Float> Params<E> {
    /// Builds from a layout and initial values (`values.len()` must match the layout).
    pub(crate) fn from_parts(specs: Vec<ParamSpec>, values: Vec<E>) -> Self {
        debug_assert_eq!(specs.iter().map(|s| s.numel()).sum::<usize>(), values.len());
        let n = values.len();
        Params {
            specs: Arc::new(specs),
            data: Arc::new(values),
            key: new_key::<E>(n),
        }
    }

    /// Total number of scalars.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True for a network without parameters.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The named layout, in flat order.
    pub fn specs(&self) -> &[ParamSpec] {
        &self.specs
    }

    /// The spec called `name`.
    pub fn spec(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// The flat parameter vector θ.
    pub fn as_slice(&self) -> &[E] {
        &self.data
    }

    /// A shared handle on θ, as captured by a taped forward pass (copy-on-write on update).
    pub(crate) fn shared(&self) -> Arc<Vec<E>> {
        self.data.clone()
    }

    /// The gradient key tensor (its id names this network's gradient in dfdx's `Gradients`).
    pub(crate) fn key(&self) -> &Tensor<(usize,), E, Cpu> {
        &self.key
    }

    /// Mutable θ. If a taped forward pass still holds the old values, they are copied first,
    /// so pending backward passes keep using the values they were computed with.
    pub fn as_mut_slice(&mut self) -> &mut [E] {
        Arc::make_mut(&mut self.data).as_mut_slice()
    }

    /// Overwrites θ (`values.len()` must equal [`Params::len`]).
    pub fn set(&mut self, values: &[E]) -> Result<()> {
        if values.len() != self.len() {
            return Err(NetError::LayoutMismatch {
                reason: format!("set: {} values for {} parameters", values.len(), self.len()),
            });
        }
        self.as_mut_slice().copy_from_slice(values);
        Ok(())
    }

    /// This network's gradient from a backward pass, laid out like θ. Zeros when the network
    /// took no part in the graph. (Takes `&mut` because dfdx allocates a missing entry.)
    pub fn grads<'g>(&self, grads: &'g mut Gradients<E, Cpu>) -> Result<&'g [E]> {
        Ok(grads.get_or_alloc_mut(&self.key)?.as_slice())
    }

    /// Soft target update θ_T ← (1−τ)θ_T + τθ (paper Eq. 11–12), `self` being the target.
    /// PyTorch equivalent: `t.mul_(1-tau).add_(tau*p)` over `zip(target.parameters(), online.parameters())`.
    pub fn soft_update_from(&mut self, online: &Params<E>, tau: f64) -> Result<()> {
        if !(0.0..=1.0).contains(&tau) {
            return Err(crate::error::config_err(
                "tau",
                format!("{tau} is outside [0, 1]"),
            ));
        }
        self.check_same_layout(online)?;
        let t = E::of(tau);
        let keep = E::one() - t;
        for (a, b) in self.as_mut_slice().iter_mut().zip(online.as_slice()) {
            *a = keep * *a + t * *b;
        }
        Ok(())
    }

    /// Errors unless `other` has the same tensor names and shapes.
    pub fn check_same_layout(&self, other: &Params<E>) -> Result<()> {
        if self.specs.len() != other.specs.len() {
            return Err(NetError::LayoutMismatch {
                reason: format!("{} tensors vs {}", self.specs.len(), other.specs.len()),
            });
        }
        for (a, b) in self.specs.iter().zip(other.specs.iter()) {
            if a != b {
                return Err(NetError::LayoutMismatch {
                    reason: format!(
                        "tensor `{}` {:?} vs `{}` {:?}",
                        a.name, a.shape, b.name, b.shape
                    ),
                });
            }
        }
        Ok(())
    }

    /// Serialises to safetensors bytes: one tensor per [`ParamSpec`], raw little-endian values
    /// (bit-exact), metadata `format`, `kind` and an FNV-1a checksum of the payload (safetensors
    /// itself has none, and a flipped data byte must not load silently).
    pub fn to_safetensors(&self, kind: &str) -> Result<Vec<u8>> {
        let mut bufs: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::with_capacity(self.specs.len());
        for s in self.specs.iter() {
            let mut bytes = Vec::with_capacity(s.numel() * E::BYTES);
            for v in &self.data[s.range()] {
                v.put_le(&mut bytes);
            }
            bufs.push((s.name.clone(), s.shape.clone(), bytes));
        }
        let mut meta = BTreeMap::new();
        meta.insert("format".to_string(), FORMAT.to_string());
        meta.insert("kind".to_string(), kind.to_string());
        meta.insert("checksum".to_string(), format!("{:016x}", checksum(&bufs)));
        let views = bufs
            .iter()
            .map(|(n, sh, b)| {
                safetensors::tensor::TensorView::new(E::SAFETENSORS_DTYPE, sh.clone(), b)
                    .map(|v| (n.clone(), v))
            })
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| NetError::Checkpoint {
                path: PathBuf::new(),
                reason: format!("{e:?}"),
            })?;
        serialize_safetensors(views, &meta).map_err(|reason| NetError::Checkpoint {
            path: PathBuf::new(),
            reason,
        })
    }

    /// Loads values from safetensors bytes written by [`Params::to_safetensors`]; `path` only
    /// names the source in errors. Checks kind, names, dtypes, shapes and checksum; θ is left
    /// untouched on any error.
    pub fn load_safetensors(&mut self, bytes: &[u8], kind: &str, path: &Path) -> Result<()> {
        let err = |reason: String| NetError::Checkpoint {
            path: path.to_path_buf(),
            reason,
        };
        let st = safetensors::SafeTensors::deserialize(bytes)
            .map_err(|e| err(format!("not a valid safetensors file: {e:?}")))?;
        let (_, md) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| err(format!("not a valid safetensors file: {e:?}")))?;
        let meta = md.metadata().clone().unwrap_or_default();
        let get = |k: &str| meta.get(k).cloned().unwrap_or_default();
        if get("format") != FORMAT {
            return Err(err(format!(
                "metadata format `{}` is not `{FORMAT}`",
                get("format")
            )));
        }
        if get("kind") != kind {
            return Err(err(format!(
                "holds a `{}` network, expected `{kind}`",
                get("kind")
            )));
        }
        if st.len() != self.specs.len() {
            return Err(err(format!(
                "{} tensors, the network has {}",
                st.len(),
                self.specs.len()
            )));
        }
        let mut values = vec![E::zero(); self.len()];
        let mut bufs = Vec::with_capacity(self.specs.len());
        for s in self.specs.iter() {
            let t = st
                .tensor(&s.name)
                .map_err(|_| err(format!("tensor `{}` is missing", s.name)))?;
            if t.dtype() != E::SAFETENSORS_DTYPE {
                return Err(err(format!(
                    "tensor `{}` has dtype {:?}, expected {:?}",
                    s.name,
                    t.dtype(),
                    E::SAFETENSORS_DTYPE
                )));
            }
            if t.shape() != s.shape.as_slice() {
                return Err(err(format!(
                    "tensor `{}` has shape {:?}, expected {:?}",
                    s.name,
                    t.shape(),
                    s.shape
                )));
            }
            let data = t.data();
            for (v, chunk) in values[s.range()]
                .iter_mut()
                .zip(data.chunks_exact(E::BYTES))
            {
                *v = E::from_le(chunk);
            }
            bufs.push((s.name.clone(), s.shape.clone(), data.to_vec()));
        }
        let want = format!("{:016x}", checksum(&bufs));
        if get("checksum") != want {
            return Err(err(format!(
                "checksum {} does not match the data ({want}): corrupt file",
                get("checksum")
            )));
        }
        self.set(&values)
    }

    /// Writes a checkpoint atomically (temp file in the same directory, then rename).
    pub fn save(&self, path: &Path, kind: &str) -> Result<()> {
        let bytes = self.to_safetensors(kind)?;
        write_atomic(path, &bytes).map_err(|e| NetError::Checkpoint {
            path: path.to_path_buf(),
            reason: format!("cannot write: {e}"),
        })
    }

    /// Reads a checkpoint written by [`Params::save`].
    pub fn load(&mut self, path: &Path, kind: &str) -> Result<()> {
        let bytes = std::fs::read(path).map_err(|e| NetError::Checkpoint {
            path: path.to_path_buf(),
            reason: format!("cannot read: {e}"),
        })?;
        self.load_safetensors(&bytes, kind, path)
    }
}

const FORMAT: &str = "vt-nets/1";

fn checksum(bufs: &[(String, Vec<usize>, Vec<u8>)]) -> u64 {
    tensor_checksum(
        bufs.iter()
            .map(|(n, s, d)| (n.as_str(), s.as_slice(), d.as_slice())),
    )
}

/// The FNV-1a checksum of named tensors (name, shape, little-endian bytes) that checkpoints
/// store beside their data, so that a flipped byte is a typed error, not silently wrong weights.
pub fn tensor_checksum<'a>(
    tensors: impl IntoIterator<Item = (&'a str, &'a [usize], &'a [u8])>,
) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |b: u8| {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    };
    for (name, shape, data) in tensors {
        name.bytes().for_each(&mut eat);
        for d in shape {
            d.to_le_bytes().iter().for_each(|b| eat(*b));
        }
        data.iter().for_each(|b| eat(*b));
    }
    h
}

/// The workspace's one atomic file write (checkpoints, reports, grasp files, metrics): the
/// bytes go to a temporary file beside `path` (created with its folder if needed), are synced
/// to disk, and the file is renamed over `path`, so a reader — or a run resumed after a
/// `kill -9` — sees the old file or the new one, never half of one. A failed write removes its
/// temporary file. Callers wrap the I/O error in their own typed error with the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    use std::sync::atomic::{AtomicU64, Ordering};
    // Distinct temporary names for concurrent writers in one process.
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(
        ".{name}.tmp{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// How a parameter tensor is initialised.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Init {
    /// U(−b, b).
    Uniform(f64),
    /// All equal to the value.
    Const(f64),
}

/// Collects the layout and initial values of a network, in order.
pub(crate) struct ParamsBuilder<'r, E: Float, R: Rng> {
    specs: Vec<ParamSpec>,
    values: Vec<E>,
    rng: &'r mut R,
}

impl<'r, E: Float, R: Rng> ParamsBuilder<'r, E, R> {
    pub(crate) fn new(rng: &'r mut R) -> Self {
        ParamsBuilder {
            specs: Vec::new(),
            values: Vec::new(),
            rng,
        }
    }
    /// Appends a tensor; returns its offset.
    pub(crate) fn add(&mut self, name: impl Into<String>, shape: &[usize], init: Init) -> usize {
        let offset = self.values.len();
        let n: usize = shape.iter().product();
        for _ in 0..n {
            let v = match init {
                Init::Uniform(b) if b > 0.0 => self.rng.gen_range(-b..b),
                Init::Uniform(_) => 0.0,
                Init::Const(c) => c,
            };
            self.values.push(E::of(v));
        }
        self.specs.push(ParamSpec {
            name: name.into(),
            shape: shape.to_vec(),
            offset,
        });
        offset
    }
    /// Appends a tensor with the given values (row-major); returns its offset.
    pub(crate) fn add_values(
        &mut self,
        name: impl Into<String>,
        shape: &[usize],
        values: &[f64],
    ) -> usize {
        let offset = self.values.len();
        debug_assert_eq!(shape.iter().product::<usize>(), values.len());
        self.values.extend(values.iter().map(|v| E::of(*v)));
        self.specs.push(ParamSpec {
            name: name.into(),
            shape: shape.to_vec(),
            offset,
        });
        offset
    }
    /// The generator the initial values are drawn from.
    pub(crate) fn rng(&mut self) -> &mut R {
        self.rng
    }
    pub(crate) fn finish(self) -> Params<E> {
        Params::from_parts(self.specs, self.values)
    }
}

/// A random `rows × cols` matrix (row-major) with orthonormal rows or columns (whichever are
/// fewer) times `gain`: PyTorch's `nn.init.orthogonal_` (QR of a standard-normal matrix, signs
/// fixed so that R's diagonal is positive; here by modified Gram–Schmidt on the tall
/// orientation, which gives the same Q).
pub(crate) fn orthogonal<R: Rng>(rows: usize, cols: usize, gain: f64, rng: &mut R) -> Vec<f64> {
    use rand_distr::StandardNormal;
    let (r, c, transpose) = if rows >= cols {
        (rows, cols, false)
    } else {
        (cols, rows, true)
    };
    let mut a: Vec<f64> = (0..r * c)
        .map(|_| rng.sample::<f64, _>(StandardNormal))
        .collect();
    for j in 0..c {
        for k in 0..j {
            let dot: f64 = (0..r).map(|i| a[i * c + j] * a[i * c + k]).sum();
            for i in 0..r {
                a[i * c + j] -= dot * a[i * c + k];
            }
        }
        let norm = (0..r)
            .map(|i| a[i * c + j].powi(2))
            .sum::<f64>()
            .sqrt()
            .max(1e-12);
        for i in 0..r {
            a[i * c + j] /= norm;
        }
    }
    let mut w = vec![0.0; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            w[i * cols + j] = gain
                * if transpose {
                    a[j * c + i]
                } else {
                    a[i * c + j]
                };
        }
    }
    w
}

/// Serialises `tensors` with the metadata `meta` as safetensors bytes whose header is the same
/// for the same content: safetensors writes its metadata map in `HashMap` order, which differs
/// from process to process, so equal checkpoints would differ byte for byte; the header is
/// rewritten with its keys sorted (same length, padded with spaces as the format allows). The
/// one serialiser of the workspace (vt-marl's checkpoints use it too).
pub fn serialize_safetensors(
    tensors: Vec<(String, safetensors::tensor::TensorView<'_>)>,
    meta: &BTreeMap<String, String>,
) -> std::result::Result<Vec<u8>, String> {
    let hm: HashMap<String, String> = meta.clone().into_iter().collect();
    let mut bytes = safetensors::serialize(tensors, &Some(hm)).map_err(|e| format!("{e:?}"))?;
    let n = u64::from_le_bytes(bytes[..8].try_into().map_err(|_| "short header")?) as usize;
    let header: serde_json::Value =
        serde_json::from_slice(&bytes[8..8 + n]).map_err(|e| format!("header: {e}"))?;
    let mut sorted = serde_json::to_vec(&sort_keys(header)).map_err(|e| format!("header: {e}"))?;
    if sorted.len() > n {
        return Err(format!("canonical header {} > {n} bytes", sorted.len()));
    }
    sorted.resize(n, b' ');
    bytes[8..8 + n].copy_from_slice(&sorted);
    Ok(bytes)
}

/// `v` with every object's keys in sorted order (whatever map serde_json was built with).
fn sort_keys(v: serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Object(m) => {
            let sorted: BTreeMap<String, serde_json::Value> =
                m.into_iter().map(|(k, v)| (k, sort_keys(v))).collect();
            serde_json::Value::Object(sorted.into_iter().collect())
        }
        other => other,
    }
}
