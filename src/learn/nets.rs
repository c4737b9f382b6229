//! The networks: the paper's image network (Appendix A.2, Figure 8) and state MLPs, each as a
//! Q-function (action joined at the first fully connected layer) and a tanh-Gaussian policy.
//!
//! Every network is *feature extractor → FC stack*. For images the extractor is the convolutional
//! encoder; for state vectors it is the identity. The Q-function's first FC layer is split into an
//! observation part `W_o` and an action part `W_a` (`W·[h; a] = W_o·h + W_a·a`, exactly), so the
//! encoder and `W_o·h(s) + b` run once per state and only `W_a·a` and the layers above run once
//! per action set; all action sets at a state go through the FC stack in one batched call.

use super::params::{detached_copy, filled, leaf, uniform, Named};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

/// Image side (48×48 RGB in the simulated experiments, paper §5).
pub const IMAGE_SIZE: i64 = 48;

/// log σ bounds of the tanh-Gaussian policy (the brief's values, from the original COG policy).
pub const LOG_STD_MIN: f64 = -5.0;
pub const LOG_STD_MAX: f64 = 2.0;

/// Which observation the networks read, and their widths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum NetConfig {
    /// The paper's image network (Appendix A.2 Figure 8; original `CNN`: kernels 3/3/3, 16
    /// channels each, padding 1, max-pool 2 after the first two, FC 1024-512-256).
    Pixels {
        /// Random-crop augmentation: zero padding of `crop_pad` pixels, then a per-image random
        /// 48×48 crop — the original `RandomCrop` in `rlkit/torch/conv_networks.py` pads with
        /// zeros (`torch.zeros` then paste) and draws a separate offset for every image.
        #[serde(default = "yes")]
        augment: bool,
        #[serde(default = "four")]
        crop_pad: i64,
    },
    /// MLPs on a low-dimensional observation vector.
    State {
        obs_dim: i64,
        /// Hidden widths. Default 256×3: the CQL authors' code for state-based tasks
        /// (`hidden_sizes=[M, M, M]`, `M = 256`, CQL `examples/cql_mujoco_new.py`).
        #[serde(default = "mlp_default")]
        hidden: Vec<i64>,
        /// Standardisation of the inputs by the training data's statistics (`None`: raw).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        norm: Option<ObsNorm>,
        /// Layer normalisation (Ba et al., 2016) of the policy's hidden pre-activations: Linear →
        /// LayerNorm → ReLU, with (`affine`) or without (`plain`) a learned gain and bias per
        /// unit. Not in the paper or the original code (`None` there); the drawer's actors lose
        /// nearly all of their last layer's units per state at its actor rate (results/README.md,
        /// sessions 35–36). The Q-functions are unchanged.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        actor_layer_norm: Option<LayerNormKind>,
        /// Leaky ReLU (negative slope 0.01, torch's default) instead of ReLU in the policy's
        /// hidden layers, so that a unit below zero at a state still passes a gradient there.
        /// Not in the paper or the original code (`false` there: "ReLU throughout", Appendix
        /// A.2): a drawer actor whose last layer has no unit active at the closed drawer's start
        /// cannot follow its critic there (results/README.md, sessions 35 and 41). The
        /// Q-functions are unchanged.
        #[serde(default, skip_serializing_if = "is_false")]
        actor_leaky_relu: bool,
        /// Differences `obs[a] − obs[b]` of the observation's dimensions, appended to every
        /// network's input after the observation (and standardised with it by `norm`, whose
        /// statistics then cover them too): with the end-effector's and each object's position,
        /// where the gripper is relative to the object, which the task's grasp and push depend
        /// on within millimetres. Not in the paper, whose networks read images; empty there.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        relative: Vec<[usize; 2]>,
    },
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Which layer norm the policy's hidden layers have (see `NetConfig::State::actor_layer_norm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LayerNormKind {
    /// A learned gain and bias per unit (gain 1, bias 0 at the start, as `torch.nn.LayerNorm`):
    /// a unit's bias can still turn it off at every state.
    Affine,
    /// No parameters: each state's pre-activations have mean 0 and variance 1 across the layer,
    /// so about half of its units are active at every state.
    Plain,
}

/// Per-dimension standardisation of state observations, x ↦ (x − mean) / std. The paper's
/// networks read images scaled to [0, 1]; a state vector mixes metres, quaternion components,
/// a finger opening that spans 2 cm and a 0/1 flag, so without it the MLP sees differences of
/// millimetres that decide the task as input changes of ~1e-3. Stored with the networks, so a
/// loaded policy applies the statistics it was trained with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObsNorm {
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

impl ObsNorm {
    /// Smallest std used: near-constant dimensions (the gripper's pitch, say) are scaled by at
    /// most 1/STD_FLOOR rather than blown up.
    pub const STD_FLOOR: f32 = 1e-2;

