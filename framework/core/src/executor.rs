//! The executor: the fixed-rate cycle that runs a built tree on a backend.
//!
//! One cycle, at the backend's control rate and on its clock (simulated time on the simulator, wall
//! time on hardware):
//!
//! 1. observe, and check the observation (sensor failure, force limit);
//! 2. feed every monitor the new samples, and update those whose period has elapsed;
//! 3. tick the tree;
//! 4. pass the arms' commands through the safety envelope;
//! 5. send them and advance one period;
//! 6. record.
//!
//! Any monitor error, sensor failure, backend error or envelope violation is a safety stop: the tree is
//! halted (every Running skill gets `halt()`), every arm is commanded to hold still at its measured
//! pose, and the run ends with failure.

use crate::build::{BuiltTree, MonitorSlot};
use crate::engine::{Cycle, Transition, TransitionKind};
use crate::recorder::Recorder;
use crate::safety::{Envelope, SafetyLimits, SafetyStop};
use crate::summary::SliceRecord;
use serde::Serialize;
use sous_api::{
    ArmCommand, ArmCommands, Backend, Blackboard, GroundTruth, MonitorContext, Observation, Status,
};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// The tree returned Success.
    Success,
    /// The tree returned Failure.
    Failure,
    /// The safety envelope, a sensor or a monitor stopped the run.
    SafetyStop,
    /// The run reached its time limit with the tree still Running.
    TimeLimit,
    /// A signal (SIGINT, SIGTERM) halted the run.
    Interrupted,
}

/// Something worth telling the person watching a run.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress<'a> {
    /// A leaf changed state.
    Leaf {
        /// What happened.
        transition: Transition,
        /// The leaf's path in the tree.
        path: &'a str,
        /// The error, for [`TransitionKind::Error`].
        error: Option<&'a str>,
    },
    /// A monitor posted an event.
    Event {
        /// When.
        t: f64,
        /// Its kind.
        kind: &'a str,
        /// Who posted it.
        source: &'a str,
    },
    /// The run was stopped for safety.
    Safety(&'a SafetyStop),
}

/// Options of a run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Longest run (s, backend clock) before it stops with [`RunStatus::TimeLimit`].
    pub max_time: f64,
    /// The safety limits, from the robot's setup file.
    pub safety: SafetyLimits,
    /// Set from elsewhere (a signal handler) to halt the run: the tree is halted, every arm holds,
    /// and the run ends with [`RunStatus::Interrupted`].
    pub interrupt: Option<Arc<AtomicBool>>,
}

impl RunOptions {
    /// A run of at most `max_time` seconds within `safety`.
    pub fn new(max_time: f64, safety: SafetyLimits) -> Self {
        RunOptions {
            max_time,
            safety,
            interrupt: None,
        }
    }

    /// Checks the time limit: a positive, finite number of seconds, at most a day. (The safety
    /// limits are checked against the robot when the envelope is made.)
    pub fn validate(&self) -> Result<(), String> {
        if !(self.max_time.is_finite() && self.max_time > 0.0 && self.max_time <= MAX_RUN_TIME) {
            return Err(format!(
                "the time limit must be a number of seconds above 0 and at most {MAX_RUN_TIME}, found {}",
                self.max_time
            ));
        }
        Ok(())
    }
}

/// The longest time limit a run may have (s): a day.
pub const MAX_RUN_TIME: f64 = 86_400.0;

/// Longest time (s, backend clock) the executor keeps commanding the final holds after a run ends,
/// while the envelope ramps the arms' effort down within its rate limits.
const SETTLE_TIME: f64 = 1.0;

/// A detected event, for the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventRecord {
    /// When (s).
    pub t: f64,
    /// Its kind.
    pub kind: String,
    /// Who posted it.
    pub source: String,
}

