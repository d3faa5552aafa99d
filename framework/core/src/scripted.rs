//! A small scripted backend for the framework's own tests and for trying trees without a simulator.
//!
//! Each tool follows its commanded target through a first-order lag and stops at axis-aligned walls,
//! which push back with a spring force, so "move until contact" and force thresholds have something to
//! find. Faults can be scripted: an observe error, a NaN wrench, a stalled wrench stream.

use sous_api::nalgebra::{Isometry3, Translation3, Vector3, Vector6};
use sous_api::{
    ArmCommand, ArmInfo, ArmState, Backend, BackendError, BackendInfo, Capabilities, ClockKind,
    Observation, Wrench,
};

/// An axis-aligned wall: the tool of `arm` may not go past `position` along `axis` in direction `sign`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// The arm it stops.
    pub arm: usize,
    /// 0, 1 or 2 (x, y, z).
    pub axis: usize,
    /// Where the wall is (m, world frame).
    pub position: f64,
    /// +1 if the wall stops motion toward +axis, -1 toward -axis.
    pub sign: f64,
    /// Its stiffness (N/m).
    pub stiffness: f64,
}

/// A fault to inject at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScriptedFault {
    /// `observe` fails from this time on.
    ObserveError(f64),
    /// The wrench of arm 0 is NaN from this time on.
    NanWrench(f64),
    /// The wrench stream stops updating from this time on.
    WrenchStall(f64),
}

/// The scripted backend.
#[derive(Debug, Clone)]
pub struct ScriptedBackend {
    info: BackendInfo,
    t: f64,
    poses: Vec<Isometry3<f64>>,
    velocities: Vec<Vector3<f64>>,
    forces: Vec<Vector3<f64>>,
    wrench_t: Vec<f64>,
    /// Tracking bandwidth (1/s) of the first-order lag toward the commanded target.
    pub bandwidth: f64,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Faults.
    pub faults: Vec<ScriptedFault>,
    /// The commands of the latest step.
    pub last_commands: Vec<ArmCommand>,
    /// Number of steps taken.
    pub steps: u64,
}

impl ScriptedBackend {
    /// A backend with the named arms, tools at the given positions, 1 kHz control and a 100 Hz wrench.
    pub fn new(arms: &[(&str, Vector3<f64>)]) -> Self {
        let info = BackendInfo {
            name: "scripted".into(),
            arms: arms
                .iter()
                .map(|(n, _)| ArmInfo {
                    name: (*n).into(),
                    base: Isometry3::identity(),
                    tool: "tool".into(),
                    joints: Vec::new(),
                })
                .collect(),
            mics: Vec::new(),
            audio_rate: 0.0,
            wrench_rate: 100.0,
            control_period: 0.001,
            clock: ClockKind::Simulated,
            capabilities: Capabilities::default(),
        };
        let poses: Vec<Isometry3<f64>> = arms
            .iter()
            .map(|(_, p)| Isometry3::from_parts(Translation3::from(*p), Default::default()))
            .collect();
        let n = poses.len();
        ScriptedBackend {
            info,
            t: 0.0,
            last_commands: poses.iter().map(|p| ArmCommand::hold(*p)).collect(),
            poses,
            velocities: vec![Vector3::zeros(); n],
            forces: vec![Vector3::zeros(); n],
            wrench_t: vec![0.0; n],
            bandwidth: 40.0,
            walls: Vec::new(),
            faults: Vec::new(),
            steps: 0,
        }
    }

    /// The knife and tong arms of sous's bimanual setup, tools 0.3 m above the board.
    pub fn bimanual() -> Self {
        Self::new(&[
            ("knife", Vector3::new(0.5, 0.0, 0.3)),
            ("tong", Vector3::new(0.5, 0.3, 0.3)),
        ])
    }

    /// The current tool position of an arm.
    pub fn position(&self, arm: usize) -> Vector3<f64> {
        self.poses[arm].translation.vector
    }

    fn fault_active(&self, f: impl Fn(&ScriptedFault) -> Option<f64>) -> bool {
        self.faults.iter().filter_map(f).any(|t0| self.t >= t0)
    }
}

impl Backend for ScriptedBackend {
    fn info(&self) -> &BackendInfo {
        &self.info
    }

    fn now(&self) -> f64 {
        self.t
    }

    fn observe(&mut self, out: &mut Observation) -> Result<(), BackendError> {
        if self.fault_active(|f| {
            if let ScriptedFault::ObserveError(t) = f {
                Some(*t)
            } else {
                None
            }
        }) {
            return Err(BackendError::Sensor("scripted observe failure".into()));
        }
        let nan = self.fault_active(|f| {
            if let ScriptedFault::NanWrench(t) = f {
                Some(*t)
            } else {
                None
            }
        });
        out.t = self.t;
        out.arms.resize_with(self.poses.len(), ArmState::default);
        for (i, arm) in out.arms.iter_mut().enumerate() {
            arm.pose = self.poses[i];
            arm.twist = Vector6::new(
                self.velocities[i].x,
                self.velocities[i].y,
                self.velocities[i].z,
                0.0,
                0.0,
                0.0,
            );
            arm.wrench = Wrench {
                force: self.forces[i],
                torque: Vector3::zeros(),
            };
            if nan && i == 0 {
                arm.wrench.force.z = f64::NAN;
            }
            arm.wrench_t = self.wrench_t[i];
            arm.contact = [false; 6];
            for a in 0..3 {
                arm.contact[a] = self.forces[i][a].abs() > 1.0;
            }
        }
        out.audio.channels = 0;
        out.audio.samples.clear();
        Ok(())
    }

    fn step(&mut self, commands: &[ArmCommand]) -> Result<(), BackendError> {
        if commands.len() != self.poses.len() {
            return Err(BackendError::BadCommand(format!(
                "{} commands for {} arms",
                commands.len(),
                self.poses.len()
            )));
        }
        let dt = self.info.control_period;
        let alpha = (self.bandwidth * dt).min(1.0);
        let stall = self.fault_active(|f| {
            if let ScriptedFault::WrenchStall(t) = f {
                Some(*t)
            } else {
                None
            }
        });
        for (i, cmd) in commands.iter().enumerate() {
            let target = cmd.target.translation.vector;
            let before = self.poses[i].translation.vector;
            let mut p = before + (target - before) * alpha;
            let mut force = Vector3::zeros();
            for w in self.walls.iter().filter(|w| w.arm == i) {
                let past = (p[w.axis] - w.position) * w.sign;
                if past > 0.0 {
                    // The impedance spring toward the target and the wall spring share the penetration.
                    let k_imp = cmd.stiffness[w.axis].max(1.0);
                    let reach = ((target[w.axis] - w.position) * w.sign).max(0.0);
                    let pen = reach * k_imp / (k_imp + w.stiffness);
                    p[w.axis] = w.position + w.sign * pen.min(past);
                    force[w.axis] = -w.sign * w.stiffness * pen;
                }
            }
            self.velocities[i] = (p - before) / dt;
            self.poses[i] = Isometry3::from_parts(Translation3::from(p), cmd.target.rotation);
            // The wrench estimate updates at its own rate, like the robot's.
            let period = 1.0 / self.info.wrench_rate;
            if !stall && self.t + dt - self.wrench_t[i] >= period - 1e-9 {
                self.forces[i] = force;
                self.wrench_t[i] = self.t + dt;
            }
        }
        self.last_commands = commands.to_vec();
        self.t += dt;
        self.steps += 1;
        Ok(())
    }
}