    /// Mean and std (floored) over the rows of a row-major `[rows, dim]` slice.
    pub fn from_rows<'a>(dim: usize, rows: impl Iterator<Item = &'a [f32]>) -> ObsNorm {
        Self::from_rows_with(dim, &[], rows)
    }

    /// The same over each row followed by its differences `row[a] − row[b]`, one per pair of
    /// `relative` (`NetConfig::State::relative`): `dim + relative.len()` statistics.
    pub fn from_rows_with<'a>(dim: usize, relative: &[[usize; 2]], rows: impl Iterator<Item = &'a [f32]>) -> ObsNorm {
        let dim_all = dim + relative.len();
        let (mut n, mut s, mut ss) = (0f64, vec![0f64; dim_all], vec![0f64; dim_all]);
        for r in rows {
            n += 1.0;
            let diffs = relative.iter().map(|&[a, b]| r[a] - r[b]);
            for (k, x) in r.iter().copied().chain(diffs).enumerate() {
                s[k] += x as f64;
                ss[k] += (x as f64) * (x as f64);
            }
        }
        let n = n.max(1.0);
        let mean: Vec<f32> = s.iter().map(|&v| (v / n) as f32).collect();
        let std = (0..dim_all).map(|k| ((ss[k] / n - (s[k] / n).powi(2)).max(0.0).sqrt() as f32).max(Self::STD_FLOOR)).collect();
        ObsNorm { mean, std }
    }

    fn tensors(&self, dev: Device) -> (Tensor, Tensor) {
        (Tensor::from_slice(&self.mean).to_device(dev), Tensor::from_slice(&self.std).to_device(dev).reciprocal())
    }
}

fn yes() -> bool {
    true
}
fn four() -> i64 {
    4
}
/// The state MLPs' default hidden widths.
pub fn mlp_default() -> Vec<i64> {
    vec![256, 256, 256]
}

impl NetConfig {
    pub fn pixels() -> Self {
        NetConfig::Pixels { augment: true, crop_pad: 4 }
    }
    pub fn state(obs_dim: i64) -> Self {
        Self::mlp(obs_dim, mlp_default())
    }
    /// State MLPs of the given hidden widths: raw inputs, the paper's policy layers (no layer
    /// norm, ReLU).
    pub fn mlp(obs_dim: i64, hidden: Vec<i64>) -> Self {
        NetConfig::State { obs_dim, hidden, norm: None, actor_layer_norm: None, actor_leaky_relu: false, relative: Vec::new() }
    }
    /// State MLPs with these input statistics (`mlp(…).with_norm(…)`); pixel networks unchanged.
    pub fn with_norm(mut self, stats: Option<ObsNorm>) -> Self {
        if let NetConfig::State { norm, .. } = &mut self {
            *norm = stats;
        }
        self
    }
    /// State MLPs whose policy's hidden layers have this layer norm; pixel networks unchanged.
    pub fn with_actor_layer_norm(mut self, kind: Option<LayerNormKind>) -> Self {
        if let NetConfig::State { actor_layer_norm, .. } = &mut self {
            *actor_layer_norm = kind;
        }
        self
    }
    /// State MLPs whose policy's hidden layers use leaky ReLU or not; pixel networks unchanged.
    pub fn with_actor_leaky_relu(mut self, leaky: bool) -> Self {
        if let NetConfig::State { actor_leaky_relu, .. } = &mut self {
            *actor_leaky_relu = leaky;
        }
        self
    }
    /// State MLPs with these `relative` pairs; pixel networks unchanged.
    pub fn with_relative(mut self, pairs: Vec<[usize; 2]>) -> Self {
        if let NetConfig::State { relative, .. } = &mut self {
            *relative = pairs;
        }
        self
    }
    /// The same networks without the input standardisation's statistics: what two configs
    /// whose data differ, and nothing else, have in common.
    pub fn without_obs_norm(&self) -> NetConfig {
        let mut c = self.clone();
        if let NetConfig::State { norm, .. } = &mut c {
            *norm = None;
        }
        c
    }
    /// Whether the policy's hidden layers use leaky ReLU (state MLPs only).
    pub fn actor_leaky_relu(&self) -> bool {
        matches!(self, NetConfig::State { actor_leaky_relu: true, .. })
    }
    /// The policy's hidden layers' layer norm, if any (state MLPs only).
    pub fn actor_layer_norm(&self) -> Option<LayerNormKind> {
        match self {
            NetConfig::State { actor_layer_norm, .. } => *actor_layer_norm,
            NetConfig::Pixels { .. } => None,
        }
    }
    /// (mean, 1/std) tensors of the input standardisation, if any.
    fn inputs(&self, dev: Device) -> Inputs {
        match self {
            NetConfig::State { norm, relative, .. } => Inputs {
                norm: norm.as_ref().map(|n| n.tensors(dev)),
                relative: (!relative.is_empty()).then(|| {
                    let idx = |k: usize| Tensor::from_slice(&relative.iter().map(|p| p[k] as i64).collect::<Vec<_>>()).to_device(dev);
                    (idx(0), idx(1))
                }),
            },
            NetConfig::Pixels { .. } => Inputs { norm: None, relative: None },
        }
    }
    fn hidden(&self) -> Vec<i64> {
        match self {
            NetConfig::Pixels { .. } => vec![1024, 512, 256],
            NetConfig::State { hidden, .. } => hidden.clone(),
        }
    }
    /// Initialisation of the FC layers as in the original code: for the image network every FC
    /// layer (hidden and last) is U(±1e-4) (`CNN(init_w=1e-4)`); for MLPs rlkit's `Mlp` uses
    /// fan-in uniform weights with bias 0.1 on hidden layers and U(±3e-3) on the last layer.
    fn fc_init(&self) -> FcInit {
        match self {
            NetConfig::Pixels { .. } => FcInit { hidden_fanin: false, hidden_w: 1e-4, hidden_b: None, last_w: 1e-4 },
            NetConfig::State { .. } => FcInit { hidden_fanin: true, hidden_w: 0.0, hidden_b: Some(0.1), last_w: 3e-3 },
        }
    }
    /// Observation tensor shape without the batch dimension.
    pub fn obs_shape(&self) -> Vec<i64> {
        match self {
            NetConfig::Pixels { .. } => vec![IMAGE_SIZE, IMAGE_SIZE, 3],
            NetConfig::State { obs_dim, .. } => vec![*obs_dim],
        }
    }
    pub fn is_pixels(&self) -> bool {
        matches!(self, NetConfig::Pixels { .. })
    }
}

