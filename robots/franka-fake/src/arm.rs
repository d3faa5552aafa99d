//! The rigid-body arm behind the wire: franka-rs's own model of the arm, integrated at a few
//! substeps per millisecond, with the environment's wrench acting at the end effector.
//!
//! Gravity is compensated as the robot does for its declared load, so under an external
//! controller the joints obey `M(q) q̈ = τ_cmd − c(q, q̇) − d·q̇ + Jᵀ F_env`, `J` the zero Jacobian
//! of the end-effector frame. Under the robot's own controllers the arm tracks the motion
//! generator's command exactly (the stiff internal impedance, idealised).

use nalgebra::{
    Matrix3, Matrix4, Matrix6, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3, Vector6,
};

use crate::config::FakeFci;
use crate::error::FakeError;

/// 7x7 matrices and 7-vectors of joint space.
type Matrix7 = SMatrix<f64, 7, 7>;
type Vector7 = SVector<f64, 7>;

/// Physics substeps per 1 ms cycle. The surface's default stiffness (3e4 N/m against a few kg of
/// effective end-effector mass) oscillates at about 20 Hz, far below what 4 kHz resolves.
pub(crate) const SUBSTEPS: usize = 4;

/// The cycle time of the FCI (s).
pub(crate) const CYCLE: f64 = 1e-3;

/// The reflected inertia of each joint's motor and gearbox (kg·m²), added to the rigid-body mass
/// matrix's diagonal. The robot's model leaves it out, but a geared arm has it; without it the
/// wrist's links alone (a few 0.001 kg·m²) would make any usable damping unstable at 1 kHz.
/// MuJoCo Menagerie's Panda model uses the same 0.1 on every joint.
pub(crate) const ARMATURE: f64 = 0.1;

/// Which arm a protocol version implies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ArmKind {
    /// The Franka Emika Robot (Panda), FCI v5.
    Fer,
    /// The Franka Research 3, FCI v10.
    Fr3,
}

impl ArmKind {
    pub(crate) fn of(version: FakeFci) -> ArmKind {
        match version {
            FakeFci::V5 => ArmKind::Fer,
            FakeFci::V10 => ArmKind::Fr3,
        }
    }
}

/// Joint position, velocity and torque limits of an arm.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JointLimits {
    pub lower: [f64; 7],
    pub upper: [f64; 7],
    /// Rated link-side torque (Nm); commands beyond it are saturated, as a motor would.
    pub effort: [f64; 7],
    /// Joint velocity (rad/s) above which the robot raises `joint_velocity_violation`.
    pub velocity: [f64; 7],
}

impl JointLimits {
    /// The `<limit>`s of franka-rs's FER and FR3 URDFs (`franka::model::FER_URDF`, `FR3_URDF`).
    pub(crate) fn of(kind: ArmKind) -> JointLimits {
        match kind {
            ArmKind::Fer => JointLimits {
                lower: franka::rate_limiting::fer::JOINT_POSITION_LIMITS.0,
                upper: franka::rate_limiting::fer::JOINT_POSITION_LIMITS.1,
                effort: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
                velocity: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
            },
            ArmKind::Fr3 => JointLimits {
                lower: [
                    -2.7501, -1.7918, -2.9065, -3.0481, -2.8101, 0.54092, -3.0196,
                ],
                upper: [2.7501, 1.7918, 2.9065, -0.1458, 2.8101, 4.5205, 3.0196],
                effort: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
                velocity: [2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26],
            },
        }
    }
}

/// The end-effector and load parameters the robot knows (Desk's end effector, `SetLoad`), in the
/// combined form franka-rs's model takes.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Payload {
    pub m_total: f64,
    pub f_x_ctotal: [f64; 3],
    pub i_total: [f64; 9],
}

/// The frames that place the end effector and the stiffness frame on the flange.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frames {
    pub f_t_ee: [f64; 16],
    pub ee_t_k: [f64; 16],
}

/// Where the end effector is and how fast it moves.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EePose {
    /// `O_T_EE`, column-major.
    pub o_t_ee: [f64; 16],
    /// The zero Jacobian of the end-effector frame, column-major 6x7.
    pub jacobian: [f64; 42],
}

