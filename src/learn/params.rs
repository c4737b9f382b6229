//! Parameters, their seeded initialisation, Adam, Polyak averaging and named-tensor files.
//!
//! Everything random is drawn from an explicit [`ChaCha8Rng`] (never libtorch's global generator,
//! which the threads of one test process share), so one seed gives one run whatever else runs.

use anyhow::{bail, Context, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::collections::HashMap;
use std::path::Path;
use tch::{Device, Kind, Tensor};

/// A named list of trainable tensors (shallow handles onto the networks' own storage).
pub type Named = Vec<(String, Tensor)>;

/// `n` draws from U(-bound, bound) as a tensor of `shape` on `device`, drawn on the CPU from `rng`.
pub fn uniform(rng: &mut ChaCha8Rng, shape: &[i64], bound: f64, device: Device) -> Tensor {
    let n: i64 = shape.iter().product();
    let v: Vec<f32> = (0..n).map(|_| rng.gen_range(-bound..=bound) as f32).collect();
    Tensor::from_slice(&v).reshape(shape).to_device(device)
}

/// Standard-normal noise of `shape` on `device`, drawn on the CPU from `rng`.
pub fn randn(rng: &mut ChaCha8Rng, shape: &[i64], device: Device) -> Tensor {
    let n: i64 = shape.iter().product();
    let v: Vec<f32> = (0..n).map(|_| rng.sample::<f32, _>(StandardNormal)).collect();
    Tensor::from_slice(&v).reshape(shape).to_device(device)
}

/// A constant-filled tensor.
pub fn filled(shape: &[i64], value: f64, device: Device) -> Tensor {
    Tensor::full(shape, value, (Kind::Float, device))
}

/// Marks a freshly made tensor as a trainable leaf.
pub fn leaf(t: Tensor) -> Tensor {
    t.set_requires_grad(true)
}

/// Copies a network's parameters into detached, non-trainable tensors (a target network).
pub fn detached_copy(t: &Tensor) -> Tensor {
    tch::no_grad(|| t.detach().copy())
}

/// Polyak averaging `target ← (1 − τ)·target + τ·source` (SAC's soft target update).
pub fn polyak(targets: &[(String, Tensor)], sources: &[(String, Tensor)], tau: f64) {
    tch::no_grad(|| {
        for ((_, t), (_, s)) in targets.iter().zip(sources) {
            let _ = t.shallow_clone().lerp_(s, tau); // t + τ(s − t)
        }
    });
}

/// Adam (Kingma & Ba 2015) with PyTorch's defaults (β 0.9, 0.999, ε 1e-8, no weight decay) and
/// PyTorch's update order, written out so that its moments are plain tensors we can checkpoint.
pub struct Adam {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub step: u64,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

impl Adam {
    pub fn new(params: &[(String, Tensor)], lr: f64) -> Self {
        let z = |p: &Tensor| tch::no_grad(|| p.zeros_like());
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            step: 0,
            m: params.iter().map(|(_, p)| z(p)).collect(),
            v: params.iter().map(|(_, p)| z(p)).collect(),
        }
    }

    /// One update of `params` with `grads` (same order as at construction). The same arithmetic as
    /// `torch.optim.Adam` in few memory passes (the moments with `lerp_`, as PyTorch does for m):
    ///   m ← β₁m + (1−β₁)g,  v ← β₂v + (1−β₂)g²,  p ← p − (lr/bc₁)·m / (√v/√bc₂ + ε).
    pub fn apply(&mut self, params: &[(String, Tensor)], grads: &[Tensor]) {
        assert_eq!(params.len(), grads.len());
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        // p + m/d with d = (√v/√bc₂ + ε)·c, c = −bc₁/lr, is the update above.
        let c = -bc1 / self.lr;
        tch::no_grad(|| {
            for (i, ((_, p), g)) in params.iter().zip(grads).enumerate() {
                let _ = self.m[i].lerp_(g, 1.0 - self.beta1);
                let _ = self.v[i].lerp_(&g.square(), 1.0 - self.beta2);
                let mut d = self.v[i].sqrt();
                let _ = d.g_mul_scalar_(c / bc2.sqrt()).g_add_scalar_(self.eps * c);
                let _ = p.shallow_clone().addcdiv_(&self.m[i], &d);
            }
        });
    }

    /// The moments as named tensors (`prefix/m/i`, `prefix/v/i`) for a checkpoint.
    pub fn state(&self, prefix: &str) -> Named {
        let mut out = Vec::new();
        for (i, (m, v)) in self.m.iter().zip(&self.v).enumerate() {
            out.push((format!("{prefix}/m/{i}"), m.shallow_clone()));
            out.push((format!("{prefix}/v/{i}"), v.shallow_clone()));
        }
        out.push((format!("{prefix}/step"), Tensor::from_slice(&[self.step as i64])));
        out
    }

    pub fn load_state(&mut self, prefix: &str, file: &TensorFile) -> Result<()> {
        tch::no_grad(|| -> Result<()> {
            for i in 0..self.m.len() {
                self.m[i].copy_(file.get(&format!("{prefix}/m/{i}"))?);
                self.v[i].copy_(file.get(&format!("{prefix}/v/{i}"))?);
            }
            Ok(())
        })?;
        self.step = file.get(&format!("{prefix}/step"))?.int64_value(&[0]) as u64;
        Ok(())
    }
}

/// Computes d loss / d params for just these params (other leaves in the graph get no gradient).
pub fn grads(loss: &Tensor, params: &[(String, Tensor)], keep_graph: bool) -> Vec<Tensor> {
    let inputs: Vec<&Tensor> = params.iter().map(|(_, p)| p).collect();
    Tensor::run_backward(&[loss], &inputs, keep_graph, false)
}

/// A loaded named-tensor file (libtorch's format, written by [`save_named`]).
pub struct TensorFile {
    pub map: HashMap<String, Tensor>,
}

impl TensorFile {
    pub fn load(path: &Path, device: Device) -> Result<Self> {
        let v = Tensor::load_multi_with_device(path, device).with_context(|| format!("{}: cannot read the tensor file", path.display()))?;
        Ok(TensorFile { map: v.into_iter().collect() })
    }

    pub fn get(&self, name: &str) -> Result<&Tensor> {
        match self.map.get(name) {
            Some(t) => Ok(t),
            None => bail!("tensor file lacks `{name}`"),
        }
    }

    /// Copies stored values into `params` (same names, same shapes).
    pub fn load_into(&self, params: &[(String, Tensor)]) -> Result<()> {
        tch::no_grad(|| {
            for (name, p) in params {
                let src = self.get(name)?;
                if src.size() != p.size() {
                    bail!("`{name}`: stored shape {:?}, network shape {:?}", src.size(), p.size());
                }
                p.shallow_clone().copy_(src);
            }
            Ok(())
        })
    }

    /// A UTF-8 string stored as a uint8 tensor (see [`string_tensor`]).
    pub fn string(&self, name: &str) -> Result<String> {
        let t = self.get(name)?.to_device(Device::Cpu);
        let bytes = Vec::<u8>::try_from(&t)?;
        Ok(String::from_utf8(bytes)?)
    }
}

/// Stores a string (JSON metadata) as a uint8 tensor, so a checkpoint is one file.
pub fn string_tensor(s: &str) -> Tensor {
    Tensor::from_slice(s.as_bytes())
}

/// Writes named tensors (moved to the CPU) to one file, atomically (write then rename).
pub fn save_named(named: &[(String, Tensor)], path: &Path) -> Result<()> {
    let cpu: Vec<(String, Tensor)> = named.iter().map(|(n, t)| (n.clone(), t.detach().to_device(Device::Cpu))).collect();
    let tmp = path.with_extension("partial");
    Tensor::save_multi(&cpu, &tmp).with_context(|| format!("{}: cannot write", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot rename into place", path.display()))?;
    Ok(())
}

/// The full state of a [`ChaCha8Rng`] (seed, stream, word position), for checkpoints.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    /// The word position as a decimal string (it is a u128, beyond JSON numbers).
    pub word_pos: String,
}

impl RngState {
    pub fn of(rng: &ChaCha8Rng) -> Self {
        RngState { seed: rng.get_seed(), stream: rng.get_stream(), word_pos: rng.get_word_pos().to_string() }
    }
    pub fn restore(&self) -> Result<ChaCha8Rng> {
        use rand::SeedableRng;
        let mut r = ChaCha8Rng::from_seed(self.seed);
        r.set_stream(self.stream);
        r.set_word_pos(self.word_pos.parse()?);
        Ok(r)
    }
}