struct FcInit {
    hidden_fanin: bool,
    hidden_w: f64,
    hidden_b: Option<f64>,
    last_w: f64,
}

/// A fully connected layer, `y = x·Wᵀ + b`, W [out, in].
pub struct Linear {
    pub w: Tensor,
    pub b: Tensor,
}

impl Linear {
    fn new(rng: &mut ChaCha8Rng, inp: i64, out: i64, w_bound: f64, b: Option<f64>, dev: Device) -> Self {
        let w = leaf(uniform(rng, &[out, inp], w_bound, dev));
        let b = leaf(match b {
            Some(c) => filled(&[out], c, dev),
            None => uniform(rng, &[out], w_bound, dev),
        });
        Linear { w, b }
    }
    pub fn forward(&self, x: &Tensor) -> Tensor {
        x.linear(&self.w, Some(&self.b))
    }
    fn named(&self, prefix: &str, out: &mut Named) {
        out.push((format!("{prefix}/w"), self.w.shallow_clone()));
        out.push((format!("{prefix}/b"), self.b.shallow_clone()));
    }
    /// Same values, no gradients.
    fn detached_copy(&self) -> Self {
        Linear { w: detached_copy(&self.w), b: detached_copy(&self.b) }
    }
}

fn hidden_layer(rng: &mut ChaCha8Rng, init: &FcInit, inp: i64, out: i64, dev: Device) -> Linear {
    let bound = if init.hidden_fanin { 1.0 / (inp as f64).sqrt() } else { init.hidden_w };
    Linear::new(rng, inp, out, bound, init.hidden_b, dev)
}

/// The convolutional encoder: 3×3/16 (pad 1) → max-pool 2 → 3×3/16 → max-pool 2 → 3×3/16, ReLU
/// after each (the original applies the pool before the ReLU; max-pool and ReLU commute).
/// Conv weights Xavier-uniform, biases 0 (original `hidden_init=xavier_uniform_`, bias fill 0).
pub struct ConvEncoder {
    pub convs: Vec<(Tensor, Tensor)>,
}

/// Flattened encoder output: 16 channels × 12 × 12.
pub const CONV_FEATURES: i64 = 16 * 12 * 12;

impl ConvEncoder {
    fn new(rng: &mut ChaCha8Rng, dev: Device) -> Self {
        let mut convs = Vec::new();
        let mut cin = 3;
        for _ in 0..3 {
            let cout = 16;
            let bound = (6.0 / ((cin * 9 + cout * 9) as f64)).sqrt();
            convs.push((leaf(uniform(rng, &[cout, cin, 3, 3], bound, dev)), leaf(filled(&[cout], 0.0, dev))));
            cin = cout;
        }
        ConvEncoder { convs }
    }

    /// Same values, no gradients.
    fn detached_copy(&self) -> Self {
        ConvEncoder { convs: self.convs.iter().map(|(w, b)| (detached_copy(w), detached_copy(b))).collect() }
    }