impl EePose {
    pub(crate) fn position(&self) -> Vector3<f64> {
        Vector3::new(self.o_t_ee[12], self.o_t_ee[13], self.o_t_ee[14])
    }

    pub(crate) fn rotation(&self) -> UnitQuaternion<f64> {
        orientation_of(&self.o_t_ee)
    }

    /// The end effector's twist `J q̇` (linear, angular) in the base frame.
    pub(crate) fn twist(&self, dq: &[f64; 7]) -> Vector6<f64> {
        self.jacobian_matrix() * Vector7::from_column_slice(dq)
    }

    pub(crate) fn jacobian_matrix(&self) -> SMatrix<f64, 6, 7> {
        SMatrix::<f64, 6, 7>::from_column_slice(&self.jacobian)
    }

    /// `Jᵀ w`: the joint torques a wrench at the end effector causes.
    pub(crate) fn joint_torques(&self, wrench: &Vector6<f64>) -> [f64; 7] {
        let tau = self.jacobian_matrix().transpose() * wrench;
        std::array::from_fn(|i| tau[i])
    }
}

/// The 3x3 rotation block of a column-major 4x4 transform.
pub(crate) fn rotation_of(t: &[f64; 16]) -> Matrix3<f64> {
    Matrix3::new(t[0], t[4], t[8], t[1], t[5], t[9], t[2], t[6], t[10])
}

/// `a · b` of two column-major 4x4 transforms.
pub(crate) fn compose(a: &[f64; 16], b: &[f64; 16]) -> [f64; 16] {
    let product = Matrix4::from_column_slice(a) * Matrix4::from_column_slice(b);
    std::array::from_fn(|i| product[i])
}

/// The arm: its model and limits.
pub(crate) struct Arm {
    model: franka::Model,
    pub limits: JointLimits,
}

impl std::fmt::Debug for Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Arm")
            .field("limits", &self.limits)
            .finish_non_exhaustive()
    }
}

/// What the environment does to the end effector: a wrench (force N, torque Nm, base frame) given
/// the end effector's pose and twist.
pub(crate) trait Environment {
    fn wrench(&mut self, pose: &EePose, twist: &Vector6<f64>) -> Vector6<f64>;
}

impl Arm {
    pub(crate) fn new(kind: ArmKind) -> Result<Arm, FakeError> {
        let model = match kind {
            ArmKind::Fer => franka::Model::native_fer(),
            ArmKind::Fr3 => franka::Model::from_urdf(franka::model::FR3_URDF)
                .map_err(|e| FakeError::Model(e.to_string()))?,
        };
        Ok(Arm {
            model,
            limits: JointLimits::of(kind),
        })
    }

    /// Pose and zero Jacobian of the end-effector frame at `q`.
    pub(crate) fn ee(&self, q: &[f64; 7], frames: &Frames) -> EePose {
        EePose {
            o_t_ee: self.model.pose_q(
                franka::Frame::EndEffector,
                q,
                &frames.f_t_ee,
                &frames.ee_t_k,
            ),
            jacobian: self.model.zero_jacobian_q(
                franka::Frame::EndEffector,
                q,
                &frames.f_t_ee,
                &frames.ee_t_k,
            ),
        }
    }

    /// `O_T_K`, the stiffness frame in the base frame.
    pub(crate) fn stiffness_pose(&self, q: &[f64; 7], frames: &Frames) -> [f64; 16] {
        self.model
            .pose_q(franka::Frame::Stiffness, q, &frames.f_t_ee, &frames.ee_t_k)
    }

