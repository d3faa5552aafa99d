//! One Panda arm under Cartesian impedance control.
//!
//! The tool obeys `M ẍ = K (x_d − x) − D ẋ + f_ff + F_contact` per Cartesian axis (world frame), with
//! `D = 2ζ√K` as [`sous_api::ArmCommand`] specifies and `M` the arm's effective Cartesian mass. The
//! translational part is integrated in sub-steps so that a stiff board contact stays stable; stiffness
//! is explicit, damping (impedance and contact) implicit, which keeps the scheme stable for any ζ.
//! The resulting tool twist is turned into joint velocities by damped least squares on the URDF
//! Jacobian, clamped to the URDF velocity limits and integrated within the URDF position limits: the
//! tool pose observed is always forward kinematics of the joints, so an arm at a limit or out of reach
//! stops where its joints do.

use nalgebra::{Isometry3, Vector3, Vector6};
use sous_api::{ARM_JOINTS, ArmCommand};
use sous_kinematics::{Chain, JointLimits, dls_step_into};

/// What the environment contributes to one sub-step of the tool's translation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForce {
    /// Explicit force on the tool (N, world).
    pub force: Vector3<f64>,
    /// Damping coefficient per world axis (N·s/m), integrated implicitly (contact damping, friction).
    pub damping: Vector3<f64>,
}

/// The state of one simulated arm.
#[derive(Debug, Clone)]
pub struct ArmSim {
    /// Chain from the URDF base link to the tool frame.
    pub chain: Chain,
    /// Base pose in the world.
    pub base: Isometry3<f64>,
    /// Joint positions.
    pub q: [f64; ARM_JOINTS],
    /// Joint velocities.
    pub dq: [f64; ARM_JOINTS],
    /// Tool pose (world).
    pub pose: Isometry3<f64>,
    /// Tool twist (world): linear, angular.
    pub twist: Vector6<f64>,
    /// Linear acceleration of the tool over the last period (world).
    pub accel: Vector3<f64>,
    /// Effective translational mass (kg).
    pub mass: f64,
    /// Effective rotational inertia (kg·m²).
    pub inertia: f64,
    /// Limits from the URDF.
    pub limits: Vec<JointLimits>,
    /// Tong or gripper opening (m).
    pub gripper_width: f64,
    /// Whether a joint sat at a position limit during the last period.
    pub at_limit: bool,
    jac_world: nalgebra::Matrix6xX<f64>,
}

impl ArmSim {
    /// An arm at joint positions `q0`.
    pub fn new(
        chain: Chain,
        base: Isometry3<f64>,
        q0: [f64; ARM_JOINTS],
        mass: f64,
        inertia: f64,
        gripper_width: f64,
    ) -> Result<ArmSim, sous_kinematics::KinError> {
        let limits = chain.limits();
        let (pose, jac) = chain.fk_jacobian(&q0)?;
        let mut arm = ArmSim {
            chain,
            base,
            q: q0,
            dq: [0.0; ARM_JOINTS],
            pose: base * pose,
            twist: Vector6::zeros(),
            accel: Vector3::zeros(),
            mass,
            inertia,
            limits,
            gripper_width,
            at_limit: false,
            jac_world: jac,
        };
        arm.rotate_jacobian();
        Ok(arm)
    }

