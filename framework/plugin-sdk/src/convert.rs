//! Conversions between sous's Rust types and the plain data that crosses the ABI.

use crate::{ArmPod, CommandPod, MAX_ARMS, TickInput};
use sous_api::nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3, Vector6};
use sous_api::{ArmCommand, ArmState, GripperCommand, Observation, Wrench};

fn pose_of(position: [f64; 3], orientation: [f64; 4]) -> Isometry3<f64> {
    let [x, y, z, w] = orientation;
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z)),
    )
}

fn pose_parts(pose: &Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    let p = pose.translation.vector;
    let q = pose.rotation.coords;
    ([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
}

/// The plain-data form of an arm's state.
pub fn fill_arm_pod(arm: &ArmState) -> ArmPod {
    let (position, orientation) = pose_parts(&arm.pose);
    let mut twist = [0.0; 6];
    twist.copy_from_slice(arm.twist.as_slice());
    let w = arm.wrench.to_vector();
    let mut wrench = [0.0; 6];
    wrench.copy_from_slice(w.as_slice());
    ArmPod {
        q: arm.q,
        dq: arm.dq,
        position,
        orientation,
        twist,
        wrench,
        wrench_t: arm.wrench_t,
        gripper_width: arm.gripper_width,
        contact: arm.contact.map(u8::from),
    }
}

/// Rebuilds an observation from the plain data of a call, reusing `out`'s allocations.
pub fn observation_from_input(input: &TickInput, out: &mut Observation) {
    out.t = input.t;
    let n = (input.arm_count as usize).min(MAX_ARMS);
    out.arms.resize_with(n, ArmState::default);
    for (arm, pod) in out.arms.iter_mut().zip(input.arms.iter()) {
        arm.q = pod.q;
        arm.dq = pod.dq;
        arm.pose = pose_of(pod.position, pod.orientation);
        arm.twist = Vector6::from_column_slice(&pod.twist);
        arm.wrench = Wrench {
            force: Vector3::new(pod.wrench[0], pod.wrench[1], pod.wrench[2]),
            torque: Vector3::new(pod.wrench[3], pod.wrench[4], pod.wrench[5]),
        };
        arm.wrench_t = pod.wrench_t;
        arm.gripper_width = pod.gripper_width;
        arm.contact = pod.contact.map(|c| c != 0);
    }
    out.audio.channels = input.audio_channels as usize;
    out.audio.first_frame = input.audio_first_frame;
    out.audio.samples.clear();
    if !input.audio.is_null() && input.audio_len > 0 {
        // SAFETY: the host guarantees `audio` points to `audio_len` initialised samples that stay
        // valid for the duration of this call, and we copy them out before returning.
        let samples = unsafe { std::slice::from_raw_parts(input.audio, input.audio_len) };
        out.audio.samples.extend_from_slice(samples);
    }
}

/// The plain-data form of a command.
pub fn command_to_pod(c: &ArmCommand) -> CommandPod {
    let (position, orientation) = pose_parts(&c.target);
    let f = c.feedforward.to_vector();
    let mut feedforward = [0.0; 6];
    feedforward.copy_from_slice(f.as_slice());
    CommandPod {
        position,
        orientation,
        stiffness: c.stiffness,
        damping_ratio: c.damping_ratio,
        feedforward,
        gripper_width: c.gripper.map(|g| g.width).unwrap_or(0.0),
        gripper_force: c.gripper.map(|g| g.force).unwrap_or(0.0),
        has_gripper: u8::from(c.gripper.is_some()),
    }
}

/// A command from its plain-data form.
pub fn command_from_pod(p: &CommandPod) -> ArmCommand {
    ArmCommand {
        target: pose_of(p.position, p.orientation),
        stiffness: p.stiffness,
        damping_ratio: p.damping_ratio,
        feedforward: Wrench {
            force: Vector3::new(p.feedforward[0], p.feedforward[1], p.feedforward[2]),
            torque: Vector3::new(p.feedforward[3], p.feedforward[4], p.feedforward[5]),
        },
        gripper: (p.has_gripper != 0).then_some(GripperCommand {
            width: p.gripper_width,
            force: p.gripper_force,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_survive_the_round_trip() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.4, -0.1, 0.2),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
        );
        let mut c = ArmCommand::hold(pose);
        c.gripper = Some(GripperCommand {
            width: 0.02,
            force: 8.0,
        });
        c.feedforward.force.z = -3.0;
        let back = command_from_pod(&command_to_pod(&c));
        assert!((back.target.translation.vector - c.target.translation.vector).norm() < 1e-12);
        assert!(back.target.rotation.angle_to(&c.target.rotation) < 1e-12);
        assert_eq!(back.stiffness, c.stiffness);
        assert_eq!(back.gripper, c.gripper);
        assert_eq!(back.feedforward, c.feedforward);
    }
}
