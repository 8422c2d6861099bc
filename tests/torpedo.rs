//! The torpedo plant (REMUS 100) against independent references.

use shoal::core::{Quat, Vec3, YawMode};
use shoal::plant::{Environment, RigidPlant, VehicleSetup};

use crate::util::root;

fn remus() -> shoal::scenario::VehicleModel {
    shoal::scenario::load_model(&root().join("models/remus100.toml")).expect("remus100 model")
}

fn plant_of(position: Vec3, attitude: Quat) -> RigidPlant {
    let m = remus();
    let setup = VehicleSetup {
        hull: m.hull.clone(),
        model: m.rigid.clone(),
        anchored: false,
        position,
        attitude,
        yaw_mode: YawMode::Hold,
    };
    RigidPlant::new(std::slice::from_ref(&setup), &[], Environment::default(), 1.0 / 200.0).expect("plant")
}

#[test]
fn explore() {
    let mut p = plant_of(Vec3::zeros(), Quat::identity());
    p.hold_actuators(0, Some((1525.0, vec![0.0; 4])));
    for k in 0..(60 * 200) {
        p.step(&[Vec3::zeros()]);
        if k % 1000 == 0 {
            let s = p.state(0);
            let (r, pi, y) = s.attitude.euler_angles();
            eprintln!("t={:.0} pos={:.2?} v={:.3?} rpy=({:.2},{:.2},{:.2})", k as f64 / 200.0, s.position.as_slice(), s.velocity.as_slice(), r.to_degrees(), pi.to_degrees(), y.to_degrees());
        }
    }
    let d: f64 = std::env::var("DELTA").ok().and_then(|v| v.parse().ok()).unwrap_or(15.0f64).to_radians();
    p.hold_actuators(0, Some((1525.0, vec![d, d, 0.0, 0.0])));
    for k in 0..(120 * 200) {
        p.step(&[Vec3::zeros()]);
        if k % 200 == 0 && k < 2000 {
            let s = p.state(0);
            let (_, _, y) = s.attitude.euler_angles();
            let vb = s.attitude.inverse_transform_vector(&s.velocity);
            eprintln!("  t={:.1} yaw {:.2} v_body {:.3?}", k as f64 / 200.0, y.to_degrees(), vb.as_slice());
        }
        if k % 2000 == 0 {
            let s = p.state(0);
            let (r, pi, y) = s.attitude.euler_angles();
            eprintln!("T t={:.0} pos={:.2?} v={:.3} rpy=({:.2},{:.2},{:.2})", k as f64 / 200.0, s.position.as_slice(), s.velocity.norm(), r.to_degrees(), pi.to_degrees(), y.to_degrees());
        }
    }
    // guidance
    let mut p = plant_of(Vec3::zeros(), Quat::identity());
    for k in 0..(120 * 200) {
        let c = if k < 60*200 { Vec3::new(1.5, 0.0, 0.0) } else { Vec3::new(0.0, 1.5, -0.2) };
        p.step(&[c]);
        if k % 1000 == 0 {
            let s = p.state(0);
            let (r, pi, y) = s.attitude.euler_angles();
            let a = p.torpedo_actuators(0).unwrap();
            eprintln!("G t={:.0} pos={:.2?} v={:.3?} rpy=({:.2},{:.2},{:.2}) rpm {:.0} d {:.2?}", k as f64 / 200.0, s.position.as_slice(), s.velocity.as_slice(), r.to_degrees(), pi.to_degrees(), y.to_degrees(), a.rpm, a.deltas.iter().map(|d| d.to_degrees()).collect::<Vec<_>>());
        }
    }
    eprintln!("{:?}", p.shortfall(0));
}