/// What a run did.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// How it ended.
    pub status: RunStatus,
    /// Backend time at the end (s).
    pub t_end: f64,
    /// Cycles run.
    pub cycles: u64,
    /// Largest measured force magnitude per arm (N).
    pub peak_force: Vec<f64>,
    /// Every event monitors posted.
    pub events: Vec<EventRecord>,
    /// Safety stops (at most one: the first ends the run).
    pub safety_stops: Vec<SafetyStop>,
    /// Skills halted.
    pub halts: u64,
    /// Leaves that failed with an error, with the error.
    pub errors: Vec<(String, String)>,
    /// Why the recording is incomplete, if it is.
    pub recording_error: Option<String>,
    /// Slices cut off, from the backend's ground truth.
    pub slices: Vec<SliceRecord>,
    /// How many commands the safety envelope reshaped, per kind of limit.
    pub envelope: crate::safety::Adjustments,
    /// The simulator's ground truth at the end, when the backend has one.
    pub ground_truth: Option<GroundTruth>,
}

impl RunReport {
    /// Why the run did not succeed, in one line: the first leaf error, else the first safety stop,
    /// else its status; `None` when it succeeded.
    pub fn failure(&self) -> Option<String> {
        (self.status != RunStatus::Success).then(|| {
            self.errors
                .first()
                .map(|(leaf, e)| format!("{leaf}: {e}"))
                .or_else(|| {
                    self.safety_stops
                        .first()
                        .map(|s| format!("safety stop at {:.2} s: {}", s.t, s.reason))
                })
                .unwrap_or_else(|| format!("{:?}", self.status))
        })
    }
}

/// A callback told of every leaf transition, event and safety stop.
pub type Observer<'o> = Box<dyn FnMut(&Progress<'_>) + 'o>;

/// Runs a built tree on a backend.
pub struct Executor<'o, B: Backend> {
    backend: B,
    tree: BuiltTree,
    leaf_paths: Vec<String>,
    envelope: Envelope,
    options: RunOptions,
    obs: Observation,
    commands: ArmCommands,
    /// The commands the tree asked for in the latest cycle, before the envelope.
    asked: Vec<ArmCommand>,
    /// Whether the envelope changed any of them.
    last_reshaped: bool,
    next_update: Vec<f64>,
    /// When each sensor's next frame is due, and how many it has published.
    next_sample: Vec<(f64, u64)>,
    events_seen: usize,
    report: RunReport,
    recorder: Option<Recorder>,
    observer: Option<Observer<'o>>,
    finished: Option<RunStatus>,
    t_start: f64,
}

impl<B: Backend> std::fmt::Debug for Executor<'_, B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executor")
            .field("cycles", &self.report.cycles)
            .field("finished", &self.finished)
            .finish()
    }
}

impl<'o, B: Backend> Executor<'o, B> {
    /// Prepares a run: reads the first observation and commands every arm to hold where it is.
    pub fn new(
        mut backend: B,
        tree: BuiltTree,
        leaf_paths: Vec<String>,
        options: RunOptions,
    ) -> Result<Self, String> {
        options.validate()?;
        let mut obs = Observation::default();
        backend
            .observe(&mut obs)
            .map_err(|e| format!("cannot read the robot before starting: {e}"))?;
        let holds: Vec<ArmCommand> = obs.arms.iter().map(|a| ArmCommand::hold(a.pose)).collect();
        let info = backend.info().clone();
        if obs.arms.len() != info.arms.len() {
            return Err(format!(
                "the robot reports {} arms where its description has {}",
                obs.arms.len(),
                info.arms.len()
            ));
        }
        let period = info.control_period;
        if !(period.is_finite() && period > 0.0 && period <= 0.1) {
            return Err(format!(
                "the robot's control period must be above 0 and at most 0.1 s, found {period}"
            ));
        }
        let mut envelope = Envelope::new(options.safety.clone(), &info)?;
        // The envelope starts from these holds, so the tree's first target is profiled from where
        // each arm is.
        envelope.apply(
            &mut ArmCommands::new(holds.clone()),
            &obs,
            info.control_period,
        )?;
        let t_start = backend.now();
        let next_update = tree.monitors.iter().map(|_| t_start).collect();
        let next_sample = tree.sensors.iter().map(|_| (t_start, 0)).collect();
        Ok(Executor {
            envelope,
            report: RunReport {
                status: RunStatus::TimeLimit,
                t_end: t_start,
                cycles: 0,
                peak_force: vec![0.0; info.arms.len()],
                events: Vec::new(),
                safety_stops: Vec::new(),
                halts: 0,
                errors: Vec::new(),
                recording_error: None,
                slices: Vec::new(),
                envelope: Default::default(),
                ground_truth: None,
            },
            backend,
            tree,
            leaf_paths,
            options,
            obs,
            commands: ArmCommands::new(holds),
            asked: Vec::new(),
            last_reshaped: false,
            next_update,
            next_sample,
            events_seen: 0,
            recorder: None,
            observer: None,
            finished: None,
            t_start,
        })
    }

