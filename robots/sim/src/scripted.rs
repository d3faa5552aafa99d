//! A plain scripted cutting controller, for the simulator's own tests and benchmark.
//!
//! It is not sous's cutting skill (trees and DMPs live elsewhere) and it cheats: it reads the food's
//! true position from the simulator instead of localising it. It moves the tongs onto the food's far
//! part and presses, then for each slice lifts the knife above the cut position, descends while sawing
//! along the edge and pushing down through the impedance, waits for the slice to come off and the board
//! to be hit, and lifts again.

use crate::SimBackend;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use sous_api::{ArmCommand, Backend, GripperCommand, Observation};

/// How the scripted knife cuts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutPlan {
    /// Slice thickness (m).
    pub thickness: f64,
    /// Number of slices.
    pub slices: usize,
    /// Sawing amplitude along the edge (m); 0 pushes straight down.
    pub saw_amplitude: f64,
    /// Sawing frequency (Hz).
    pub saw_hz: f64,
    /// Descent speed of the setpoint (m/s).
    pub descent: f64,
    /// Largest lead of the setpoint below the knife (m): the force budget is about K times this.
    pub max_lead: f64,
    /// Translational stiffness (N/m).
    pub stiffness: f64,
    /// Give up on a slice after this long (s).
    pub slice_timeout: f64,
}

impl Default for CutPlan {
    fn default() -> Self {
        CutPlan {
            thickness: 0.01,
            slices: 3,
            saw_amplitude: 0.015,
            saw_hz: 1.0,
            descent: 0.02,
            max_lead: 0.04,
            stiffness: 600.0,
            slice_timeout: 12.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Approach,
    Descend { since: f64, x: f64, y: f64 },
    Lift,
    Done,
}

/// The scripted controller.
#[derive(Debug, Clone)]
pub struct ScriptedCut {
    plan: CutPlan,
    phase: Phase,
    knife_target: Vector3<f64>,
    knife_rot: UnitQuaternion<f64>,
    tong_target: Vector3<f64>,
    tong_rot: UnitQuaternion<f64>,
    slices_at_start: usize,
    attempts: usize,
    /// Sim time at which the controller finished (all slices or gave up).
    pub finished_at: Option<f64>,
    /// Slices that timed out (the knife stalled).
    pub stalls: usize,
}

fn pose(p: Vector3<f64>, r: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p), r)
}

fn approach(from: Vector3<f64>, to: Vector3<f64>, step: f64) -> Vector3<f64> {
    let d = to - from;
    let n = d.norm();
    if n <= step { to } else { from + d * (step / n) }
}

impl ScriptedCut {
    /// A controller for `sim` following `plan`.
    pub fn new(sim: &SimBackend, plan: CutPlan) -> ScriptedCut {
        let k = sim
            .tool_pose(sim.knife_arm())
            .unwrap_or_else(Isometry3::identity);
        let t = sim
            .tong_arm()
            .and_then(|i| sim.tool_pose(i))
            .unwrap_or_else(Isometry3::identity);
        ScriptedCut {
            plan,
            phase: Phase::Approach,
            knife_target: k.translation.vector,
            knife_rot: k.rotation,
            tong_target: t.translation.vector,
            tong_rot: t.rotation,
            slices_at_start: 0,
            attempts: 0,
            finished_at: None,
            stalls: 0,
        }
    }

