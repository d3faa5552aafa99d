//! A fake Franka Hand: the gripper protocol (`franka::Gripper`) on its own loopback session.
//!
//! The hand has two fingers whose opening `width` moves at the commanded speed. `Homing` opens it
//! to `max_width`; `Move` goes to a width; `Grasp` closes until the configured object (if any)
//! stops the fingers and succeeds when the width it stopped at lies inside the request's
//! tolerance window, as the hand does; `Stop` aborts the running command. A command's reply comes
//! when its motion ends, so `franka::Gripper`'s calls block as on the real hand. The state (width,
//! grasped flag) streams over UDP every 10 ms.

use std::io::{ErrorKind, Read, Write};
use std::net::{Ipv4Addr, Shutdown, SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use franka::wire::HeaderLayout;
use franka::wire::gripper::{
    GRIPPER_VERSION, GraspRequest, GripperCommand, GripperConnectRequest, GripperMoveRequest,
    GripperStatus,
};
use serde::Deserialize;

use crate::error::FakeError;

/// The hand's fastest finger speed (m/s), the Franka Hand's rated 0.1 m/s (both fingers).
const MAX_SPEED: f64 = 0.1;

/// Every how many 1 ms steps a state datagram goes out.
const STATE_PERIOD_STEPS: u64 = 10;

/// Largest gripper request: `Grasp`'s 40-byte payload and its header, with room to spare.
const MAX_REQUEST_LEN: usize = 256;

/// The fake hand's configuration (`Gripper(...)` in RON).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "Gripper")]
pub struct GripperConfig {
    /// The widest opening (m).
    pub max_width: f64,
    /// The opening at start (m).
    pub width0: f64,
    /// The width of an object between the fingers (m), which stops them when they close on it.
    pub object_width: Option<f64>,
}

impl Default for GripperConfig {
    fn default() -> Self {
        GripperConfig {
            max_width: 0.08,
            width0: 0.08,
            object_width: None,
        }
    }
}

impl GripperConfig {
    /// Checks that the widths are finite and `0 <= width0, object_width <= max_width`.
    pub fn validate(&self) -> Result<(), String> {
        if !self.max_width.is_finite() || self.max_width <= 0.0 {
            return Err(format!("max_width = {} must be positive", self.max_width));
        }
        let inside = |w: f64| w.is_finite() && (0.0..=self.max_width).contains(&w);
        if !inside(self.width0) {
            return Err(format!(
                "width0 = {} is outside [0, {}]",
                self.width0, self.max_width
            ));
        }
        if let Some(object) = self.object_width
            && !inside(object)
        {
            return Err(format!(
                "object_width = {object} is outside [0, {}]",
                self.max_width
            ));
        }
        Ok(())
    }
}

/// What the fake hand's last state said.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FakeGripperState {
    /// The opening (m).
    pub width: f64,
    /// Whether the last grasp holds an object.
    pub is_grasped: bool,
}

/// A fake Franka Hand serving `franka::Gripper` on 127.0.0.1.
#[derive(Debug)]
pub struct FakeGripper {
    shared: Arc<Shared>,
    address: SocketAddr,
    thread: Mutex<Option<JoinHandle<()>>>,
}

#[derive(Debug)]
struct Shared {
    hand: Mutex<Hand>,
    stop: AtomicBool,
}

