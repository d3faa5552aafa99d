//! The `sous-franka-fake` binary: its address line, its configuration file and its exit codes.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_sous-franka-fake");

/// A file in a fresh scratch folder of this test process.
fn scratch(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sous-franka-fake-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let path = dir.join(name);
    std::fs::write(&path, text).expect("scratch file");
    path
}

#[test]
fn a_bad_config_file_exits_2_with_its_location() {
    let path = scratch(
        "bad.ron",
        "FakeRobot(\n  seed: 1,\n  wrench_noise: -0.5,\n)\n",
    );
    let output = Command::new(BIN)
        .arg("--config")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.starts_with(&format!("{}:3:3: wrench_noise:", path.display())),
        "{stderr}"
    );
    assert!(output.stdout.is_empty());

    let path = scratch(
        "syntax.ron",
        "FakeRobot(\n  surface: Some(Surface(z: 0.02,, )),\n)\n",
    );
    let output = Command::new(BIN)
        .arg("--config")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.starts_with(&format!("{}:2:", path.display())),
        "{stderr}"
    );

    let output = Command::new(BIN)
        .arg("--config")
        .arg("/nonexistent/fake.ron")
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
}

#[test]
fn the_binary_prints_its_address_and_serves_a_franka_client() {
    let q0 = [0.2, -0.6, 0.0, -2.2, 0.0, 1.7, 0.8];
    let path = scratch(
        "good.ron",
        &format!(
            "FakeRobot(q0: ({}), wrench_noise: 0.0)\n",
            q0.map(|q| q.to_string()).join(", ")
        ),
    );
    let mut child = Command::new(BIN)
        .arg("--config")
        .arg(&path)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let address = line.trim().to_string();
    let result = std::panic::catch_unwind(|| {
        assert!(address.starts_with("127.0.0.1:"), "{address}");
        let robot = franka::Robot::new(&address, franka::RealtimeConfig::Ignore).unwrap();
        let state = robot.read_once().unwrap();
        assert_eq!(state.q, q0);
        assert_eq!(state.O_F_ext_hat_K, [0.0; 6]);
    });
    child.kill().unwrap();
    child.wait().unwrap();
    if let Err(panic) = result {
        std::panic::resume_unwind(panic);
    }
}
