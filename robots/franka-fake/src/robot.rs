//! The fake robot itself: a TCP command server and a 1 kHz state loop over one simulated arm.
//!
//! Two threads share one [`Sim`] behind a mutex. The TCP thread accepts one client at a time (a new
//! connection replaces the old one, so a client that probes FCI v10 and reconnects as v5 works) and
//! answers its requests. The cycle thread wakes every millisecond on a fixed schedule, takes the
//! robot commands that arrived, advances the arm and sends the next state. Replies that end a
//! motion (success, reflex, preemption) are written by whichever thread ends it.

use std::io::{ErrorKind, Read};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use franka::wire::robot::v5;
use franka::wire::{HeaderLayout, ROBOT_HEADER_LEN};

use crate::config::{FakeConfig, Fault, HandGuide};
use crate::error::FakeError;
use crate::sim::{ActiveHand, Sim};
use crate::wire::{self, MAX_REQUEST_LEN, WireCommand};

/// How long the TCP thread waits on a read before it looks at new connections and the stop flag.
const TCP_POLL: Duration = Duration::from_millis(5);

/// If the cycle thread falls this far behind its schedule (the process was suspended), it
/// restarts the schedule from now instead of replaying the missed cycles back to back.
const MAX_LAG: Duration = Duration::from_millis(100);

/// Counters over the fake's life, for tests and run summaries.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FakeStats {
    /// State datagrams sent (lost ones excluded).
    pub cycles: u64,
    /// Robot command datagrams received from the client.
    pub commands: u64,
    /// Cycles of a motion in which no command arrived.
    pub missed_commands: u64,
    /// The longest run of consecutive motion cycles without a command.
    pub longest_miss: u64,
    /// Largest commanded torque rate per joint, `|Δτ_d| / Δt` between consecutive commands of a
    /// motion (the first against zero), Δt from their `message_id`s (Nm/s).
    pub max_torque_rate: [f64; 7],
    /// The torques of the last command received (Nm).
    pub last_torques: [f64; 7],
    /// Motions started (`Move` answered with `MotionStarted`).
    pub moves: u64,
    /// Reflexes raised, injected or not.
    pub reflexes: u64,
    /// The `control_command_success_rate` of the last state.
    pub success_rate: f64,
}

/// The robot's mode, as its state reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FakeMode {
    /// No motion; the arm holds still.
    #[default]
    Idle,
    /// A motion is running.
    Move,
    /// A (scripted) hand is guiding the arm.
    Guiding,
    /// A reflex stopped the arm; `automatic_error_recovery` clears it.
    Reflex,
}

impl FakeMode {
    /// libfranka's name of the mode (`franka::RobotMode`'s `Display`).
    pub fn as_str(self) -> &'static str {
        match self {
            FakeMode::Idle => "Idle",
            FakeMode::Move => "Move",
            FakeMode::Guiding => "Guiding",
            FakeMode::Reflex => "Reflex",
        }
    }

    pub(crate) fn wire(self) -> u8 {
        match self {
            FakeMode::Idle => v5::RobotMode::Idle,
            FakeMode::Move => v5::RobotMode::Move,
            FakeMode::Guiding => v5::RobotMode::Guiding,
            FakeMode::Reflex => v5::RobotMode::Reflex,
        }
        .to_u8()
    }
}

impl std::fmt::Display for FakeMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What the fake's last state said, read from the server side.
#[derive(Debug, Clone, PartialEq, Default)]
#[allow(
    non_snake_case,
    reason = "the fields keep libfranka's names (O_T_EE, ...)"
)]
pub struct FakeArmState {
    /// The state's `message_id`: the robot's clock in milliseconds.
    pub time_ms: u64,
    /// Joint positions (rad).
    pub q: [f64; 7],
    /// Joint velocities (rad/s).
    pub dq: [f64; 7],
    /// End-effector pose in the base frame, column-major.
    pub O_T_EE: [f64; 16],
    /// The reported external wrench (noise included): the force and torque the robot exerts on
    /// its environment (the opposite of the environment's on the robot), base frame, torque
    /// about the stiffness frame (N, Nm).
    pub O_F_ext_hat_K: [f64; 6],
    /// The commanded joint torques the state reports (Nm).
    pub tau_J_d: [f64; 7],
    /// The robot's mode.
    pub robot_mode: FakeMode,
}