impl Shared {
    fn hand(&self) -> MutexGuard<'_, Hand> {
        self.hand.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl FakeGripper {
    /// Validates `config`, binds `127.0.0.1:0` (TCP and UDP) and starts serving.
    pub fn start(config: GripperConfig) -> Result<FakeGripper, FakeError> {
        config.validate().map_err(FakeError::Config)?;
        let bind_error = |what| {
            move |e: std::io::Error| FakeError::Bind {
                what,
                port: 0,
                message: e.to_string(),
            }
        };
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0))
            .map_err(bind_error("gripper TCP command"))?;
        listener
            .set_nonblocking(true)
            .map_err(bind_error("gripper TCP command"))?;
        let address = listener
            .local_addr()
            .map_err(bind_error("gripper TCP command"))?;
        let udp =
            UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).map_err(bind_error("gripper UDP state"))?;
        let shared = Arc::new(Shared {
            hand: Mutex::new(Hand::new(config)),
            stop: AtomicBool::new(false),
        });
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("franka-fake gripper".into())
            .spawn(move || serve(&thread_shared, &listener, &udp))
            .map_err(|e| FakeError::Thread {
                what: "gripper",
                message: e.to_string(),
            })?;
        Ok(FakeGripper {
            shared,
            address,
            thread: Mutex::new(Some(thread)),
        })
    }

    /// `127.0.0.1:PORT`, what `franka::Gripper::new` connects to.
    pub fn address(&self) -> String {
        self.address.to_string()
    }

    /// The hand's current opening and grasp flag.
    pub fn state(&self) -> FakeGripperState {
        let hand = self.shared.hand();
        FakeGripperState {
            width: hand.width,
            is_grasped: hand.is_grasped,
        }
    }

    /// Stops the thread and closes the sockets; idempotent. Dropping the fake does the same.
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        let thread = self
            .thread
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        if let Some(thread) = thread {
            // A panicked thread has nothing left to clean up.
            let _ = thread.join();
        }
    }
}

impl Drop for FakeGripper {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A command whose reply waits for the fingers to arrive.
#[derive(Debug, Clone, Copy)]
struct Pending {
    command: u16,
    command_id: u32,
    target: f64,
    speed: f64,
    /// A grasp's tolerance window on the width it stops at: `(width - inner, width + outer)`.
    grasp: Option<(f64, f64)>,
}

#[derive(Debug)]
struct Hand {
    config: GripperConfig,
    width: f64,
    is_grasped: bool,
    pending: Option<Pending>,
    writer: Option<TcpStream>,
    udp: Option<SocketAddr>,
    message_id: u32,
}

impl Hand {
    fn new(config: GripperConfig) -> Hand {
        Hand {
            width: config.width0,
            config,
            is_grasped: false,
            pending: None,
            writer: None,
            udp: None,
            message_id: 0,
        }
    }

    fn reply(&mut self, command: u16, command_id: u32, payload: &[u8]) {
        let mut message =
            HeaderLayout::Gripper.encode_header(u32::from(command), command_id, payload.len());
        message.extend_from_slice(payload);
        if let Some(writer) = self.writer.as_mut()
            && writer.write_all(&message).is_err()
        {
            self.disconnect();
        }
    }

    fn status(&mut self, command: u16, command_id: u32, status: GripperStatus) {
        self.reply(command, command_id, &status.to_u16().to_le_bytes());
    }

    fn disconnect(&mut self) {
        if let Some(writer) = self.writer.take() {
            let _ = writer.shutdown(Shutdown::Both);
        }
        self.udp = None;
        self.pending = None;
    }

    /// A new motion replaces the running one, whose command is answered `Aborted`.
    fn begin(&mut self, pending: Pending) {
        if let Some(old) = self.pending.take() {
            self.status(old.command, old.command_id, GripperStatus::Aborted);
        }
        self.is_grasped = false;
        self.pending = Some(pending);
    }