    fn rotate_jacobian(&mut self) {
        let r = self.base.rotation.to_rotation_matrix();
        for mut c in self.jac_world.column_iter_mut() {
            let lin = r * Vector3::new(c[0], c[1], c[2]);
            let ang = r * Vector3::new(c[3], c[4], c[5]);
            c.copy_from(&Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z));
        }
    }

    /// Advances one control period `dt` with `substeps` sub-steps. `contact(p, v)` gives the contact force
    /// on the tool at tool position `p` moving at `v`; it may update the environment (a crack advancing).
    pub fn step(
        &mut self,
        cmd: &ArmCommand,
        dt: f64,
        substeps: usize,
        contact_torque: Vector3<f64>,
        mut contact: impl FnMut(Vector3<f64>, Vector3<f64>, f64) -> ContactForce,
    ) {
        let k = &cmd.stiffness;
        let zeta = cmd.damping_ratio;
        // Rotation: one implicit-damping step per period (rotational modes are slow).
        let rot_err = (cmd.target.rotation * self.pose.rotation.inverse()).scaled_axis();
        let w0 = Vector3::new(self.twist[3], self.twist[4], self.twist[5]);
        let mut w = Vector3::zeros();
        for i in 0..3 {
            let kr = k[3 + i];
            let dr = 2.0 * zeta * kr.sqrt();
            let f = kr * rot_err[i] + cmd.feedforward.torque[i] + contact_torque[i];
            w[i] = (self.inertia * w0[i] + dt * f) / (self.inertia + dt * dr);
        }
        // Translation: sub-steps with explicit stiffness and implicit damping.
        let h = dt / substeps as f64;
        let x0 = self.pose.translation.vector;
        let xt = cmd.target.translation.vector;
        let v_start = Vector3::new(self.twist[0], self.twist[1], self.twist[2]);
        let mut v = v_start;
        let mut s = Vector3::zeros();
        // The damping of the commanded stiffness is the same in every sub-step.
        let d: [f64; 3] = std::array::from_fn(|i| 2.0 * zeta * k[i].sqrt());
        for _ in 0..substeps {
            let x = x0 + s;
            let c = contact(x, v, h);
            for i in 0..3 {
                let f = k[i] * (xt[i] - x[i]) + cmd.feedforward.force[i] + c.force[i];
                v[i] = (self.mass * v[i] + h * f) / (self.mass + h * (d[i] + c.damping[i]));
            }
            s += v * h;
        }
        let desired = Vector6::new(s.x / dt, s.y / dt, s.z / dt, w.x, w.y, w.z);
        let mut dq = [0.0; ARM_JOINTS];
        dls_step_into(&self.jac_world, &desired, 0.01, &mut dq);
        // Joint speed limits: scale the whole step so that no joint exceeds its limit.
        let mut scale: f64 = 1.0;
        for (i, l) in self.limits.iter().enumerate() {
            let a = dq[i].abs();
            if a > l.velocity {
                scale = scale.min(l.velocity / a);
            }
        }
        for d in &mut dq {
            *d *= scale;
        }
        self.at_limit = false;
        #[allow(
            clippy::needless_range_loop,
            reason = "q, dq and the limits are indexed together"
        )]
        for i in 0..ARM_JOINTS {
            let l = self.limits[i];
            let q = self.q[i] + dq[i] * dt;
            let qc = l.clamp(q);
            if qc != q {
                self.at_limit = true;
                dq[i] = (qc - self.q[i]) / dt;
            }
            self.q[i] = qc;
            self.dq[i] = dq[i];
        }
        match self.chain.fk_jacobian_into(&self.q, &mut self.jac_world) {
            Ok(pose) => {
                self.pose = self.base * pose;
                self.rotate_jacobian();
            }
            // The chain was checked at construction and q stays finite and of the right length.
            Err(_) => self.dq = [0.0; ARM_JOINTS],
        }
        let mut twist = Vector6::zeros();
        for (c, d) in self.jac_world.column_iter().zip(&self.dq) {
            twist += c * *d;
        }
        let new_v = Vector3::new(twist[0], twist[1], twist[2]);
        self.accel = (new_v - v_start) / dt;
        // An arm at rest decays towards zero speed; keep that from going subnormal (slow).
        twist.apply(|v| {
            if v.abs() < 1e-30 {
                *v = 0.0;
            }
        });
        self.twist = Vector6::new(twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]);
    }

    /// The tool Jacobian in the world frame, for a seven-joint arm.
    pub fn jacobian(&self) -> Option<sous_api::Jacobian> {
        (self.jac_world.ncols() == ARM_JOINTS)
            .then(|| sous_api::Jacobian::from_column_slice(self.jac_world.as_slice()))
    }

    /// Summed absolute joint speed (rad/s), which drives the motor noise.
    pub fn joint_speed(&self) -> f64 {
        self.dq.iter().map(|d| d.abs()).sum()
    }
}
