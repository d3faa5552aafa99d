//! The control callback's compute per cycle, both arms: the Cartesian impedance law, the nullspace
//! term, the per-cycle envelope, the robot model's Jacobian and Coriolis, the triple buffers and the
//! timing histograms — everything the 1 kHz callback does except the network.
//!
//! Run: `cargo bench -p sous-franka --bench callback`. libfranka leaves the user about 300 µs of the
//! 1 ms cycle; a run on the fake robot also records the callback's compute time per arm in its
//! summary (`knife.callback_us_p99_9`).

use criterion::{Criterion, criterion_group, criterion_main};
use franka::{Model, RobotState};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use sous_franka::arm::{ArmSample, ArmShared, Cycle, column_major};
use sous_franka::law::{ArmLaw, LawLimits, Setpoint, Target};
use std::hint::black_box;
use std::sync::Arc;

fn arm(name: &str, base: Isometry3<f64>) -> (Cycle, triple_buffer::Input<Setpoint>, RobotState) {
    let model = Model::native_fer();
    let mut state = RobotState {
        q: [0.1, -0.6, 0.05, -2.2, 0.1, 1.7, 0.7],
        dq: [0.02, -0.01, 0.03, 0.01, -0.02, 0.04, 0.05],
        ..RobotState::default()
    };
    state.F_T_EE = column_major(&Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.2),
        UnitQuaternion::identity(),
    ));
    state.O_T_EE = model.pose(franka::Frame::EndEffector, &state);
    let first = ArmSample::from_state(&state, &model, &base, 0.0);
    let (mut input, output) = triple_buffer::triple_buffer(&Setpoint::HoldHere);
    let (sample, _) = triple_buffer::triple_buffer(&first);
    let mut target = first.pose;
    target.translation.vector.z -= 0.01;
    input.write(Setpoint::Track(Target {
        pose: target,
        stiffness: [800.0, 800.0, 800.0, 50.0, 50.0, 50.0],
        damping_ratio: 1.0,
        feedforward: [0.0, 0.0, -5.0, 0.0, 0.0, 0.0],
        sequence: 1,
    }));
    let limits = LawLimits {
        effort: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
        max_torque_rate: 1000.0,
        max_tracking_error: 0.06,
        max_tracking_angle: 0.3,
        max_stiffness: [3000.0, 300.0],
        max_push: [30.0, 5.0],
        max_force: 50.0,
        nullspace_stiffness: 10.0,
        rest: sous_franka_fake::READY_POSE,
        // The bench writes one setpoint: the stall guard must not trip.
        max_setpoint_age_cycles: u32::MAX,
    };
    let cycle = Cycle {
        law: ArmLaw::new(limits),
        setpoint: output,
        sample,
        model,
        shared: Arc::new(ArmShared::new(name)),
        epoch: std::time::Instant::now(),
        base,
        last_call: None,
    };
    (cycle, input, state)
}

fn callback(c: &mut Criterion) {
    let knife_base = Isometry3::from_parts(
        Translation3::new(0.55, -0.55, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
    );
    let tong_base = Isometry3::from_parts(
        Translation3::new(0.45, 0.55, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, -std::f64::consts::FRAC_PI_2),
    );
    let (mut knife, _k, knife_state) = arm("knife", knife_base);
    let (mut tong, _t, tong_state) = arm("tong", tong_base);
    c.bench_function("callback_both_arms", |b| {
        b.iter(|| {
            black_box(knife.run(black_box(&knife_state), 0.001));
            black_box(tong.run(black_box(&tong_state), 0.001));
        })
    });
}

criterion_group!(benches, callback);
criterion_main!(benches);
