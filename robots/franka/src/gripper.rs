//! A Franka Hand on its own connection and thread: its commands block for as long as the fingers
//! move, so they never run on the executor's or a control thread.

use sous_api::GripperCommand;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

/// How far (m) the fingers may be from the asked width for a grasp to hold.
const GRASP_TOLERANCE: f64 = 0.02;

#[derive(Debug, Default)]
struct Shared {
    /// The latest measured opening (m), as f64 bits.
    width: AtomicU64,
    failed: AtomicBool,
    error: Mutex<Option<String>>,
}

/// The backend's handle on a hand's thread.
#[derive(Debug)]
pub struct GripperLink {
    shared: Arc<Shared>,
    commands: Option<mpsc::Sender<GripperCommand>>,
    last: Option<GripperCommand>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl GripperLink {
    /// Connects to the hand of arm `arm` and reads its opening.
    pub fn open(arm: &str, address: &str, speed: f64) -> Result<Self, String> {
        let hand = franka::Gripper::new(address)
            .map_err(|e| format!("arm `{arm}`: the gripper at {address}: {e}"))?;
        let state = hand
            .read_once()
            .map_err(|e| format!("arm `{arm}`: the gripper at {address}: {e}"))?;
        let shared = Arc::new(Shared::default());
        shared.width.store(state.width.to_bits(), Ordering::Relaxed);
        let (tx, rx) = mpsc::channel::<GripperCommand>();
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name(format!("sous-gripper-{arm}"))
            .spawn(move || {
                while let Ok(mut cmd) = rx.recv() {
                    // Only the latest command matters.
                    while let Ok(newer) = rx.try_recv() {
                        cmd = newer;
                    }
                    let result = if cmd.force > 0.0 {
                        hand.grasp(
                            cmd.width,
                            speed,
                            cmd.force,
                            GRASP_TOLERANCE,
                            GRASP_TOLERANCE,
                        )
                        .map(|_| ())
                    } else {
                        hand.move_gripper(cmd.width, speed).map(|_| ())
                    };
                    if let Err(e) = result.and_then(|()| hand.read_once()).map(|s| {
                        thread_shared
                            .width
                            .store(s.width.to_bits(), Ordering::Relaxed);
                    }) {
                        if let Ok(mut slot) = thread_shared.error.lock() {
                            *slot = Some(format!("the gripper: {e}"));
                        }
                        thread_shared.failed.store(true, Ordering::Release);
                        return;
                    }
                }
            })
            .map_err(|e| format!("arm `{arm}`: cannot start the gripper's thread: {e}"))?;
        Ok(GripperLink {
            shared,
            commands: Some(tx),
            last: None,
            thread: Some(thread),
        })
    }

    /// Asks for an opening; the same command again is not sent again.
    pub fn command(&mut self, cmd: GripperCommand) {
        if self.last == Some(cmd) {
            return;
        }
        self.last = Some(cmd);
        if let Some(tx) = &self.commands {
            let _ = tx.send(cmd);
        }
    }

    /// The latest measured opening (m).
    pub fn width(&self) -> f64 {
        f64::from_bits(self.shared.width.load(Ordering::Relaxed))
    }

    /// Why the hand failed, if it did.
    pub fn failure(&self) -> Option<String> {
        self.shared.failed.load(Ordering::Acquire).then(|| {
            self.shared
                .error
                .lock()
                .ok()
                .and_then(|e| e.clone())
                .unwrap_or_else(|| "the gripper failed".into())
        })
    }

    /// Ends the thread once its current command is done, waiting at most a second.
    pub fn close(&mut self) {
        self.commands = None;
        if let Some(t) = self.thread.take() {
            let deadline = std::time::Instant::now() + Duration::from_secs(1);
            while !t.is_finished() && std::time::Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(1));
            }
            if t.is_finished() {
                let _ = t.join();
            }
        }
    }
}
