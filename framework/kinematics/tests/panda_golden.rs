//! The Panda URDF of the repository against the published DH golden values, plus Jacobian and IK checks.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::Deserialize;
use sous_kinematics::{Chain, IkOptions, KinError, RobotModel};
use std::path::PathBuf;

#[derive(Deserialize)]
struct Golden {
    configs: Vec<Config>,
}

#[derive(Deserialize)]
struct Config {
    name: String,
    q: Vec<f64>,
    flange_position: [f64; 3],
    flange_rotation: [[f64; 3]; 3],
    flange_position_full: [f64; 3],
    flange_rotation_full: [[f64; 3]; 3],
    hand_tcp_position_full: [f64; 3],
}

fn urdf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/panda.urdf")
}

fn golden() -> Golden {
    let text = include_str!("fixtures/fk_golden.json");
    serde_json::from_str(text).expect("fixture parses")
}

fn chain(tip: &str) -> Result<Chain, KinError> {
    RobotModel::from_urdf_file(urdf_path())?.chain("panda_link0", tip)
}

#[test]
fn flange_matches_golden_values() -> Result<(), KinError> {
    let flange = chain("panda_link8")?;
    assert_eq!(flange.dof(), 7);
    let mut worst: f64 = 0.0;
    for c in golden().configs {
        let t = flange.fk(&c.q)?;
        let p = t.translation.vector;
        let r = t.rotation.to_rotation_matrix();
        for i in 0..3 {
            let d6 = (p[i] - c.flange_position[i]).abs();
            let dfull = (p[i] - c.flange_position_full[i]).abs();
            assert!(
                d6 <= 1e-6,
                "{}: position[{i}] off the 6-decimal value by {d6}",
                c.name
            );
            assert!(
                dfull <= 1e-7,
                "{}: position[{i}] off the full value by {dfull}",
                c.name
            );
            worst = worst.max(dfull);
            for j in 0..3 {
                let e6 = (r[(i, j)] - c.flange_rotation[i][j]).abs();
                let efull = (r[(i, j)] - c.flange_rotation_full[i][j]).abs();
                assert!(e6 <= 1e-6, "{}: R[{i}][{j}] off by {e6}", c.name);
                assert!(
                    efull <= 1e-7,
                    "{}: R[{i}][{j}] off the full value by {efull}",
                    c.name
                );
            }
        }
    }
    eprintln!("largest flange position error vs the full DH values: {worst:e} m");
    Ok(())
}

#[test]
fn hand_tcp_matches_golden_values() -> Result<(), KinError> {
    let tcp = chain("panda_hand_tcp")?;
    for c in golden().configs {
        let p = tcp.fk(&c.q)?.translation.vector;
        for i in 0..3 {
            assert!(
                (p[i] - c.hand_tcp_position_full[i]).abs() <= 1e-7,
                "{}",
                c.name
            );
        }
    }
    Ok(())
}

#[test]
fn jacobian_matches_finite_differences() -> Result<(), KinError> {
    let tcp = chain("panda_hand_tcp")?;
    let q = [0.3, -0.5, 0.2, -2.0, 0.4, 1.8, -0.6];
    let (pose, jac) = tcp.fk_jacobian(&q)?;
    let h = 1e-7;
    for i in 0..7 {
        let mut qp = q;
        qp[i] += h;
        let pp = tcp.fk(&qp)?;
        let e = sous_kinematics::pose_error(&pose, &pp) / h;
        for r in 0..6 {
            assert!(
                (jac[(r, i)] - e[r]).abs() < 1e-5,
                "J[{r}][{i}] = {} vs {}",
                jac[(r, i)],
                e[r]
            );
        }
    }
    Ok(())
}

#[test]
fn ik_reaches_a_reachable_pose_within_limits() -> Result<(), KinError> {
    let tcp = chain("panda_hand_tcp")?;
    let target_q = [0.3, -0.5, 0.2, -2.0, 0.4, 1.8, -0.6];
    let target = tcp.fk(&target_q)?;
    let home = [
        0.0,
        -std::f64::consts::FRAC_PI_4,
        0.0,
        -3.0 * std::f64::consts::FRAC_PI_4,
        0.0,
        std::f64::consts::FRAC_PI_2,
        std::f64::consts::FRAC_PI_4,
    ];
    let sol = tcp.ik(&target, &home, &IkOptions::default())?;
    assert!(sol.converged, "{sol:?}");
    for (q, l) in sol.q.iter().zip(tcp.limits()) {
        assert!(*q >= l.lower && *q <= l.upper);
    }
    Ok(())
}

#[test]
fn ik_of_an_unreachable_pose_stays_within_limits() -> Result<(), KinError> {
    let tcp = chain("panda_hand_tcp")?;
    let far = Isometry3::from_parts(Translation3::new(2.0, 0.0, 0.5), UnitQuaternion::identity());
    let sol = tcp.ik(
        &far,
        &[0.0, -0.7, 0.0, -2.3, 0.0, 1.57, 0.78],
        &IkOptions::default(),
    )?;
    assert!(!sol.converged);
    for (q, l) in sol.q.iter().zip(tcp.limits()) {
        assert!(*q >= l.lower - 1e-12 && *q <= l.upper + 1e-12);
    }
    Ok(())
}

#[test]
fn wrong_length_is_an_error() -> Result<(), KinError> {
    let flange = chain("panda_link8")?;
    assert!(matches!(
        flange.fk(&[0.0; 6]),
        Err(KinError::DofMismatch {
            expected: 7,
            got: 6
        })
    ));
    Ok(())
}