    /// `x`: float images in NCHW logical order (any memory layout; channels-last is what
    /// [`to_nchw_float`] gives). Returns [B, CONV_FEATURES].
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        for (i, (w, b)) in self.convs.iter().enumerate() {
            h = h.conv2d(w, Some(b), [1, 1], [1, 1], [1, 1], 1);
            if i < 2 {
                h = h.max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false);
            }
            h = h.relu();
        }
        // Flatten in the channels-last order (H, W, C): a free view for channels-last memory. The
        // order of the flattened features is immaterial to a fully connected layer.
        let b = h.size()[0];
        h.permute([0, 2, 3, 1]).reshape([b, CONV_FEATURES])
    }

    fn named(&self, prefix: &str, out: &mut Named) {
        for (i, (w, b)) in self.convs.iter().enumerate() {
            out.push((format!("{prefix}/conv{i}/w"), w.shallow_clone()));
            out.push((format!("{prefix}/conv{i}/b"), b.shallow_clone()));
        }
    }
}

/// uint8 HWC images [B, 48, 48, 3] → float NCHW view with channels-last memory, scaled to [0, 1].
pub fn to_nchw_float(obs: &Tensor) -> Tensor {
    (obs.to_kind(Kind::Float) / 255.0).permute([0, 3, 1, 2])
}

/// Random-crop augmentation of a uint8 HWC batch: pad each side with `pad` zero pixels, then crop
/// 48×48 at a per-image offset in [0, 2·pad] drawn from `rng` (as the original `RandomCrop`).
pub fn random_crop(obs: &Tensor, pad: i64, rng: &mut ChaCha8Rng) -> Tensor {
    use rand::Rng;
    let b = obs.size()[0];
    let oy: Vec<i64> = (0..b).map(|_| rng.gen_range(0..=2 * pad)).collect();
    let ox: Vec<i64> = (0..b).map(|_| rng.gen_range(0..=2 * pad)).collect();
    if obs.device() == Device::Cpu && obs.kind() == Kind::Uint8 {
        crop_cpu(obs, pad, &oy, &ox)
    } else {
        crop_indexed(obs, pad, &oy, &ox)
    }
}

/// The crop by tensor indexing (any device): out[b, i, j] = padded[b, oy[b] + i, ox[b] + j].
pub fn crop_indexed(obs: &Tensor, pad: i64, oy: &[i64], ox: &[i64]) -> Tensor {
    let s = obs.size();
    let (b, h, w) = (s[0], s[1], s[2]);
    let dev = obs.device();
    // Zero-pad H and W (dims 1, 2 of HWC): constant_pad_nd pads the last dims first.
    let padded = obs.constant_pad_nd([0, 0, pad, pad, pad, pad]);
    let oy = Tensor::from_slice(oy).to_device(dev);
    let ox = Tensor::from_slice(ox).to_device(dev);
    let ar_h = Tensor::arange(h, (Kind::Int64, dev));
    let ar_w = Tensor::arange(w, (Kind::Int64, dev));
    let bi = Tensor::arange(b, (Kind::Int64, dev)).view([b, 1, 1]);
    let rows = (oy.view([b, 1]) + ar_h.view([1, h])).view([b, h, 1]);
    let cols = (ox.view([b, 1]) + ar_w.view([1, w])).view([b, 1, w]);
    padded.index(&[Some(bi), Some(rows), Some(cols)])
}

/// The same crop with row copies on the host (CPU uint8 batches; several times faster).
pub fn crop_cpu(obs: &Tensor, pad: i64, oy: &[i64], ox: &[i64]) -> Tensor {
    let s = obs.size();
    let (b, h, w, c) = (s[0] as usize, s[1] as usize, s[2] as usize, s[3] as usize);
    let src = Vec::<u8>::try_from(&obs.contiguous().view([-1])).expect("uint8 image batch");
    let mut out = vec![0u8; src.len()];
    let pad = pad as isize;
    for n in 0..b {
        // Output pixel (i, j) reads input pixel (i + oy − pad, j + ox − pad), zero outside.
        let (dy, dx) = (oy[n] as isize - pad, ox[n] as isize - pad);
        let (j0, j1) = ((-dx).max(0) as usize, ((w as isize) - dx).min(w as isize).max(0) as usize);
        if j0 >= j1 {
            continue;
        }
        for i in 0..h {
            let si = i as isize + dy;
            if si < 0 || si >= h as isize {
                continue;
            }
            let (so, oo) = ((n * h + si as usize) * w * c, (n * h + i) * w * c);
            let sj0 = (j0 as isize + dx) as usize;
            out[oo + j0 * c..oo + j1 * c].copy_from_slice(&src[so + sj0 * c..so + (sj0 + j1 - j0) * c]);
        }
    }
    Tensor::from_slice(&out).view([b as i64, h as i64, w as i64, c as i64])
}

