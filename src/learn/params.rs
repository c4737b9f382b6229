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

/// Parameters packed into one flat buffer. [`Packed::new`] moves each parameter's values into
/// `flat` (each starts on a 64-byte boundary, zeros in between) and makes the parameter a view of
/// it — still the same trainable leaf, with the same values — so Adam and the Polyak update touch
/// all of a network's tensors in a few whole-buffer operations instead of several per tensor
/// (a twin-Q learner has ~20 tensors per network set; per-tensor updates were ~200 small libtorch
/// calls per step). The element-wise arithmetic is unchanged, so results are bit-identical.
pub struct Packed {
    pub flat: Tensor,
    /// (offset, shape) of each parameter in `flat`, in the order given.
    layout: Vec<(i64, Vec<i64>)>,
    /// Zero blocks for the gaps, shared by every [`Packed::flatten`] call.
    gaps: Vec<Option<Tensor>>,
}

/// Floats per 64-byte line: parameters start on such boundaries (as freshly allocated tensors do).
const ALIGN: i64 = 16;

impl Packed {
    pub fn new(params: &[(String, Tensor)]) -> Packed {
        let mut layout = Vec::new();
        let mut gaps = Vec::new();
        let mut off = 0;
        for (_, p) in params {
            layout.push((off, p.size()));
            let end = off + p.numel() as i64;
            let next = (end + ALIGN - 1) / ALIGN * ALIGN;
            gaps.push((next > end).then_some(next - end));
            off = next;
        }
        let (kind, dev) = params.first().map(|(_, p)| (p.kind(), p.device())).unwrap_or((Kind::Float, Device::Cpu));
        let flat = Tensor::zeros([off], (kind, dev));
        let gaps = gaps.into_iter().map(|g| g.map(|n| Tensor::zeros([n], (kind, dev)))).collect();
        let packed = Packed { flat, layout, gaps };
        tch::no_grad(|| {
            for (i, (_, p)) in params.iter().enumerate() {
                let view = packed.view(&packed.flat, i);
                view.shallow_clone().copy_(p);
                p.shallow_clone().set_data(&view);
            }
        });
        packed
    }

    /// Parameter `i`'s part of a buffer laid out like `flat` (a view).
    pub fn view(&self, buf: &Tensor, i: usize) -> Tensor {
        let (off, shape) = &self.layout[i];
        buf.narrow(0, *off, shape.iter().product()).view(shape.as_slice())
    }

    /// Per-parameter tensors (gradients) laid out as `flat`, in one copy.
    pub fn flatten(&self, parts: &[Tensor]) -> Tensor {
        assert_eq!(parts.len(), self.layout.len());
        let mut pieces = Vec::with_capacity(2 * parts.len());
        for (t, gap) in parts.iter().zip(&self.gaps) {
            pieces.push(t.reshape([-1]));
            if let Some(z) = gap {
                pieces.push(z.shallow_clone());
            }
        }
        Tensor::cat(&pieces, 0)
    }

    pub fn len(&self) -> usize {
        self.layout.len()
    }
    pub fn is_empty(&self) -> bool {
        self.layout.is_empty()
    }
}

/// Polyak averaging `target ← (1 − τ)·target + τ·source` (SAC's soft target update) of two
/// parameter sets packed with the same layout.
pub fn polyak(target: &Packed, source: &Packed, tau: f64) {
    assert_eq!(target.flat.size(), source.flat.size());
    tch::no_grad(|| {
        let _ = target.flat.shallow_clone().lerp_(&source.flat, tau); // t + τ(s − t)
    });
}

/// Adam (Kingma & Ba 2015) with PyTorch's defaults (β 0.9, 0.999, ε 1e-8, no weight decay) and
/// PyTorch's update order, written out so that its moments are plain tensors we can checkpoint.
/// It owns its parameters' [`Packed`] buffer: [`Adam::new`] packs them.
pub struct Adam {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub step: u64,
    pub packed: Packed,
    m: Tensor,
    v: Tensor,
}

impl Adam {
    /// Packs `params` (see [`Packed`]) and starts zero moments for them.
    pub fn new(params: &[(String, Tensor)], lr: f64) -> Self {
        let packed = Packed::new(params);
        let z = || tch::no_grad(|| packed.flat.zeros_like());
        let (m, v) = (z(), z());
        Adam { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, step: 0, packed, m, v }
    }

    /// One update with `grads` (one per parameter, in the order given to [`Adam::new`]). The same
    /// arithmetic as `torch.optim.Adam` in few memory passes (the moments with `lerp_`, as PyTorch
    /// does for m):  m ← β₁m + (1−β₁)g,  v ← β₂v + (1−β₂)g²,  p ← p − (lr/bc₁)·m / (√v/√bc₂ + ε).
    pub fn apply(&mut self, grads: &[Tensor]) {
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        // p + m/d with d = (√v/√bc₂ + ε)·c, c = −bc₁/lr, is the update above.
        let c = -bc1 / self.lr;
        tch::no_grad(|| {
            let g = self.packed.flatten(grads);
            let _ = self.m.lerp_(&g, 1.0 - self.beta1);
            let _ = self.v.lerp_(&g.square(), 1.0 - self.beta2);
            let mut d = self.v.sqrt();
            let _ = d.g_mul_scalar_(c / bc2.sqrt()).g_add_scalar_(self.eps * c);
            let _ = self.packed.flat.shallow_clone().addcdiv_(&self.m, &d);
        });
    }