    /// One cycle of free dynamics under `tau` (link-side, gravity excluded) and the environment.
    ///
    /// Semi-implicit Euler over [`SUBSTEPS`]; the mass matrix and Coriolis vector are evaluated
    /// once per cycle, the environment at every substep (contact is the stiff part). Returns the
    /// wrench of the last substep.
    #[expect(
        clippy::too_many_arguments,
        reason = "the dynamics' inputs, each a separate physical quantity"
    )]
    pub(crate) fn step_dynamics(
        &self,
        q: &mut [f64; 7],
        dq: &mut [f64; 7],
        tau: &[f64; 7],
        friction: f64,
        payload: &Payload,
        frames: &Frames,
        env: &mut dyn Environment,
    ) -> Vector6<f64> {
        let mass = Matrix7::from_column_slice(&self.model.mass_q(
            q,
            &payload.i_total,
            payload.m_total,
            &payload.f_x_ctotal,
        )) + Matrix7::identity() * ARMATURE;
        let coriolis = self.model.coriolis_q(
            q,
            dq,
            &payload.i_total,
            payload.m_total,
            &payload.f_x_ctotal,
            &franka::model::DEFAULT_GRAVITY_EARTH,
        );
        let Some(cholesky) = mass.cholesky() else {
            // A mass matrix that is not positive definite cannot be integrated; the arm stays.
            *dq = [0.0; 7];
            return Vector6::zeros();
        };
        let h = CYCLE / SUBSTEPS as f64;
        let mut wrench = Vector6::zeros();
        for _ in 0..SUBSTEPS {
            let pose = self.ee(q, frames);
            wrench = env.wrench(&pose, &pose.twist(dq));
            let external = pose.joint_torques(&wrench);
            let force = Vector7::from_fn(|i, _| {
                tau[i].clamp(-self.limits.effort[i], self.limits.effort[i])
                    - coriolis[i]
                    - friction * dq[i]
                    + external[i]
            });
            let ddq = cholesky.solve(&force);
            for i in 0..7 {
                dq[i] += h * ddq[i];
                q[i] += h * dq[i];
            }
            self.clamp_to_limits(q, dq);
        }
        wrench
    }

    /// A joint that reaches its limit stops there (the mechanical end stop).
    pub(crate) fn clamp_to_limits(&self, q: &mut [f64; 7], dq: &mut [f64; 7]) {
        for i in 0..7 {
            if q[i] < self.limits.lower[i] {
                q[i] = self.limits.lower[i];
                dq[i] = dq[i].max(0.0);
            } else if q[i] > self.limits.upper[i] {
                q[i] = self.limits.upper[i];
                dq[i] = dq[i].min(0.0);
            }
        }
    }

    /// Joint steps that move the end effector by `twist_step` (m, rad in the base frame), by
    /// damped least squares: `Jᵀ (J Jᵀ + λ² I)⁻¹ x`.
    pub(crate) fn resolve(&self, pose: &EePose, twist_step: &Vector6<f64>) -> [f64; 7] {
        /// Damping of the least squares; keeps the step bounded near singularities.
        const LAMBDA: f64 = 1e-2;
        let j = pose.jacobian_matrix();
        let jjt: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * (LAMBDA * LAMBDA);
        match jjt.cholesky() {
            Some(c) => {
                let step = j.transpose() * c.solve(twist_step);
                std::array::from_fn(|i| step[i])
            }
            None => [0.0; 7],
        }
    }
}

/// The rotation vector (axis · angle, base frame) that turns `from` into `to`.
///
/// Through quaternions, whose angle comes from `atan2`: a client's rotation matrix is orthonormal
/// only to rounding, and the `acos` of a matrix trace a hair above 3 is NaN.
pub(crate) fn rotation_error(from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>) -> Vector3<f64> {
    (to * from.inverse()).scaled_axis()
}

/// The orientation of a column-major 4x4 transform whose rotation is orthonormal to rounding.
///
/// Shepperd's method, then normalised; nalgebra's iterative `from_matrix` stalls on rotations of
/// half a turn from its start, which a tool pointing down (the ready pose) is.
pub(crate) fn orientation_of(t: &[f64; 16]) -> UnitQuaternion<f64> {
    let rotation = Rotation3::from_matrix_unchecked(rotation_of(t));
    UnitQuaternion::new_normalize(UnitQuaternion::from_rotation_matrix(&rotation).into_inner())
}

/// A deterministic noise source: xorshift64* with Box-Muller normal samples.
#[derive(Debug, Clone)]
pub(crate) struct Noise {
    state: u64,
}

impl Noise {
    pub(crate) fn new(seed: u64) -> Noise {
        // xorshift has a fixed point at zero; mix the seed so that 0 and nearby seeds differ.
        let mixed = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
        Noise {
            state: if mixed == 0 { 1 } else { mixed },
        }
    }