/// A fake Franka robot serving the FCI on 127.0.0.1.
///
/// [`FakeRobot::start`] binds the sockets, starts the threads and returns at once; a
/// `franka::Robot` then connects to [`FakeRobot::address`]. Dropping the fake (or
/// [`FakeRobot::stop`]) ends the threads and closes the sockets.
#[derive(Debug)]
pub struct FakeRobot {
    shared: Arc<Shared>,
    address: SocketAddr,
    threads: Mutex<Vec<JoinHandle<()>>>,
}

#[derive(Debug)]
struct Shared {
    sim: Mutex<Sim>,
    stop: AtomicBool,
}

impl Shared {
    fn sim(&self) -> MutexGuard<'_, Sim> {
        // The threads never panic while holding the lock; should one, the data is still usable.
        self.sim.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl FakeRobot {
    /// Validates `config`, binds `127.0.0.1:0` for the command (TCP) and state (UDP) sockets, and
    /// starts serving.
    pub fn start(config: FakeConfig) -> Result<FakeRobot, FakeError> {
        FakeRobot::start_on_port(config, 0)
    }

    /// [`FakeRobot::start`] with the command socket on `127.0.0.1:port` (0 for an ephemeral port).
    /// The state socket is always ephemeral: a client learns it from the first state.
    pub fn start_on_port(config: FakeConfig, port: u16) -> Result<FakeRobot, FakeError> {
        config.validate().map_err(FakeError::Config)?;
        let bind_error = |what, port| {
            move |e: std::io::Error| FakeError::Bind {
                what,
                port,
                message: e.to_string(),
            }
        };
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, port))
            .map_err(bind_error("TCP command", port))?;
        listener
            .set_nonblocking(true)
            .map_err(bind_error("TCP command", port))?;
        let address = listener
            .local_addr()
            .map_err(bind_error("TCP command", port))?;
        let udp = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).map_err(bind_error("UDP state", 0))?;
        udp.set_nonblocking(true)
            .map_err(bind_error("UDP state", 0))?;

        let shared = Arc::new(Shared {
            sim: Mutex::new(Sim::new(config)?),
            stop: AtomicBool::new(false),
        });
        let robot = FakeRobot {
            shared: Arc::clone(&shared),
            address,
            threads: Mutex::new(Vec::new()),
        };
        let spawn = |what: &'static str, body: Box<dyn FnOnce() + Send>| {
            std::thread::Builder::new()
                .name(format!("franka-fake {what}"))
                .spawn(body)
                .map_err(|e| FakeError::Thread {
                    what,
                    message: e.to_string(),
                })
        };
        let tcp_shared = Arc::clone(&shared);
        let tcp = spawn("tcp", Box::new(move || serve_tcp(&tcp_shared, listener)))?;
        robot.threads_lock().push(tcp);
        // Should the second spawn fail, dropping `robot` stops the first thread.
        let cycle = spawn("cycle", Box::new(move || run_cycles(&shared, &udp)))?;
        robot.threads_lock().push(cycle);
        Ok(robot)
    }

    fn threads_lock(&self) -> MutexGuard<'_, Vec<JoinHandle<()>>> {
        self.threads.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// `127.0.0.1:PORT`, what `franka::Robot` connects to.
    pub fn address(&self) -> String {
        self.address.to_string()
    }

    /// Injects a fault; it takes effect at the next cycle.
    pub fn inject(&self, fault: Fault) {
        self.shared.sim().injected.push(fault);
    }

    /// Starts a scripted hand now: waypoint times are seconds from the next cycle. Replaces any
    /// hand already guiding.
    pub fn guide(&self, hand: HandGuide) -> Result<(), FakeError> {
        hand.validate().map_err(FakeError::Config)?;
        let mut sim = self.shared.sim();
        let start = sim.message_id + 1;
        sim.hand = Some(ActiveHand::new(hand, start));
        Ok(())
    }

    /// The counters so far.
    pub fn stats(&self) -> FakeStats {
        self.shared.sim().stats.clone()
    }

    /// What the last state said.
    pub fn state(&self) -> FakeArmState {
        self.shared.sim().snapshot.clone()
    }

    /// Stops the threads and closes the sockets; idempotent. Dropping the fake does the same.
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        let threads: Vec<JoinHandle<()>> = self.threads_lock().drain(..).collect();
        for thread in threads {
            // A panicked thread has nothing left to clean up; the others are joined regardless.
            let _ = thread.join();
        }
        self.shared.sim().detach_all();
    }
}