    /// Zeroes both moments of parameter `i`'s entries at `index` along `dim` (recycled units
    /// start their statistics afresh, as ReDo resets them).
    pub fn reset_moments(&mut self, i: usize, dim: i64, index: &Tensor) {
        tch::no_grad(|| {
            for buf in [&self.m, &self.v] {
                let _ = self.packed.view(buf, i).index_fill_(dim, index, 0.0);
            }
        });
    }

    /// The moments as named tensors (`prefix/m/i`, `prefix/v/i`, one per parameter) for a checkpoint.
    pub fn state(&self, prefix: &str) -> Named {
        let mut out = Vec::new();
        for i in 0..self.packed.len() {
            out.push((format!("{prefix}/m/{i}"), self.packed.view(&self.m, i)));
            out.push((format!("{prefix}/v/{i}"), self.packed.view(&self.v, i)));
        }
        out.push((format!("{prefix}/step"), Tensor::from_slice(&[self.step as i64])));
        out
    }

    pub fn load_state(&mut self, prefix: &str, file: &TensorFile) -> Result<()> {
        tch::no_grad(|| -> Result<()> {
            for i in 0..self.packed.len() {
                for (name, buf) in [("m", &self.m), ("v", &self.v)] {
                    let key = format!("{prefix}/{name}/{i}");
                    let src = file.get(&key)?;
                    let mut dst = self.packed.view(buf, i);
                    if src.size() != dst.size() {
                        bail!("`{key}`: stored shape {:?}, expected {:?}", src.size(), dst.size());
                    }
                    dst.copy_(src);
                }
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
    // A copy of each: a view (a packed parameter) would otherwise be written with its whole buffer.
    let cpu: Vec<(String, Tensor)> = named.iter().map(|(n, t)| (n.clone(), t.detach().to_device(Device::Cpu).copy())).collect();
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

#[cfg(test)]
mod tests {
    use super::*;

    fn named(ts: &[Tensor]) -> Named {
        ts.iter().enumerate().map(|(i, t)| (format!("p{i}"), t.shallow_clone())).collect()
    }

    #[test]
    fn packed_parameters_are_views_of_one_buffer() {
        crate::device::set_torch_threads(1);
        let a = leaf(Tensor::from_slice(&[1f32, 2., 3.]).view([3, 1]));
        let b = leaf(Tensor::from_slice(&[4f32, 5.]));
        let p = Packed::new(&named(&[a.shallow_clone(), b.shallow_clone()]));
        // Values kept, each parameter on a 16-float boundary, still a trainable leaf.
        assert_eq!(Vec::<f32>::try_from(&a.view([-1])).unwrap(), vec![1., 2., 3.]);
        assert_eq!(p.flat.size(), vec![32]);
        assert!(a.requires_grad() && b.requires_grad());
        assert_eq!(b.double_value(&[1]), 5.0);
        assert_eq!(p.flat.double_value(&[17]), 5.0);
        // Writing the buffer writes the parameters.
        let _ = tch::no_grad(|| p.flat.shallow_clone().g_add_scalar_(1.0));
        assert_eq!(a.double_value(&[2, 0]), 4.0);
        assert_eq!(b.double_value(&[0]), 5.0);
        // Gradients flatten into the same layout, gaps zero.
        let g = p.flatten(&[Tensor::ones([3, 1], (Kind::Float, Device::Cpu)), Tensor::full([2], 2.0, (Kind::Float, Device::Cpu))]);
        assert_eq!(g.sum(Kind::Float).double_value(&[]), 7.0);
        assert_eq!(g.double_value(&[16]), 2.0);
    }

    #[test]
    fn packed_adam_matches_per_tensor_adam() {
        crate::device::set_torch_threads(1);
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let shapes: [&[i64]; 3] = [&[5, 7], &[7], &[1]];
        let params: Vec<Tensor> = shapes.iter().map(|s| leaf(uniform(&mut rng, s, 1.0, Device::Cpu))).collect();
        let mut reference: Vec<Tensor> = params.iter().map(|p| p.detach().copy()).collect();
        let mut opt = Adam::new(&named(&params), 1e-2);
        let (mut m, mut v): (Vec<Tensor>, Vec<Tensor>) = reference.iter().map(|p| (p.zeros_like(), p.zeros_like())).unzip();
        for step in 1..=5 {
            let grads: Vec<Tensor> = shapes.iter().map(|s| uniform(&mut rng, s, 1.0, Device::Cpu)).collect();
            opt.apply(&grads);
            // torch.optim.Adam, one tensor at a time.
            let (bc1, bc2) = (1.0 - 0.9f64.powi(step), 1.0 - 0.999f64.powi(step));
            for i in 0..3 {
                m[i] = &m[i] * 0.9 + &grads[i] * 0.1;
                v[i] = &v[i] * 0.999 + grads[i].square() * 0.001;
                let denom = v[i].sqrt() / bc2.sqrt() + 1e-8;
                reference[i] = &reference[i] - (&m[i] / denom) * (1e-2 / bc1);
            }
        }
        for (p, r) in params.iter().zip(&reference) {
            let diff = (p - r).abs().max().double_value(&[]);
            assert!(diff < 1e-6, "packed Adam differs from per-tensor Adam by {diff}");
        }
        // The checkpointed moments are per parameter.
        let st = opt.state("adam");
        assert_eq!(st.iter().find(|(n, _)| n == "adam/m/0").unwrap().1.size(), vec![5, 7]);
    }
}
