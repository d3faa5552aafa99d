use super::*;
use crate::arm::{ArmSample, Cycle, world_view};
use crate::stats::ArmStats;
use franka::{Model, RobotState};
use nalgebra::{DMatrix, DVector, Translation3, UnitQuaternion};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts the allocations of the current thread, so a test can prove that a piece of code makes
/// none while other tests run beside it.
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

#[allow(
    unsafe_code,
    reason = "a global allocator is an unsafe trait; it forwards to System"
)]
// SAFETY: every call is forwarded unchanged to the system allocator; counting touches only a
// const-initialised thread-local cell, which neither allocates nor unwinds.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller upholds `alloc`'s contract, which System's shares.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` above, i.e. from System, with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: as for `dealloc`, and the caller upholds `realloc`'s contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// The Panda's ready pose.
const READY: [f64; 7] = sous_franka_fake::READY_POSE;

/// A robot state at `q` moving with `dq`, its end effector 0.2 m below the flange (a knife).
fn state(q: [f64; 7], dq: [f64; 7], model: &Model) -> RobotState {
    let mut s = RobotState {
        q,
        dq,
        ..RobotState::default()
    };
    let f_t_ee =
        Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.2), UnitQuaternion::identity());
    s.F_T_EE = crate::arm::column_major(&f_t_ee);
    s.O_T_EE = model.pose(franka::Frame::EndEffector, &s);
    s
}

fn base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.55, -0.55, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
    )
}

fn loose_limits() -> LawLimits {
    LawLimits {
        effort: [1e6; 7],
        max_torque_rate: 1e9,
        max_tracking_error: 10.0,
        max_tracking_angle: 10.0,
        max_stiffness: [1e5, 1e4],
        max_push: [1e4, 1e4],
        max_force: 1e6,
        nullspace_stiffness: 0.0,
        rest: READY,
        max_setpoint_age_cycles: 1000,
    }
}

fn target_near(pose: &Isometry3<f64>, sequence: u64) -> Target {
    let offset = Isometry3::from_parts(
        Translation3::new(0.03, -0.02, -0.04),
        UnitQuaternion::from_euler_angles(0.05, -0.03, 0.08),
    );
    Target {
        pose: offset * pose,
        stiffness: [800.0, 600.0, 1500.0, 40.0, 50.0, 30.0],
        damping_ratio: 0.9,
        feedforward: [1.0, -2.0, -5.0, 0.1, 0.0, -0.2],
        sequence,
    }
}

#[test]
fn the_torques_realise_the_cartesian_impedance_law_for_scripted_states() {
    let model = Model::native_fer();
    let scripted = [
        (READY, [0.0; 7]),
        (
            [0.2, -0.5, 0.1, -2.0, 0.3, 1.8, 0.5],
            [0.1, -0.2, 0.05, 0.3, -0.1, 0.2, 0.4],
        ),
        (
            [-0.4, 0.1, -0.2, -1.5, -0.2, 1.2, 1.0],
            [-0.3, 0.1, 0.2, -0.1, 0.3, -0.2, 0.0],
        ),
    ];
    for (q, dq) in scripted {
        let s = state(q, dq, &model);
        let (input, twist) = world_view(&s, &model, &base());
        let target = target_near(&input.pose, 1);
        let mut law = ArmLaw::new(loose_limits());
        let (tau, flags) = law.torques(&input, &Setpoint::Track(target), 0.001);
        assert!(!flags.rate_clamped && !flags.effort_clamped && !flags.stretch_bounded);
        // Independently: the wrench these torques put on the tool, F = (J Jᵀ)⁻¹ J (τ − c), must be
        // K e − D ẋ + f_ff with D = 2ζ√K, axis by axis.
        let j = DMatrix::from_column_slice(6, 7, input.jacobian.as_slice());
        let c = DVector::from_column_slice(&input.coriolis);
        let t = DVector::from_column_slice(&tau);
        let jjt = &j * j.transpose();
        let f = jjt
            .lu()
            .solve(&(&j * (t - c)))
            .expect("a full-rank Jacobian");
        let e = sous_kinematics::pose_error(&input.pose, &target.pose);
        for i in 0..6 {
            let k = target.stiffness[i];
            let expected =
                k * e[i] - 2.0 * target.damping_ratio * k.sqrt() * twist[i] + target.feedforward[i];
            assert!(
                (f[i] - expected).abs() < 1e-6 * expected.abs().max(1.0),
                "axis {i} at q = {q:?}: the tool feels {} where the law asks {expected}",
                f[i]
            );
        }
    }
}

#[test]
fn the_torque_rate_never_exceeds_its_limit_whatever_the_targets_do() {
    let model = Model::native_fer();
    let s = state(READY, [0.0; 7], &model);
    let (input, _) = world_view(&s, &model, &base());
    let limits = LawLimits {
        max_torque_rate: 1000.0,
        effort: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
        ..loose_limits()
    };
    let mut law = ArmLaw::new(limits);
    let mut previous = [0.0; 7];
    let mut clamped = 0;
    // Targets that jump by tens of centimetres every few cycles, with 2 ms periods now and then.
    for k in 0..400u64 {
        let jump = ((k / 7) % 5) as f64 * 0.1 - 0.2;
        let mut target = target_near(&input.pose, k);
        target.pose.translation.vector.x += jump;
        target.stiffness = [3000.0; 6];
        let dt = if k % 50 == 0 { 0.002 } else { 0.001 };
        let (tau, flags) = law.torques(&input, &Setpoint::Track(target), dt);
        for i in 0..7 {
            assert!(
                (tau[i] - previous[i]).abs() <= 1000.0 * dt + 1e-9,
                "cycle {k}, joint {i}: {} Nm after {} Nm in {dt} s",
                tau[i],
                previous[i]
            );
            assert!(tau[i].abs() <= limits.effort[i] + 1e-12);
        }
        clamped += usize::from(flags.rate_clamped);
        previous = tau;
    }
    assert!(
        clamped > 0,
        "the targets must have asked for faster changes"
    );
}