impl Drop for FakeRobot {
    fn drop(&mut self) {
        self.stop();
    }
}

// ---- threads -------------------------------------------------------------------------------

/// The 1 kHz loop: sleep to the next millisecond deadline, take the commands, run one cycle.
fn run_cycles(shared: &Shared, udp: &UdpSocket) {
    let version = shared.sim().version;
    let command_len = wire::command_len(version);
    let mut framed = vec![0u8; ROBOT_HEADER_LEN + 1024];
    let mut commands: Vec<(SocketAddr, WireCommand)> = Vec::with_capacity(16);
    let period = Duration::from_millis(1);
    let mut deadline = Instant::now() + period;
    while !shared.stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if deadline > now {
            std::thread::sleep(deadline - now);
        } else if now - deadline > MAX_LAG {
            deadline = now;
        }
        // A fixed schedule, not "1 ms after the last cycle", so the clock does not drift.
        deadline += period;

        commands.clear();
        // Would-block ends the drain; so does an ICMP error left by a client that went away, which
        // is reported once and means nothing more.
        while let Ok((len, from)) = udp.recv_from(&mut framed[ROBOT_HEADER_LEN..]) {
            if len == command_len
                && let Some(command) =
                    wire::decode_command(version, &framed[..ROBOT_HEADER_LEN + len])
            {
                commands.push((from, command));
            }
        }
        shared.sim().cycle(udp, &commands);
    }
}

/// One client connection as the TCP thread reads it.
struct Reader {
    stream: TcpStream,
    generation: u64,
    buffer: Vec<u8>,
}

/// Accepts connections (one client at a time; a new one replaces the old) and answers requests.
fn serve_tcp(shared: &Shared, listener: TcpListener) {
    let mut reader: Option<Reader> = None;
    let mut chunk = [0u8; 2048];
    while !shared.stop.load(Ordering::Relaxed) {
        if let Ok((stream, _)) = listener.accept()
            && let Some(new) = accept(shared, stream)
        {
            reader = Some(new);
        }
        let Some(current) = reader.as_mut() else {
            std::thread::sleep(TCP_POLL);
            continue;
        };
        let open = match current.stream.read(&mut chunk) {
            Ok(0) => false,
            Ok(n) => {
                current.buffer.extend_from_slice(&chunk[..n]);
                process(shared, current)
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                shared.sim().is_current(current.generation)
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => true,
            Err(_) => false,
        };
        if !open {
            shared.sim().detach(current.generation);
            reader = None;
        }
    }
}

fn accept(shared: &Shared, stream: TcpStream) -> Option<Reader> {
    let configured = stream.set_nonblocking(false).is_ok()
        && stream.set_nodelay(true).is_ok()
        && stream.set_read_timeout(Some(TCP_POLL)).is_ok()
        && stream
            .set_write_timeout(Some(Duration::from_millis(200)))
            .is_ok();
    if !configured {
        return None;
    }
    let writer = stream.try_clone().ok()?;
    let generation = shared.sim().attach(writer);
    Some(Reader {
        stream,
        generation,
        buffer: Vec::new(),
    })
}

/// Handles every complete message in the reader's buffer; `false` when the connection must close.
fn process(shared: &Shared, reader: &mut Reader) -> bool {
    loop {
        let Some((command, command_id, size)) = HeaderLayout::Robot.decode_header(&reader.buffer)
        else {
            return true;
        };
        let size = size as usize;
        if !(ROBOT_HEADER_LEN..=MAX_REQUEST_LEN).contains(&size) {
            return false;
        }
        if reader.buffer.len() < size {
            return true;
        }
        let message: Vec<u8> = reader.buffer.drain(..size).collect();
        let mut sim = shared.sim();
        if !sim.is_current(reader.generation)
            || sim
                .handle(reader.generation, command, command_id, &message)
                .is_err()
        {
            return false;
        }
    }
}