    /// Whether every slice was attempted.
    pub fn done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// The commands of this cycle.
    pub fn commands(&mut self, sim: &SimBackend, obs: &Observation) -> Vec<ArmCommand> {
        let dt = sim.info().control_period;
        let t = obs.t;
        let ki = sim.knife_arm();
        let knife_now = obs
            .arms
            .get(ki)
            .map_or(self.knife_target, |a| a.pose.translation.vector);
        let state = sim.food_state();
        let slices = sim.ground_truth().map_or(0, |g| g.slices.len());
        let board_top = sim.setup().board.top();
        let (cut_x, food_y, food_top, hold_x) = match &state {
            Some(s) if s.food.remaining() > 0.0 => {
                let f = &s.food;
                let x = f.x_max - self.plan.thickness;
                let top = f.section(x.max(f.x_min)).map_or(0.0, |sec| sec.top()) + s.board_top;
                let hold = f.x_min + 0.3 * f.remaining().max(0.0);
                (x, f.y, top.max(board_top), hold)
            }
            _ => (knife_now.x, knife_now.y, board_top, knife_now.x),
        };
        let above = Vector3::new(cut_x, food_y, food_top + 0.03);
        let fast = 0.15 * dt;
        match self.phase {
            Phase::Approach => {
                // Up first, then across, then down: never through the food.
                let far = (knife_now.xy() - above.xy()).norm() > 0.005;
                let goal = if far && knife_now.z < above.z - 0.005 {
                    Vector3::new(knife_now.x, knife_now.y, above.z)
                } else {
                    above
                };
                self.knife_target = approach(self.knife_target, goal, fast);
                if (knife_now - above).norm() < 0.003 && t > 1.0 {
                    self.slices_at_start = slices;
                    self.phase = Phase::Descend {
                        since: t,
                        x: above.x,
                        y: above.y,
                    };
                }
            }
            Phase::Descend { since, x, y } => {
                let edge = self.knife_rot * Vector3::x();
                let floor = board_top - 0.03;
                let mut z = self.knife_target.z - self.plan.descent * dt;
                z = z.max(knife_now.z - self.plan.max_lead).max(floor);
                let saw = self.plan.saw_amplitude
                    * (2.0 * std::f64::consts::PI * self.plan.saw_hz * (t - since)).sin();
                // The cut position is fixed when the descent starts.
                self.knife_target = Vector3::new(x, y, z) + edge * saw;
                let off = slices > self.slices_at_start;
                let on_board = knife_now.z < board_top + 0.002;
                if (off && on_board) || t - since > self.plan.slice_timeout {
                    if !off {
                        self.stalls += 1;
                    }
                    self.attempts += 1;
                    self.phase = Phase::Lift;
                }
            }
            Phase::Lift => {
                let up = Vector3::new(knife_now.x, knife_now.y, food_top + 0.03);
                self.knife_target = approach(self.knife_target, up, fast);
                if knife_now.z > food_top + 0.02 {
                    if self.attempts >= self.plan.slices {
                        self.phase = Phase::Done;
                        self.finished_at = Some(t);
                    } else {
                        self.phase = Phase::Approach;
                    }
                }
            }
            Phase::Done => {}
        }
        let k = self.plan.stiffness;
        let mut knife = ArmCommand::hold(pose(self.knife_target, self.knife_rot));
        knife.stiffness = [k, k, k, 50.0, 50.0, 50.0];
        let mut cmds = vec![ArmCommand::hold(Isometry3::identity()); obs.arms.len()];
        if ki < cmds.len() {
            cmds[ki] = knife;
        }
        if let Some(ti) = sim.tong_arm() {
            let goal = Vector3::new(hold_x, food_y, food_top - 0.004);
            let hover = Vector3::new(hold_x, food_y, food_top + 0.03);
            let tong_now = obs
                .arms
                .get(ti)
                .map_or(self.tong_target, |a| a.pose.translation.vector);
            let g = if (tong_now.xy() - hover.xy()).norm() < 0.005 {
                goal
            } else {
                hover
            };
            self.tong_target = approach(self.tong_target, g, fast);
            let mut c = ArmCommand::hold(pose(self.tong_target, self.tong_rot));
            c.gripper = Some(GripperCommand {
                width: 0.0,
                force: 10.0,
            });
            if ti < cmds.len() {
                cmds[ti] = c;
            }
        }
        for (i, c) in cmds.iter_mut().enumerate() {
            if i != ki
                && Some(i) != sim.tong_arm()
                && let Some(a) = obs.arms.get(i)
            {
                *c = ArmCommand::hold(a.pose);
            }
        }
        cmds
    }
}

/// Runs `plan` on `sim` until it is done or `max_seconds` of simulated time pass; calls `each` after
/// every step. Returns the simulated time used.
pub fn run_plan(
    sim: &mut SimBackend,
    plan: CutPlan,
    max_seconds: f64,
    mut each: impl FnMut(&SimBackend, &Observation),
) -> Result<f64, sous_api::BackendError> {
    let mut ctl = ScriptedCut::new(sim, plan);
    let mut obs = Observation::default();
    sim.observe(&mut obs)?;
    while sim.now() < max_seconds && !ctl.done() {
        let cmds = ctl.commands(sim, &obs);
        sim.step(&cmds)?;
        sim.observe(&mut obs)?;
        each(sim, &obs);
    }
    Ok(sim.now())
}
