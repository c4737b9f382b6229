//! The MuJoCo/OSMesa layer: loading, stepping, lookups by name, errors that name things, rendering.

use cog::mujoco::{Data, MjError, Model, ObjKind, RenderQuality, Renderer};
use std::collections::HashSet;
use std::sync::Arc;

const SCENE: &str = "mjcf/test_scene.xml";

fn scene() -> Arc<Model> {
    Arc::new(Model::from_xml_path(SCENE).expect("test scene loads"))
}

fn distinct_colours(img: &image::RgbImage) -> usize {
    img.pixels().map(|p| p.0).collect::<HashSet<_>>().len()
}

#[test]
fn loads_a_scene_with_named_elements() {
    let m = scene();
    assert_eq!(m.nq(), 14, "two free joints");
    assert_eq!(m.nv(), 12);
    let b = m.body("box").unwrap();
    assert_eq!(m.name(ObjKind::Body, b).as_deref(), Some("box"));
    assert!(m.camera("overview").is_ok());
    assert!((m.timestep() - 0.002).abs() < 1e-12);
    assert_eq!(cog::mujoco::version(), 222, "Debian's libmujoco-dev 2.2.2");
}

#[test]
fn stepping_changes_state() {
    let m = scene();
    let box_id = m.body("box").unwrap();
    let mut d = Data::new(m).unwrap();
    let z0 = d.xpos(box_id)[2];
    for _ in 0..100 {
        d.step().unwrap();
    }
    let z1 = d.xpos(box_id)[2];
    assert!(d.time() > 0.19);
    assert!(z1 < z0 - 0.05, "the box falls under gravity: z {z0} -> {z1}");
    d.reset();
    assert!((d.xpos(box_id)[2] - z0).abs() < 1e-12, "reset restores the initial pose");
}

#[test]
fn a_nan_state_is_an_error_not_a_silent_reset() {
    let m = scene();
    let mut d = Data::new(m).unwrap();
    d.qvel_mut()[0] = f64::NAN;
    let err = d.step().unwrap_err();
    assert!(matches!(err, MjError::Unstable { .. }), "{err}");
    assert!(err.to_string().contains(SCENE), "{err}");
}

#[test]
fn missing_names_are_errors_that_name_them() {
    let m = scene();
    let err = m.body("no_such_body").unwrap_err().to_string();
    assert!(err.contains("no_such_body") && err.contains("body") && err.contains(SCENE), "{err}");
    let err = m.site("gripper").unwrap_err().to_string();
    assert!(err.contains("site") && err.contains("gripper"), "{err}");
    assert!(m.numeric("workspace_low").is_err());
}

#[test]
fn bad_xml_and_missing_files_name_the_file() {
    let err = Model::from_xml_path("mjcf/does_not_exist.xml").unwrap_err().to_string();
    assert!(err.contains("mjcf/does_not_exist.xml") && err.contains("no such file"), "{err}");

    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.xml");
    std::fs::write(&bad, "<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody>").unwrap();
    let err = Model::from_xml_path(&bad).unwrap_err().to_string();
    assert!(err.contains("broken.xml"), "{err}");
    assert!(!err.contains('\n'), "one line: {err}");

    let err = Model::from_xml_str("<mujoco><worldbody><body><geom type='box' size='1'/></worldbody></mujoco>", "inline")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("inline:"), "{err}");
}

#[test]
fn models_load_from_strings_with_custom_numerics() {
    let xml = r#"<mujoco><custom><numeric name="limits" data="0.1 0.2 0.3"/></custom>
        <worldbody><geom type="plane" size="1 1 0.1"/></worldbody></mujoco>"#;
    let m = Model::from_xml_str(xml, "inline").unwrap();
    assert_eq!(m.numeric("limits").unwrap(), &[0.1, 0.2, 0.3]);
}

#[test]
fn rendered_frames_are_not_blank_and_follow_the_bodies() {
    let m = scene();
    let box_id = m.joint("box_free").unwrap();
    let adr = m.jnt_qposadr(box_id);
    let mut d = Data::new(m.clone()).unwrap();
    let mut r = Renderer::new(m, 48, 48, RenderQuality::Fast).unwrap();
    let a = r.render_camera(&mut d, "overview").unwrap();
    assert_eq!(a.dimensions(), (48, 48));
    assert!(distinct_colours(&a) > 30, "a lit, textured scene has many colours, got {}", distinct_colours(&a));
    let again = r.render_camera(&mut d, "overview").unwrap();
    assert_eq!(a, again, "rendering is deterministic");

    d.qpos_mut()[adr] += 0.2; // move the box 20 cm along x
    d.kinematics();
    let b = r.render_camera(&mut d, "overview").unwrap();
    let changed = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(changed > 20, "moving the box changes the image ({changed} pixels changed)");

    // The camera looks down at the floor with the dark background above the horizon: with rows
    // top-down (MuJoCo's are bottom-up) the top rows are the darker ones.
    let brightness = |rows: std::ops::Range<u32>| -> f64 {
        let mut sum = 0u64;
        for y in rows.clone() {
            for x in 0..48 {
                sum += a.get_pixel(x, y).0.iter().map(|&c| c as u64).sum::<u64>();
            }
        }
        sum as f64 / (rows.len() as f64 * 48.0)
    };
    assert!(brightness(0..4) + 50.0 < brightness(44..48), "top {} vs bottom {}", brightness(0..4), brightness(44..48));
}

#[test]
fn several_renderers_in_one_process_agree() {
    let m = scene();
    let mut d = Data::new(m.clone()).unwrap();
    for _ in 0..50 {
        d.step().unwrap();
    }
    let mut one = Renderer::new(m.clone(), 64, 64, RenderQuality::Fast).unwrap();
    let alone = one.render_camera(&mut d, "overview").unwrap();
    let mut two = Renderer::new(m.clone(), 64, 64, RenderQuality::Fast).unwrap();
    let mut big = Renderer::new(m.clone(), 200, 120, RenderQuality::Pretty).unwrap();
    let b = two.render_camera(&mut d, "overview").unwrap();
    let p = big.render_camera(&mut d, "overview").unwrap();
    let a = one.render_camera(&mut d, "overview").unwrap();
    assert_eq!(alone, a);
    assert_eq!(a, b, "two renderers give the same pixels");
    assert_eq!(p.dimensions(), (200, 120));
    assert!(distinct_colours(&p) > 100);
    // And from another thread.
    let m2 = m.clone();
    let mut d2 = Data::new(m2.clone()).unwrap();
    for _ in 0..50 {
        d2.step().unwrap();
    }
    let c = std::thread::spawn(move || {
        let mut r = Renderer::new(m2, 64, 64, RenderQuality::Fast).unwrap();
        r.render_camera(&mut d2, "overview").unwrap()
    })
    .join()
    .unwrap();
    assert_eq!(a, c, "a renderer on another thread agrees");
}

#[test]
fn a_renderer_refuses_data_of_another_model() {
    let m1 = scene();
    let m2 = scene();
    let mut d2 = Data::new(m2).unwrap();
    let mut r = Renderer::new(m1, 32, 32, RenderQuality::Fast).unwrap();
    assert!(r.render_camera(&mut d2, "overview").is_err());
}