    /// Handles one request; `Err` closes the connection.
    fn handle(&mut self, command: u16, command_id: u32, message: &[u8]) -> Result<(), ()> {
        macro_rules! request {
            ($type:ty) => {{
                if message.len() == HeaderLayout::Gripper.header_len() + size_of::<$type>() {
                    franka::wire::parse_response::<$type>(HeaderLayout::Gripper, message).ok()
                } else {
                    None
                }
            }};
        }
        let empty = message.len() == HeaderLayout::Gripper.header_len();
        match GripperCommand::from_u16(command).ok_or(())? {
            GripperCommand::Connect => {
                let request = request!(GripperConnectRequest).ok_or(())?;
                let accepted = request.version.get() == GRIPPER_VERSION;
                if accepted {
                    self.udp = Some(SocketAddr::from((
                        Ipv4Addr::LOCALHOST,
                        request.udp_port.get(),
                    )));
                }
                let status = u16::from(!accepted);
                let mut payload = status.to_le_bytes().to_vec();
                payload.extend_from_slice(&GRIPPER_VERSION.to_le_bytes());
                self.reply(command, command_id, &payload);
            }
            GripperCommand::Homing if empty => self.begin(Pending {
                command,
                command_id,
                target: self.config.max_width,
                speed: MAX_SPEED,
                grasp: None,
            }),
            GripperCommand::Move => {
                let request = request!(GripperMoveRequest).ok_or(())?;
                let (width, speed) = (request.width.get(), request.speed.get());
                if self.valid(width, speed) {
                    self.begin(Pending {
                        command,
                        command_id,
                        target: width,
                        speed,
                        grasp: None,
                    });
                } else {
                    self.status(command, command_id, GripperStatus::Fail);
                }
            }
            GripperCommand::Grasp => {
                let r = request!(GraspRequest).ok_or(())?;
                let (width, speed) = (r.width.get(), r.speed.get());
                let (inner, outer) = (r.epsilon_inner.get(), r.epsilon_outer.get());
                let window_valid = inner.is_finite() && outer.is_finite() && r.force.get() >= 0.0;
                if self.valid(width, speed) && window_valid {
                    // The fingers close fully unless the object stops them.
                    self.begin(Pending {
                        command,
                        command_id,
                        target: 0.0,
                        speed,
                        grasp: Some((width - inner, width + outer)),
                    });
                } else {
                    self.status(command, command_id, GripperStatus::Fail);
                }
            }
            GripperCommand::Stop if empty => {
                if let Some(old) = self.pending.take() {
                    self.status(old.command, old.command_id, GripperStatus::Aborted);
                }
                self.status(command, command_id, GripperStatus::Success);
            }
            GripperCommand::Homing | GripperCommand::Stop => return Err(()),
        }
        Ok(())
    }

    fn valid(&self, width: f64, speed: f64) -> bool {
        width.is_finite()
            && (0.0..=self.config.max_width).contains(&width)
            && speed.is_finite()
            && speed > 0.0
    }

    /// One millisecond of finger motion; the running command is answered when it ends.
    fn step(&mut self) {
        let Some(pending) = self.pending else {
            return;
        };
        let travel = pending.speed.min(MAX_SPEED) * 1e-3;
        let mut target = pending.target;
        // An object between the fingers stops them when they close on it.
        let blocked = self
            .config
            .object_width
            .filter(|&object| self.width >= object && target < object);
        if let Some(object) = blocked {
            target = object;
        }
        let gap = target - self.width;
        if gap.abs() > travel {
            self.width += travel.copysign(gap);
            return;
        }
        self.width = target;
        self.pending = None;
        let status = match pending.grasp {
            Some((low, high)) => {
                self.is_grasped = blocked.is_some() && low < self.width && self.width < high;
                if self.is_grasped {
                    GripperStatus::Success
                } else {
                    GripperStatus::Unsuccessful
                }
            }
            None => GripperStatus::Success,
        };
        self.status(pending.command, pending.command_id, status);
    }

    /// The 23-byte state datagram (`franka::wire::gripper::GripperState`).
    fn datagram(&mut self) -> Vec<u8> {
        self.message_id = self.message_id.wrapping_add(1);
        let mut out = Vec::with_capacity(23);
        out.extend_from_slice(&self.message_id.to_le_bytes());
        out.extend_from_slice(&self.width.to_le_bytes());
        out.extend_from_slice(&self.config.max_width.to_le_bytes());
        out.push(u8::from(self.is_grasped));
        // The hand's temperature (°C): a room-temperature constant.
        out.extend_from_slice(&25u16.to_le_bytes());
        out
    }
}

/// The hand's one thread: connections, requests, finger motion and the state stream, every 1 ms.
fn serve(shared: &Shared, listener: &TcpListener, udp: &UdpSocket) {
    let mut reader: Option<(TcpStream, Vec<u8>)> = None;
    let mut chunk = [0u8; 512];
    let mut deadline = Instant::now();
    let mut steps: u64 = 0;
    while !shared.stop.load(Ordering::Relaxed) {
        deadline += Duration::from_millis(1);
        let now = Instant::now();
        if deadline > now {
            std::thread::sleep(deadline - now);
        } else {
            deadline = now;
        }
        if let Ok((stream, _)) = listener.accept()
            && stream.set_nonblocking(true).is_ok()
            && let Ok(writer) = stream.try_clone()
        {
            let mut hand = shared.hand();
            hand.disconnect();
            hand.writer = Some(writer);
            reader = Some((stream, Vec::new()));
        }
        if let Some((stream, buffer)) = reader.as_mut() {
            let open = match stream.read(&mut chunk) {
                Ok(0) => false,
                Ok(n) => {
                    buffer.extend_from_slice(&chunk[..n]);
                    process(&mut shared.hand(), buffer)
                }
                Err(e) => matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::Interrupted),
            };
            if !open {
                shared.hand().disconnect();
                reader = None;
            }
        }
        let mut hand = shared.hand();
        hand.step();
        steps += 1;
        if steps.is_multiple_of(STATE_PERIOD_STEPS)
            && let Some(target) = hand.udp
        {
            let datagram = hand.datagram();
            // A state the client's socket cannot take is lost, as on the wire.
            let _ = udp.send_to(&datagram, target);
        }
    }
    shared.hand().disconnect();
}