/// What a state network reads of an observation: the observation and, with
/// `NetConfig::State::relative`, its differences `obs[a] − obs[b]` after it, standardised by
/// `norm` (mean, 1/std; constants).
struct Inputs {
    norm: Option<(Tensor, Tensor)>,
    /// The pairs' first and second indices.
    relative: Option<(Tensor, Tensor)>,
}

impl Inputs {
    fn copy(&self) -> Inputs {
        let pair = |(a, b): &(Tensor, Tensor)| (a.shallow_clone(), b.shallow_clone());
        Inputs { norm: self.norm.as_ref().map(pair), relative: self.relative.as_ref().map(pair) }
    }
}

/// Observation features: the encoder output for images; for states the observation (with its
/// differences, if any), standardised if `inputs` says so. Images may be given as stored (uint8
/// [B, 48, 48, 3]) or already through [`prepare_obs`] (float, NCHW logical).
fn features(enc: &Option<ConvEncoder>, inputs: &Inputs, obs: &Tensor) -> Tensor {
    if let Some(e) = enc {
        return if obs.kind() == Kind::Uint8 { e.forward(&to_nchw_float(obs)) } else { e.forward(obs) };
    }
    let x = match &inputs.relative {
        Some((a, b)) => {
            let last = obs.dim() as i64 - 1;
            Tensor::cat(&[obs.shallow_clone(), obs.index_select(last, a) - obs.index_select(last, b)], last)
        }
        None => obs.shallow_clone(),
    };
    match &inputs.norm {
        Some((mean, inv_std)) => (x - mean) * inv_std,
        None => x,
    }
}

/// Converts a batch once for several networks: uint8 images → float NCHW channels-last in [0, 1];
/// anything else unchanged.
pub fn prepare_obs(obs: &Tensor) -> Tensor {
    if obs.kind() == Kind::Uint8 {
        to_nchw_float(obs)
    } else {
        obs.shallow_clone()
    }
}

fn feature_dim(cfg: &NetConfig) -> i64 {
    match cfg {
        NetConfig::Pixels { .. } => CONV_FEATURES,
        NetConfig::State { obs_dim, relative, .. } => *obs_dim + relative.len() as i64,
    }
}

/// Q(s, a): features → [W_o·h + W_a·a + b] → ReLU → hidden layers → scalar.
pub struct QNet {
    pub enc: Option<ConvEncoder>,
    /// What it reads of the observation (standardisation, differences).
    inputs: Inputs,
    /// First FC layer split: observation part [H1, F], action part [H1, A], bias [H1].
    pub w_obs: Tensor,
    pub w_act: Tensor,
    pub b0: Tensor,
    pub layers: Vec<Linear>,
    pub out: Linear,
}

impl QNet {
    pub fn new(cfg: &NetConfig, act_dim: i64, rng: &mut ChaCha8Rng, dev: Device) -> Self {
        let enc = cfg.is_pixels().then(|| ConvEncoder::new(rng, dev));
        let init = cfg.fc_init();
        let hidden = cfg.hidden();
        let f = feature_dim(cfg);
        // Draw the first layer as one [H1, F + A] matrix (as the original's one Linear), then split.
        let first = hidden_layer(rng, &init, f + act_dim, hidden[0], dev);
        let (w_obs, w_act) = tch::no_grad(|| (first.w.narrow(1, 0, f).copy(), first.w.narrow(1, f, act_dim).copy()));
        let mut layers = Vec::new();
        for i in 1..hidden.len() {
            layers.push(hidden_layer(rng, &init, hidden[i - 1], hidden[i], dev));
        }
        let out = Linear::new(rng, *hidden.last().unwrap(), 1, init.last_w, None, dev);
        QNet { enc, inputs: cfg.inputs(dev), w_obs: leaf(w_obs), w_act: leaf(w_act), b0: first.b, layers, out }
    }

    /// Observation features h(s) ([B, F]).
    pub fn features(&self, obs: &Tensor) -> Tensor {
        features(&self.enc, &self.inputs, obs)
    }

    /// The state part of the first layer, `W_o·h(s) + b` ([B, H1]), computed once per state.
    pub fn obs_part(&self, feats: &Tensor) -> Tensor {
        feats.linear(&self.w_obs, Some(&self.b0))
    }

    /// Q-values for K action sets at the same B states: `actions` [K, B, A] → [K, B].
    pub fn heads(&self, obs_part: &Tensor, actions: &Tensor) -> Tensor {
        let s = actions.size();
        let (k, b) = (s[0], s[1]);
        let mut h = (obs_part.unsqueeze(0) + actions.matmul(&self.w_act.tr())).relu();
        h = h.view([k * b, -1]);
        for l in &self.layers {
            h = l.forward(&h).relu();
        }
        self.out.forward(&h).view([k, b])
    }