    fn next_u64(&mut self) -> u64 {
        let mut x = self.state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.state = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// A standard normal sample.
    pub(crate) fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{IDENTITY, READY_POSE};

    struct FreeSpace;
    impl Environment for FreeSpace {
        fn wrench(&mut self, _: &EePose, _: &Vector6<f64>) -> Vector6<f64> {
            Vector6::zeros()
        }
    }

    const FRAMES: Frames = Frames {
        f_t_ee: IDENTITY,
        ee_t_k: IDENTITY,
    };

    #[test]
    fn zero_torque_at_rest_keeps_the_arm_still_and_a_torque_moves_its_joint() {
        let arm = Arm::new(ArmKind::Fer).unwrap();
        let (mut q, mut dq) = (READY_POSE, [0.0; 7]);
        for _ in 0..100 {
            arm.step_dynamics(
                &mut q,
                &mut dq,
                &[0.0; 7],
                1.0,
                &Payload::default(),
                &FRAMES,
                &mut FreeSpace,
            );
        }
        assert_eq!(q, READY_POSE);
        let mut tau = [0.0; 7];
        tau[0] = 2.0;
        for _ in 0..100 {
            arm.step_dynamics(
                &mut q,
                &mut dq,
                &tau,
                1.0,
                &Payload::default(),
                &FRAMES,
                &mut FreeSpace,
            );
        }
        assert!(q[0] - READY_POSE[0] > 1e-3, "joint 1 moved by {}", q[0]);
        assert!(dq[0] > 0.0);
    }

    #[test]
    fn the_end_stop_holds_a_joint_at_its_limit() {
        let arm = Arm::new(ArmKind::Fer).unwrap();
        let mut q = READY_POSE;
        q[0] = arm.limits.upper[0] + 0.1;
        let mut dq = [0.0; 7];
        dq[0] = 1.0;
        arm.clamp_to_limits(&mut q, &mut dq);
        assert_eq!(q[0], arm.limits.upper[0]);
        assert_eq!(dq[0], 0.0);
    }

    #[test]
    fn resolved_steps_move_the_end_effector_where_asked() {
        let arm = Arm::new(ArmKind::Fer).unwrap();
        let pose = arm.ee(&READY_POSE, &FRAMES);
        let step = Vector6::new(0.0, 0.0, -1e-3, 0.0, 0.0, 0.0);
        let dq = arm.resolve(&pose, &step);
        let q: [f64; 7] = std::array::from_fn(|i| READY_POSE[i] + dq[i]);
        let moved = arm.ee(&q, &FRAMES).position() - pose.position();
        assert!((moved - step.fixed_rows::<3>(0)).norm() < 1e-5, "{moved}");
    }

    #[test]
    fn the_rotation_error_of_a_rounded_rotation_is_finite() {
        // A rotation a client computed, orthonormal only to rounding: the matrix route's acos is
        // NaN for it.
        let mut t = READY_POSE_EE;
        t[0] += 2e-16;
        t[5] -= 3e-16;
        let (a, b) = (orientation_of(&READY_POSE_EE), orientation_of(&t));
        let error = rotation_error(&a, &b);
        assert!(
            error.iter().all(|v| v.is_finite()) && error.norm() < 1e-12,
            "{error}"
        );
        let quarter = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.25);
        let turned = rotation_error(&a, &(quarter * a));
        assert!(
            (turned - Vector3::new(0.0, 0.0, 0.25)).norm() < 1e-12,
            "{turned}"
        );
    }

    /// An end-effector pose pointing down, as in the ready pose, column-major.
    const READY_POSE_EE: [f64; 16] = {
        use std::f64::consts::FRAC_1_SQRT_2 as H;
        [
            H, -H, 0.0, 0.0, -H, -H, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.3, 0.0, 0.48, 1.0,
        ]
    };

    #[test]
    fn the_noise_is_deterministic_and_about_unit_variance() {
        let (mut a, mut b) = (Noise::new(3), Noise::new(3));
        let samples: Vec<f64> = (0..20_000).map(|_| a.normal()).collect();
        assert!(samples.iter().all(|&x| x == b.normal()));
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / samples.len() as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
        assert_ne!(Noise::new(4).normal(), Noise::new(3).normal());
    }
}
