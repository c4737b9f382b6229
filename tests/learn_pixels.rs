//! The paper's image network runs a CQL (and SAC, BC) step with the right shapes; the crop keeps
//! shape and moves content.

use cog::learn::nets::{crop_cpu, crop_indexed, random_crop, QNet, CONV_FEATURES};
use cog::learn::*;
use rand::SeedableRng;
use tch::{Device, Kind, Tensor};

#[test]
fn pixel_cql_step_and_shapes() {
    cog::device::set_torch_threads(1);
    let mut d = cog::learn::bench::random_data(true, 16, 3).unwrap();
    let mut cql = Cql::new(&CqlConfig { batch_size: 4, bc_warmstart_steps: 1, ..Default::default() }).unwrap();
    for _ in 0..2 {
        let s = cql.train_step(&mut d).unwrap();
        assert!(s.bellman.is_finite() && s.cql.is_finite() && s.policy_loss.is_finite(), "{s:?}");
    }
    let b = d.gather(&[0, 1, 2], Device::Cpu);
    assert_eq!(b.obs.size(), [3, 48, 48, 3]);
    assert_eq!(b.obs.kind(), Kind::Uint8);
    let a = cql.act_deterministic(&b.obs);
    assert_eq!(a.size(), [3, 8]);
    assert_eq!(cql.q_min(&b.obs, &a).size(), [3]);
    assert_eq!(cql.q1.features(&b.obs).size(), [3, CONV_FEATURES]);
    // Small uniform init of the last layers (±1e-4): initial Q values are tiny.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let q = QNet::new(&NetConfig::pixels(), 8, &mut rng, Device::Cpu);
    assert!(q.q(&b.obs, &a).abs().max().double_value(&[]) < 1e-3);

    let mut sac = Sac::new(&SacConfig { batch_size: 4, ..Default::default() }).unwrap();
    assert!(sac.train_step(&mut d).unwrap().bellman.is_finite());
    let mut bc = Bc::new(&BcConfig { batch_size: 4, ..Default::default() }).unwrap();
    assert!(bc.train_step(&mut d).unwrap().loss.is_finite());

    let dir = tempfile::tempdir().unwrap();
    let pf = dir.path().join("pix.policy");
    cql.save_policy(&pf).unwrap();
    let mut p = Policy::load(&pf).unwrap();
    let img: Vec<u8> = Vec::<u8>::try_from(&b.obs.get(0).contiguous().view([-1])).unwrap();
    let act = p.act(Obs::Pixels(&img), true).unwrap();
    let want = Vec::<f32>::try_from(&a.get(0)).unwrap();
    // Batch of 1 vs batch of 3: the conv kernels may round differently in the last bit.
    assert!(act.iter().zip(&want).all(|(x, y)| (x - y).abs() < 1e-6), "{act:?} vs {want:?}");
}

#[test]
fn random_crop_pads_with_zeros_and_shifts() {
    let img = Tensor::ones([2, 48, 48, 3], (Kind::Uint8, Device::Cpu)) * 200;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut saw_zero = false;
    for _ in 0..5 {
        let c = random_crop(&img, 4, &mut rng);
        assert_eq!(c.size(), [2, 48, 48, 3]);
        let zeros = c.eq(0).sum(Kind::Int64).int64_value(&[]);
        saw_zero |= zeros > 0;
        // Each crop keeps at least a 40×40 window of the image.
        assert!(c.eq(200).sum(Kind::Int64).int64_value(&[]) >= 2 * 40 * 40 * 3);
    }
    assert!(saw_zero, "offsets other than the centre expose the zero padding");
}

#[test]
fn host_crop_equals_indexed_crop() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let v: Vec<u8> = (0..3 * 48 * 48 * 3).map(|_| rand::Rng::gen(&mut rng)).collect();
    let img = Tensor::from_slice(&v).view([3, 48, 48, 3]);
    for (oy, ox) in [([0, 4, 8], [8, 4, 0]), ([1, 7, 3], [2, 5, 6])] {
        let a = crop_cpu(&img, 4, &oy, &ox);
        let b = crop_indexed(&img, 4, &oy, &ox);
        assert!(a.equal(&b), "offsets {oy:?} {ox:?}");
    }
    // Offset (4, 4) is the identity.
    assert!(crop_cpu(&img, 4, &[4, 4, 4], &[4, 4, 4]).equal(&img));
}