    /// Each hidden layer's output (after its ReLU) at one action per state, first layer first.
    pub fn activations(&self, obs: &Tensor, action: &Tensor) -> Vec<Tensor> {
        let mut h = (self.obs_part(&self.features(obs)) + action.matmul(&self.w_act.tr())).relu();
        let mut out = vec![h.shallow_clone()];
        for l in &self.layers {
            h = l.forward(&h).relu();
            out.push(h.shallow_clone());
        }
        out
    }

    /// Q(s, a) for one action per state ([B, A] → [B]).
    pub fn q(&self, obs: &Tensor, action: &Tensor) -> Tensor {
        let op = self.obs_part(&self.features(obs));
        self.heads(&op, &action.unsqueeze(0)).squeeze_dim(0)
    }

    pub fn named(&self, prefix: &str) -> Named {
        let mut out = Vec::new();
        if let Some(e) = &self.enc {
            e.named(prefix, &mut out);
        }
        out.push((format!("{prefix}/fc0/w_obs"), self.w_obs.shallow_clone()));
        out.push((format!("{prefix}/fc0/w_act"), self.w_act.shallow_clone()));
        out.push((format!("{prefix}/fc0/b"), self.b0.shallow_clone()));
        for (i, l) in self.layers.iter().enumerate() {
            l.named(&format!("{prefix}/fc{}", i + 1), &mut out);
        }
        self.out.named(&format!("{prefix}/out"), &mut out);
        out
    }

    /// A detached copy (a target network): same values, no gradients.
    pub fn target_copy(&self) -> Self {
        QNet {
            enc: self.enc.as_ref().map(ConvEncoder::detached_copy),
            inputs: self.inputs.copy(),
            w_obs: detached_copy(&self.w_obs),
            w_act: detached_copy(&self.w_act),
            b0: detached_copy(&self.b0),
            layers: self.layers.iter().map(Linear::detached_copy).collect(),
            out: self.out.detached_copy(),
        }
    }
}

/// Features → hidden layers with ReLU: the part the policy and V share in shape (each has its
/// own). Draws the encoder, then the hidden layers, from `rng`.
pub struct Trunk {
    pub enc: Option<ConvEncoder>,
    inputs: Inputs,
    pub layers: Vec<Linear>,
    layer_norm: Option<LayerNormKind>,
    /// Per hidden layer, the affine layer norm's gain and bias (empty otherwise).
    pub layer_norms: Vec<(Tensor, Tensor)>,
    /// Leaky ReLU instead of ReLU (`NetConfig::State::actor_leaky_relu`).
    leaky: bool,
}

impl Trunk {
    /// `layer_norm`: each hidden layer is Linear → LayerNorm → ReLU; `leaky`: leaky ReLU.
    fn new(cfg: &NetConfig, init: &FcInit, layer_norm: Option<LayerNormKind>, leaky: bool, rng: &mut ChaCha8Rng, dev: Device) -> Self {
        let enc = cfg.is_pixels().then(|| ConvEncoder::new(rng, dev));
        let mut layers = Vec::new();
        let mut inp = feature_dim(cfg);
        for &h in &cfg.hidden() {
            layers.push(hidden_layer(rng, init, inp, h, dev));
            inp = h;
        }
        let layer_norms = if layer_norm == Some(LayerNormKind::Affine) {
            cfg.hidden().iter().map(|&h| (leaf(filled(&[h], 1.0, dev)), leaf(filled(&[h], 0.0, dev)))).collect()
        } else {
            Vec::new()
        };
        Trunk { enc, inputs: cfg.inputs(dev), layers, layer_norm, layer_norms, leaky }
    }

    /// Hidden layer `i` on its input: ReLU(Linear(x)), or ReLU(LayerNorm(Linear(x))); leaky
    /// ReLU in place of ReLU with `leaky`.
    fn hidden(&self, i: usize, x: &Tensor) -> Tensor {
        let y = self.layers[i].forward(x);
        let width = [y.size()[y.dim() - 1]];
        let y = match self.layer_norm {
            None => y,
            Some(LayerNormKind::Plain) => y.layer_norm(width, None::<&Tensor>, None::<&Tensor>, 1e-5, false),
            Some(LayerNormKind::Affine) => {
                let (g, b) = &self.layer_norms[i];
                y.layer_norm(width, Some(g), Some(b), 1e-5, false)
            }
        };
        if self.leaky {
            y.leaky_relu()
        } else {
            y.relu()
        }
    }

    /// Width of the last hidden layer.
    fn width(&self, cfg: &NetConfig) -> i64 {
        self.layers.last().map(|l| l.w.size()[0]).unwrap_or_else(|| feature_dim(cfg))
    }

