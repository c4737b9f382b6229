//! libtorch through tch works here: a tiny network trains on CPU and its loss falls.

use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

#[test]
fn a_tiny_network_learns_a_linear_map() {
    cog::device::set_torch_threads(1);
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = nn::seq()
        .add(nn::linear(vs.root() / "l1", 4, 32, Default::default()))
        .add_fn(|x| x.relu())
        .add(nn::linear(vs.root() / "l2", 32, 1, Default::default()));
    let mut opt = nn::Adam::default().build(&vs, 1e-2).unwrap();
    let x = Tensor::randn([256, 4], (Kind::Float, Device::Cpu));
    let w = Tensor::from_slice(&[1.0f32, -2.0, 0.5, 3.0]).view([4, 1]);
    let y = x.matmul(&w);
    let loss = |net: &dyn Module| (net.forward(&x) - &y).square().mean(Kind::Float);
    let first = loss(&net).double_value(&[]);
    for _ in 0..200 {
        let l = loss(&net);
        opt.backward_step(&l);
    }
    let last = loss(&net).double_value(&[]);
    assert!(last < 0.05 * first, "loss fell from {first} to {last}");
}

#[test]
fn the_configured_device_resolves() {
    use cog::device::DeviceChoice;
    assert_eq!(DeviceChoice::Cpu.resolve().unwrap(), Device::Cpu);
    let auto = DeviceChoice::Auto.resolve().unwrap();
    assert_eq!(auto == Device::Cpu, !tch::Cuda::is_available());
    assert_eq!(DeviceChoice::Cuda.resolve().is_ok(), tch::Cuda::is_available());
}
