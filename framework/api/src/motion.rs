//! What the executor sends to an arm each cycle: a Cartesian impedance target.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// A force (N) and torque (Nm) on the tool, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3<f64>,
    /// Torque (Nm).
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// No force and no torque.
    pub fn zeros() -> Self {
        Wrench {
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        }
    }

    /// The six components (fx, fy, fz, tx, ty, tz).
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.force.x,
            self.force.y,
            self.force.z,
            self.torque.x,
            self.torque.y,
            self.torque.z,
        )
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.force
            .iter()
            .chain(self.torque.iter())
            .all(|v| v.is_finite())
    }
}

/// Default translational stiffness (N/m), frankapy's default.
pub const DEFAULT_TRANSLATIONAL_STIFFNESS: f64 = 600.0;
/// Default rotational stiffness (Nm/rad), frankapy's default.
pub const DEFAULT_ROTATIONAL_STIFFNESS: f64 = 50.0;

/// A command to the tong or gripper of an arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripperCommand {
    /// Target opening (m).
    pub width: f64,
    /// Largest squeezing force (N) once the jaws touch.
    pub force: f64,
}

/// One arm's command for one cycle: a Cartesian impedance target.
///
/// The backend realises `tau = Jᵀ(-K e - D ẋ + f_ff)`, with `e` the pose error to `target`,
/// `K = diag(stiffness)` and `D = 2 ζ sqrt(K)` (unit mass). A command whose target is the measured pose
/// and whose feed-forward wrench is zero holds the arm still.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmCommand {
    /// Target tool pose in the world frame.
    pub target: Isometry3<f64>,
    /// Stiffness per axis: x, y, z (N/m), rx, ry, rz (Nm/rad).
    pub stiffness: [f64; 6],
    /// Damping ratio ζ (1 = critical).
    pub damping_ratio: f64,
    /// Feed-forward wrench added to the impedance law (world frame), e.g. to press down.
    pub feedforward: Wrench,
    /// Tong or gripper command, if any.
    pub gripper: Option<GripperCommand>,
}

impl ArmCommand {
    /// Hold the tool at `pose` with the default stiffness and no feed-forward force.
    pub fn hold(pose: Isometry3<f64>) -> Self {
        let t = DEFAULT_TRANSLATIONAL_STIFFNESS;
        let r = DEFAULT_ROTATIONAL_STIFFNESS;
        ArmCommand {
            target: pose,
            stiffness: [t, t, t, r, r, r],
            damping_ratio: 1.0,
            feedforward: Wrench::zeros(),
            gripper: None,
        }
    }

    /// The same command moved to another target pose.
    pub fn with_target(mut self, target: Isometry3<f64>) -> Self {
        self.target = target;
        self
    }

    /// Whether every number in the command is finite and every stiffness non-negative.
    pub fn is_valid(&self) -> bool {
        let pose_ok = self.target.translation.vector.iter().all(|v| v.is_finite())
            && self.target.rotation.coords.iter().all(|v| v.is_finite());
        let gripper_ok = self
            .gripper
            .is_none_or(|g| g.width.is_finite() && g.force.is_finite() && g.force >= 0.0);
        pose_ok
            && self.stiffness.iter().all(|k| k.is_finite() && *k >= 0.0)
            && self.damping_ratio.is_finite()
            && self.damping_ratio >= 0.0
            && self.feedforward.is_finite()
            && gripper_ok
    }
}

/// A rigid pose: position (m) and roll, pitch, yaw (rad, URDF convention `Rz·Ry·Rx`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Position (m).
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl Pose {
    /// As an isometry.
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.xyz[0], self.xyz[1], self.xyz[2]),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2]),
        )
    }

    /// Checks a pose a setup file states: each coordinate finite and within `max_position` (m) of
    /// zero, each angle within a turn (±2π rad); the message names `field` and the component.
    pub fn check(&self, field: &str, max_position: f64) -> Result<(), String> {
        for (i, x) in self.xyz.iter().enumerate() {
            crate::input::check_range(
                &format!("{field}.xyz[{i}]"),
                *x,
                -max_position,
                max_position,
                "m",
            )?;
        }
        let turn = std::f64::consts::TAU;
        for (i, a) in self.rpy.iter().enumerate() {
            crate::input::check_range(&format!("{field}.rpy[{i}]"), *a, -turn, turn, "rad")?;
        }
        Ok(())
    }
}