    fn forward(&self, obs: &Tensor) -> Tensor {
        let mut h = features(&self.enc, &self.inputs, obs);
        for i in 0..self.layers.len() {
            h = self.hidden(i, &h);
        }
        h
    }

    /// Each hidden layer's output (after its ReLU), first layer first: what a diagnosis of
    /// inactive units reads.
    pub fn activations(&self, obs: &Tensor) -> Vec<Tensor> {
        let mut h = features(&self.enc, &self.inputs, obs);
        let mut out = Vec::with_capacity(self.layers.len());
        for i in 0..self.layers.len() {
            h = self.hidden(i, &h);
            out.push(h.shallow_clone());
        }
        out
    }

    /// A detached copy: same values, no gradients (see [`QNet::target_copy`]).
    fn detached_copy(&self) -> Self {
        Trunk {
            enc: self.enc.as_ref().map(ConvEncoder::detached_copy),
            inputs: self.inputs.copy(),
            layers: self.layers.iter().map(Linear::detached_copy).collect(),
            layer_norm: self.layer_norm,
            layer_norms: self.layer_norms.iter().map(|(g, b)| (detached_copy(g), detached_copy(b))).collect(),
            leaky: self.leaky,
        }
    }

    /// `prefix/conv…` (pixels), `prefix/fc{i}` and, with the affine layer norm, `prefix/ln{i}`.
    fn named(&self, prefix: &str, out: &mut Named) {
        if let Some(e) = &self.enc {
            e.named(prefix, out);
        }
        for (i, l) in self.layers.iter().enumerate() {
            l.named(&format!("{prefix}/fc{i}"), out);
        }
        for (i, (g, b)) in self.layer_norms.iter().enumerate() {
            out.push((format!("{prefix}/ln{i}/g"), g.shallow_clone()));
            out.push((format!("{prefix}/ln{i}/b"), b.shallow_clone()));
        }
    }
}

/// V(s): features → hidden layers → scalar, initialised as the Q-functions' layers are. Used
/// only by the advantage-weighted actor loss (`AdvantageBc`), as the data's value at s.
pub struct VNet {
    pub trunk: Trunk,
    pub out: Linear,
}

impl VNet {
    pub fn new(cfg: &NetConfig, rng: &mut ChaCha8Rng, dev: Device) -> Self {
        let init = cfg.fc_init();
        let trunk = Trunk::new(cfg, &init, None, false, rng, dev);
        let out = Linear::new(rng, trunk.width(cfg), 1, init.last_w, None, dev);
        VNet { trunk, out }
    }

    /// V(s) ([B]).
    pub fn v(&self, obs: &Tensor) -> Tensor {
        self.out.forward(&self.trunk.forward(obs)).squeeze_dim(-1)
    }

    pub fn named(&self, prefix: &str) -> Named {
        let mut out = Vec::new();
        self.trunk.named(prefix, &mut out);
        self.out.named(&format!("{prefix}/out"), &mut out);
        out
    }
}

/// The tanh-Gaussian policy π(a|s): features → hidden layers → (mean, log σ) → a = tanh(u),
/// u ~ N(mean, σ²). Two last layers (mean and log σ) as the original `TanhGaussianPolicy`.
pub struct PolicyNet {
    pub trunk: Trunk,
    pub mean: Linear,
    pub log_std: Linear,
    pub act_dim: i64,
}

/// The Gaussian before the tanh at a batch of states.
pub struct Gaussian {
    pub mean: Tensor,
    pub log_std: Tensor,
}

/// log(1 − tanh(u)²) = 2·(log 2 − u − softplus(−2u)), the numerically stable form of the tanh
/// change-of-variables term (rlkit writes log(1 − tanh(u)² + 1e-6)).
fn log_dtanh(u: &Tensor) -> Tensor {
    ((-u * 2.0).softplus() + u - std::f64::consts::LN_2) * -2.0
}

const HALF_LOG_2PI: f64 = 0.918_938_533_204_672_7;

impl Gaussian {
    /// A reparameterised sample a = tanh(mean + σ·ε) with its log-density log π(a|s) ([.., A], [..]).
    /// `eps` has the shape of `mean` (or a leading sample dimension broadcast against it).
    pub fn sample(&self, eps: &Tensor) -> (Tensor, Tensor) {
        let u = &self.mean + self.log_std.exp() * eps;
        let logp = (eps * eps * -0.5 - &self.log_std - HALF_LOG_2PI - log_dtanh(&u)).sum_dim_intlist(-1, false, Kind::Float);
        (u.tanh(), logp)
    }

    /// log π(a|s) of given actions in (−1, 1), clipped to ±(1 − 1e-6) before atanh.
    pub fn log_prob(&self, action: &Tensor) -> Tensor {
        let a = action.clamp(-1.0 + 1e-6, 1.0 - 1e-6);
        let u = a.atanh();
        let z = (&u - &self.mean) * (-&self.log_std).exp();
        (&z * &z * -0.5 - &self.log_std - HALF_LOG_2PI - log_dtanh(&u)).sum_dim_intlist(-1, false, Kind::Float)
    }