    /// Records the run into an MCAP file.
    pub fn with_recorder(mut self, mut recorder: Recorder) -> Self {
        let streams: Vec<_> = self.tree.sensors.iter().map(|s| s.stream.clone()).collect();
        if let Err(e) = recorder.add_streams(&streams) {
            self.report.recording_error = Some(e.to_string());
        }
        if self.backend.info().capabilities.ground_truth
            && let Err(e) = recorder.add_truth()
        {
            self.report.recording_error = Some(e.to_string());
        }
        self.recorder = Some(recorder);
        self
    }

    /// Calls `f` for every leaf transition, event and safety stop.
    pub fn with_observer(mut self, f: impl FnMut(&Progress<'_>) + 'o) -> Self {
        self.observer = Some(Box::new(f));
        self
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The blackboard.
    pub fn blackboard(&self) -> &Blackboard {
        &self.tree.blackboard
    }

    /// The latest observation.
    pub fn observation(&self) -> &Observation {
        &self.obs
    }

    /// The commands sent in the latest cycle.
    pub fn commands(&self) -> &[ArmCommand] {
        self.commands.as_slice()
    }

    /// Whether a leaf is Running.
    pub fn is_running(&self, leaf: usize) -> bool {
        self.tree.engine.is_running(leaf)
    }

    /// The arms a skill leaf moves (empty for other leaves).
    pub fn skill_arms(&self, leaf: usize) -> &[usize] {
        self.tree.engine.skill_arms(leaf)
    }

    /// Transitions of the latest cycle.
    pub fn transitions(&self) -> &[Transition] {
        self.tree.engine.transitions()
    }

    /// How many commands the safety envelope adjusted so far, per kind of limit.
    pub fn adjustments(&self) -> crate::safety::Adjustments {
        self.envelope.adjusted
    }

    /// Runs one cycle; returns the run's end status once it has ended.
    pub fn step(&mut self) -> Option<RunStatus> {
        if let Some(s) = &self.finished {
            return Some(s.clone());
        }
        self.tree.engine.clear_transitions();
        let t = self.backend.now();
        let dt = self.backend.info().control_period;
        if self
            .options
            .interrupt
            .as_ref()
            .is_some_and(|flag| flag.load(Ordering::Relaxed))
        {
            let reason = "a signal (SIGINT or SIGTERM) halted the tree; every arm holds".into();
            return Some(self.stop_as(t, reason, true, RunStatus::Interrupted));
        }
        if let Err(e) = self.backend.observe(&mut self.obs) {
            return Some(self.stop(t, format!("robot or sensor failure: {e}"), false));
        }
        if self.obs.arms.len() != self.commands.len() {
            let reason = format!(
                "the robot reports {} arms where its description has {}",
                self.obs.arms.len(),
                self.commands.len()
            );
            return Some(self.stop(t, reason, false));
        }
        self.note_peak_forces();
        if let Err(reason) = self.envelope.check_observation(&self.obs, t) {
            return Some(self.stop(t, reason, true));
        }
        if let Err(reason) = self.sample_sensors(t) {
            return Some(self.stop(t, reason, true));
        }
        if let Err(reason) = self.update_monitors(t) {
            return Some(self.stop(t, reason, true));
        }
        self.report_events();
        let status = {
            let mut cycle = Cycle {
                t,
                dt,
                obs: &self.obs,
                blackboard: &mut self.tree.blackboard,
                commands: &mut self.commands,
                cycle: self.report.cycles,
            };
            self.tree.engine.tick_from(&mut cycle, self.t_start)
        };
        self.report_transitions();
        self.asked.clear();
        self.asked.extend_from_slice(self.commands.as_slice());
        if let Err(reason) = self.envelope.apply(&mut self.commands, &self.obs, dt) {
            return Some(self.stop(t, reason, true));
        }
        self.last_reshaped = self.commands.as_slice() != self.asked.as_slice();
        if let Err(e) = self.backend.step(self.commands.as_slice()) {
            return Some(self.stop(t, format!("the robot refused a command: {e}"), false));
        }
        self.report.cycles += 1;
        // Ground truth is copied out, so it is polled at 100 Hz rather than every cycle.
        if self.report.cycles.is_multiple_of(10) {
            self.poll_slices(t);
        }
        if let Some(rec) = &mut self.recorder {
            rec.cycle(
                t,
                &self.obs,
                self.commands.as_slice(),
                status,
                &mut self.tree.blackboard,
                &self.tree.engine,
            );
            // The simulator's labels, beside the observations they label.
            if self.backend.info().capabilities.ground_truth
                && let Some(truth) = self.backend.ground_truth()
            {
                rec.truth(t, &truth);
            }
        }
        let end = match status {
            Status::Running if self.backend.now() - self.t_start >= self.options.max_time => {
                Some(RunStatus::TimeLimit)
            }
            Status::Running => None,
            Status::Success => Some(RunStatus::Success),
            Status::Failure => Some(RunStatus::Failure),
        };
        if let Some(s) = end {
            if s == RunStatus::TimeLimit {
                self.halt_everything(t);
            }
            self.finish(s.clone(), true);
            return Some(s);
        }
        None
    }

    /// Runs cycles until the run ends, then returns its report.
    pub fn run(mut self) -> (RunReport, B) {
        while self.step().is_none() {}
        self.into_report()
    }

    /// The report and the backend, once the run has ended (or as it stands).
    pub fn into_report(mut self) -> (RunReport, B) {
        if let Some(rec) = self.recorder.take()
            && let Err(e) = rec.finish()
        {
            self.report.recording_error = Some(e.to_string());
        }
        (self.report, self.backend)
    }

    fn note_peak_forces(&mut self) {
        for (peak, arm) in self.report.peak_force.iter_mut().zip(self.obs.arms.iter()) {
            let f = arm.wrench.force.norm();
            if f.is_finite() && f > *peak {
                *peak = f;
            }
        }
    }

    /// Publishes a frame of every sensor whose period has elapsed into this cycle's observation.
    fn sample_sensors(&mut self, t: f64) -> Result<(), String> {
        let n = self.tree.sensors.len();
        if self.obs.streams.len() != n {
            self.obs
                .streams
                .resize_with(n, sous_api::StreamBlock::default);
        }
        for (i, (slot, (next, count))) in self
            .tree
            .sensors
            .iter_mut()
            .zip(self.next_sample.iter_mut())
            .enumerate()
        {
            let channels = slot.stream.channels.len();
            let mut block = std::mem::take(&mut self.obs.streams[i]);
            block.channels = channels;
            block.samples.clear();
            block.first_frame = *count;
            if t + 1e-9 >= *next {
                block.samples.resize(channels, 0.0);
                let sampled = catch_unwind(AssertUnwindSafe(|| {
                    slot.sensor.sample(&self.obs, &mut block.samples)
                }))
                .unwrap_or_else(|panic| Err(sous_api::NodeError::new(panic_message(&*panic))));
                if let Err(e) = sampled {
                    self.obs.streams[i] = block;
                    return Err(format!("sensor `{}` failed: {e}", slot.name));
                }
                if let Some(bad) = block.samples.iter().position(|v| !v.is_finite()) {
                    let reason = format!(
                        "sensor `{}` published a non-finite value on channel `{}`",
                        slot.name, slot.stream.channels[bad]
                    );
                    self.obs.streams[i] = block;
                    return Err(reason);
                }
                block.t = t;
                *count += 1;
                *next += 1.0 / slot.stream.rate;
            }
            self.obs.streams[i] = block;
        }
        Ok(())
    }

    fn update_monitors(&mut self, t: f64) -> Result<(), String> {
        let obs = &self.obs;
        for (slot, next) in self
            .tree
            .monitors
            .iter_mut()
            .zip(self.next_update.iter_mut())
        {
            catch_unwind(AssertUnwindSafe(|| slot.monitor.observe(obs)))
                .unwrap_or_else(|panic| Err(sous_api::NodeError::new(panic_message(&*panic))))
                .map_err(|e| format!("monitor `{}` failed: {e}", slot.name))?;
            if t + 1e-9 >= *next {
                let mut ctx = MonitorContext {
                    t,
                    obs,
                    blackboard: &mut self.tree.blackboard,
                    source: slot.source,
                };
                run_monitor(slot, &mut ctx)?;
                *next += slot.period;
            }
        }
        Ok(())
    }

    fn report_events(&mut self) {
        let bb = &self.tree.blackboard;
        for e in &bb.events()[self.events_seen..] {
            let rec = EventRecord {
                t: e.t,
                kind: bb.event_name(e.kind).to_string(),
                source: bb.source_name(e.source).to_string(),
            };
            if let Some(obs) = &mut self.observer {
                obs(&Progress::Event {
                    t: rec.t,
                    kind: &rec.kind,
                    source: &rec.source,
                });
            }
            if let Some(r) = &mut self.recorder {
                r.event(&rec);
            }
            self.report.events.push(rec);
        }
        self.events_seen = bb.events().len();
    }

    fn report_transitions(&mut self) {
        for tr in self.tree.engine.transitions() {
            let path = self
                .leaf_paths
                .get(tr.leaf as usize)
                .map(String::as_str)
                .unwrap_or("?");
            let error = self.tree.engine.leaf_error(tr.leaf as usize);
            tracing::debug!(t = tr.t, leaf = tr.leaf, path, kind = ?tr.kind, "leaf transition");
            if tr.kind == TransitionKind::Error {
                self.report
                    .errors
                    .push((path.to_string(), error.unwrap_or("").to_string()));
            }
            if let Some(obs) = &mut self.observer {
                obs(&Progress::Leaf {
                    transition: *tr,
                    path,
                    error: if tr.kind == TransitionKind::Error {
                        error
                    } else {
                        None
                    },
                });
            }
        }
    }

    fn halt_everything(&mut self, t: f64) {
        let dt = self.backend.info().control_period;
        let mut cycle = Cycle {
            t,
            dt,
            obs: &self.obs,
            blackboard: &mut self.tree.blackboard,
            commands: &mut self.commands,
            cycle: self.report.cycles,
        };
        self.tree.engine.halt_all(&mut cycle);
        self.report_transitions();
    }

    /// A safety stop: the tree is halted and the run ends. `backend_ok` is false when the backend
    /// itself failed: it is then not commanded again, and the robot's own stop stays in force.
    fn stop(&mut self, t: f64, reason: String, backend_ok: bool) -> RunStatus {
        self.stop_as(t, reason, backend_ok, RunStatus::SafetyStop)
    }

    fn stop_as(
        &mut self,
        t: f64,
        reason: String,
        backend_ok: bool,
        status: RunStatus,
    ) -> RunStatus {
        self.tree.engine.clear_transitions();
        self.halt_everything(t);
        tracing::warn!(t, %reason, status = ?status, "run stopped");
        let stop = SafetyStop { t, reason };
        if let Some(obs) = &mut self.observer {
            obs(&Progress::Safety(&stop));
        }
        if let Some(r) = &mut self.recorder {
            r.safety(&stop);
        }
        self.report.safety_stops.push(stop);
        self.finish(status.clone(), backend_ok);
        status
    }

    fn poll_slices(&mut self, t: f64) {
        if !self.backend.info().capabilities.ground_truth {
            return;
        }
        if let Some(gt) = self.backend.ground_truth() {
            for &thickness_m in gt.slices.iter().skip(self.report.slices.len()) {
                self.report.slices.push(SliceRecord { t, thickness_m });
            }
        }
    }

    /// Ends the run. A run that ends on its own (Success, Failure) has already sent its last commands,
    /// holds included. A run cut short has one more: after a time limit, the holds of the skills it
    /// halted; after a stop, a hold of every arm where it is. Then, as long as the envelope still
    /// reshapes the last commands (a push ramping down at its rate limit), they are sent again, so that
    /// the robot is left holding exactly what was asked, within [`SETTLE_TIME`]. A backend that has
    /// failed is not commanded again.
    fn finish(&mut self, status: RunStatus, backend_ok: bool) {
        let t = self.backend.now();
        self.poll_slices(t);
        self.report.status = status.clone();
        self.report.t_end = t;
        self.report.halts = self.tree.engine.halt_count();
        let cut_short = !matches!(status, RunStatus::Success | RunStatus::Failure);
        if matches!(status, RunStatus::SafetyStop | RunStatus::Interrupted) {
            let every_arm: Vec<usize> = (0..self.obs.arms.len()).collect();
            self.commands.begin_writes(u32::MAX, self.report.cycles);
            crate::engine::hold_arms(&every_arm, &self.obs, &mut self.commands);
        }
        self.finished = Some(status);
        if backend_ok {
            self.settle(cut_short);
        }
        self.report.envelope = self.envelope.adjusted;
        self.report.ground_truth = self.backend.ground_truth();
    }

    /// Sends the final commands through the envelope until it passes them unchanged, for at most
    /// [`SETTLE_TIME`]. `cut_short`: the run was stopped, and every arm holds where it is, the hold
    /// renewed at the measured pose each cycle (a hold where the tool is always passes); otherwise
    /// the tree's last commands are sent again only if the envelope reshaped them. Settling ends at
    /// once, leaving the last command that passed the envelope in force, when the robot fails to
    /// report, reports the wrong arms, or its observation fails the envelope's checks.
    fn settle(&mut self, cut_short: bool) {
        if !cut_short && !self.last_reshaped {
            return;
        }
        let template: Vec<ArmCommand> = if cut_short {
            self.commands.as_slice().to_vec()
        } else {
            self.asked.clone()
        };
        if !template.iter().all(ArmCommand::is_valid) {
            return;
        }
        let dt = self.backend.info().control_period;
        let cycles = (SETTLE_TIME / dt).ceil() as u64;
        for _ in 0..cycles {
            if self.backend.observe(&mut self.obs).is_err() || self.obs.arms.len() != template.len()
            {
                return;
            }
            self.note_peak_forces();
            let t = self.backend.now();
            if self.envelope.check_observation(&self.obs, t).is_err() {
                return;
            }
            let asked: Vec<ArmCommand> = if cut_short {
                template
                    .iter()
                    .zip(&self.obs.arms)
                    .map(|(c, arm)| ArmCommand {
                        target: arm.pose,
                        feedforward: sous_api::Wrench::zeros(),
                        ..*c
                    })
                    .collect()
            } else {
                template.clone()
            };
            let mut cmds = ArmCommands::new(asked.clone());
            if self.envelope.apply(&mut cmds, &self.obs, dt).is_err() {
                return;
            }
            let reshaped = cmds.as_slice() != asked.as_slice();
            // A command the backend refuses leaves its own stop in force; the run has ended anyway.
            if self.backend.step(cmds.as_slice()).is_err() {
                return;
            }
            self.commands = cmds;
            if !reshaped {
                return;
            }
        }
    }
}

fn run_monitor(slot: &mut MonitorSlot, ctx: &mut MonitorContext<'_>) -> Result<(), String> {
    catch_unwind(AssertUnwindSafe(|| slot.monitor.update(ctx)))
        .unwrap_or_else(|panic| Err(sous_api::NodeError::new(panic_message(&*panic))))
        .map_err(|e| format!("monitor `{}` failed: {e}", slot.name))
}

/// What a caught panic said, for the error that replaces it.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let text = payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into());
    format!("panicked: {text}")
}