/// Handles the complete requests in `buffer`; `false` when the connection must close.
fn process(hand: &mut Hand, buffer: &mut Vec<u8>) -> bool {
    loop {
        let Some((command, command_id, size)) = HeaderLayout::Gripper.decode_header(buffer) else {
            return true;
        };
        let size = size as usize;
        let Ok(command) = u16::try_from(command) else {
            return false;
        };
        if !(HeaderLayout::Gripper.header_len()..=MAX_REQUEST_LEN).contains(&size) {
            return false;
        }
        if buffer.len() < size {
            return true;
        }
        let message: Vec<u8> = buffer.drain(..size).collect();
        if hand.handle(command, command_id, &message).is_err() {
            return false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_config_is_checked() {
        assert_eq!(GripperConfig::default().validate(), Ok(()));
        let bad = GripperConfig {
            object_width: Some(0.1),
            ..GripperConfig::default()
        };
        assert!(bad.validate().unwrap_err().starts_with("object_width"));
    }

    #[test]
    fn franka_gripper_homes_moves_grasps_and_stops() {
        let fake = FakeGripper::start(GripperConfig {
            width0: 0.04,
            object_width: Some(0.03),
            ..GripperConfig::default()
        })
        .unwrap();
        let gripper = std::sync::Arc::new(franka::Gripper::new(&fake.address()).unwrap());
        assert_eq!(gripper.server_version(), GRIPPER_VERSION);
        let state = gripper.read_once().unwrap();
        assert_eq!((state.width, state.max_width), (0.04, 0.08));

        assert!(gripper.move_gripper(0.05, 0.1).unwrap());
        assert!((gripper.read_once().unwrap().width - 0.05).abs() < 1e-9);

        // Closing on the 3 cm object inside a ±5 mm window around 3 cm holds it.
        assert!(gripper.grasp(0.03, 0.1, 20.0, 0.005, 0.005).unwrap());
        let state = gripper.read_once().unwrap();
        assert!(state.is_grasped && (state.width - 0.03).abs() < 1e-9);
        assert!(fake.state().is_grasped);

        // A window that misses the object: the grasp is unsuccessful, not an error.
        assert!(gripper.move_gripper(0.035, 0.1).unwrap());
        assert!(!gripper.grasp(0.02, 0.1, 20.0, 0.005, 0.005).unwrap());
        assert!(!gripper.read_once().unwrap().is_grasped);

        assert!(
            matches!(
                gripper.move_gripper(0.5, 0.1),
                Err(franka::FrankaError::Command(_))
            ),
            "a width beyond max_width fails"
        );

        let mover = {
            let gripper = std::sync::Arc::clone(&gripper);
            std::thread::spawn(move || gripper.homing())
        };
        std::thread::sleep(Duration::from_millis(50));
        assert!(gripper.stop().unwrap());
        match mover.join().unwrap() {
            Err(franka::FrankaError::Command(message)) => {
                assert_eq!(message, "libfranka gripper: Command aborted!")
            }
            other => panic!("a stopped homing is aborted, got {other:?}"),
        }
        let width = fake.state().width;
        assert!(width > 0.03 && width < 0.08, "stopped on the way: {width}");
    }
}