    /// The deterministic action tanh(mean).
    pub fn mode(&self) -> Tensor {
        self.mean.tanh()
    }
}

impl PolicyNet {
    pub fn new(cfg: &NetConfig, act_dim: i64, rng: &mut ChaCha8Rng, dev: Device) -> Self {
        let init = cfg.fc_init();
        let trunk = Trunk::new(cfg, &init, cfg.actor_layer_norm(), cfg.actor_leaky_relu(), rng, dev);
        let inp = trunk.width(cfg);
        let mean = Linear::new(rng, inp, act_dim, init.last_w, None, dev);
        let log_std = Linear::new(rng, inp, act_dim, init.last_w, None, dev);
        PolicyNet { trunk, mean, log_std, act_dim }
    }

    pub fn dist(&self, obs: &Tensor) -> Gaussian {
        self.gaussian(&self.trunk.forward(obs))
    }

    /// The Gaussian at `obs` and the mean number of the last hidden layer's units that are
    /// active (output > 0; with a leaky ReLU, pre-activation > 0) per state: the width the actor
    /// actually uses there (with a plain ReLU a state where none is gets the output layers'
    /// biases, whatever the state). For the training
    /// steps; `dist` (acting, evaluation) does not count.
    pub fn dist_and_units(&self, obs: &Tensor) -> (Gaussian, f64) {
        let h = self.trunk.forward(obs);
        let units = tch::no_grad(|| h.gt(0.0).sum(Kind::Float).double_value(&[])) / h.size()[0].max(1) as f64;
        (self.gaussian(&h), units)
    }

    /// The heads on the last hidden layer's output `h`.
    fn gaussian(&self, h: &Tensor) -> Gaussian {
        Gaussian { mean: self.mean.forward(h), log_std: self.log_std.forward(h).clamp(LOG_STD_MIN, LOG_STD_MAX) }
    }

    /// ReDo's recycling pass over the hidden layers (see `Recycle` in `actor_critic.rs`): at the
    /// states `obs`, a unit whose mean |output| divided by its layer's mean is at most
    /// `threshold` gets fresh incoming weights and bias (drawn from `rng` as at initialisation)
    /// and zero outgoing weights, so the network's outputs do not change (without layer norm:
    /// a layer norm's statistics mix the units, so the config refuses the two together).
    /// Returns, per hidden layer, the indices of the units recycled ([n], Int64).
    pub fn recycle_dormant(&self, cfg: &NetConfig, obs: &Tensor, threshold: f64, rng: &mut ChaCha8Rng) -> Vec<Tensor> {
        let init = cfg.fc_init();
        let hs = tch::no_grad(|| self.trunk.activations(obs));
        let mut out = Vec::with_capacity(hs.len());
        for (k, h) in hs.iter().enumerate() {
            let dormant = tch::no_grad(|| {
                let score = h.abs().mean_dim(Some([0i64].as_slice()), false, Kind::Float);
                let score = &score / score.mean(Kind::Float).clamp_min(1e-12);
                score.le(threshold).nonzero().squeeze_dim(1)
            });
            let n = dormant.size()[0];
            if n > 0 {
                let layer = &self.trunk.layers[k];
                // n fresh units drawn as `Trunk::new` draws a layer's.
                let fresh = hidden_layer(rng, &init, layer.w.size()[1], n, layer.w.device());
                let outgoing: Vec<&Linear> = match self.trunk.layers.get(k + 1) {
                    Some(next) => vec![next],
                    None => vec![&self.mean, &self.log_std],
                };
                tch::no_grad(|| {
                    let _ = layer.w.shallow_clone().index_copy_(0, &dormant, &fresh.w);
                    let _ = layer.b.shallow_clone().index_copy_(0, &dormant, &fresh.b);
                    for l in outgoing {
                        let _ = l.w.shallow_clone().index_fill_(1, &dormant, 0.0);
                    }
                });
            }
            out.push(dormant);
        }
        out
    }

    /// A detached copy: same values, no gradients (the learner's moving average of its actor).
    pub fn detached_copy(&self) -> Self {
        PolicyNet { trunk: self.trunk.detached_copy(), mean: self.mean.detached_copy(), log_std: self.log_std.detached_copy(), act_dim: self.act_dim }
    }

    pub fn named(&self, prefix: &str) -> Named {
        let mut out = Vec::new();
        self.trunk.named(prefix, &mut out);
        self.mean.named(&format!("{prefix}/mean"), &mut out);
        self.log_std.named(&format!("{prefix}/log_std"), &mut out);
        out
    }
}