#[test]
fn a_stalled_executor_or_an_excessive_force_makes_the_arm_hold_where_it_is() {
    let model = Model::native_fer();
    let s = state(READY, [0.0; 7], &model);
    let (mut input, _) = world_view(&s, &model, &base());
    let limits = LawLimits {
        max_setpoint_age_cycles: 20,
        max_force: 50.0,
        ..loose_limits()
    };
    let far = target_near(&input.pose, 7);
    // The same sequence number over and over: the executor stopped writing.
    let mut law = ArmLaw::new(limits);
    let mut last = LawFlags::default();
    for _ in 0..25 {
        last = law.torques(&input, &Setpoint::Track(far), 0.001).1;
    }
    assert!(last.stalled && law.latched().stalled);
    let (held, _) = law.torques(&input, &Setpoint::Track(far), 0.001);
    // Holding where it is, at rest: only the Coriolis torque (zero at rest) remains.
    assert!(held.iter().all(|t| t.abs() < 1e-9), "{held:?}");
    // A fresh law, tracking, then a force above the limit.
    let mut law = ArmLaw::new(limits);
    let (tracking, _) = law.torques(&input, &Setpoint::Track(far), 0.001);
    assert!(tracking.iter().any(|t| t.abs() > 0.1));
    input.external = [0.0, 0.0, 60.0, 0.0, 0.0, 0.0];
    let (held, flags) = law.torques(&input, &Setpoint::Track(target_near(&input.pose, 8)), 0.001);
    assert!(flags.overforce);
    assert!(held.iter().all(|t| t.abs() < 1e-9), "{held:?}");
}

#[test]
fn the_spring_stretch_is_bounded_by_the_tracking_error_limit() {
    let model = Model::native_fer();
    let s = state(READY, [0.0; 7], &model);
    let (input, _) = world_view(&s, &model, &base());
    let mut far = target_near(&input.pose, 1);
    far.pose.translation.vector.z -= 0.5;
    far.feedforward = [0.0; 6];
    let bounded = LawLimits {
        max_tracking_error: 0.06,
        ..loose_limits()
    };
    let (a, flags) = ArmLaw::new(bounded).torques(&input, &Setpoint::Track(far), 0.001);
    assert!(flags.stretch_bounded);
    let (b, _) = ArmLaw::new(loose_limits()).torques(&input, &Setpoint::Track(far), 0.001);
    let norm = |t: &[f64; 7]| t.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(norm(&a) < 0.3 * norm(&b), "{} vs {}", norm(&a), norm(&b));
}

#[test]
fn the_nullspace_posture_term_puts_no_force_on_the_tool() {
    let model = Model::native_fer();
    let q = [0.3, -0.4, 0.2, -2.0, 0.1, 1.6, 0.6];
    let s = state(q, [0.0; 7], &model);
    let (input, _) = world_view(&s, &model, &base());
    let hold = Target {
        pose: input.pose,
        stiffness: [0.0; 6],
        damping_ratio: 0.0,
        feedforward: [0.0; 6],
        sequence: 1,
    };
    let posture = impedance_torques(&input, &hold, 20.0, &READY);
    assert!(posture.norm() > 0.1, "q is away from the rest posture");
    let j = DMatrix::from_column_slice(6, 7, input.jacobian.as_slice());
    let t = DVector::from_column_slice(posture.as_slice());
    let f = (&j * j.transpose())
        .lu()
        .solve(&(&j * t))
        .expect("full rank");
    assert!(
        f.norm() < 1e-2 * posture.norm(),
        "{} N from {} Nm",
        f.norm(),
        posture.norm()
    );
}

#[test]
fn the_control_callback_never_allocates() {
    let model = Model::native_fer();
    let s = state(READY, [0.01; 7], &model);
    let base = base();
    let (setpoint_in, setpoint_out) = triple_buffer::triple_buffer(&Setpoint::HoldHere);
    let first = ArmSample::from_state(&s, &model, &base, 0.0);
    let (sample_in, mut sample_out) = triple_buffer::triple_buffer(&first);
    let shared = std::sync::Arc::new(crate::arm::ArmShared::new("knife"));
    let mut cycle = Cycle {
        law: ArmLaw::new(LawLimits {
            nullspace_stiffness: 10.0,
            max_torque_rate: 1000.0,
            ..loose_limits()
        }),
        setpoint: setpoint_out,
        sample: sample_in,
        model,
        shared,
        epoch: std::time::Instant::now(),
        base,
        last_call: None,
    };
    let mut setpoint_in = setpoint_in;
    let pose = first.pose;
    let before = allocations();
    for k in 0..2000u64 {
        if k % 3 == 0 {
            setpoint_in.write(Setpoint::Track(target_near(&pose, k)));
        }
        let torques = cycle.run(&s, 0.001);
        assert!(torques.tau_J.iter().all(|t| t.is_finite()));
    }
    let after = allocations();
    assert_eq!(after - before, 0, "the control callback allocated");
    assert!(sample_out.read().t > 0.0);
    assert_eq!(cycle.shared.stats.compute.count(), 2000);
    let _ = ArmStats::default();
}
